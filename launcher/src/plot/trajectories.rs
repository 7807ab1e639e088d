//! Trajectory panels (Figures 8–10 of the paper): one panel per scenario, the paths of one
//! trial of it drawn over the room in metres, and one legend for the figure.
//!
//! In each panel: static obstacles filled; machinery as a dark grey dashed track with its
//! footprint where it ended, walkers as a light grey dashed track with their disc where they
//! ended; each robot's path in its colour ([`colour`]), its start a ring of the robot's
//! size, its goal a filled triangle, a black cross where it stopped if it collided, and a
//! hollow black square where it was at the step limit if it timed out.

use plotters::prelude::*;
use std::path::Path;
use yana_actor::sim::machinery::Footprint;
use yana_actor::sim::scenario::Scenario;
use yana_actor::sim::{Ending, ObstacleSpec};
use yana_actor::trial::Trial;

use super::figure::{Area, DrawError, PlotError, centred, measure, render, rgb, text, tick, titled};
use super::legend::{self, Entry, Swatch};
use super::{Rgb, colour};

/// Side of a panel's plotting area, pixels (the room is square, so are its metres).
const SIDE: u32 = 300;
/// Height of a panel's title, pixels.
const CAPTION: u32 = 30;
/// Width of the y axis's ticks and name, pixels.
const LABEL_Y: u32 = 52;
/// Height of the x axis's ticks and name, pixels.
const LABEL_X: u32 = 42;
/// Space right of a panel, pixels.
const RIGHT: u32 = 16;
/// Space below a panel, pixels.
const BOTTOM: u32 = 10;
/// Height of the figure's title, pixels.
const TITLE: u32 = 46;
/// Panels per row.
const COLUMNS: usize = 3;

/// Static obstacles.
const OBSTACLE: Rgb = [150, 135, 120];
/// Machinery: its track and footprint.
const MACHINERY: Rgb = [80, 80, 80];
/// Walkers: their tracks and discs.
const WALKER: Rgb = [160, 160, 160];
/// Markers that are the same for every robot (their legend entries).
const MARK: Rgb = [0, 0, 0];

/// Writes a figure of `panels` (a scenario and the trial to draw on it, left to right, top to
/// bottom, [`COLUMNS`] to a row) titled `title`; starts are drawn `robot_radius` metres
/// across.
pub fn trajectory_figure(path: &Path, title: &str, robot_radius: f32, panels: &[(&Scenario, &Trial)]) -> Result<(), PlotError> {
    let entries = legend_entries(panels);
    let legend_w = measure(path, |area| legend::width(area, &entries))?;
    let cols = panels.len().clamp(1, COLUMNS);
    let rows = panels.len().div_ceil(cols).max(1);
    let (cell_w, cell_h) = (LABEL_Y + SIDE + RIGHT, CAPTION + SIDE + LABEL_X + BOTTOM);
    // As tall as the panels, or as the legend where it is longer (a row per robot).
    let size = (cols as u32 * cell_w + legend_w + 30, (TITLE + rows as u32 * cell_h).max(TITLE + CAPTION + legend::height(&entries) + 10));
    render(path, size, |root| {
        root.fill(&WHITE)?;
        let body = titled(root, title, 20.0, TITLE)?;
        for (n, (sc, trial)) in panels.iter().enumerate() {
            let at = ((n % cols) as u32 * cell_w, (n / cols) as u32 * cell_h);
            panel(&body.clone().shrink(at, (cell_w, cell_h)), sc, trial, robot_radius)?;
        }
        legend::draw(&body.clone().shrink((cols as u32 * cell_w + 12, CAPTION), (legend_w, size.1 - TITLE - CAPTION)), &entries)
    })
}

