//! NPY files: a strict reader for particle inputs (float64, shape (n_p, d), finite) and a
//! writer that produces the bytes for an atomic write.

use std::path::Path;

use super::error::{CliError, CliResult};

/// Bytes of an NPY v1.0 file holding `data` (C order) with `shape`, dtype `descr`.
/// The NPY (version 1.0) header of a C-order array: magic, version, length and the
/// dictionary padded with spaces and a newline to a multiple of 64 bytes.
fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let shape_txt = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")),
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // magic (6) + version (2) + header length (2) + header, padded to 64 with a newline.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out
}

#[cfg(test)]
fn npy_bytes(descr: &str, shape: &[usize], payload: &[u8]) -> Vec<u8> {
    let mut out = npy_header(descr, shape);
    out.extend_from_slice(payload);
    out
}

/// Stream a float64 array as NPY into `out` (no copy of the data in memory).
pub fn write_f64(mut out: impl std::io::Write, shape: &[usize], data: &[f64]) -> std::io::Result<()> {
    debug_assert_eq!(shape.iter().product::<usize>(), data.len());
    out.write_all(&npy_header("<f8", shape))?;
    for x in data {
        out.write_all(&x.to_le_bytes())?;
    }
    out.flush()
}

/// Stream an int64 array as NPY into `out`, its values from `data` (no copy in memory).
pub fn write_i64(
    out: impl std::io::Write,
    shape: &[usize],
    data: impl IntoIterator<Item = i64>,
) -> std::io::Result<()> {
    write_stream(out, "<i8", shape, data.into_iter().map(i64::to_le_bytes))
}

/// Stream a float64 array as NPY into `out`, its values from `data` (no copy in memory).
pub fn write_f64_stream(
    out: impl std::io::Write,
    shape: &[usize],
    data: impl IntoIterator<Item = f64>,
) -> std::io::Result<()> {
    write_stream(out, "<f8", shape, data.into_iter().map(f64::to_le_bytes))
}

/// The NPY header of `descr` and `shape`, then the little-endian values of `data`.
fn write_stream(
    mut out: impl std::io::Write,
    descr: &str,
    shape: &[usize],
    data: impl Iterator<Item = [u8; 8]>,
) -> std::io::Result<()> {
    out.write_all(&npy_header(descr, shape))?;
    let mut count = 0usize;
    for x in data {
        out.write_all(&x)?;
        count += 1;
    }
    debug_assert_eq!(shape.iter().product::<usize>(), count);
    out.flush()
}

/// NPY bytes of a float64 array.
#[cfg(test)]
pub fn f64_bytes(shape: &[usize], data: &[f64]) -> Vec<u8> {
    debug_assert_eq!(shape.iter().product::<usize>(), data.len());
    let mut payload = Vec::with_capacity(8 * data.len());
    for x in data {
        payload.extend_from_slice(&x.to_le_bytes());
    }
    npy_bytes("<f8", shape, &payload)
}

/// A float64 array read from disk: shape and C-order data.
pub struct Array {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

/// An integer array read from disk: shape and C-order data, as i64 (an unsigned value above
/// `i64::MAX` reads as `i64::MAX`).
pub struct IntArray {
    pub shape: Vec<usize>,
    pub data: Vec<i64>,
}

/// `bytes` parsed as NPY.
fn open_npy<'a>(bytes: &'a [u8], path: &Path, what: &str) -> CliResult<npyz::NpyFile<&'a [u8]>> {
    npyz::NpyFile::new(bytes)
        .map_err(|e| CliError::input(format!("{what} {}: not a valid NPY file: {e}", path.display())))
}

/// The header's shape checked against the bytes that follow it (`item` bytes a value),
/// before anything is allocated.
fn check_size(npy: &npyz::NpyFile<&[u8]>, bytes: &[u8], item: u64, path: &Path, what: &str) -> CliResult<()> {
    let claimed = npy.shape().iter().try_fold(item, |acc, &s| acc.checked_mul(s));
    let payload = (bytes.len() as u64).saturating_sub(data_offset(bytes));
    if claimed.map_or(true, |c| c > payload) {
        return Err(CliError::input(format!(
            "{what} {}: header claims shape {:?} ({} bytes of data) but the file holds {payload} bytes after its header",
            path.display(),
            npy.shape(),
            claimed.map_or("more than 2^64".to_string(), |c| c.to_string())
        )));
    }
    Ok(())
}

