//! yana's figures, drawn with `plotters` into an RGB buffer and written as PNG: learning
//! curves and the bench's scaling plot ([`line_chart`]), trajectory panels (Figures 8–10 of
//! the paper, [`trajectories`]). Every figure has a title, labelled axes with units and ticks,
//! and a legend; the text is set in DejaVu Sans, embedded in the binary
//! (`launcher/assets/DejaVuSans.ttf`, registered with plotters at first use), so that drawing
//! needs no system font and no fontconfig.

pub mod figure;
mod legend;
pub mod line_chart;
pub mod trajectories;
#[cfg(test)]
mod test_png;

pub use line_chart::{LineChart, Series, line_chart};
pub use trajectories::trajectory_figure;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// Robot and series colours, in order: the ten of matplotlib's `tab10`, red, green, blue and
/// orange first (the robots' order of the earlier figures), grey last (so that no robot of
/// the 8-robot scenarios is grey, the colour of machinery and walkers).
pub const COLOURS: [Rgb; 10] = [
    [214, 39, 40], [44, 160, 44], [31, 119, 180], [255, 127, 14], [148, 103, 189], [23, 190, 207], [140, 86, 75], [227, 119, 194], [188, 189, 34], [127, 127, 127],
];

/// The colour of the `i`-th robot or series (the palette repeats after ten).
pub fn colour(i: usize) -> Rgb {
    COLOURS[i % COLOURS.len()]
}