/// The legend: a row per robot of the largest trial, the markers, and what the panels hold
/// besides (obstacles, machinery, walkers) where any does.
fn legend_entries(panels: &[(&Scenario, &Trial)]) -> Vec<Entry> {
    let robots = panels.iter().map(|(_, t)| t.paths.len()).max().unwrap_or(0);
    let mut entries: Vec<Entry> = (0..robots).map(|i| Entry { label: format!("robot {}", i + 1), swatch: Swatch::Line { colour: colour(i), width: 2, dashed: false } }).collect();
    entries.push(Entry { label: "start".into(), swatch: Swatch::Ring(MARK) });
    entries.push(Entry { label: "goal".into(), swatch: Swatch::Triangle(MARK) });
    entries.push(Entry { label: "collision (where it stopped)".into(), swatch: Swatch::Cross(MARK) });
    if panels.iter().any(|(_, t)| t.endings.contains(&Ending::Timeout)) {
        entries.push(Entry { label: "timed out (where it was at the step limit)".into(), swatch: Swatch::Stop(MARK) });
    }
    if panels.iter().any(|(s, _)| !s.obstacles.is_empty()) {
        entries.push(Entry { label: "obstacle".into(), swatch: Swatch::Square { fill: OBSTACLE, edge: OBSTACLE } });
    }
    let strangers = |machinery: bool| panels.iter().any(|(_, t)| t.stranger_paths.iter().any(|s| s.machinery == machinery));
    if strangers(true) {
        entries.push(Entry { label: "machinery: track, last pose".into(), swatch: Swatch::Track { colour: MACHINERY, width: 2, square: true } });
    }
    if strangers(false) {
        entries.push(Entry { label: "walker: track, last position".into(), swatch: Swatch::Track { colour: WALKER, width: 1, square: false } });
    }
    entries
}

/// `(x, y)` of a point in metres, as plotters takes it.
fn xy(p: [f32; 2]) -> (f64, f64) {
    (p[0] as f64, p[1] as f64)
}

/// The outline of a disc, metres.
fn disc(c: [f32; 2], r: f32) -> Vec<(f64, f64)> {
    (0..40).map(|k| std::f32::consts::TAU * k as f32 / 40.0).map(|a| xy([c[0] + r * a.cos(), c[1] + r * a.sin()])).collect()
}

/// The outline of a box of half extents `half` turned by `angle` radians, metres.
fn rotated_box(c: [f32; 2], half: [f32; 2], angle: f32) -> Vec<(f64, f64)> {
    let (s, co) = angle.sin_cos();
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|&(a, b)| {
            let (u, v) = (a * half[0], b * half[1]);
            xy([c[0] + co * u - s * v, c[1] + s * u + co * v])
        })
        .collect()
}

/// A machine's heading at the end of its track: the direction of its last move, or of its
/// route's first leg if it never moved.
fn last_heading(points: &[[f32; 2]], route: Option<&[[f32; 2]]>) -> f32 {
    let last = points.last().copied().unwrap_or([0.0, 0.0]);
    let moved = points.iter().rev().find(|p| (p[0] - last[0]).hypot(p[1] - last[1]) > 1e-3);
    match (moved, route) {
        (Some(p), _) => (last[1] - p[1]).atan2(last[0] - p[0]),
        (None, Some([a, b, ..])) => (b[1] - a[1]).atan2(b[0] - a[0]),
        _ => 0.0,
    }
}

