//! `drc-plus`: Delayed Reference Control taken past the paper's stated limits.
//!
//! 1. **A time law along the path**, one of two:
//!    - *planned* ([`crate::timelaw`], the default): dwells placed so that the believed
//!      pendulum is left with no swing when the path ends. The law runs on a clock ν that
//!      DRC delays: `ν̇ = 1 − τ̇`, `l = l(ν)`, with eq. (13) applied to the planned velocity
//!      `β(l) dl/dν` and to the *deviation* from the swing the law predicts. DRC then leaves
//!      the planned cancellation alone and acts on what the plan did not foresee. Once DRC
//!      has held the law back for long, the prediction is stale and the law is replanned
//!      from the estimated state ([`Replan`]); a new swing frequency from the identifier
//!      ([`Identify`], [`crate::identify`]) is followed the same way.
//!    - *shaped*: `l̇ = σ(l) − τ̇`, the nominal speed σ(l) ∈ [0, 1] rising and falling in the
//!      steps of an impulse shaper (ZV: half speed for T/2), 0 at `L`. It cancels the start
//!      and stop transients and keeps every reference a point of the path; vertices and
//!      short segments can be shaped too. Hoisting uses it.
//!
//!    τ is reported as `t − t₀ − l`, the delay against the unshaped plan.
//! 2. **Damping after the path ends.** Once `l` reaches `L`, the reference may move back and
//!    forth *inside the last stretch of the path*: `l = L − e`, `0 ≤ e ≤ max_backoff`. The
//!    back-off follows eq. (13) with the last segment's β, `ė = τ̇_law − e / t_restore`. The
//!    restoring term brings `l` back to `L` once the swing is damped.
//! 3. **Latency compensation** ([`crate::estimator`]): the caller feeds a Kalman estimate
//!    of the *current* swing instead of a camera sample 17–50 ms old.

use crate::drc::{DrcConfig, DrcOutput};
use crate::path::PlannedPath;
use crate::shaper::Shaper;
use crate::timelaw::{LawSettings, PeakTarget, PlanStart, TimeLaw};
use nalgebra::{Matrix2, Vector2};
use std::collections::VecDeque;

/// Settings of the extensions.
#[derive(Debug, Clone, PartialEq)]
pub struct PlusConfig {
    /// The DRC law (gains, λ, limits).
    pub drc: DrcConfig,
    /// The shaper whose steps form the start of σ(l), designed for the believed h there.
    pub shaper: Shaper,
    /// The shaper for the stop, designed for the believed h at the end (hoisting).
    pub shaper_end: Shaper,
    /// Time constant (s) of the return to `L` after the plan ends.
    pub t_restore: f64,
    /// How far back (s of path parameter) end damping may take `l` from `L`.
    pub max_backoff: f64,
    /// Path parameters of polyline vertices to pass with the shaper's stop-and-go steps
    /// (empty: corners at full speed). At a vertex the velocity changes direction; slowing
    /// down in the shaper's steps before it and speeding up after it cancels the swing the
    /// corner would excite, across the path as well as along it.
    pub vertices: Vec<f64>,
    /// Segments too short for the steps, `(l_start, l_end, speed)`: run at the constant
    /// speed that makes them last exactly one swing period. A velocity pulse one period
    /// long has no component at the swing frequency, so such a segment excites nothing,
    /// along or across the path.
    pub slow_segments: Vec<(f64, f64, f64)>,
    /// The initial planned time law ([`TimeLaw`]), replacing σ(l): `l = l(ν)` on a clock ν that DRC
    /// delays, with DRC acting on the deviation from the swing the law predicts.
    pub law: Option<TimeLaw>,
    /// How the law is replanned from the estimated state while the plan runs.
    pub replan: Option<Replan>,
    /// Deviations from the planned swing smaller than this (rad) are taken as estimation
    /// noise while the law runs free ([`DEVIATION_DEADBAND_STDS`]).
    pub deadband: f64,
    /// The same while DRC holds the law back: the deviation it answers is then real (an
    /// obstacle, a model error), and all of it above the sensor's σ is acted on.
    pub holding_deadband: f64,
    /// The safety net around the planned law; `None`: none.
    pub guard: Option<Guard>,
}

/// The safety net around a planned law. `drc-plus` drops the law for good and runs plain
/// DRC's law, eq. (13) on the camera sample as [`crate::drc::Drc`] runs it, when
/// - a (re)plan would end later than `completion_cap` after the motion start,
/// - the law planned before the motion predicts a swing not smaller than plain DRC's in the
///   same model (`drc_peak`) by the margin `peak_margin`, or
/// - the estimated swing strays from the law's prediction by more than
///   `factor` × the band the frequency's uncertainty allows, plus `floor`
///   ([`TimeLaw::with_uncertainty`]).
///
/// Decided before the motion starts, the run *is* plain DRC's, step for step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guard {
    /// Relative uncertainty of the swing frequency before anything is identified.
    pub prior_uncertainty: f64,
    /// Allowed multiple of the uncertainty band.
    pub factor: f64,
    /// Allowed deviation on top of the band (rad): the estimator's error.
    pub floor: f64,
    /// Allowed deviation on top of the band, as a fraction of the largest swing the law
    /// predicts: the error of the estimated state a (re)plan starts from.
    pub relative: f64,
    /// Latest end of a law (s after the motion start).
    pub completion_cap: f64,
    /// Where no law ends by the cap, and no law that cancels in part beats both the plan
    /// alone and plain DRC over the whole band ([`crate::timelaw::TimeLaw::plan_by`],
    /// [`crate::timelaw::TimeLaw::beats_off_and_drc`]): the believed model predicts the
    /// plan alone a smaller residual than plain DRC ([`crate::timelaw::predict_outcome`]),
    /// so the plan runs alone instead of DRC.
    pub off_beats_drc: bool,
    /// The largest swing plain DRC reaches in the believed model (rad)
    /// ([`crate::timelaw::predict_outcome`]): a law that predicts more than
    /// `(1 − peak_margin)` times this is not started, and the run is plain DRC's.
    pub drc_peak: f64,
    /// The fraction of `drc_peak` a law must keep below ([`GUARD_PEAK_MARGIN`]).
    pub peak_margin: f64,
}

