//! `craneswing`: the command-line front end.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use craneswing_bridge::{plot, report};
use craneswing_control::{simulate, Controller, Scenario};
use craneswing_vision::offline::{percentiles, process_recording, truth_errors, write_angle_csv, OfflineOptions};
use craneswing_vision::render::RenderParams;
use craneswing_vision::synth::{sweep_trajectory, write_recording, SynthOptions, Trajectory};
use craneswing_vision::{Axis, Rig};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write as _;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(name = "craneswing", version, about = "Vision-based swing sensing and Delayed Reference Control for cranes")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario in closed loop and compare controllers.
    Simulate(SimulateArgs),
    /// Render synthetic camera frames of a simulated swing into a recording folder.
    Render(RenderArgs),
    /// Measure the swing in a recorded image folder; write the angle CSV.
    Offline(OfflineArgs),
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Built-in scenario or scenario TOML whose swing is filmed (ignored with --sweep).
    #[arg(long, default_value = "test1")]
    scenario: String,
    /// Controller flying the scenario.
    #[arg(long, default_value = "off")]
    controller: String,
    /// Rig file: cameras and cable.
    #[arg(long)]
    rig: PathBuf,
    /// Output recording folder.
    #[arg(long)]
    out: PathBuf,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Frame rate (Hz).
    #[arg(long, default_value_t = 60.0)]
    fps: f64,
    /// First frame time on the scenario clock (s).
    #[arg(long, default_value_t = 0.0)]
    from: f64,
    /// Recording length (s).
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// Camera y frames lag camera x frames by this (ms): unsynchronised cameras.
    #[arg(long, default_value_t = 7.3)]
    y_offset_ms: f64,
    /// Noise σ (grey levels of 255).
    #[arg(long, default_value_t = 2.0)]
    noise: f64,
    /// Cable contrast (fraction of the background).
    #[arg(long, default_value_t = 0.6)]
    contrast: f64,
    /// Blur σ (px).
    #[arg(long, default_value_t = 0.8)]
    blur: f64,
    /// Illumination gradient across the width (fraction).
    #[arg(long, default_value_t = 0.25)]
    gradient: f64,
    /// Add a wall edge and a bracket to every frame.
    #[arg(long)]
    clutter: bool,
    /// Hide the cable from FROM to TO seconds (repeatable), e.g. --hide 0.5:0.6.
    #[arg(long, value_parser = parse_range)]
    hide: Vec<(f64, f64)>,
    /// Write frame N of a camera truncated, e.g. --corrupt y:10 (repeatable).
    #[arg(long, value_parser = parse_corrupt)]
    corrupt: Vec<(Axis, usize)>,
    /// Bits per pixel: 8 or 16.
    #[arg(long, default_value_t = 8)]
    bit_depth: u8,
    /// Write RGB frames.
    #[arg(long)]
    colour: bool,
    /// A static angle sweep (a 5×5 grid of ±0.15 rad poses) instead of the scenario.
    #[arg(long)]
    sweep: bool,
}

#[derive(clap::Args)]
struct OfflineArgs {
    /// Recording folder (rig.toml, cam_x/, cam_y/).
    dir: PathBuf,
    /// Rig file (default DIR/rig.toml).
    #[arg(long)]
    rig: Option<PathBuf>,
    /// Angle CSV to write (default DIR/angles.csv).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write overlay PNGs (band, detected points, fitted line) into this folder.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Print latency percentiles and, with truth.csv, the angle error.
    #[arg(long)]
    stats: bool,
}

fn parse_range(s: &str) -> std::result::Result<(f64, f64), String> {
    let (a, b) = s.split_once(':').ok_or("expected FROM:TO in seconds")?;
    let (a, b): (f64, f64) = (a.parse().map_err(|_| "bad FROM")?, b.parse().map_err(|_| "bad TO")?);
    if b <= a {
        return Err("TO must be after FROM".into());
    }
    Ok((a, b))
}

