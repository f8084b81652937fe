//! Reports of simulation runs: the human comparison table, the `--json` contract
//! (docs/formats.md "simulate --json"), and the per-run CSV time series.

use crate::error::{BridgeError, Result};
use craneswing_control::plus::{FallbackReason, PlusEvent};
use craneswing_control::sweep::RandomRow;
use craneswing_control::{Metrics, Run};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::Path;

/// The JSON object of one run: exactly the keys of the `simulate --json` contract.
pub fn metrics_json(run: &Run) -> Value {
    let m: &Metrics = &run.metrics;
    json!({
        "scenario": run.scenario,
        "controller": run.controller.name(),
        "max_swing_rad": m.max_swing_rad,
        "rms_swing_moving_rad": m.rms_swing_moving_rad,
        "residual_peak_rad": m.residual_peak_rad,
        "completion_s": m.completion_s,
        "path_dev_m": m.path_dev_m,
        "tau_final_s": m.tau_final_s,
    })
}

/// The stderr line for what `drc-plus` decided on its own (`None` for routine replans).
/// `believed` is the cable length the scenario told the controller (m).
pub fn plus_event_line(controller: craneswing_control::Controller, e: &PlusEvent, believed: f64) -> Option<String> {
    let name = controller.name();
    match e {
        PlusEvent::Identified { t, omega, omega_std, cable_length, excitation } => Some(format!(
            "{name}: swing frequency identified at t = {t:.2} s: ω = {omega:.3} ± {omega_std:.3} rad/s, cable length {cable_length:.3} m (believed {believed:.3} m), excitation {excitation:.1}"
        )),
        PlusEvent::FellBack { t, l, reason } => Some(match reason {
            FallbackReason::Completion { end, off } => format!(
                "{name}: at t = {t:.2} s (l = {l:.2} s) the planned law would end {end:.2} s after the start, past the cap; {} runs from here",
                if *off { "the plan alone (the model predicts it less residual swing than DRC)" } else { "plain DRC's law" }
            ),
            FallbackReason::Peak { law, drc } => format!(
                "{name}: the planned law would swing {:.3}° on the way, not less than plain DRC's {:.3}° in the same model by the guard's margin; plain DRC's law runs",
                law.to_degrees(),
                drc.to_degrees()
            ),
            FallbackReason::Deviation { deviation, allowed } => format!(
                "{name}: at t = {t:.2} s (l = {l:.2} s) the swing strayed {:.3}° from the planned law's prediction (the model allows {:.3}°); plain DRC's law runs from here",
                deviation.to_degrees(),
                allowed.to_degrees()
            ),
        }),
        PlusEvent::Refused { t, cable_length, peak, target } => Some(format!(
            "{name}: at t = {t:.2} s the law for cable length {cable_length:.3} m would swing {:.3}°, more than plain DRC's {:.3}° in that model; the estimate is not adopted",
            peak.to_degrees(),
            target.to_degrees()
        )),
        PlusEvent::Partial { end, residual, off, drc } => Some(format!(
            "{name}: no law that cancels the swing ends by the cap and swings less than plain DRC on the way by the guard's margin; the law that leaves least by {end:.2} s after the start runs ({:.3}° in the believed model, against {:.3}° for the plan alone and {:.3}° for plain DRC)",
            residual.to_degrees(),
            off.to_degrees(),
            drc.to_degrees()
        )),
        PlusEvent::Replanned { .. } => None,
    }
}

