//! drc-plus against plain DRC and the plan, in the default simulation, also with the
//! controller's cable length 20 % off: the goals of issue 5. Measured values (README) are
//! in the comments.

use craneswing_control::estimator::{EstimatorParams, SwingEstimator, DRC_PLUS_ACCEL_STD};
use craneswing_control::plus::PlusEvent;
use craneswing_control::scenario::PlusTimeLaw;
use craneswing_control::{
    simulate, Controller, Metrics, PlannedPath, Plant, PlantParams, Polyline, Run, Scenario, SensorParams, SwingSensor,
};
use nalgebra::Vector2;
use proptest::prelude::*;

fn m(sc: &Scenario, c: Controller) -> Metrics {
    simulate(sc, c).unwrap().metrics
}

fn with_length_error(base: &Scenario, h_err: f64) -> Scenario {
    let mut sc = base.clone();
    sc.controller.cable_length = Some(sc.plant.cable_length * h_err);
    sc
}

/// The goals, h exact. Measured (max / residual / completion / path dev):
/// test1 1.55° / 0.08° / 4.66 s = 1.46× / 0.23 mm, against DRC's 1.64° max and off's 0.65 mm;
/// test2 1.28° / 0.13° / 8.63 s = 1.37× / 0.118 mm, against 2.37° and 0.119 mm.
#[test]
fn drc_plus_meets_the_goals_on_test1_and_test2() {
    for sc in [Scenario::test1(), Scenario::test2()] {
        let (off, drc, plus) = (m(&sc, Controller::Off), m(&sc, Controller::Drc), m(&sc, Controller::DrcPlus));
        let name = &sc.name;
        assert!(plus.residual_peak_rad.unwrap() <= 0.3f64.to_radians(), "{name}: {plus:?}");
        assert!(plus.max_swing_rad < drc.max_swing_rad, "{name}: {plus:?} vs {drc:?}");
        assert!(plus.path_dev_m <= off.path_dev_m, "{name}: {plus:?} vs {off:?}");
        assert!(plus.completion_s.unwrap() <= 1.5 * sc.plan_end(), "{name}: {plus:?}");
    }
}

/// The goals with the controller's cable length 20 % short and long. Measured (max /
/// residual / completion / path dev): test1 h×0.8: 1.45° / 0.15° / 1.44× / 0.22 mm (DRC max
/// 1.67°); h×1.2: 1.616° / 0.19° / 1.49× / 0.23 mm (DRC 1.618°: the thinnest margin of all).
/// test2 h×0.8: 1.35° / 0.18° / 1.33×; h×1.2: 1.36° / 0.16° / 1.40× (DRC 2.42° and 2.33°).
/// Two path deviations this close (m) are the same inner-loop lag on the same stretch.
const SAME_LAG_M: f64 = 1e-8;

#[test]
fn drc_plus_meets_the_goals_with_a_20_percent_length_error() {
    for base in [Scenario::test1(), Scenario::test2()] {
        for h_err in [0.8, 1.2] {
            let sc = with_length_error(&base, h_err);
            let (off, drc, plus) = (m(&sc, Controller::Off), m(&sc, Controller::Drc), m(&sc, Controller::DrcPlus));
            let tag = format!("{} h×{h_err}", sc.name);
            assert!(plus.residual_peak_rad.unwrap() <= 0.3f64.to_radians(), "{tag}: {plus:?}");
            assert!(plus.max_swing_rad < drc.max_swing_rad, "{tag}: {plus:?} vs {drc:?}");
            // On test2 (no vertices) both run the figure eight's fastest stretch at the plan's
            // speed, with the same inner-loop lag: equal to within numerics (2 nm apart with
            // the length 20 % short).
            assert!(plus.path_dev_m <= off.path_dev_m + SAME_LAG_M, "{tag}: {plus:?} vs {off:?}");
            assert!(plus.completion_s.unwrap() <= 1.5 * sc.plan_end(), "{tag}: {plus:?}");
        }
    }
}

fn identified(run: &Run) -> Vec<f64> {
    run.plus_events
        .iter()
        .filter_map(|e| match e {
            PlusEvent::Identified { cable_length, .. } => Some(*cable_length),
            _ => None,
        })
        .collect()
}

