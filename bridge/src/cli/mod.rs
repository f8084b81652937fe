//! The subcommands of `craneswing`, one module each, over the helpers they share: loading
//! a scenario (with its obstacle), the default rig, progress bars, live sources and the
//! real-time request.

use anyhow::{bail, Context, Result};
use craneswing_control::{Controller, Scenario};
use craneswing_vision::{Axis, Rig};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;

pub mod calibrate;
pub mod demo;
pub mod live;
pub mod offline;
pub mod record;
pub mod render;
pub mod robot_sim;
pub mod simulate;
pub mod stills;

/// OpenCV's and GStreamer's own warnings (a backend probed and not found, a pipeline's
/// caps negotiation) flood stderr on every camera open; they are kept quiet unless
/// `--verbose`, or unless the user set their variables. Must run before the first OpenCV
/// call, while the process has one thread.
pub fn quiet_libraries(verbose: bool) {
    if verbose {
        return;
    }
    for (var, value) in [("OPENCV_LOG_LEVEL", "ERROR"), ("OPENCV_VIDEOIO_DEBUG", "0"), ("GST_DEBUG", "*:1")] {
        if std::env::var_os(var).is_none() {
            std::env::set_var(var, value);
        }
    }
}

/// Load a scenario by built-in name or file path.
pub fn load_scenario(spec: &str) -> Result<Scenario> {
    if let Some(sc) = Scenario::builtin(spec) {
        return Ok(sc);
    }
    let path = Path::new(spec);
    if !path.exists() {
        bail!("scenario `{spec}` is neither a built-in (test1, test2, random-<seed>) nor an existing file");
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("reading scenario {}", path.display()))?;
    Ok(Scenario::from_toml_str(&text, &path.display().to_string())?)
}

/// Controllers by name (`off`, `drc`, … or `all`), in order, without repeats.
pub fn parse_controllers(names: &[String]) -> Result<Vec<Controller>> {
    let mut out = Vec::new();
    for n in names {
        if n == "all" {
            out.extend(Controller::ALL);
        } else {
            match Controller::from_name(n) {
                Some(c) => out.push(c),
                None => bail!("unknown controller `{n}`; use off, drc, drc-plus, zv, zvd, ei or all"),
            }
        }
    }
    out.dedup();
    Ok(out)
}

/// A progress bar in the project's style, `what` as its message.
pub fn progress_bar(total: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(total);
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// The rig's live cameras as frame sources; a `folder` source is refused (use `offline`).
pub fn live_sources(rig: &Rig) -> Result<Vec<(Axis, Box<dyn craneswing_vision::source::FrameSource>)>> {
    use craneswing_vision::source::CaptureSource;
    let mut v: Vec<(Axis, Box<dyn craneswing_vision::source::FrameSource>)> = Vec::new();
    for axis in [Axis::X, Axis::Y] {
        if let Some(cam) = rig.camera(axis) {
            if cam.source == craneswing_vision::SourceSpec::Folder {
                bail!("camera {axis:?} has source = \"folder\": a live run needs a camera (v4l2:, dc1394:, gstreamer:, file:); use `offline` for recordings");
            }
            v.push((axis, Box::new(CaptureSource::open(cam)?)));
        }
    }
    Ok(v)
}

/// `--realtime [--priority P] [--cpu N]` as a request; `--cpu` without `--realtime` is refused.
pub fn realtime_request(
    realtime: bool,
    priority: i32,
    cpu: Option<usize>,
) -> Result<Option<craneswing_bridge::rt::RealtimeRequest>> {
    if !realtime && cpu.is_some() {
        bail!("--cpu applies only with --realtime");
    }
    Ok(realtime.then_some(craneswing_bridge::rt::RealtimeRequest { priority, cpu }))
}

/// A scenario by built-in name or file, with the default obstacle when `obstacle` is set
/// and the scenario has none.
pub fn load_scenario_with_obstacle(spec: &str, obstacle: bool) -> Result<Scenario> {
    let mut sc = load_scenario(spec)?;
    if obstacle && sc.barrier.is_none() {
        sc.add_obstacle(1, 0.75).context("--obstacle")?;
    }
    Ok(sc)
}

/// The rig at `path`, or the demo's built-in one (`testdata/rig_small.toml`).
pub fn rig_or_default(path: Option<&Path>) -> Result<Rig> {
    Ok(match path {
        Some(p) => Rig::load(p)?,
        None => Rig::from_toml_str(craneswing_bridge::demo::DEFAULT_RIG, "built-in rig_small.toml")?,
    })
}

/// Create an output folder, naming it in the error.
pub fn create_out_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
}
