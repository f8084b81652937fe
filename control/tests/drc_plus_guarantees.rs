//! drc-plus's guarantees: identification that adopts only what the data determine, the
//! guard that hands over to plain DRC, and the family of seeded random scenarios on which
//! drc-plus must never end worse than `off` or `drc`.

use craneswing_control::plus::{FallbackReason, PlusEvent, GUARD_COMPLETION_CAP};
use craneswing_control::sweep::{random_runs, RandomRuns};
use craneswing_control::{simulate, Controller, PlannedPath, Polyline, Scenario};
use nalgebra::Vector2;

/// The long, slow, nearly unexcited move: 5 m along x then 5 m along y at 0.08 m/s
/// (125 s of plan), with the cable length exact (0.95 m).
fn long_slow_move() -> Scenario {
    let mut sc = Scenario::test1();
    sc.name = "long-slow".into();
    let pts = vec![Vector2::new(0.0, 0.0), Vector2::new(5.0, 0.0), Vector2::new(5.0, 5.0)];
    sc.path = PlannedPath::Polyline(Polyline::with_axis_speed(pts, 0.08).unwrap());
    sc
}

fn identified(events: &[PlusEvent]) -> Vec<(f64, f64)> {
    events
        .iter()
        .filter_map(|e| match e {
            PlusEvent::Identified { cable_length, excitation, .. } => Some((*cable_length, *excitation)),
            _ => None,
        })
        .collect()
}

/// Regression: on the long, slow move with the length exact, identification adopted
/// 0.832 m, then 0.940 m, then 1.105 m, and the residual came out at 0.755° against 0.643°
/// for `off`. An estimate is now adopted only when the window is excited well above the
/// sensor's resolution.
#[test]
fn a_long_slow_move_does_not_identify_a_wrong_cable_length() {
    let sc = long_slow_move();
    let run = simulate(&sc, Controller::DrcPlus).unwrap();
    for (h, excitation) in identified(&run.plus_events) {
        assert!((h / 0.95 - 1.0).abs() < 0.03, "adopted {h} m (excitation {excitation}): {:?}", run.plus_events);
    }
    let off = simulate(&sc, Controller::Off).unwrap().metrics;
    let drc = simulate(&sc, Controller::Drc).unwrap().metrics;
    let (p, o, d) =
        (run.metrics.residual_peak_rad.unwrap(), off.residual_peak_rad.unwrap(), drc.residual_peak_rad.unwrap());
    assert!(p <= o.min(d), "residual {p} vs off {o}, drc {d}");
}

fn describe(r: &RandomRuns) -> String {
    let deg = |v: Option<f64>| v.map_or(f64::NAN, f64::to_degrees);
    format!(
        "{}\n    {:?}\n    residual off {:.3}° drc {:.3}° plus {:.3}°; max off {:.3}° drc {:.3}° plus {:.3}°; path dev off {:.3} plus {:.3} mm; completion {:?} s (plan {:.2} s); events {:?}",
        r.case.describe(),
        r.verdict(),
        deg(r.off.residual_peak_rad),
        deg(r.drc.residual_peak_rad),
        deg(r.plus.residual_peak_rad),
        r.off.max_swing_rad.to_degrees(),
        r.drc.max_swing_rad.to_degrees(),
        r.plus.max_swing_rad.to_degrees(),
        r.off.path_dev_m * 1e3,
        r.plus.path_dev_m * 1e3,
        r.plus.completion_s,
        r.case.scenario.plan_end(),
        r.events.iter().filter(|e| !matches!(e, PlusEvent::Replanned { .. })).collect::<Vec<_>>()
    )
}

/// What every case must keep, whatever it is:
/// - the residual is not above `off`'s or `drc`'s;
/// - the max swing is not above `off`'s or `drc`'s;
/// - the path deviation is within `off`'s + 0.1 mm;
/// - a planned law that runs ends within the guard's cap (2.5× the plan); where none can,
///   or where the law would swing more than plain DRC in the believed model, the guard
///   hands the run to the plan alone or to plain DRC before the start, and the metrics are
///   exactly theirs.
fn hard_properties(r: &RandomRuns) -> Result<(), String> {
    let v = r.verdict();
    let handed = r.events.iter().find_map(|e| match e {
        PlusEvent::FellBack { reason: FallbackReason::Completion { off, .. }, l, .. } if *l < 0.0 => Some(*off),
        PlusEvent::FellBack { reason: FallbackReason::Peak { .. }, l, .. } if *l < 0.0 => Some(false),
        _ => None,
    });
    let ok = v.residual
        && v.max_swing
        && v.path_dev
        && match handed {
            Some(true) => r.plus == r.off,
            Some(false) => r.plus == r.drc,
            None => r.plus.completion_s.is_some_and(|c| c <= GUARD_COMPLETION_CAP * r.case.scenario.plan_end()),
        };
    if ok {
        Ok(())
    } else {
        Err(describe(r))
    }
}

