//! The closed-loop simulator: sensor → controller → inner position loop → pendulum, at the
//! scenario's `dt`, and the metrics of DESIGN.md computed from the true plant state.

use crate::drc::{lqr_gains, DrcConfig};
use crate::error::{ControlError, Result};
use crate::plant::Plant;
use crate::runtime::{Runtime, RuntimeSettings};
use crate::scenario::Scenario;
use crate::sensor::SwingSensor;
use crate::shaper::{Shaper, ShaperKind};
use nalgebra::{Matrix2, Vector2, Vector3};

/// The outer-loop controllers that can be compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Controller {
    /// The plan alone: reference `q_ref(t − t_start)`.
    Off,
    /// Delayed Reference Control (section 3).
    Drc,
    /// ZV-shaped plan.
    Zv,
    /// ZVD-shaped plan.
    Zvd,
    /// EI-shaped plan.
    Ei,
    /// DRC with a shaped time law along the path, end damping and a latency-compensating
    /// swing estimator (`plus`, `estimator`).
    DrcPlus,
}

impl Controller {
    /// All controllers, in report order.
    pub const ALL: [Controller; 6] =
        [Controller::Off, Controller::Drc, Controller::DrcPlus, Controller::Zv, Controller::Zvd, Controller::Ei];

    /// The CLI / JSON name.
    pub fn name(self) -> &'static str {
        match self {
            Controller::Off => "off",
            Controller::Drc => "drc",
            Controller::Zv => "zv",
            Controller::Zvd => "zvd",
            Controller::Ei => "ei",
            Controller::DrcPlus => "drc-plus",
        }
    }

    /// Parse a CLI name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    pub(crate) fn shaper_kind(self) -> Option<ShaperKind> {
        match self {
            Controller::Zv => Some(ShaperKind::Zv),
            Controller::Zvd => Some(ShaperKind::Zvd),
            Controller::Ei => Some(ShaperKind::Ei),
            _ => None,
        }
    }
}

/// One control step of a run (true state, what the controller saw and did).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// True swing (rad).
    pub theta: Vector2<f64>,
    /// The swing value the controller used (rad), if it had one yet.
    pub theta_meas: Option<Vector2<f64>>,
    /// Delay τ (s); 0 for controllers other than DRC.
    pub tau: f64,
    /// Path parameter l of the reference (s); `t − t_start` for time-based controllers.
    pub l: f64,
    /// Reference sent to the position loop (m).
    pub q_ref: Vector2<f64>,
    /// Actual platform position (m).
    pub q: Vector2<f64>,
    /// Load position (m).
    pub load: Vector3<f64>,
    /// Load against the obstacle.
    pub contact: bool,
}

/// The metrics of DESIGN.md (SI units; `None` is JSON null).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// max |θ| over the run (rad).
    pub max_swing_rad: f64,
    /// RMS |θ| while 0 < l < L (rad).
    pub rms_swing_moving_rad: f64,
    /// max |θ| over the residual window after completion (rad); `None` if never completed.
    pub residual_peak_rad: Option<f64>,
    /// Motion start to completion (s); `None` if never completed.
    pub completion_s: Option<f64>,
    /// Max distance of the actual platform position from the geometric path (m).
    pub path_dev_m: f64,
    /// Final τ (s); for shapers the delay they add (their last impulse time); 0 for `off`.
    pub tau_final_s: f64,
}

/// One simulated run.
#[derive(Debug, Clone)]
pub struct Run {
    /// Scenario name.
    pub scenario: String,
    /// Controller.
    pub controller: Controller,
    /// One sample per control step.
    pub samples: Vec<Sample>,
    /// The run's metrics.
    pub metrics: Metrics,
    /// The DRC gains used, if DRC ran (m/s).
    pub gains: Option<Matrix2<f64>>,
    /// What `drc-plus` decided on its own (identification, replans).
    pub plus_events: Vec<crate::plus::PlusEvent>,
}