/// Told the cable is 0.76 or 1.14 m, drc-plus finds the 0.95 m from the swing. Measured
/// (last estimate adopted): 0.947 / 0.949 m (test1), 0.925 / 0.955 m (test2); with the
/// length right it adopts nothing. The law the first adoption leads to leaves (in the new
/// model) 0.089 / 0.177° (test1) and 0.042 / 0.041° (test2), where the law for the wrong
/// length would have left 0.70 / 0.70° and 1.29 / 1.37° from the same state.
#[test]
fn drc_plus_identifies_the_cable_length_it_was_told_wrong() {
    for base in [Scenario::test1(), Scenario::test2()] {
        assert!(identified(&simulate(&base, Controller::DrcPlus).unwrap()).is_empty(), "{}", base.name);
        for h_err in [0.8, 1.2] {
            let run = simulate(&with_length_error(&base, h_err), Controller::DrcPlus).unwrap();
            let found = identified(&run);
            let last = *found.last().unwrap_or_else(|| panic!("{} h×{h_err}: nothing identified", base.name));
            assert!((last / 0.95 - 1.0).abs() < 0.04, "{} h×{h_err}: {found:?}", base.name);
            // The replan the first adoption leads to leaves, in the new model, less than the
            // law planned for the wrong length would have from the same estimated state.
            let first = run.plus_events.windows(2).find_map(|w| match w {
                [PlusEvent::Identified { .. }, PlusEvent::Replanned { residual, left, .. }] => Some((*residual, *left)),
                _ => None,
            });
            let (residual, left) = first.unwrap_or_else(|| panic!("{} h×{h_err}: {:?}", base.name, run.plus_events));
            assert!(2.0 * residual < left, "{} h×{h_err}: {residual} vs {left}", base.name);
        }
    }
}

/// Regression: DRC acting on the deviation from a predicted swing that is wrong (length 20 %
/// off, no identification) held the law's clock still for good: test2 never completed.
/// A replan once DRC has held the law back an eighth of a period ends that. Measured
/// completion 8.9 s (1.42×).
#[test]
fn a_wrong_swing_prediction_does_not_stall_drc_plus() {
    let mut sc = with_length_error(&Scenario::test2(), 1.2);
    sc.controller.plus_identify = false;
    let plus = m(&sc, Controller::DrcPlus);
    assert!(plus.completion_s.is_some_and(|c| c < 2.0 * sc.plan_end()), "{plus:?}");
}

/// Without identification, `plus_robustness` (cancel at ω(1 ± 5 %)) takes the residual that
/// a 20 % length error leaves down. Measured on test1: h×0.8 0.43° → 0.12° (completion
/// 4.65 → 6.10 s), h×1.2 0.26° → 0.11° (6.21 → 6.16 s).
#[test]
fn plus_robustness_cancels_over_a_frequency_band() {
    for h_err in [0.8, 1.2] {
        let mut sc = with_length_error(&Scenario::test1(), h_err);
        sc.controller.plus_identify = false;
        let plain = m(&sc, Controller::DrcPlus);
        sc.controller.plus_robustness = 0.05;
        let robust = m(&sc, Controller::DrcPlus);
        let (rp, rr) = (plain.residual_peak_rad.unwrap(), robust.residual_peak_rad.unwrap());
        assert!(rr < 0.5 * rp, "h×{h_err}: robust {rr} vs {rp}");
    }
}

/// test2 with the length 20 % long, run as the live loop runs it: replans handed out and
/// put in force `delay_steps` control steps later (a planner thread's delay). Returns the residual,
/// completion, the largest reference step and the replans installed.
fn deferred_run(delay_steps: usize) -> (f64, f64, f64, usize) {
    let sc = with_length_error(&Scenario::test2(), 1.2);
    let mut lp = craneswing_control::drc_plus_for(&sc, 0.0).unwrap();
    lp.defer_replans = true;
    let mut plant = Plant::new(sc.plant, sc.path.start(), Vector2::zeros(), Vector2::zeros());
    let mut sensor = SwingSensor::new(sc.sensor);
    let mut in_flight: Vec<(usize, u64, craneswing_control::plus::PlanRequest)> = Vec::new();
    let (mut completed, mut residual, mut last_ref, mut max_step, mut installed) =
        (None::<f64>, 0.0f64, sc.path.start(), 0.0f64, 0);
    let dt = sc.dt;
    for k in 0..14_000 {
        let t = k as f64 * dt;
        if let Some(s) = sensor.update(t, plant.theta()) {
            lp.observe(s.t, s.theta);
        }
        // Solved requests come back `delay_steps` after they were handed out.
        while in_flight.first().is_some_and(|f| k >= f.0 + delay_steps) {
            let (_, id, req) = in_flight.remove(0);
            lp.offer(t + dt, id, req.solve());
            installed += 1;
        }
        let out = lp.step(t + dt, dt, &sc.path);
        if let Some((id, req)) = lp.take_request() {
            in_flight.push((k, id, req));
        }
        max_step = max_step.max((out.q_ref - last_ref).norm());
        last_ref = out.q_ref;
        if completed.is_none() && out.l >= sc.path.end() {
            completed = Some(t);
        }
        if let Some(tc) = completed {
            if t - tc <= sc.residual_window {
                residual = residual.max(plant.theta().norm());
            }
        }
        plant.step(dt, out.q_ref);
    }
    (residual, completed.unwrap() - sc.start_time, max_step, installed)
}

