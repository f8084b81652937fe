//! The real-time pipeline, the live shell around [`craneswing_control::Runtime`]:
//!
//! ```text
//! cam-x ─┐  (capture + measure, one named thread per camera)
//!        ├─► pairing ──► drc-1khz ──UDP──► robot
//! cam-y ─┘                  ▲                │
//!                           └──── state ◄────┘
//! ```
//!
//! Every rule of the running controller (first sample, stale data, link loss, missed ticks,
//! hoisting, ending) is the runtime's; this module holds only I/O: threads, channels, the
//! clock, the socket, the log file and the statistics.
//! - **Channels** are crossbeam, bounded.
//!   - camera → pairing: capacity 16. A full queue blocks the camera thread, which cannot
//!     happen while pairing (microseconds per sample) keeps up.
//!   - pairing → DRC: capacity 4, drop-oldest. The pairing stage discards the oldest queued
//!     sample, so the DRC loop always finds the newest and never waits for a camera.
//!   - DRC → log writer: capacity [`LOG_QUEUE_ROWS`], try-send; a row that finds it full is
//!     counted in [`PipelineReport::log_rows_dropped`], never waited for.
//! - **The clock:** a drift-free 1 ms schedule; the runtime's time is the tick's due time.
//!   Ticks missed by an overrun are handed to the runtime, which holds for them.
//! - **Memory:** latency and jitter go into fixed-size histograms ([`crate::stats`]), and
//!   the log streams to its file, so a run of any length holds a flat memory. Rows are kept
//!   in memory only when asked ([`PipelineConfig::keep_log`], for `demo` and the tests).

use crate::clock::{monotonic_ns, Schedule};
use crate::error::{BridgeError, Result};
use crate::protocol::{Packet, Reference, SequenceFilter};
use crate::rt::{RealtimeOutcome, RealtimeRequest};
use crate::stats::LatencyStats;
use craneswing_control::plus::{PlanRequest, SolvedPlan};
use craneswing_control::runtime::{flags, EndReason, Runtime, RuntimeSettings, Tick};
use craneswing_control::{Controller, Scenario};
use craneswing_link::{ClockedSession, LinkError, LinkKind, RobotFrame, RobotSocket, SessionConfig};
use craneswing_vision::calibrate::axis_name;
use craneswing_vision::detect::Detector;
use craneswing_vision::detect::DetectorParams;
use craneswing_vision::measure::{LivePairer, Method, PlaneMeasurement};
use craneswing_vision::offline::{detector_params_for, measure_frame};
use craneswing_vision::source::FrameSource;
use craneswing_vision::{Axis, CameraConfig, Rig};
use nalgebra::Vector2;
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Rows the log writer's queue holds (8 s at 1 kHz) before rows are dropped and counted.
pub const LOG_QUEUE_ROWS: usize = 8192;
/// A camera delivering this many wrong-size frames in a row ends the run with an error.
const WRONG_SIZE_FRAMES: u32 = 10;
/// A camera with this many errors in a row is taken as stopped.
const CAMERA_ERRORS: u32 = 30;
/// With `--realtime`, the camera and pairing threads run this far below the control thread:
/// they feed it, but must never preempt it.
const SENSING_PRIORITY_BELOW: i32 = 10;

/// Put a sensing thread (camera, pairing) under SCHED_FIFO below the control thread.
fn sensing_realtime(req: Option<RealtimeRequest>, name: &str) {
    if let Some(r) = req {
        let out = crate::rt::make_current_thread_realtime((r.priority - SENSING_PRIORITY_BELOW).max(1), None);
        for e in out.refused {
            tracing::debug!("{name}: --realtime: {e}");
        }
    }
}

/// Pipeline settings.
#[derive(Debug, Clone)]
pub struct PipelineConfig {
    /// Cameras and cable.
    pub rig: Rig,
    /// Path and controller settings.
    pub scenario: Scenario,
    /// `Off` streams the plan; `Drc` and `DrcPlus` re-time it (any controller of
    /// [`Controller`] runs).
    pub controller: Controller,
    /// The robot controller's address (v1), or the address to listen on for the robot's
    /// packets (RSI, EGM).
    pub robot: SocketAddr,
    /// The link's protocol: v1 is clocked by craneswing at 1 kHz, RSI and EGM by the robot.
    pub link: LinkKind,
    /// The world frame on the robot's base frame (RSI, EGM corrections are in the robot's).
    pub robot_frame: RobotFrame,
    /// The robot's cycle (ns) for RSI and EGM: its control steps are 1 ms each.
    pub cycle_ns: i64,
    /// Swing data older than this is stale (ns). Default 100 ms.
    pub stale_after_ns: i64,
    /// Robot link silence that counts as lost (ns). Default 100 ms.
    pub link_timeout_ns: i64,
    /// End with an error when no valid swing sample arrived for this long (ns); `None`:
    /// never. Default 5 s.
    pub swing_timeout_ns: Option<i64>,
    /// Stop after this long (s), if the plan has not completed and its residual window
    /// passed by then; default the simulator's: start + 2 L + residual window + 2 s.
    pub max_seconds: Option<f64>,
    /// Show each camera with its detection in a window (~15 Hz), if a display exists.
    pub show: bool,
    /// Stream the control log to this CSV file as the run goes.
    pub log_path: Option<PathBuf>,
    /// Also keep every log row in memory ([`PipelineReport::log`]), for short runs.
    pub keep_log: bool,
    /// Run the control thread under SCHED_FIFO with locked memory.
    pub realtime: Option<RealtimeRequest>,
    /// Show the run's progress on stderr (a status line, once a second).
    pub progress: bool,
}

