//! Surface matching through currents in 3D: the mesh checks, the data term's invariances
//! (face order, sampling) and its gradient against central differences, the objective's
//! gradient through the discrete adjoint against central differences, and a sphere matched
//! to a lobed sphere of another resolution.
//!
//! `cargo test --release -p vpm-matching --test integration -- surfaces:: --nocapture` prints the numbers.

use vpm::adjoint::{AdjointParams, Shooting};
use vpm::prelude::*;
use vpm_matching::{minimize, MatchParams, MatchingProblem, MeshError, Surfaces, TriangleMesh};

type Sf = Surfaces<CirculantLagrangian<3>, BSplineDistribution<3, BSpline3>>;

/// The icosahedron refined `level` times, projected onto r = radius(direction) about `c`.
pub fn icosphere(level: usize, c: [f64; 3], radius: impl Fn([f64; 3]) -> f64) -> TriangleMesh {
    TriangleMesh::icosphere(level, c, radius).unwrap()
}

/// A sphere of radius 0.2 with three lobes about the z axis and a flattened top.
pub fn lobed(u: [f64; 3]) -> f64 {
    let (phi, ct) = (u[1].atan2(u[0]), u[2]);
    0.2 * (1.0 + 0.2 * (1.0 - ct * ct) * (3.0 * phi).cos() - 0.1 * ct.powi(3))
}

const C: [f64; 3] = [0.5, 0.5, 0.5];

fn problem(cells: usize, template: TriangleMesh, target: &TriangleMesh, sigma: f64, steps: usize) -> Sf {
    let grid = Grid::new([cells; 3], [1.0; 3]).unwrap();
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.15f64.powi(2)));
    let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let dist = BSplineDistribution::<3, BSpline3>::new(grid);
    let metric = (lag.clone(), dist.clone());
    let solver = SolverParams { tol: 1e-13, ..SolverParams::with_kind(SolverKind::Newton) };
    let integ = Integrator::new(lag, dist, Scheme::stormer_verlet(), solver).unwrap();
    let shooting = Shooting::new(integ, AdjointParams { rtol: 1e-13, ..Default::default() }).unwrap();
    Surfaces::new(shooting, metric, template, target, sigma, 1.0, steps).unwrap()
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    d / b.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn bad_meshes_are_refused_naming_the_face() {
    let m = icosphere(1, C, |_| 0.2);
    assert_eq!((m.points.len() / 3, m.faces.len()), (42, 80));
    let e = TriangleMesh::icosphere(10, C, |_| 0.2).unwrap_err();
    assert_eq!(e, MeshError::TooFine { level: 10, max: vpm_matching::MAX_ICOSPHERE_LEVEL });
    assert!(m.check_faces().is_ok() && m.is_closed());
    let v = m.signed_volume().unwrap();
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.2f64.powi(3);
    assert!(v > 0.0 && (v - exact).abs() < 0.2 * exact, "outward faces enclose +volume: {v} vs {exact}");
    let faces: Vec<[i64; 3]> = m.faces.iter().map(|f| f.map(|i| i as i64)).collect();
    let mut bad = faces.clone();
    bad[17][1] = 42;
    let e = TriangleMesh::from_indices(m.points.clone(), &bad).unwrap_err();
    assert_eq!(e, MeshError::OutOfRange { face: 17, index: 42, points: 42 });
    bad[17][1] = -1;
    let e = TriangleMesh::from_indices(m.points.clone(), &bad).unwrap_err();
    assert!(e.to_string().starts_with("face 17 has vertex index -1, outside 0..42"), "{e}");
    let mut rep = m.clone();
    rep.faces[5][2] = rep.faces[5][1];
    assert_eq!(rep.check_faces().unwrap_err(), MeshError::Repeated { face: 5, index: rep.faces[5][1] });
    // Three collinear vertices: zero area.
    let mut flat = m.clone();
    let [a, b, c] = flat.faces[9];
    for k in 0..3 {
        flat.points[3 * c + k] = 2.0 * flat.points[3 * b + k] - flat.points[3 * a + k];
    }
    let e = flat.check_faces().unwrap_err();
    assert!(matches!(e, MeshError::Degenerate { face: 9, .. }), "{e}");
    assert!(e.to_string().contains("face 9 is degenerate"), "{e}");
    // One face turned over: its edges run the same way as its neighbours'.
    let mut turned = m.clone();
    turned.faces[30].swap(0, 1);
    let e = turned.check_faces().unwrap_err();
    assert!(matches!(e, MeshError::Orientation { faces: (30, 31), .. }), "{e}");
    assert!(e.to_string().contains("not consistently oriented"), "{e}");
    // All faces turned over: consistent, closed, negative volume.
    let mut inward = m.clone();
    inward.faces.iter_mut().for_each(|f| f.swap(1, 2));
    assert!(inward.check_faces().is_ok());
    assert!((inward.signed_volume().unwrap() + v).abs() < 1e-15);
    // An open mesh (one face removed) has no volume.
    let mut open = m.clone();
    open.faces.pop();
    assert!(open.check_faces().is_ok() && open.signed_volume().is_none());
}

