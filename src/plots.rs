//! Figures, drawn with plotters as SVG (the SVG backend needs no fonts on
//! the machine). A `.png` name renders that SVG with resvg, using the
//! machine's fonts for the labels.

use std::path::Path;

use anyhow::{Result, bail};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use pomdp_gripper::{GripperConfig, ObservationModel};

#[derive(Clone, Copy, PartialEq)]
enum FigureFormat {
    Svg,
    Png,
}

fn figure_format(path: &Path) -> Result<FigureFormat> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => Ok(FigureFormat::Svg),
        Some("png") => Ok(FigureFormat::Png),
        _ => bail!("{}: name the figure .svg or .png", path.display()),
    }
}

/// Writes an SVG document to `path`, as is or rendered to PNG.
fn save_figure(svg: &str, path: &Path) -> Result<()> {
    use anyhow::Context;
    match figure_format(path)? {
        FigureFormat::Svg => std::fs::write(path, svg).with_context(|| format!("cannot write {}", path.display())),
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
            pixmap
                .save_png(path)
                .with_context(|| format!("cannot write {}", path.display()))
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