/// While the law runs free, DRC acts on the deviation from its predicted swing beyond this
/// many sensor σ. The quantiser's error is not white: where the swing moves slowly (near its
/// extremes) it stays near one value, up to q/2 per axis (1.7 σ), for many samples, so the
/// estimate carries it too. With 1 σ DRC held the law back on it, and a law held back
/// cancels out of phase: seed 221 of the random family (length 0.4 % off) left 0.45°; at
/// 2 σ, 0.05°. Over seeds 0–399 on three noise draws, all five properties went from
/// 357 / 342 / 355 to 364 / 353 / 364; 3 σ was worse (351 on the first draw).
pub const DEVIATION_DEADBAND_STDS: f64 = 2.0;
/// A law is started only if it predicts less swing on the way than plain DRC by this
/// fraction of DRC's, in the believed model: the comparison is made at the believed
/// frequency, and plain DRC's largest swing there is within 3.5 % RMS of the real run's
/// (item 5 of the README's guarantee). A law that hugs DRC's peak closer than that is not
/// known to swing less. Random-388 (the length 4 % long) planned a first law at 0.13 %
/// below DRC's peak in the model; on the real cable it swung 3.434° against DRC's 3.315°.
pub const GUARD_PEAK_MARGIN: f64 = 0.035;
/// Relative uncertainty of the swing frequency before anything is identified: ω ± 12 %,
/// the cable length from 21 % short to 29 % long.
pub const GUARD_PRIOR_UNCERTAINTY: f64 = 0.12;
/// Before identification the law is held below the largest swing of the plan alone and of
/// plain DRC at five swing frequencies within ω(1 ± this), not only at ω: the random
/// family's cables are up to 15 % off, ω up to 7.8 % (random-359, the length 12 % long:
/// the law for the believed cable swung 0.88° in the model and 1.09° on the real cable,
/// where plain DRC swung 0.96°). The default of `[controller] plus_peak_band`.
pub const PEAK_BAND: f64 = 0.08;
/// How many times the first law is planned again, for a peak target lowered by the ratio it
/// swings above the plan alone or plain DRC somewhere in [`PEAK_BAND`] (each costs the
/// first plan again; one was enough on random-154, 227, 231 and 359).
pub const PEAK_BAND_RETRIES: usize = 1;
/// A law planned for a lowered peak target is taken where it leaves no more than this
/// (rad) above the first law's residual in the believed model (0.01°: random-231's leaves
/// 0.0664° against 0.0657°).
pub const PEAK_BAND_SLACK: f64 = 0.01 * std::f64::consts::PI / 180.0;
/// The guard allows this multiple of the uncertainty band.
pub const GUARD_BAND_FACTOR: f64 = 1.5;
/// The guard allows this many sensor σ on top of the band (the estimator's error).
pub const GUARD_FLOOR_STDS: f64 = 6.0;
/// The guard allows this fraction of the law's largest predicted swing on top of the band.
pub const GUARD_RELATIVE: f64 = 0.5;
/// No law may end later than this multiple of the plan's duration. A short move needs more
/// than 2× to cancel its swing (a pulse shorter than half a period cannot cancel itself):
/// the closed-loop test's 1.2 s path takes 2.2× and leaves 0.16° where DRC leaves 2.2°.
/// Past 2.5× the plan alone or plain DRC runs instead.
pub const GUARD_COMPLETION_CAP: f64 = 2.5;
/// Least excitation ([`excitation`]) of an estimate that identification adopts.
pub const MIN_EXCITATION: f64 = 5.0;
/// Relative bias of ω the sensor's quantisation may leave in an estimate at
/// [`MIN_EXCITATION`]; it shrinks as 1/excitation above. (On the long, slow move with
/// the length exact, the first windows that qualify, at excitation 5–6, were 0.6–1.8 % off.)
pub const QUANTISATION_BIAS: f64 = 0.01;
/// After an identification, the peak target is plain DRC's swing at its least over
/// ω(1 ± this) around the new frequency, about three standard deviations of the estimates
/// adopted (σ 0.3–1 %). DRC's swing in the model is sensitive to the phase at which it meets
/// each corner and the end, and the real run is not in that phase: on seed 1 of the random
/// family, with the length identified exactly, plain DRC swings 3.57° in the model and 2.43°
/// for real, and a law aiming below 3.57° swung 2.52° (1.91° with this band). A band of 3 %
/// made test1 with the length 20 % long and its replans solved 25 ms late end at 1.5002×
/// the plan (`control/tests/runtime.rs`); 12 % (the prior band) made test1 with the length
/// 10 % short end at 1.60×.
pub const IDENTIFIED_BAND: f64 = 0.02;
/// Until an identification is adopted, the law cancels at ω(1 ± this) instead of at ω
/// alone ([`crate::timelaw::LawSettings::robustness`]), where that law still ends by the
/// completion target: the belief may be 15 % off, and a law that cancels at ω alone leaves
/// a swing that grows with the periods it runs out of phase (random-132, the length 13.8 %
/// long and never identified on a 61 s move: 0.48° left, 0.19° with the band). After an
/// adoption the band is the configured one (`plus_robustness`, 0 by default). The default
/// of `[controller] plus_prior_robustness`.
pub const PRIOR_ROBUSTNESS: f64 = 0.03;
/// The band law is taken where it leaves less than the law for ω alone at the worst
/// frequency within ω(1 ± this), the length ±12 % (compared over its own band only, the law
/// for ω alone won on random-132, whose frequency is 6.7 % off).
pub const PRIOR_BAND_CHECKED: f64 = 2.0 * PRIOR_ROBUSTNESS;
/// ... and where, at the believed ω itself, it leaves no more than this in the model (rad):
/// half the 0.3° goal, so that a belief that was right still meets the goal with room (the
/// band law of random-7 leaves 0.53° at ω, the law for ω alone 0.08°).
pub const PRIOR_BAND_RESIDUAL: f64 = 0.15 * std::f64::consts::PI / 180.0;
/// After an identification, the law may cancel over ω(1 ± this many standard deviations of
/// the estimate, bias floor included) instead of at the estimate alone, on the prior band's
/// three conditions ([`PRIOR_ROBUSTNESS`]). An estimate a fraction of a percent off runs the
/// law out of phase for the rest of the move: random-145 adopted ω 0.27 % high (σ 0.6 %)
/// and left 0.367°, 0.102° over the band. Taken unconditionally on the six cases missed
/// after an identification, 1 σ and 2 σ each won three; 2 σ costs more time. The default of
/// `[controller] plus_identified_robustness`.
pub const IDENTIFIED_ROBUSTNESS_STDS: f64 = 1.0;
/// Where no law that cancels ends by the cap, the one that leaves least ends by this many
/// times the plan, or when plain DRC would end if later ([`crate::timelaw::TimeLaw::plan_by`]).
pub const PARTIAL_END: f64 = 2.0;
/// The hinge weights (s/deg² per swing period, 0: the mean square instead) such a law is
/// planned with; of those that beat the plan alone and plain DRC, the least residual runs.
pub const PARTIAL_HINGE_WEIGHTS: [f64; 4] = [0.0, 1.0, 10.0, 100.0];
/// A replan handed out and not back this long after it was asked for (s) is given up (a
/// stalled solver), and the law in force runs on. A simulated replan delay must be below it.
pub const REPLAN_TIMEOUT_S: f64 = 1.0;
/// A replan due because DRC has held the law back waits while the load is blocked: the
/// law's clock ran at less than this mean rate over the last `after_delay` (an eighth of a
/// period) *and* the swing stood still meanwhile ([`BLOCKED_SWING_STILL`]). The load is
/// then against something (an obstacle), and a replan would plan a free swing from the
/// held state: the new law dwells first, its clock runs on there where DRC cannot act, the
/// prediction swings away from the held load, and the law creeps a dwell step on before DRC
/// holds it again (test1's barrier: `l` 0.05 s on). A law whose mispredicted swing holds
/// its clock still (random-285: DRC chatters the clock between a turn back and the dwell
/// before it, for good) sees the load swing on, and is replanned as before.
pub const BLOCKED_CLOCK_RATE: f64 = 0.25;
/// The swing stood still if it stayed within this fraction of its tilt over the window. A
/// free pendulum cannot: in an eighth of a period it moves at least (1 − cos 45°) θ₀ =
/// 0.29 θ₀ (from rest at θ₀), and a swing within the sensor's noise of zero never passes.
pub const BLOCKED_SWING_STILL: f64 = 0.1;
/// Replan when the estimated swing has drifted from the law's prediction by an oscillation of
/// this amplitude (rad; 0.25°), fitted at the believed frequency over the last
/// [`DRIFT_WINDOW_PERIODS`] ([`DrcPlus::drift`]). A law planned for a frequency a little off
/// (an identification 1.4 % low, or none) cancels out of phase, and the swing it leaves grows
/// with the time it still runs; DRC on the deviation does not take it out (it acts along the
/// path only, and not inside its deadband). The fit is needed: under a 4 mrad quantiser the
/// estimate of one instant, run on through the rest of the law in the model, predicted
/// residuals of 0.1–0.76° along test1, which ends at 0.04°, and replanning whenever that
/// passed 0.1° lost 30 of the 364 random cases that kept every property. The replan starts
/// from the fitted swing too, and its law must not swing more than the law it replaces
/// still predicts ([`DrcPlusLoop`]). Seeds 0–399, all five properties, noise seeds 0 / 1 /
/// 2: 364 / 353 / 364 before, 368 / 359 / 367 so. On noise seed 0: 366 without the swing
/// rule, but with the max swing above `off`'s or `drc`'s on six cases instead of four; 364
/// from the instant's estimate; 357 with quick replans at 0.15°.
pub const DRIFT_REPLAN: f64 = 0.25 * std::f64::consts::PI / 180.0;
/// The drift's fit spans this many periods of the believed swing (and needs them full: a law
/// is first checked this long after it was put in force).
pub const DRIFT_WINDOW_PERIODS: f64 = 1.0;
/// The deviation is sampled for the fit this often (s).
pub const DRIFT_SAMPLE_S: f64 = 0.01;
/// The drift is checked this often, in periods of the believed swing.
pub const DRIFT_CHECK_PERIODS: f64 = 0.25;

impl Guard {
    /// The defaults for a sensor of noise σ `sensor_std` (rad) and a plan of `plan_s` s.
    pub fn new(sensor_std: f64, plan_s: f64) -> Self {
        Self {
            prior_uncertainty: GUARD_PRIOR_UNCERTAINTY,
            factor: GUARD_BAND_FACTOR,
            floor: GUARD_FLOOR_STDS * sensor_std,
            relative: GUARD_RELATIVE,
            completion_cap: GUARD_COMPLETION_CAP * plan_s,
            off_beats_drc: false,
            drc_peak: f64::INFINITY,
            peak_margin: GUARD_PEAK_MARGIN,
        }
    }

    /// The largest swing a law may predict in the believed model (rad) and still be started.
    pub fn peak_allowed(&self) -> f64 {
        self.drc_peak * (1.0 - self.peak_margin)
    }
}

/// What runs instead of a planned law the guard dropped.
#[derive(Debug, Clone)]
enum Fallback {
    /// Plain DRC's law on the camera sample.
    Drc(crate::drc::Drc),
    /// The plan alone, `l = k dt − t₀` after `k` steps (decided before the motion only);
    /// a hold delays it instead of letting it jump ahead.
    Off {
        /// Steps taken.
        steps: u64,
    },
}

/// Why `drc-plus` fell back to plain DRC's law (or, before the motion, to the plan alone).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FallbackReason {
    /// The law would end later than the completion cap. Decided before the motion, the
    /// believed model then chose between the plan alone and plain DRC by their residual.
    Completion {
        /// When it would have ended (s after the motion start).
        end: f64,
        /// The plan alone runs instead of plain DRC.
        off: bool,
    },
    /// The law would swing more on the way than plain DRC less the guard's margin
    /// ([`Guard::peak_allowed`]), in the believed model. Decided before the motion: plain
    /// DRC runs.
    Peak {
        /// The law's largest predicted swing (rad).
        law: f64,
        /// Plain DRC's largest predicted swing (rad).
        drc: f64,
    },
    /// The swing strayed from the law's prediction by more than the model allows.
    Deviation {
        /// |θ̂ − θ_predicted| (rad).
        deviation: f64,
        /// What the model allowed (rad).
        allowed: f64,
    },
}

/// A replan to solve, here or on another thread ([`DrcPlusLoop::take_request`]).
#[derive(Debug, Clone)]
pub struct PlanRequest {
    path: PlannedPath,
    settings: LawSettings,
    tail: f64,
    start: PlanStart,
    old: TimeLaw,
    old_nu: f64,
    quick: bool,
    /// Relative uncertainty of ω the new law's band is recorded for (0: none).
    uncertainty: f64,
    /// After an identification: the peak target in the new model, to compute before the law.
    retarget: Option<Retarget>,
}

