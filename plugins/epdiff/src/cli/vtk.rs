//! VTK XML files for ParaView: `.vti` grid velocity, `.vtp` particles, `.pvd` time series.

use std::fmt::Write as _;

use vpm::GridField;

/// ImageData with the grid velocity as a 3-vector point field (axis 0 fastest, as VTK wants).
pub fn image_data<const D: usize>(cells: &[usize], h: &[f64], u: &GridField<D>) -> String {
    let n0 = cells[0];
    let n1 = if D > 1 { cells[1] } else { 1 };
    let (h0, h1) = (h[0], if D > 1 { h[1] } else { 1.0 });
    let mut s = String::with_capacity(64 * u.nodes() + 512);
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(s, "<VTKFile type=\"ImageData\" version=\"0.1\" byte_order=\"LittleEndian\">");
    let _ = writeln!(
        s,
        "<ImageData WholeExtent=\"0 {} 0 {} 0 0\" Origin=\"0 0 0\" Spacing=\"{h0} {h1} 1\">",
        n0 - 1,
        n1 - 1
    );
    let _ = writeln!(s, "<Piece Extent=\"0 {} 0 {} 0 0\">", n0 - 1, n1 - 1);
    let _ = writeln!(s, "<PointData Vectors=\"u\">");
    let _ = writeln!(s, "<DataArray type=\"Float64\" Name=\"u\" NumberOfComponents=\"3\" format=\"ascii\">");
    for k in 0..u.nodes() {
        let v = u.at(k);
        let c = |a: usize| if a < D { v[a] } else { 0.0 };
        let _ = writeln!(s, "{} {} {}", c(0), c(1), c(2));
    }
    let _ = writeln!(s, "</DataArray>\n</PointData>\n</Piece>\n</ImageData>\n</VTKFile>");
    s
}

/// PolyData: particle positions as vertices, with their momenta.
pub fn poly_data<const D: usize>(q: &[f64], p: &[f64]) -> String {
    let n = q.len() / D;
    let mut s = String::with_capacity(96 * n + 512);
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(s, "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">");
    let _ = writeln!(s, "<PolyData>\n<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\">");
    let vec3 = |s: &mut String, name: &str, a: &[f64]| {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
        );
        for b in 0..n {
            let c = |k: usize| if k < D { a[b * D + k] } else { 0.0 };
            let _ = writeln!(s, "{} {} {}", c(0), c(1), c(2));
        }
        let _ = writeln!(s, "</DataArray>");
    };
    let _ = writeln!(s, "<PointData Vectors=\"P\">");
    vec3(&mut s, "P", p);
    let _ = writeln!(s, "</PointData>\n<Points>");
    vec3(&mut s, "Q", q);
    let _ = writeln!(s, "</Points>\n<Verts>");
    let _ = writeln!(s, "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    for b in 0..n {
        let _ = write!(s, "{b} ");
    }
    let _ = writeln!(s, "\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    for b in 0..n {
        let _ = write!(s, "{} ", b + 1);
    }
    let _ = writeln!(s, "\n</DataArray>\n</Verts>\n</Piece>\n</PolyData>\n</VTKFile>");
    s
}

/// The `.pvd` collection of every written step.
pub fn collection(steps: &[(u64, f64)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for &(step, t) in steps {
        let _ = writeln!(s, "<DataSet timestep=\"{t}\" part=\"0\" file=\"u_{step:06}.vti\"/>");
        let _ = writeln!(s, "<DataSet timestep=\"{t}\" part=\"1\" file=\"particles_{step:06}.vtp\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}