/// Replans solved elsewhere and put in force later, as in the live loop: no reference
/// jump, and nearly the result of solving in place. Measured with a 25 ms delay: residual
/// 0.07° / completion 8.75 s; in place 0.16° / 8.78 s; reference steps ≤ 0.13 mm per ms
/// either way (one replan, on the identified frequency).
#[test]
fn replans_put_in_force_later_keep_the_reference_on_course() {
    let (r0, c0, s0, n0) = deferred_run(0);
    let (r, c, s, n) = deferred_run(25);
    assert!(n0 >= 1 && n >= 1, "no replan installed: {n0} {n}");
    assert!(r < 0.3f64.to_radians() && c < 1.5 * Scenario::test2().plan_end(), "{r} {c}");
    assert!(r0 < 0.3f64.to_radians(), "in place: residual {r0}");
    assert!((c - c0).abs() < 0.3, "{c} vs {c0}");
    // The plan's speed is at most 0.2 m/s: 0.2 mm per 1 ms step.
    assert!(s < 2.5e-4 && s0 < 2.5e-4, "reference jumped {s} m ({s0} in place)");
}

fn first_contact(run: &Run) -> usize {
    run.samples.iter().position(|s| s.contact).expect("the load reaches the obstacle")
}

/// Where a run meets a barrier: the first contact's sample, how far (m) the platform went on
/// along `dir` after it, and how far (s) `l` wandered from 2 s after it to the end.
fn stop_at_barrier(run: &Run, dir: Vector2<f64>) -> (usize, f64, f64) {
    let i0 = first_contact(run);
    let further =
        run.samples[i0..].iter().map(|s| s.q.dot(&dir)).fold(f64::MIN, f64::max) - run.samples[i0].q.dot(&dir);
    let ls = run.samples[i0 + 2000..].iter().map(|s| s.l);
    let wander = ls.clone().fold(f64::MIN, f64::max) - ls.fold(f64::MAX, f64::min);
    (i0, further, wander)
}

/// DRC's obstacle stop survives the planned law: DRC acts on the deviation from the swing
/// the law predicts, and a load held by a barrier deviates; the identifier stays out of it.
/// Measured: the platform goes 19.5 mm further after contact (plain DRC 16.2 mm: the
/// deadband on the deviation lets the cable tilt a little more), then l holds within
/// 0.4 ms, and it never pushes through. (Before replans waited while the load is blocked,
/// `DrcPlus::blocked`: 23.7 mm and 0.0496 s, the creep of
/// `a_replan_at_a_barrier_does_not_let_the_platform_creep_on`.)
#[test]
fn drc_plus_stops_at_an_unexpected_obstacle() {
    let mut sc = Scenario::test1();
    sc.add_obstacle(1, 0.75).unwrap();
    sc.duration = Some(12.0);
    let run = simulate(&sc, Controller::DrcPlus).unwrap();
    let (i0, further, wander) = stop_at_barrier(&run, Vector2::new(0.1655, 0.167).normalize());
    assert!(further < 0.025, "platform went {further} m further after contact");
    assert!(wander < 0.01, "l wanders {wander} s while blocked");
    assert!(run.metrics.completion_s.is_none());
    assert!(run.plus_events.iter().all(|e| !matches!(e, PlusEvent::Identified { .. })), "{:?}", run.plus_events);
    assert!(run.samples[i0 + 2000..].iter().all(|s| s.contact), "the load stays at the barrier");
}

