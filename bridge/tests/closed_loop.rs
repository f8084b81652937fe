//! The whole loop on loopback, in real time: robot-sim + virtual cameras + vision + DRC +
//! UDP. These assert behaviour (swing reduced, reference held on the path, clean stop),
//! never timing.

use craneswing_bridge::demo::{closed_loop, DEFAULT_RIG};
use craneswing_bridge::pipeline::{run_pipeline, PipelineConfig};
use craneswing_bridge::protocol::{ref_flags, Packet, Reference};
use craneswing_bridge::robot_sim::{RobotSim, RobotSimConfig};
use craneswing_bridge::vcam::VirtualCamera;
use craneswing_control::{Controller, PlannedPath, Polyline, Scenario};
use craneswing_vision::render::RenderParams;
use craneswing_vision::source::FrameSource;
use craneswing_vision::{Axis, Rig};
use nalgebra::Vector2;
use std::net::UdpSocket;
use std::time::Duration;

fn rig() -> Rig {
    Rig::from_toml_str(DEFAULT_RIG, "rig_small").unwrap()
}

/// An L-shaped path of 1.2 s with a 1.5 s residual window.
fn short() -> Scenario {
    let mut sc = Scenario::test1();
    sc.name = "short".into();
    sc.path = PlannedPath::Polyline(
        Polyline::with_axis_speed(vec![Vector2::zeros(), Vector2::new(0.06, 0.0), Vector2::new(0.06, 0.06)], 0.1)
            .unwrap(),
    );
    sc.residual_window = 1.5;
    sc
}

fn robot(sc: &Scenario, silent_after_ticks: Option<u64>) -> RobotSim {
    RobotSim::spawn(RobotSimConfig {
        listen: "127.0.0.1:0".parse().unwrap(),
        plant: sc.plant,
        start: sc.path.start(),
        barrier: sc.barrier,
        watchdog_ns: 50_000_000,
        record: true,
        silent_after_ticks,
        hoist: None,
        realtime_priority: None,
    })
    .unwrap()
}

fn cameras(rig: &Rig, sim: &RobotSim, seconds: f64) -> Vec<(Axis, Box<dyn FrameSource>)> {
    let end = craneswing_bridge::clock::monotonic_ns() + (seconds * 1e9) as i64;
    [(Axis::X, 0i64), (Axis::Y, 7_300_000)]
        .into_iter()
        .map(|(a, off)| {
            let cam = rig.camera(a).unwrap().clone();
            let v = VirtualCamera::new(
                cam,
                rig.cable_length,
                rig.cable_diameter,
                RenderParams::default(),
                sim.snapshot_handle(),
                60.0,
                off,
                5,
            )
            .until(end);
            (a, Box::new(v) as Box<dyn FrameSource>)
        })
        .collect()
}

/// Measured (`craneswing demo` on the same path, twice): max swing 3.56° → 2.23° (×1.6),
/// RMS while moving 1.74° → 0.91° (×1.9), as `simulate` predicts (3.56° → 2.24°, 1.74° → 0.91°).
#[test]
fn drc_lowers_the_swing_with_vision_in_the_loop() {
    let sc = short();
    let rig = rig();
    let off = closed_loop(&sc, &rig, Controller::Off, &RenderParams::default(), 60.0, false).unwrap();
    let drc = closed_loop(&sc, &rig, Controller::Drc, &RenderParams::default(), 60.0, false).unwrap();
    let (mo, md) = (&off.run.metrics, &drc.run.metrics);
    assert!(mo.rms_swing_moving_rad / md.rms_swing_moving_rad >= 1.6, "rms off {mo:?} drc {md:?}");
    assert!(mo.max_swing_rad / md.max_swing_rad >= 1.3, "max off {mo:?} drc {md:?}");
    assert!(md.completion_s.is_some());
    // The vision really was in the loop: nearly every frame measured. A run of about 3 s
    // films some 170 frames a camera; a loaded machine's cameras skip the exposures they
    // fall behind on (87–105 beside eight CPU hogs), so the count asked for is a second's.
    let p = &drc.pipeline;
    assert!(
        (0..2).all(|i| p.frames[i] >= 60 && p.frames_valid[i] as f64 >= 0.98 * p.frames[i] as f64),
        "{:?} {:?}",
        p.frames,
        p.frames_valid
    );
    assert!(p.error.is_none());
    // Every reference sent lies on the planned path.
    for row in &p.log {
        assert!(sc.path.distance_to(row.q_ref) < 1e-9);
    }
}