/// The peak target to compute for the model an identification adopted: plain DRC with these
/// gains, sampled at `dt`, by `latest` ([`PeakTarget::for_model`] over [`IDENTIFIED_BAND`]).
/// It runs plain DRC three times over the whole path (test1 0.9 ms, test2 3.2 ms, a 102 s
/// path 17.5 ms), so it is computed with the law, on the planner's thread, not in the tick.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Retarget {
    drc: DrcConfig,
    dt: f64,
    latest: f64,
    /// The target carries plain DRC's law (as the one it replaces did).
    with_drc: bool,
    /// The band the law may cancel over instead of at the new ω alone: `band_stds` of the
    /// estimate's relative standard deviation, bias floor included ([`Identify::band_stds`]).
    band: f64,
}

/// A solved replan: the law, and the peak target it was planned for where the request
/// computed a new one (after an identification).
#[derive(Debug, Clone)]
pub struct SolvedPlan {
    /// The law.
    pub law: TimeLaw,
    /// The peak target in the new model, to keep from here on.
    pub peak_target: Option<PeakTarget>,
    /// The residual (rad) the law in force would leave from the same estimated state, in
    /// the same model ([`TimeLaw::residual_from`]).
    pub left: f64,
    /// Where the law after an identification cancels over the estimate's band: that band,
    /// for the replans after it to keep.
    pub robustness: Option<f64>,
}

impl PlanRequest {
    /// Solve it: a few to a few tens of ms (`cargo bench --bench control -- drc_plus`); a
    /// quick one that would swing above the peak target is solved in full as well. After an
    /// identification the peak target in the new model is computed first.
    pub fn solve(&self) -> SolvedPlan {
        let mut settings = self.settings;
        let peak_target = self.retarget.map(|r| {
            let bands = (IDENTIFIED_BAND, IDENTIFIED_BAND);
            let (target, _, _) =
                PeakTarget::for_model(&self.path, &settings, r.drc, (r.dt, self.tail), r.latest, bands);
            PeakTarget { drc: r.with_drc.then_some(r.drc), ..target }
        });
        if peak_target.is_some() {
            settings.peak_target = peak_target;
        }
        let left = self.old.residual_from(&self.path, &settings, &self.start, self.old_nu);
        let band = self.retarget.map(|r| r.band).filter(|&b| b > settings.robustness);
        let (law, robustness) = match band {
            Some(band) => self.solve_identified(&settings, band),
            None => (self.solve_law(&settings), None),
        };
        SolvedPlan { law, peak_target, left, robustness }
    }

    /// The law after an identification: planned for the new ω alone and to cancel over the
    /// estimate's band `band`. The band law is taken on the prior band's three conditions
    /// ([`PRIOR_ROBUSTNESS`]): it ends by the completion target, leaves no more than
    /// [`PRIOR_BAND_RESIDUAL`] at ω itself, and leaves less than the law for ω alone at the
    /// worst frequency within twice its band.
    fn solve_identified(&self, settings: &LawSettings, band: f64) -> (TimeLaw, Option<f64>) {
        let law = self.solve_law(settings);
        let banded = LawSettings { robustness: band, ..*settings };
        let band_law = self.solve_law(&banded);
        let checked = PRIOR_BAND_CHECKED / PRIOR_ROBUSTNESS * band;
        if band_law_runs(&self.path, settings, &self.start, &law, &band_law, checked) {
            (band_law, Some(band))
        } else {
            (law, None)
        }
    }

    fn solve_law(&self, settings: &LawSettings) -> TimeLaw {
        let replan = |quick| self.old.replan(&self.path, settings, self.tail, &self.start, self.old_nu, quick);
        let mut law = replan(self.quick);
        // A quick replan keeps the old law's weights and does not search for the peak
        // target; one that would take a swing below the target above it is solved again in
        // full, and the full law is taken if it swings less and leaves no more residual (or
        // the tolerance). Where the swing is above the target already, no law keeps below it.
        let w = settings.wn();
        let now = (self.start.theta.norm_squared() + (self.start.theta_dot / w).norm_squared()).sqrt();
        if self.quick && settings.peak_target.is_some_and(|p| law.peak_swing() > p.swing && now < p.swing) {
            let full = replan(false);
            let allowed = law.predicted_residual().max(crate::timelaw::RESIDUAL_TOLERANCE);
            if full.peak_swing() < law.peak_swing() && full.predicted_residual() <= allowed {
                law = full;
            }
        }
        if self.uncertainty > 0.0 {
            law.with_uncertainty(&self.path, settings, &self.start, self.uncertainty)
        } else {
            law
        }
    }
}

/// Receding-horizon replanning of the time law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Replan {
    /// What the planner assumes and trades.
    pub settings: LawSettings,
    /// Replan once DRC has held the law back this long (s) since it was planned: its
    /// predicted swing no longer describes the motion.
    pub after_delay: f64,
    /// Nominal swing recorded this long past the law's end (s).
    pub tail: f64,
}

/// Online identification of the swing frequency, and what follows a new estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Identify {
    /// Search band (rad/s), fixed around the configured belief.
    pub band: (f64, f64),
    /// Check this often (s).
    pub period: f64,
    /// The identifier's window (s).
    pub window: f64,
    /// Largest relative standard deviation of an estimate that may be adopted.
    pub max_std: f64,
    /// Largest RMS fit residual (rad) of an estimate that may be adopted: a free pendulum
    /// fits to the sensor's noise; a load held by an obstacle does not.
    pub max_residual: f64,
    /// Adopt an estimate that differs from the current belief by more than this fraction
    /// and by more than three standard deviations (σ with the quantisation's bias floor,
    /// [`QUANTISATION_BIAS`] at `min_excitation`, shrinking as 1/excitation).
    pub threshold: f64,
    /// The sensor's noise σ (rad): quantisation step / √12 ⊕ noise. The standard deviation
    /// of an estimate is computed with at least this residual σ.
    pub sensor_std: f64,
    /// Least excitation ([`excitation`]) of an estimate that may be adopted.
    pub min_excitation: f64,
    /// Recompute the gains from this damping ratio (eq. 17) for the new length; `None`
    /// keeps explicit or LQR gains.
    pub xi: Option<f64>,
    /// The band the laws cancel over after an adoption (the configured one): the prior's
    /// ([`PRIOR_ROBUSTNESS`]) is for a belief not yet identified.
    pub robustness: f64,
    /// The law after an adoption may cancel over ω(1 ± this many standard deviations of the
    /// estimate) instead ([`IDENTIFIED_ROBUSTNESS_STDS`]; 0: never).
    pub band_stds: f64,
}

/// How well a window of data determines ω: the RMS of the swing the fitted model explains
/// (forced response and free swing), in units of the sensor's noise σ. A swing smaller than
/// the quantisation step scores below 2.5 whatever its frequency.
pub fn excitation(est: &crate::identify::FrequencyEstimate, sensor_std: f64) -> f64 {
    est.rms_model / sensor_std.max(1e-12)
}

/// Whether `band_law`, planned from `start` to cancel over a band of frequencies, runs instead
/// of `law`, planned for ω alone in `settings`: it ends by the completion target, leaves no
/// more than [`PRIOR_BAND_RESIDUAL`] at ω itself, and leaves less than `law` at the worst
/// frequency within ω(1 ± `checked`). Before an identification for the prior's band
/// ([`PRIOR_ROBUSTNESS`]), after one for the estimate's ([`IDENTIFIED_ROBUSTNESS_STDS`]).
pub fn band_law_runs(
    path: &PlannedPath,
    settings: &LawSettings,
    start: &PlanStart,
    law: &TimeLaw,
    band_law: &TimeLaw,
    checked: f64,
) -> bool {
    let left = |l: &TimeLaw| l.band_residual_from(path, settings, start, checked);
    start.elapsed + band_law.duration() <= settings.deadline.unwrap_or(f64::INFINITY)
        && band_law.predicted_residual() <= PRIOR_BAND_RESIDUAL
        && left(band_law) < left(law)
}

/// τ̇ of eq. (13) for the planned velocity `beta` and the swing `theta`.
fn drc_law(drc: &DrcConfig, beta: Vector2<f64>, theta: Vector2<f64>) -> f64 {
    -(beta.transpose() * drc.gains * theta)[0] / (beta.norm_squared() + drc.lambda)
}

/// `v` shrunk towards zero by `by` (soft threshold on its length).
fn shrink(v: Vector2<f64>, by: f64) -> Vector2<f64> {
    let n = v.norm();
    if n <= by {
        Vector2::zeros()
    } else {
        v * (1.0 - by / n)
    }
}

/// A speed ramp: stretches of path parameter (s) with their nominal speed.
type Ramp = Vec<(f64, f64)>;

/// Speed of `ramp` laid out from `start` at parameter `l`; 1 outside it.
fn ramp_at(ramp: &Ramp, start: f64, l: f64) -> f64 {
    let mut at = start;
    for (len, speed) in ramp {
        if l >= at && l < at + len {
            return *speed;
        }
        at += len;
    }
    1.0
}