/// Regression: a replan while the load was blocked planned a free swing from the held state.
/// The new law dwelt first, where DRC cannot act, its prediction swung away from the held
/// load, and when it moved on the deviation held it only part-way: `l` crept on by up to a
/// dwell step (25 ms) per replan, about every 0.7 s. Along test1's second segment at 30 / 50
/// / 60 / 75 / 85 % it wandered 0.016 / 0.001 / 0.049 / 0.050 / 0.002 s while blocked, and
/// the platform went 28.9 / 32.2 / 28.6 / 23.7 / 16.9 mm past the contact. A replan now
/// waits while DRC holds the clock still and the swing stands still (`DrcPlus::blocked`).
/// Measured: `l` within 0.0000–0.0009 s; 24.6 / 30.0 / 24.4 / 19.5 / 10.5 mm (plain DRC
/// 15.1–16.5 mm; the first replan, while the load still settles at the barrier, is let
/// through). The test runs the two positions that wandered most besides the default one.
#[test]
fn a_replan_at_a_barrier_does_not_let_the_platform_creep_on() {
    // 75 %, the default barrier, is `drc_plus_stops_at_an_unexpected_obstacle`.
    for fraction in [0.3, 0.6] {
        let mut sc = Scenario::test1();
        sc.add_obstacle(1, fraction).unwrap();
        sc.duration = Some(12.0);
        let run = simulate(&sc, Controller::DrcPlus).unwrap();
        let (i0, further, wander) = stop_at_barrier(&run, sc.barrier.as_ref().unwrap().normal);
        assert!(further < 0.035, "at {fraction}: the platform went {further} m further after contact");
        assert!(wander < 0.01, "at {fraction}: l wanders {wander} s while blocked");
        assert!(run.samples[i0 + 2000..].iter().all(|s| s.contact), "at {fraction}: the load left the barrier");
        assert!(run.metrics.completion_s.is_none(), "at {fraction}: pushed through");
    }
}

/// A clock held still by a swing the law mispredicts is not a blocked load: the replan
/// that frees it still comes. Waiting on the clock alone (without the swing standing still)
/// kept `l` for good on random-226 (a 7.1 s plan; held at 10.3 s just before the path's
/// end), as on random-285, where DRC chatters the law's clock between a turn back on the
/// path and the dwell before it while the load swings on at 4–9 mrad. Measured: ends at
/// 10.70 s (1.51× the plan), 0.27° residual.
#[test]
fn a_clock_a_mispredicted_swing_holds_still_is_replanned() {
    let sc = craneswing_control::random::random_case(226).scenario;
    let run = simulate(&sc, Controller::DrcPlus).unwrap();
    let end = run.metrics.completion_s.expect("l held for good");
    assert!(end < 2.0 * sc.plan_end(), "ends at {end} s for a {} s plan", sc.plan_end());
}

/// Regression: a law planned for a frequency a little off cancels out of phase, and the swing
/// it leaves grows with the time it still runs; DRC on the deviation did not take it out.
/// random-287 (a 1.616 m cable believed 7.6 % long, identified 1.632 m at 3.2 s; a 7.9 s
/// plan) left 0.33° and swung 3.65° against plain DRC's 3.42°. The law is now replanned once
/// the swing's drift from its prediction passes 0.25° (at 6.0 s, 0.283°). Measured: 0.097°
/// residual, max 3.32°. Run with the first law held below `off` and `drc` at the believed
/// ω only (`plus_peak_band = 0`): over the band the first law is another, and its swing
/// does not drift (no drift replan; 0.15° residual, max 3.28°).
#[test]
fn a_law_the_swing_drifts_away_from_is_replanned_before_it_ends() {
    let mut sc = craneswing_control::random::random_case(287).scenario;
    sc.controller.plus_peak_band = 0.0;
    let (drc, run) = (m(&sc, Controller::Drc), simulate(&sc, Controller::DrcPlus).unwrap());
    assert!(run.metrics.residual_peak_rad.unwrap() <= 0.3f64.to_radians(), "{:?}", run.metrics);
    assert!(run.metrics.max_swing_rad <= drc.max_swing_rad, "{:?} vs {drc:?}", run.metrics);
    let drift_replans = run.plus_events.iter().filter(|e| matches!(e, PlusEvent::Replanned { drift: Some(_), .. }));
    assert!(drift_replans.count() > 0, "{:?}", run.plus_events);
}