/// drc-plus through the whole loop: its planned law, estimator and identification run on
/// the 1 kHz thread against vision, its replans on the planner thread. Measured with
/// `simulate` on the same path: residual 0.058° against DRC's 2.237°, max swing 1.456°
/// against 2.237°, path deviation 0.48 against 1.14 mm, completion 2.67 s.
#[test]
fn drc_plus_ends_without_swing_with_vision_in_the_loop() {
    let sc = short();
    let rig = rig();
    let drc = closed_loop(&sc, &rig, Controller::Drc, &RenderParams::default(), 60.0, false).unwrap();
    let plus = closed_loop(&sc, &rig, Controller::DrcPlus, &RenderParams::default(), 60.0, false).unwrap();
    let (md, mp) = (&drc.run.metrics, &plus.run.metrics);
    // Measured 0.13–0.16° alone (×0.07 DRC's), 0.19° with two CPU hogs beside it. Before
    // the law made up held time in its dwells, a loaded CI machine gave 0.71° (×0.34).
    assert!(mp.residual_peak_rad.unwrap() < 0.5 * md.residual_peak_rad.unwrap(), "drc {md:?} drc-plus {mp:?}");
    assert!(mp.max_swing_rad < md.max_swing_rad && mp.path_dev_m < md.path_dev_m, "drc {md:?} drc-plus {mp:?}");
    assert!(plus.pipeline.error.is_none());
    for row in &plus.pipeline.log {
        assert!(sc.path.distance_to(row.q_ref) < 1e-9);
    }
}

/// The cameras stop after 1.0 s: from then on the reference holds its point on the path
/// (flagged stale), and the robot never leaves the path.
#[test]
fn stale_swing_data_holds_the_reference_on_the_path() {
    let sc = short();
    let rig = rig();
    let sim = robot(&sc, None);
    let mut cfg = PipelineConfig::new(rig.clone(), sc.clone(), Controller::Drc, sim.addr());
    cfg.max_seconds = Some(2.0);
    let srcs = cameras(&rig, &sim, 1.0);
    let report = run_pipeline(&cfg, srcs).unwrap();
    sim.stop();
    let stale: Vec<_> = report.log.iter().filter(|r| r.flags & ref_flags::STALE_SWING != 0).collect();
    let last_fresh = report.log.iter().rposition(|r| r.flags & ref_flags::STALE_SWING == 0).unwrap();
    let tail = &report.log[last_fresh + 1..];
    assert!(tail.len() > 500, "the last {} ticks are stale", tail.len());
    assert!(stale.len() >= tail.len());
    let l0 = tail[0].l;
    for r in tail {
        assert_eq!(r.l, l0, "l frozen while stale");
        assert!(r.flags & ref_flags::HOLD != 0);
        assert!(sc.path.distance_to(r.q_ref) < 1e-9);
    }
    assert!(l0 > 0.0 && l0 < sc.plan_end(), "held mid-path at l = {l0}");
}

/// The robot stops answering after 800 ticks: the loop holds the reference, reports the error
/// and stops cleanly with a STOP reference.
#[test]
fn silent_robot_link_holds_the_reference_and_stops_cleanly() {
    let sc = short();
    let rig = rig();
    let sim = robot(&sc, Some(800));
    let cfg = PipelineConfig::new(rig.clone(), sc.clone(), Controller::Drc, sim.addr());
    let srcs = cameras(&rig, &sim, 4.0);
    let report = run_pipeline(&cfg, srcs).unwrap();
    let robot_report = sim.stop();
    let err = report.error.clone().expect("link loss is reported");
    assert!(err.contains("silent"), "{err}");
    let first_hold = report
        .log
        .iter()
        .position(|r| r.flags & ref_flags::HOLD != 0 && r.flags & ref_flags::STALE_SWING == 0)
        .unwrap();
    let held = &report.log[first_hold..];
    assert!(held.iter().all(|r| r.l == held[0].l && sc.path.distance_to(r.q_ref) < 1e-9));
    // Stopped by the silence with the reference mid-path, not at the plan's end. How soon
    // (two link timeouts) is the runtime's rule, asserted in simulated time
    // (control/tests/runtime.rs, `a_silent_robot_holds_the_reference_then_stops_after_two_
    // timeouts`): a wall-clock bound here (1.3 s) failed 1 of 5 runs beside eight CPU hogs.
    assert!(held[0].l < sc.plan_end(), "held at l = {} of {}", held[0].l, sc.plan_end());
    assert!(robot_report.stopped_by_controller, "the robot received the final STOP reference");
}