/// The `drc-plus` controller.
#[derive(Debug, Clone)]
pub struct DrcPlus {
    cfg: PlusConfig,
    t0: f64,
    l: f64,
    /// The planned law in force, if any, and its clock ν (s since it was planned, delayed
    /// by DRC; negative before the motion starts).
    law: Option<TimeLaw>,
    nu: f64,
    /// When the law was last (re)planned, and since when `l` has not moved (s).
    planned_at: f64,
    still_since: f64,
    /// Time (s) the planned law is behind its own timing and has not made up yet: ticks it
    /// was held for, and the part of a late install the law would have run by then.
    owed: f64,
    /// A law installed late waits here (path parameter, s) until its `l` passes it.
    l_floor: Option<f64>,
    /// The motion has started (ν reached 0 once). After a replan ν may go below 0 again
    /// when DRC backs up; that is not the wait before the start.
    started: bool,
    ended: bool,
    backoff: f64,
    tau_dot: f64,
    /// τ when `l` first reached `L` (the plan's total delay).
    tau_end: Option<f64>,
    up: Ramp,
    down: Ramp,
    /// What runs once the guard has dropped the planned law.
    fallback: Option<Fallback>,
    /// Why, and when (s).
    fell_back: Option<(f64, FallbackReason)>,
    /// τ when the fallback took over (s).
    tau_offset: f64,
    /// The law in force was planned from the estimated state (not from rest).
    from_estimate: bool,
    /// The guard asks for a replan from the estimated state.
    deviation_replan: bool,
    /// When DRC last held the law back far enough for a replan (s).
    held_at: f64,
    /// The latest camera sample (rad), as plain DRC uses it.
    measured: Vector2<f64>,
    /// Relative uncertainty of ω the laws' bands are recorded for.
    uncertainty: f64,
    /// The DRC law as configured, before identification changed the gains: plain DRC's.
    plain: DrcConfig,
    /// The largest deviation from the prediction seen, as a fraction of what the guard allows.
    guard_peak: f64,
    /// The law's clock and the swing over the last `after_delay`: (t, ν, θ) at each step,
    /// oldest first, with the last one at or before the window's start kept
    /// ([`Self::blocked`]).
    clock_trail: VecDeque<(f64, f64, Vector2<f64>)>,
    /// The estimated swing's deviation from the law's prediction, (t, θ̂ − θ_law), sampled
    /// every DRIFT_SAMPLE_S over the last DRIFT_WINDOW_PERIODS periods.
    drift_trail: VecDeque<(f64, Vector2<f64>)>,
}

impl DrcPlus {
    /// Motion starts at `t0` (s).
    pub fn new(mut cfg: PlusConfig, t0: f64) -> Self {
        // The shaper's step response is piecewise constant: speed c_k = Σ_{i≤k} A_i from
        // t_k to t_{k+1}, covering c_k (t_{k+1} − t_k) of path parameter. The stop mirrors it.
        let ramp = |sh: &Shaper, rising: bool| -> Ramp {
            let (t, a) = (&sh.times, &sh.amplitudes);
            let mut c = 0.0;
            (0..t.len().saturating_sub(1))
                .map(|k| {
                    c += a[k];
                    let v = if rising { c } else { 1.0 - c };
                    (v * (t[k + 1] - t[k]), v)
                })
                .collect()
        };
        let (up, down) = (ramp(&cfg.shaper, true), ramp(&cfg.shaper_end, false));
        // The initial law; from here on `law` holds the one in force.
        let law = cfg.law.take();
        let uncertainty = cfg.guard.map_or(0.0, |g| g.prior_uncertainty);
        let plain = cfg.drc;
        let mut plus = Self {
            cfg,
            t0,
            l: -t0,
            law,
            nu: -t0,
            planned_at: t0,
            still_since: t0,
            owed: 0.0,
            l_floor: None,
            started: false,
            ended: false,
            backoff: 0.0,
            tau_dot: 0.0,
            tau_end: None,
            up,
            down,
            fallback: None,
            fell_back: None,
            tau_offset: 0.0,
            from_estimate: false,
            deviation_replan: false,
            held_at: f64::NEG_INFINITY,
            measured: Vector2::zeros(),
            uncertainty,
            plain,
            guard_peak: 0.0,
            clock_trail: VecDeque::new(),
            drift_trail: VecDeque::new(),
        };
        // A law that cannot end in time is not started: the run is plain DRC's, or the
        // plan's alone if the believed model predicts it a smaller residual. Nor is one
        // that swings more on the way than plain DRC does in the same model.
        if let (Some(g), Some(law)) = (plus.cfg.guard, &plus.law) {
            if law.duration() > g.completion_cap {
                let end = law.duration();
                let off = g.off_beats_drc;
                plus.fall_back(t0, -t0, FallbackReason::Completion { end, off });
            } else if law.peak_swing() > g.peak_allowed() {
                let (law, drc) = (law.peak_swing(), g.drc_peak);
                plus.fall_back(t0, -t0, FallbackReason::Peak { law, drc });
            }
        }
        plus
    }

    /// Whether DRC holds the law back, or did so far enough for a replan within the last
    /// period (`after_delay` is an eighth of one): something other than the believed
    /// pendulum (an obstacle) is moving the load, and DRC on the deviation answers it.
    fn holding(&self, t: f64) -> bool {
        self.cfg.replan.is_some_and(|r| self.behind(t) > 0.5 * r.after_delay || t - self.held_at < 8.0 * r.after_delay)
    }

    /// Drop the planned law and run plain DRC's (or, with `Completion { off: true }`, the
    /// plan alone) from `l` on.
    fn fall_back(&mut self, t: f64, l: f64, reason: FallbackReason) {
        self.fallback = Some(match reason {
            FallbackReason::Completion { off: true, .. } => Fallback::Off { steps: 0 },
            _ => Fallback::Drc(crate::drc::Drc::new(self.plain, l)),
        });
        // τ goes on from where it was (0 before the motion: then it is plain DRC's own).
        self.tau_offset = if l < 0.0 { 0.0 } else { (t - self.t0) - l };
        self.fell_back = Some((t, reason));
        self.law = None;
    }

    /// The closest the swing came to the guard's limit: the largest deviation from the
    /// prediction seen, as a fraction of what the guard allowed (≥ 1: it fell back).
    pub fn guard_peak(&self) -> f64 {
        self.guard_peak
    }

    /// When and why the guard dropped the planned law, if it did.
    pub fn fell_back(&self) -> Option<(f64, FallbackReason)> {
        self.fell_back
    }

    /// The latest camera sample (rad), for plain DRC's law after a fallback.
    pub fn measure(&mut self, theta: Vector2<f64>) {
        self.measured = theta;
    }

    /// The relative uncertainty of ω new laws record their band for.
    pub fn set_uncertainty(&mut self, rel: f64) {
        self.uncertainty = rel;
    }

    /// The planned law in force, if any.
    pub fn law(&self) -> Option<&TimeLaw> {
        self.law.as_ref()
    }

    /// The configuration it was built with: the first law, the replans' settings, plain
    /// DRC's law.
    pub fn config(&self) -> &PlusConfig {
        &self.cfg
    }

    /// The path parameter of the reference (s); negative before the motion starts.
    pub fn l(&self) -> f64 {
        self.l
    }

    /// Replace the gains (the cable length changed).
    pub fn set_gains(&mut self, gains: Matrix2<f64>) {
        self.cfg.drc.gains = gains;
    }

    /// `dt` s with no usable swing data (stale sensor, silent link, missed ticks): `l` is
    /// frozen, so the reference holds its point on the path. A planned law owes the time:
    /// it is made up inside its next dwells, where the clock may run at twice the rate
    /// without the reference moving, so the law's timing against the swing is restored.
    pub fn hold(&mut self, t: f64, dt: f64, path: &PlannedPath) -> DrcOutput {
        if let Some(Fallback::Drc(d)) = &mut self.fallback {
            let out = d.hold(dt, path);
            self.l = out.l;
            return DrcOutput { tau: out.tau + self.tau_offset, ..out };
        }
        if self.law.is_some() && !self.ended && self.started {
            self.owed += dt;
        }
        // Held ticks are no sign of a blocked load: the window starts again after them.
        self.clock_trail.clear();
        let l_end = path.end();
        self.tau_dot = if self.ended { 0.0 } else { self.sigma(self.l, l_end) };
        let tau = self.tau_end.map_or((t - self.t0) - self.l, |te| te + self.backoff);
        DrcOutput {
            q_ref: path.position(self.l),
            tau,
            tau_dot: self.tau_dot,
            l: self.l,
            beta: path.beta(self.l),
            limited: true,
        }
    }

    /// Nominal speed σ(l) of the shaped time law.
    pub fn sigma(&self, l: f64, l_end: f64) -> f64 {
        if l < 0.0 {
            return 1.0;
        }
        if l >= l_end {
            return 0.0;
        }
        if let Some((_, _, v)) = self.cfg.slow_segments.iter().find(|(a, b, _)| l >= *a && l < *b) {
            return *v;
        }
        let starts_slow = self.cfg.slow_segments.iter().any(|(a, _, _)| *a <= 0.0);
        let ends_slow = self.cfg.slow_segments.iter().any(|(_, b, _)| *b >= l_end);
        let mut sigma = if starts_slow { 1.0 } else { ramp_at(&self.up, 0.0, l) };
        let down_len: f64 = self.down.iter().map(|d| d.0).sum();
        if !ends_slow {
            sigma = sigma.min(ramp_at(&self.down, l_end - down_len, l));
        }
        for v in &self.cfg.vertices {
            let before: f64 = self.down.iter().map(|d| d.0).sum();
            sigma = sigma.min(ramp_at(&self.down, v - before, l)).min(ramp_at(&self.up, *v, l));
        }
        sigma
    }

