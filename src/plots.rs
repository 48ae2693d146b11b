//! Figures, drawn with plotters as SVG (the SVG backend needs no fonts on
//! the machine). A `.png` name renders that SVG with resvg, using the
//! machine's fonts for the labels.

use std::path::Path;

use anyhow::{Result, anyhow, bail};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use pomdp_gripper::{GripperConfig, ObservationModel};

#[derive(Clone, Copy, PartialEq)]
enum FigureFormat {
    Svg,
    Png,
}

/// Checks that a figure's name ends in `.svg` or `.png`.
pub fn check_figure_path(path: &Path) -> Result<()> {
    figure_format(path).map(|_| ())
}

fn figure_format(path: &Path) -> Result<FigureFormat> {
    let choices = [("svg", FigureFormat::Svg), ("png", FigureFormat::Png)];
    pomdp_core::format::by_extension(path, &choices)
        .map_err(|e| anyhow!("{}: name the figure {}", crate::cli::shown(path), e.expected()))
}

/// Writes an SVG document to `path` atomically, as is or rendered to PNG.
fn save_figure(svg: &str, path: &Path) -> Result<()> {
    use anyhow::Context;
    match figure_format(path)? {
        FigureFormat::Svg => crate::output::write_file(path, svg.as_bytes()),
        FigureFormat::Png => {
            let mut options = resvg::usvg::Options::default();
            let fonts = options.fontdb_mut();
            fonts.load_system_fonts();
            // plotters asks for the generic `sans-serif`; point it at a face
            // the machine has (DejaVu Sans where present).
            let families: Vec<String> = fonts
                .faces()
                .filter_map(|f| f.families.first().map(|(name, _)| name.clone()))
                .collect();
            let chosen = families
                .iter()
                .find(|f| f.as_str() == "DejaVu Sans")
                .or_else(|| families.first())
                .cloned();
            match chosen {
                Some(family) => fonts.set_sans_serif_family(family),
                None => eprintln!("warning: no fonts found on this machine; the PNG has no labels (the SVG has them)"),
            }
            let tree = resvg::usvg::Tree::from_str(svg, &options).context("cannot read the drawn SVG")?;
            let size = tree.size().to_int_size();
            let mut pixmap =
                resvg::tiny_skia::Pixmap::new(size.width(), size.height()).context("cannot allocate the PNG image")?;
            resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
            let png = pixmap.encode_png().context("cannot encode the PNG image")?;
            crate::output::write_file(path, &png)
        }
    }
}

/// Colour of a value in [0, 1].
fn shade(v: f64) -> RGBColor {
    ViridisRGB::get_color(v.clamp(0.0, 1.0))
}

/// One heat map per state of `P(o | s)` over `(theta1, theta2)` in degrees,
/// each scaled to its own maximum (square-root scale, so that the low tails
/// show).
pub fn observation_heatmaps(config: &GripperConfig, model: &ObservationModel, path: &Path) -> Result<()> {
    figure_format(path)?;
    let ns = model.states.len();
    let cols = 4;
    let rows = ns.div_ceil(cols);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 300 * rows as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let (t1lo, t1hi) = (config.theta1_range.0.to_degrees(), config.theta1_range.1.to_degrees());
        let (t2lo, t2hi) = (config.theta2_range.0.to_degrees(), config.theta2_range.1.to_degrees());
        let h = config.cell.to_degrees();
        for (s, panel) in root.split_evenly((rows, cols)).iter().enumerate().take(ns) {
            let state = model.states[s];
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{} {}", state.contact.number(), state.label()),
                    ("sans-serif", 15),
                )
                .margin(6)
                .x_label_area_size(28)
                .y_label_area_size(46)
                .build_cartesian_2d(t1lo..t1hi, t2lo..t2hi)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("theta1 (deg)")
                .y_desc("theta2 (deg)")
                .x_labels(6)
                .y_labels(6)
                .draw()?;
            let row = &model.probs[s];
            let max = row.iter().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
            chart.draw_series((0..model.n1).flat_map(|i| {
                (0..model.n2).map(move |j| {
                    let (x, y) = (t1lo + i as f64 * h, t2lo + j as f64 * h);
                    let v = (row[i * model.n2 + j] / max).sqrt();
                    Rectangle::new([(x, y), (x + h, y + h)], shade(v).filled())
                })
            }))?;
        }
        root.present()?;
    }
    save_figure(&svg, path)
}