/// K for a scenario: explicit gains, else LQR, else eq. (17) with the controller's belief
/// of the cable length.
pub fn scenario_gains(sc: &Scenario) -> Result<Matrix2<f64>> {
    let h = sc.model_cable_length();
    if let Some(k) = sc.controller.gains {
        return Ok(k);
    }
    if let Some(w) = &sc.controller.lqr {
        return lqr_gains(h, sc.plant.g, w);
    }
    Ok(DrcConfig::from_damping(sc.controller.xi, h, sc.plant.g, sc.controller.lambda).gains)
}

/// The `drc-plus` controller and its swing estimator for a scenario, the estimator's
/// clock starting at `t_start` (s).
pub fn drc_plus_for(sc: &Scenario, t_start: f64) -> Result<crate::plus::DrcPlusLoop> {
    sc.validate_drc_plus()?;
    let k = scenario_gains(sc)?;
    let meas_std = (sc.sensor.quantum.powi(2) / 12.0 + sc.sensor.noise_std.powi(2)).sqrt().max(1e-4);
    let wn = (sc.plant.g / sc.model_cable_length()).sqrt();
    // With hoisting, the stop is shaped for the cable length when the plan ends.
    let ratio = sc.model_cable_length() / sc.plant.cable_length;
    let h_end = sc.hoist.as_ref().map_or(sc.model_cable_length(), |h| h.at(sc.start_time + sc.plan_end()).0 * ratio);
    let mut cfg = crate::plus::PlusConfig {
        drc: DrcConfig { gains: k, lambda: sc.controller.lambda, limits: sc.controller.limits },
        shaper: Shaper::design(sc.controller.plus_shaper, wn, sc.controller.shaper_damping),
        shaper_end: Shaper::design(
            sc.controller.plus_shaper,
            (sc.plant.g / h_end).sqrt(),
            sc.controller.shaper_damping,
        ),
        t_restore: 1.0,
        max_backoff: 0.5,
        // Corners: a vertex between two segments long enough to hold the steps (at least the
        // shaper's duration) gets the stop-and-go steps. With `plus_slow_segments`, a shorter
        // segment runs at the speed that makes it last one swing period, and the long
        // segment next to it starts or stops in steps at their vertex.
        vertices: Vec::new(),
        slow_segments: Vec::new(),
        law: None,
        replan: None,
        deadband: 0.0,
        holding_deadband: 0.0,
        guard: None,
    };
    if let (crate::path::PlannedPath::Polyline(p), true) = (&sc.path, sc.controller.plus_vertices) {
        let k = p.knots();
        let need = Shaper::design(sc.controller.plus_shaper, wn, sc.controller.shaper_damping).duration();
        let period = 2.0 * std::f64::consts::PI / wn;
        let long = |i: usize| k[i + 1] - k[i] >= need;
        for i in (0..k.len() - 1).filter(|_| sc.controller.plus_slow_segments) {
            if !long(i) {
                let d = k[i + 1] - k[i];
                let periods = (d / period).ceil().max(1.0);
                cfg.slow_segments.push((k[i], k[i + 1], d / (periods * period)));
            }
        }
        cfg.vertices = (1..k.len() - 1).filter(|&i| long(i - 1) && long(i)).map(|i| k[i]).collect();
        // A long segment next to a slow one still starts or stops in steps at that vertex.
        for i in (1..k.len() - 1).filter(|_| sc.controller.plus_slow_segments) {
            if long(i - 1) != long(i) {
                cfg.vertices.push(k[i]);
            }
        }
    }
    // The planned law assumes a constant cable length; with hoisting the shaped law runs.
    let planned = sc.controller.plus_time_law == crate::scenario::PlusTimeLaw::Planned && sc.hoist.is_none();
    // A law that cancels only in part ([`crate::timelaw::TimeLaw::plan_by`]) was checked over
    // the whole band of frequencies: no identification then (a replan for a new frequency
    // would not end in time either, and would hand the run to plain DRC part-way).
    let mut partial: Option<crate::plus::PlusEvent> = None;
    if planned {
        let c = &sc.controller;
        let settings = crate::timelaw::LawSettings {
            cable_length: sc.model_cable_length(),
            g: sc.plant.g,
            omega: sc.plant.omega,
            swing_weight: c.plus_swing_weight,
            vertex_dwell: c.plus_vertex_dwell.unwrap_or(2.0 / sc.plant.omega),
            approach_speed: c.plus_approach_speed,
            deadline: c.plus_completion_target.map(|f| f * sc.path.end()),
            robustness: c.plus_robustness,
            peak_target: None,
            sensor: Some(sc.sensor),
        };
        let tail = sc.residual_window + 2.0;
        // What the plan alone and plain DRC would do in the believed model: the law is to
        // swing less on the way than either, and the guard picks between them where no law
        // ends in time.
        let latest = crate::sweep::COMPLETION_LIMIT * sc.path.end();
        // Plain DRC over the prior's band; the plan alone at ω only (the band check below
        // holds the first law below it over ±8 %; with the plan alone's band here too,
        // random-157's partial law left 2.62°, above both).
        let band = crate::plus::GUARD_PRIOR_UNCERTAINTY;
        let (target, off, with_drc) = crate::timelaw::PeakTarget::for_model(
            &sc.path,
            &settings,
            cfg.drc,
            (sc.dt, sc.residual_window),
            latest,
            (band, 0.0),
        );
        let base = settings;
        // The safety net: the law records the band a frequency error may take its swing to.
        let mut guard = crate::plus::Guard::new(meas_std, sc.path.end());
        let start = crate::timelaw::PlanStart::at_rest(&sc.path);
        // Until identification, the law cancels over the prior's band where it still ends by
        // the completion target, leaves little at ω itself, and leaves less than the law for
        // ω alone over twice that band (`plus_prior_robustness`, `plus::PRIOR_BAND_CHECKED`,
        // `plus::PRIOR_BAND_RESIDUAL`).
        let plan_for = |target: crate::timelaw::PeakTarget| {
            let settings = crate::timelaw::LawSettings { peak_target: Some(target), ..base };
            let law = crate::timelaw::TimeLaw::plan(&sc.path, &settings, sc.dt, tail);
            let robust = crate::timelaw::LawSettings {
                robustness: settings.robustness.max(c.plus_prior_robustness),
                ..settings
            };
            if robust.robustness > settings.robustness {
                let robust_law = crate::timelaw::TimeLaw::plan(&sc.path, &robust, sc.dt, tail);
                let checked = crate::plus::PRIOR_BAND_CHECKED;
                if crate::plus::band_law_runs(&sc.path, &settings, &start, &law, &robust_law, checked) {
                    return (robust, robust_law);
                }
            }
            (settings, law)
        };
        let (mut settings, mut law) = plan_for(target);
        // The law is held below the swing of the plan alone and of plain DRC at five
        // frequencies the cable may have (`plus_peak_band`, `plus::PEAK_BAND`), not only at
        // the believed one: where it swings more than the less of them somewhere in the
        // band, it is planned again for a target lowered by that ratio
        // (`plus::PEAK_BAND_RETRIES`), and the new law taken if it swings less so and leaves
        // about as little in the model.
        let peak_band = (c.plus_peak_band > 0.0).then(|| {
            crate::timelaw::BandOutcomes::new(&sc.path, &base, &cfg.drc, sc.dt, sc.residual_window, c.plus_peak_band)
        });
        let ratio_of =
            |l: &crate::timelaw::TimeLaw| peak_band.as_ref().map_or(0.0, |b| l.peak_ratio_to_off_and_drc(&sc.path, b));
        // Only a law the guard lets run is held so (one that cancels in part is chosen over
        // the band below), and only by laws the guard lets run too.
        guard.drc_peak = with_drc.max_swing;
        let runs =
            |l: &crate::timelaw::TimeLaw| l.duration() <= guard.completion_cap && l.peak_swing() <= guard.drc_peak;
        // A law planned again is taken only if it leaves about as little in the model.
        let about_as_little = |old: &crate::timelaw::TimeLaw, new: &crate::timelaw::TimeLaw| {
            let allowed =
                (old.predicted_residual() + crate::plus::PEAK_BAND_SLACK).max(crate::timelaw::RESIDUAL_TOLERANCE);
            new.predicted_residual() <= allowed
        };
        let mut ratio = ratio_of(&law);
        let mut lowered = target;
        for _ in 0..crate::plus::PEAK_BAND_RETRIES {
            if ratio <= 1.0 || !runs(&law) {
                break;
            }
            lowered = crate::timelaw::PeakTarget { swing: lowered.swing / ratio, ..lowered };
            let (s2, l2) = plan_for(lowered);
            let r2 = ratio_of(&l2);
            if r2 < ratio && runs(&l2) && about_as_little(&law, &l2) {
                (settings, law, ratio) = (s2, l2, r2);
            }
        }
        // The guard starts a law only if it swings less than plain DRC by a margin
        // (`plus::GUARD_PEAK_MARGIN`). One that runs but swings within it is planned once more
        // for a target lowered by as much, and that law taken if it clears the margin and
        // leaves about as little in the model; else the search below for a law that cancels
        // in part, checked over the whole band, or plain DRC.
        let clears = |l: &crate::timelaw::TimeLaw| runs(l) && l.peak_swing() <= guard.peak_allowed();
        if runs(&law) && !clears(&law) {
            let by = guard.peak_allowed() / law.peak_swing().max(f64::MIN_POSITIVE);
            let (s2, l2) = plan_for(crate::timelaw::PeakTarget { swing: lowered.swing * by, ..lowered });
            if clears(&l2) && about_as_little(&law, &l2) {
                (settings, law) = (s2, l2);
            }
        }
        let cleared = clears(&law);
        let mut law = law.with_uncertainty(&sc.path, &settings, &start, guard.prior_uncertainty);
        if !cleared {
            // No law that cancels ends in time, or the one that does swings more than plain
            // DRC on the way, less the guard's margin. The law that leaves least by 2× the
            // plan (or DRC's end) runs where the believed model, over the guard's whole band
            // of frequencies, gives it no more swing on the way and no more residual than
            // both the plan alone and plain DRC. Otherwise the guard hands the run over at
            // the start: past the cap, to whichever of those two the model prefers; above
            // DRC's swing less the margin, to DRC.
            let end = (crate::plus::PARTIAL_END * sc.path.end()).max(with_drc.completion).min(guard.completion_cap);
            let (drc, window, band) = (cfg.drc, sc.residual_window, guard.prior_uncertainty);
            let yardstick = crate::timelaw::BandOutcomes::new(&sc.path, &settings, &drc, sc.dt, window, band);
            let beats = |l: &crate::timelaw::TimeLaw| l.beats_off_and_drc(&sc.path, &yardstick);
            let least = crate::plus::PARTIAL_HINGE_WEIGHTS
                .iter()
                .filter_map(|&w| crate::timelaw::TimeLaw::plan_by(&sc.path, &settings, sc.dt, tail, end, w, &beats))
                .filter(beats)
                .min_by(|a, b| a.predicted_residual().total_cmp(&b.predicted_residual()));
            match least {
                Some(p) => {
                    let (residual, off, drc) = (p.predicted_residual(), off.residual, with_drc.residual);
                    partial = Some(crate::plus::PlusEvent::Partial { end: p.duration(), residual, off, drc });
                    law = p.with_uncertainty(&sc.path, &settings, &start, guard.prior_uncertainty);
                    // Checked against both at five frequencies over the whole band, it needs
                    // no margin at the believed one.
                    guard.peak_margin = 0.0;
                }
                None => guard.off_beats_drc = off.residual < with_drc.residual,
            }
        }
        cfg.law = Some(law);
        cfg.guard = Some(guard);
        // Replan once DRC has held the law back an eighth of a period: the predicted swing
        // is then 45° out of phase with the motion.
        let period = 2.0 * std::f64::consts::PI / wn;
        cfg.replan = Some(crate::plus::Replan { settings, after_delay: period / 8.0, tail });
        // Deviations from the predicted swing within the sensor's own error are not acted on:
        // up to 2 σ while the law runs free, σ while DRC holds it back for a real one.
        cfg.deadband = crate::plus::DEVIATION_DEADBAND_STDS * meas_std;
        cfg.holding_deadband = meas_std;
    }
    let est = crate::estimator::SwingEstimator::new(
        crate::estimator::EstimatorParams {
            cable_length: sc.model_cable_length(),
            g: sc.plant.g,
            omega: sc.plant.omega,
            meas_std,
            accel_std: crate::estimator::DRC_PLUS_ACCEL_STD,
            history_s: 0.5,
        },
        t_start,
        sc.path.start(),
    );
    // Identification searches h × 0.6 … 1.8 around the belief (ω × 0.75 … 1.3), adopts an
    // estimate known to 2 % that fits to the sensor's noise and differs by more than 1 % and
    // 3σ (with the quantisation's bias floor, `plus::QUANTISATION_BIAS`), and keeps explicit
    // or LQR gains.
    let identify = (planned && sc.controller.plus_identify && partial.is_none()).then(|| {
        let id = crate::plus::Identify {
            band: (wn * 0.75, wn * 1.3),
            period: 0.2,
            window: 3.0,
            max_std: 0.02,
            max_residual: 3.0 * meas_std,
            threshold: 0.01,
            sensor_std: meas_std,
            min_excitation: crate::plus::MIN_EXCITATION,
            xi: (sc.controller.gains.is_none() && sc.controller.lqr.is_none()).then_some(sc.controller.xi),
            robustness: sc.controller.plus_robustness,
            band_stds: sc.controller.plus_identified_robustness,
        };
        let window = id.window;
        (id, crate::identify::FrequencyIdentifier::new(sc.plant.g, window).with_sensor_std(meas_std))
    });
    let mut plus = crate::plus::DrcPlusLoop::new(crate::plus::DrcPlus::new(cfg, sc.start_time), est, identify);
    plus.events.extend(partial);
    Ok(plus)
}

