//! drc-plus against plain DRC and the plan, in the default simulation, also with the
//! controller's cable length 20 % off. Measured values (README) are in the comments; the
//! asserts keep a margin.

use craneswing_control::estimator::{EstimatorParams, SwingEstimator};
use craneswing_control::{simulate, Controller, Metrics, Plant, PlantParams, PlannedPath, Polyline, Scenario, SwingSensor, SensorParams};
use nalgebra::Vector2;
use proptest::prelude::*;

fn m(sc: &Scenario, c: Controller) -> Metrics {
    simulate(sc, c).unwrap().metrics
}

/// test1 (measured, h exact / −20 % / +20 %): residual 0.39 / 0.48 / 0.36° against DRC's
/// 1.64 / 1.67 / 1.62°; max swing 0.85 / 0.79 / 0.88° against 1.64 / 1.67 / 1.62°.
/// test2: residual 1.39 / 1.46 / 1.36° against 2.37 / 2.42 / 2.33°; max 1.85 / 1.85 / 1.83°
/// against 2.37 / 2.42 / 2.33°. The path deviation is never above `off`'s.
#[test]
fn drc_plus_beats_drc_on_max_and_residual_swing_even_with_a_20_percent_length_error() {
    for base in [Scenario::test1(), Scenario::test2()] {
        for h_err in [1.0, 0.8, 1.2] {
            let mut sc = base.clone();
            sc.controller.cable_length = Some(sc.plant.cable_length * h_err);
            let (off, drc, plus) = (m(&sc, Controller::Off), m(&sc, Controller::Drc), m(&sc, Controller::DrcPlus));
            let tag = format!("{} h×{h_err}", sc.name);
            assert!(plus.max_swing_rad < 0.85 * drc.max_swing_rad, "{tag}: max {plus:?} vs {drc:?}");
            let (rp, rd) = (plus.residual_peak_rad.unwrap(), drc.residual_peak_rad.unwrap());
            assert!(rp < 0.7 * rd, "{tag}: residual {rp} vs {rd}");
            assert!(plus.path_dev_m <= off.path_dev_m + 1e-5, "{tag}: path dev {} vs off {}", plus.path_dev_m, off.path_dev_m);
            // Completion: measured 1.62× (test1) and 1.36× (test2) the undelayed plan.
            assert!(plus.completion_s.unwrap() < 1.8 * sc.plan_end(), "{tag}: {:?}", plus.completion_s);
        }
    }
}

/// RMS error, over every control step, of the estimator's current swing and of the held
/// camera sample (60 Hz, one sample late, 4e-3 rad steps) on a moving platform.
fn estimator_vs_held_sample(model_h: f64) -> (f64, f64) {
    let prm = PlantParams::default();
    let mut plant = Plant::new(prm, Vector2::zeros(), Vector2::new(0.03, -0.02), Vector2::zeros());
    let mut sensor = SwingSensor::new(SensorParams::default());
    let mut est = SwingEstimator::new(
        EstimatorParams { cable_length: model_h, g: 9.81, omega: 40.0, meas_std: 4e-3 / 12f64.sqrt(), accel_std: 0.05, history_s: 0.5 },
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

/// Measured: exact model 1.01e-3 against 3.18e-3 rad for the held sample (×3.1); model
/// cable length 20 % long 1.06e-3 (×3.0), 20 % short 1.08e-3. Most of what is left is the
/// 4e-3 rad quantisation, which is not white noise.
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

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Shaped time law, end damping and all: every reference lies on the path.
    #[test]
    fn drc_plus_references_lie_on_the_path(path in polyline(), theta0 in (-0.1f64..0.1, -0.1f64..0.1)) {
        let mut sc = Scenario::test1();
        sc.path = path;
        sc.initial_theta = Vector2::new(theta0.0, theta0.1);
        let run = simulate(&sc, Controller::DrcPlus).unwrap();
        for s in &run.samples {
            prop_assert!(sc.path.distance_to(s.q_ref) <= 1e-9);
        }
        prop_assert!(run.metrics.completion_s.is_some());
    }
}

/// A right angle between two 1.5 s segments: passing the vertex with the shaper's
/// stop-and-go steps cancels the corner's swing across the path too. Measured: residual
/// 1.82° → 0.28°, max 1.92° → 0.72° (DRC: 2.67°, 2.67°), corner cutting 1.33 → 0.67 mm,
/// for 1.2 s more travel.
#[test]
fn shaped_vertices_cancel_the_swing_a_corner_excites() {
    let mut sc = Scenario::test1();
    sc.path = PlannedPath::Polyline(Polyline::with_axis_speed(vec![Vector2::zeros(), Vector2::new(0.15, 0.0), Vector2::new(0.15, 0.15)], 0.1).unwrap());
    let with = m(&sc, Controller::DrcPlus);
    sc.controller.plus_vertices = false;
    let without = m(&sc, Controller::DrcPlus);
    let drc = m(&sc, Controller::Drc);
    assert!(with.residual_peak_rad.unwrap() < 0.25 * without.residual_peak_rad.unwrap(), "{with:?} vs {without:?}");
    assert!(with.residual_peak_rad.unwrap() < 0.2 * drc.residual_peak_rad.unwrap());
    assert!(with.residual_peak_rad.unwrap() < 5.2e-3, "below the 0.3° goal here");
    assert!(with.path_dev_m < 0.7 * without.path_dev_m);
}

/// `plus_slow_segments`: test1's first segment (0.41 s) is too short for the steps; run so
/// that it lasts one swing period, it excites nothing. Measured residual 0.19° (goal
/// ≤ 0.3°), 0.36° / 0.25° with h −20 / +20 %; completion 6.9 s (2.2× the plan), the
/// price of it.
#[test]
fn slow_short_segments_bring_test1_residual_under_the_goal() {
    let mut sc = Scenario::test1();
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