fn parse_corrupt(s: &str) -> std::result::Result<(Axis, usize), String> {
    let (c, n) = s.split_once(':').ok_or("expected x:N or y:N")?;
    let axis = match c {
        "x" => Axis::X,
        "y" => Axis::Y,
        _ => return Err("camera must be x or y".into()),
    };
    Ok((axis, n.parse().map_err(|_| "N must be a frame index")?))
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// Built-in scenario (`test1`, `test2`) or a scenario TOML file.
    #[arg(long, default_value = "test1")]
    scenario: String,
    /// Controllers to run: off, drc, zv, zvd, ei, or all (comma-separated list allowed).
    #[arg(long, value_delimiter = ',', default_value = "all")]
    controller: Vec<String>,
    /// Put the default obstacle on the path (test1: a compliant barrier at 75 % of the
    /// second segment).
    #[arg(long)]
    obstacle: bool,
    /// Print one JSON object per run (the metrics contract) instead of the table.
    #[arg(long)]
    json: bool,
    /// Write CSV time series, metrics.jsonl and PNG plots into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_env("CRANESWING_LOG").unwrap_or_else(|_| "warn".into()))
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(a) => run_simulate(a),
        Command::Render(a) => run_render(a),
        Command::Offline(a) => run_offline(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// Load a scenario by built-in name or file path.
fn load_scenario(spec: &str) -> Result<Scenario> {
    if let Some(sc) = Scenario::builtin(spec) {
        return Ok(sc);
    }
    let path = Path::new(spec);
    if !path.exists() {
        bail!("scenario `{spec}` is neither a built-in (test1, test2) nor an existing file");
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("reading scenario {}", path.display()))?;
    Ok(Scenario::from_toml_str(&text, &path.display().to_string())?)
}

fn parse_controllers(names: &[String]) -> Result<Vec<Controller>> {
    let mut out = Vec::new();
    for n in names {
        if n == "all" {
            out.extend(Controller::ALL);
        } else {
            match Controller::from_name(n) {
                Some(c) => out.push(c),
                None => bail!("unknown controller `{n}`; use off, drc, zv, zvd, ei or all"),
            }
        }
    }
    out.dedup();
    Ok(out)
}

fn run_simulate(a: SimulateArgs) -> Result<()> {
    let mut sc = load_scenario(&a.scenario)?;
    if a.obstacle && sc.barrier.is_none() {
        sc.add_obstacle(1, 0.75).context("--obstacle")?;
    }
    let controllers = parse_controllers(&a.controller)?;
    let mut runs = Vec::new();
    for c in controllers {
        let run = simulate(&sc, c).with_context(|| format!("simulating {} with {}", sc.name, c.name()))?;
        runs.push(run);
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.json {
        for r in &runs {
            writeln!(out, "{}", report::metrics_json(r))?;
        }
    } else {
        write!(out, "{}", report::comparison_table(&runs))?;
    }
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let prefix = if sc.barrier.is_some() { format!("{}-obstacle", sc.name) } else { sc.name.clone() };
        let mut jsonl = String::new();
        for r in &mut runs {
            let p = dir.join(format!("{prefix}_{}.csv", r.controller.name()));
            report::write_run_csv(r, &p)?;
            jsonl.push_str(&report::metrics_json(r).to_string());
            jsonl.push('\n');
        }
        let mp = dir.join(format!("{prefix}_metrics.jsonl"));
        std::fs::write(&mp, jsonl).with_context(|| format!("writing {}", mp.display()))?;
        for r in &mut runs {
            r.scenario = prefix.clone();
        }
        let files = plot::scenario_plots(&runs, &sc.path, dir)?;
        if !a.json {
            writeln!(out, "wrote {} CSV files, {} and {} plots to {}", runs.len(), mp.display(), files.len(), dir.display())?;
        }
    }
    Ok(())
}

fn progress_bar(total: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(total);
    pb.set_style(ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta})").unwrap_or_else(|_| ProgressStyle::default_bar()).progress_chars("=> "));
    pb.set_message(what.to_string());
    pb
}

fn run_render(a: RenderArgs) -> Result<()> {
    let rig = Rig::load(&a.rig)?;
    let mut opts = SynthOptions {
        fps: a.fps,
        y_offset_s: a.y_offset_ms * 1e-3,
        start_s: a.from,
        seconds: a.seconds,
        look: RenderParams { background: 190.0, gradient: a.gradient, contrast: a.contrast, blur_sigma_px: a.blur, noise_std: a.noise, clutter: a.clutter },
        hidden: a.hide.clone(),
        corrupt: a.corrupt.clone(),
        bit_depth: a.bit_depth,
        colour: a.colour,
        seed: a.seed,
    };
    let traj = if a.sweep {
        let v = [-0.15, -0.075, 0.0, 0.075, 0.15];
        let poses: Vec<(f64, f64)> = v.iter().flat_map(|x| v.iter().map(move |y| (*x, *y))).collect();
        let hold = 1.0 / a.fps;
        // Synchronised cameras a quarter into each hold: both see the same pose.
        opts.start_s = 0.25 * hold;
        opts.y_offset_s = 0.0;
        opts.seconds = poses.len() as f64 * hold;
        sweep_trajectory(&poses, hold, nalgebra::Vector2::new(0.03, -0.02))
    } else {
        let mut sc = load_scenario(&a.scenario)?;
        sc.plant.cable_length = rig.cable_length;
        let c = Controller::from_name(&a.controller).with_context(|| format!("unknown controller `{}`", a.controller))?;
        sc.duration = Some(sc.duration.unwrap_or(0.0).max(a.from + a.seconds + 0.1));
        Trajectory::from_run(&simulate(&sc, c)?)
    };
    let n = (opts.seconds * opts.fps).round() as u64 * (rig.camera_x.is_some() as u64 + rig.camera_y.is_some() as u64);
    let pb = progress_bar(n, "render");
    let summary = write_recording(&a.out, &rig, &traj, &opts, &mut |d, _| pb.set_position(d as u64))?;
    pb.finish_and_clear();
    println!("wrote {} frames × {} cameras and truth.csv to {}", summary.frames, summary.cameras, a.out.display());
    Ok(())
}

fn run_offline(a: OfflineArgs) -> Result<()> {
    if !a.dir.is_dir() {
        bail!("{}: not a folder", a.dir.display());
    }
    let rig_path = a.rig.clone().unwrap_or_else(|| a.dir.join("rig.toml"));
    let rig = Rig::load(&rig_path)?;
    let opts = OfflineOptions { overlay_dir: a.overlay.clone(), max_gap_s: None };
    let pb = progress_bar(0, "offline");
    let report = process_recording(&a.dir, &rig, &opts, &mut |d, t| {
        pb.set_length(t as u64);
        pb.set_position(d as u64);
    })?;
    pb.finish_and_clear();
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("angles.csv"));
    write_angle_csv(&out, &report.rows)?;
    let valid = report.rows.iter().filter(|r| r.valid).count();
    let two = report.rows.iter().filter(|r| r.method == "two_view").count();
    println!("{} samples ({} valid, {} two-view) written to {}", report.rows.len(), valid, two, out.display());
    if a.stats {
        let lat: Vec<f64> = report.frames_x.iter().chain(&report.frames_y).filter_map(|f| f.latency_us).collect();
        if let Some((p50, p90, p99, max)) = percentiles(&lat) {
            println!("latency_us p50={p50:.1} p90={p90:.1} p99={p99:.1} max={max:.1} n={}", lat.len());
        }
        if let Some((rms, max, n)) = truth_errors(&report) {
            println!("error_rad rms={rms:.3e} max={max:.3e} n={n}");
        }
    }
    Ok(())
}