impl PipelineConfig {
    /// Defaults for a rig, scenario, controller and robot.
    pub fn new(rig: Rig, scenario: Scenario, controller: Controller, robot: SocketAddr) -> Self {
        let robot_frame = RobotFrame { origin_mm: scenario.robot.origin_mm, yaw_deg: scenario.robot.yaw_deg };
        Self {
            rig,
            scenario,
            controller,
            robot,
            link: LinkKind::V1,
            robot_frame,
            cycle_ns: craneswing_link::session::DEFAULT_CYCLE_NS,
            stale_after_ns: 100_000_000,
            link_timeout_ns: 100_000_000,
            swing_timeout_ns: Some(5_000_000_000),
            max_seconds: None,
            show: false,
            log_path: None,
            keep_log: true,
            realtime: None,
            progress: false,
        }
    }

    /// The plan's top speed (m/s), sampled every 1 ms of the path: the jump guard's bound.
    pub fn max_path_speed(&self) -> f64 {
        self.scenario.path.max_step_speed(1e-3).max(1e-3)
    }

    fn runtime_settings(&self) -> RuntimeSettings {
        let mut s = RuntimeSettings::for_scenario(&self.scenario);
        s.stale_after_s = self.stale_after_ns as f64 / 1e9;
        s.link_timeout_s = self.link_timeout_ns as f64 / 1e9;
        s.swing_timeout_s = self.swing_timeout_ns.map(|ns| ns as f64 / 1e9);
        if let Some(m) = self.max_seconds {
            s.max_time_s = m;
        }
        s.defer_replans = true;
        s
    }
}

/// One control step of the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogRow {
    /// Tick time (ns, monotonic).
    pub t_ns: i64,
    /// Swing used (rad); NaN when none.
    pub theta: Vector2<f64>,
    /// Age of the newest valid swing sample at the tick's due time (ns); `None` before the
    /// first. Slightly negative when a late tick found a sample captured after its due time.
    pub swing_age_ns: Option<i64>,
    /// τ (s).
    pub tau: f64,
    /// l (s).
    pub l: f64,
    /// Reference sent (m).
    pub q_ref: Vector2<f64>,
    /// Actual position from the robot's last state (m); NaN before the first.
    pub q: Vector2<f64>,
    /// [`flags`] of the tick (the protocol's bits and the log-only ones).
    pub flags: u32,
}

/// What a run measured.
#[derive(Debug, Clone, Default)]
pub struct PipelineReport {
    /// Monotonic start of the control loop (ns).
    pub start_ns: i64,
    /// One row per control tick, with [`PipelineConfig::keep_log`].
    pub log: Vec<LogRow>,
    /// Control ticks run (missed ones not included).
    pub ticks: u64,
    /// Frames measured, per camera (x, y).
    pub frames: [u64; 2],
    /// Frames in which the cable was found, per camera.
    pub frames_valid: [u64; 2],
    /// Swing samples produced by pairing, and those with an angle.
    pub samples: (u64, u64),
    /// Capture → measurement (µs), every frame.
    pub capture_to_measure_us: LatencyStats,
    /// Measurement → DRC tick that consumed it (µs).
    pub measure_to_drc_us: LatencyStats,
    /// Capture → reference out (µs), for each sample the loop acted on.
    pub capture_to_ref_us: LatencyStats,
    /// Tick lateness (µs), every tick.
    pub jitter_us: LatencyStats,
    /// Ticks that overran a whole period.
    pub overruns: u64,
    /// Ticks missed by those overruns (held).
    pub missed_ticks: u64,
    /// Ticks held for stale swing data.
    pub stale_ticks: u64,
    /// Robot link counters.
    pub link: crate::protocol::LinkStats,
    /// Samples dropped between pairing and DRC (the loop took only the newest).
    pub dropped_samples: u64,
    /// RSI/EGM: packet arrival → answer sent (µs), every cycle.
    pub answer_us: LatencyStats,
    /// RSI/EGM: answers that went out later than one robot cycle after the packet.
    pub deadlines_missed: u64,
    /// RSI/EGM: corrections the jump guard clamped (a bug to look into; never sent).
    pub clamped: u64,
    /// References the socket refused to send (the robot not there yet shows as link loss).
    pub send_errors: u64,
    /// Log rows that found the writer's queue full.
    pub log_rows_dropped: u64,
    /// Why the run ended.
    pub end: Option<EndReason>,
    /// Why the run ended early, if it did (link lost, robot silent, no swing, a camera).
    pub error: Option<String>,
    /// Frames drawn in `--show` windows.
    pub frames_shown: u64,
    /// The control thread's scheduling, with `realtime`.
    pub realtime: Option<RealtimeOutcome>,
    /// Whether memory was locked, or why not, with `realtime`.
    pub memory_locked: Option<std::result::Result<(), String>>,
    /// What drc-plus decided on its own (identification, replans, hand-overs to plain DRC).
    pub plus_events: Vec<craneswing_control::plus::PlusEvent>,
}