/// What reaches the runtime in a simulated run, for testing the runtime's rules in
/// simulated time: lost swing samples, a silent robot, missed ticks, replans solved late.
/// The defaults are an ideal loop (what [`simulate`] runs).
pub trait Disturbance {
    /// Whether the swing sample captured at `t_capture` reaches the controller.
    fn swing_arrives(&mut self, _t_capture: f64) -> bool {
        true
    }
    /// Whether the robot's state at `t` reaches the controller.
    fn robot_reports(&mut self, _t: f64) -> bool {
        true
    }
    /// Ticks missed before the tick due at `t` (the robot holds the last reference meanwhile).
    fn missed_ticks(&mut self, _t: f64) -> u32 {
        0
    }
    /// drc-plus replans are solved elsewhere and come back this late (s); `None`: in place.
    fn replan_delay(&self) -> Option<f64> {
        None
    }
    /// Called every 1000 steps with the simulated time and the time cap (s), for progress.
    fn progress(&mut self, _t: f64, _t_max: f64) {}
}

/// The ideal loop.
pub struct NoDisturbance;
impl Disturbance for NoDisturbance {}

/// One simulated run and how the runtime ended it.
pub struct DisturbedRun {
    /// The run (samples and metrics).
    pub run: Run,
    /// Why it ended.
    pub end: Option<crate::runtime::EndReason>,
    /// The runtime's flags per sample (same length as `run.samples`).
    pub flags: Vec<u32>,
    /// The runtime's counters.
    pub counts: crate::runtime::RuntimeCounts,
}

