//! Minimal raster plots written as PNG: trajectory panels (Figures 8–10 of the paper) and
//! learning curves. No fonts: what each panel and colour means is said in the caption that
//! accompanies the file (RESULTS.md, BENCHMARKS.md).

use std::path::Path;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// Robot colours, in robot order (red, green, blue, orange, purple, cyan, brown, grey).
pub const ROBOT_COLOURS: [Rgb; 8] = [
    [214, 39, 40], [44, 160, 44], [31, 119, 180], [255, 127, 14], [148, 103, 189], [23, 190, 207], [140, 86, 75], [127, 127, 127],
];

/// An RGB image being drawn.
pub struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    /// A white canvas.
    pub fn new(w: usize, h: usize) -> Self {
        Self { w, h, px: vec![255; w * h * 3] }
    }

    /// Sets one pixel (ignored outside the canvas).
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let i = (y as usize * self.w + x as usize) * 3;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    /// A filled disc.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, c: Rgb) {
        let (x0, x1, y0, y1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64, (cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                if (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= r * r {
                    self.set(x, y, c);
                }
            }
        }
    }

    /// A ring of width about `t` pixels.
    pub fn ring(&mut self, cx: f64, cy: f64, r: f64, t: f64, c: Rgb) {
        let (x0, x1, y0, y1) = ((cx - r - t).floor() as i64, (cx + r + t).ceil() as i64, (cy - r - t).floor() as i64, (cy + r + t).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
                if (d - r).abs() <= t / 2.0 {
                    self.set(x, y, c);
                }
            }
        }
    }

    /// A line of width about `t` pixels.
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), t: f64, c: Rgb) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for i in 0..=n {
            let f = i as f64 / n as f64;
            let (x, y) = (x0 + f * (x1 - x0), y0 + f * (y1 - y0));
            if t <= 1.0 {
                self.set(x.round() as i64, y.round() as i64, c);
            } else {
                self.disc(x, y, t / 2.0, c);
            }
        }
    }

    /// An axis-aligned rectangle outline.
    pub fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb) {
        self.line((x0, y0), (x1, y0), 1.0, c);
        self.line((x1, y0), (x1, y1), 1.0, c);
        self.line((x1, y1), (x0, y1), 1.0, c);
        self.line((x0, y1), (x0, y0), 1.0, c);
    }

    /// Writes the canvas as an 8-bit RGB PNG.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let mut bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut bytes, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().map_err(std::io::Error::other)?;
            wr.write_image_data(&self.px).map_err(std::io::Error::other)?;
        }
        yana_shared::run::write_atomic(path, &bytes)
    }
}

/// Maps world coordinates of a square room onto a square panel of the canvas.
#[derive(Clone, Copy, Debug)]
pub struct Panel {
    /// Left pixel.
    pub x: f64,
    /// Top pixel.
    pub y: f64,
    /// Side in pixels.
    pub size: f64,
    /// Half side of the room in metres.
    pub half: f64,
}

impl Panel {
    /// The pixel of world point (wx, wy).
    pub fn px(&self, wx: f32, wy: f32) -> (f64, f64) {
        let s = self.size / (2.0 * self.half);
        (self.x + (wx as f64 + self.half) * s, self.y + (self.half - wy as f64) * s)
    }

    /// Pixels per metre.
    pub fn scale(&self) -> f64 {
        self.size / (2.0 * self.half)
    }

    /// The room's frame and a 1 m grid.
    pub fn frame(&self, c: &mut Canvas) {
        let n = (2.0 * self.half).round() as i64;
        for i in 0..=n {
            let v = -self.half + i as f64;
            let (a, b) = (self.px(v as f32, -self.half as f32), self.px(v as f32, self.half as f32));
            c.line(a, b, 1.0, [225, 225, 225]);
            let (a, b) = (self.px(-self.half as f32, v as f32), self.px(self.half as f32, v as f32));
            c.line(a, b, 1.0, [225, 225, 225]);
        }
        c.rect(self.x, self.y, self.x + self.size, self.y + self.size, [0, 0, 0]);
    }
}

/// A line chart of several series over a shared x range, y in [y_min, y_max], with light
/// horizontal grid lines at each tenth of the range.
pub fn line_chart(path: &Path, series: &[(Rgb, Vec<(f64, f64)>)], y_min: f64, y_max: f64) -> std::io::Result<()> {
    let (w, h, m) = (640usize, 400usize, 30.0);
    let mut c = Canvas::new(w, h);
    let x_max = series.iter().flat_map(|(_, s)| s.iter().map(|p| p.0)).fold(1.0f64, f64::max);
    let x_min = series.iter().flat_map(|(_, s)| s.iter().map(|p| p.0)).fold(x_max, f64::min).min(0.0);
    let map = |x: f64, y: f64| {
        (m + (x - x_min) / (x_max - x_min).max(1e-9) * (w as f64 - 2.0 * m), h as f64 - m - (y - y_min) / (y_max - y_min) * (h as f64 - 2.0 * m))
    };
    for i in 0..=10 {
        let y = y_min + (y_max - y_min) * i as f64 / 10.0;
        c.line(map(x_min, y), map(x_max, y), 1.0, [225, 225, 225]);
    }
    c.rect(m, m, w as f64 - m, h as f64 - m, [0, 0, 0]);
    for (colour, pts) in series {
        for pair in pts.windows(2) {
            c.line(map(pair[0].0, pair[0].1), map(pair[1].0, pair[1].1), 2.0, *colour);
        }
        for p in pts {
            let (x, y) = map(p.0, p.1);
            c.disc(x, y, 3.0, *colour);
        }
    }
    c.save(path)
}