fn read_bytes(path: &Path, what: &str) -> CliResult<Vec<u8>> {
    crate::input::regular_file(path, what)?;
    std::fs::read(path).map_err(|e| CliError::input(format!("{what} {}: cannot read: {e}", path.display())))
}

/// `raw` (of `shape`, Fortran order when `fortran`) in C order.
fn c_order<T: Copy + Default>(raw: Vec<T>, shape: &[usize], fortran: bool) -> Vec<T> {
    if !(fortran && shape.len() == 2) {
        return raw;
    }
    let (r, c) = (shape[0], shape[1]);
    let mut out = vec![T::default(); raw.len()];
    for i in 0..r {
        for j in 0..c {
            out[i * c + j] = raw[j * r + i];
        }
    }
    out
}

/// Read any float64 NPY file (C or Fortran order; returned in C order).
pub fn read_f64(path: &Path, what: &str) -> CliResult<Array> {
    let bytes = read_bytes(path, what)?;
    let npy = open_npy(&bytes, path, what)?;
    let dtype = npy.dtype();
    let ok = matches!(&dtype, npyz::DType::Plain(ts) if ts.to_string() == "<f8" || (ts.to_string() == "=f8" && cfg!(target_endian = "little")));
    if !ok {
        return Err(CliError::input(format!(
            "{what} {}: dtype is {}; expected float64 ('<f8')",
            path.display(),
            dtype.descr()
        )));
    }
    check_size(&npy, &bytes, 8, path, what)?;
    let shape: Vec<usize> = npy.shape().iter().map(|&s| s as usize).collect();
    let fortran = npy.order() == npyz::Order::Fortran;
    let raw: Vec<f64> = npy
        .into_vec::<f64>()
        .map_err(|e| CliError::input(format!("{what} {}: cannot read data: {e}", path.display())))?;
    Ok(Array { data: c_order(raw, &shape, fortran), shape })
}

/// Read an integer NPY file: int8 … int64 or uint8 … uint64, either byte order, C or
/// Fortran order (returned in C order, as i64).
pub fn read_int(path: &Path, what: &str) -> CliResult<IntArray> {
    use npyz::TypeChar::{Int, Uint};
    let bytes = read_bytes(path, what)?;
    let npy = open_npy(&bytes, path, what)?;
    let dtype = npy.dtype();
    let kind = match &dtype {
        npyz::DType::Plain(ts) if matches!(ts.type_char(), Int | Uint) => (ts.type_char(), ts.size_field()),
        _ => (npyz::TypeChar::Object, 0),
    };
    if kind.1 > 0 {
        check_size(&npy, &bytes, kind.1, path, what)?;
    }
    let shape: Vec<usize> = npy.shape().iter().map(|&s| s as usize).collect();
    let fortran = npy.order() == npyz::Order::Fortran;
    let err =
        |e: std::io::Error| CliError::input(format!("{what} {}: cannot read data: {e}", path.display()));
    let raw: Vec<i64> = match kind {
        (Int, 1) => npy.into_vec::<i8>().map_err(err)?.into_iter().map(i64::from).collect(),
        (Int, 2) => npy.into_vec::<i16>().map_err(err)?.into_iter().map(i64::from).collect(),
        (Int, 4) => npy.into_vec::<i32>().map_err(err)?.into_iter().map(i64::from).collect(),
        (Int, 8) => npy.into_vec::<i64>().map_err(err)?,
        (Uint, 1) => npy.into_vec::<u8>().map_err(err)?.into_iter().map(i64::from).collect(),
        (Uint, 2) => npy.into_vec::<u16>().map_err(err)?.into_iter().map(i64::from).collect(),
        (Uint, 4) => npy.into_vec::<u32>().map_err(err)?.into_iter().map(i64::from).collect(),
        (Uint, 8) => npy
            .into_vec::<u64>()
            .map_err(err)?
            .into_iter()
            .map(|v| i64::try_from(v).unwrap_or(i64::MAX))
            .collect(),
        _ => {
            return Err(CliError::input(format!(
                "{what} {}: dtype is {}; expected integers (e.g. int64 '<i8' or int32 '<i4')",
                path.display(),
                dtype.descr()
            )))
        }
    };
    Ok(IntArray { data: c_order(raw, &shape, fortran), shape })
}

/// Where the data of an NPY file starts: magic (6) + version (2) + header length (2 bytes in
/// version 1, 4 in versions 2 and 3) + header.
fn data_offset(bytes: &[u8]) -> u64 {
    match bytes.get(6) {
        Some(1) if bytes.len() >= 10 => 10 + u16::from_le_bytes([bytes[8], bytes[9]]) as u64,
        Some(_) if bytes.len() >= 12 => {
            12 + u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as u64
        }
        _ => bytes.len() as u64,
    }
}