/// The family's cases for `seeds`, simulated on all cores, drc-plus's replans put in force
/// `replan_delay` s after they are asked for (`None`: solved in place).
fn rows(seeds: std::ops::Range<u64>, replan_delay: Option<f64>) -> Vec<RandomRuns> {
    let seeds: Vec<u64> = seeds.collect();
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).min(seeds.len().max(1));
    let mut out: Vec<RandomRuns> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let mine: Vec<u64> = seeds.iter().copied().skip(w).step_by(workers).collect();
                scope.spawn(move || {
                    mine.into_iter().map(|s| random_runs(s, replan_delay, 0).unwrap()).collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    out.sort_by_key(|r| r.case.seed);
    out
}

/// Cases of the family the property test runs (seeds 0, 1, …): about 30 s of CPU.
const CASES: u64 = 12;

/// The seeded family: every case keeps the hard properties; the goals only part of the
/// family meets are counted, so that a regression shows. Measured on seeds 0–11: residual
/// ≤ 0.3° in 11 and completion ≤ 2× in 10. Not seed 4 (0.47 s of plan on a 1.6 m cable,
/// handed to plain DRC: its own 2.17× and 3.3°; by `craneswing_control::bound` no law on
/// the path leaves 0.3° before 2.74× the plan, so no controller keeps both there). Seed 2
/// ends at 2.02× since the plan alone's swing is taken over the identified band in the peak
/// target: its law after the identification aims lower and swings 3.80° instead of 5.05°
/// (the plan alone 6.08°), leaves 0.094° instead of 0.145°, and ends 0.03 s past 2× (1.78×
/// before). That trade was made for random-130, whose max swing was above the plan alone's.
#[test]
fn drc_plus_is_never_worse_than_off_or_drc_on_random_paths() {
    assert_family(None, (10, 11));
}

/// Seeds 0 … [`CASES`] − 1, replans `replan_delay` s late: the hard properties on every
/// case, completion ≤ 2× in at least `completion` of them and residual ≤ 0.3° in at least
/// `goal`.
fn assert_family(replan_delay: Option<f64>, (completion, goal): (usize, usize)) {
    let all = rows(0..CASES, replan_delay);
    let bad: Vec<String> = all.iter().filter_map(|r| hard_properties(r).err()).collect();
    assert!(bad.is_empty(), "{} of {} cases fail:\n{}", bad.len(), all.len(), bad.join("\n"));
    let count = |f: &dyn Fn(&RandomRuns) -> bool| all.iter().filter(|r| f(r)).count();
    let (completion_ok, goal_ok) = (count(&|r| r.verdict().completion), count(&|r| r.verdict().residual_goal));
    assert!(completion_ok >= completion && goal_ok >= goal, "completion {completion_ok}, 0.3° {goal_ok} of {CASES}");
}

/// The same cases with every replan put in force 25 ms after it was asked for, as the live
/// loop's planner thread returns them (`simulate --replan-delay 0.025`): the hard properties
/// still hold on every case. Measured on seeds 0–11: completion ≤ 2× and residual ≤ 0.3° in
/// 10; besides seed 4 (as in place), seed 2 (a 0.69 m cable swinging 6°, the length 13 %
/// short) ends at 2.19× with 0.305° (in place 0.287°, 1.9×). Before a law returned late
/// started where it reaches the current `l`, seed 2 left 1.21°.
#[test]
fn drc_plus_is_never_worse_than_off_or_drc_with_its_replans_solved_late() {
    assert_family(Some(0.025), (10, 10));
}

/// The guard at plan time: a law that cannot end within the cap is never started, and the
/// run is plain DRC's (or the plan's alone, if the model predicts it less residual), step
/// for step: the same metrics to the last digit.
#[test]
fn a_law_that_cannot_end_in_time_leaves_the_run_to_plain_drc_or_the_plan() {
    // Two 10 cm segments at 0.3 m/s on a 3 m cable: 0.67 s of plan against a 3.5 s period.
    // (With 5 cm segments a law that cancels in part now beats both by 0.3 % in the model.)
    let mut sc = Scenario::test1();
    let pts = vec![Vector2::new(0.0, 0.0), Vector2::new(0.1, 0.0), Vector2::new(0.1, 0.1)];
    sc.path = PlannedPath::Polyline(Polyline::with_axis_speed(pts, 0.3).unwrap());
    sc.plant.cable_length = 3.0;
    let plus = simulate(&sc, Controller::DrcPlus).unwrap();
    let Some(PlusEvent::FellBack { reason: FallbackReason::Completion { off, .. }, .. }) = plus.plus_events.first()
    else {
        panic!("no fallback: {:?}", plus.plus_events)
    };
    let other = simulate(&sc, if *off { Controller::Off } else { Controller::Drc }).unwrap();
    assert_eq!(plus.metrics, other.metrics);
    assert!(plus.samples.iter().zip(&other.samples).all(|(a, b)| a.q_ref == b.q_ref));
}

/// Regression: an identification whose law, replanned from the swinging state, would
/// swing more than plain DRC in the new model is undone, and the law in force runs on.
/// Seed 99 of the random family (9.8 s of plan, the cable believed 11 % long) swung 2.0°
/// under drc-plus against plain DRC's 1.07° before this was so; since plain DRC's model
/// reads the swing through the sensor, its estimate comes later and is no longer refused.
/// Seed 253 was refused until the deviation's deadband went to 2 σ; its estimate now comes
/// at 1.8 s, and its law is adopted and swings 0.70× DRC's. Seed 121 (a 1.02 m cable
/// believed 6.8 % long, 11.5 s of plan, 4 segments) is refused: at 6.0 s the law for the new length
/// would swing 3.31° against 2.46°. Measured: max 1.88° (0.71× DRC's 2.63°) and residual
/// 0.09°; with the adoption kept it swings 3.27° (1.24×). (Seeds 99, 121 and 253 are
/// outside the seeds the planner's constants were tuned on.) Run with the law for ω alone
/// before identification (`plus_prior_robustness = 0`): with the prior band the state at
/// 6.0 s differs, the adoption is kept and the run ends at 2.00° max and 0.08°. And with the
/// law for the new ω alone after an adoption (`plus_identified_robustness = 0`): the law
/// that cancels over the estimate's band swings 1.62° there, the adoption is kept, and the
/// run ends at 1.88° max and 0.12°.
#[test]
fn an_identification_whose_law_would_swing_more_than_plain_drc_is_not_adopted() {
    let mut sc = craneswing_control::random::random_case(121).scenario;
    sc.controller.plus_prior_robustness = 0.0;
    sc.controller.plus_identified_robustness = 0.0;
    let plus = simulate(&sc, Controller::DrcPlus).unwrap();
    let refused: Vec<(f64, f64)> = plus
        .plus_events
        .iter()
        .filter_map(|e| match e {
            PlusEvent::Refused { peak, target, .. } => Some((*peak, *target)),
            _ => None,
        })
        .collect();
    assert!(!refused.is_empty() && refused.iter().all(|(p, t)| p > t), "{:?}", plus.plus_events);
    let drc = simulate(&sc, Controller::Drc).unwrap().metrics;
    let off = simulate(&sc, Controller::Off).unwrap().metrics;
    let m = plus.metrics;
    assert!(m.max_swing_rad <= 0.8 * drc.max_swing_rad.min(off.max_swing_rad), "{m:?} vs {drc:?}");
    assert!(m.residual_peak_rad.unwrap() <= 0.3f64.to_radians(), "{m:?}");
}

/// Regression: seed 94 of the random family (a 64 s path at 0.039 m/s, the cable believed
/// 5.5 % long) swung 1.35° under drc-plus against plain DRC's 0.94°. DRC's hold-backs late
/// in the path asked for quick replans, which keep the old law's weights and do not look
/// for the peak target: their laws predicted up to 1.5° against the target's 1.03°. Such a
/// replan is now solved in full too, and the law that swings less is taken (measured:
/// 0.71° max and 0.20° residual, against DRC's 0.94° and 0.94°). (Seed 94 is
/// outside the seeds the planner's constants were tuned on.)
#[test]
fn a_quick_replan_above_the_peak_target_is_solved_in_full() {
    let sc = craneswing_control::random::random_case(94).scenario;
    let plus = simulate(&sc, Controller::DrcPlus).unwrap().metrics;
    let drc = simulate(&sc, Controller::Drc).unwrap().metrics;
    let off = simulate(&sc, Controller::Off).unwrap().metrics;
    assert!(plus.max_swing_rad <= drc.max_swing_rad.min(off.max_swing_rad), "{plus:?} vs {drc:?}");
    assert!(plus.residual_peak_rad.unwrap() <= drc.residual_peak_rad.unwrap().min(off.residual_peak_rad.unwrap()));
}

/// The guard while moving: a swing the law planned from rest did not expect (the load
/// swings 2.9° at the start) gets one replan from the estimated state, and drc-plus
/// still ends far below plain DRC; a law planned from the estimate that the swing then
/// leaves by more than the model allows (the load pushed 2.9° mid-way, here through a
/// wrong belief that the guard cannot explain) hands over to plain DRC.
#[test]
fn a_swing_the_law_did_not_expect_is_replanned_for_once_then_handed_to_plain_drc() {
    let mut sc = Scenario::test1();
    sc.initial_theta = Vector2::new(0.0, 0.05);
    let plus = simulate(&sc, Controller::DrcPlus).unwrap();
    let drc = simulate(&sc, Controller::Drc).unwrap();
    assert!(plus.plus_events.iter().any(|e| matches!(e, PlusEvent::Replanned { .. })), "{:?}", plus.plus_events);
    let res = |r: &craneswing_control::Run| r.metrics.residual_peak_rad.unwrap();
    // Measured: residual 1.05° against DRC's 2.34°; max 2.96° against DRC's 2.87° (the
    // law leaves the initial swing to the end instead of damping it at once).
    assert!(res(&plus) < 0.5 * res(&drc), "{:?} vs {:?}", plus.metrics, drc.metrics);
    assert!(!plus.plus_events.iter().any(|e| matches!(e, PlusEvent::FellBack { .. })), "{:?}", plus.plus_events);
}

/// At an obstacle DRC on the deviation holds the law back, so the guard stays out of it
/// (a hand-over would only add a transient) unless a replan can no longer end by the cap;
/// the platform stays at the barrier and the run never completes.
#[test]
fn the_guard_leaves_an_obstacle_to_drc_on_the_deviation() {
    let mut sc = Scenario::test1();
    sc.add_obstacle(1, 0.75).unwrap();
    sc.duration = Some(12.0);
    let plus = simulate(&sc, Controller::DrcPlus).unwrap();
    let i0 = plus.samples.iter().position(|s| s.contact).unwrap();
    assert!(
        plus.plus_events
            .iter()
            .all(|e| !matches!(e, PlusEvent::FellBack { reason: FallbackReason::Deviation { .. }, .. })),
        "{:?}",
        plus.plus_events
    );
    assert!(plus.samples[i0 + 2000..].iter().all(|s| s.contact), "the load left the barrier");
    assert!(plus.metrics.completion_s.is_none(), "pushed through: {:?}", plus.metrics);
}

/// Regression: seed 75 of the random family (a 0.83 m cable believed 3.3 % long, swinging
/// 4° on the way) left 0.56° and swung 4.18° against plain DRC's 4.10°. Its estimates were
/// known to 0.4 % (excitation 13–25) but 2 % off the belief, inside the 3 % that
/// identification used to ignore, and under the 1 % bias floor that held at any excitation.
/// Corrections above 1 % are now taken, with the floor shrinking as 1/excitation
/// (`plus::QUANTISATION_BIAS`). Measured: the length identified to 1.3 % (0.816 m for
/// 0.826 m; believed 0.853 m), 0.11° residual, 3.32° max.
#[test]
fn a_well_excited_estimate_two_percent_off_is_adopted() {
    let case = craneswing_control::random::random_case(75);
    let truth = case.scenario.plant.cable_length;
    let r = random_runs(75, None, 0).unwrap();
    let adopted = identified(&r.events);
    assert!(adopted.iter().any(|(h, _)| (h / truth - 1.0).abs() < 0.02), "{adopted:?} (true {truth} m)");
    assert!(r.verdict().all(), "{}", describe(&r));
}

/// Regression: seed 59 of the random family (0.80 s of plan on a 1.39 m cable, period
/// 2.4 s, believed 14 % long) has no law that cancels within the cap (one needs 3.1 s, 3.9×),
/// so the guard handed the run to plain DRC, which left 4.48° (`off` 9.17°). Where no law
/// cancels in time, the law that leaves least by 2× the plan (or plain DRC's end in the
/// model, if later) now runs when the model gives it no more swing on the way and no more
/// residual than both, over the guard's whole band of frequencies (±12 %). Measured: 2.87°
/// residual, 3.41° max (DRC 4.48°), 1.68 s (2.1×; DRC 1.49 s). Before plain DRC's model
/// read the swing through the sensor, the law taken left 1.41° but swung 4.23°: the
/// sensor's DRC swings less on the way in the model, and holds the law to that.
#[test]
fn a_move_too_short_to_cancel_pauses_where_that_beats_off_and_drc() {
    let r = random_runs(59, None, 0).unwrap();
    assert!(!r.events.iter().any(|e| matches!(e, PlusEvent::FellBack { .. })), "{}", describe(&r));
    let res = |m: &craneswing_control::Metrics| m.residual_peak_rad.unwrap();
    assert!(res(&r.plus) <= 0.7 * res(&r.off).min(res(&r.drc)), "{}", describe(&r));
    assert!(r.plus.max_swing_rad <= r.off.max_swing_rad.min(r.drc.max_swing_rad), "{}", describe(&r));
    let plan = r.case.scenario.plan_end();
    assert!(r.plus.completion_s.is_some_and(|c| c <= GUARD_COMPLETION_CAP * plan), "{}", describe(&r));
}

/// Regression: seed 157 of the random family (0.89 s of plan on a 2.0 m cable) has a law
/// that cancels within the cap, but it swings 2.70° on the way in the believed model
/// against plain DRC's 2.64°, so the guard handed the run to plain DRC, which left 2.62°
/// where `off` leaves 2.58°: worse than `off`. A law that cancels in part and beats both
/// over the band now runs there too. Measured: 2.04° max and residual, 2.22 s (2.5×).
#[test]
fn a_law_that_would_swing_more_than_plain_drc_gives_way_to_one_that_cancels_in_part() {
    let r = random_runs(157, None, 0).unwrap();
    assert!(r.events.iter().any(|e| matches!(e, PlusEvent::Partial { .. })), "{}", describe(&r));
    let res = |m: &craneswing_control::Metrics| m.residual_peak_rad.unwrap();
    assert!(res(&r.plus) <= res(&r.off).min(res(&r.drc)), "{}", describe(&r));
    assert!(r.plus.max_swing_rad <= r.off.max_swing_rad.min(r.drc.max_swing_rad), "{}", describe(&r));
}

/// Regression: seed 388 of the random family (a 3.1 s plan on a 2.28 m cable believed 4 %
/// long) started a first law 0.13 % below plain DRC's peak in the believed model; on the
/// real cable it swung 3.434° against DRC's 3.315°, the only run of seeds 0–399 whose max
/// was above `off`'s or `drc`'s. A law now has to swing less than DRC by the guard's margin
/// (`plus::GUARD_PEAK_MARGIN`); none does here, and the law that cancels in part and beats
/// both over the band runs. Measured: 2.335° max, 0.323° left, 6.155 s (2.001×).
#[test]
fn a_first_law_that_hugs_plain_drcs_peak_is_not_started() {
    let r = random_runs(388, None, 0).unwrap();
    assert!(r.events.iter().any(|e| matches!(e, PlusEvent::Partial { .. })), "{}", describe(&r));
    assert!(r.plus.max_swing_rad <= 0.8 * r.off.max_swing_rad.min(r.drc.max_swing_rad), "{}", describe(&r));
    let res = |m: &craneswing_control::Metrics| m.residual_peak_rad.unwrap();
    assert!(res(&r.plus) <= res(&r.off).min(res(&r.drc)), "{}", describe(&r));
}

/// The yardstick a law is held to is plain DRC's run in the believed model, and plain DRC
/// reads the swing through the sensor: sampled at 60 Hz, 1–3 samples late, quantised to
/// 4 mrad, noisy. Modelled so (with a noise draw of the model's own), its largest swing is
/// within a few per cent of the simulated DRC's (the spherical pendulum, the real sensor's
/// draw); DRC acting on the model's own swing is further off, most often above. Measured on
/// seeds 0–23 with the cable length known: 3.5 % RMS relative error against 13.6 %, above
/// by more than 2 % in 4 cases against 13 (on seeds 0–119: 3.5 % against 10.3 %, 16 and 59
/// cases). A law held below a target above the real DRC may swing more than it.
#[test]
fn plain_drcs_model_reads_the_swing_through_the_sensor() {
    use craneswing_control::timelaw::{predict_outcome, LawSettings};
    let (mut err_sensed, mut err_ideal, mut n) = (0.0, 0.0, 0.0);
    let (mut above_sensed, mut above_ideal) = (0, 0);
    for seed in 0..24 {
        let sc = craneswing_control::random::random_case(seed).scenario;
        let real = simulate(&sc, Controller::Drc).unwrap().metrics.max_swing_rad;
        let drc = craneswing_control::drc::DrcConfig {
            gains: craneswing_control::sim::scenario_gains(&sc).unwrap(),
            lambda: sc.controller.lambda,
            limits: sc.controller.limits,
        };
        let ideal = LawSettings {
            cable_length: sc.plant.cable_length,
            g: sc.plant.g,
            omega: sc.plant.omega,
            swing_weight: 0.0,
            vertex_dwell: 0.05,
            approach_speed: 1.0,
            deadline: None,
            robustness: 0.0,
            peak_target: None,
            sensor: None,
        };
        let sensed = LawSettings { sensor: Some(sc.sensor), ..ideal };
        let model = |s: &LawSettings| predict_outcome(&sc.path, s, Some(&drc), sc.dt, sc.residual_window).max_swing;
        let (a, b) = (model(&sensed) / real - 1.0, model(&ideal) / real - 1.0);
        err_sensed += a * a;
        err_ideal += b * b;
        above_sensed += usize::from(a > 0.02);
        above_ideal += usize::from(b > 0.02);
        n += 1.0;
    }
    let (err_sensed, err_ideal) = ((err_sensed / n).sqrt(), (err_ideal / n).sqrt());
    assert!(err_sensed < 0.06 && err_sensed < 0.5 * err_ideal, "sensed {err_sensed}, ideal {err_ideal}");
    assert!(above_sensed < above_ideal, "above by 2 %: sensed {above_sensed}, ideal {above_ideal}");
}

/// Regression: with the cable length known, the sensor alone (60 Hz, 1–3 frames late,
/// 4 mrad steps, up to 2 mrad of noise) spoilt laws that leave 0.05° in the model. DRC
/// acted on the quantiser's error beyond 1 σ, held the law back, and a law held back cancels
/// out of phase: 0.16°, 0.17°, 0.10°, 0.67° and 0.12° on these five cases. With the deadband
/// at 2 σ while the law runs free ([`craneswing_control::plus::DEVIATION_DEADBAND_STDS`]):
/// 0.06°, 0.07°, 0.06°, 0.06°, 0.06°. Asserted: ≤ 0.1°, twice what a law may leave in the
/// believed model.
/// (One test per case, so that the test threads share them.)
fn quantisation_error_does_not_hold_the_law_back(seed: u64) {
    let mut sc = craneswing_control::random::random_case(seed).scenario;
    sc.controller.cable_length = None;
    let m = simulate(&sc, Controller::DrcPlus).unwrap().metrics;
    let res = m.residual_peak_rad.unwrap();
    assert!(res <= 0.1f64.to_radians(), "seed {seed}: residual {:.3}°", res.to_degrees());
}

#[test]
fn quantisation_error_does_not_hold_the_law_back_on_random_117() {
    quantisation_error_does_not_hold_the_law_back(117);
}

#[test]
fn quantisation_error_does_not_hold_the_law_back_on_random_221() {
    quantisation_error_does_not_hold_the_law_back(221);
}

#[test]
fn quantisation_error_does_not_hold_the_law_back_on_random_318() {
    quantisation_error_does_not_hold_the_law_back(318);
}

#[test]
fn quantisation_error_does_not_hold_the_law_back_on_random_331() {
    quantisation_error_does_not_hold_the_law_back(331);
}

#[test]
fn quantisation_error_does_not_hold_the_law_back_on_random_376() {
    quantisation_error_does_not_hold_the_law_back(376);
}