impl PipelineReport {
    /// `policy SCHED_FIFO/80, memory locked, jitter µs p50 … p99 … max …, overruns N`.
    pub fn realtime_summary(&self) -> String {
        let policy = self.realtime.as_ref().map_or("SCHED_OTHER (not requested)".to_string(), |r| {
            let mut s = r.policy.clone();
            if let Some(c) = r.cpu {
                s.push_str(&format!(" on CPU {c}"));
            }
            s
        });
        let mem = match &self.memory_locked {
            Some(Ok(())) => "memory locked",
            Some(Err(_)) => "memory not locked",
            None => "memory not locked (not requested)",
        };
        let q = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.0}"));
        if !self.answer_us.is_empty() {
            // Robot-clocked: what matters is how soon the answer follows the robot's packet.
            let a = &self.answer_us;
            return format!(
                "policy {policy}, {mem}; packet→answer µs p50 {} p99 {} max {}; deadlines missed {}; cycles lost {}",
                q(a.quantile(0.5)),
                q(a.quantile(0.99)),
                q(a.max()),
                self.deadlines_missed,
                self.overruns
            );
        }
        let j = &self.jitter_us;
        format!(
            "policy {policy}, {mem}; loop jitter µs p50 {} p99 {} max {}; overruns {} ({} ticks missed)",
            q(j.quantile(0.5)),
            q(j.quantile(0.99)),
            q(j.max()),
            self.overruns,
            self.missed_ticks
        )
    }
}

struct CamMsg {
    axis: Axis,
    t_capture_ns: i64,
    t_measured_ns: i64,
    plane: Option<PlaneMeasurement>,
}

#[derive(Debug, Clone, Copy)]
struct SwingMsg {
    t_capture_ns: i64,
    t_measured_ns: i64,
    theta: Option<Vector2<f64>>,
}

type ShowTx = crossbeam_channel::Sender<craneswing_vision::show::ShowFrame>;

/// What the control loop publishes for a status line: plain atomics, stored every
/// [`PROGRESS_EVERY_TICKS`] ticks, so the loop never waits for whoever reads them.
#[derive(Debug, Default)]
struct Progress {
    ticks: std::sync::atomic::AtomicU64,
    l_us: std::sync::atomic::AtomicI64,
    stale_ticks: std::sync::atomic::AtomicU64,
    samples: std::sync::atomic::AtomicU64,
    valid: std::sync::atomic::AtomicU64,
}

/// The control loop publishes its progress this often (ticks).
const PROGRESS_EVERY_TICKS: u64 = 100;

/// A fault that ends the run, raised by any thread; the control loop polls `raised`.
#[derive(Debug, Default)]
struct Fault {
    raised: AtomicBool,
    message: Mutex<Option<String>>,
}

impl Fault {
    fn raise(&self, message: String) {
        if let Ok(mut m) = self.message.lock() {
            m.get_or_insert(message);
        }
        self.raised.store(true, Ordering::Release);
    }

    fn message(&self) -> Option<String> {
        self.message.lock().ok().and_then(|m| m.clone())
    }
}

#[allow(clippy::too_many_arguments)]
fn spawn_camera(
    axis: Axis,
    mut source: Box<dyn FrameSource>,
    cam: CameraConfig,
    params: DetectorParams,
    tx: crossbeam_channel::Sender<CamMsg>,
    stop: Arc<AtomicBool>,
    show: Option<ShowTx>,
    fault: Arc<Fault>,
    realtime: Option<RealtimeRequest>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    let name = if axis == Axis::X { "cam-x" } else { "cam-y" };
    std::thread::Builder::new().name(name.into()).spawn(move || {
        sensing_realtime(realtime, name);
        let mut det = Detector::new(params);
        let mut errors = 0;
        let mut wrong_size = 0;
        let mut show_dropped = 0u64;
        while !stop.load(Ordering::Relaxed) {
            match source.next_frame() {
                Ok(Some(f)) => {
                    errors = 0;
                    let size = f.frame.size();
                    let size_ok = size == (cam.width as usize, cam.height as usize);
                    wrong_size = if size_ok { 0 } else { wrong_size + 1 };
                    if wrong_size == WRONG_SIZE_FRAMES {
                        fault.raise(format!(
                            "camera {} delivers {}×{} frames; the rig says {}×{} (camera.{}.width/height)",
                            axis_name(axis),
                            size.0,
                            size.1,
                            cam.width,
                            cam.height,
                            axis_name(axis)
                        ));
                    }
                    let (detection, plane) = if size_ok {
                        let (d, p) = measure_frame(&mut det, &cam, &f.frame, f.t_ns);
                        (d.ok(), p)
                    } else {
                        (None, None)
                    };
                    if let Some(s) = show.as_ref().filter(|_| f.seq % 4 == 0) {
                        let caption = match &detection {
                            Some(d) => format!("frame {}  slope {:+.4}  rows {:.0}%", f.seq, d.b, d.coverage * 100.0),
                            None => format!("frame {}  no cable", f.seq),
                        };
                        let shown = s.try_send(craneswing_vision::show::ShowFrame {
                            axis,
                            frame: f.frame.clone(),
                            roi: (cam.roi_top, cam.roi_rows),
                            detection,
                            caption,
                        });
                        // The window may lag or be closed: dropping a frame is its contract.
                        show_dropped += shown.is_err() as u64;
                    }
                    let msg = CamMsg { axis, t_capture_ns: f.t_ns, t_measured_ns: monotonic_ns(), plane };
                    if tx.send(msg).is_err() {
                        break;
                    }
                }
                Ok(None) => {
                    tracing::info!("{name}: end of stream");
                    break;
                }
                Err(e) => {
                    tracing::warn!("{name}: {e}");
                    errors += 1;
                    if errors >= CAMERA_ERRORS {
                        fault.raise(format!("camera {}: {CAMERA_ERRORS} errors in a row, last: {e}", axis_name(axis)));
                        break;
                    }
                }
            }
        }
        if show_dropped > 0 {
            tracing::debug!("{name}: {show_dropped} frames not shown (window busy)");
        }
    })
}