/// Run a scenario with a controller, in simulated time, through the same [`Runtime`] as
/// the live loop: the plant reports its state every step and the sensor model its samples.
pub fn simulate(sc: &Scenario, controller: Controller) -> Result<Run> {
    Ok(simulate_with(sc, controller, RuntimeSettings::for_scenario(sc), &mut NoDisturbance)?.run)
}

/// [`simulate`], with drc-plus's replans solved elsewhere and put in force `replan_delay` s
/// after they were asked for, as a live loop's planner thread returns them (`None`: solved
/// in place, as [`simulate`] does), calling `progress(t, t_max)` (simulated s) every 1000
/// steps.
pub fn simulate_with_progress(
    sc: &Scenario,
    controller: Controller,
    replan_delay: Option<f64>,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<Run> {
    struct Progress<'a>(Option<f64>, &'a mut dyn FnMut(f64, f64));
    impl Disturbance for Progress<'_> {
        fn replan_delay(&self) -> Option<f64> {
            self.0
        }
        fn progress(&mut self, t: f64, t_max: f64) {
            (self.1)(t, t_max)
        }
    }
    Ok(simulate_with(sc, controller, RuntimeSettings::for_scenario(sc), &mut Progress(replan_delay, progress))?.run)
}

/// A simulated replan delay (s) must be above 0 and below [`crate::plus::REPLAN_TIMEOUT_S`]:
/// past it every replan would be given up, silently.
pub fn check_replan_delay(d: f64) -> Result<()> {
    if d > 0.0 && d < crate::plus::REPLAN_TIMEOUT_S {
        Ok(())
    } else {
        Err(crate::ControlError::InvalidReplanDelay(d))
    }
}

