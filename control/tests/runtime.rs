//! The runtime's closed-loop rules, in simulated time through the same `Runtime` the live
//! loop drives: stale swing data, a silent robot, missed ticks, the first sample, replans put
//! in force late, no swing data at all. Deterministic: no clock, no threads.

use craneswing_control::runtime::flags;
use craneswing_control::{simulate, simulate_with, Controller, Disturbance, EndReason, RuntimeSettings, Scenario};

/// Swing samples captured in `[from, to)` are lost; the robot is silent from `robot_until`;
/// `missed` ticks are missed every `every` s; replans come back `replan_delay` s late.
#[derive(Default)]
struct Faults {
    lost_swing: Option<(f64, f64)>,
    robot_until: Option<f64>,
    missed: Option<(u32, f64)>,
    replan_delay: Option<f64>,
    next_miss: f64,
}

impl Disturbance for Faults {
    fn swing_arrives(&mut self, t: f64) -> bool {
        self.lost_swing.is_none_or(|(a, b)| t < a || t >= b)
    }
    fn robot_reports(&mut self, t: f64) -> bool {
        self.robot_until.is_none_or(|u| t < u)
    }
    fn missed_ticks(&mut self, t: f64) -> u32 {
        match self.missed {
            Some((n, every)) if t >= self.next_miss + every => {
                self.next_miss = t;
                n
            }
            _ => 0,
        }
    }
    fn replan_delay(&self) -> Option<f64> {
        self.replan_delay
    }
}

fn run(sc: &Scenario, c: Controller, f: &mut Faults) -> craneswing_control::DisturbedRun {
    simulate_with(sc, c, RuntimeSettings::for_scenario(sc), f).unwrap()
}

fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

#[test]
fn stale_swing_data_holds_the_reference_on_the_path_then_resumes() {
    let sc = Scenario::test1();
    let base = simulate(&sc, Controller::Drc).unwrap();
    let r = run(&sc, Controller::Drc, &mut Faults { lost_swing: Some((1.0, 1.6)), ..Default::default() });
    assert_eq!(r.end, Some(EndReason::Completed));
    let s = &r.run.samples;
    for i in 1..s.len() {
        if r.flags[i] & flags::STALE_SWING != 0 {
            assert!(r.flags[i] & flags::HOLD != 0);
            assert_eq!(s[i].l, s[i - 1].l, "l is held at t = {}", s[i].t);
            assert_eq!(s[i].q_ref, s[i - 1].q_ref);
        }
    }
    // Stale from the last sample before the gap (59/60 s) + 100 ms until the first one after
    // it (96/60 s) reaches the controller one sample later: 0.533 s.
    let expected = ((1.6 + 1.0 / 60.0) - (59.0 / 60.0 + 0.1)) * 1000.0;
    assert!((r.counts.stale_ticks as f64 - expected).abs() <= 2.0, "{} stale ticks", r.counts.stale_ticks);
    assert!(r.run.metrics.path_dev_m <= base.metrics.path_dev_m + 1e-4);
    assert!(r.run.metrics.completion_s.unwrap() >= base.metrics.completion_s.unwrap() + 0.5);
}

#[test]
fn a_silent_robot_holds_the_reference_then_stops_after_two_timeouts() {
    let sc = Scenario::test1();
    let r = run(&sc, Controller::Drc, &mut Faults { robot_until: Some(1.0), ..Default::default() });
    assert_eq!(r.end, Some(EndReason::LinkLost { heard: true }));
    let s = &r.run.samples;
    let last = s.last().unwrap();
    // Last state at 0.999 s; lost after 100 ms of silence, stopped 100 ms later.
    assert!((last.t - 1.2).abs() <= 2e-3, "stopped at {}", last.t);
    assert!(r.flags.last().unwrap() & flags::STOP != 0);
    let first_lost = r.flags.iter().position(|f| f & flags::LINK_LOST != 0).unwrap();
    assert!((s[first_lost].t - 1.1).abs() <= 2e-3);
    for i in first_lost..s.len() {
        assert!(r.flags[i] & flags::HOLD != 0);
        assert_eq!(s[i].q_ref, s[first_lost - 1].q_ref, "the reference holds its point");
    }
}

#[test]
fn a_robot_that_never_answers_stops_the_run_at_the_start() {
    let sc = Scenario::test1();
    let r = run(&sc, Controller::Drc, &mut Faults { robot_until: Some(0.0), ..Default::default() });
    assert_eq!(r.end, Some(EndReason::LinkLost { heard: false }));
    assert!((r.run.samples.last().unwrap().t - 0.2).abs() <= 2e-3);
    assert!(r.run.samples.iter().all(|s| s.q_ref == sc.path.start()));
}

#[test]
fn the_plan_waits_for_the_first_swing_sample() {
    let sc = Scenario::test1();
    let base = simulate(&sc, Controller::Drc).unwrap();
    let r = run(&sc, Controller::Drc, &mut Faults { lost_swing: Some((0.0, 0.6)), ..Default::default() });
    assert_eq!(r.end, Some(EndReason::Completed));
    // The first sample (captured at 0.6 s) is in use one sample later.
    let first = 0.6 + 1.0 / 60.0;
    for s in r.run.samples.iter().filter(|s| s.t < first - 1e-3) {
        assert!(s.l <= 1e-9 && (s.q_ref - sc.path.start()).norm() < 1e-9, "moved at t = {} before any swing data", s.t);
    }
    let waited = r.run.metrics.completion_s.unwrap() - base.metrics.completion_s.unwrap();
    assert!((waited - (first - sc.start_time)).abs() < 0.05, "waited {waited} s");
    // The time-based plan does not use the swing and starts on time.
    let off = run(&sc, Controller::Off, &mut Faults { lost_swing: Some((0.0, 0.6)), ..Default::default() });
    assert_eq!(off.run.metrics.completion_s, simulate(&sc, Controller::Off).unwrap().metrics.completion_s);
}