/// Run the closed loop with these frame sources until the plan completes (plus the
/// residual window), `max_seconds`, or a fault (link lost, no swing data, a camera).
pub fn run_pipeline(cfg: &PipelineConfig, sources: Vec<(Axis, Box<dyn FrameSource>)>) -> Result<PipelineReport> {
    let io = |e: std::io::Error| BridgeError::Io { path: "pipeline".into(), source: e };
    let stop = Arc::new(AtomicBool::new(false));
    let fault = Arc::new(Fault::default());
    let (cam_tx, cam_rx) = crossbeam_channel::bounded::<CamMsg>(16);
    let (swing_tx, swing_rx) = crossbeam_channel::bounded::<SwingMsg>(4);
    let mut joins = Vec::new();
    let show = if cfg.show && craneswing_vision::show::display_available() {
        Some(craneswing_vision::show::spawn_show().map_err(io)?)
    } else {
        if cfg.show {
            tracing::warn!("--show: no display (DISPLAY/WAYLAND_DISPLAY unset); running without windows");
        }
        None
    };
    for (axis, src) in sources {
        let cam = cfg
            .rig
            .camera(axis)
            .cloned()
            .ok_or_else(|| BridgeError::Config(format!("the rig has no camera {axis:?}")))?;
        let show_tx = show.as_ref().map(|s| s.0.clone());
        // The rig's diameter is a width hint; without one the detector measures it.
        let params = detector_params_for(&cam, &cfg.rig);
        joins.push(
            spawn_camera(axis, src, cam, params, cam_tx.clone(), stop.clone(), show_tx, fault.clone(), cfg.realtime)
                .map_err(io)?,
        );
    }
    drop(cam_tx);
    let only_y = cfg.rig.camera_x.is_none();
    let drain = swing_rx.clone();
    let realtime = cfg.realtime;
    let pairing = std::thread::Builder::new()
        .name("pairing".into())
        .spawn(move || {
            sensing_realtime(realtime, "pairing");
            let mut pairer = LivePairer::new(50_000_000);
            let (mut frames, mut valid, mut cap_to_meas, mut samples, mut dropped) =
                ([0u64; 2], [0u64; 2], LatencyStats::new(), (0u64, 0u64), 0u64);
            for m in cam_rx.iter() {
                let i = if m.axis == Axis::X { 0 } else { 1 };
                frames[i] += 1;
                valid[i] += m.plane.is_some() as u64;
                cap_to_meas.record_us((m.t_measured_ns - m.t_capture_ns) as f64 / 1e3);
                let est = match (m.axis, m.plane) {
                    (Axis::Y, Some(p)) if !only_y => {
                        pairer.push_y(p);
                        continue;
                    }
                    (Axis::Y, None) if !only_y => continue,
                    (_, Some(p)) if m.axis == Axis::X => Some(pairer.pair_x(&p)),
                    (_, Some(p)) => {
                        Some(craneswing_vision::measure::combine(None, Some(&p.normal_in_world), Vector2::zeros()))
                    }
                    (_, None) => None,
                };
                let theta = est
                    .filter(|e| e.method != Method::Invalid)
                    .map(|e| Vector2::new(e.theta_x.unwrap_or(0.0), e.theta_y.unwrap_or(0.0)))
                    .filter(|t| t.x.is_finite() && t.y.is_finite());
                samples.0 += 1;
                samples.1 += theta.is_some() as u64;
                let mut msg = SwingMsg { t_capture_ns: m.t_capture_ns, t_measured_ns: m.t_measured_ns, theta };
                while let Err(crossbeam_channel::TrySendError::Full(back)) = swing_tx.try_send(msg) {
                    msg = back;
                    if drain.try_recv().is_ok() {
                        dropped += 1;
                    }
                }
            }
            (frames, valid, cap_to_meas, samples, dropped)
        })
        .map_err(io)?;
    let logger = match &cfg.log_path {
        Some(p) => Some(crate::report::spawn_log_writer(p)?),
        None => None,
    };
    let cfg2 = cfg.clone();
    let fault2 = fault.clone();
    let progress = Arc::new(Progress::default());
    let progress2 = progress.clone();
    let log_tx = logger.as_ref().map(|l| l.0.clone());
    let control = std::thread::Builder::new()
        .name("drc-1khz".into())
        .spawn(move || control_loop(&cfg2, swing_rx, &fault2, log_tx, &progress2))
        .map_err(io)?;
    if cfg.progress {
        show_progress(cfg, &control, &progress);
    }
    let result = control.join().map_err(|_| BridgeError::Config("the control loop panicked".into()))?;
    stop.store(true, Ordering::Relaxed);
    for j in joins {
        if j.join().is_err() {
            tracing::error!("a camera thread panicked");
        }
    }
    let (frames, valid, cap_to_meas, samples, dropped) =
        pairing.join().map_err(|_| BridgeError::Config("pairing panicked".into()))?;
    let shown = match show {
        Some((tx, join)) => {
            drop(tx);
            join.join().unwrap_or(0)
        }
        None => 0,
    };
    let mut report = result?;
    if let Some((tx, join)) = logger {
        drop(tx);
        join.join().map_err(|_| BridgeError::Config("the log writer panicked".into()))??;
    }
    report.frames_shown = shown;
    report.frames = frames;
    report.frames_valid = valid;
    report.capture_to_measure_us = cap_to_meas;
    report.samples = samples;
    report.dropped_samples = dropped;
    if let (Some(EndReason::NoSwing { seen }), Some(e)) = (report.end, report.error.as_mut()) {
        e.push_str(&format!(
            " (camera x: {} frames, {} with the cable; camera y: {} frames, {} with the cable{})",
            frames[0],
            valid[0],
            frames[1],
            valid[1],
            if seen { "" } else { "; no valid sample ever arrived" }
        ));
    }
    Ok(report)
}

