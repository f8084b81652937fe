//! The robustness study behind `craneswing simulate --sweep`. Each parameter is varied on
//! its own around the default simulation, for every controller, on `test1` and `test2`.
//! The parameters are: the controller's cable-length error, the sensor latency, the
//! measurement noise and the load/platform mass ratio.

use crate::error::Result;
use crate::scenario::Scenario;
use crate::sim::{simulate, Controller, Metrics};

/// A varied parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parameter {
    /// The controller's cable length as a fraction of the true one, minus 1.
    CableLengthError,
    /// Sensor latency in frames (60 Hz).
    LatencyFrames,
    /// Measurement noise σ (rad).
    NoiseRad,
    /// Load/platform mass ratio m/M.
    MassRatio,
}

impl Parameter {
    /// All parameters with the values swept.
    pub fn grid() -> Vec<(Parameter, Vec<f64>)> {
        vec![
            (Parameter::CableLengthError, vec![-0.2, -0.1, 0.0, 0.1, 0.2]),
            (Parameter::LatencyFrames, vec![1.0, 2.0, 3.0]),
            (Parameter::NoiseRad, vec![0.0, 1e-3, 3e-3]),
            (Parameter::MassRatio, vec![0.0, 0.1, 0.3]),
        ]
    }

    /// Column name.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::CableLengthError => "cable_length_error",
            Parameter::LatencyFrames => "latency_frames",
            Parameter::NoiseRad => "noise_rad",
            Parameter::MassRatio => "mass_ratio",
        }
    }

    fn apply(self, sc: &mut Scenario, v: f64) {
        match self {
            Parameter::CableLengthError => sc.controller.cable_length = Some(sc.plant.cable_length * (1.0 + v)),
            Parameter::LatencyFrames => sc.sensor.latency_samples = v.round() as usize,
            Parameter::NoiseRad => sc.sensor.noise_std = v,
            Parameter::MassRatio => sc.plant.mass_ratio = v,
        }
    }
}

/// One run of the study.
#[derive(Debug, Clone)]
pub struct SweepRow {
    /// Scenario name.
    pub scenario: String,
    /// The varied parameter.
    pub parameter: Parameter,
    /// Its value.
    pub value: f64,
    /// Controller.
    pub controller: Controller,
    /// Metrics.
    pub metrics: Metrics,
}

/// One run of the study, still to be done: independent of every other, so that a caller
/// may run them on as many threads as it has.
#[derive(Debug, Clone)]
pub struct SweepJob {
    /// The base scenario's name.
    pub scenario: String,
    /// The varied parameter.
    pub parameter: Parameter,
    /// Its value.
    pub value: f64,
    /// Controller.
    pub controller: Controller,
    /// The base scenario with the parameter applied.
    pub varied: Scenario,
}

impl SweepJob {
    /// Simulate it.
    pub fn run(&self) -> Result<SweepRow> {
        Ok(SweepRow {
            scenario: self.scenario.clone(),
            parameter: self.parameter,
            value: self.value,
            controller: self.controller,
            metrics: simulate(&self.varied, self.controller)?.metrics,
        })
    }
}

/// The study's runs over `scenarios`, in the order of its rows.
pub fn sweep_jobs(scenarios: &[Scenario]) -> Vec<SweepJob> {
    let mut jobs = Vec::new();
    for base in scenarios {
        for (p, values) in Parameter::grid() {
            for v in values {
                let mut varied = base.clone();
                p.apply(&mut varied, v);
                jobs.extend(Controller::ALL.into_iter().map(|c| SweepJob {
                    scenario: base.name.clone(),
                    parameter: p,
                    value: v,
                    controller: c,
                    varied: varied.clone(),
                }));
            }
        }
    }
    jobs
}

/// Run the study over `scenarios` on this thread; `progress(done, total)` after each run.
pub fn sweep(scenarios: &[Scenario], progress: &mut dyn FnMut(usize, usize)) -> Result<Vec<SweepRow>> {
    let jobs = sweep_jobs(scenarios);
    let mut rows = Vec::with_capacity(jobs.len());
    for job in &jobs {
        rows.push(job.run()?);
        progress(rows.len(), jobs.len());
    }
    Ok(rows)
}

