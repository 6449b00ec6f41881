//! VTK XML files for ParaView: `.vti` grid velocity, `.vtp` particles, `.pvd` time series.
//!
//! The data sets are binary: each `DataArray` is `format="appended"` with an `offset` into
//! one `<AppendedData encoding="raw">` block that follows an underscore; there each array is
//! a little-endian UInt64 byte count (`header_type="UInt64"`) then its raw little-endian
//! values. This is the layout VTK's own writers use and its XML readers
//! (vtkXMLImageDataReader, vtkXMLPolyDataReader) read.

use std::fmt::Write as _;

use vpm::GridField;

/// An XML body with its appended binary block.
struct Appended {
    xml: String,
    data: Vec<u8>,
}

/// The type of a data array's values.
#[derive(Clone, Copy)]
enum Values<'a> {
    F64(&'a dyn Fn(usize) -> f64),
    I64(&'a dyn Fn(usize) -> i64),
}

impl Appended {
    fn new(kind: &str, capacity: usize) -> Self {
        let mut xml = String::with_capacity(2048);
        let _ = writeln!(xml, "<?xml version=\"1.0\"?>");
        let _ = writeln!(
            xml,
            "<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        );
        Self { xml, data: Vec::with_capacity(capacity) }
    }

    /// A `DataArray` of `count` values (tuples × components) named `name`, with optional
    /// component names; `value(i)` gives value `i` in tuple-major order.
    fn array(&mut self, name: &str, comps: usize, count: usize, names: &[String], values: Values) {
        let ty = match values {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
        };
        let _ = write!(
            self.xml,
            "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"appended\" offset=\"{}\"",
            self.data.len()
        );
        for (c, n) in names.iter().enumerate() {
            let _ = write!(self.xml, " ComponentName{c}=\"{n}\"");
        }
        let _ = writeln!(self.xml, "/>");
        self.data.extend_from_slice(&(8 * count as u64).to_le_bytes());
        for i in 0..count {
            match values {
                Values::F64(f) => self.data.extend_from_slice(&f(i).to_le_bytes()),
                Values::I64(f) => self.data.extend_from_slice(&f(i).to_le_bytes()),
            }
        }
    }

    fn line(&mut self, s: &str) {
        self.xml.push_str(s);
        self.xml.push('\n');
    }

    /// Close the data set element `kind`, append the binary block, close the file.
    fn finish(mut self, kind: &str) -> Vec<u8> {
        let _ = writeln!(self.xml, "</{kind}>");
        self.xml.push_str("<AppendedData encoding=\"raw\">\n_");
        let mut out = self.xml.into_bytes();
        out.extend_from_slice(&self.data);
        out.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
        out
    }
}

/// Axis names for component labels.
const AXES: [&str; 3] = ["x", "y", "z"];

/// ImageData with the grid velocity as a 3-vector point field (axis 0 fastest, as VTK
/// wants); a missing cell count or spacing counts as 1.
pub fn image_data<const D: usize>(cells: &[usize], h: &[f64], u: &GridField<D>) -> Vec<u8> {
    let n = |a: usize| if a < D { cells.get(a).copied().unwrap_or(1).max(1) } else { 1 };
    let s = |a: usize| if a < D { h.get(a).copied().unwrap_or(1.0) } else { 1.0 };
    let nodes = u.nodes();
    let mut f = Appended::new("ImageData", 8 + 24 * nodes);
    let ext = format!("0 {} 0 {} 0 {}", n(0) - 1, n(1) - 1, n(2) - 1);
    let _ = writeln!(
        f.xml,
        "<ImageData WholeExtent=\"{ext}\" Origin=\"0 0 0\" Spacing=\"{} {} {}\">",
        s(0),
        s(1),
        s(2)
    );
    let _ = writeln!(f.xml, "<Piece Extent=\"{ext}\">");
    f.line("<PointData Vectors=\"u\">");
    let names: Vec<String> = AXES.iter().map(|a| format!("u_{a}")).collect();
    let value = |i: usize| {
        let (k, c) = (i / 3, i % 3);
        if c < D {
            u.at(k)[c]
        } else {
            0.0
        }
    };
    f.array("u", 3, 3 * nodes, &names, Values::F64(&value));
    f.line("</PointData>\n</Piece>");
    f.finish("ImageData")
}

/// PolyData: particle positions `q` as vertices, with their momenta `p` (3-vectors), the
/// deformation gradients `j` when tracked (D×D row-major per particle: 1, 4 or 9
/// components) and each particle's index in the input (`index`, Int64). A `j` or `index`
/// of the wrong length is left out rather than misread.
pub fn poly_data<const D: usize>(q: &[f64], p: &[f64], j: Option<&[f64]>, index: &[usize]) -> Vec<u8> {
    let n = q.len() / D;
    let mut f = Appended::new("PolyData", 8 * (8 + n * (6 + D * D + 3)));
    let _ = writeln!(f.xml, "<PolyData>\n<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\">");
    let names3 = |v: &str| -> Vec<String> { AXES.iter().map(|a| format!("{v}_{a}")).collect() };
    let with_index = index.len() == n;
    let j = j.filter(|j| j.len() == n * D * D);
    f.line(if with_index {
        "<PointData Vectors=\"P\" Scalars=\"index\">"
    } else {
        "<PointData Vectors=\"P\">"
    });
    f.array("P", 3, 3 * n, &names3("P"), Values::F64(&vec3::<D>(p)));
    if let Some(j) = j {
        let names: Vec<String> = (0..D * D).map(|c| format!("J_{}{}", AXES[c / D], AXES[c % D])).collect();
        f.array("J", D * D, D * D * n, &names, Values::F64(&|i| j[i]));
    }
    if with_index {
        f.array("index", 1, n, &[], Values::I64(&|i| index[i] as i64));
    }
    f.line("</PointData>\n<Points>");
    f.array("Points", 3, 3 * n, &[], Values::F64(&vec3::<D>(q)));
    f.line("</Points>\n<Verts>");
    f.array("connectivity", 1, n, &[], Values::I64(&|i| i as i64));
    f.array("offsets", 1, n, &[], Values::I64(&|i| i as i64 + 1));
    f.line("</Verts>\n</Piece>");
    f.finish("PolyData")
}

/// Value `i` of the 3-vectors padded from the D-vectors `a` (0 beyond `a`).
fn vec3<const D: usize>(a: &[f64]) -> impl Fn(usize) -> f64 + '_ {
    move |i| if i % 3 < D { a.get(i / 3 * D + i % 3).copied().unwrap_or(0.0) } else { 0.0 }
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

    fn f64s(a: &Array) -> Vec<f64> {
        assert_eq!(a.ty, "Float64");
        a.payload.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
    }

    fn i64s(a: &Array) -> Vec<i64> {
        assert_eq!(a.ty, "Int64");
        a.payload.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect()
    }

    #[test]
    fn image_data_is_appended_binary_with_the_velocity() {
        // 3 × 2 grid, component-major: u_x = k, u_y = 10 k.
        let data: Vec<f64> = (0..6).map(f64::from).chain((0..6).map(|k| 10.0 * f64::from(k))).collect();
        let u = GridField::<2>::from_vec(6, data);
        let bytes = image_data::<2>(&[3, 2], &[0.5, 0.25], &u);
        let (head, arrays) = parse(&bytes);
        assert!(head.contains("header_type=\"UInt64\""));
        assert!(head.contains("WholeExtent=\"0 2 0 1 0 0\"") && head.contains("Spacing=\"0.5 0.25 1\""));
        assert_eq!(arrays.len(), 1);
        assert_eq!((arrays[0].name.as_str(), arrays[0].comps), ("u", 3));
        let v = f64s(&arrays[0]);
        assert_eq!(v.len(), 18);
        assert_eq!(&v[12..15], &[4.0, 40.0, 0.0], "node 4, axis 0 fastest");
    }

    #[test]
    fn poly_data_has_points_momenta_j_and_input_index() {
        let q = [0.1, 0.2, 0.3, 0.4];
        let p = [1.0, 2.0, 3.0, 4.0];
        let j = [1.0, 0.5, 0.0, 1.0, 2.0, 0.0, 0.0, 0.5];
        let (head, arrays) = parse(&poly_data::<2>(&q, &p, Some(&j), &[7, 42]));
        assert!(head.contains("NumberOfPoints=\"2\"") && head.contains("ComponentName1=\"J_xy\""));
        let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["P", "J", "index", "Points", "connectivity", "offsets"]);
        assert_eq!(f64s(&arrays[0]), [1.0, 2.0, 0.0, 3.0, 4.0, 0.0]);
        assert_eq!((arrays[1].comps, f64s(&arrays[1])), (4, j.to_vec()));
        assert_eq!(i64s(&arrays[2]), [7, 42]);
        assert_eq!(f64s(&arrays[3]), [0.1, 0.2, 0.0, 0.3, 0.4, 0.0]);
        assert_eq!(i64s(&arrays[4]), [0, 1]);
        assert_eq!(i64s(&arrays[5]), [1, 2]);
    }

    #[test]
    fn poly_data_leaves_out_arrays_of_the_wrong_length() {
        let (_, arrays) = parse(&poly_data::<1>(&[0.5, 1.5], &[1.0], Some(&[1.0]), &[0]));
        let names: Vec<&str> = arrays.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["P", "Points", "connectivity", "offsets"]);
        assert_eq!(f64s(&arrays[0]), [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], "a short p reads as zeros");
        let (_, arrays) = parse(&poly_data::<2>(&[], &[], None, &[]));
        assert!(arrays.iter().all(|a| a.payload.is_empty()));
    }
}