/// The log line of a routine replan (`None` for any other event): what the new law leaves,
/// and what the one it replaced would have left from the same estimated state. `simulate`
/// logs it at info level (`--verbose`); where both are large, the swing had drifted out of
/// the law's reach before the replan came.
pub fn replan_line(controller: craneswing_control::Controller, e: &PlusEvent) -> Option<String> {
    match e {
        PlusEvent::Replanned { t, l, added_delay, residual, left, drift, peak, target, band } => Some(format!(
            "{}: replanned at t = {t:.3} s (l = {l:.3} s){}: the new law adds {added_delay:.3} s{}, swings at most {:.3}°{} and leaves {:.3}° in the believed model; the law in force would have left {:.3}°",
            controller.name(),
            drift.map_or(String::new(), |d| format!(", the swing {:.3}° adrift of the law's prediction", d.to_degrees())),
            if *band > 0.0 { format!(", cancels over ω ± {:.1} %", 100.0 * band) } else { String::new() },
            peak.to_degrees(),
            target.map_or(String::new(), |p| format!(" (peak target {:.3}°)", p.to_degrees())),
            residual.to_degrees(),
            left.to_degrees()
        )),
        _ => None,
    }
}

/// A readable table (degrees, millimetres, seconds) of several runs.
pub fn comparison_table(runs: &[Run]) -> String {
    let mut out = String::new();
    let opt =
        |v: Option<f64>, scale: f64, prec: usize| v.map_or("never".to_string(), |x| format!("{:.*}", prec, x * scale));
    if let Some(first) = runs.first() {
        let _ = writeln!(out, "scenario {}", first.scenario);
    }
    let _ = writeln!(
        out,
        "{:<10} {:>10} {:>12} {:>13} {:>12} {:>13} {:>9}",
        "controller", "max swing", "rms moving", "residual pk", "completion", "path dev", "tau final"
    );
    let _ = writeln!(
        out,
        "{:<10} {:>10} {:>12} {:>13} {:>12} {:>13} {:>9}",
        "", "(deg)", "(deg)", "(deg)", "(s)", "(mm)", "(s)"
    );
    let deg = 180.0 / std::f64::consts::PI;
    for r in runs {
        let m = &r.metrics;
        let _ = writeln!(
            out,
            "{:<10} {:>10.3} {:>12.3} {:>13} {:>12} {:>13.3} {:>9.3}",
            r.controller.name(),
            m.max_swing_rad * deg,
            m.rms_swing_moving_rad * deg,
            opt(m.residual_peak_rad, deg, 3),
            opt(m.completion_s, 1.0, 3),
            m.path_dev_m * 1e3,
            m.tau_final_s,
        );
    }
    out
}

/// Write the time series of one run as CSV (SI units, one row per control step):
/// `t,theta_x,theta_y,theta_x_meas,theta_y_meas,tau,l,x_ref,y_ref,x,y,load_x,load_y,load_z,contact`.
/// `theta_*_meas` are empty before the sensor's first value.
pub fn write_run_csv(run: &Run, path: &Path) -> Result<()> {
    let csv_err = |source| BridgeError::Csv { path: path.to_path_buf(), source };
    let mut w = csv::Writer::from_path(path).map_err(csv_err)?;
    w.write_record([
        "t",
        "theta_x",
        "theta_y",
        "theta_x_meas",
        "theta_y_meas",
        "tau",
        "l",
        "x_ref",
        "y_ref",
        "x",
        "y",
        "load_x",
        "load_y",
        "load_z",
        "contact",
    ])
    .map_err(csv_err)?;
    let f = |v: f64| format!("{v:.9e}");
    for s in &run.samples {
        let (mx, my) = s.theta_meas.map_or((String::new(), String::new()), |m| (f(m.x), f(m.y)));
        w.write_record([
            format!("{:.6}", s.t),
            f(s.theta.x),
            f(s.theta.y),
            mx,
            my,
            f(s.tau),
            f(s.l),
            f(s.q_ref.x),
            f(s.q_ref.y),
            f(s.q.x),
            f(s.q.y),
            f(s.load.x),
            f(s.load.y),
            f(s.load.z),
            (s.contact as u8).to_string(),
        ])
        .map_err(csv_err)?;
    }
    w.flush().map_err(|source| BridgeError::Io { path: path.to_path_buf(), source })?;
    Ok(())
}

/// The live log's header: `t,theta_x,theta_y,swing_age_s,tau,l,x_ref,y_ref,x,y,flags`.
pub const LIVE_LOG_HEADER: [&str; 11] =
    ["t", "theta_x", "theta_y", "swing_age_s", "tau", "l", "x_ref", "y_ref", "x", "y", "flags"];