/// The distinguishability table as a heat map with the values written in.
pub fn distinguishability_map(labels: &[String], table: &[Vec<f64>], title: &str, path: &Path) -> Result<()> {
    figure_format(path)?;
    let n = table.len();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (980, 840)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(190)
            // A segmented range `0..m` has segments 0 to m inclusive.
            .build_cartesian_2d((0..n - 1).into_segmented(), (0..n - 1).into_segmented())?;
        let names = labels.to_vec();
        let numbers = labels.to_vec();
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("state in the expected posterior")
            .y_desc("true state")
            .x_labels(n)
            .y_labels(n)
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(k) => numbers
                    .get(*k)
                    .and_then(|l| l.split(' ').next())
                    .unwrap_or("")
                    .to_string(),
                _ => String::new(),
            })
            .y_label_formatter(&|v| match v {
                // Row 0 at the top.
                SegmentValue::CenterOf(k) => names.get(n.saturating_sub(1 + *k)).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .draw()?;
        let centred = ("sans-serif", 12)
            .into_font()
            .into_text_style(&root)
            .pos(Pos::new(HPos::Center, VPos::Center));
        for (r, row) in table.iter().enumerate() {
            let y = n - 1 - r;
            for (c, &p) in row.iter().enumerate() {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [
                        (SegmentValue::Exact(c), SegmentValue::Exact(y + 1)),
                        (SegmentValue::Exact(c + 1), SegmentValue::Exact(y)),
                    ],
                    shade(p.sqrt()).filled(),
                )))?;
                let colour = if p > 0.35 { BLACK } else { WHITE };
                chart.draw_series(std::iter::once(Text::new(
                    format!("{p:.2}"),
                    (SegmentValue::CenterOf(c), SegmentValue::CenterOf(y)),
                    centred.clone().color(&colour),
                )))?;
            }
        }
        root.present()?;
    }
    save_figure(&svg, path)
}

/// One bar of a grouped bar chart: a label, a value and its interval.
pub struct Bar {
    pub label: String,
    pub value: f64,
    pub interval: (f64, f64),
}

/// Grouped bars of rates with their intervals as whiskers: one group per
/// entry of `groups` (for example per sensor suite), one bar per policy.
pub fn grouped_rates(groups: &[(String, Vec<Bar>)], title: &str, y_desc: &str, path: &Path) -> Result<()> {
    figure_format(path)?;
    let per_group = groups.iter().map(|(_, b)| b.len()).max().unwrap_or(1).max(1);
    let width = groups.len().max(1) as f64;
    // Rates near zero would vanish on a full [0, 1] axis.
    let top = groups
        .iter()
        .flat_map(|(_, b)| b.iter().map(|bar| bar.interval.1.max(bar.value)))
        .fold(0.0, f64::max);
    let top = (top * 1.25).clamp(0.05, 1.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 520)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..width, 0.0..top)?;
        let names: Vec<String> = groups.iter().map(|(g, _)| g.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(groups.len().max(1) * 2 + 1)
            .x_label_formatter(&|x| {
                let k = x.floor() as usize;
                if (x - k as f64 - 0.5).abs() < 1e-9 {
                    names.get(k).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc(y_desc)
            .draw()?;
        let slot = 0.8 / per_group as f64;
        for (g, (_, bars)) in groups.iter().enumerate() {
            for (k, bar) in bars.iter().enumerate() {
                let colour = Palette99::pick(k).to_rgba();
                let x0 = g as f64 + 0.1 + k as f64 * slot;
                let x1 = x0 + slot * 0.9;
                let xm = 0.5 * (x0 + x1);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0, 0.0), (x1, bar.value)],
                    colour.filled(),
                )))?;
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(xm, bar.interval.0), (xm, bar.interval.1)],
                    BLACK.stroke_width(2),
                )))?;
                let series = chart.draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?;
                if g == 0 {
                    series
                        .label(bar.label.clone())
                        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled()));
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    save_figure(&svg, path)
}

/// One solver's bounds at the start belief over a run: `(seconds, lower,
/// upper)` per iteration.
pub struct BoundSeries {
    pub label: String,
    pub points: Vec<(f64, Option<f64>, Option<f64>)>,
}

