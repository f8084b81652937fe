//! PNG plots in the style of the paper's figures, drawn with plotters (bitmap backend).
//! Labels need a TrueType font: DejaVu Sans from Debian's `fonts-dejavu-core` (installed by
//! the Makefile) or any file named by `CRANESWING_FONT`.

use crate::error::{BridgeError, Result};
use craneswing_control::{Controller, Run};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FONT_CANDIDATES: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Register the labels' font once (see the module doc).
pub(crate) fn ensure_font() -> std::result::Result<(), String> {
    static DONE: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let mut candidates: Vec<PathBuf> = std::env::var_os("CRANESWING_FONT").map(PathBuf::from).into_iter().collect();
        candidates.extend(FONT_CANDIDATES.iter().map(PathBuf::from));
        for c in &candidates {
            if let Ok(bytes) = std::fs::read(c) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err("no TrueType font found for plot labels: install fonts-dejavu-core or set CRANESWING_FONT=/path/to/font.ttf".into())
    })
    .clone()
}

/// One line of a chart.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
}

/// One panel: title, axis labels and its lines.
pub struct Panel {
    /// Caption.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series>,
    /// Keep x and y on the same scale (for XY path plots).
    pub equal_axes: bool,
}

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let pad = |a: f64, b: f64| {
        let span = (b - a).abs().max(1e-9);
        (a - 0.05 * span, b + 0.05 * span)
    };
    (pad(x0, x1), pad(y0, y1))
}

/// A white RGB picture plotters draws into, written as PNG by the `image` crate the rest of
/// the bridge uses. Plotters' own file writer (`bitmap_encoder`) would build a second,
/// older `image` (0.24) with its codecs: about 27 s of CPU in a clean test build
/// (2026-12-25). PNG only, which is all the plots are.
pub(crate) struct Canvas {
    rgb: Vec<u8>,
    size: (u32, u32),
}

impl Canvas {
    /// A canvas of `size` (width, height) pixels.
    pub(crate) fn new(size: (u32, u32)) -> Self {
        Self { rgb: vec![255; 3 * size.0 as usize * size.1 as usize], size }
    }

    /// The drawing area over the whole canvas (every area split from it and every chart on
    /// it borrow the canvas until they go out of scope, before [`Self::save`]).
    pub(crate) fn root(&mut self) -> DrawingArea<BitMapBackend<'_>, plotters::coord::Shift> {
        BitMapBackend::with_buffer(&mut self.rgb, self.size).into_drawing_area()
    }

    /// Write the picture to `path` as PNG.
    pub(crate) fn save(&self, path: &Path) -> std::result::Result<(), String> {
        image::save_buffer_with_format(
            path,
            &self.rgb,
            self.size.0,
            self.size.1,
            image::ExtendedColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(|e| e.to_string())
    }
}

/// Draw panels stacked vertically into one PNG.
pub fn draw_panels(path: &Path, panels: &[Panel]) -> Result<()> {
    let perr = |message: String| BridgeError::Plot { path: path.to_path_buf(), message };
    ensure_font().map_err(perr)?;
    let height = 420 * panels.len() as u32;
    let width = if panels.iter().all(|p| p.equal_axes) { 900 } else { 1200 };
    let mut canvas = Canvas::new((width, height));
    {
        let root = canvas.root();
        root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
        let areas = root.split_evenly((panels.len(), 1));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let ((mut x0, mut x1), (mut y0, mut y1)) = bounds(&panel.series);
            if panel.equal_axes {
                let (w, h) = (x1 - x0, y1 - y0);
                let s = w.max(h);
                let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
                (x0, x1, y0, y1) = (cx - s / 2.0, cx + s / 2.0, cy - s / 2.0, cy + s / 2.0);
            }
            let mut chart =
                chart_in(area, &panel.title, (x0..x1, y0..y1), (&panel.x_label, &panel.y_label)).map_err(perr)?;
            for s in &panel.series {
                let color = s.color;
                let pts: Vec<(f64, f64)> =
                    s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
                chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                    .map_err(|e| perr(e.to_string()))?
                    .label(&s.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
            }
            draw_legend(&mut chart).map_err(perr)?;
        }
        root.present().map_err(|e| perr(e.to_string()))?;
    }
    canvas.save(path).map_err(perr)
}

/// The figures' chart on one axes pair over `x` × `y`: caption, margins and label areas,
/// and the mesh labelled `x_desc`, `y_desc`.
pub(crate) fn chart_in<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    caption: &str,
    (x, y): (Range<f64>, Range<f64>),
    (x_desc, y_desc): (&str, &str),
) -> std::result::Result<Chart<'a, 'b>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// The figures' legend box, for the series labelled so far.
pub(crate) fn draw_legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> std::result::Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| e.to_string())
}

/// A chart of [`chart_in`].
pub(crate) type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Colour of a controller's lines, fixed so that figures are comparable.
pub fn controller_color(c: Controller) -> RGBColor {
    match c {
        Controller::Off => RGBColor(120, 120, 120),
        Controller::Drc => RGBColor(200, 30, 30),
        Controller::Zv => RGBColor(30, 90, 200),
        Controller::Zvd => RGBColor(20, 150, 60),
        Controller::Ei => RGBColor(170, 90, 0),
        Controller::DrcPlus => RGBColor(140, 0, 170),
    }
}

