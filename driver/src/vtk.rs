//! VTK XML files for ParaView: `.vti` grid fields, `.vtp` particles and meshes (triangles,
//! polylines), `.pvd` time series.
//!
//! The data sets are binary: each `DataArray` is `format="appended"` with an `offset` into
//! one `<AppendedData encoding="raw">` block that follows an underscore; there each array is
//! a little-endian UInt64 byte count (`header_type="UInt64"`) then its raw little-endian
//! values. This is the layout VTK's own writers use and its XML readers
//! (vtkXMLImageDataReader, vtkXMLPolyDataReader) read.
//!
//! The offsets are known before any value is written (an array of `n` values takes
//! `8 + 8n` bytes), so a file is streamed to its writer: writing a million particles holds
//! no copy of them.
//!
//! The grid is periodic and written closed: node `n_a` of axis `a` repeats node 0, so the
//! image data spans the whole box `[0, L_a]` (`n_a + 1` nodes per axis) and ParaView draws no
//! gap at the far edge.

use std::fmt::Write as _;
use std::io::{self, Write};

use vpm::GridField;

use crate::index::InputIndex;

/// The type of a data array's values; `value(i)` gives value `i` in tuple-major order.
#[derive(Clone, Copy)]
enum Values<'a> {
    F64(&'a dyn Fn(usize) -> f64),
    I64(&'a dyn Fn(usize) -> i64),
}

/// An XML body and the arrays of its appended block, written by [`Appended::write`].
struct Appended<'a> {
    xml: String,
    arrays: Vec<(usize, Values<'a>)>,
    offset: usize,
}

impl<'a> Appended<'a> {
    fn new(kind: &str) -> Self {
        let mut xml = String::with_capacity(2048);
        let _ = writeln!(xml, "<?xml version=\"1.0\"?>");
        let _ = writeln!(
            xml,
            "<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        );
        Self { xml, arrays: Vec::new(), offset: 0 }
    }

    /// A `DataArray` of `count` values (tuples × components) named `name`, with optional
    /// component names.
    fn array(&mut self, name: &str, comps: usize, count: usize, names: &[String], values: Values<'a>) {
        let ty = match values {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
        };
        let _ = write!(
            self.xml,
            "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"appended\" offset=\"{}\"",
            self.offset
        );
        for (c, n) in names.iter().enumerate() {
            let _ = write!(self.xml, " ComponentName{c}=\"{n}\"");
        }
        let _ = writeln!(self.xml, "/>");
        self.offset += 8 + 8 * count;
        self.arrays.push((count, values));
    }

    fn line(&mut self, s: &str) {
        self.xml.push_str(s);
        self.xml.push('\n');
    }

    /// Close the data set element `kind`, then write the XML, the binary block and the end of
    /// the file to `w`.
    fn write(mut self, kind: &str, w: impl Write) -> io::Result<()> {
        let mut w = io::BufWriter::with_capacity(1 << 16, w);
        let _ = writeln!(self.xml, "</{kind}>");
        self.xml.push_str("<AppendedData encoding=\"raw\">\n_");
        w.write_all(self.xml.as_bytes())?;
        for (count, values) in self.arrays {
            w.write_all(&(8 * count as u64).to_le_bytes())?;
            for i in 0..count {
                match values {
                    Values::F64(f) => w.write_all(&f(i).to_le_bytes())?,
                    Values::I64(f) => w.write_all(&f(i).to_le_bytes())?,
                }
            }
        }
        w.write_all(b"\n</AppendedData>\n</VTKFile>\n")?;
        w.flush()
    }
}

/// Axis names for component labels.
const AXES: [&str; 3] = ["x", "y", "z"];

/// ImageData of the periodic grid, closed (module doc): the velocity `u` as a 3-vector point
/// field, its magnitude `speed` = |u| and, for a model with masses, the density `rho` (grid-ordered, one per node; left
/// out when empty or of the wrong length). `cells` and `h` give the grid (axis 0 fastest, as
/// VTK wants and as the grid orders its nodes).
pub fn write_image_data<const D: usize>(
    w: impl Write,
    cells: &[usize],
    h: &[f64],
    u: &GridField<D>,
    rho: &[f64],
) -> io::Result<()> {
    let n = |a: usize| if a < D { cells.get(a).copied().unwrap_or(1).max(1) } else { 1 };
    let s = |a: usize| if a < D { h.get(a).copied().unwrap_or(1.0) } else { 1.0 };
    // Points per axis: n + 1 on the grid's axes (the closing node), 1 on the others.
    let pts = |a: usize| if a < D { n(a) + 1 } else { 1 };
    let points = pts(0) * pts(1) * pts(2);
    // The grid node that VTK point `i` repeats.
    let node = move |i: usize| {
        let (i0, i1, i2) = (i % pts(0), i / pts(0) % pts(1), i / (pts(0) * pts(1)));
        i0 % n(0) + n(0) * (i1 % n(1) + n(1) * (i2 % n(2)))
    };
    let mut f = Appended::new("ImageData");
    let ext = format!("0 {} 0 {} 0 {}", pts(0) - 1, pts(1) - 1, pts(2) - 1);
    let _ = writeln!(
        f.xml,
        "<ImageData WholeExtent=\"{ext}\" Origin=\"0 0 0\" Spacing=\"{} {} {}\">",
        s(0),
        s(1),
        s(2)
    );
    let _ = writeln!(f.xml, "<Piece Extent=\"{ext}\">");
    let with_rho = !rho.is_empty() && rho.len() == u.nodes();
    f.line(if with_rho { "<PointData Vectors=\"u\" Scalars=\"rho\">" } else { "<PointData Vectors=\"u\">" });
    let names: Vec<String> = AXES.iter().map(|a| format!("u_{a}")).collect();
    let value = |i: usize| {
        let (k, c) = (node(i / 3), i % 3);
        if c < D {
            u.at(k)[c]
        } else {
            0.0
        }
    };
    f.array("u", 3, 3 * points, &names, Values::F64(&value));
    let speed = |i: usize| u.at(node(i)).iter().map(|x| x * x).sum::<f64>().sqrt();
    f.array("speed", 1, points, &[], Values::F64(&speed));
    let density = |i: usize| rho[node(i)];
    if with_rho {
        f.array("rho", 1, points, &[], Values::F64(&density));
    }
    f.line("</PointData>\n</Piece>");
    f.write("ImageData", w)
}

/// PolyData: particle positions `q` as vertices, with their momenta `p` (3-vectors), the
/// deformation gradients `j` when tracked (D×D row-major per particle: 1, 4 or 9
/// components), the masses `m` of a model with masses, and each particle's index in the
/// input (`index`, Int64). A `j`, `m` or `index` of the wrong length is left out rather than
/// misread.
pub fn write_poly_data<const D: usize>(
    w: impl Write,
    q: &[f64],
    p: &[f64],
    j: Option<&[f64]>,
    m: Option<&[f64]>,
    index: &InputIndex,
) -> io::Result<()> {
    let n = q.len() / D;
    let mut f = Appended::new("PolyData");
    let _ = writeln!(f.xml, "<PolyData>\n<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\">");
    let names3 = |v: &str| -> Vec<String> { AXES.iter().map(|a| format!("{v}_{a}")).collect() };
    let with_index = index.len() == n;
    let j = j.filter(|j| j.len() == n * D * D);
    let m = m.filter(|m| m.len() == n);
    f.line(if with_index {
        "<PointData Vectors=\"P\" Scalars=\"index\">"
    } else {
        "<PointData Vectors=\"P\">"
    });
    let (p3, q3) = (vec3::<D>(p), vec3::<D>(q));
    f.array("P", 3, 3 * n, &names3("P"), Values::F64(&p3));
    let j_value = |i: usize| j.map_or(0.0, |j| j[i]);
    if j.is_some() {
        let names: Vec<String> = (0..D * D).map(|c| format!("J_{}{}", AXES[c / D], AXES[c % D])).collect();
        f.array("J", D * D, D * D * n, &names, Values::F64(&j_value));
    }
    let m_value = |i: usize| m.map_or(0.0, |m| m[i]);
    if m.is_some() {
        f.array("m", 1, n, &[], Values::F64(&m_value));
    }
    let index_value = |i: usize| index.get(i) as i64;
    if with_index {
        f.array("index", 1, n, &[], Values::I64(&index_value));
    }
    f.line("</PointData>\n<Points>");
    f.array("Points", 3, 3 * n, &[], Values::F64(&q3));
    f.line("</Points>\n<Verts>");
    let connectivity = |i: usize| i as i64;
    let offsets = |i: usize| i as i64 + 1;
    f.array("connectivity", 1, n, &[], Values::I64(&connectivity));
    f.array("offsets", 1, n, &[], Values::I64(&offsets));
    f.line("</Verts>\n</Piece>");
    f.write("PolyData", w)
}

/// PolyData of 3D `points` (`n 3`) joined by cells: triangles `polys` (point indices) and
/// polylines `lines` (runs `(first point, point count)`), with point vector fields
/// `vectors` (name, `n 3` values; one of another length is left out).
pub fn write_cells(
    w: impl Write,
    points: &[f64],
    polys: &[[usize; 3]],
    lines: &[(usize, usize)],
    vectors: &[(&str, &[f64])],
) -> io::Result<()> {
    let n = points.len() / 3;
    let mut f = Appended::new("PolyData");
    let _ = writeln!(
        f.xml,
        "<PolyData>\n<Piece NumberOfPoints=\"{n}\" NumberOfLines=\"{}\" NumberOfPolys=\"{}\">",
        lines.len(),
        polys.len()
    );
    let vectors: Vec<&(&str, &[f64])> = vectors.iter().filter(|v| v.1.len() == 3 * n).collect();
    match vectors.first() {
        Some((name, _)) => f.line(&format!("<PointData Vectors=\"{name}\">")),
        None => f.line("<PointData>"),
    }
    let getters: Vec<_> = vectors.iter().map(|(_, v)| move |i: usize| v[i]).collect();
    for ((name, _), get) in vectors.iter().zip(&getters) {
        let names: Vec<String> = AXES.iter().map(|a| format!("{name}_{a}")).collect();
        f.array(name, 3, 3 * n, &names, Values::F64(get));
    }
    f.line("</PointData>\n<Points>");
    let point = |i: usize| points[i];
    f.array("Points", 3, 3 * n, &[], Values::F64(&point));
    f.line("</Points>\n<Lines>");
    let run_len: usize = lines.iter().map(|l| l.1).sum();
    let starts: Vec<usize> = lines.iter().flat_map(|&(a, len)| a..a + len).collect();
    let line_conn = |i: usize| starts[i] as i64;
    let mut ends = Vec::with_capacity(lines.len());
    lines.iter().fold(0usize, |acc, l| {
        ends.push((acc + l.1) as i64);
        acc + l.1
    });
    let line_off = |i: usize| ends[i];
    f.array("connectivity", 1, run_len, &[], Values::I64(&line_conn));
    f.array("offsets", 1, lines.len(), &[], Values::I64(&line_off));
    f.line("</Lines>\n<Polys>");
    let poly_conn = |i: usize| polys[i / 3][i % 3] as i64;
    let poly_off = |i: usize| 3 * (i as i64 + 1);
    f.array("connectivity", 1, 3 * polys.len(), &[], Values::I64(&poly_conn));
    f.array("offsets", 1, polys.len(), &[], Values::I64(&poly_off));
    f.line("</Polys>\n</Piece>");
    f.write("PolyData", w)
}

/// Value `i` of the 3-vectors padded from the D-vectors `a` (0 beyond `a`).
fn vec3<const D: usize>(a: &[f64]) -> impl Fn(usize) -> f64 + '_ {
    move |i| if i % 3 < D { a.get(i / 3 * D + i % 3).copied().unwrap_or(0.0) } else { 0.0 }
}

/// The `.pvd` collection of every written step, with its time.
pub fn collection(steps: &[(u64, f64)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for &(step, t) in steps {
        let _ = writeln!(s, "<DataSet timestep=\"{t:?}\" part=\"0\" file=\"u_{step:06}.vti\"/>");
        let _ = writeln!(s, "<DataSet timestep=\"{t:?}\" part=\"1\" file=\"particles_{step:06}.vtp\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One parsed data array: type, name, components, raw payload.
    struct Array {
        ty: String,
        name: String,
        comps: usize,
        payload: Vec<u8>,
    }

    fn attr(tag: &str, key: &str) -> String {
        let tag = format!(" {tag}");
        let k = format!(" {key}=\"");
        let i = tag.find(&k).unwrap_or_else(|| panic!("no {key} in {tag}")) + k.len();
        tag[i..i + tag[i..].find('"').unwrap()].to_string()
    }

    /// Parse our appended layout back: every DataArray's offset points at a UInt64 byte
    /// count followed by that many bytes, the arrays follow one another without gaps, and
    /// the block ends right after the last one.
    fn parse(bytes: &[u8]) -> (String, Vec<Array>) {
        let marker = b"<AppendedData encoding=\"raw\">\n_";
        let at = bytes.windows(marker.len()).position(|w| w == marker).expect("appended block");
        let head = std::str::from_utf8(&bytes[..at]).expect("XML head is UTF-8").to_string();
        let base = at + marker.len();
        let mut arrays = Vec::new();
        let mut expect = 0usize;
        for tag in head.split("<DataArray ").skip(1) {
            let tag = &tag[..tag.find("/>").expect("self-closing DataArray")];
            assert_eq!(attr(tag, "format"), "appended");
            let off: usize = attr(tag, "offset").parse().unwrap();
            assert_eq!(off, expect, "arrays are contiguous");
            let len = u64::from_le_bytes(bytes[base + off..base + off + 8].try_into().unwrap()) as usize;
            let payload = bytes[base + off + 8..base + off + 8 + len].to_vec();
            expect = off + 8 + len;
            let comps = attr(tag, "NumberOfComponents").parse().unwrap();
            arrays.push(Array { ty: attr(tag, "type"), name: attr(tag, "Name"), comps, payload });
        }
        assert_eq!(&bytes[base + expect..], b"\n</AppendedData>\n</VTKFile>\n");
        (head, arrays)
    }

    fn image_data<const D: usize>(cells: &[usize], h: &[f64], u: &GridField<D>, rho: &[f64]) -> Vec<u8> {
        let mut v = Vec::new();
        write_image_data(&mut v, cells, h, u, rho).unwrap();
        v
    }

    fn poly_data<const D: usize>(
        q: &[f64],
        p: &[f64],
        j: Option<&[f64]>,
        m: Option<&[f64]>,
        idx: &[usize],
    ) -> Vec<u8> {
        let idx = InputIndex::from_vec(idx.to_vec());
        let mut v = Vec::new();
        write_poly_data::<D>(&mut v, q, p, j, m, &idx).unwrap();
        v
    }

    fn f64s(a: &Array) -> Vec<f64> {
        assert_eq!(a.ty, "Float64");
        a.payload.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
    }

    fn i64s(a: &Array) -> Vec<i64> {
        assert_eq!(a.ty, "Int64");
        a.payload.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect()
    }

    #[test]
    fn image_data_is_appended_binary_closed_over_the_period_with_the_density() {
        // 3 × 2 grid, component-major: u_x = k, u_y = 10 k; rho = 100 + k.
        let data: Vec<f64> = (0..6).map(f64::from).chain((0..6).map(|k| 10.0 * f64::from(k))).collect();
        let u = GridField::<2>::from_vec(6, data);
        let rho: Vec<f64> = (0..6).map(|k| 100.0 + f64::from(k)).collect();
        let bytes = image_data::<2>(&[3, 2], &[0.5, 0.25], &u, &rho);
        let (head, arrays) = parse(&bytes);
        assert!(head.contains("header_type=\"UInt64\""));
        // 4 × 3 points: the box [0, 1.5] × [0, 0.5] with its closing nodes.
        assert!(head.contains("WholeExtent=\"0 3 0 2 0 0\"") && head.contains("Spacing=\"0.5 0.25 1\""));
        let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["u", "speed", "rho"]);
        assert_eq!(arrays[0].comps, 3);
        let speed = f64s(&arrays[1]);
        assert_eq!((speed.len(), speed[5]), (12, 1616f64.sqrt()), "point (1, 1) is node 4: |(4, 40)|");
        let v = f64s(&arrays[0]);
        assert_eq!(v.len(), 3 * 12);
        // VTK point (i0, i1) is node (i0 mod 3, i1 mod 2).
        let node = |i0: usize, i1: usize| (i0 % 3 + 3 * (i1 % 2)) as f64;
        for i1 in 0..3 {
            for i0 in 0..4 {
                let at = 3 * (i0 + 4 * i1);
                assert_eq!(&v[at..at + 3], &[node(i0, i1), 10.0 * node(i0, i1), 0.0], "point ({i0}, {i1})");
            }
        }
        let r = f64s(&arrays[2]);
        assert_eq!(
            (r[3], r[11], r[5]),
            (100.0, 100.0, 104.0),
            "closing nodes repeat node 0; (1, 1) is node 4"
        );
        // Without masses, or with a density of the wrong length, no rho.
        let (_, arrays) = parse(&image_data::<2>(&[3, 2], &[0.5, 0.25], &u, &rho[..5]));
        assert_eq!(arrays.len(), 2);
    }

    #[test]
    fn image_data_in_3d_closes_all_three_axes() {
        // 2 × 3 × 2 grid (axis 0 fastest), u = (k, 0, -k).
        let n = 12;
        let data: Vec<f64> =
            (0..n).map(|k| k as f64).chain(vec![0.0; n]).chain((0..n).map(|k| -(k as f64))).collect();
        let u = GridField::<3>::from_vec(n, data);
        let (head, arrays) = parse(&image_data::<3>(&[2, 3, 2], &[0.5, 0.25, 1.0], &u, &[]));
        assert!(
            head.contains("WholeExtent=\"0 2 0 3 0 2\"") && head.contains("Spacing=\"0.5 0.25 1\""),
            "{head}"
        );
        let v = f64s(&arrays[0]);
        assert_eq!(v.len(), 3 * 3 * 4 * 3);
        // VTK point (i0, i1, i2) is node (i0 mod 2) + 2 (i1 mod 3) + 6 (i2 mod 2).
        for (i0, i1, i2) in [(0, 0, 0), (1, 2, 1), (2, 3, 2), (1, 1, 2)] {
            let node = (i0 % 2 + 2 * (i1 % 3) + 6 * (i2 % 2)) as f64;
            let at = 3 * (i0 + 3 * (i1 + 4 * i2));
            assert_eq!(&v[at..at + 3], &[node, 0.0, -node], "point ({i0}, {i1}, {i2})");
        }
    }

    #[test]
    fn poly_data_has_points_momenta_j_and_input_index() {
        let q = [0.1, 0.2, 0.3, 0.4];
        let p = [1.0, 2.0, 3.0, 4.0];
        let j = [1.0, 0.5, 0.0, 1.0, 2.0, 0.0, 0.0, 0.5];
        let (head, arrays) = parse(&poly_data::<2>(&q, &p, Some(&j), Some(&[0.5, 2.0]), &[7, 42]));
        assert!(head.contains("NumberOfPoints=\"2\"") && head.contains("ComponentName1=\"J_xy\""));
        let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["P", "J", "m", "index", "Points", "connectivity", "offsets"]);
        assert_eq!(f64s(&arrays[0]), [1.0, 2.0, 0.0, 3.0, 4.0, 0.0]);
        assert_eq!((arrays[1].comps, f64s(&arrays[1])), (4, j.to_vec()));
        assert_eq!(f64s(&arrays[2]), [0.5, 2.0]);
        assert_eq!(i64s(&arrays[3]), [7, 42]);
        assert_eq!(f64s(&arrays[4]), [0.1, 0.2, 0.0, 0.3, 0.4, 0.0]);
        assert_eq!(i64s(&arrays[5]), [0, 1]);
        assert_eq!(i64s(&arrays[6]), [1, 2]);
    }

    #[test]
    fn cells_hold_triangles_and_polylines() {
        let pts = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let disp = [0.5; 12];
        let mut v = Vec::new();
        write_cells(&mut v, &pts, &[[0, 1, 2], [0, 2, 3]], &[(1, 3)], &[("d", &disp), ("short", &[1.0])])
            .unwrap();
        let (head, arrays) = parse(&v);
        assert!(head.contains("NumberOfPoints=\"4\" NumberOfLines=\"1\" NumberOfPolys=\"2\""), "{head}");
        assert!(head.contains("<PointData Vectors=\"d\">"), "{head}");
        let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["d", "Points", "connectivity", "offsets", "connectivity", "offsets"]);
        assert_eq!(f64s(&arrays[0]), disp);
        assert_eq!(f64s(&arrays[1]), pts);
        assert_eq!((i64s(&arrays[2]), i64s(&arrays[3])), (vec![1, 2, 3], vec![3]));
        assert_eq!((i64s(&arrays[4]), i64s(&arrays[5])), (vec![0, 1, 2, 0, 2, 3], vec![3, 6]));
        let lines_at = head.find("<Lines>").unwrap();
        let polys_at = head.find("<Polys>").unwrap();
        assert!(lines_at < polys_at && head[lines_at..polys_at].matches("<DataArray").count() == 2);
    }

    #[test]
    fn poly_data_leaves_out_arrays_of_the_wrong_length() {
        let (_, arrays) = parse(&poly_data::<1>(&[0.5, 1.5], &[1.0], Some(&[1.0]), Some(&[1.0]), &[0]));
        let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["P", "Points", "connectivity", "offsets"]);
        assert_eq!(f64s(&arrays[0]), [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], "a short p reads as zeros");
        let (_, arrays) = parse(&poly_data::<2>(&[], &[], None, None, &[]));
        assert!(arrays.iter().all(|a| a.payload.is_empty()));
    }
}