// The obstacle stop is a rule of the runtime and is tested in simulated time
// (tests/tests/experiments.rs, `obstacle_stops_the_platform_with_drc_and_not_without`): in
// real time the l spread it asserts depended on the machine's load.

/// The robot simulator ignores malformed, replayed and duplicate packets.
#[test]
fn robot_sim_rejects_bad_packets() {
    let sc = short();
    let sim = robot(&sc, None);
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    sock.connect(sim.addr()).unwrap();
    let refp =
        |seq: u32, x: f64| Packet::Reference(Reference { session: 42, seq, t_ns: 0, x, y: 0.0, flags: 0 }).encode();
    let wait_ack = |seq: u32| {
        let mut buf = [0u8; 256];
        loop {
            let n = sock.recv(&mut buf).expect("state packets arrive");
            if let Ok(Packet::State(s)) = Packet::decode(&buf[..n]) {
                if s.ack_seq == seq {
                    return s;
                }
            }
        }
    };
    sock.send(&refp(5, 0.01)).unwrap();
    wait_ack(5);
    sock.send(&refp(5, 0.50)).unwrap(); // duplicate
    sock.send(&refp(3, 0.50)).unwrap(); // replay of an older seq
    sock.send(b"garbage").unwrap();
    let mut bad = refp(9, 0.5);
    bad[30] ^= 0xff; // corrupted in transit
    sock.send(&bad).unwrap();
    sock.send(&refp(6, 0.02)).unwrap();
    wait_ack(6);
    let q_ref = sim.snapshot_handle().lock().unwrap().q_ref;
    assert_eq!(q_ref, Vector2::new(0.02, 0.0));
    let r = sim.stop();
    assert_eq!((r.link.duplicates, r.link.old, r.link.malformed), (1, 1, 2), "{:?}", r.link);
}

/// The robot simulator's cameras served over TCP and read back as GStreamer sources
/// (`tcpclientsrc ! rawvideoparse ! appsink`), the way `robot-sim --serve-cameras` and
/// `live` talk across processes: the loop closes through them.
#[test]
fn served_virtual_cameras_close_the_loop_through_gstreamer() {
    use craneswing_bridge::vcam::{gstreamer_source_for, serve_camera};
    use craneswing_vision::source::CaptureSource;
    let sc = short();
    let mut rig = rig();
    let sim = robot(&sc, None);
    let mut served = Vec::new();
    let mut sources: Vec<(Axis, Box<dyn FrameSource>)> = Vec::new();
    for (axis, off) in [(Axis::X, 0i64), (Axis::Y, 7_300_000)] {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let cam = rig.camera(axis).unwrap().clone();
        let v = VirtualCamera::new(
            cam.clone(),
            rig.cable_length,
            rig.cable_diameter,
            RenderParams::default(),
            sim.snapshot_handle(),
            60.0,
            off,
            9,
        );
        served.push(serve_camera(v, "vcam", listener).unwrap());
        let text = gstreamer_source_for(&cam, port, 60.0);
        let c = if axis == Axis::X { rig.camera_x.as_mut().unwrap() } else { rig.camera_y.as_mut().unwrap() };
        c.source = craneswing_vision::SourceSpec::parse(&text).unwrap();
        c.source_text = text;
        sources.push((
            axis,
            Box::new(CaptureSource::open(rig.camera(axis).unwrap()).expect("tcpclientsrc pipeline opens")),
        ));
    }
    let cfg = PipelineConfig::new(rig.clone(), sc.clone(), Controller::Drc, sim.addr());
    let report = run_pipeline(&cfg, sources).unwrap();
    sim.stop();
    for h in served {
        h.stop();
    }
    assert!(report.error.is_none(), "{:?}", report.error);
    // A second's frames of a run of about 3 s (see `drc_lowers_the_swing_with_vision_in_the_loop`).
    for i in 0..2 {
        assert!(report.frames[i] >= 60, "camera {i}: {} frames", report.frames[i]);
        assert!(report.frames_valid[i] as f64 >= 0.95 * report.frames[i] as f64);
    }
    assert!(report.log.last().unwrap().l >= sc.plan_end(), "the plan completed");
}

/// A camera source of blank frames of a given size at 60 Hz, for `duration` seconds.
struct Blank {
    size: (usize, usize),
    seq: u64,
    start: i64,
    end: i64,
}

impl Blank {
    fn new(size: (usize, usize), seconds: f64) -> Self {
        let start = craneswing_bridge::clock::monotonic_ns();
        Self { size, seq: 0, start, end: start + (seconds * 1e9) as i64 }
    }
}