/// Regression: until an identification, the law cancelled at the believed frequency alone,
/// and out of phase it leaves a swing that grows with the periods it runs. random-113 (a
/// 2.68 m cable believed 5.3 % short, a 7.9 s plan, identified only at 7.2 s) left 0.37°.
/// The law before identification now cancels over ω(1 ± 3 %) where it still ends by the
/// completion target (`plus::PRIOR_ROBUSTNESS`). Measured: 0.069° residual, max 1.59°
/// against plain DRC's 2.34°, 10.7 s.
#[test]
fn the_law_before_identification_cancels_over_the_prior_band() {
    let run = meets_the_goal_below_plain_drc(113);
    let plan = craneswing_control::random::random_case(113).scenario.plan_end();
    assert!(run.metrics.completion_s.unwrap() <= 2.0 * plan, "{:?}", run.metrics);
}

/// Regression: after an identification the law cancelled at the estimate alone. random-145
/// (a 0.433 m cable believed 6.3 % long, a 7.4 s plan; identified at 1.2 s as 0.431 m,
/// ω = 4.773 ± 0.029 rad/s against the true 4.760) left 0.367°: the law for ω alone leaves
/// 0.43° within twice the estimate's band in the model. The law after an identification now
/// cancels over ω(1 ± σ) on the prior band's conditions (`plus::IDENTIFIED_ROBUSTNESS_STDS`).
/// Measured: 0.102° residual, max 4.34° against plain DRC's 7.07°, 9.30 s (1.25×).
#[test]
fn the_law_after_an_identification_cancels_over_the_estimates_band() {
    let run = meets_the_goal_below_plain_drc(145);
    let plan = craneswing_control::random::random_case(145).scenario.plan_end();
    assert!(run.metrics.completion_s.unwrap() <= 2.0 * plan, "{:?}", run.metrics);
    let after = run.plus_events.iter().skip_while(|e| !matches!(e, PlusEvent::Identified { .. })).nth(1);
    assert!(matches!(after, Some(PlusEvent::Replanned { band, .. }) if *band > 0.0), "{:?}", run.plus_events);
}

/// Regression: random-359 (a 2.14 m cable believed 12 % long, a 4.3 s plan) swung 1.09°
/// against plain DRC's 0.96° and the plan's 1.84°, before any identification: its first law
/// kept below the peak target in the believed model (0.88° against 0.93°), and on the real
/// cable, 6 % faster, the same law swings 1.09° where plain DRC's model swings 1.05°. The
/// first law is now held below the plan alone and plain DRC at five frequencies over
/// ω(1 ± 8 %) (`plus::PEAK_BAND`), and planned again for a target lowered by the ratio
/// where it is not. Checked between the band's points too: on the real cable, in the linear
/// model, the law that runs swings no more than plain DRC there. Measured: 0.82° max,
/// 0.24° residual, 6.5 s (1.5×).
#[test]
fn the_first_law_is_held_below_off_and_drc_over_the_cable_uncertainty() {
    use craneswing_control::timelaw::{BandOutcomes, LawSettings};
    let sc = craneswing_control::random::random_case(359).scenario;
    let plus = craneswing_control::sim::drc_plus_for(&sc, 0.0).unwrap().controller;
    let cfg = plus.config();
    let believed = cfg.replan.as_ref().expect("a planned law").settings;
    let real = LawSettings { cable_length: sc.plant.cable_length, ..believed };
    let on_the_real_cable = BandOutcomes::new(&sc.path, &real, &cfg.drc, sc.dt, sc.residual_window, 0.0);
    let ratio = plus.law().expect("a planned law").peak_ratio_to_off_and_drc(&sc.path, &on_the_real_cable);
    assert!(ratio <= 1.0, "on the real cable the first law swings {ratio:.3}× the less of off's and plain DRC's");
    let run = meets_the_goal_below_plain_drc(359);
    let off = m(&sc, Controller::Off);
    assert!(run.metrics.max_swing_rad <= off.max_swing_rad, "{:?} vs {off:?}", run.metrics);
}