/// [`simulate`] with the runtime's settings and a [`Disturbance`].
pub fn simulate_with(
    sc: &Scenario,
    controller: Controller,
    mut settings: RuntimeSettings,
    disturbance: &mut dyn Disturbance,
) -> Result<DisturbedRun> {
    let replan_delay = disturbance.replan_delay();
    if let Some(d) = replan_delay {
        check_replan_delay(d)?;
    }
    settings.defer_replans = replan_delay.is_some();
    let mut rt = Runtime::new(sc, controller, settings)?;
    let dt = sc.dt;
    let mut plant = Plant::new(sc.plant, sc.path.start(), sc.initial_theta, sc.initial_theta_dot);
    plant.barrier = sc.barrier;
    plant.hoist = sc.hoist.clone();
    let mut sensor = SwingSensor::new(sc.sensor);
    let n_max = (rt_max_time(&settings) / dt).ceil() as usize + 1;
    let mut samples = Vec::with_capacity(n_max);
    let mut flags = Vec::with_capacity(n_max);
    let mut pending: std::collections::VecDeque<(f64, u64, crate::plus::SolvedPlan)> = Default::default();
    let mut q_ref = sc.path.start();
    let mut k = 0u64;
    let mut record = |t: f64, plant: &Plant, meas, tau, l, q_ref, f| {
        samples.push(Sample {
            t,
            theta: plant.theta(),
            theta_meas: meas,
            tau,
            l,
            q_ref,
            q: plant.state.q,
            load: plant.load_position(),
            contact: plant.in_contact(),
        });
        flags.push(f);
    };
    let end = loop {
        let t = k as f64 * dt;
        if k.is_multiple_of(1000) {
            disturbance.progress(t, settings.max_time_s);
        }
        let missed = if k == 0 { 0 } else { disturbance.missed_ticks(t) };
        // Missed ticks: the robot holds the last reference; the world goes on.
        let mut t = t;
        for _ in 0..missed {
            let last = rt.last().copied();
            record(t, &plant, None, last.map_or(0.0, |l| l.tau), last.map_or(0.0, |l| l.l), q_ref, 0);
            sensor.update(t, plant.theta());
            plant.step(dt, q_ref);
            k += 1;
            t = k as f64 * dt;
        }
        if disturbance.robot_reports(t) {
            rt.robot_state(t, plant.state.q, Some(plant.params.cable_length));
        }
        let sample = sensor.update(t, plant.theta());
        if let Some(s) = sample.filter(|s| disturbance.swing_arrives(s.t)) {
            rt.swing(s.t, s.theta);
        }
        if let Some(delay) = replan_delay {
            while pending.front().is_some_and(|p| p.0 <= t + 1e-12) {
                if let Some((_, id, plan)) = pending.pop_front() {
                    rt.offer_plan(t, id, plan);
                }
            }
            if let Some((id, req)) = rt.take_plan_request() {
                pending.push_back((t + delay, id, req.solve()));
            }
        }
        let tick = rt.tick(t, missed);
        q_ref = tick.q_ref;
        record(t, &plant, sample.map(|s| s.theta), tick.tau, tick.l, tick.q_ref, tick.flags);
        if let Some(end) = tick.end {
            break Some(end);
        }
        // The output computed now is applied during [t, t + dt).
        plant.step(dt, tick.q_ref);
        if !plant.is_finite() {
            return Err(ControlError::Diverged { t });
        }
        k += 1;
    };
    let metrics = compute_metrics(sc, &samples, rt.completed_at(), rt.extra_delay());
    let run = Run {
        scenario: sc.name.clone(),
        controller,
        samples,
        metrics,
        gains: rt.gains(),
        plus_events: rt.plus_events().to_vec(),
    };
    Ok(DisturbedRun { run, end, flags, counts: rt.counts() })
}