/// The lower (solid) and upper (faded) bounds against time, one panel per
/// problem, one colour per solver.
pub fn bounds_against_time(problems: &[(String, Vec<BoundSeries>)], path: &Path) -> Result<()> {
    figure_format(path)?;
    let panels = problems.len().max(1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 320 * panels as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        for (area, (name, series)) in root.split_evenly((panels, 1)).iter().zip(problems) {
            // The final bounds set the scale: first iterates (a blind bound,
            // a pessimistic start) can sit orders of magnitude away.
            let values: Vec<f64> = series
                .iter()
                .filter_map(|s| s.points.last())
                .flat_map(|p| [p.1, p.2])
                .flatten()
                .filter(|v| v.is_finite())
                .collect();
            let t_max = series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.0))
                .fold(0.0, f64::max)
                .max(1e-3);
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            if !lo.is_finite() {
                continue;
            }
            let pad = ((hi - lo) * 0.15).max(1e-3);
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{name}: bounds at b0"), ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(32)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t_max * 1.02, (lo - pad)..(hi + pad))?;
            chart.configure_mesh().x_desc("seconds").y_desc("value at b0").draw()?;
            for (k, s) in series.iter().enumerate() {
                let colour = Palette99::pick(k).to_rgba();
                let lower: Vec<(f64, f64)> = s.points.iter().filter_map(|p| Some((p.0, p.1?))).collect();
                let upper: Vec<(f64, f64)> = s.points.iter().filter_map(|p| Some((p.0, p.2?))).collect();
                let drawn = if lower.len() > 1 {
                    chart.draw_series(LineSeries::new(lower.clone(), colour.stroke_width(2)))?
                } else {
                    chart.draw_series(lower.iter().map(|&p| Circle::new(p, 4, colour.filled())))?
                };
                drawn
                    .label(s.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
                let faded = colour.mix(0.45);
                if upper.len() > 1 {
                    chart.draw_series(LineSeries::new(upper, faded.stroke_width(2)))?;
                } else {
                    chart.draw_series(upper.iter().map(|&p| Circle::new(p, 4, faded.filled())))?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
    }
    save_figure(&svg, path)
}

/// One trial episode as frames, one panel per step: the palm and both
/// fingers (the left one mirrored), the object, the contact points (red),
/// the action taken, what the sensors then reported (each finger's contact
/// class and its most likely contact state, and whether `Fmax` stopped
/// the motion) and the controller's most likely state before acting. The
/// panels share their axes (millimetres), so the hand's motion shows.
pub fn replay(
    config: &GripperConfig,
    classes: &pomdp_gripper::finger_readings::ReadingClasses,
    policy: &str,
    episode: u64,
    trace: &pomdp_gripper::trials::EpisodeTrace,
    path: &Path,
) -> Result<()> {
    use nalgebra::Point2;
    use pomdp_gripper::finger_readings::CLASSES;
    use pomdp_gripper::geometry::Shape;
    use pomdp_gripper::scene::HandPose;
    figure_format(path)?;
    let frames = &trace.frames;
    if frames.is_empty() {
        bail!("the episode has no frames");
    }
    let poses: Vec<HandPose> = frames
        .iter()
        .map(|f| HandPose::new(config, Point2::new(f.base.0, f.base.1), f.right, f.left))
        .collect();
    let outline: Vec<(f64, f64)> = match &trace.scene.shape {
        Shape::Circle { centre, radius } => (0..=48)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 48.0;
                (centre.0 + radius * a.cos(), centre.1 + radius * a.sin())
            })
            .collect(),
        Shape::Polygon { vertices, .. } => vertices.iter().chain(vertices.first()).copied().collect(),
    };
    let mm = |p: (f64, f64)| (p.0 * 1e3, p.1 * 1e3);
    // Shared axes: everything any frame shows, with a margin, made square.
    let mut xs: Vec<f64> = outline.iter().map(|p| p.0).collect();
    let mut ys: Vec<f64> = outline.iter().map(|p| p.1).collect();
    for pose in &poses {
        for p in pose.grasp_polygon() {
            xs.push(p.x);
            ys.push(p.y);
        }
    }
    let (x0, x1) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min),
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let (y0, y1) = (
        ys.iter().copied().fold(f64::INFINITY, f64::min),
        ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let side = (x1 - x0).max(y1 - y0) * 1e3 + 20.0;
    let (cx, cy) = (0.5 * (x0 + x1) * 1e3, 0.5 * (y0 + y1) * 1e3);
    let xr = (cx - side / 2.0)..(cx + side / 2.0);
    let yr = (cy - side / 2.0)..(cy + side / 2.0);
    let cols = 6usize.min(frames.len());
    let rows = frames.len().div_ceil(cols);
    let panel = 240u32;
    let header = 40u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (cols as u32 * panel, rows as u32 * (panel + 44) + header))
            .into_drawing_area();
        root.fill(&WHITE)?;
        let (title, body) = root.split_vertically(header);
        let verdict = if trace.result.success {
            "held"
        } else if trace.result.simulation_failed {
            "simulation failed"
        } else {
            "not held"
        };
        title.draw(&Text::new(
            format!(
                "{policy}, trial episode {episode}: {verdict} after {} actions (object diameter {:.1} mm, friction {:.2})",
                trace.result.steps,
                2e3 * trace.scene.shape.bounding_circle().1,
                trace.scene.mu
            ),
            (10, 12),
            ("sans-serif", 16).into_font(),
        ))?;
        let cells = body.split_evenly((rows, cols));
        for (k, (frame, pose)) in frames.iter().zip(&poses).enumerate() {
            let area = &cells[k];
            let action = frame.action.map_or("(end)".to_string(), |a| a.name().to_string());
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{k}: {action}"), ("sans-serif", 13))
                .margin(4)
                .build_cartesian_2d(xr.clone(), yr.clone())?;
            chart.draw_series(std::iter::once(Polygon::new(
                outline.iter().map(|&p| mm(p)).collect::<Vec<_>>(),
                RGBColor(200, 200, 200).filled(),
            )))?;
            let finger = |f: &pomdp_gripper::FingerPose| {
                vec![mm((f.j1.x, f.j1.y)), mm((f.j2.x, f.j2.y)), mm((f.tip.x, f.tip.y))]
            };
            chart.draw_series(std::iter::once(PathElement::new(
                vec![
                    mm((pose.left.j1.x, pose.left.j1.y)),
                    mm((pose.right.j1.x, pose.right.j1.y)),
                ],
                BLACK.stroke_width(4),
            )))?;
            for f in [&pose.right, &pose.left] {
                chart.draw_series(std::iter::once(PathElement::new(finger(f), BLUE.stroke_width(2))))?;
            }
            chart.draw_series(frame.contacts.iter().map(|&p| Circle::new(mm(p), 3, RED.filled())))?;
            let mut lines = vec![format!(
                "true: R {} / L {}",
                frame.states.0.number(),
                frame.states.1.number()
            )];
            if let Some((r, l, stopped)) = frame.sensed {
                lines.push(format!(
                    "read: R {} ({}) / L {} ({}){}",
                    CLASSES[classes.class(r)],
                    classes.state(r).number(),
                    CLASSES[classes.class(l)],
                    classes.state(l).number(),
                    if stopped { ", stopped" } else { "" }
                ));
            }
            if let Some(b) = &frame.belief {
                lines.push(format!("belief: {b}"));
            }
            for (i, line) in lines.iter().enumerate() {
                area.draw(&Text::new(
                    line.clone(),
                    (6, panel as i32 - 2 + 13 * i as i32),
                    ("sans-serif", 11).into_font(),
                ))?;
            }
        }
        root.present()?;
    }
    save_figure(&svg, path)
}

