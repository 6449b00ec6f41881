//! The mutations: hostile scenes (values, scaled numbers, deleted, duplicated and inserted
//! lines and sections, byte damage) and damaged NPY particle files.

/// SplitMix64: small, fast and good enough to drive mutations reproducibly.
pub struct Rng(u64);
impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    pub fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
    pub fn chance(&mut self, p: f64) -> bool {
        ((self.next() >> 11) as f64 / (1u64 << 53) as f64) < p
    }
}

/// Small scenes of every model and dimension: the seeds the mutations start from. `{Q}`,
/// `{P}` and `{M}` are replaced by particle files (NPY) where a scene uses them.
pub const BASES: &[&str] = &[
    "[model]\nname = \"epdiff-h1\"\nalpha = 1.0\n[domain]\nlength = [10.0]\ncells = [32]\n\
     [discretization]\nbasis = \"bspline3\"\n[particles]\nper_axis = [64]\n\
     [[initial.momentum]]\nprofile = \"sech2\"\ncenter = [3.0]\nwidth = 1.0\namplitude = [1.0]\n\
     [time]\nscheme = \"stormer-verlet\"\ndt = 0.05\nsteps = 20\n[solver]\nkind = \"fixed-point\"\n\
     tol = 1e-12\nmax_iter = 100\n[output]\nevery = 5\nfields = [\"q\", \"p\", \"u\", \"j\"]\n\
     diagnostics = [\"energy\", \"momentum\", \"pj\", \"peakons\"]\nplots = [\"u\"]\n",
    "[model]\nname = \"epdiff-h1\"\nalpha = 0.2\n[domain]\nlength = [2.0, 2.0]\ncells = [16, 16]\n\
     [discretization]\nbasis = \"bspline3\"\n[particles]\nper_axis = [32, 32]\n\
     [[initial.momentum]]\nprofile = \"tophat\"\nlower = [0.5, 0.6]\nupper = [1.0, 1.4]\n\
     amplitude = [0.5, 0.0]\n[time]\nscheme = \"symplectic-euler-a\"\ndt = 0.01\nsteps = 10\n\
     [output]\nevery = 5\nfields = [\"u\", \"q\"]\ndiagnostics = [\"energy\", \"momentum\", \"pj\", \"circulation\"]\n\
     plots = [\"speed\", \"loop\"]\nplot_times = [0.0, 0.1]\n[[output.loops]]\ncenter = [0.8, 1.2]\n\
     radius = 0.3\npoints = 24\n",
    "[model]\nname = \"shallow-water\"\ng = 1.0\n[domain]\nlength = [1.0]\ncells = [32]\n\
     [particles]\nper_axis = [64]\n[[initial.density]]\nprofile = \"constant\"\namplitude = 1.0\n\
     [[initial.density]]\nprofile = \"wave\"\nmode = [1]\namplitude = 0.05\n[time]\nscheme = \"implicit-midpoint\"\ndt = 0.005\nsteps = 10\n\
     [output]\nevery = 5\nfields = [\"q\", \"rho\"]\ndiagnostics = [\"energy\", \"mass\"]\n",
    "[model]\nname = \"epdiff-h1-potential\"\nalpha = 0.5\ng = 0.5\nsmoothing = 0.1\n[domain]\n\
     length = [2.0, 2.0]\ncells = [16, 16]\n[particles]\nper_axis = [16, 16]\n\
     [[initial.density]]\nprofile = \"constant\"\namplitude = 1.0\n[[initial.momentum]]\n\
     profile = \"gaussian\"\ncenter = [1.0, 1.0]\nwidth = 0.3\namplitude = [0.2, 0.0]\n[time]\n\
     scheme = \"symplectic-euler-b\"\ndt = 0.01\nsteps = 6\n[output]\nevery = 3\n\
     fields = [\"q\", \"rho\"]\ndiagnostics = [\"energy\", \"mass\", \"circulation\"]\n",
    "[model]\nname = \"epdiff-h1\"\nalpha = 0.25\n[domain]\nlength = [1.0, 1.0, 1.0]\ncells = [8, 8, 8]\n\
     [particles]\nper_axis = [12, 12, 12]\n[[initial.momentum]]\nprofile = \"tophat\"\n\
     lower = [0.3, 0.3, 0.3]\nupper = [0.5, 0.7, 0.7]\namplitude = [0.5, 0.0, 0.0]\n[time]\n\
     scheme = \"stormer-verlet\"\ndt = 0.02\nsteps = 6\n[output]\nevery = 3\nfields = [\"u\", \"j\"]\n\
     diagnostics = [\"energy\", \"pj\", \"circulation\"]\nplots = [\"speed\", \"pj\"]\nvtk = true\n\
     [[output.loops]]\ncenter = [0.4, 0.7, 0.5]\nradius = 0.15\nnormal = [0.0, 1.0, 1.0]\npoints = 24\n",
    "[model]\nname = \"epdiff-h1-potential\"\nalpha = 0.3\ng = 0.5\nsmoothing = 0.1\n[domain]\n\
     length = [1.0, 1.0, 1.0]\ncells = [8, 8, 8]\n[particles]\nper_axis = [8, 8, 8]\n\
     [[initial.density]]\nprofile = \"constant\"\namplitude = 1.0\n[[initial.momentum]]\n\
     profile = \"gaussian\"\ncenter = [0.5, 0.5, 0.5]\nwidth = 0.2\namplitude = [0.2, 0.0, 0.1]\n[time]\n\
     scheme = \"symplectic-euler-a\"\ndt = 0.02\nsteps = 4\n[output]\nevery = 2\n\
     fields = [\"rho\"]\ndiagnostics = [\"energy\", \"mass\"]\nplots = [\"density\"]\n",
    "[model]\nname = \"shallow-water\"\ng = 1.0\n[domain]\nlength = [4.0]\ncells = [16]\n\
     [initial]\nq_file = \"{Q}\"\np_file = \"{P}\"\nm_file = \"{M}\"\n[time]\nscheme = \"stormer-verlet\"\n\
     dt = 0.01\nsteps = 8\n[output]\nevery = 4\nfields = [\"q\", \"p\"]\n",
];