/// Cases of the random-path study `simulate --sweep` runs by default (seeds 0, 1, …).
pub const RANDOM_CASES: u64 = 40;
/// The path deviation drc-plus may add to `off`'s (m).
pub const PATH_DEV_MARGIN_M: f64 = 1e-4;
/// The longest completion allowed, as a multiple of the plan's duration.
pub const COMPLETION_LIMIT: f64 = 2.0;
/// The residual goal (rad) where the length error is within [`crate::random::MAX_LENGTH_ERROR`].
pub const RESIDUAL_GOAL_RAD: f64 = 0.3 * std::f64::consts::PI / 180.0;

/// One case of the random-path study: what was drawn, and `off`, `drc` and `drc-plus` on it.
#[derive(Debug, Clone)]
pub struct RandomRuns {
    /// The case.
    pub case: crate::random::RandomCase,
    /// The plan alone.
    pub off: Metrics,
    /// Plain DRC.
    pub drc: Metrics,
    /// drc-plus.
    pub plus: Metrics,
    /// What drc-plus decided on its own.
    pub events: Vec<crate::plus::PlusEvent>,
    /// drc-plus's replans were put in force this long after they were asked for (s);
    /// `None`: solved in place.
    pub replan_delay: Option<f64>,
    /// XORed into the case's sensor noise seed ([`Scenario::with_noise_seed`]; 0: the case
    /// as generated).
    pub noise_seed: u64,
}

/// A row of the random-path study: the runs, and the least residual any law could leave
/// ([`crate::bound`]), so that a miss no controller could avoid is told from a fault. The
/// bound is apart from [`RandomRuns`] since only the study reports it, and it is not cheap:
/// 12 s of CPU on seeds 0–11, against 0.3 s for their `off` and `drc` runs (2026-12-25).
#[derive(Debug, Clone)]
pub struct RandomRow {
    /// The case and its runs.
    pub runs: RandomRuns,
    /// The least residual (rad) any law on the path can leave if it ends by
    /// [`COMPLETION_LIMIT`] × the plan ([`crate::bound::least_residual_of`]), whatever the
    /// controller; `None` only if no law reaches the end by then.
    pub least_residual_by_limit: Option<f64>,
    /// The same for the laws that never go back along the path, as drc-plus plans them
    /// ([`crate::bound::least_residual_forward_of`]): at least [`Self::least_residual_by_limit`].
    pub least_residual_forward_by_limit: Option<f64>,
}

/// Which of the study's properties a case keeps (true: kept).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Verdict {
    /// drc-plus's max swing ≤ off's and drc's.
    pub max_swing: bool,
    /// drc-plus's residual ≤ off's and drc's (a run that never completes keeps nothing).
    pub residual: bool,
    /// drc-plus's path deviation ≤ off's + [`PATH_DEV_MARGIN_M`].
    pub path_dev: bool,
    /// drc-plus completes within [`COMPLETION_LIMIT`] × the plan.
    pub completion: bool,
    /// drc-plus's residual ≤ [`RESIDUAL_GOAL_RAD`].
    pub residual_goal: bool,
}

impl Verdict {
    /// Every property kept.
    pub fn all(&self) -> bool {
        self.max_swing && self.residual && self.path_dev && self.completion && self.residual_goal
    }

    /// The names of the properties not kept (empty: all kept).
    pub fn failed(&self) -> Vec<&'static str> {
        [
            (self.max_swing, "max swing"),
            (self.residual, "residual"),
            (self.path_dev, "path deviation"),
            (self.completion, "completion"),
            (self.residual_goal, "residual ≤ 0.3°"),
        ]
        .into_iter()
        .filter(|(kept, _)| !kept)
        .map(|(_, name)| name)
        .collect()
    }
}