#[test]
fn currents_data_term_is_sampling_and_face_order_independent() {
    // Target: the lobed shape at 642 vertices; template: the sphere at 162.
    let target = icosphere(3, C, lobed);
    let sphere = icosphere(2, C, |_| 0.2);
    let mut sf = problem(16, sphere.clone(), &target, 0.1, 2);
    let mut g = vec![0.0; sphere.points.len()];
    let d_template = sf.data(&sphere.points, &mut g).unwrap();
    // The lobed shape sampled four times coarser, against itself.
    let d_resampled = sf.data(&icosphere(2, C, lobed).points, &mut g).unwrap();
    // Rotating each face's vertex list changes nothing but round-off.
    let mut rotated = sphere.clone();
    rotated.faces.iter_mut().for_each(|f| f.rotate_left(1));
    let mut sr = problem(16, rotated, &target, 0.1, 2);
    let d_rotated = sr.data(&sphere.points, &mut g).unwrap();
    // The target turned inside out: the currents no longer cancel.
    let mut inward = target.clone();
    inward.faces.iter_mut().for_each(|f| f.swap(1, 2));
    let mut si = problem(16, sphere.clone(), &inward, 0.1, 2);
    let d_inward = si.data(&sphere.points, &mut g).unwrap();
    eprintln!(
        "currents D: sphere (162 vertices) vs lobed (642) {d_template:.4e}, lobed 162 vs 642 {d_resampled:.4e}, \
         faces rotated {d_rotated:.4e}, target turned inside out {d_inward:.4e}"
    );
    assert!((d_rotated - d_template).abs() <= 1e-13 * d_template, "{d_rotated} vs {d_template}");
    assert!(d_resampled < 0.1 * d_template, "resampled {d_resampled} vs {d_template}");
    assert!(d_inward > 10.0 * d_template, "inside out {d_inward} vs {d_template}");
}

#[test]
fn surface_data_gradient_matches_finite_differences() {
    let target = icosphere(2, C, lobed);
    let mut sf = problem(16, icosphere(1, C, |_| 0.2), &target, 0.1, 2);
    // Vertices off the sphere, so that no symmetry hides a wrong sign.
    let q: Vec<f64> = icosphere(1, C, |u| 0.2 * (1.0 + 0.1 * u[0] - 0.05 * u[1] * u[2])).points;
    let mut g = vec![0.0; q.len()];
    sf.data(&q, &mut g).unwrap();
    let eps = 1e-6;
    let mut scratch = vec![0.0; q.len()];
    let fd: Vec<f64> = (0..q.len())
        .map(|k| {
            let (mut a, mut b) = (q.clone(), q.clone());
            a[k] += eps;
            b[k] -= eps;
            (sf.data(&a, &mut scratch).unwrap() - sf.data(&b, &mut scratch).unwrap()) / (2.0 * eps)
        })
        .collect();
    let e = rel(&fd, &g);
    eprintln!("surface currents data term: gradient against central differences {e:.2e} (eps = {eps:e})");
    assert!(e <= 1e-7, "{e:e}");
}