/// A live control log being written (CSV, SI, one row per 1 ms step; t from the loop start;
/// angles empty while stale, positions empty before the robot's first state; flags by name,
/// `HOLD|STALE_SWING`, empty when none).
pub struct LiveLogWriter {
    w: csv::Writer<std::io::BufWriter<std::fs::File>>,
    path: std::path::PathBuf,
}

impl LiveLogWriter {
    /// Create the file and write the header.
    pub fn create(path: &Path) -> Result<Self> {
        let file =
            std::fs::File::create(path).map_err(|source| BridgeError::Io { path: path.to_path_buf(), source })?;
        let mut w = csv::Writer::from_writer(std::io::BufWriter::new(file));
        w.write_record(LIVE_LOG_HEADER).map_err(|source| BridgeError::Csv { path: path.to_path_buf(), source })?;
        Ok(Self { w, path: path.to_path_buf() })
    }

    /// One row; `start_ns` is the loop's start.
    pub fn write(&mut self, start_ns: i64, r: &crate::pipeline::LogRow) -> Result<()> {
        let f = |v: f64| if v.is_finite() { format!("{v:.9e}") } else { String::new() };
        self.w
            .write_record([
                format!("{:.6}", (r.t_ns - start_ns) as f64 / 1e9),
                f(r.theta.x),
                f(r.theta.y),
                r.swing_age_ns.map_or(String::new(), |a| format!("{:.6}", a as f64 / 1e9)),
                f(r.tau),
                f(r.l),
                f(r.q_ref.x),
                f(r.q_ref.y),
                f(r.q.x),
                f(r.q.y),
                craneswing_control::runtime::flags::names(r.flags),
            ])
            .map_err(|source| BridgeError::Csv { path: self.path.clone(), source })
    }

    /// Flush to the file.
    pub fn finish(mut self) -> Result<()> {
        self.w.flush().map_err(|source| BridgeError::Io { path: self.path.clone(), source })
    }
}

/// Write a live run's control log kept in memory ([`LiveLogWriter`] has the format).
pub fn write_live_log(report: &crate::pipeline::PipelineReport, path: &Path) -> Result<()> {
    let mut w = LiveLogWriter::create(path)?;
    for r in &report.log {
        w.write(report.start_ns, r)?;
    }
    w.finish()
}

/// The sending end of a log writer thread and its handle.
pub type LogWriterThread =
    (crossbeam_channel::Sender<(i64, crate::pipeline::LogRow)>, std::thread::JoinHandle<Result<()>>);

/// A `log-writer` thread streaming rows `(start_ns, row)` to `path` as they come, so the
/// control loop neither waits for the disk nor keeps the rows. It ends, flushing, when every
/// sender is dropped.
pub fn spawn_log_writer(path: &Path) -> Result<LogWriterThread> {
    let mut w = LiveLogWriter::create(path)?;
    let (tx, rx) = crossbeam_channel::bounded(crate::pipeline::LOG_QUEUE_ROWS);
    let handle = std::thread::Builder::new()
        .name("log-writer".into())
        .spawn(move || {
            for (start, row) in rx {
                w.write(start, &row)?;
            }
            w.finish()
        })
        .map_err(|source| BridgeError::Io { path: path.to_path_buf(), source })?;
    Ok((tx, handle))
}