#[test]
fn no_swing_data_at_all_ends_the_run_without_moving() {
    let sc = Scenario::test1();
    for c in [Controller::Drc, Controller::DrcPlus] {
        let r = run(&sc, c, &mut Faults { lost_swing: Some((0.0, f64::INFINITY)), ..Default::default() });
        assert_eq!(r.end, Some(EndReason::NoSwing { seen: false }), "{}", c.name());
        assert!((r.run.samples.last().unwrap().t - 5.0).abs() <= 2e-3);
        assert!(r.run.samples.iter().all(|s| (s.q_ref - sc.path.start()).norm() < 1e-9), "{}", c.name());
    }
}

#[test]
fn missed_ticks_are_held_and_the_reference_never_jumps() {
    let sc = Scenario::test2();
    let base = simulate(&sc, Controller::Drc).unwrap();
    let r = run(&sc, Controller::Drc, &mut Faults { missed: Some((30, 0.5)), ..Default::default() });
    assert_eq!(r.end, Some(EndReason::Completed));
    assert!(r.counts.missed_ticks >= 30 * 12, "{} missed", r.counts.missed_ticks);
    // The plan's top speed bounds any step of a reference that only slows or waits.
    let v_max = sc.path.max_step_speed(1e-3);
    let s = &r.run.samples;
    let worst = s.windows(2).map(|w| (w[1].q_ref - w[0].q_ref).norm()).fold(0.0, f64::max);
    assert!(worst <= v_max * sc.dt * 1.001, "a reference step of {worst} m (plan: {} m per tick)", v_max * sc.dt);
    // Holding for missed ticks keeps DRC's damping.
    let m = &r.run.metrics;
    assert!(
        m.max_swing_rad <= base.metrics.max_swing_rad * 1.1,
        "{:.3}° vs {:.3}°",
        deg(m.max_swing_rad),
        deg(base.metrics.max_swing_rad)
    );
    assert!(m.path_dev_m <= base.metrics.path_dev_m + 1e-5);
}

#[test]
fn drc_plus_replans_put_in_force_late_keep_the_goals() {
    let mut sc = Scenario::test1();
    sc.controller.cable_length = Some(1.14);
    let in_place = simulate(&sc, Controller::DrcPlus).unwrap();
    let r = run(&sc, Controller::DrcPlus, &mut Faults { replan_delay: Some(0.025), ..Default::default() });
    assert!(r.run.plus_events.iter().any(|e| matches!(e, craneswing_control::plus::PlusEvent::Replanned { .. })));
    let (m, b) = (&r.run.metrics, &in_place.metrics);
    assert!(deg(m.residual_peak_rad.unwrap()) <= 0.3, "residual {:.3}°", deg(m.residual_peak_rad.unwrap()));
    assert!(m.completion_s.unwrap() <= 1.5 * sc.plan_end(), "completion {:?}", m.completion_s);
    assert!((m.completion_s.unwrap() - b.completion_s.unwrap()).abs() <= 0.05);
    assert!(m.path_dev_m <= b.path_dev_m + 1e-5);
}

/// Regression: a law returned late began with a dwell, and its clock was started where it
/// reaches the current `l`. On `random-73` (a 0.54 m cable swinging 7°) the law adopted at
/// 1.80 s came back at 1.825 s; 0.7 mm of path had been run meanwhile, which the new law
/// only covers after its 0.2 s dwell, so its clock started 0.225 s in, the swing was 0.088 rad
/// from the prediction there (0.074 allowed) and the guard fell back to plain DRC, which left
/// 8.4° (in place: 0.25°). Now the clock starts at the time since the request and the
/// reference waits at the current `l` until the law passes it.
#[test]
fn a_law_returned_late_does_not_skip_the_dwell_it_begins_with() {
    use craneswing_control::plus::PlusEvent;
    let sc = Scenario::builtin("random-73").unwrap();
    let in_place = simulate(&sc, Controller::DrcPlus).unwrap();
    let drc = simulate(&sc, Controller::Drc).unwrap();
    let r = run(&sc, Controller::DrcPlus, &mut Faults { replan_delay: Some(0.025), ..Default::default() });
    let events = &r.run.plus_events;
    assert!(events.iter().any(|e| matches!(e, PlusEvent::Identified { .. })), "{events:?}");
    assert!(!events.iter().any(|e| matches!(e, PlusEvent::FellBack { .. })), "{events:?}");
    let [late, here, drc] = [&r.run, &in_place, &drc].map(|run| deg(run.metrics.residual_peak_rad.unwrap()));
    assert!(drc > 5.0, "plain DRC leaves {drc:.3}°");
    assert!(late <= here + 0.15, "late {late:.3}° against {here:.3}° in place");
    assert!(r.run.metrics.max_swing_rad <= in_place.metrics.max_swing_rad * 1.05);
}