/// Regression: after an identification the peak target took the plan alone at the new
/// frequency only, and plain DRC over ±2 % of it. random-130 (a 0.67 m cable believed 13 %
/// long) identified 0.662 m at 1.0 s, where the plan alone swings 2.69° in the model (2.25° at
/// ω − 2 %, 3.45° at ω + 2 %); its new law kept below that and swung 2.50° against the plan
/// alone's 2.44° on the real cable. The plan alone is now taken at its least over the band
/// too (target 2.25°). Measured: 1.82° max, 0.12° residual, 9.3 s (1.38×). The truth is the
/// simulator's run of the plan alone, not the model.
#[test]
fn the_peak_target_takes_the_plan_alone_over_the_band_too() {
    let sc = craneswing_control::random::random_case(130).scenario;
    let off = m(&sc, Controller::Off);
    let run = meets_the_goal_below_plain_drc(130);
    let targets: Vec<f64> = run
        .plus_events
        .iter()
        .filter_map(|e| match e {
            PlusEvent::Replanned { target: Some(t), .. } => Some(*t),
            _ => None,
        })
        .collect();
    assert!(!targets.is_empty(), "{:?}", run.plus_events);
    assert!(targets.iter().all(|t| *t <= off.max_swing_rad), "targets {targets:?} against off's {}", off.max_swing_rad);
    assert!(run.metrics.max_swing_rad <= off.max_swing_rad, "{:?} vs {off:?}", run.metrics);
}

/// drc-plus on the random family's case `seed`, asserted to leave ≤ 0.3° and to swing no more
/// than plain DRC.
fn meets_the_goal_below_plain_drc(seed: u64) -> Run {
    let sc = craneswing_control::random::random_case(seed).scenario;
    let (drc, run) = (m(&sc, Controller::Drc), simulate(&sc, Controller::DrcPlus).unwrap());
    let residual = run.metrics.residual_peak_rad.unwrap();
    assert!(residual <= 0.3f64.to_radians(), "random-{seed}: {}° left", residual.to_degrees());
    assert!(run.metrics.max_swing_rad <= drc.max_swing_rad, "random-{seed}: {:?} vs {drc:?}", run.metrics);
    run
}

/// RMS error, over every control step, of the estimator's current swing and of the held
/// camera sample (60 Hz, one sample late, 4e-3 rad steps) on a moving platform.
fn estimator_vs_held_sample(model_h: f64) -> (f64, f64) {
    let prm = PlantParams::default();
    let mut plant = Plant::new(prm, Vector2::zeros(), Vector2::new(0.03, -0.02), Vector2::zeros());
    let mut sensor = SwingSensor::new(SensorParams::default());
    let mut est = SwingEstimator::new(
        EstimatorParams {
            cable_length: model_h,
            g: 9.81,
            omega: 40.0,
            meas_std: 4e-3 / 12f64.sqrt(),
            accel_std: DRC_PLUS_ACCEL_STD,
            history_s: 0.5,
        },
        0.0,
        Vector2::zeros(),
    );
    let (mut e_est, mut e_held, mut n) = (0.0, 0.0, 0);
    let mut held = Vector2::zeros();
    for k in 0..6000 {
        let t = k as f64 * 1e-3;
        let r = Vector2::new(0.05 * (t * 1.3).sin(), 0.03 * (t * 0.7).cos() - 0.03);
        let truth = plant.theta();
        if let Some(s) = sensor.update(t, truth) {
            est.update(s.t, s.theta);
            held = s.theta;
        }
        if t > 1.0 {
            e_est += (est.theta() - truth).norm_squared();
            e_held += (held - truth).norm_squared();
            n += 1;
        }
        est.predict(1e-3, r);
        plant.step(1e-3, r);
    }
    ((e_est / n as f64).sqrt(), (e_held / n as f64).sqrt())
}

/// Measured with drc-plus's process noise ([`DRC_PLUS_ACCEL_STD`]): exact model 1.01e-3
/// against 3.18e-3 rad for the held sample (×3.1); model cable length 20 % long 1.06e-3
/// (×3.0), 20 % short 1.08e-3. Most of what is left is the 4e-3 rad quantisation, which is
/// not white noise. (At 0.01 the exact model gains, 0.56e-3, and the 20 % short one loses:
/// 1.62e-3, ×2.0.)
#[test]
fn estimator_tracks_the_current_swing_better_than_the_delayed_sample() {
    for h in [0.95, 0.95 * 1.2, 0.95 * 0.8] {
        let (est, held) = estimator_vs_held_sample(h);
        assert!(est < 0.5 * held, "model h {h}: estimate {est} vs held sample {held}");
    }
}

fn polyline() -> impl Strategy<Value = PlannedPath> {
    prop::collection::vec((-0.3f64..0.3, -0.3f64..0.3), 2..5).prop_filter_map("distinct", |v| {
        let pts: Vec<_> = v.iter().map(|(x, y)| Vector2::new(*x, *y)).collect();
        Polyline::with_axis_speed(pts, 0.08).ok().map(PlannedPath::Polyline)
    })
}