impl RandomRuns {
    /// The properties this case keeps.
    pub fn verdict(&self) -> Verdict {
        let res = |m: &Metrics| m.residual_peak_rad.unwrap_or(f64::INFINITY);
        let plan = self.case.scenario.plan_end();
        Verdict {
            max_swing: self.plus.max_swing_rad <= self.off.max_swing_rad.min(self.drc.max_swing_rad),
            residual: res(&self.plus) <= res(&self.off).min(res(&self.drc)),
            path_dev: self.plus.path_dev_m <= self.off.path_dev_m + PATH_DEV_MARGIN_M,
            completion: self.plus.completion_s.is_some_and(|c| c <= COMPLETION_LIMIT * plan),
            residual_goal: res(&self.plus) <= RESIDUAL_GOAL_RAD,
        }
    }

    /// Whether drc-plus's guard handed over to plain DRC's law in this run.
    pub fn fell_back(&self) -> bool {
        self.events.iter().any(|e| matches!(e, crate::plus::PlusEvent::FellBack { .. }))
    }
}

impl RandomRow {
    /// Whether some law on the path could keep both the completion limit and the residual
    /// goal: false where [`RandomRow::least_residual_by_limit`] is above the goal, so that no
    /// controller can (the two properties conflict on this case).
    pub fn goal_reachable_in_time(&self) -> bool {
        self.least_residual_by_limit.is_some_and(|b| b <= RESIDUAL_GOAL_RAD)
    }

    /// Whether some law that never goes back along the path could keep both the completion
    /// limit and the residual goal ([`RandomRow::least_residual_forward_by_limit`]).
    pub fn goal_reachable_forward_in_time(&self) -> bool {
        self.least_residual_forward_by_limit.is_some_and(|b| b <= RESIDUAL_GOAL_RAD)
    }
}

/// Run `off`, `drc` and `drc-plus` on the random case of each seed, drc-plus's replans
/// returned `replan_delay` s late (`None`: in place), the sensor noise drawn with
/// `noise_seed` ([`Scenario::with_noise_seed`]); `progress(done, total)` after each case.
pub fn random_study(
    seeds: std::ops::Range<u64>,
    replan_delay: Option<f64>,
    noise_seed: u64,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<RandomRow>> {
    let total = seeds.clone().count();
    let mut rows = Vec::with_capacity(total);
    for seed in seeds {
        rows.push(random_row(seed, replan_delay, noise_seed)?);
        progress(rows.len(), total);
    }
    Ok(rows)
}

/// `off`, `drc` and `drc-plus` on the random case of `seed`, drc-plus's replans returned
/// `replan_delay` s late (`None`: solved in place), the sensor noise drawn with `noise_seed`
/// (0: as the case was generated), and the case's bound ([`RandomRow`]).
pub fn random_row(seed: u64, replan_delay: Option<f64>, noise_seed: u64) -> Result<RandomRow> {
    let runs = random_runs(seed, replan_delay, noise_seed)?;
    let sc = &runs.case.scenario;
    let limit = COMPLETION_LIMIT * sc.plan_end();
    let least_residual_by_limit = crate::bound::least_residual_of(sc, limit);
    let least_residual_forward_by_limit = crate::bound::least_residual_forward_of(sc, limit);
    Ok(RandomRow { runs, least_residual_by_limit, least_residual_forward_by_limit })
}

/// [`random_row`]'s runs alone, without the bound.
pub fn random_runs(seed: u64, replan_delay: Option<f64>, noise_seed: u64) -> Result<RandomRuns> {
    let mut case = crate::random::random_case(seed);
    case.scenario = case.scenario.with_noise_seed(noise_seed);
    let sc = &case.scenario;
    let off = simulate(sc, Controller::Off)?.metrics;
    let drc = simulate(sc, Controller::Drc)?.metrics;
    let run = crate::sim::simulate_with_progress(sc, Controller::DrcPlus, replan_delay, &mut |_, _| {})?;
    Ok(RandomRuns { off, drc, plus: run.metrics, events: run.plus_events, case, replan_delay, noise_seed })
}