    /// Whether a planned law runs that can still be replanned (moving, not ended).
    pub fn replannable(&self) -> bool {
        self.cfg.replan.is_some() && self.law.is_some() && !self.ended && self.started && self.fallback.is_none()
    }

    /// How far (s) DRC has held the planned law back since it was planned.
    pub fn behind(&self, t: f64) -> f64 {
        (t - self.planned_at) - self.nu
    }

    /// Whether the planned law is due for a replan at `t`: the guard asks for one, or DRC
    /// has held it back too long and not because the load is blocked ([`Self::blocked`]).
    pub fn replan_due(&self, t: f64) -> bool {
        self.replannable()
            && (self.deviation_replan
                || self.cfg.replan.is_some_and(|r| self.behind(t) >= r.after_delay && !self.blocked(t)))
    }

    /// Whether the load is blocked: DRC has held the law's clock (nearly) still over the
    /// whole last `after_delay` ([`BLOCKED_CLOCK_RATE`]), and the swing stood still at a
    /// tilt meanwhile, which a free pendulum cannot ([`BLOCKED_SWING_STILL`]).
    pub fn blocked(&self, t: f64) -> bool {
        let (Some(r), Some(&(t_old, nu_old, _)), Some(&(_, _, theta))) =
            (self.cfg.replan, self.clock_trail.front(), self.clock_trail.back())
        else {
            return false;
        };
        let span = t - t_old;
        span >= r.after_delay
            && self.nu - nu_old < BLOCKED_CLOCK_RATE * span
            && self.clock_trail.iter().all(|(_, _, th)| (th - theta).norm() <= BLOCKED_SWING_STILL * theta.norm())
    }

    /// Record the deviation `dev` of the swing from the law's prediction at `t` for
    /// [`Self::drift`], every [`DRIFT_SAMPLE_S`], over its window.
    fn trail_drift(&mut self, t: f64, dev: Vector2<f64>) {
        let Some(r) = self.cfg.replan else { return };
        if self.drift_trail.back().is_some_and(|&(t1, _)| t - t1 < DRIFT_SAMPLE_S - 1e-9) {
            return;
        }
        let window = DRIFT_WINDOW_PERIODS * std::f64::consts::TAU / r.settings.wn();
        self.drift_trail.push_back((t, dev));
        while self.drift_trail.front().is_some_and(|&(t0, _)| t0 < t - window) {
            self.drift_trail.pop_front();
        }
    }

    /// How far the swing has drifted from the law's prediction: the amplitude (rad, both
    /// axes) of an oscillation at the believed frequency, plus an offset per axis, fitted by
    /// least squares to the deviation of the estimated swing from the prediction over the
    /// last [`DRIFT_WINDOW_PERIODS`]. `None` until the window since the law was put in force
    /// is full. The fit averages the estimate's error over a period (60–200 camera samples).
    pub fn drift(&self, t: f64) -> Option<f64> {
        self.drift_fit(t).map(|f| f.0)
    }

    /// [`Self::drift`], and the swing and its rate (rad, rad/s) the fit puts at `t`: the
    /// law's prediction plus the fitted deviation, the estimate averaged over the window.
    pub fn drift_fit(&self, t: f64) -> Option<(f64, Vector2<f64>, Vector2<f64>)> {
        let r = self.cfg.replan?;
        let w = r.settings.wn();
        let window = DRIFT_WINDOW_PERIODS * std::f64::consts::TAU / w;
        let &(t0, _) = self.drift_trail.front()?;
        if t - t0 < 0.95 * window {
            return None;
        }
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        let mut rhs = nalgebra::Matrix3x2::<f64>::zeros();
        for &(ti, d) in &self.drift_trail {
            let ph = w * (ti - t);
            let x = nalgebra::Vector3::new(ph.cos(), ph.sin(), 1.0);
            m += x * x.transpose();
            rhs += x * d.transpose();
        }
        let fit = m.try_inverse()? * rhs;
        let law = self.law.as_ref()?;
        let h = law.dt();
        let theta = law.theta_at(self.nu) + Vector2::new(fit[(0, 0)] + fit[(2, 0)], fit[(0, 1)] + fit[(2, 1)]);
        let (before, after) = ((self.nu - h).max(0.0), self.nu + h);
        let law_rate = (law.theta_at(after) - law.theta_at(before)) / (after - before);
        let theta_dot = law_rate + w * Vector2::new(fit[(1, 0)], fit[(1, 1)]);
        Some((fit.fixed_rows::<2>(0).norm(), theta, theta_dot))
    }

    /// Record the clock and the swing `theta` at `t`, and forget what the window no longer
    /// needs.
    fn trail_clock(&mut self, t: f64, theta: Vector2<f64>) {
        let Some(r) = self.cfg.replan else { return };
        self.clock_trail.push_back((t, self.nu, theta));
        while self.clock_trail.get(1).is_some_and(|&(t1, _, _)| t1 <= t - r.after_delay) {
            self.clock_trail.pop_front();
        }
    }

    /// The replan of the rest of the law at `t` from the estimated swing and platform state,
    /// to be solved by [`PlanRequest::solve`] and put in force by [`Self::install`].
    /// `quick`: a small correction (see [`TimeLaw::replan`]).
    /// `swing`: θ (rad) and θ̇ (rad/s); `platform`: position (m) and velocity (m/s).
    pub fn plan_request(
        &self,
        t: f64,
        path: &PlannedPath,
        swing: (Vector2<f64>, Vector2<f64>),
        platform: (Vector2<f64>, Vector2<f64>),
        quick: bool,
    ) -> Option<PlanRequest> {
        let ((theta, theta_dot), (q, q_dot)) = (swing, platform);
        let (Some(r), Some(old)) = (self.cfg.replan, &self.law) else { return None };
        // A vertex stop is kept for its full length once begun.
        let at_vertex = match path {
            PlannedPath::Polyline(p) => p.knots().iter().any(|k| (k - self.l).abs() < 1e-9),
            _ => false,
        };
        let hold = if at_vertex { (r.settings.vertex_dwell - (t - self.still_since)).max(0.0) } else { 0.0 };
        let start =
            PlanStart { l: self.l, theta, theta_dot, q, q_dot, r: path.position(self.l), hold, elapsed: t - self.t0 };
        Some(PlanRequest {
            path: path.clone(),
            settings: r.settings,
            tail: r.tail,
            start,
            old: old.clone(),
            old_nu: self.nu,
            quick,
            uncertainty: if self.cfg.guard.is_some() { self.uncertainty } else { 0.0 },
            retarget: None,
        })
    }

    /// Put `law`, planned from the state at `t_planned`, in force at `t`. Solved elsewhere,
    /// it comes back after the old law ran on for `t − t_planned`, and the reference must
    /// not jump: where the law would have reached the current `l` by now, its clock starts
    /// there and the time it is behind is owed (made up inside its dwells); where it would
    /// not have (it dwells first), its clock starts at `t − t_planned` and the reference
    /// waits at the current `l` until the law passes it. Starting the clock where the law
    /// reaches `l` skipped a dwell the law began with: on `random-73` with replans 25 ms
    /// late, 0.7 mm of path took the clock 0.225 s on and the guard fell back.
    pub fn install(&mut self, t: f64, t_planned: f64, law: TimeLaw) {
        if self.fallback.is_some() {
            return;
        }
        let elapsed = (t - t_planned).max(0.0);
        let at_l = if self.l > law.l_at(0.0) { law.clock_at(self.l) } else { 0.0 };
        let (nu, owed, l_floor) =
            if at_l <= elapsed { (at_l, elapsed - at_l, None) } else { (elapsed, 0.0, Some(self.l)) };
        // While DRC holds the law back (an obstacle) the time is DRC's to spend: no cap.
        if let (Some(g), false) = (self.cfg.guard, self.holding(t)) {
            let end = (t - self.t0) + law.duration() - nu;
            if end > g.completion_cap {
                self.fall_back(t, self.l, FallbackReason::Completion { end, off: false });
                return;
            }
        }
        // The new law is timed from the state it was planned from: what was owed to the old
        // one is dropped, and only the new law's own lateness is owed. A law with no dwell
        // left never makes it up and runs that much behind its prediction (at most the
        // replan's delay: 3–70 ms live).
        self.owed = owed;
        self.l_floor = l_floor;
        self.from_estimate = true;
        self.deviation_replan = false;
        self.law = Some(law);
        self.nu = nu;
        self.clock_trail.clear();
        self.drift_trail.clear();
        // Owed time counts as held back, as after held ticks ([`Self::hold`]): `behind` is
        // `owed` now and comes down as it is made up.
        self.planned_at = t - nu - owed;
    }

    /// The rate of `l` (shaped law) or of the planned law's clock, for a nominal rate
    /// `nominal`: eq. (13) on `beta` and `theta`, never ahead of the nominal rate, backing up
    /// at most at plan speed, and within the τ̈ limit. Updates τ̇; returns the rate and
    /// whether a limit bit.
    fn delayed_rate(
        drc: &DrcConfig,
        tau_dot: &mut f64,
        nominal: f64,
        beta: Vector2<f64>,
        theta: Vector2<f64>,
        dt: f64,
    ) -> (f64, bool) {
        let lim = drc.limits;
        let want = nominal - drc_law(drc, beta, theta);
        let mut rate = want.clamp(lim.ldot_min, lim.ldot_max * nominal);
        if let Some(a) = lim.tau_ddot_max {
            let prev = nominal - *tau_dot;
            rate = rate.clamp(prev - a * dt, prev + a * dt);
        }
        *tau_dot = nominal - rate;
        (rate, rate != want)
    }