/// Values a hostile user types: limits, non-finite numbers, wrong types, huge sizes.
const HOSTILE: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "3",
    "-0.0",
    "0.5",
    "1e308",
    "-1e308",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "9223372036854775807",
    "-9223372036854775808",
    "2e62",
    "1e9",
    "1000000000",
    "4294967296",
    "65536",
    "\"x\"",
    "\"\"",
    "\"../../etc/passwd\"",
    "\"/dev/zero\"",
    "\"/proc/self/mem\"",
    "true",
    "[]",
    "[0]",
    "[0.0]",
    "[-1.0]",
    "[1e300]",
    "[1e300, 1e300]",
    "[0, 0]",
    "[1, 2, 3]",
    "[nan, 1.0]",
    "[\"a\"]",
    "[[1.0]]",
    "{}",
    "{a = 1}",
    "[1e9, 1e9]",
    "[100000, 100000]",
    "[1e-300, 1e-300]",
    "\"bspline9\"",
    "\"newton\"",
    "\"auto\"",
    "\"implicit-midpoint\"",
    "\"composition-4\"",
];

/// Keys to insert (known ones in the wrong place, unknown ones, deep dotted paths).
const EXTRA_KEYS: &[&str] = &[
    "tol",
    "max_iter",
    "dt",
    "cells",
    "per_axis",
    "points",
    "peakons_max",
    "pj_sample",
    "checkpoint_every",
    "anderson_depth",
    "jitter",
    "seed",
    "offset",
    "tracers",
    "vtk",
    "lenght",
    "a.b.c.d.e.f",
    "plot_times",
    "every",
    "smoothing",
    "g",
    "alpha",
    "layout",
    "predictor",
];

/// One mutated scene from `base`.
pub fn mutate_scene(rng: &mut Rng, base: &str) -> String {
    let mut lines: Vec<String> = base.lines().map(str::to_owned).collect();
    for _ in 0..1 + rng.below(2) {
        mutate_lines(rng, &mut lines);
    }
    let mut text = lines.join("\n");
    text.push('\n');
    if rng.chance(0.08) {
        text = mutate_bytes(rng, &text);
    }
    text
}

fn value_line(lines: &[String], rng: &mut Rng) -> Option<usize> {
    let idx: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].contains(" = ")).collect();
    (!idx.is_empty()).then(|| *rng.pick(&idx))
}

fn mutate_lines(rng: &mut Rng, lines: &mut Vec<String>) {
    match rng.below(10) {
        0..=3 => {
            if let Some(i) = value_line(lines, rng) {
                let key = lines[i].split(" = ").next().unwrap_or("").to_owned();
                lines[i] = format!("{key} = {}", rng.pick(HOSTILE));
            }
        }
        4 | 5 => {
            if let Some(i) = value_line(lines, rng) {
                lines[i] = scale_numbers(rng, &lines[i]);
            }
        }
        6 if !lines.is_empty() => {
            let i = rng.below(lines.len());
            lines.remove(i);
        }
        7 if !lines.is_empty() => {
            let i = rng.below(lines.len());
            let l = lines[i].clone();
            lines.insert(i, l);
        }
        8 => {
            let i = rng.below(lines.len() + 1);
            lines.insert(i, format!("{} = {}", rng.pick(EXTRA_KEYS), rng.pick(HOSTILE)));
        }
        _ => {
            let i = rng.below(lines.len() + 1);
            let header = *rng.pick(&[
                "[[initial.momentum]]\nprofile = \"tophat\"\nlower = [0.0]\nupper = [1e300]\namplitude = [1e300]",
                "[[initial.peakons]]\nposition = [1.0]\nheight = 1e308",
                "[[output.loops]]\ncenter = [0.5, 0.5]\nradius = 1e9\npoints = 100000",
                "[[initial.density]]\nprofile = \"step\"\nleft = 1.0\nright = -1.0\nposition = [0.5]",
                "[sweep]\nresult = \"energy-drift\"",
                "[model]\nname = \"epdiff-h1\"",
                "[time]\nt_end = 1e300",
            ]);
            lines.insert(i, header.to_owned());
        }
    }
}