/// A status line on stderr until the control thread ends.
fn show_progress<T>(cfg: &PipelineConfig, control: &std::thread::JoinHandle<T>, p: &Progress) {
    let bar = indicatif::ProgressBar::new_spinner();
    let l_end = cfg.scenario.path.end();
    let mut last_print = std::time::Instant::now();
    while !control.is_finished() {
        std::thread::sleep(std::time::Duration::from_millis(200));
        let (ticks, l) = (p.ticks.load(Ordering::Relaxed), p.l_us.load(Ordering::Relaxed) as f64 / 1e6);
        let (samples, valid) = (p.samples.load(Ordering::Relaxed), p.valid.load(Ordering::Relaxed));
        let msg = format!(
            "{:.1} s: l = {l:.2} / {l_end:.2} s, swing samples {samples} ({valid} valid), stale ticks {}",
            ticks as f64 / 1e3,
            p.stale_ticks.load(Ordering::Relaxed)
        );
        if bar.is_hidden() {
            // Not a terminal: a plain line every 5 s, for logs.
            if last_print.elapsed() >= std::time::Duration::from_secs(5) {
                eprintln!("{msg}");
                last_print = std::time::Instant::now();
            }
        } else {
            bar.set_message(msg);
            bar.tick();
        }
    }
    bar.finish_and_clear();
}

/// drc-plus replans on a thread of its own (a full replan takes 12–21 ms, a quick one 3–8 ms):
/// the loop hands out requests and puts the laws in force when they come back.
struct Planner {
    requests: crossbeam_channel::Sender<(u64, PlanRequest)>,
    laws: crossbeam_channel::Receiver<(u64, SolvedPlan)>,
    handle: std::thread::JoinHandle<()>,
}

impl Planner {
    fn spawn() -> std::io::Result<Self> {
        let (req_tx, req_rx) = crossbeam_channel::unbounded::<(u64, PlanRequest)>();
        let (law_tx, law_rx) = crossbeam_channel::unbounded::<(u64, SolvedPlan)>();
        let handle = std::thread::Builder::new().name("drc-plus-planner".into()).spawn(move || {
            for (id, req) in req_rx {
                if law_tx.send((id, req.solve())).is_err() {
                    break;
                }
            }
        })?;
        Ok(Self { requests: req_tx, laws: law_rx, handle })
    }

    /// Hand out the runtime's request, put returned laws in force at `t`.
    fn serve(&self, rt: &mut Runtime, t: f64) {
        while let Ok((id, plan)) = self.laws.try_recv() {
            rt.offer_plan(t, id, plan);
        }
        if let Some(r) = rt.take_plan_request() {
            if self.requests.send(r).is_err() {
                tracing::error!("drc-plus-planner has stopped; the law runs on unreplanned");
            }
        }
    }

    fn stop(self) {
        drop(self.requests);
        drop(self.laws);
        if self.handle.join().is_err() {
            tracing::error!("drc-plus-planner panicked");
        }
    }
}