fn rt_max_time(s: &RuntimeSettings) -> f64 {
    s.max_time_s.min(3600.0)
}

/// The metrics of samples recorded elsewhere (e.g. a closed loop through the real-time
/// bridge): completion is the first sample with `l − extra_delay ≥ L`.
pub fn metrics_of(sc: &Scenario, samples: &[Sample], extra_delay: f64) -> Metrics {
    let l_end = sc.path.end();
    let completed_at = samples.iter().find(|s| s.l - extra_delay >= l_end).map(|s| s.t);
    compute_metrics(sc, samples, completed_at, extra_delay)
}

fn compute_metrics(sc: &Scenario, samples: &[Sample], completed_at: Option<f64>, extra_delay: f64) -> Metrics {
    let l_end = sc.path.end();
    let swing = |s: &Sample| s.theta.norm();
    let max_swing_rad = samples.iter().map(swing).fold(0.0, f64::max);
    let moving: Vec<f64> = samples.iter().filter(|s| s.l > 0.0 && s.l - extra_delay < l_end).map(swing).collect();
    let rms_swing_moving_rad =
        if moving.is_empty() { 0.0 } else { (moving.iter().map(|v| v * v).sum::<f64>() / moving.len() as f64).sqrt() };
    let residual_peak_rad = completed_at.map(|tc| {
        samples.iter().filter(|s| s.t >= tc && s.t <= tc + sc.residual_window).map(swing).fold(0.0, f64::max)
    });
    let path_dev_m = samples.iter().map(|s| sc.path.distance_to(s.q)).fold(0.0, f64::max);
    let tau_final_s = match samples.last() {
        Some(s) if s.tau != 0.0 => s.tau,
        _ => extra_delay,
    };
    Metrics {
        max_swing_rad,
        rms_swing_moving_rad,
        residual_peak_rad,
        completion_s: completed_at.map(|tc| tc - sc.start_time),
        path_dev_m,
        tau_final_s,
    }
}
