//! A figure's legend, drawn in a column of its own beside the data (so it never hides any):
//! one row per entry, a swatch drawn the way the data is, then its label.

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::Rgb;
use super::figure::{Area, DrawError, rgb, text};

/// How an entry's swatch is drawn.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Swatch {
    /// A line, solid or dashed.
    Line {
        /// Its colour.
        colour: Rgb,
        /// Pixels.
        width: u32,
        /// Dashed.
        dashed: bool,
    },
    /// A line over a light band (a mean and its range), the line solid or dashed as the
    /// series draws it.
    Band {
        /// Its colour.
        colour: Rgb,
        /// Dashed.
        dashed: bool,
    },
    /// A hollow circle (a start).
    Ring(Rgb),
    /// A filled triangle (a goal).
    Triangle(Rgb),
    /// A cross (a collision).
    Cross(Rgb),
    /// A hollow square (where a robot that timed out was at the step limit).
    Stop(Rgb),
    /// A filled square with an outline (an obstacle).
    Square {
        /// Fill.
        fill: Rgb,
        /// Outline.
        edge: Rgb,
    },
    /// A dashed line ending in a filled shape (a machine's or walker's track and where it
    /// ended): a square when `square`, else a disc.
    Track {
        /// Line and fill colour.
        colour: Rgb,
        /// Pixels.
        width: u32,
        /// A square (machinery) or a disc (walkers).
        square: bool,
    },
}

/// One row of a legend.
#[derive(Clone, Debug)]
pub(crate) struct Entry {
    /// The text.
    pub label: String,
    /// What it stands for.
    pub swatch: Swatch,
}

/// Text size of the legend, pixels.
const TEXT: f64 = 15.0;
/// Height of a row, pixels.
const ROW: i32 = 24;
/// Width of a swatch, pixels.
const SWATCH: i32 = 34;
/// Padding inside the frame, pixels.
const PAD: i32 = 10;

/// The width a legend of `entries` takes, pixels.
pub(crate) fn width(area: &Area, entries: &[Entry]) -> Result<u32, DrawError> {
    let mut widest = 0;
    for e in entries {
        widest = widest.max(area.estimate_text_size(&e.label, &text(TEXT))?.0);
    }
    Ok(widest + (SWATCH + 3 * PAD) as u32)
}

/// The height a legend of `entries` takes with its frame, pixels.
pub(crate) fn height(entries: &[Entry]) -> u32 {
    (entries.len() as i32 * ROW + PAD + 1) as u32
}

/// Draws `entries` from the top of `area`, framed.
pub(crate) fn draw(area: &Area, entries: &[Entry]) -> Result<(), DrawError> {
    let (w, _) = area.dim_in_pixel();
    let h = height(entries) as i32 - 1;
    area.draw(&Rectangle::new([(0, 0), (w as i32 - 1, h)], rgb([170, 170, 170]).stroke_width(1)))?;
    let label = text(TEXT).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, e) in entries.iter().enumerate() {
        let y = PAD / 2 + i as i32 * ROW + ROW / 2;
        swatch(area, e.swatch, PAD, y)?;
        area.draw(&Text::new(e.label.clone(), (2 * PAD + SWATCH, y), label.clone()))?;
    }
    Ok(())
}

/// One swatch with its left edge at `x`, centred on `y`.
fn swatch(area: &Area, s: Swatch, x: i32, y: i32) -> Result<(), DrawError> {
    let (l, r, mid) = (x, x + SWATCH, x + SWATCH / 2);
    match s {
        Swatch::Line { colour, width, dashed } => line(area, colour, width, dashed, (l, y), (r, y)),
        Swatch::Band { colour, dashed } => {
            area.draw(&Rectangle::new([(l, y - 7), (r, y + 7)], rgb(colour).mix(0.2).filled()))?;
            line(area, colour, 2, dashed, (l, y), (r, y))
        }
        Swatch::Ring(colour) => area.draw(&Circle::new((mid, y), 7, rgb(colour).stroke_width(2))),
        Swatch::Triangle(colour) => area.draw(&TriangleMarker::new((mid, y), 7, rgb(colour).filled())),
        Swatch::Cross(colour) => area.draw(&Cross::new((mid, y), 6, rgb(colour).stroke_width(3))),
        Swatch::Stop(colour) => stop_marker(area, (mid, y), colour),
        Swatch::Square { fill, edge } => {
            area.draw(&Rectangle::new([(mid - 8, y - 8), (mid + 8, y + 8)], rgb(fill).filled()))?;
            area.draw(&Rectangle::new([(mid - 8, y - 8), (mid + 8, y + 8)], rgb(edge).stroke_width(1)))
        }
        Swatch::Track { colour, width, square } => {
            line(area, colour, width, true, (l, y), (r - 8, y))?;
            if square {
                area.draw(&Rectangle::new([(r - 12, y - 6), (r, y + 6)], rgb(colour).mix(0.6).filled()))
            } else {
                area.draw(&Circle::new((r - 6, y), 6, rgb(colour).filled()))
            }
        }
    }
}

/// Half the side of a [`Swatch::Stop`] square, pixels.
const STOP_HALF: i32 = 5;

/// A [`Swatch::Stop`] square centred on `at` (a pixel of a legend, a point of a chart): white
/// inside, so that the line it ends does not run through it.
pub(crate) fn stop_marker<'a, CT>(area: &DrawingArea<BitMapBackend<'a>, CT>, at: CT::From, colour: Rgb) -> Result<(), DrawError>
where
    CT: CoordTranslate,
    CT::From: Clone,
{
    let corners = [(-STOP_HALF, -STOP_HALF), (STOP_HALF, STOP_HALF)];
    area.draw(&(EmptyElement::at(at.clone()) + Rectangle::new(corners, WHITE.filled())))?;
    area.draw(&(EmptyElement::at(at) + Rectangle::new(corners, rgb(colour).stroke_width(2))))
}

/// A line between two pixels, dashed (6 on, 4 off) or solid.
fn line(area: &Area, colour: Rgb, width: u32, dashed: bool, a: (i32, i32), b: (i32, i32)) -> Result<(), DrawError> {
    let style = rgb(colour).stroke_width(width);
    if dashed {
        area.draw(&DashedPathElement::new(vec![a, b], 6, 4, style))
    } else {
        area.draw(&PathElement::new(vec![a, b], style))
    }
}