/// What both loops share: the runtime, the planner, the statistics, the log, and the
/// mapping of the monotonic clock onto the runtime's.
struct ControlCore<'a> {
    cfg: &'a PipelineConfig,
    rt: Runtime,
    planner: Option<Planner>,
    report: PipelineReport,
    swing_rx: crossbeam_channel::Receiver<SwingMsg>,
    fault: &'a Fault,
    log_tx: Option<crossbeam_channel::Sender<(i64, LogRow)>>,
    progress: &'a Progress,
    /// Monotonic time (ns) of the runtime's t = 0.
    zero_ns: i64,
    swing_samples: (u64, u64),
    /// The newest sample taken since the last reference went out.
    fresh: Option<SwingMsg>,
}

impl<'a> ControlCore<'a> {
    fn new(
        cfg: &'a PipelineConfig,
        swing_rx: crossbeam_channel::Receiver<SwingMsg>,
        fault: &'a Fault,
        log_tx: Option<crossbeam_channel::Sender<(i64, LogRow)>>,
        progress: &'a Progress,
    ) -> Result<Self> {
        let io = |e: std::io::Error| BridgeError::Io { path: "drc-plus-planner".into(), source: e };
        let rt = Runtime::new(&cfg.scenario, cfg.controller, cfg.runtime_settings())?;
        let planner = match cfg.controller {
            Controller::DrcPlus => Some(Planner::spawn().map_err(io)?),
            _ => None,
        };
        let mut report = PipelineReport::default();
        if let Some(req) = cfg.realtime {
            report.memory_locked = Some(crate::rt::lock_memory());
            let out = crate::rt::make_current_thread_realtime(req.priority, req.cpu);
            for r in report.memory_locked.iter().filter_map(|m| m.as_ref().err()).chain(&out.refused) {
                tracing::warn!("--realtime: {r}; running on without it");
            }
            report.realtime = Some(out);
        }
        if cfg.keep_log {
            report.log.reserve((rt.scenario().sim_duration() * 1000.0).min(4e6) as usize);
        }
        let zero_ns = monotonic_ns();
        report.start_ns = zero_ns;
        Ok(Self {
            cfg,
            rt,
            planner,
            report,
            swing_rx,
            fault,
            log_tx,
            progress,
            zero_ns,
            swing_samples: (0, 0),
            fresh: None,
        })
    }

    /// The runtime's time (s) of a monotonic instant.
    fn rt_time(&self, ns: i64) -> f64 {
        (ns - self.zero_ns) as f64 / 1e9
    }

    /// Hand every swing sample that arrived to the runtime, at its capture time.
    fn take_swing(&mut self, now_ns: i64) {
        while let Ok(m) = self.swing_rx.try_recv() {
            self.report.measure_to_drc_us.record_us((now_ns - m.t_measured_ns) as f64 / 1e3);
            self.swing_samples.0 += 1;
            if let Some(theta) = m.theta {
                self.swing_samples.1 += 1;
                self.rt.swing(self.rt_time(m.t_capture_ns), theta);
                self.fresh = Some(m);
            }
        }
    }

    /// One runtime tick at `t` (s) after `missed` held ticks, logged.
    fn tick(&mut self, t: f64, missed: u32) -> Tick {
        if let Some(p) = &self.planner {
            p.serve(&mut self.rt, t);
        }
        if self.fault.raised.load(Ordering::Acquire) && self.rt.ended().is_none() {
            self.rt.abort();
            self.report.error = self.fault.message();
        }
        let tick = self.rt.tick(t, missed);
        let row = LogRow {
            t_ns: self.zero_ns + (t * 1e9).round() as i64,
            theta: tick.theta.unwrap_or(Vector2::new(f64::NAN, f64::NAN)),
            swing_age_ns: tick.swing_age_s.map(|a| (a * 1e9) as i64),
            tau: tick.tau,
            l: tick.l,
            q_ref: tick.q_ref,
            q: tick.q.unwrap_or(Vector2::new(f64::NAN, f64::NAN)),
            flags: tick.flags,
        };
        if self.cfg.keep_log {
            self.report.log.push(row);
        }
        if let Some(tx) = &self.log_tx {
            if tx.try_send((self.zero_ns, row)).is_err() {
                self.report.log_rows_dropped += 1;
            }
        }
        let k = self.rt.counts().ticks;
        if k.is_multiple_of(PROGRESS_EVERY_TICKS) {
            let p = self.progress;
            p.ticks.store((t * 1e3) as u64, Ordering::Relaxed);
            p.l_us.store((tick.l * 1e6) as i64, Ordering::Relaxed);
            p.stale_ticks.store(self.rt.counts().stale_ticks, Ordering::Relaxed);
            p.samples.store(self.swing_samples.0, Ordering::Relaxed);
            p.valid.store(self.swing_samples.1, Ordering::Relaxed);
        }
        tick
    }

    /// A reference went out: the capture → reference latency of the samples it used.
    fn sent(&mut self) {
        if let Some(m) = self.fresh.take() {
            self.report.capture_to_ref_us.record_us((monotonic_ns() - m.t_capture_ns) as f64 / 1e3);
        }
    }