fn decimated<F: Fn(&craneswing_control::Sample) -> f64>(run: &Run, f: F, mm: bool) -> Vec<(f64, f64)> {
    let scale = if mm { 1e3 } else { 1.0 };
    let step = (run.samples.len() / 4000).max(1);
    run.samples.iter().step_by(step).map(|s| (s.t, f(s) * scale)).collect()
}

/// The paper-style figures for the runs of one scenario, written into `dir`; returns the
/// files written.
/// - `<scenario>_references.png`: x and y references vs t, each controller (Figs. 8, 15)
/// - `<scenario>_tau_l.png`: τ and l vs t with DRC (Figs. 9, 16)
/// - `<scenario>_swing.png`: θ_X and θ_Y vs t, each controller (Figs. 10, 11, 14)
/// - `<scenario>_xy.png`: planned path and the platform's actual paths in the XY plane
pub fn scenario_plots(runs: &[Run], plan: &craneswing_control::PlannedPath, dir: &Path) -> Result<Vec<PathBuf>> {
    let Some(first) = runs.first() else { return Ok(Vec::new()) };
    let name = &first.scenario;
    let deg = 180.0 / std::f64::consts::PI;
    let mut written = Vec::new();
    let per_run = |f: &dyn Fn(&craneswing_control::Sample) -> f64, mm: bool| -> Vec<Series> {
        runs.iter()
            .map(|r| Series {
                label: r.controller.name().into(),
                points: decimated(r, f, mm),
                color: controller_color(r.controller),
            })
            .collect()
    };
    let p = dir.join(format!("{name}_references.png"));
    draw_panels(
        &p,
        &[
            Panel {
                title: format!("{name}: platform reference x"),
                x_label: "t (s)".into(),
                y_label: "x_ref (mm)".into(),
                series: per_run(&|s| s.q_ref.x, true),
                equal_axes: false,
            },
            Panel {
                title: format!("{name}: platform reference y"),
                x_label: "t (s)".into(),
                y_label: "y_ref (mm)".into(),
                series: per_run(&|s| s.q_ref.y, true),
                equal_axes: false,
            },
        ],
    )?;
    written.push(p);
    if let Some(drc) = runs
        .iter()
        .find(|r| r.controller == Controller::Drc)
        .or_else(|| runs.iter().find(|r| r.controller == Controller::DrcPlus))
    {
        let p = dir.join(format!("{name}_tau_l.png"));
        let red = controller_color(Controller::Drc);
        draw_panels(
            &p,
            &[
                Panel {
                    title: format!("{name}: delay tau (DRC)"),
                    x_label: "t (s)".into(),
                    y_label: "tau (s)".into(),
                    series: vec![Series { label: "tau".into(), points: decimated(drc, |s| s.tau, false), color: red }],
                    equal_axes: false,
                },
                Panel {
                    title: format!("{name}: path parameter l = t - tau (DRC)"),
                    x_label: "t (s)".into(),
                    y_label: "l (s)".into(),
                    series: vec![
                        Series { label: "l".into(), points: decimated(drc, |s| s.l, false), color: red },
                        Series {
                            label: "t - t_start (undelayed)".into(),
                            points: decimated(drc, |s| s.l + s.tau, false),
                            color: controller_color(Controller::Off),
                        },
                    ],
                    equal_axes: false,
                },
            ],
        )?;
        written.push(p);
    }
    let p = dir.join(format!("{name}_swing.png"));
    draw_panels(
        &p,
        &[
            Panel {
                title: format!("{name}: swing theta_X"),
                x_label: "t (s)".into(),
                y_label: "theta_X (deg)".into(),
                series: per_run(&|s| s.theta.x * deg, false),
                equal_axes: false,
            },
            Panel {
                title: format!("{name}: swing theta_Y"),
                x_label: "t (s)".into(),
                y_label: "theta_Y (deg)".into(),
                series: per_run(&|s| s.theta.y * deg, false),
                equal_axes: false,
            },
        ],
    )?;
    written.push(p);
    let p = dir.join(format!("{name}_xy.png"));
    let n = 2000;
    let l_end = plan.end();
    let mut series = vec![Series {
        label: "planned path".into(),
        points: (0..=n).map(|i| plan.position(l_end * i as f64 / n as f64)).map(|q| (q.x * 1e3, q.y * 1e3)).collect(),
        color: BLACK,
    }];
    for r in runs {
        let step = (r.samples.len() / 4000).max(1);
        series.push(Series {
            label: format!("platform, {}", r.controller.name()),
            points: r.samples.iter().step_by(step).map(|s| (s.q.x * 1e3, s.q.y * 1e3)).collect(),
            color: controller_color(r.controller),
        });
    }
    draw_panels(
        &p,
        &[Panel {
            title: format!("{name}: XY plane"),
            x_label: "x (mm)".into(),
            y_label: "y (mm)".into(),
            series,
            equal_axes: true,
        }],
    )?;
    written.push(p);
    Ok(written)
}
