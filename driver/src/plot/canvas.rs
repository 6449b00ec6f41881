//! Figures and where they go: every figure is drawn twice, into an anti-aliased PNG and an
//! SVG beside it, each rendered to a temporary file and renamed into place (a killed run
//! leaves whole files or none).
//!
//! A figure is laid out in points ([`Figure::size`]); [`Px`] turns points into backend
//! pixels. The PNG is drawn at [`PNG_SCALE`]×[`SUPERSAMPLE`] pixels per point and box-filtered
//! down by [`SUPERSAMPLE`] (plotters' bitmap backend draws aliased lines; averaging the
//! samples anti-aliases them; very large figures get fewer samples); the SVG at
//! [`PNG_SCALE`] units per point, so both have the same layout, and its text stays `<text>`.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::{CliError, CliResult};

/// Output pixels (PNG) or user units (SVG) per point.
pub const PNG_SCALE: u32 = 2;
/// Samples per output pixel along each axis, averaged into one.
pub const SUPERSAMPLE: u32 = 3;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// The family every text uses: the bundled DejaVu Sans for the PNG; in the SVG the same
/// name is a CSS font list, so a viewer without DejaVu Sans falls back to its sans-serif.
pub const FAMILY: &str = "DejaVu Sans, sans-serif";

/// The bundled font under [`FAMILY`], for every style.
pub fn register_font() {
    REGISTER.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic, FontStyle::Oblique] {
            let _ = plotters::style::register_font(FAMILY, style, FONT);
        }
    });
}

pub type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// A plotters backend whose errors can be boxed (both of ours).
pub trait Backend: DrawingBackend<ErrorType: 'static> {}
impl<T: DrawingBackend<ErrorType: 'static>> Backend for T {}

/// Points to backend pixels, with the text styles and measures at that scale.
#[derive(Clone, Copy, Debug)]
pub struct Px(pub u32);

impl Px {
    /// `pt` points in pixels (rounded, at least 1 for a positive length).
    pub fn px(self, pt: f64) -> i32 {
        let v = (pt * self.0 as f64).round() as i32;
        if pt > 0.0 {
            v.max(1)
        } else {
            v
        }
    }
    pub fn upx(self, pt: f64) -> u32 {
        self.px(pt).max(0) as u32
    }
    /// The font at `pt` points.
    pub fn font(self, pt: f64) -> TextStyle<'static> {
        (FAMILY, (pt * self.0 as f64).max(1.0)).into_font().color(&BLACK)
    }
    /// Width in pixels of `text` at `pt` points.
    pub fn text_w(self, text: &str, pt: f64) -> i32 {
        let f = (FAMILY, (pt * self.0 as f64).max(1.0)).into_font();
        f.box_size(text).map_or_else(|_| self.px(0.6 * pt * text.chars().count() as f64), |(w, _)| w as i32)
    }
    /// The height in pixels of a line of text at `pt` points.
    pub fn text_h(self, pt: f64) -> i32 {
        self.px(1.2 * pt)
    }
}

/// Something drawn on a canvas of `size()` points.
pub trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>, px: Px) -> PlotResult;
}

/// Text anchored at `pos` (pixels of `area`).
pub fn text<DB: Backend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    style: &TextStyle,
    pos: (i32, i32),
    anchor: (HPos, VPos),
) -> PlotResult {
    area.draw_text(s, &style.pos(Pos::new(anchor.0, anchor.1)), pos)?;
    Ok(())
}

/// Write `fig` as `path` (a `.png`) and the `.svg` beside it; returns both.
pub fn save<F: Figure>(path: &Path, fig: &F) -> CliResult<Vec<PathBuf>> {
    register_font();
    let svg = path.with_extension("svg");
    atomic(path, |tmp| write_png(tmp, fig))?;
    atomic(&svg, |tmp| write_svg(tmp, fig))?;
    Ok(vec![path.to_path_buf(), svg])
}

/// Render into a temporary file beside `path` (same extension) then rename.
fn atomic(path: &Path, draw: impl FnOnce(&Path) -> PlotResult) -> CliResult<()> {
    crate::manifest::record(path)
        .map_err(|e| CliError::run(format!("cannot write {}: {e}", path.display())))?;
    let ext = path.extension().unwrap_or_default().to_string_lossy().into_owned();
    let tmp = path.with_file_name(format!(
        ".{}.tmp{}.{ext}",
        path.file_stem().unwrap_or_default().to_string_lossy(),
        std::process::id()
    ));
    draw(&tmp).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        CliError::run(format!("cannot render {}: {e}", path.display()))
    })?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        CliError::run(format!("cannot write {}: {e}", path.display()))
    })
}