    /// The run ended: say why.
    fn ended(&mut self, end: EndReason) {
        self.report.end = Some(end);
        let peer = match self.cfg.link {
            LinkKind::V1 => self.cfg.robot.to_string(),
            k => format!("{}@{}", k.name(), self.cfg.robot),
        };
        let msg = match end {
            EndReason::LinkLost { heard: true } => Some(format!(
                "robot link {peer} silent for more than {} ms: reference held, stopped",
                2 * self.cfg.link_timeout_ns / 1_000_000
            )),
            EndReason::LinkLost { heard: false } => Some(format!("robot at {peer} never answered")),
            EndReason::NoSwing { .. } => Some(format!(
                "no valid swing sample for {:.1} s: reference held, stopped",
                self.cfg.swing_timeout_ns.unwrap_or(0) as f64 / 1e9
            )),
            EndReason::Completed | EndReason::TimeLimit | EndReason::Aborted => None,
        };
        if self.report.error.is_none() {
            self.report.error = msg;
        }
    }

    fn finish(mut self) -> PipelineReport {
        let c = self.rt.counts();
        self.report.ticks = c.ticks;
        self.report.stale_ticks = c.stale_ticks;
        self.report.plus_events = self.rt.plus_events().to_vec();
        if let Some(p) = self.planner.take() {
            p.stop();
        }
        self.report
    }
}

fn control_loop(
    cfg: &PipelineConfig,
    swing_rx: crossbeam_channel::Receiver<SwingMsg>,
    fault: &Fault,
    log_tx: Option<crossbeam_channel::Sender<(i64, LogRow)>>,
    progress: &Progress,
) -> Result<PipelineReport> {
    match cfg.link {
        LinkKind::V1 => v1_loop(cfg, ControlCore::new(cfg, swing_rx, fault, log_tx, progress)?),
        LinkKind::Rsi | LinkKind::Egm => {
            robot_clocked_loop(cfg, ControlCore::new(cfg, swing_rx, fault, log_tx, progress)?)
        }
    }
}

/// Protocol v1: craneswing's own 1 kHz clock; the robot answers with its state.
fn v1_loop(cfg: &PipelineConfig, mut core: ControlCore) -> Result<PipelineReport> {
    let io = |e: std::io::Error| BridgeError::Io { path: format!("robot link {}", cfg.robot).into(), source: e };
    let bind: SocketAddr = if cfg.robot.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" }
        .parse()
        .map_err(|_| BridgeError::Config("bind address".into()))?;
    let socket = UdpSocket::bind(bind).map_err(io)?;
    socket.connect(cfg.robot).map_err(io)?;
    socket.set_nonblocking(true).map_err(io)?;
    let start = core.zero_ns;
    let mut sched = Schedule::new(start, 1_000_000);
    let session: u32 = (start as u32).wrapping_mul(2_246_822_519) | 1;
    let mut seq = 0u32;
    let mut filter = SequenceFilter::new(1_000_000_000);
    let mut buf = [0u8; 512];
    loop {
        let (k, _, late) = sched.wait();
        let missed = sched.skip_missed();
        core.report.overruns += (missed > 0) as u64;
        core.report.missed_ticks += missed;
        core.report.jitter_us.record_us(late as f64 / 1e3);
        // The runtime's clock is the tick's due time: k ms after the start.
        let t = (k + missed) as f64 * 1e-3;
        let now = monotonic_ns();
        core.take_swing(now);
        loop {
            match socket.recv(&mut buf) {
                Ok(n) => match Packet::decode(&buf[..n]) {
                    Ok(Packet::State(s)) if filter.accept(s.session, s.seq, now).is_ok() => {
                        core.rt.robot_state(t, Vector2::new(s.x, s.y), Some(s.cable_length));
                    }
                    Ok(_) => {}
                    Err(_) => filter.stats.malformed += 1,
                },
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                // ICMP port unreachable surfaces as ConnectionRefused: the robot is not there (yet).
                Err(_) => break,
            }
        }
        let tick = core.tick(t, missed as u32);
        seq = seq.wrapping_add(1);
        let pkt = Packet::Reference(Reference {
            session,
            seq,
            t_ns: now,
            x: tick.q_ref.x,
            y: tick.q_ref.y,
            flags: tick.flags & flags::PROTOCOL_MASK,
        });
        if let Err(e) = socket.send(&pkt.encode()) {
            // The robot not being there yet (ICMP unreachable) shows up as link loss.
            core.report.send_errors += 1;
            tracing::trace!("robot link send: {e}");
        }
        core.sent();
        if let Some(end) = tick.end {
            core.ended(end);
            break;
        }
    }
    // Clean stop: the final reference, flagged STOP, a few times against loss.
    if let Some(last) = core.rt.last().copied() {
        for _ in 0..3 {
            seq = seq.wrapping_add(1);
            let pkt = Packet::Reference(Reference {
                session,
                seq,
                t_ns: monotonic_ns(),
                x: last.q_ref.x,
                y: last.q_ref.y,
                flags: flags::STOP | flags::HOLD,
            });
            if socket.send(&pkt.encode()).is_err() {
                core.report.send_errors += 1;
            }
        }
    }
    core.report.link = filter.stats;
    Ok(core.finish())
}

