//! Test helper: a PNG read back with the `png` crate, and counts of its pixels.

use std::path::{Path, PathBuf};

/// A decoded 8-bit RGB image.
pub(crate) struct Png {
    /// Width, pixels.
    pub w: u32,
    /// Height, pixels.
    pub h: u32,
    px: Vec<u8>,
}

impl Png {
    /// Decodes `path`, which must be an 8-bit RGB PNG.
    pub(crate) fn read(path: &Path) -> Self {
        let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().expect("a PNG header");
        let mut px = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut px).expect("a PNG frame");
        assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgb, png::BitDepth::Eight));
        px.truncate(info.buffer_size());
        Self { w: info.width, h: info.height, px }
    }

    /// The pixel at (x, y).
    pub(crate) fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.w as usize + x as usize) * 3;
        [self.px[i], self.px[i + 1], self.px[i + 2]]
    }

    /// Pixels for which `f` holds.
    pub(crate) fn count(&self, f: impl Fn([u8; 3]) -> bool) -> usize {
        self.px.chunks_exact(3).filter(|p| f([p[0], p[1], p[2]])).count()
    }

    /// Dark pixels (text, axes: every channel below 100) in the rows `rows`.
    pub(crate) fn dark_in_rows(&self, rows: std::ops::Range<u32>) -> usize {
        rows.flat_map(|y| (0..self.w).map(move |x| (x, y))).filter(|&(x, y)| self.at(x, y).iter().all(|&c| c < 100)).count()
    }
}

/// A fresh PNG path in the temporary directory for test `name`.
pub(crate) fn temp_png(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("yana-plot-{name}-{}.png", std::process::id()))
}
