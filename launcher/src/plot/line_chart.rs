//! A line chart: title, axes with their names, units and ticks, one line per series (solid
//! or dashed, optionally with markers, a min–max band and the value written at each point),
//! and a legend in a column of its own at the right.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

use super::Rgb;
use super::figure::{Area, DrawError, PlotError, render, rgb, text, tick, titled};
use super::legend::{self, Entry, Swatch};

/// One line of a [`LineChart`].
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Its legend entry.
    pub name: String,
    /// Its colour.
    pub colour: Rgb,
    /// The points (x, y), in drawing order.
    pub points: Vec<(f64, f64)>,
    /// A band drawn under the line, (x, low, high) in x order; empty for none.
    pub band: Vec<(f64, f64, f64)>,
    /// Dashed rather than solid (a reference line).
    pub dashed: bool,
    /// A disc at each point.
    pub markers: bool,
    /// Text written beside each point (one per point; an empty one writes nothing); empty for
    /// none.
    pub point_labels: Vec<String>,
}

impl Series {
    /// A solid line named `name`, with no markers, band or labels.
    pub fn line(name: impl Into<String>, colour: Rgb, points: Vec<(f64, f64)>) -> Self {
        Self { name: name.into(), colour, points, ..Default::default() }
    }
}

/// What a line chart shows.
#[derive(Clone, Debug)]
pub struct LineChart {
    /// The title, above the chart.
    pub title: String,
    /// The x axis's name and unit.
    pub x_label: String,
    /// The y axis's name and unit.
    pub y_label: String,
    /// The x range; `None`: from the smaller of 0 and the least x to the greatest.
    pub x_range: Option<(f64, f64)>,
    /// The y range.
    pub y_range: (f64, f64),
    /// At most this many ticks on the x axis (plotters picks round values).
    pub x_ticks: usize,
    /// The lines, drawn in order (the last on top).
    pub series: Vec<Series>,
}

/// Width and height of a line chart, pixels.
pub const SIZE: (u32, u32) = (960, 540);

/// Draws `chart` into a [`SIZE`] PNG at `path`.
pub fn line_chart(path: &Path, chart: &LineChart) -> Result<(), PlotError> {
    render(path, SIZE, |root| draw(root, chart))
}

fn draw(root: &Area, chart: &LineChart) -> Result<(), DrawError> {
    root.fill(&WHITE)?;
    let body = titled(root, &chart.title, 22.0, 44)?;
    let entries: Vec<Entry> = chart
        .series
        .iter()
        .map(|s| Entry {
            label: s.name.clone(),
            swatch: if s.band.is_empty() { Swatch::Line { colour: s.colour, width: 2, dashed: s.dashed } } else { Swatch::Band { colour: s.colour, dashed: s.dashed } },
        })
        .collect();
    let (w, _) = body.dim_in_pixel();
    let legend_w = legend::width(&body, &entries)?;
    let (plot_area, legend_area) = body.split_horizontally(w.saturating_sub(legend_w + 14));
    legend::draw(&legend_area.margin(18, 0, 0, 14), &entries)?;

    let xs = || chart.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (x0, x1) = chart.x_range.unwrap_or_else(|| {
        let hi = xs().fold(f64::NEG_INFINITY, f64::max);
        let lo = xs().fold(hi, f64::min).min(0.0);
        if hi.is_finite() && hi > lo { (lo, hi) } else { (0.0, 1.0) }
    });
    let (y0, y1) = chart.y_range;
    let mut c = ChartBuilder::on(&plot_area)
        .margin_left(10)
        .margin_right(10)
        .margin_top(10)
        .margin_bottom(6)
        .x_label_area_size(52)
        .y_label_area_size(66)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    c.configure_mesh()
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .x_labels(chart.x_ticks)
        .y_labels(11)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(text(14.0))
        .axis_desc_style(text(16.0))
        .bold_line_style(rgb([222, 222, 222]))
        .max_light_lines(0)
        .draw()?;
    for s in chart.series.iter().filter(|s| !s.band.is_empty()) {
        let outline: Vec<(f64, f64)> = s.band.iter().map(|b| (b.0, b.2)).chain(s.band.iter().rev().map(|b| (b.0, b.1))).collect();
        c.draw_series(std::iter::once(Polygon::new(outline, rgb(s.colour).mix(0.18).filled())))?;
    }
    for s in &chart.series {
        let style = rgb(s.colour).stroke_width(2);
        if s.dashed {
            c.draw_series(DashedLineSeries::new(s.points.clone(), 8, 6, style))?;
        } else {
            c.draw_series(LineSeries::new(s.points.clone(), style))?;
        }
        if s.markers {
            c.draw_series(s.points.iter().map(|&p| Circle::new(p, 4, rgb(s.colour).filled())))?;
        }
    }
    let labels: Vec<((f64, f64), &str)> = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied().zip(s.point_labels.iter().map(String::as_str)))
        .filter(|(_, t)| !t.is_empty())
        .collect();
    point_labels(&c.plotting_area().strip_coord_spec(), &labels.iter().map(|&(p, t)| (c.backend_coord(&p), t)).collect::<Vec<_>>())
}