/// Control steps per robot cycle are `cycle / CONTROL_STEP_NS`: four for a 4 ms cycle.
const CONTROL_STEP_NS: i64 = 1_000_000;
/// How long the robot-clocked loop waits for a packet before it looks at its timeouts.
const CLOCKED_POLL: std::time::Duration = std::time::Duration::from_millis(2);
/// The runtime's clock follows the robot's cycles; the monotonic instant it is mapped to
/// may drift up by this much per cycle (ns), which tracks a robot clock up to 2500 ppm slower.
const CLOCK_RELAX_NS: i64 = 10_000;

/// RSI and EGM: each robot packet clocks the loop. The control work of a cycle is the
/// cycle's 1 ms runtime steps (four for 4 ms); the answer is the reference at the cycle's
/// end, sent at once. Cycles the robot reports lost are held (missed ticks).
fn robot_clocked_loop(cfg: &PipelineConfig, mut core: ControlCore) -> Result<PipelineReport> {
    let io = |e: std::io::Error| BridgeError::Io { path: format!("robot link {}", cfg.robot).into(), source: e };
    let mut session_cfg = SessionConfig::new(cfg.scenario.path.start(), cfg.max_path_speed());
    session_cfg.frame = cfg.robot_frame;
    session_cfg.timeout_ns = cfg.link_timeout_ns;
    let mut session: Box<dyn ClockedSession> = match cfg.link {
        LinkKind::Rsi => Box::new(craneswing_link::RsiSession::new(session_cfg).map_err(link_err)?),
        _ => Box::new(craneswing_link::EgmSession::new(session_cfg).map_err(link_err)?),
    };
    let cycle_ns = cfg.cycle_ns;
    let steps = (cycle_ns / CONTROL_STEP_NS).max(1);
    let mut socket = RobotSocket::bind(cfg.robot).map_err(io)?;
    let (mut rx, mut tx) = (vec![0u8; 4096], Vec::with_capacity(1024));
    let start = core.zero_ns;
    // Cycles since the first packet, and the monotonic offset of the runtime's t = 0.
    let mut cycle: i64 = -1;
    let mut offset_ns: Option<i64> = None;
    loop {
        let got = socket.recv(&mut rx, CLOCKED_POLL).map_err(io)?;
        let arrival = monotonic_ns();
        if let Some(n) = got {
            // Malformed, out-of-order or absurd packets are counted by the session, never acted on.
            let Ok(sample) = session.on_packet(&rx[..n], arrival) else { continue };
            let lost = if cycle < 0 { 0 } else { sample.lost as i64 };
            cycle += 1 + lost;
            // The cycle's end on the runtime's clock; the monotonic instant it maps to follows
            // the earliest arrivals (network delay only adds), relaxed for a slower robot clock.
            let t_end_ns = (cycle + 1) * cycle_ns;
            let seen = arrival - start - t_end_ns;
            let off = offset_ns.map_or(seen, |o| (o + CLOCK_RELAX_NS).min(seen));
            offset_ns = Some(off);
            core.zero_ns = start + off;
            core.take_swing(arrival);
            let t_end = t_end_ns as f64 / 1e9;
            let dt = CONTROL_STEP_NS as f64 / 1e9;
            core.rt.robot_state(t_end - (steps - 1) as f64 * dt, sample.q_world, None);
            let mut last = None;
            for i in 0..steps {
                let missed = if i == 0 { (lost * steps) as u32 } else { 0 };
                let t = t_end - (steps - 1 - i) as f64 * dt;
                let tick = core.tick(t, missed);
                let done = tick.end.is_some();
                last = Some(tick);
                if done {
                    break;
                }
            }
            let Some(tick) = last else { continue };
            core.report.missed_ticks += (lost * steps) as u64;
            core.report.overruns += (lost > 0) as u64;
            match session.answer(tick.q_ref, &mut tx) {
                Ok(a) => {
                    core.report.clamped += a.clamped as u64;
                    if let Err(e) = socket.reply(a.bytes) {
                        core.report.send_errors += 1;
                        tracing::trace!("robot link reply: {e}");
                    }
                }
                Err(e) => {
                    core.report.send_errors += 1;
                    tracing::debug!("robot link answer: {e}");
                }
            }
            let answer_ns = monotonic_ns() - arrival;
            core.report.answer_us.record_us(answer_ns as f64 / 1e3);
            core.report.deadlines_missed += (answer_ns > cycle_ns) as u64;
            core.sent();
            if let Some(end) = tick.end {
                // No final answer: a real controller stops on its own when the answers stop.
                core.ended(end);
                break;
            }
        }
        if session.timed_out(monotonic_ns(), start) {
            core.ended(EndReason::LinkLost { heard: session.heard() });
            break;
        }
    }
    let c = session.counters();
    core.report.link = crate::protocol::LinkStats {
        accepted: c.accepted,
        lost: c.lost,
        malformed: c.malformed + c.absurd,
        old: c.out_of_order,
        ..Default::default()
    };
    Ok(core.finish())
}

fn link_err(e: LinkError) -> BridgeError {
    BridgeError::Config(format!("robot link: {e}"))
}