/// Every number on the line multiplied by a random power of ten (sign flipped sometimes).
fn scale_numbers(rng: &mut Rng, line: &str) -> String {
    let (key, value) = line.split_once(" = ").unwrap_or((line, ""));
    let exp = if rng.chance(0.5) { rng.below(5) as i32 - 2 } else { rng.below(601) as i32 - 300 };
    let sign = if rng.chance(0.25) { -1.0 } else { 1.0 };
    let mut out = String::new();
    for tok in value.split_inclusive([',', '[', ']', ' ']) {
        let (num, sep) = tok.split_at(tok.trim_end_matches([',', '[', ']', ' ']).len());
        match num.parse::<f64>() {
            Ok(x) => {
                let y = sign * x * 10f64.powi(exp);
                if num.contains('.') || num.contains('e') || !y.is_finite() || y.abs() > 9e18 {
                    out.push_str(&format!("{y:e}"));
                } else {
                    out.push_str(&format!("{}", y.round() as i64));
                }
            }
            Err(_) => out.push_str(num),
        }
        out.push_str(sep);
    }
    format!("{key} = {out}")
}

/// Byte-level damage: a flipped or inserted character, or truncation.
fn mutate_bytes(rng: &mut Rng, text: &str) -> String {
    let mut b = text.as_bytes().to_vec();
    match rng.below(3) {
        0 if !b.is_empty() => {
            let i = rng.below(b.len());
            b[i] = *rng.pick(b"[]{}=\"'.,#\n\\0x");
        }
        1 => {
            let i = rng.below(b.len() + 1);
            b.insert(i, *rng.pick(b"[]{}=\"'.,#\n\x00\xff"));
        }
        _ => b.truncate(rng.below(b.len() + 1)),
    }
    String::from_utf8_lossy(&b).into_owned()
}

/// An NPY (version 1.0) file: the header dictionary padded to 64 bytes, then `payload`.
pub fn npy_bytes(descr: &str, fortran: bool, shape: &str, payload: &[u8]) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len().min(u16::MAX as usize) as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(payload);
    out
}

fn f64_payload(xs: &[f64]) -> Vec<u8> {
    xs.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The three particle files of the file-based base scene (n particles on [0, 4)), one of
/// them damaged. Returns (q, p, m) bytes.
pub fn mutate_npy(rng: &mut Rng) -> [Vec<u8>; 3] {
    let n = 1 + rng.below(40);
    let q: Vec<f64> = (0..n).map(|i| 4.0 * (i as f64 + 0.5) / n as f64).collect();
    let p: Vec<f64> = (0..n).map(|i| 0.01 * (i as f64).sin()).collect();
    let m: Vec<f64> = vec![4.0 / n as f64; n];
    let mut files = [q, p, m];
    let which = rng.below(3);
    let mut data = files[which].clone();
    // Value damage (shape kept).
    if rng.chance(0.3) && !data.is_empty() {
        let i = rng.below(data.len());
        data[i] = *rng.pick(&[f64::NAN, f64::INFINITY, -1.0, 1e300, -1e300, 5e-324, 4.0, -4.0, 1e17]);
    }
    let mut shape = format!("({n},)");
    let mut descr = "<f8".to_owned();
    let mut fortran = false;
    let mut payload = f64_payload(&data);
    match rng.below(9) {
        0 => {
            shape = rng
                .pick(&[
                    "()",
                    "(0,)",
                    "(-1,)",
                    "(268435456,)",
                    "(1, 1, 1)",
                    "(n,)",
                    "(18446744073709551615,)",
                    "(4294967296, 4294967296)",
                ])
                .to_string()
        }
        1 => shape = format!("({},)", n + 1 + rng.below(5)),
        2 => {
            descr =
                rng.pick(&["<f4", ">f8", "<i8", "|b1", "O", "<c16", "<U3", "|V8", "f8", "<f16"]).to_string()
        }
        3 => fortran = true,
        4 => payload.truncate(rng.below(payload.len() + 1)),
        5 => payload.extend(std::iter::repeat(0xAB).take(1 + rng.below(20))),
        _ => {}
    }
    let mut bytes = npy_bytes(&descr, fortran, &shape, &payload);
    match rng.below(8) {
        0 => {
            let i = rng.below(bytes.len().min(80));
            bytes[i] ^= 1 << rng.below(8);
        }
        1 => bytes[6] = *rng.pick(&[0u8, 2, 3, 9, 255]),
        2 => {
            bytes[8] = rng.next() as u8;
            bytes[9] = rng.next() as u8;
        }
        3 => bytes.truncate(rng.below(bytes.len() + 1)),
        _ => {}
    }
    let mut out: [Vec<u8>; 3] = Default::default();
    for (k, f) in files.iter_mut().enumerate() {
        out[k] = if k == which {
            bytes.clone()
        } else {
            npy_bytes("<f8", false, &format!("({n},)"), &f64_payload(f))
        };
    }
    out
}