#[test]
fn sphere_matched_to_a_lobed_sphere() {
    // Template: 42 vertices; target: 162 vertices (another resolution).
    let (template, target) = (icosphere(1, C, |_| 0.2), icosphere(2, C, lobed));
    let n = 3 * 42;
    let d0 = problem(12, template.clone(), &target, 1.0, 4).evaluate(&vec![0.0; n]).unwrap().data;
    let sigma = (d0 / 0.05).sqrt();
    let mut sf = problem(12, template, &target, sigma, 4);
    // The objective's gradient through the adjoint against central differences at P0 ≠ 0,
    // along 12 coordinates (every vertex's x, y and z of four vertices) and 3 random
    // directions.
    let p: Vec<f64> = (0..n).map(|k| 2e-4 * ((k * 7919 % 13) as f64 / 13.0 - 0.5)).collect();
    let e0 = sf.evaluate(&p).unwrap();
    assert!(e0.q_final.iter().zip(&sf.template().points).any(|(a, b)| (a - b).abs() > 1e-3), "P0 moves");
    let mut dirs: Vec<Vec<f64>> = [0, 13, 27, 41]
        .iter()
        .flat_map(|&v| (0..3).map(move |a| (0..n).map(|k| f64::from(u8::from(k == 3 * v + a))).collect()))
        .collect();
    for seed in 1..4u64 {
        let d: Vec<f64> =
            (0..n as u64).map(|k| (((k + 1) * seed * 2654435761) % 1000) as f64 / 500.0 - 1.0).collect();
        let dn = norm(&d);
        dirs.push(d.iter().map(|v| v / dn).collect());
    }
    let eps = 1e-7;
    let (mut fd, mut an) = (Vec::new(), Vec::new());
    for d in &dirs {
        let shift = |s: f64| p.iter().zip(d).map(|(a, b)| a + s * eps * b).collect::<Vec<_>>();
        let (jp, jm) =
            (sf.evaluate(&shift(1.0)).unwrap().objective, sf.evaluate(&shift(-1.0)).unwrap().objective);
        fd.push((jp - jm) / (2.0 * eps));
        an.push(e0.gradient.iter().zip(d).map(|(a, b)| a * b).sum::<f64>());
    }
    let e = rel(&fd, &an);
    eprintln!("surfaces: J gradient through the adjoint against central differences {e:.2e} (eps = {eps:e}, 15 directions)");
    assert!(e <= 1e-7, "gradient of J against central differences: {e:e}");
    let g0 = norm(&sf.evaluate(&vec![0.0; n]).unwrap().gradient);
    let params = MatchParams { gtol: 1e-3 * g0, max_iter: 300, ..Default::default() };
    let (res, _) = minimize(sf, &vec![0.0; n], &params).unwrap();
    let g = norm(&res.best.gradient);
    eprintln!(
        "surfaces (42-vertex sphere → 162-vertex lobed sphere, 12³, σ = {sigma:.3e}): {} iterations, \
         {} evaluations, {:.2} s, {}; |grad J| {g0:.2e} → {g:.2e}, data 0.05 → {:.3e}, energy {:.3e}",
        res.iterations, res.evaluations, res.wall_s, res.reason, res.best.data, res.best.energy
    );
    // Radial distance of the matched vertices from the lobed surface, before and after.
    let radial = |q: &[f64]| {
        q.chunks_exact(3).fold(0.0f64, |m, x| {
            let d = [x[0] - C[0], x[1] - C[1], x[2] - C[2]];
            let r = norm(&d);
            m.max((r - lobed(d.map(|v| v / r))).abs())
        })
    };
    let (before, after) = (radial(&icosphere(1, C, |_| 0.2).points), radial(&res.best.q_final));
    eprintln!("  largest radial distance to the target surface: {before:.4} → {after:.4}");
    assert!(after < 0.5 * before, "matched surface: radial distance {before} → {after}");
    assert!(res.best.data < 0.01, "data term only fell to {}", res.best.data);
    assert!(res.converged, "stopped: {} at |grad J| = {g:e}", res.reason);
}