    /// One control step ending at time `t`, with the swing (estimate) `theta`.
    pub fn step(&mut self, t: f64, dt: f64, theta: Vector2<f64>, path: &PlannedPath) -> DrcOutput {
        let l_end = path.end();
        // The guard: a swing the law's model cannot explain hands over to plain DRC. Not
        // while DRC holds the law back: DRC on the deviation is then already answering it
        // (an obstacle), and a hand-over would only add a transient.
        // `after_delay` is an eighth of a period: the guard waits a period after the last
        // time DRC held the law back far enough for a replan.
        let holding = self.holding(t);
        if let (Some(g), Some(law), true, false, false) = (self.cfg.guard, &self.law, self.started, self.ended, holding)
        {
            let deviation = (theta - law.theta_at(self.nu)).norm();
            let peak = law.peak_swing();
            let allowed = g.factor * law.band_at(self.nu) + g.floor + g.relative * peak;
            self.guard_peak = self.guard_peak.max(deviation / allowed);
            if deviation > allowed {
                if self.from_estimate {
                    self.fall_back(t - dt, self.l, FallbackReason::Deviation { deviation, allowed });
                } else {
                    // A law planned from rest gets one replan from the estimated state first
                    // (the load was swinging before the motion, say).
                    self.deviation_replan = true;
                }
            }
        }
        match &mut self.fallback {
            Some(Fallback::Drc(d)) => {
                let out = d.step(dt, self.measured, path);
                self.l = out.l;
                return DrcOutput { tau: out.tau + self.tau_offset, ..out };
            }
            // `off` sends q_ref(k dt − t₀) for its k-th step.
            Some(Fallback::Off { steps }) => {
                self.l = *steps as f64 * dt - self.t0;
                *steps += 1;
                let beta = path.beta(self.l);
                return DrcOutput {
                    q_ref: path.position(self.l),
                    tau: 0.0,
                    tau_dot: 0.0,
                    l: self.l,
                    beta,
                    limited: false,
                };
            }
            None => {}
        }
        let (beta, limited);
        if let (false, true) = (self.ended, !self.started && self.law.is_some()) {
            // Before the motion starts the reference waits at the start.
            self.nu += dt;
            self.started = self.nu >= 0.0;
            self.l = self.nu.min(0.0);
            (beta, limited) = (Vector2::zeros(), false);
            self.tau_dot = 0.0;
        } else if let (false, Some(law)) = (self.ended, &self.law) {
            // ν̇ = 1 − τ̇ with eq. (13) on the planned velocity dq/dν = β(l) dl/dν, acting on the
            // swing the plan did not predict.
            // While the reference waits for a law installed late to pass it, it does not move.
            let waiting = self.l_floor.is_some_and(|f| law.l_at(self.nu) < f);
            beta = if waiting { Vector2::zeros() } else { path.beta(self.l) * law.speed_at(self.nu) };
            let deadband = if holding { self.cfg.holding_deadband } else { self.cfg.deadband };
            let theta_dev = shrink(theta - law.theta_at(self.nu), deadband);
            let nu_dot;
            (nu_dot, limited) = Self::delayed_rate(&self.cfg.drc, &mut self.tau_dot, 1.0, beta, theta_dev, dt);
            self.nu += nu_dot * dt;
            // Time owed for holds is made up inside dwells, where l does not move.
            let catch_up = self.owed.min(dt);
            if catch_up > 0.0 && law.speed_at(self.nu) == 0.0 && law.speed_at(self.nu + catch_up) == 0.0 {
                self.nu += catch_up;
                self.owed -= catch_up;
            }
            let l = match self.l_floor {
                Some(f) if law.l_at(self.nu) < f => f,
                _ => {
                    self.l_floor = None;
                    law.l_at(self.nu)
                }
            };
            if l != self.l {
                self.still_since = t;
            }
            self.l = l;
            if self.nu >= law.duration() {
                self.l = l_end;
                self.ended = true;
            }
            let dev = theta - law.theta_at(self.nu);
            self.trail_clock(t, theta);
            self.trail_drift(t, dev);
        } else if !self.ended {
            beta = path.beta(self.l);
            let sigma = self.sigma(self.l, l_end);
            let ldot;
            (ldot, limited) = Self::delayed_rate(&self.cfg.drc, &mut self.tau_dot, sigma, beta, theta, dt);
            self.l += ldot * dt;
            if self.l >= l_end {
                self.l = l_end;
                self.ended = true;
            }
        } else {
            beta = path.beta(l_end - 1e-9);
            let want = drc_law(&self.cfg.drc, beta, theta) - self.backoff / self.cfg.t_restore;
            let e_dot = want.clamp(-1.0, 1.0);
            let e = (self.backoff + e_dot * dt).clamp(0.0, self.cfg.max_backoff);
            limited = e_dot != want || e != self.backoff + e_dot * dt;
            self.tau_dot = (e - self.backoff) / dt;
            self.backoff = e;
            self.l = l_end - e;
        }
        // After the end τ is the delay the plan finished with, plus the back-off.
        let tau = match self.tau_end {
            Some(te) => te + self.backoff,
            None if self.ended => *self.tau_end.insert((t - self.t0) - l_end),
            None => (t - self.t0) - self.l,
        };
        DrcOutput { q_ref: path.position(self.l), tau, tau_dot: self.tau_dot, l: self.l, beta, limited }
    }
}

/// `drc-plus` with its swing estimator, in the order a control loop needs them: camera
/// samples go to the estimator at their capture time, each step acts on the estimate of
/// the current swing, and the reference sent drives the estimator's prediction.
#[derive(Debug, Clone)]
pub struct DrcPlusLoop {
    /// The controller.
    pub controller: DrcPlus,
    /// The swing estimator.
    pub estimator: crate::estimator::SwingEstimator,
    /// Online frequency identification (with a planned law only).
    pub identify: Option<(Identify, crate::identify::FrequencyIdentifier)>,
    /// What the loop decided on its own, in order.
    pub events: Vec<PlusEvent>,
    /// Hand replans to the caller ([`Self::take_request`]) instead of solving them inside
    /// `step`: a live loop solves them on another thread and keeps its 1 kHz.
    pub defer_replans: bool,
    /// When identification last ran (s).
    identified_at: f64,
    /// When DRC last held the planned law back far enough to force a replan (s).
    held_at: f64,
    /// The identifier's previous acceptable estimate.
    last_estimate: Option<crate::identify::FrequencyEstimate>,
    /// A replan handed out and not yet returned: `(id, when)`.
    pending: Option<(u64, f64)>,
    /// The replan waiting to be handed out.
    request: Option<(u64, PlanRequest)>,
    /// Id of the last request.
    last_id: u64,
    /// The guard's fallback is in `events`.
    fallback_reported: bool,
    /// The model before the last adoption, while the law it leads to is being solved.
    adoption: Option<Adoption>,
    /// The peak target the last adoption calls for, until a law planned for it is installed.
    retarget: Option<Retarget>,
    /// When the drift from the law's prediction was last checked (s).
    checked_at: f64,
    /// The drift ([`DrcPlus::drift`], rad) that asked for the replan being solved, if one did.
    drifted: Option<f64>,
}

/// What an adoption of a new swing frequency changed, to undo it ([`DrcPlusLoop`]).
#[derive(Debug, Clone, Copy)]
struct Adoption {
    replan: Option<Replan>,
    /// The peak target still to compute for the model before this adoption (a law for it
    /// that never came back).
    retarget: Option<Retarget>,
    gains: Matrix2<f64>,
    uncertainty: f64,
    cable_length: f64,
    /// The cable length adopted (m).
    adopted: f64,
}

/// A decision of the `drc-plus` loop worth reporting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlusEvent {
    /// A new swing frequency was adopted.
    Identified {
        /// When (s).
        t: f64,
        /// The estimate (rad/s).
        omega: f64,
        /// Standard deviation of `omega` (rad/s).
        omega_std: f64,
        /// The cable length it amounts to (m).
        cable_length: f64,
        /// How well the window's data determined it ([`excitation`]).
        excitation: f64,
    },
    /// The law an identification led to would swing more than plain DRC in the new model
    /// (its peak target): the adoption was undone, and the law in force runs on.
    Refused {
        /// When (s).
        t: f64,
        /// The cable length that was adopted and undone (m).
        cable_length: f64,
        /// The largest swing the new law predicted (rad).
        peak: f64,
        /// The peak target in the new model (rad).
        target: f64,
    },
    /// The guard dropped the planned law: plain DRC's law runs from here on.
    FellBack {
        /// When (s).
        t: f64,
        /// Path parameter then (s).
        l: f64,
        /// Why.
        reason: FallbackReason,
    },
    /// No law that cancels the swing ends by the cap and swings less than plain DRC on the
    /// way by the guard's margin: the one that leaves least by `end` runs, since the
    /// believed model gives it no more swing than the plan alone and plain DRC over the
    /// guard's whole band ([`crate::timelaw::TimeLaw::plan_by`]). Decided before the
    /// motion; identification is off for the run.
    Partial {
        /// When the law ends (s after the motion start).
        end: f64,
        /// The residual it leaves in the believed model (rad).
        residual: f64,
        /// The plan alone's residual in the same model (rad).
        off: f64,
        /// Plain DRC's residual in the same model (rad).
        drc: f64,
    },
    /// The law was replanned from the estimated state.
    Replanned {
        /// When (s).
        t: f64,
        /// Path parameter then (s).
        l: f64,
        /// Added delay of the new law from then on (s).
        added_delay: f64,
        /// The residual the new law leaves in the believed model (rad).
        residual: f64,
        /// The residual the law it replaced would have left from the same estimated state
        /// (rad): where both are large, the state had drifted out of the law's reach before
        /// the replan was due.
        left: f64,
        /// The drift of the swing from the replaced law's prediction that asked for this
        /// replan (rad, [`DrcPlus::drift`]), if that is what did ([`DRIFT_REPLAN`]).
        drift: Option<f64>,
        /// The largest swing the new law predicts in the believed model (rad).
        peak: f64,
        /// The peak target in force for it (rad): the less of what the plan alone and plain
        /// DRC would swing ([`PeakTarget::for_model`]); `None`: none.
        target: Option<f64>,
        /// The new law cancels over ω(1 ± this) (0: at ω alone): the prior's band before an
        /// identification ([`PRIOR_ROBUSTNESS`]), the estimate's after one
        /// ([`IDENTIFIED_ROBUSTNESS_STDS`]), or the configured `plus_robustness`.
        band: f64,
    },
}