/// Read a particle array: float64, shape (n_p, d) (or (n_p,) when d = 1), all finite.
pub fn read_particles(path: &Path, key: &str, dim: usize) -> CliResult<Vec<f64>> {
    let what = format!("{key} =");
    let a = read_f64(path, &what)?;
    let ok_shape = (a.shape.len() == 2 && a.shape[1] == dim) || (dim == 1 && a.shape.len() == 1);
    if !ok_shape {
        return Err(CliError::input(format!(
            "{key} = {}: shape {:?}; expected (n_p, {dim}) for a {dim}D domain",
            path.display(),
            a.shape
        )));
    }
    if let Some(i) = a.data.iter().position(|x| !x.is_finite()) {
        return Err(CliError::input(format!(
            "{key} = {}: entry {} (particle {}) is {}; every entry must be finite",
            path.display(),
            i,
            i / dim,
            a.data[i]
        )));
    }
    Ok(a.data)
}

/// Read particle masses: float64, shape (n_p,), every entry finite and >= 0.
pub fn read_masses(path: &Path, key: &str) -> CliResult<Vec<f64>> {
    let a = read_f64(path, &format!("{key} ="))?;
    if a.shape.len() != 1 {
        return Err(CliError::input(format!(
            "{key} = {}: shape {:?}; expected (n_p,), one mass per particle",
            path.display(),
            a.shape
        )));
    }
    if let Some(i) = a.data.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(CliError::input(format!(
            "{key} = {}: the mass of particle {i} is {}; every mass must be finite and >= 0",
            path.display(),
            a.data[i]
        )));
    }
    Ok(a.data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip() {
        let dir = std::env::temp_dir().join(format!("vpm-npy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a.npy");
        let data = [1.0, -2.5, f64::MIN_POSITIVE, 1e300, 0.1, 7.0];
        std::fs::write(&f, f64_bytes(&[3, 2], &data)).unwrap();
        let a = read_f64(&f, "x").unwrap();
        assert_eq!(a.shape, vec![3, 2]);
        assert_eq!(a.data, data);
        assert!(read_particles(&f, "initial.q_file", 1).is_err());
        assert_eq!(read_particles(&f, "initial.q_file", 2).unwrap(), data);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn integer_arrays_of_every_width_read_as_i64() {
        let dir = std::env::temp_dir().join(format!("vpm-npy-int-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("faces.npy");
        let values = [0i64, 1, 2, 2, 1, 3];
        for (descr, width) in [("<i8", 8), ("<i4", 4), ("<u2", 2), ("|u1", 1), (">i4", 4)] {
            let payload: Vec<u8> = values
                .iter()
                .flat_map(|&v| {
                    let le = v.to_le_bytes()[..width].to_vec();
                    if descr.starts_with('>') {
                        le.into_iter().rev().collect()
                    } else {
                        le
                    }
                })
                .collect();
            std::fs::write(&f, npy_bytes(descr, &[2, 3], &payload)).unwrap();
            let a = read_int(&f, "faces").unwrap_or_else(|e| panic!("{descr}: {}", e.msg));
            assert_eq!((a.shape.as_slice(), a.data.as_slice()), (&[2usize, 3][..], &values[..]), "{descr}");
        }
        std::fs::write(&f, f64_bytes(&[2, 3], &[0.0; 6])).unwrap();
        let e = read_int(&f, "faces").err().unwrap();
        assert!(e.msg.contains("dtype is '<f8'; expected integers"), "{}", e.msg);
        // A header that claims more than the file holds.
        std::fs::write(&f, npy_bytes("<i4", &[4, 3], &[0u8; 24])).unwrap();
        assert!(read_int(&f, "faces").err().unwrap().msg.contains("header claims shape"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn streamed_int64_is_a_valid_npy_file() {
        let mut bytes = Vec::new();
        write_i64(&mut bytes, &[2, 3], [1i64, -2, 0, i64::MAX, i64::MIN, 7]).unwrap();
        let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
        assert_eq!(npy.shape(), &[2, 3]);
        assert_eq!(npy.dtype().descr(), "'<i8'");
        assert_eq!(npy.into_vec::<i64>().unwrap(), vec![1, -2, 0, i64::MAX, i64::MIN, 7]);
    }
}
