//! `craneswing demo`: the whole closed loop on this machine, over v1, RSI or EGM.

use super::*;
use anyhow::Result;
use craneswing_bridge::{plot, report};
use craneswing_vision::render::RenderParams;
use std::io::Write as _;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct DemoArgs {
    /// Built-in scenario or scenario TOML.
    #[arg(long, default_value = "test2")]
    scenario: String,
    /// Controllers: off, drc, drc-plus (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "off,drc")]
    controller: Vec<String>,
    /// Put the default obstacle on the path.
    #[arg(long)]
    obstacle: bool,
    /// Rig of the virtual cameras (default: testdata/rig_small.toml, built in).
    #[arg(long)]
    rig: Option<PathBuf>,
    /// Virtual camera frame rate (Hz).
    #[arg(long, default_value_t = 60.0)]
    fps: f64,
    /// One JSON object per run: the simulate keys plus frames, valid_fraction,
    /// latency_us_p50, latency_us_p99 (capture → reference out) and loop_jitter_us_p99.
    #[arg(long)]
    json: bool,
    /// Write the logs (CSV) and plots here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Show the virtual cameras with their detections in windows, when a display exists.
    #[arg(long)]
    show: bool,
    /// The robot link: v1 (craneswing clocks the loop at 1 kHz), rsi (KUKA RSI) or egm
    /// (ABB EGM), where robot-sim plays the robot and its 4 ms packets clock the loop.
    #[arg(long, default_value = "v1", value_parser = ["v1", "rsi", "egm"])]
    link: String,
    /// Run the control thread under SCHED_FIFO with locked memory (mlockall); without the
    /// permission, says what is missing and runs on.
    #[arg(long)]
    realtime: bool,
    /// SCHED_FIFO priority with --realtime (1–99).
    #[arg(long, default_value_t = craneswing_bridge::rt::DEFAULT_PRIORITY, value_parser = clap::value_parser!(i32).range(1..=99))]
    priority: i32,
    /// With --realtime: pin the control thread to this CPU.
    #[arg(long)]
    cpu: Option<usize>,
}

/// A scenario cable this much longer or shorter than the rig's (m) is reported.
const CABLE_MISMATCH_M: f64 = 1e-6;

pub fn run(a: DemoArgs) -> Result<()> {
    let sc = load_scenario_with_obstacle(&a.scenario, a.obstacle)?;
    let rig = rig_or_default(a.rig.as_deref())?;
    // The virtual cameras film the rig's cable, and robot-sim swings that one: a scenario
    // with another cable runs on the rig's (`demo::closed_loop_with`). Say so.
    if (sc.plant.cable_length - rig.cable_length).abs() > CABLE_MISMATCH_M {
        eprintln!(
            "warning: scenario {} has a {:.3} m cable, but the rig films a {:.3} m one and the closed loop runs that (the controller believes {:.3} m); give a rig with the scenario's cable (--rig) to run it as `simulate` does",
            sc.name,
            sc.plant.cable_length,
            rig.cable_length,
            sc.model_cable_length()
        );
    }
    let controllers = parse_controllers(&a.controller)?;
    let mut runs = Vec::new();
    for c in controllers {
        if !a.json {
            eprintln!(
                "running {} with {} in real time ({:.1} s)…",
                sc.name,
                c.name(),
                sc.start_time + sc.plan_end() + sc.residual_window
            );
        }
        let opts = craneswing_bridge::demo::DemoOptions {
            look: RenderParams::default(),
            fps: a.fps,
            show: a.show,
            realtime: realtime_request(a.realtime, a.priority, a.cpu)?,
            link: a.link.parse().map_err(|e| anyhow::anyhow!("--link: {e}"))?,
        };
        let r = craneswing_bridge::demo::closed_loop_with(&sc, &rig, c, &opts)?;
        if let Some(e) = &r.pipeline.error {
            eprintln!("warning: {} run ended early: {e}", c.name());
        }
        runs.push(r);
    }
    let mut out = craneswing_bridge::stdout::stdout();
    if a.json {
        for r in &runs {
            writeln!(out, "{}", craneswing_bridge::demo::demo_json(r))?;
        }
    } else {
        let plain: Vec<_> = runs.iter().map(|r| r.run.clone()).collect();
        write!(out, "{}", report::comparison_table(&plain))?;
        for r in &runs {
            // What drc-plus decided on its own, on stderr as `simulate` prints it.
            for e in &r.run.plus_events {
                if let Some(line) = report::plus_event_line(r.run.controller, e, sc.model_cable_length()) {
                    eprintln!("{line}");
                }
            }
            writeln!(out, "{}", craneswing_bridge::demo::pipeline_summary(r))?;
            if a.realtime {
                writeln!(out, "{}: {}", r.run.controller.name(), r.pipeline.realtime_summary())?;
            }
        }
    }
    if let Some(dir) = &a.out {
        create_out_dir(dir)?;
        let prefix = format!("demo-{}{}", sc.name, if sc.barrier.is_some() { "-obstacle" } else { "" });
        let mut plain = Vec::new();
        for r in &runs {
            let p = dir.join(format!("{prefix}_{}.csv", r.run.controller.name()));
            report::write_run_csv(&r.run, &p)?;
            let mut run = r.run.clone();
            run.scenario = prefix.clone();
            plain.push(run);
        }
        let files = plot::scenario_plots(&plain, &sc.path, dir)?;
        if !a.json {
            writeln!(out, "wrote {} CSV logs and {} plots to {}", runs.len(), files.len(), dir.display())?;
        }
    }
    Ok(())
}