/// The position model's cells, drawn over the resting hand in the hand
/// frame (millimetres from the centreline and the resting-tip line): on the
/// left, how often a grasp from the cell held in the estimate, with the
/// cells the trial scenes start in outlined; on the right, what the fingers
/// touch there most often. Unreachable cells are dark grey.
pub fn position_cells(
    config: &GripperConfig,
    grid: &pomdp_gripper::position_grid::PositionGrid,
    exploration: &pomdp_gripper::exploration::Exploration,
    start: &[f64],
    path: &Path,
) -> Result<()> {
    use nalgebra::Point2;
    use pomdp_gripper::finger_readings::class_of_state;
    use pomdp_gripper::position_grid::HandFrame;
    use pomdp_gripper::scene::HandPose;
    use pomdp_gripper::states::GraspAction;
    figure_format(path)?;
    let frame = HandFrame::of(config);
    let rest = HandPose::new(
        config,
        Point2::origin(),
        (config.phi1, config.phi2),
        (config.phi1, config.phi2),
    );
    let hand = |f: &pomdp_gripper::FingerPose| -> Vec<(f64, f64)> {
        [f.j1, f.j2, f.tip]
            .iter()
            .map(|p| {
                let r = frame.relative(Point2::origin(), (p.x, p.y));
                (r.0 * 1e3, r.1 * 1e3)
            })
            .collect()
    };
    let grasp = GraspAction::ALL
        .iter()
        .position(|&a| a == GraspAction::Grasp)
        .unwrap_or(6);
    let h = grid.cell_size() * 1e3;
    let (nx, ny) = grid.shape();
    let (x0, y0) = grid.corner(0);
    let (x0, y0) = (x0 * 1e3, y0 * 1e3);
    let (x1, y1) = (x0 + nx as f64 * h, y0 + ny as f64 * h);
    // Contact categories: none, inside, outside, tip, several.
    let category = |cell: usize| -> Option<usize> {
        let seen = &exploration.seen[cell];
        if seen.is_empty() {
            return None;
        }
        let mut counts = [0usize; 5];
        for s in seen {
            let (r, l) = (class_of_state(s.right_state()), class_of_state(s.left_state()));
            let kind = |c: usize| match c {
                0 => 0,
                1 | 2 => 1,
                3 => 3,
                _ => 2,
            };
            let k = match (kind(r), kind(l)) {
                (0, k) | (k, 0) => k,
                (a, b) if a == b => a,
                _ => 4,
            };
            counts[k] += 1;
        }
        (0..5).max_by_key(|&k| counts[k])
    };
    let palette = [
        RGBColor(245, 245, 245),
        RGBColor(80, 160, 80),
        RGBColor(220, 120, 50),
        RGBColor(90, 120, 220),
        RGBColor(160, 90, 160),
    ];
    let names = [
        "no contact",
        "inside a finger",
        "outside a finger",
        "fingertip",
        "several",
    ];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 640)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, 2));
        for (p, area) in panels.iter().enumerate() {
            let caption = if p == 0 {
                "P(grasp holds) per cell; trial starts outlined"
            } else {
                "what the fingers touch most often"
            };
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(44)
                .build_cartesian_2d(x0..x1, y0..(y1 + 45.0))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("object centre x from the centreline (mm)")
                .y_desc("y from the resting-tip line (mm)")
                .draw()?;
            for cell in 0..grid.len() / grid.size_classes() {
                let (cx, cy) = grid.corner(cell);
                let r = [(cx * 1e3, cy * 1e3), (cx * 1e3 + h, cy * 1e3 + h)];
                let colour = if !exploration.reached(cell) {
                    RGBColor(70, 70, 70)
                } else if p == 0 {
                    let n = exploration.samples[grasp][cell];
                    let held = exploration.held[cell];
                    if n == 0 {
                        RGBColor(255, 255, 255)
                    } else {
                        shade(f64::from(held) / f64::from(n))
                    }
                } else {
                    category(cell).map_or(RGBColor(70, 70, 70), |k| palette[k])
                };
                chart.draw_series(std::iter::once(Rectangle::new(r, colour.filled())))?;
                if p == 0 && start.get(cell).copied().unwrap_or(0.0) > 0.0 {
                    chart.draw_series(std::iter::once(Rectangle::new(r, RED.stroke_width(1))))?;
                }
            }
            for f in [&rest.right, &rest.left] {
                chart.draw_series(std::iter::once(PathElement::new(hand(f), BLACK.stroke_width(3))))?;
            }
            let palm = [hand(&rest.left)[0], hand(&rest.right)[0]];
            chart.draw_series(std::iter::once(PathElement::new(palm.to_vec(), BLACK.stroke_width(5))))?;
            if p == 1 {
                for (k, name) in names.iter().enumerate() {
                    let colour = palette[k];
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [
                            (x0 + 2.0, y1 + 40.0 - 8.0 * k as f64),
                            (x0 + 6.0, y1 + 36.0 - 8.0 * k as f64),
                        ],
                        colour.filled(),
                    )))?;
                    chart.draw_series(std::iter::once(Text::new(
                        name.to_string(),
                        (x0 + 8.0, y1 + 40.5 - 8.0 * k as f64),
                        ("sans-serif", 12).into_font(),
                    )))?;
                }
            }
        }
        root.present()?;
    }
    save_figure(&svg, path)
}