/// The random-path study's section of `sweep.md`: how often drc-plus keeps each property,
/// the spread of each controller's metrics, and one line per case.
pub fn random_study_markdown(rows: &[RandomRow]) -> String {
    let deg = 180.0 / std::f64::consts::PI;
    let n = rows.len();
    let mut md = format!(
        "\n## Random paths ({n} seeded cases)\n\n`craneswing_control::random`: 2–5 segments of 0.05–1.5 m at 0.03–0.3 m/s, cables 0.3–3 m, the controller's length up to ±15 % off, 1–3 frames of latency, 0–2 mrad of noise. Seeds {}; run one again, with plots: `craneswing simulate --scenario random-<seed> --out DIR`. {}\n\n",
        match (rows.first(), rows.last()) {
            (Some(a), Some(b)) => format!("{}–{}", a.runs.case.seed, b.runs.case.seed),
            _ => "none".to_string(),
        },
        match rows.first().and_then(|r| r.runs.replan_delay) {
            Some(d) => format!("drc-plus's replans were put in force {d} s after they were asked for, as a live loop's planner thread returns them (`--replan-delay {d}`)."),
            None => "drc-plus's replans were solved in place (a live loop solves them on a thread of its own: `--replan-delay` runs them late).".to_string(),
        }
    );
    if let Some(k) = rows.first().map(|r| r.runs.noise_seed).filter(|k| *k != 0) {
        md.push_str(&format!("The sensor noise was drawn with `--noise-seed {k}` (XORed into each case's sensor seed; run one again with `--scenario random-<seed> --noise-seed {k}`).\n\n"));
    }
    let verdicts: Vec<_> = rows.iter().map(|r| r.runs.verdict()).collect();
    let count = |f: &dyn Fn(&craneswing_control::sweep::Verdict) -> bool| verdicts.iter().filter(|v| f(v)).count();
    md.push_str("| drc-plus keeps | cases |\n|---|---|\n");
    md.push_str(&format!("| max swing ≤ off's and drc's | {} / {n} |\n", count(&|v| v.max_swing)));
    md.push_str(&format!("| residual ≤ off's and drc's | {} / {n} |\n", count(&|v| v.residual)));
    md.push_str(&format!("| path deviation ≤ off's + 0.1 mm | {} / {n} |\n", count(&|v| v.path_dev)));
    md.push_str(&format!("| completion ≤ 2× the plan | {} / {n} |\n", count(&|v| v.completion)));
    md.push_str(&format!("| residual ≤ 0.3° | {} / {n} |\n", count(&|v| v.residual_goal)));
    md.push_str(&format!(
        "| (the guard handed over to plain DRC) | {} / {n} |\n",
        rows.iter().filter(|r| r.runs.fell_back()).count()
    ));
    // " (seed 4)", " (seeds 4, 105)", or nothing.
    let seeds_in_parens = |seeds: &[String]| match seeds {
        [] => String::new(),
        [one] => format!(" (seed {one})"),
        _ => format!(" (seeds {})", seeds.join(", ")),
    };
    let unreachable: Vec<String> =
        rows.iter().filter(|r| !r.goal_reachable_in_time()).map(|r| r.runs.case.seed.to_string()).collect();
    md.push_str(&format!(
        "\nNo law on the path, whatever the controller, can leave ≤ 0.3° and end within 2× the plan on {} of the {n} cases{}: the least residual any law leaves by then (`craneswing_control::bound`, from the linear pendulum alone) is above the goal. There the two properties conflict.\n",
        unreachable.len(),
        seeds_in_parens(&unreachable)
    ));
    // Where no law that only moves forward can, but some law may: such a law has to go back.
    let forward_only: Vec<String> = rows
        .iter()
        .filter(|r| r.goal_reachable_in_time() && !r.goal_reachable_forward_in_time())
        .map(|r| r.runs.case.seed.to_string())
        .collect();
    md.push_str(&match forward_only.len() {
        0 => "\nLaws that only move forward along the path (as drc-plus plans them: dwells and slow-downs) are ruled out on no other case.\n".to_string(),
        k => format!(
            "\nNo law that only moves forward along the path (as drc-plus plans them: dwells and slow-downs) can do both on {k} more case{}{}: there only a law that goes back along the path could.\n",
            if k == 1 { "" } else { "s" },
            seeds_in_parens(&forward_only)
        ),
    });
    let quantiles = |mut v: Vec<f64>| -> String {
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            return "–".into();
        }
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        format!("{:.3} / {:.3} / {:.3}", q(0.5), q(0.9), v[v.len() - 1])
    };
    let res = |m: &Metrics| m.residual_peak_rad.map_or(f64::INFINITY, |r| r * deg);
    let comp =
        |m: &Metrics, r: &RandomRow| m.completion_s.map_or(f64::INFINITY, |c| c / r.runs.case.scenario.plan_end());
    md.push_str("\n| median / 90 % / worst | off | drc | drc-plus |\n|---|---|---|---|\n");
    let line = |name: &str, f: &dyn Fn(&RandomRow, &Metrics) -> f64| {
        format!(
            "| {name} | {} | {} | {} |\n",
            quantiles(rows.iter().map(|r| f(r, &r.runs.off)).collect()),
            quantiles(rows.iter().map(|r| f(r, &r.runs.drc)).collect()),
            quantiles(rows.iter().map(|r| f(r, &r.runs.plus)).collect())
        )
    };
    md.push_str(&line("residual (deg)", &|_, m| res(m)));
    md.push_str(&line("max swing (deg)", &|_, m| m.max_swing_rad * deg));
    md.push_str(&line("completion (× plan)", &|r, m| comp(m, r)));
    md.push_str(&line("path deviation (mm)", &|_, m| m.path_dev_m * 1e3));
    md.push_str("\n| seed | segments | plan (s) | axis speed (m/s) | cable (m) | length error | residual off / drc / plus (deg) | least any law leaves by 2× (deg) | max off / drc / plus (deg) | plus completion (× plan) | drc-plus keeps |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (r, v) in rows.iter().zip(&verdicts) {
        let sc = &r.runs.case.scenario;
        let segments = match &sc.path {
            craneswing_control::PlannedPath::Polyline(p) => p.points().len() - 1,
            craneswing_control::PlannedPath::FigureEight(_) => 0,
        };
        md.push_str(&format!(
            "| {} | {segments} | {:.1} | {:.3} | {:.2} | {:+.1} % | {:.3} / {:.3} / {:.3} | {} | {:.3} / {:.3} / {:.3} | {:.2} | {} |\n",
            r.runs.case.seed,
            sc.plan_end(),
            r.runs.case.axis_speed,
            sc.plant.cable_length,
            100.0 * r.runs.case.length_error,
            res(&r.runs.off),
            res(&r.runs.drc),
            res(&r.runs.plus),
            r.least_residual_by_limit.map_or("none ends".to_string(), |b| format!("{:.3}", b * deg)),
            r.runs.off.max_swing_rad * deg,
            r.runs.drc.max_swing_rad * deg,
            r.runs.plus.max_swing_rad * deg,
            comp(&r.runs.plus, r),
            if v.all() { "all".to_string() } else { format!("all but {}", v.failed().join(", ")) }
        ));
    }
    md
}

