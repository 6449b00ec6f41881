//! Restarted GMRES with a diagonal weighting, for the Newton–Krylov stage solves.
//!
//! Solves $J\,\delta = r$ minimising $\lVert W (r - J\delta) \rVert_2$ over Krylov spaces of
//! the weighted operator, where $W = \operatorname{diag}(w)$ makes unknowns of different units
//! (positions, momenta) comparable. Modified Gram–Schmidt with Givens rotations; all buffers
//! live in [`GmresWorkspace`] and are reused across calls.

/// Reusable GMRES buffers.
#[derive(Clone, Debug, Default)]
pub struct GmresWorkspace {
    basis: Vec<Vec<f64>>,
    hess: Vec<f64>,
    cs: Vec<f64>,
    sn: Vec<f64>,
    g: Vec<f64>,
    y: Vec<f64>,
    tmp: Vec<f64>,
}

/// Outcome of one GMRES solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GmresInfo {
    /// Operator applications.
    pub matvecs: usize,
    /// Final weighted residual norm relative to the weighted right-hand side norm.
    pub relative_residual: f64,
    /// Whether the requested tolerance was reached.
    pub converged: bool,
}

fn wdot(w: &[f64], a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).zip(w).map(|((x, y), wi)| x * y * wi * wi).sum()
}

/// GMRES stopping and restart parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GmresParams {
    /// Target weighted residual relative to the weighted right-hand side.
    pub rtol: f64,
    /// Krylov dimension before restart.
    pub restart: usize,
    /// Most operator applications.
    pub max_matvecs: usize,
}

/// Solve `apply(x) = rhs` for `x` (starting from zero) with weights `weights`.
pub fn gmres<E>(
    mut apply: impl FnMut(&[f64], &mut [f64]) -> Result<(), E>,
    rhs: &[f64],
    weights: &[f64],
    x: &mut [f64],
    params: GmresParams,
    ws: &mut GmresWorkspace,
) -> Result<GmresInfo, E> {
    let GmresParams { rtol, restart, max_matvecs } = params;
    let n = rhs.len();
    let m = restart.max(1);
    if ws.basis.len() < m + 1 || ws.basis.first().map_or(0, |v| v.len()) != n {
        ws.basis = vec![vec![0.0; n]; m + 1];
    }
    ws.hess.resize((m + 1) * m, 0.0);
    ws.cs.resize(m, 0.0);
    ws.sn.resize(m, 0.0);
    ws.g.resize(m + 1, 0.0);
    ws.y.resize(m, 0.0);
    ws.tmp.resize(n, 0.0);
    x.iter_mut().for_each(|v| *v = 0.0);
    let bnorm = wdot(weights, rhs, rhs).sqrt();
    if bnorm == 0.0 {
        return Ok(GmresInfo { matvecs: 0, relative_residual: 0.0, converged: true });
    }
    let mut matvecs = 0;
    let mut rel;
    // r0 = rhs - J x (x = 0 on the first cycle).
    ws.basis[0].copy_from_slice(rhs);
    loop {
        let beta = wdot(weights, &ws.basis[0], &ws.basis[0]).sqrt();
        rel = beta / bnorm;
        if rel <= rtol || matvecs >= max_matvecs || beta == 0.0 {
            return Ok(GmresInfo { matvecs, relative_residual: rel, converged: rel <= rtol });
        }
        ws.basis[0].iter_mut().for_each(|v| *v /= beta);
        ws.g.iter_mut().for_each(|v| *v = 0.0);
        ws.g[0] = beta;
        let mut k_used = 0;
        for k in 0..m {
            let (head, tail) = ws.basis.split_at_mut(k + 1);
            apply(&head[k], &mut tail[0])?;
            matvecs += 1;
            for (i, vi) in head.iter().enumerate() {
                let hik = wdot(weights, &tail[0], vi);
                ws.hess[i * m + k] = hik;
                for (t, vv) in tail[0].iter_mut().zip(vi) {
                    *t -= hik * vv;
                }
            }
            let hnext = wdot(weights, &tail[0], &tail[0]).sqrt();
            ws.hess[(k + 1) * m + k] = hnext;
            if hnext > 0.0 {
                tail[0].iter_mut().for_each(|v| *v /= hnext);
            }
            for i in 0..k {
                let a = ws.hess[i * m + k];
                let b = ws.hess[(i + 1) * m + k];
                ws.hess[i * m + k] = ws.cs[i] * a + ws.sn[i] * b;
                ws.hess[(i + 1) * m + k] = -ws.sn[i] * a + ws.cs[i] * b;
            }
            let a = ws.hess[k * m + k];
            let b = ws.hess[(k + 1) * m + k];
            let r = a.hypot(b);
            let (c, s) = if r == 0.0 { (1.0, 0.0) } else { (a / r, b / r) };
            ws.cs[k] = c;
            ws.sn[k] = s;
            ws.hess[k * m + k] = r;
            ws.hess[(k + 1) * m + k] = 0.0;
            ws.g[k + 1] = -s * ws.g[k];
            ws.g[k] *= c;
            k_used = k + 1;
            rel = ws.g[k + 1].abs() / bnorm;
            if rel <= rtol || matvecs >= max_matvecs || hnext == 0.0 {
                break;
            }
        }
        // Back substitution and update x.
        for i in (0..k_used).rev() {
            let mut s = ws.g[i];
            for j in i + 1..k_used {
                s -= ws.hess[i * m + j] * ws.y[j];
            }
            let d = ws.hess[i * m + i];
            ws.y[i] = if d != 0.0 { s / d } else { 0.0 };
        }
        for j in 0..k_used {
            let yj = ws.y[j];
            for (xi, vj) in x.iter_mut().zip(&ws.basis[j]) {
                *xi += yj * vj;
            }
        }
        if rel <= rtol || matvecs >= max_matvecs {
            return Ok(GmresInfo { matvecs, relative_residual: rel, converged: rel <= rtol });
        }
        // Restart: r = rhs - J x.
        apply(x, &mut ws.tmp)?;
        matvecs += 1;
        for ((r0, b), jx) in ws.basis[0].iter_mut().zip(rhs).zip(&ws.tmp) {
            *r0 = b - jx;
        }
    }
}