impl DrcPlusLoop {
    /// The controller with its estimator and, for a planned law, its identifier.
    pub fn new(
        controller: DrcPlus,
        estimator: crate::estimator::SwingEstimator,
        identify: Option<(Identify, crate::identify::FrequencyIdentifier)>,
    ) -> Self {
        Self {
            controller,
            estimator,
            identify,
            events: Vec::new(),
            defer_replans: false,
            identified_at: f64::NEG_INFINITY,
            held_at: f64::NEG_INFINITY,
            last_estimate: None,
            pending: None,
            request: None,
            last_id: 0,
            fallback_reported: false,
            adoption: None,
            retarget: None,
            checked_at: f64::NEG_INFINITY,
            drifted: None,
        }
    }

    /// A camera sample captured at `t_capture` (s); samples not newer than the last are ignored.
    pub fn observe(&mut self, t_capture: f64, theta: Vector2<f64>) {
        self.controller.measure(theta);
        self.estimator.update(t_capture, theta);
        if let Some((_, id)) = &mut self.identify {
            id.sample(t_capture, theta);
        }
    }

    /// The reference sent for the next `dt` drives the estimator, and the platform
    /// acceleration its inner-loop model applies goes to the identifier.
    fn predict(&mut self, dt: f64, q_ref: Vector2<f64>) {
        let t_est = self.estimator.time();
        let accel = self.estimator.predict(dt, q_ref);
        if let Some((_, id)) = &mut self.identify {
            id.input(t_est, dt, accel);
        }
    }

    fn replan(&mut self, t: f64, path: &PlannedPath, quick: bool) {
        let swing = (self.estimator.theta(), self.estimator.theta_dot());
        self.replan_from(t, path, quick, swing, None);
    }

    /// The replan from `swing` (θ, θ̇); `drift`: the drift that asked for it, if one did.
    fn replan_from(
        &mut self,
        t: f64,
        path: &PlannedPath,
        quick: bool,
        swing: (Vector2<f64>, Vector2<f64>),
        drift: Option<f64>,
    ) {
        self.drifted = drift;
        if quick {
            self.adoption = None;
        }
        let Some(mut req) = self.controller.plan_request(t, path, swing, self.estimator.platform(), quick) else {
            return;
        };
        req.retarget = self.retarget;
        if self.defer_replans {
            self.last_id += 1;
            self.pending = Some((self.last_id, t));
            self.request = Some((self.last_id, req));
        } else {
            let plan = req.solve();
            self.install(t, t, plan);
        }
    }

    /// Put a law planned from the state at `t_planned` in force at `t`.
    fn install(&mut self, t: f64, t_planned: f64, SolvedPlan { law, peak_target, left, robustness }: SolvedPlan) {
        if let (Some(p), Some(r)) = (peak_target, &mut self.controller.cfg.replan) {
            r.settings.peak_target = Some(p);
            r.settings.robustness = robustness.unwrap_or(r.settings.robustness);
            self.retarget = None;
        }
        // The law an adoption leads to must keep below the peak target, what plain DRC
        // swings in the new model; otherwise the adoption is undone and the law in force
        // runs on.
        if let Some(before) = self.adoption.take() {
            let target = self.controller.cfg.replan.and_then(|r| r.settings.peak_target);
            if let Some(target) = target.filter(|p| law.peak_swing() > p.swing) {
                self.controller.cfg.replan = before.replan;
                self.retarget = before.retarget;
                self.controller.set_uncertainty(before.uncertainty);
                self.follow_cable_length(before.cable_length, before.gains);
                self.events.push(PlusEvent::Refused {
                    t,
                    cable_length: before.adopted,
                    peak: law.peak_swing(),
                    target: target.swing,
                });
                return;
            }
        }
        // A replan the drift asked for must not raise the swing: its law may swing no more
        // than the law in force still predicts (seed 229 on noise seed 1, allowed the swing
        // seen so far as well, went from 0.47° to 1.17° against plain DRC's 0.48°).
        if self.drifted.is_some() {
            let old = self.controller.law.as_ref().map_or(0.0, |l| l.peak_from(self.controller.nu));
            if law.peak_swing() > old {
                self.drifted = None;
                return;
            }
        }
        let (added_delay, residual, peak) = (law.added_delay(), law.predicted_residual(), law.peak_swing());
        let target = self.controller.cfg.replan.and_then(|r| r.settings.peak_target).map(|p| p.swing);
        let band = self.controller.cfg.replan.map_or(0.0, |r| r.settings.robustness);
        self.controller.install(t, t_planned, law);
        if self.controller.fell_back().is_none() {
            let drift = self.drifted.take();
            let l = self.controller.l;
            self.events.push(PlusEvent::Replanned { t, l, added_delay, residual, left, drift, peak, target, band });
        }
        self.note_fallback();
    }

    /// With `defer_replans`: the replan to solve, `(id, request)`, if one is due. Solve it
    /// and hand the law back with [`Self::offer`].
    pub fn take_request(&mut self) -> Option<(u64, PlanRequest)> {
        self.request.take()
    }

    /// A solved replan, put in force at `t` if it is the one awaited; an older one is
    /// dropped.
    pub fn offer(&mut self, t: f64, id: u64, plan: SolvedPlan) {
        if let Some((_, asked)) = self.pending.filter(|(p, _)| *p == id) {
            self.pending = None;
            if !self.controller.ended {
                self.install(t, asked, plan);
            }
        }
    }

    /// Run the identifier if due; on a new estimate, follow it (belief, gains, estimator)
    /// and replan. Returns the estimate adopted, if any.
    fn identify(&mut self, t: f64, path: &PlannedPath) -> Option<crate::identify::FrequencyEstimate> {
        let (cfg, id) = self.identify.as_ref()?;
        // Only while the law runs as planned: when DRC has held it back within the window,
        // something other than the pendulum (an obstacle) may have been moving the load.
        let late = self.controller.cfg.replan.map_or(0.0, |r| 0.5 * r.after_delay);
        let held_back = self.controller.behind(t) > late || t - self.held_at < cfg.window;
        if t - self.identified_at < cfg.period - 1e-9 || !self.controller.replannable() || held_back {
            return None;
        }
        self.identified_at = t;
        let inside = |w: f64| w > cfg.band.0 * 1.02 && w < cfg.band.1 / 1.02;
        let est = id.estimate(cfg.band.0, cfg.band.1).filter(|e| {
            e.omega_std <= cfg.max_std * e.omega
                && e.rms_residual <= cfg.max_residual
                && inside(e.omega)
                && excitation(e, cfg.sensor_std) >= cfg.min_excitation
        });
        // Two estimates in a row must agree (within twice their standard deviation) before
        // one is believed: a single early estimate can be off by more than its σ says.
        let previous = std::mem::replace(&mut self.last_estimate, est);
        let est =
            est.filter(|e| previous.is_some_and(|p| (p.omega - e.omega).abs() <= 2.0 * p.omega_std.max(e.omega_std)))?;
        let settings = self.controller.cfg.replan?.settings;
        let now = settings.wn();
        // The quantised sensor biases estimates more than σ says, the more the less the swing
        // spans the steps: a floor under σ for the 3σ test, QUANTISATION_BIAS at the least
        // excitation adopted and shrinking as 1/excitation above it.
        let excitation = excitation(&est, cfg.sensor_std);
        let bias = QUANTISATION_BIAS * cfg.min_excitation / excitation.max(cfg.min_excitation);
        let sigma = est.omega_std.hypot(bias * est.omega);
        if (est.omega / now - 1.0).abs() <= cfg.threshold || (est.omega - now).abs() <= 3.0 * sigma {
            return None;
        }
        let h = settings.g / (est.omega * est.omega);
        let drc = self.controller.cfg.drc;
        self.adoption = Some(Adoption {
            replan: self.controller.cfg.replan,
            retarget: self.retarget,
            gains: drc.gains,
            uncertainty: self.controller.uncertainty,
            cable_length: settings.cable_length,
            adopted: h,
        });
        let gains = cfg.xi.map_or(drc.gains, |xi| DrcConfig::from_damping(xi, h, settings.g, drc.lambda).gains);
        let (robustness, band) = (cfg.robustness, cfg.band_stds * sigma / est.omega);
        self.follow_cable_length(h, gains);
        if let Some(r) = &mut self.controller.cfg.replan {
            r.settings.cable_length = h;
            r.settings.robustness = robustness;
            // The peak target is what plain DRC or the plan alone would swing: in the new model,
            // each at its least over the frequencies within IDENTIFIED_BAND of the new one. The
            // replan computes it ([`Retarget`]).
            let dt = self.controller.law.as_ref().map_or(1e-3, |l| l.dt());
            self.retarget = r.settings.peak_target.map(|t| Retarget {
                drc: DrcConfig { gains, ..t.drc.unwrap_or(drc) },
                dt,
                latest: t.latest,
                with_drc: t.drc.is_some(),
                band,
            });
        }
        // The new law's band: three standard deviations, with the bias floor.
        self.controller.set_uncertainty(3.0 * sigma / est.omega);
        self.events.push(PlusEvent::Identified {
            t,
            omega: est.omega,
            omega_std: est.omega_std,
            cable_length: h,
            excitation,
        });
        self.replan(t, path, false);
        Some(est)
    }