impl FrameSource for Blank {
    fn next_frame(&mut self) -> craneswing_vision::Result<Option<craneswing_vision::source::TimedFrame>> {
        let due = self.start + (self.seq as f64 * 1e9 / 60.0) as i64;
        if due > self.end {
            return Ok(None);
        }
        craneswing_bridge::clock::sleep_until(due);
        let (w, h) = self.size;
        let frame = craneswing_vision::recording::MonoFrame::U8 { width: w, height: h, data: vec![180; w * h] };
        self.seq += 1;
        Ok(Some(craneswing_vision::source::TimedFrame { t_ns: due, seq: self.seq - 1, frame }))
    }
    fn describe(&self) -> String {
        "blank frames".into()
    }
}

/// Frames of the wrong size end the run with an error naming both sizes, the reference held
/// at the start (regression: `live` used to run on with every tick stale and exit 0).
#[test]
fn a_camera_delivering_the_wrong_frame_size_ends_the_run_with_an_error() {
    let sc = short();
    let rig = rig();
    let sim = robot(&sc, None);
    let cfg = PipelineConfig::new(rig.clone(), sc.clone(), Controller::Drc, sim.addr());
    let srcs: Vec<(Axis, Box<dyn FrameSource>)> = vec![(Axis::X, Box::new(Blank::new((64, 48), 3.0)))];
    let report = run_pipeline(&cfg, srcs).unwrap();
    sim.stop();
    let err = report.error.expect("a size mismatch is an error");
    assert!(err.contains("64×48") && err.contains("320×270"), "{err}");
    assert!(report.log.iter().all(|r| sc.path.distance_to(r.q_ref) < 1e-9 && r.l <= 1e-9), "never moved");
}

/// A camera that never sees the cable ends the run after the swing timeout, never moving
/// (regression: `live` used to exit 0 with every tick stale and no warning).
#[test]
fn a_camera_that_never_sees_the_cable_ends_the_run_after_the_swing_timeout() {
    let sc = short();
    let rig = rig();
    let sim = robot(&sc, None);
    let mut cfg = PipelineConfig::new(rig.clone(), sc.clone(), Controller::Drc, sim.addr());
    cfg.swing_timeout_ns = Some(500_000_000);
    let (w, h) = (rig.camera_x.as_ref().unwrap().width as usize, rig.camera_x.as_ref().unwrap().height as usize);
    let srcs: Vec<(Axis, Box<dyn FrameSource>)> = vec![(Axis::X, Box::new(Blank::new((w, h), 3.0)))];
    let report = run_pipeline(&cfg, srcs).unwrap();
    sim.stop();
    assert_eq!(report.end, Some(craneswing_control::EndReason::NoSwing { seen: false }));
    let err = report.error.expect("no swing data is an error");
    assert!(err.contains("no valid swing sample") && err.contains("0 with the cable"), "{err}");
    assert!(report.log.iter().all(|r| r.l <= 1e-9), "never moved");
    assert!(report.frames[0] > 0);
}

/// DRC over KUKA RSI and ABB EGM, with robot-sim playing the robot and its 4 ms packets
/// clocking the loop: the swing is damped as over v1, every reference is on the path, and
/// every correction went out unclamped. Real time, so the bound is coarse; the exact
/// figures are in the README (`craneswing demo --link rsi|egm`).
#[test]
fn drc_damps_the_swing_over_rsi_and_egm() {
    let sc = short();
    let rig = rig();
    let off = craneswing_control::simulate(&sc, Controller::Off).unwrap().metrics;
    for link in [craneswing_link::LinkKind::Rsi, craneswing_link::LinkKind::Egm] {
        let opts = craneswing_bridge::demo::DemoOptions {
            fps: 60.0,
            link,
            realtime: Some(craneswing_bridge::rt::RealtimeRequest::default()),
            ..Default::default()
        };
        let r = craneswing_bridge::demo::closed_loop_with(&sc, &rig, Controller::Drc, &opts).unwrap();
        let m = &r.run.metrics;
        assert!(m.max_swing_rad < 0.8 * off.max_swing_rad, "{link}: drc {m:?} off {off:?}");
        assert!(m.completion_s.is_some(), "{link}: the plan completed");
        let p = &r.pipeline;
        assert!(p.error.is_none(), "{link}: {:?}", p.error);
        assert!(
            p.answer_us.len() > 100 && p.clamped == 0,
            "{link}: {} answers, {} clamped",
            p.answer_us.len(),
            p.clamped
        );
        for row in &p.log {
            assert!(sc.path.distance_to(row.q_ref) < 1e-9, "{link}: off the path");
        }
    }
}
