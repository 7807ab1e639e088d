//! One figure: a white RGB buffer that plotters draws on (its bitmap backend, text in the
//! embedded font), encoded as an 8-bit RGB PNG by the `png` crate and written atomically.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use super::Rgb;

/// The family name every text of the figures asks for; the embedded font is registered
/// under it, so no other font is ever looked up.
pub(crate) const FONT: &str = "sans-serif";

/// DejaVu Sans 2.37, Bitstream Vera licence (`launcher/assets/LICENSE-DejaVu.txt`).
const DEJAVU_SANS: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The drawing area of a figure, in pixels from its top left corner.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// What drawing on a figure's area can fail with (plotters' error of the bitmap backend).
pub type DrawError = DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

/// Why a figure was not written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The embedded font did not parse (a broken build, not bad input).
    #[error("cannot draw {path}: the embedded font does not parse")]
    Font {
        /// The figure.
        path: PathBuf,
    },
    /// Plotters refused to draw (its message).
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The figure.
        path: PathBuf,
        /// Plotters' error.
        message: String,
    },
    /// The pixels could not be encoded.
    #[error("cannot encode {path} as PNG: {source}")]
    Encode {
        /// The figure.
        path: PathBuf,
        /// The encoder's error.
        #[source]
        source: png::EncodingError,
    },
    /// The file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The figure.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// Registers the embedded font with plotters, once per process; whether it parsed.
fn font_registered() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU_SANS).is_ok())
}

/// Draws a `w` × `h` figure with `draw` (on a white area) and writes it to `path` as PNG.
pub fn render(path: &Path, (w, h): (u32, u32), draw: impl FnOnce(&Area) -> Result<(), DrawError>) -> Result<(), PlotError> {
    if !font_registered() {
        return Err(PlotError::Font { path: path.into() });
    }
    let mut px = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut px, (w, h)).into_drawing_area();
        draw(&root).and_then(|()| root.present()).map_err(|e| PlotError::Draw { path: path.into(), message: e.to_string() })?;
    }
    let bytes = encode_png(&px, w, h).map_err(|source| PlotError::Encode { path: path.into(), source })?;
    yana_shared::run::write_atomic(path, &bytes).map_err(|source| PlotError::Write { path: path.into(), source })
}

/// What `f` finds out about text sizes (on a 1 × 1 area that is never written), to size the
/// figure `path` before drawing it.
pub(crate) fn measure<T>(path: &Path, f: impl FnOnce(&Area) -> Result<T, DrawError>) -> Result<T, PlotError> {
    if !font_registered() {
        return Err(PlotError::Font { path: path.into() });
    }
    let mut px = [255u8; 3];
    let area = BitMapBackend::with_buffer(&mut px, (1, 1)).into_drawing_area();
    f(&area).map_err(|e| PlotError::Draw { path: path.into(), message: e.to_string() })
}

/// 8-bit RGB PNG bytes of a `w` × `h` buffer.
fn encode_png(px: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::High);
    let mut wr = enc.write_header()?;
    wr.write_image_data(px)?;
    wr.finish()?;
    Ok(bytes)
}

/// Plotters' colour of an [`Rgb`].
pub(crate) fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Text in the embedded font, `size` pixels, black.
pub(crate) fn text(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).color(&BLACK)
}

/// Text centred on its anchor horizontally, hanging from it.
pub(crate) fn centred(size: f64) -> TextStyle<'static> {
    text(size).pos(Pos::new(HPos::Center, VPos::Top))
}

/// A figure title in the top `height` pixels of `area`, centred; the area below it.
pub(crate) fn titled<'a>(area: &Area<'a>, title: &str, size: f64, height: u32) -> Result<Area<'a>, DrawError> {
    let (w, _) = area.dim_in_pixel();
    area.draw(&Text::new(title.to_string(), (w as i32 / 2, (height as i32 - size as i32) / 2), centred(size)))?;
    Ok(area.margin(height, 0, 0, 0))
}

/// A tick's value as written: at most 6 decimals, no trailing zeros (`1`, `0.25`).
pub(crate) fn tick(v: &f64) -> String {
    format!("{}", (v * 1e6).round() / 1e6 + 0.0)
}