/// Either time law, end damping and all: every reference lies on the path, and the run
/// completes. (One property per law, so that the test threads share the two halves.)
fn references_lie_on_the_path(path: PlannedPath, theta0: (f64, f64), law: PlusTimeLaw) -> Result<(), TestCaseError> {
    let mut sc = Scenario::test1();
    sc.path = path;
    sc.initial_theta = Vector2::new(theta0.0, theta0.1);
    sc.controller.plus_time_law = law;
    sc.controller.plus_completion_target = None;
    // DRC may hold a plan with a 5.7° initial swing to four times its length (found by
    // this property: the shaped law took 15 s over 3.6 s of plan); the default run ends
    // at twice the plan.
    sc.duration = Some(sc.start_time + 6.0 * sc.plan_end() + sc.residual_window + 2.0);
    let run = simulate(&sc, Controller::DrcPlus).unwrap();
    for s in &run.samples {
        prop_assert!(sc.path.distance_to(s.q_ref) <= 1e-9);
    }
    prop_assert!(run.metrics.completion_s.is_some());
    Ok(())
}

/// The properties' seed unless `PROPTEST_RNG_SEED` gives another ([`config`]).
const PROPERTY_SEED: u64 = 1;

/// Twelve cases drawn from [`PROPERTY_SEED`], or from `PROPTEST_RNG_SEED` when it is set
/// (to explore other paths). A drc-plus run on one of these paths takes from a fraction of
/// a second to tens of seconds. With a new draw on every run, the planned law's property
/// alone took 19–85 s, and this file 35–152 s of `make test` (2026-12-25): CI time and
/// failures were luck. From a fixed seed both are reproducible.
fn config() -> ProptestConfig {
    config_from(0, 12)
}

/// `cases` cases drawn from [`PROPERTY_SEED`] + `offset`, or from `PROPTEST_RNG_SEED` +
/// `offset` when it is set, so that properties split in parts draw different cases there too.
fn config_from(offset: u64, cases: u32) -> ProptestConfig {
    use proptest::test_runner::RngSeed;
    let mut config = ProptestConfig::with_cases(cases);
    // The default config holds `PROPTEST_RNG_SEED` as a fixed seed when it is set.
    let base = match config.rng_seed {
        RngSeed::Fixed(seed) if std::env::var_os("PROPTEST_RNG_SEED").is_some() => seed,
        _ => PROPERTY_SEED,
    };
    config.rng_seed = RngSeed::Fixed(base.wrapping_add(offset));
    config
}

/// The planned law's twelve cases as two properties of six, from [`PROPERTY_SEED`] and
/// the seed after it, so that the test threads share them. Twelve from one seed took 53 s
/// on one core, the file 74 s; as two, 18 s and 11 s, the file 52 s (2026-12-25; the first
/// seed's later six held its slowest paths).
const PLANNED_HALF: u32 = 6;

proptest! {
    #![proptest_config(config_from(0, PLANNED_HALF))]
    #[test]
    fn drc_plus_references_lie_on_the_path_with_the_planned_law(path in polyline(), theta0 in (-0.1f64..0.1, -0.1f64..0.1)) {
        references_lie_on_the_path(path, theta0, PlusTimeLaw::Planned)?;
    }
}

proptest! {
    #![proptest_config(config_from(1, PLANNED_HALF))]
    #[test]
    fn drc_plus_references_lie_on_the_path_with_the_planned_law_second_half(path in polyline(), theta0 in (-0.1f64..0.1, -0.1f64..0.1)) {
        references_lie_on_the_path(path, theta0, PlusTimeLaw::Planned)?;
    }
}

proptest! {
    #![proptest_config(config())]
    #[test]
    fn drc_plus_references_lie_on_the_path_with_the_shaped_law(path in polyline(), theta0 in (-0.1f64..0.1, -0.1f64..0.1)) {
        references_lie_on_the_path(path, theta0, PlusTimeLaw::Shaped)?;
    }
}