/// The most pixels drawn for one PNG (supersampled), about 180 MB of RGB: a figure with
/// many panels is drawn with fewer samples, then at one pixel a point, rather than fail.
const MAX_PIXELS: u64 = 60_000_000;

/// (output pixels per point, samples per pixel) for a figure of `w × h` points, or None
/// when even one pixel a point would exceed [`MAX_PIXELS`].
fn png_scales(w: u32, h: u32) -> Option<(u32, u32)> {
    let area = w as u64 * h as u64;
    [(PNG_SCALE, SUPERSAMPLE), (PNG_SCALE, 2), (PNG_SCALE, 1), (1, 1)]
        .into_iter()
        .find(|&(o, s)| area * (o * s) as u64 * (o * s) as u64 <= MAX_PIXELS)
}

fn write_png<F: Figure>(tmp: &Path, fig: &F) -> PlotResult {
    let (w, h) = fig.size();
    let Some((o, ss)) = png_scales(w, h).filter(|_| w > 0 && h > 0) else {
        return Err(format!("figure of {w}×{h} points is too large to draw").into());
    };
    let (ow, oh) = (w * o, h * o);
    let (bw, bh) = (ow * ss, oh * ss);
    let mut big = vec![255u8; bw as usize * bh as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut big, (bw, bh)).into_drawing_area();
        root.fill(&WHITE)?;
        fig.draw(&root, Px(o * ss))?;
        root.present()?;
    }
    let small = if ss > 1 { downsample(&big, (bw, bh), ss) } else { big };
    let mut out = BitMapBackend::new(tmp, (ow, oh));
    out.blit_bitmap((0, 0), (ow, oh), &small)?;
    out.present()?;
    Ok(())
}

fn write_svg<F: Figure>(tmp: &Path, fig: &F) -> PlotResult {
    let (w, h) = fig.size();
    let root = SVGBackend::new(tmp, (w * PNG_SCALE, h * PNG_SCALE)).into_drawing_area();
    root.fill(&WHITE)?;
    fig.draw(&root, Px(PNG_SCALE))?;
    root.present()?;
    Ok(())
}

/// Average `f`×`f` blocks of an RGB image of `size` pixels.
pub fn downsample(src: &[u8], (w, h): (u32, u32), f: u32) -> Vec<u8> {
    let (ow, oh, f) = ((w / f) as usize, (h / f) as usize, f as usize);
    let w = w as usize;
    let mut out = vec![0u8; ow * oh * 3];
    let n = (f * f) as u32;
    for oy in 0..oh {
        for ox in 0..ow {
            let mut acc = [0u32; 3];
            for dy in 0..f {
                let row = ((oy * f + dy) * w + ox * f) * 3;
                for px in src[row..row + 3 * f].chunks_exact(3) {
                    acc[0] += px[0] as u32;
                    acc[1] += px[1] as u32;
                    acc[2] += px[2] as u32;
                }
            }
            let o = (oy * ow + ox) * 3;
            for c in 0..3 {
                out[o + c] = ((acc[c] + n / 2) / n) as u8;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downsample_averages_blocks() {
        // 2×2 image of one black and three white pixels → one pixel of 3/4 white.
        let src = [0, 0, 0, 255, 255, 255, 255, 255, 255, 255, 255, 255];
        assert_eq!(downsample(&src, (2, 2), 2), [191, 191, 191]);
    }

    #[test]
    fn large_figures_get_fewer_samples() {
        assert_eq!(png_scales(640, 400), Some((2, 3)));
        assert_eq!(png_scales(1300, 2600), Some((2, 2)));
        assert_eq!(png_scales(4000, 4000), Some((1, 1)));
        assert_eq!(png_scales(100_000, 100_000), None);
    }

    #[test]
    fn scaled_lengths() {
        assert_eq!(Px(6).px(1.5), 9);
        assert_eq!(Px(2).px(0.1), 1);
        assert_eq!(Px(2).px(0.0), 0);
    }
}