/// Writes each text beside its point (pixels of the figure): the first of right, left, above
/// right, below right, above left, below left of the point where it overlaps no text written
/// before, else right.
fn point_labels(area: &Area, labels: &[((i32, i32), &str)]) -> Result<(), DrawError> {
    let style = text(14.0).pos(Pos::new(HPos::Left, VPos::Top));
    let origin = area.get_base_pixel();
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    for &((px, py), t) in labels {
        let (tw, th) = area.estimate_text_size(t, &style)?;
        let (tw, th) = (tw as i32, th as i32);
        let (px, py) = (px - origin.0, py - origin.1);
        let candidates = [(px + 8, py - th / 2), (px - 8 - tw, py - th / 2), (px + 6, py - th - 6), (px + 6, py + 6), (px - 6 - tw, py - th - 6), (px - 6 - tw, py + 6)];
        let free = |&(x, y): &(i32, i32)| placed.iter().all(|&(a, b, c, d)| x + tw < a || x > c || y + th < b || y > d);
        let (x, y) = candidates.iter().copied().find(free).unwrap_or(candidates[0]);
        area.draw(&Rectangle::new([(x - 2, y - 1), (x + tw + 2, y + th + 1)], WHITE.mix(0.85).filled()))?;
        area.draw(&Text::new(t.to_string(), (x, y), style.clone()))?;
        placed.push((x - 2, y - 1, x + tw + 2, y + th + 1));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_png::{Png, temp_png};

    #[test]
    fn a_line_chart_is_a_png_of_its_size_with_lines_a_band_and_text() {
        let path = temp_png("line-chart");
        let band: Vec<(f64, f64, f64)> = (0..=10).map(|e| (e as f64, 0.05 * e as f64, 0.05 * e as f64 + 0.3)).collect();
        let mean: Vec<(f64, f64)> = band.iter().map(|b| (b.0, (b.1 + b.2) / 2.0)).collect();
        let chart = LineChart {
            title: "Success rate per epoch".into(),
            x_label: "epoch".into(),
            y_label: "success rate".into(),
            x_range: None,
            y_range: (0.0, 1.0),
            x_ticks: 11,
            series: vec![
                Series { band, ..Series::line("YANA (3 seeds)", [31, 119, 180], mean) },
                Series { dashed: true, markers: true, point_labels: vec!["a".into(), "1.00×".into()], ..Series::line("ideal", [214, 39, 40], vec![(0.0, 0.0), (10.0, 1.0)]) },
            ],
        };
        line_chart(&path, &chart).expect("drawn");
        let png = Png::read(&path);
        assert_eq!((png.w, png.h), SIZE);
        assert!(png.count(|p| p != [255, 255, 255]) > 5_000, "not blank");
        assert!(png.dark_in_rows(0..44) > 100, "the title is written");
        assert!(png.count(|p| p == [31, 119, 180]) > 500, "the mean line is drawn in its colour");
        assert!(png.count(|p| p == [214, 39, 40]) > 200, "the dashed line is drawn in its colour");
        let band_px = png.count(|[r, g, b]| b > 200 && r > 180 && r < 250 && g > 200 && g < 250);
        assert!(band_px > 5_000, "the band is filled lightly: {band_px}");
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn ticks_are_written_without_trailing_zeros() {
        assert_eq!([tick(&1.0), tick(&0.25), tick(&0.30000000000000004), tick(&-0.0)], ["1", "0.25", "0.3", "0"]);
    }

    #[test]
    fn a_chart_in_a_missing_directory_is_written_and_an_unwritable_one_names_the_file() {
        let dir = std::env::temp_dir().join(format!("yana-plot-dir-{}", std::process::id()));
        let path = dir.join("deep").join("chart.png");
        let chart = LineChart { title: "t".into(), x_label: "x".into(), y_label: "y".into(), x_range: Some((0.0, 1.0)), y_range: (0.0, 1.0), x_ticks: 5, series: vec![] };
        line_chart(&path, &chart).expect("the directory is made");
        assert_eq!(Png::read(&path).w, SIZE.0);
        let blocked = path.join("under-a-file.png");
        let err = line_chart(&blocked, &chart).expect_err("a file is in the way").to_string();
        assert!(err.contains("under-a-file.png"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