/// One panel: the scenario's name, the room in metres with a tick every metre, and the trial.
fn panel(cell: &Area, sc: &Scenario, trial: &Trial, robot_radius: f32) -> Result<(), DrawError> {
    cell.draw(&Text::new(sc.name.clone(), ((LABEL_Y + SIDE / 2) as i32, 6), centred(16.0)))?;
    let half = sc.room_size as f64 / 2.0;
    let plot_area = cell.margin(CAPTION, BOTTOM, 0, RIGHT);
    let mut c = ChartBuilder::on(&plot_area)
        .x_label_area_size(LABEL_X)
        .y_label_area_size(LABEL_Y)
        .build_cartesian_2d(-half..half, -half..half)?;
    let ticks = sc.room_size.round() as usize + 1;
    c.configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_labels(ticks)
        .y_labels(ticks)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(text(12.0))
        .axis_desc_style(text(13.0))
        .bold_line_style(rgb([228, 228, 228]))
        .max_light_lines(0)
        .draw()?;
    let px_per_m = SIDE as f64 / sc.room_size as f64;
    for o in &sc.obstacles {
        let outline = match *o {
            ObstacleSpec::Box { center, half_extents, angle_deg } => rotated_box(center, half_extents, angle_deg.to_radians()),
            ObstacleSpec::Cylinder { center, radius } => disc(center, radius),
        };
        c.draw_series(std::iter::once(Polygon::new(outline, rgb(OBSTACLE).filled())))?;
    }
    let mut machine = sc.machinery.iter();
    for s in &trial.stranger_paths {
        let points: Vec<(f64, f64)> = s.points.iter().copied().map(xy).collect();
        let Some(&end) = s.points.last() else { continue };
        if s.machinery {
            let spec = machine.next();
            c.draw_series(DashedLineSeries::new(points, 7, 5, rgb(MACHINERY).stroke_width(2)))?;
            let heading = last_heading(&s.points, spec.map(|m| m.route.as_slice()));
            let outline = match spec.map(|m| m.footprint) {
                Some(Footprint::Box { length, width }) => rotated_box(end, [0.5 * length, 0.5 * width], heading),
                Some(Footprint::Disc { radius }) => disc(end, radius),
                None => disc(end, s.radius),
            };
            c.draw_series(std::iter::once(Polygon::new(outline.clone(), rgb(MACHINERY).mix(0.45).filled())))?;
            c.draw_series(std::iter::once(PathElement::new(outline.iter().chain(outline.first()).copied().collect::<Vec<_>>(), rgb(MACHINERY).stroke_width(2))))?;
        } else {
            c.draw_series(DashedLineSeries::new(points, 5, 4, rgb(WALKER).stroke_width(1)))?;
            c.draw_series(std::iter::once(Polygon::new(disc(end, s.radius), rgb(WALKER).filled())))?;
        }
    }
    let ring = ((robot_radius as f64 * px_per_m).round() as i32).max(3);
    for (i, path) in trial.paths.iter().enumerate() {
        let style = rgb(colour(i));
        c.draw_series(LineSeries::new(path.iter().copied().map(xy), style.stroke_width(2)))?;
        if let Some(&start) = path.first() {
            c.draw_series(std::iter::once(Circle::new(xy(start), ring, style.stroke_width(2))))?;
        }
        if let Some(&goal) = trial.goals.get(i) {
            c.draw_series(std::iter::once(TriangleMarker::new(xy(goal), 7, style.filled())))?;
        }
    }
    for (i, path) in trial.paths.iter().enumerate() {
        match (trial.endings.get(i), path.last()) {
            (Some(Ending::Collision), Some(&end)) => {
                c.draw_series(std::iter::once(Cross::new(xy(end), 6, WHITE.stroke_width(5))))?;
                c.draw_series(std::iter::once(Cross::new(xy(end), 6, rgb(MARK).stroke_width(3))))?;
            }
            (Some(Ending::Timeout), Some(&end)) => legend::stop_marker(c.plotting_area(), xy(end), MARK)?,
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_png::{Png, temp_png};
    use yana_actor::trial::StrangerPath;
    use yana_shared::config::RunConfig;

    const SCENE: &str = r#"
name = "loader-and-walker"
obstacles = [{ kind = "box", center = [0.0, 3.0], half_extents = [1.0, 0.5] }, { kind = "cylinder", center = [-3.0, -3.0], radius = 0.6 }]
[[machinery]]
route = [[-4.0, 0.0], [4.0, 0.0]]
speed = 0.5
footprint = { kind = "box", length = 0.8, width = 0.5 }
[[walkers]]
start = [3.0, -4.0]
goals = [[3.0, 4.0]]
speed = 1.0
[[robots]]
start = [-4.0, -2.5]
goal = [4.0, 1.5]
[[robots]]
start = [4.0, -2.5]
goal = [-4.0, 1.5]
"#;

    fn trial() -> Trial {
        let line = |a: [f32; 2], b: [f32; 2]| (0..=50).map(|k| k as f32 / 50.0).map(|f| [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]).collect::<Vec<_>>();
        Trial {
            paths: vec![line([-4.0, -2.5], [4.0, 1.5]), line([4.0, -2.5], [0.5, -0.1])],
            goals: vec![[4.0, 1.5], [-4.0, 1.5]],
            endings: vec![Ending::Goal, Ending::Collision],
            stranger_paths: vec![
                StrangerPath { machinery: true, radius: 0.47, points: line([-4.0, 0.0], [1.0, 0.0]) },
                StrangerPath { machinery: false, radius: 0.25, points: line([3.0, -4.0], [3.0, 2.0]) },
            ],
            collisions: 1,
            reached: 1,
            collided_with: vec![None, Some(yana_actor::sim::CollisionKind::Machinery)],
            min_stranger_gap: vec![0.5, -0.01],
            near_walker: vec![(50, 0), (50, 0)],
            distance: 12.0,
            steps: 50,
        }
    }

    #[test]
    fn a_trajectory_figure_has_its_size_titles_obstacles_paths_strangers_and_collisions() {
        let cfg = RunConfig::default();
        let sc = Scenario::parse(SCENE, "the test scene", &cfg.sim, &cfg.reward).expect("scene");
        let t = trial();
        let path = temp_png("trajectories");
        let panels = [(&sc, &t), (&sc, &t), (&sc, &t), (&sc, &t)];
        trajectory_figure(&path, "YANA: 2 robots", 0.2, &panels).expect("drawn");
        let png = Png::read(&path);
        let (cell_w, cell_h) = (LABEL_Y + SIDE + RIGHT, CAPTION + SIDE + LABEL_X + BOTTOM);
        assert!(png.w > 3 * cell_w && png.w < 3 * cell_w + 400, "three panels to a row and a legend: {}", png.w);
        assert_eq!(png.h, TITLE + 2 * cell_h, "two rows");
        assert!(png.count(|p| p != [255, 255, 255]) > 50_000, "not blank");
        assert!(png.dark_in_rows(0..TITLE) > 100, "the figure's title is written");
        assert!(png.dark_in_rows(TITLE..TITLE + CAPTION) > 100, "the panels' titles are written");
        assert!(png.count(|p| p == OBSTACLE) > 4 * 1_000, "obstacles are filled");
        assert!(png.count(|p| p == colour(0)) > 4 * 300 && png.count(|p| p == colour(1)) > 4 * 150, "each robot in its colour");
        assert!(png.count(|p| p == MACHINERY) > 4 * 100 && png.count(|p| p == WALKER) > 4 * 100, "machinery and walkers drawn");
        assert!(png.count(|p| p == MARK) > 4 * 40 + 1_000, "collision crosses (and text) in black");
        let labels = |panels: &[(&Scenario, &Trial)]| legend_entries(panels).into_iter().map(|e| e.label).collect::<Vec<_>>();
        assert!(!labels(&panels).iter().any(|l| l.starts_with("timed out")), "no timeout, no timeout entry");
        // The robot that collided timed out instead: its entry in the legend, and a square
        // where it was: a figure of two such panels has one square outline (about 80 pixels)
        // more in black than one whose second panel has no timeout, with the same legend.
        let timed_out = Trial { endings: vec![Ending::Goal, Ending::Timeout], ..trial() };
        let arrived = Trial { endings: vec![Ending::Goal, Ending::Goal], ..trial() };
        assert!(labels(&[(&sc, &timed_out)]).iter().any(|l| l == "timed out (where it was at the step limit)"));
        let black = |panels: &[(&Scenario, &Trial)]| {
            trajectory_figure(&path, "YANA: 2 robots", 0.2, panels).expect("drawn");
            Png::read(&path).count(|p| p == MARK)
        };
        let extra = black(&[(&sc, &timed_out), (&sc, &timed_out)]) - black(&[(&sc, &timed_out), (&sc, &arrived)]);
        assert!((40..200).contains(&extra), "one timeout square: {extra} black pixels");
        // A legend longer than one row of panels (12 robots) makes the figure taller, so that
        // none of its entries is cut off.
        let line = |y: f32| (0..=10).map(|k| [-4.0 + 0.8 * k as f32, y]).collect::<Vec<_>>();
        let crowd = Trial {
            paths: (0..12).map(|i| line(i as f32 * 0.5 - 3.0)).collect(),
            goals: vec![[4.0, 0.0]; 12],
            endings: vec![Ending::Goal; 12],
            collided_with: vec![None; 12],
            min_stranger_gap: vec![1.0; 12],
            near_walker: vec![(10, 0); 12],
            ..trial()
        };
        let entries = legend_entries(&[(&sc, &crowd)]);
        assert!(entries.len() > 12);
        trajectory_figure(&path, "YANA: 12 robots", 0.2, &[(&sc, &crowd)]).expect("drawn");
        let png = Png::read(&path);
        assert!(png.h >= TITLE + CAPTION + legend::height(&entries) && png.h > TITLE + cell_h, "{} pixels tall", png.h);
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn a_machine_faces_the_way_it_last_moved() {
        assert!((last_heading(&[[0.0, 0.0], [0.0, 1.0], [0.0, 1.0]], None) - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!((last_heading(&[[1.0, 1.0]], Some(&[[0.0, 0.0], [-1.0, 0.0]])) - std::f32::consts::PI).abs() < 1e-6);
    }
}