/// The random-path study's CSV (SI, one row per case and controller) and plot: each
/// controller's residual, max swing, completion and path deviation over the cases, sorted
/// (a distribution curve: the further right and lower, the better). Returns the files.
pub fn write_random_study(rows: &[RandomRow], dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    use craneswing_control::Controller;
    let io = |p: &Path, source| BridgeError::Io { path: p.to_path_buf(), source };
    let mut csv = String::from("seed,segments,plan_s,axis_speed,cable_length_m,length_error,latency_frames,noise_rad,controller,max_swing_rad,residual_peak_rad,completion_s,path_dev_m,fell_back,replan_delay_s,noise_seed,least_residual_by_limit_rad,least_residual_forward_by_limit_rad\n");
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.6e}"));
    for r in rows {
        let sc = &r.runs.case.scenario;
        let segments = match &sc.path {
            craneswing_control::PlannedPath::Polyline(p) => p.points().len() - 1,
            craneswing_control::PlannedPath::FigureEight(_) => 0,
        };
        for (c, m) in
            [(Controller::Off, &r.runs.off), (Controller::Drc, &r.runs.drc), (Controller::DrcPlus, &r.runs.plus)]
        {
            csv.push_str(&format!(
                "{},{segments},{:.4},{:.5},{:.4},{:.5},{},{:.3e},{},{:.6e},{},{},{:.6e},{},{},{},{},{}\n",
                r.runs.case.seed,
                sc.plan_end(),
                r.runs.case.axis_speed,
                sc.plant.cable_length,
                r.runs.case.length_error,
                sc.sensor.latency_samples,
                sc.sensor.noise_std,
                c.name(),
                m.max_swing_rad,
                opt(m.residual_peak_rad),
                opt(m.completion_s),
                m.path_dev_m,
                c == Controller::DrcPlus && r.runs.fell_back(),
                if c == Controller::DrcPlus {
                    r.runs.replan_delay.map_or(String::new(), |d| d.to_string())
                } else {
                    String::new()
                },
                r.runs.noise_seed,
                opt(r.least_residual_by_limit),
                opt(r.least_residual_forward_by_limit)
            ));
        }
    }
    let mut files = Vec::new();
    let p = dir.join("random.csv");
    std::fs::write(&p, csv).map_err(|e| io(&p, e))?;
    files.push(p);
    let deg = 180.0 / std::f64::consts::PI;
    // One value per case, sorted: a distribution curve.
    let distribution = |label: &str, mut v: Vec<f64>, color| {
        v.sort_by(f64::total_cmp);
        crate::plot::Series {
            label: label.into(),
            points: v.iter().enumerate().map(|(i, y)| (i as f64 + 1.0, *y)).collect(),
            color,
        }
    };
    let sorted = |f: &dyn Fn(&RandomRow, &Metrics) -> f64| -> Vec<crate::plot::Series> {
        let pick = |c: Controller, r: &RandomRow| -> f64 {
            match c {
                Controller::Off => f(r, &r.runs.off),
                Controller::Drc => f(r, &r.runs.drc),
                _ => f(r, &r.runs.plus),
            }
        };
        [Controller::Off, Controller::Drc, Controller::DrcPlus]
            .into_iter()
            .map(|c| {
                distribution(c.name(), rows.iter().map(|r| pick(c, r)).collect(), crate::plot::controller_color(c))
            })
            .collect()
    };
    let panel = |title: &str, y: &str, series| crate::plot::Panel {
        title: format!("{} random paths: {title}, sorted", rows.len()),
        x_label: "case (sorted by the value)".into(),
        y_label: y.into(),
        series,
        equal_axes: false,
    };
    let png = dir.join("sweep_random.png");
    crate::plot::draw_panels(
        &png,
        &[
            panel("residual swing (4 s after the end)", "deg", {
                let mut s = sorted(&|_, m| m.residual_peak_rad.unwrap_or(f64::NAN) * deg);
                // The floor no controller can go below if it ends within 2× the plan.
                s.push(distribution(
                    "least any law leaves by 2× the plan",
                    rows.iter().map(|r| r.least_residual_by_limit.unwrap_or(f64::NAN) * deg).collect(),
                    plotters::style::RGBColor(0, 150, 136),
                ));
                s
            }),
            panel("max swing", "deg", sorted(&|_, m| m.max_swing_rad * deg)),
            panel(
                "completion",
                "× plan",
                sorted(&|r, m| m.completion_s.unwrap_or(f64::NAN) / r.runs.case.scenario.plan_end()),
            ),
            panel("path deviation", "mm", sorted(&|_, m| m.path_dev_m * 1e3)),
        ],
    )?;
    files.push(png);
    Ok(files)
}

