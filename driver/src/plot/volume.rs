//! 2D views of a 3D grid field for the map plots: mid-plane slices and maximum-intensity
//! projections. A field of `n = (n0, n1, n2)` nodes is stored axis 2 fastest,
//! `v[(i0 n1 + i1) n2 + i2]`; a view keeps two axes `a < b` and is stored axis `b` fastest,
//! as [`super::maps::Maps`] draws it (axis `a` across, axis `b` up).

/// The axis names.
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// A view of a 3D field: across the axis normal to the plane `normal`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// The plane through the box centre normal to this axis: node `n / 2`, at `L / 2`.
    MidPlane(usize),
    /// The maximum over this axis.
    MaxProjection(usize),
}

impl View {
    /// The two axes kept, `(across, up)`.
    pub fn axes(self) -> (usize, usize) {
        let normal = match self {
            View::MidPlane(a) | View::MaxProjection(a) => a,
        };
        match normal {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        }
    }

    /// The view's values: `n[a] × n[b]` with axis `b` fastest.
    pub fn apply(self, v: &[f64], n: [usize; 3]) -> Vec<f64> {
        let (a, b) = self.axes();
        let at = |i: [usize; 3]| v.get((i[0] * n[1] + i[1]) * n[2] + i[2]).copied().unwrap_or(f64::NAN);
        let mut out = Vec::with_capacity(n[a] * n[b]);
        for ia in 0..n[a] {
            for ib in 0..n[b] {
                let mut i = [0usize; 3];
                i[a] = ia;
                i[b] = ib;
                let x = match self {
                    View::MidPlane(c) => {
                        i[c] = n[c] / 2;
                        at(i)
                    }
                    // NaN-propagating maximum: a NaN anywhere on the ray shows grey.
                    View::MaxProjection(c) => (0..n[c]).fold(f64::NEG_INFINITY, |m, k| {
                        i[c] = k;
                        let x = at(i);
                        if x.is_nan() || m.is_nan() {
                            f64::NAN
                        } else {
                            m.max(x)
                        }
                    }),
                };
                out.push(x);
            }
        }
        out
    }

    /// The words of a title: "mid-plane z = 1.6" or "maximum over z".
    pub fn describe(self, length: [f64; 3], number: impl Fn(f64) -> String) -> String {
        match self {
            View::MidPlane(c) => format!("mid-plane {} = {}", AXES[c], number(0.5 * length[c])),
            View::MaxProjection(c) => format!("maximum over {}", AXES[c]),
        }
    }

    /// The file name's suffix: `""` (the x–y mid-plane, the figure a 2D scene has), `"_xz"`,
    /// `"_yz"`, `"_max_z"`.
    pub fn suffix(self) -> String {
        match self {
            View::MidPlane(2) => String::new(),
            View::MidPlane(_) => {
                let (a, b) = self.axes();
                format!("_{}{}", AXES[a], AXES[b])
            }
            View::MaxProjection(c) => format!("_max_{}", AXES[c]),
        }
    }
}

/// The views drawn for a 3D map plot: the three mid-planes and the projection along z.
pub const VIEWS: [View; 4] =
    [View::MidPlane(2), View::MidPlane(1), View::MidPlane(0), View::MaxProjection(2)];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slices_and_projections_pick_the_right_nodes() {
        let n = [2, 3, 4];
        // v = 100 i0 + 10 i1 + i2.
        let v: Vec<f64> = (0..24).map(|k| (100 * (k / 12) + 10 * ((k / 4) % 3) + k % 4) as f64).collect();
        // z mid-plane (i2 = 2): x across, y up, y fastest.
        assert_eq!(View::MidPlane(2).apply(&v, n), vec![2.0, 12.0, 22.0, 102.0, 112.0, 122.0]);
        // y mid-plane (i1 = 1): x across, z up.
        assert_eq!(View::MidPlane(1).apply(&v, n), vec![10.0, 11.0, 12.0, 13.0, 110.0, 111.0, 112.0, 113.0]);
        // x mid-plane (i0 = 1): y across, z up.
        assert_eq!(View::MidPlane(0).apply(&v, n)[..4], [100.0, 101.0, 102.0, 103.0]);
        assert_eq!(View::MaxProjection(2).apply(&v, n), vec![3.0, 13.0, 23.0, 103.0, 113.0, 123.0]);
        let mut bad = v.clone();
        bad[5] = f64::NAN; // (0, 1, 1)
        assert!(View::MaxProjection(2).apply(&bad, n)[1].is_nan());
        assert_eq!(View::MaxProjection(2).apply(&bad, n)[0], 3.0);
        assert_eq!(View::MidPlane(1).suffix(), "_xz");
        assert_eq!(View::MaxProjection(2).suffix(), "_max_z");
    }
}
