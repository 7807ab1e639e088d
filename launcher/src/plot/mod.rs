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

/// Robot and series colours, in order: matplotlib's `tab10` but its grey, red, green, blue and
/// orange first (the robots' order of the earlier figures), then three darker ones, so that
/// every robot of a scene ([`yana_shared::MAX_AGENTS`], 12) has its own colour and none is
/// grey, the colour of machinery and walkers.
pub const COLOURS: [Rgb; 12] = [
    [214, 39, 40], [44, 160, 44], [31, 119, 180], [255, 127, 14], [148, 103, 189], [23, 190, 207], [140, 86, 75], [227, 119, 194], [188, 189, 34],
    [0, 0, 128], [128, 0, 0], [0, 100, 100],
];

/// The colour of the `i`-th robot or series (the palette repeats after twelve).
pub fn colour(i: usize) -> Rgb {
    COLOURS[i % COLOURS.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_robot_of_a_full_scene_has_its_own_colour_and_none_is_grey() {
        let robots: Vec<Rgb> = (0..yana_shared::MAX_AGENTS).map(colour).collect();
        for (i, c) in robots.iter().enumerate() {
            assert!(!(c[0] == c[1] && c[1] == c[2]), "robot {i} is grey, as machinery and walkers are");
            assert!(!robots[..i].contains(c), "robot {i} has an earlier robot's colour");
        }
    }
}