/// Write the robustness study: `sweep.csv`, `sweep.md`, and one PNG per scenario and
/// parameter with each metric against the parameter; with `random` rows, the random-path
/// study too (`random.csv`, `sweep_random.png`, its section of `sweep.md`). Returns the
/// files written.
pub fn write_sweep(
    rows: &[craneswing_control::sweep::SweepRow],
    random: &[RandomRow],
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>> {
    use craneswing_control::sweep::Parameter;
    use craneswing_control::Controller;
    let io = |p: &Path, source| BridgeError::Io { path: p.to_path_buf(), source };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let mut files = Vec::new();
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.6e}"));
    let mut csv = String::from("scenario,parameter,value,controller,max_swing_rad,rms_swing_moving_rad,residual_peak_rad,completion_s,path_dev_m,tau_final_s\n");
    for r in rows {
        let m = &r.metrics;
        csv.push_str(&format!(
            "{},{},{},{},{:.6e},{:.6e},{},{},{:.6e},{:.6e}\n",
            r.scenario,
            r.parameter.name(),
            r.value,
            r.controller.name(),
            m.max_swing_rad,
            m.rms_swing_moving_rad,
            opt(m.residual_peak_rad),
            opt(m.completion_s),
            m.path_dev_m,
            m.tau_final_s
        ));
    }
    let p = dir.join("sweep.csv");
    std::fs::write(&p, csv).map_err(|e| io(&p, e))?;
    files.push(p);
    let deg = 180.0 / std::f64::consts::PI;
    let mut md = String::from("# Robustness study (`craneswing simulate --sweep`)\n\nEach parameter varied alone around the default simulation. Degrees, mm, seconds.\n");
    let scenarios: Vec<String> = rows.iter().map(|r| r.scenario.clone()).fold(Vec::new(), |mut v, s| {
        if !v.contains(&s) {
            v.push(s);
        }
        v
    });
    for sc in &scenarios {
        for (param, values) in Parameter::grid() {
            md.push_str(&format!("\n## {sc}: {}\n\n| value | controller | max swing | RMS moving | residual | completion | path dev |\n|---|---|---|---|---|---|---|\n", param.name()));
            for v in &values {
                for r in rows.iter().filter(|r| &r.scenario == sc && r.parameter == param && r.value == *v) {
                    let m = &r.metrics;
                    md.push_str(&format!(
                        "| {v} | {} | {:.3} | {:.3} | {} | {} | {:.3} |\n",
                        r.controller.name(),
                        m.max_swing_rad * deg,
                        m.rms_swing_moving_rad * deg,
                        m.residual_peak_rad.map_or("never".into(), |x| format!("{:.3}", x * deg)),
                        m.completion_s.map_or("never".into(), |x| format!("{x:.2}")),
                        m.path_dev_m * 1e3
                    ));
                }
            }
            // One figure per scenario and parameter: four metrics against the parameter.
            let metric = |f: &dyn Fn(&craneswing_control::Metrics) -> f64| -> Vec<crate::plot::Series> {
                Controller::ALL
                    .iter()
                    .map(|c| crate::plot::Series {
                        label: c.name().into(),
                        points: rows
                            .iter()
                            .filter(|r| &r.scenario == sc && r.parameter == param && r.controller == *c)
                            .map(|r| (r.value, f(&r.metrics)))
                            .collect(),
                        color: crate::plot::controller_color(*c),
                    })
                    .collect()
            };
            let x = param.name().to_string();
            let panel = |title: &str, y: &str, s| crate::plot::Panel {
                title: format!("{sc}: {title}"),
                x_label: x.clone(),
                y_label: y.into(),
                series: s,
                equal_axes: false,
            };
            let png = dir.join(format!("sweep_{sc}_{}.png", param.name()));
            crate::plot::draw_panels(
                &png,
                &[
                    panel("max swing", "deg", metric(&|m| m.max_swing_rad * deg)),
                    panel(
                        "residual swing (4 s after the end)",
                        "deg",
                        metric(&|m| m.residual_peak_rad.unwrap_or(f64::NAN) * deg),
                    ),
                    panel("path deviation", "mm", metric(&|m| m.path_dev_m * 1e3)),
                    panel("completion", "s", metric(&|m| m.completion_s.unwrap_or(f64::NAN))),
                ],
            )?;
            files.push(png);
        }
    }
    if !random.is_empty() {
        md.push_str(&random_study_markdown(random));
        files.extend(write_random_study(random, dir)?);
    }
    let p = dir.join("sweep.md");
    std::fs::write(&p, md).map_err(|e| io(&p, e))?;
    files.push(p);
    Ok(files)
}