    /// The cable length changed (hoisting): new gains, and the estimator's model follows.
    pub fn follow_cable_length(&mut self, cable_length: f64, gains: Matrix2<f64>) {
        self.controller.set_gains(gains);
        self.estimator.set_cable_length(cable_length);
    }

    /// One control step ending at `t`, acting on the estimated current swing.
    pub fn step(&mut self, t: f64, dt: f64, path: &PlannedPath) -> DrcOutput {
        // A replan handed out and never returned (a stalled solver) is given up.
        if self.pending.is_some_and(|(_, at)| t - at > REPLAN_TIMEOUT_S) {
            self.pending = None;
        }
        let busy = self.pending.is_some();
        if !busy && self.identify(t, path).is_none() && self.controller.replan_due(t) {
            self.held_at = t;
            if !self.controller.deviation_replan {
                self.controller.held_at = t;
            }
            self.replan(t, path, true);
        } else if !busy && self.drift_due(t) {
            self.checked_at = t;
            if let Some((d, theta, theta_dot)) = self.controller.drift_fit(t).filter(|f| f.0 > DRIFT_REPLAN) {
                self.replan_from(t, path, false, (theta, theta_dot), Some(d));
            }
        }
        let out = self.controller.step(t, dt, self.estimator.theta(), path);
        self.predict(dt, out.q_ref);
        self.note_fallback();
        out
    }

    /// Whether the drift of the swing from the law's prediction is due for a check
    /// ([`DRIFT_CHECK_PERIODS`]): a law runs, the load is not blocked, and DRC has not held
    /// the law back far enough for a replan within the last period (an obstacle).
    fn drift_due(&self, t: f64) -> bool {
        let c = &self.controller;
        let Some(r) = c.cfg.replan else { return false };
        let period = std::f64::consts::TAU / r.settings.wn();
        c.replannable()
            && t - self.checked_at >= DRIFT_CHECK_PERIODS * period
            && t - c.held_at >= period
            && !c.blocked(t)
    }

    /// One step without usable swing data: the reference holds its point on the path.
    pub fn hold(&mut self, t: f64, dt: f64, path: &PlannedPath) -> DrcOutput {
        let out = self.controller.hold(t, dt, path);
        self.predict(dt, out.q_ref);
        out
    }

    /// Report the guard's fallback once.
    fn note_fallback(&mut self) {
        if let (Some((t, reason)), false) = (self.controller.fell_back(), self.fallback_reported) {
            self.fallback_reported = true;
            self.events.push(PlusEvent::FellBack { t, l: self.controller.l, reason });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    /// test1's drc-plus settings with its first law in them, and that law's predicted peak.
    fn test1_config_and_peak() -> (PlusConfig, f64) {
        let lp = crate::sim::drc_plus_for(&Scenario::test1(), 0.5).unwrap();
        let mut cfg = lp.controller.cfg.clone();
        let law = lp.controller.law.clone().unwrap();
        let peak = law.peak_swing();
        cfg.law = Some(law);
        (cfg, peak)
    }

    /// Regression: seed 51 of the random family (then with the peak target at the nominal
    /// frequency alone) ran a law predicted to swing 5.55° where plain DRC swings 4.21° in
    /// the same model, and swung 5.47° against DRC's 4.12°. A law whose predicted swing
    /// exceeds the guard's `drc_peak` is not started: from the first step the references
    /// are plain DRC's, fed the same swing.
    #[test]
    fn a_law_that_would_swing_more_than_plain_drc_is_not_started() {
        let sc = Scenario::test1();
        let (mut cfg, peak) = test1_config_and_peak();
        let guard = cfg.guard.as_mut().unwrap();
        assert!(guard.drc_peak > peak, "test1's own law already swings more than DRC");
        guard.drc_peak = 0.9 * peak;
        let mut c = DrcPlus::new(cfg.clone(), 0.5);
        assert!(
            matches!(c.fell_back(), Some((_, FallbackReason::Peak { law, drc })) if law == peak && drc < law),
            "{:?}",
            c.fell_back()
        );
        let mut drc = crate::drc::Drc::new(cfg.drc, -0.5);
        let (dt, path) = (sc.dt, &sc.path);
        for k in 1..3000 {
            let theta = Vector2::new(0.02 * (k as f64 * 3e-3).sin(), 0.0);
            c.measure(theta);
            let (a, b) = (c.step(k as f64 * dt, dt, theta, path), drc.step(dt, theta, path));
            assert_eq!(a.q_ref, b.q_ref, "step {k}");
        }
    }

    /// A law that swings less than plain DRC in the believed model, but by less than the
    /// guard's margin, is not started either; one below it by twice the margin is.
    #[test]
    fn a_law_within_the_margin_of_plain_drcs_peak_is_not_started() {
        let (mut cfg, peak) = test1_config_and_peak();
        let guard = cfg.guard.as_mut().unwrap();
        assert_eq!(guard.peak_margin, GUARD_PEAK_MARGIN);
        guard.drc_peak = peak / (1.0 - 0.5 * GUARD_PEAK_MARGIN);
        let c = DrcPlus::new(cfg.clone(), 0.5);
        assert!(
            matches!(c.fell_back(), Some((_, FallbackReason::Peak { law, drc })) if law == peak && drc > law),
            "{:?}",
            c.fell_back()
        );
        cfg.guard.as_mut().unwrap().drc_peak = peak / (1.0 - 2.0 * GUARD_PEAK_MARGIN);
        assert_eq!(DrcPlus::new(cfg, 0.5).fell_back(), None);
    }

    /// The guard's hand-over, step by step: a law planned from the estimated state keeps
    /// running while the swing matches its prediction, and a swing far outside the band
    /// (0.1 rad against a prediction of 0) drops it for plain DRC's law, for good.
    #[test]
    fn a_swing_outside_the_band_of_a_law_from_the_estimate_hands_over_to_plain_drc() {
        let sc = Scenario::test1();
        let mut lp = crate::sim::drc_plus_for(&sc, 0.0).unwrap();
        let (dt, path) = (sc.dt, &sc.path);
        let c = &mut lp.controller;
        let mut t = 0.0;
        while t < 0.7 {
            t += dt;
            c.step(t, dt, Vector2::zeros(), path);
        }
        let at_rest = (Vector2::zeros(), Vector2::zeros());
        let req = c.plan_request(t, path, at_rest, (path.position(c.l), Vector2::zeros()), false).unwrap();
        c.install(t, t, req.solve().law);
        t += dt;
        c.step(t, dt, Vector2::zeros(), path);
        assert!(c.fell_back().is_none() && c.replannable());
        t += dt;
        c.step(t, dt, Vector2::new(0.1, 0.0), path);
        assert!(matches!(c.fell_back(), Some((_, FallbackReason::Deviation { .. }))), "{:?}", c.fell_back());
        assert!(!c.replannable());
        // From here it is plain DRC's law: with no swing measured, l runs at the plan's speed.
        let l0 = c.l;
        t += dt;
        c.step(t, dt, Vector2::new(0.1, 0.0), path);
        assert!((c.l - l0 - dt).abs() < 1e-12, "{} → {}", l0, c.l);
    }

    /// The drift's fit against an oscillation of known amplitude: 0.2° in all at the believed
    /// frequency, split over the axes with a phase between them, on an offset per axis and
    /// a ±1 mrad alternating error (the quantiser's order). Nothing until a period is full.
    #[test]
    fn the_drift_is_the_amplitude_of_the_deviation_at_the_swing_frequency() {
        let sc = Scenario::test1();
        let mut c = crate::sim::drc_plus_for(&sc, 0.0).unwrap().controller;
        let w = c.cfg.replan.unwrap().settings.wn();
        let amplitude = 0.2f64.to_radians();
        let (ax, ay) = (0.6 * amplitude, 0.8 * amplitude);
        let period = std::f64::consts::TAU / w;
        let mut t = 0.0;
        while t < 1.5 * period {
            let err = if (t / DRIFT_SAMPLE_S).round() as i64 % 2 == 0 { 1e-3 } else { -1e-3 };
            let dev = Vector2::new(ax * (w * t).cos() + 2e-3 + err, ay * (w * t + 1.0).sin() - 1e-3 - err);
            c.trail_drift(t, dev);
            if t < 0.9 * period {
                assert!(c.drift(t).is_none(), "a fit before a period was seen, at {t} s");
            }
            t += 1e-3;
        }
        let fit = c.drift(t).unwrap();
        assert!((fit - amplitude).abs() < 0.05 * amplitude, "{}° for 0.2°", fit.to_degrees());
    }
}