/// Regression (found by the property above): after a replan, DRC backing the new law's
/// clock below 0 was taken for the wait before the motion, and the reference jumped back to
/// the start of the path (31 mm of path deviation, 20° of swing, never completed).
#[test]
fn backing_up_after_a_replan_does_not_send_the_reference_to_the_start() {
    let mut sc = Scenario::test1();
    let pts = [
        (-0.12019939799609503, 0.12176753474026143),
        (0.1094095020363387, 0.014396288986947295),
        (0.0, 0.2362779961259632),
        (0.09032908977871436, -0.07294917239832431),
    ];
    sc.path = PlannedPath::Polyline(
        Polyline::with_axis_speed(pts.iter().map(|p| Vector2::new(p.0, p.1)).collect(), 0.08).unwrap(),
    );
    sc.initial_theta = Vector2::new(-0.0188135883268267, -0.08731968135386511);
    sc.controller.plus_completion_target = None;
    let run = simulate(&sc, Controller::DrcPlus).unwrap();
    let started = run.samples.iter().position(|s| s.l > 0.0).unwrap();
    assert!(run.samples[started..].iter().all(|s| s.l > 0.0), "l went back to the start");
    assert!(run.metrics.completion_s.is_some(), "{:?}", run.metrics);
    assert!(run.metrics.path_dev_m <= m(&sc, Controller::Off).path_dev_m, "{:?}", run.metrics);
}

fn shaped(mut sc: Scenario) -> Scenario {
    sc.controller.plus_time_law = PlusTimeLaw::Shaped;
    sc
}

/// The shaped law: a right angle between two 1.5 s segments, passed with the shaper's
/// stop-and-go steps, cancels the corner's swing across the path too. Measured: residual
/// 1.82° → 0.28°, max 1.92° → 0.72° (DRC: 2.67°, 2.67°), corner cutting 1.33 → 0.67 mm,
/// for 1.2 s more travel.
#[test]
fn shaped_vertices_cancel_the_swing_a_corner_excites() {
    let mut sc = shaped(Scenario::test1());
    sc.path = PlannedPath::Polyline(
        Polyline::with_axis_speed(vec![Vector2::zeros(), Vector2::new(0.15, 0.0), Vector2::new(0.15, 0.15)], 0.1)
            .unwrap(),
    );
    let with = m(&sc, Controller::DrcPlus);
    sc.controller.plus_vertices = false;
    let without = m(&sc, Controller::DrcPlus);
    let drc = m(&sc, Controller::Drc);
    assert!(with.residual_peak_rad.unwrap() < 0.25 * without.residual_peak_rad.unwrap(), "{with:?} vs {without:?}");
    assert!(with.residual_peak_rad.unwrap() < 0.2 * drc.residual_peak_rad.unwrap());
    assert!(with.residual_peak_rad.unwrap() < 5.2e-3, "below the 0.3° goal here");
    assert!(with.path_dev_m < 0.7 * without.path_dev_m);
}

/// The shaped law with `plus_slow_segments`: test1's first segment (0.41 s) is too short for
/// the steps; run so that it lasts one swing period, it excites nothing. Measured residual
/// 0.19°, 0.36° / 0.25° with h −20 / +20 %; completion 6.9 s (2.2× the plan).
#[test]
fn slow_short_segments_bring_the_shaped_law_under_the_residual_goal() {
    let mut sc = shaped(Scenario::test1());
    sc.controller.plus_slow_segments = true;
    let plus = m(&sc, Controller::DrcPlus);
    assert!(plus.residual_peak_rad.unwrap() < 0.25f64.to_radians(), "{plus:?}");
    assert!(plus.path_dev_m <= m(&sc, Controller::Off).path_dev_m);
    for h in [0.8, 1.2] {
        sc.controller.cable_length = Some(0.95 * h);
        let r = m(&sc, Controller::DrcPlus).residual_peak_rad.unwrap();
        assert!(r < 0.45f64.to_radians(), "h×{h}: {}°", r.to_degrees());
    }
}

/// Against the shaped law it replaces as the default, the planned law trades max swing
/// for residual and time on test1. Measured: shaped 0.85° / 0.39° / 5.20 s, planned
/// 1.55° / 0.08° / 4.66 s.
#[test]
fn the_planned_law_ends_with_less_swing_sooner_than_the_shaped_one() {
    let planned = m(&Scenario::test1(), Controller::DrcPlus);
    let shaped = m(&shaped(Scenario::test1()), Controller::DrcPlus);
    assert!(planned.residual_peak_rad.unwrap() < 0.5 * shaped.residual_peak_rad.unwrap());
    assert!(planned.completion_s.unwrap() < shaped.completion_s.unwrap() - 0.3);
}
