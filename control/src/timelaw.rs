//! A planned time law along the path that leaves no swing at the end.
//!
//! The platform starts and ends at rest. For the linear pendulum of eq. (5), the swing left
//! after the motion is then proportional to the Fourier transform of the platform velocity
//! at the swing frequency ω, `V(ω) = ∫ v(t) e^{−iωt} dt`, one complex number per axis. With
//! the reference on the path, `v = β(l) l̇`, and changing variables to the path parameter,
//!
//! `V(ω) = ∫₀ᴸ β(l) e^{−iω t(l)} dl`,
//!
//! where `t(l) = l + D(l)` is the time the reference passes `l` and `D(l) ≥ 0`, non-decreasing,
//! is the delay added to the plan (the same τ as DRC's, fixed in advance). `D` only grows
//! where the reference waits or slows, so every reference stays on the path. The planner
//! looks for the smallest total delay `D(L)`, plus a weighted penalty on the swing envelope
//! on the way, with `V(ω) = 0` on both axes: four real equations. It places dwells on a grid
//! of path parameters (a dwell spread over neighbouring points is a slow-down) and solves by
//! proximal sequential quadratic steps: each step is the smallest change in the dwells that
//! zeroes the linearised `V` while lowering the cost. The constraint is soft (a large
//! weight on `|V|²`), so that where the swing can no longer be cancelled, as late in a
//! replan, the steps settle on the least `|V|` instead of diverging.
//!
//! Because the inner position loop is linear and the same on both axes, it scales `V(ω)` by a
//! common factor, so the law cancels the swing of the real platform as well as of the
//! reference. Each law records the swing the believed model predicts under
//! the law: `drc-plus` feeds DRC the *deviation* from that prediction, so DRC only acts on what
//! the plan did not foresee (model error, disturbances, an obstacle) and leaves the planned
//! cancellation alone.

use crate::path::PlannedPath;
use nalgebra::{DMatrix, DVector, Vector2, Vector4};
use std::cell::{Ref, RefCell};

/// Path-parameter step (s) of the fine grid on which `V(ω)` is summed.
const FINE_DL: f64 = 0.005;
/// Weight μ (s/rad²) of `|A|²/2`, `A = V · scale / h` the free swing's amplitude (rad) the
/// law leaves, when `V = 0` cannot be met: the steps then minimise it by least squares
/// instead of diverging. Weighing the swing, not `V`, makes the trade of dwell against
/// residual the same on every path and cable: 0.01° left costs 20 ms of dwell.
/// (On test1, `scale / h` = 0.27, this is the weight 1e5 on the scaled `V` it was tuned with.)
const SOFTNESS_PER_RAD2: f64 = 1.34e6;
/// Most solver steps in a replan.
const REPLAN_ITERATIONS: usize = 150;
/// A peak target is met with this margin: the law aims at 80 % of it, leaving the rest
/// for the model's errors and DRC's corrections.
const PEAK_MARGIN: f64 = 0.8;
/// Largest swing weight (s/deg²) and the factor between the continuation's steps when the
/// law has a peak target. The hinge penalises a mean over the whole path, so a corner's
/// excess over a tenth of it needs weights of tens to be worth its dwell.
const MAX_PEAK_WEIGHT: f64 = 100.0;
const PEAK_WEIGHT_STEP: f64 = 3.0;
/// With a peak target, the mean square of the swing still weighs this much (s/deg²): a law
/// that swings at the target all the way is fragile, since DRC holding it back puts its
/// predicted swing out of step with the real one.
const HINGED_MEAN_SQUARE_WEIGHT: f64 = 0.02;
/// Where, as fractions of the path, a law may hand over from plain DRC's motion to a plan
/// (besides the vertices).
const SPLICE_FRACTIONS: [f64; 3] = [0.25, 0.5, 0.75];
/// Range (s/deg²) and steps of the swing-weight search when the law has a deadline.
const MIN_SWING_WEIGHT: f64 = 0.01;
const MAX_SWING_WEIGHT: f64 = 3.0;
const WEIGHT_BISECTIONS: usize = 6;
/// Waits that slow the final approach, spread evenly over it: close enough (a few ms apart)
/// that the platform sees a steady slow speed, not a staircase of hops.
const APPROACH_STEPS: usize = 25;
/// The final approach lasts at least this many inner-loop time constants `1/ω_c`, ...
const APPROACH_TIME_CONSTANTS: f64 = 2.0;
/// ... at most this many, ...
const MAX_APPROACH_TIME_CONSTANTS: f64 = 8.0;
/// ... and in between as many (in halves) as it takes for the platform's lag, as swing, to
/// decay below this (rad) by the time `l` reaches `L`.
const APPROACH_LAG_SWING: f64 = 0.1 * std::f64::consts::PI / 180.0;
/// Path-parameter spacing (s) of the points where the law may dwell.
const DWELL_DL: f64 = 0.025;
/// Range of the factor on `SOFTNESS_PER_RAD2` over which [`TimeLaw::plan_by`] looks for the
/// law that leaves least while it ends in time, and its bisection steps.
const PARTIAL_SOFTNESS_RANGE: (f64, f64) = (1e-8, 1.0);
const PARTIAL_BISECTIONS: usize = 12;
/// Where, in units of the band, [`TimeLaw::beats_off_and_drc`] compares a law with the
/// plan alone and plain DRC.
const BAND_CHECK_POINTS: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];
/// The model of plain DRC draws its sensor noise from the sensor's seed XOR this: a draw of
/// its own, never the one the real sensor makes.
const MODEL_NOISE_SEED: u64 = 0x5eed;
/// Residual (rad) a law may leave in the believed model without its plan being questioned:
/// 0.05°, a fifth of the sensor's 4 mrad quantisation step.
pub(crate) const RESIDUAL_TOLERANCE: f64 = 0.05 * std::f64::consts::PI / 180.0;

/// What the planner trades and assumes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawSettings {
    /// Believed cable length h (m): the law cancels the swing at ω = √(g/h).
    pub cable_length: f64,
    /// Gravity (m/s²).
    pub g: f64,
    /// Inner position-loop bandwidth (rad/s), `q̈ = ω²(r − q) − 2ω q̇`.
    pub omega: f64,
    /// Seconds of added travel worth one deg² of mean-square swing envelope during the
    /// motion: 0 plans the fastest law that leaves no swing at the end; larger values
    /// spend time to keep the swing small on the way as well.
    pub swing_weight: f64,
    /// Shortest stop (s) at each polyline vertex: the inner loop settles onto the vertex
    /// before the platform turns, so the corner is not cut.
    pub vertex_dwell: f64,
    /// Speed (fraction of the plan's) of the final approach to `L`; 1 arrives at full speed.
    pub approach_speed: f64,
    /// Spend the time up to this (s after the motion start) on less swing: the swing weight
    /// is raised above `swing_weight` as far as the law still reaches `L` by then.
    pub deadline: Option<f64>,
    /// Relative frequency band `r` to cancel over: 0 cancels at ω alone; `r > 0` cancels at
    /// ω(1 − r) and ω(1 + r) instead, so a cable-length error (h × (1 ± 2r), roughly) leaves
    /// little swing, for a longer law.
    pub robustness: f64,
    /// Keep the predicted swing below this on the way, if the law can by `latest`.
    pub peak_target: Option<PeakTarget>,
    /// The sensor plain DRC reads the swing through, for the model of plain DRC that the
    /// peak target and the guard hold a law to ([`predict_outcome`]). `None`: DRC acts on
    /// the model's swing itself.
    pub sensor: Option<crate::sensor::SensorParams>,
}

/// A bound on the swing the law predicts on the way: the swing above `PEAK_MARGIN × swing`
/// is penalised (a hinge on the envelope instead of its mean square), and the swing weight
/// is raised until the law's predicted peak is below `PEAK_MARGIN × swing`, as long as it
/// still ends by `latest`. `drc-plus` sets `swing` to what plain DRC (or the plan alone)
/// would swing in the same model ([`predict_outcome`]), so that it does not trade the
/// swing on the way for the swing at the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakTarget {
    /// The swing to stay below (rad).
    pub swing: f64,
    /// The latest end (s after the motion start) worth spending on it.
    pub latest: f64,
    /// Plain DRC's law. Where the planned law cannot keep below the target, the law may
    /// start as plain DRC moves in the believed model (as dwells) and cancel what DRC leaves
    /// over the rest of the path ([`TimeLaw::plan`]). `None`: the whole path is planned.
    pub drc: Option<crate::drc::DrcConfig>,
}

impl PeakTarget {
    /// The swing the plan alone and plain DRC (`drc`) would reach on `path` from rest, the
    /// less of the two, in the believed linear model of `settings` (at step `dt`, the
    /// residual taken over `window` s): what a law for that model is to stay below, by
    /// `latest`. Plain DRC's swing is taken at its least over the swing frequencies
    /// `ω (1 − drc_band)`, `ω` and `ω (1 + drc_band)`: DRC's feedback acts on the real
    /// pendulum, and where the cable is not the believed one it may swing less than the model
    /// says, while the law swings more (on seeds 40–99 of the random family, 3 of 60 cases
    /// swung above plain DRC with the nominal target alone, 2 with the ±12 % band). The plan
    /// alone's is taken at its least over `ω (1 ± off_band)` the same way: after an
    /// identification, where the frequency is known to ±2 %, random-130 swung 2.50° against
    /// the plan alone's 2.44° with it at the new frequency only. (Before one, the first law is
    /// held below both over ±8 % by [`TimeLaw::peak_ratio_to_off_and_drc`]; `drc-plus` gives
    /// its first target no `off_band`.) The outcomes returned are the nominal ones.
    pub fn for_model(
        path: &PlannedPath,
        settings: &LawSettings,
        drc: crate::drc::DrcConfig,
        (dt, window): (f64, f64),
        latest: f64,
        (drc_band, off_band): (f64, f64),
    ) -> (Self, Outcome, Outcome) {
        let s = LawSettings { peak_target: None, ..*settings };
        let off = predict_outcome(path, &s, None, dt, window);
        let with_drc = predict_outcome(path, &s, Some(&drc), dt, window);
        let mut swing = off.max_swing.min(with_drc.max_swing);
        for (band, with) in [(drc_band, Some(&drc)), (off_band, None)] {
            for f in [1.0 - band, 1.0 + band].into_iter().filter(|_| band > 0.0) {
                swing = swing.min(predict_outcome(path, &s.faster(f), with, dt, window).max_swing);
            }
        }
        (Self { swing, latest, drc: Some(drc) }, off, with_drc)
    }
}

impl LawSettings {
    pub(crate) fn wn(&self) -> f64 {
        (self.g / self.cable_length).sqrt()
    }

    /// The same settings for a pendulum `f` times as fast: cable length h/f².
    fn faster(&self, f: f64) -> Self {
        Self { cable_length: self.cable_length / (f * f), ..*self }
    }
}

/// Where a (re)plan starts: the path parameter, the swing and the platform as the
/// estimator sees them, and the reference being sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStart {
    /// Path parameter of the reference now (s).
    pub l: f64,
    /// Swing θ (rad) and its rate (rad/s).
    pub theta: Vector2<f64>,
    /// Swing rate (rad/s).
    pub theta_dot: Vector2<f64>,
    /// Platform position (m) and velocity (m/s).
    pub q: Vector2<f64>,
    /// Platform velocity (m/s).
    pub q_dot: Vector2<f64>,
    /// Reference now (m).
    pub r: Vector2<f64>,
    /// Least time (s) the reference must still wait at `l` (the rest of a vertex stop).
    pub hold: f64,
    /// Time since the motion started (s).
    pub elapsed: f64,
}

impl PlanStart {
    /// At rest at the start of `path`.
    pub fn at_rest(path: &PlannedPath) -> Self {
        let q = path.start();
        Self {
            l: 0.0,
            theta: Vector2::zeros(),
            theta_dot: Vector2::zeros(),
            q,
            q_dot: Vector2::zeros(),
            r: q,
            hold: 0.0,
            elapsed: 0.0,
        }
    }

    /// Advance the believed linear model by `dt` with the reference `r` sent (semi-implicit
    /// Euler on the inner loop and the pendulum).
    fn advance(&mut self, r: Vector2<f64>, dt: f64, s: &LawSettings) {
        let w = s.omega;
        let acc = w * w * (r - self.q) - 2.0 * w * self.q_dot;
        self.q_dot += acc * dt;
        self.q += self.q_dot * dt;
        self.theta_dot += (-(s.g / s.cable_length) * self.theta - acc / s.cable_length) * dt;
        self.theta += self.theta_dot * dt;
        self.r = r;
    }

    /// The swing the rest of the motion must cancel, as the running sum it amounts to, per
    /// axis (re, im): `P = −hθ + i(hθ̇ + q̇)/ω` is the free swing (θ = −Re(e^{iωt}P)/h), and the
    /// inner loop turns the reference's future sum `S` into `H(iω)(S + r − q) + iω q̇/(iω + ω_c)²`
    /// for the platform, `H = ω_c²/(iω + ω_c)²`. Zero swing after the motion needs
    /// `S = −[(r − q) + (P + iω q̇/(iω + ω_c)²)/H]`, i.e. the planner cancels the bracket.
    fn equivalent_sum(&self, s: &LawSettings) -> Vector4<f64> {
        let (w, wc, h) = (s.wn(), s.omega, s.cable_length);
        let c = |re: f64, im: f64| nalgebra::Complex::new(re, im);
        let d = c(wc, w) * c(wc, w);
        let hh = c(wc * wc, 0.0) / d;
        let mut out = Vector4::zeros();
        for a in 0..2 {
            let p = c(-h * self.theta[a], (h * self.theta_dot[a] + self.q_dot[a]) / w);
            let lag = c(0.0, w) * self.q_dot[a] / d;
            let z = c(self.r[a] - self.q[a], 0.0) + (p + lag) / hh;
            out[2 * a] = z.re;
            out[2 * a + 1] = z.im;
        }
        out
    }
}

/// What the believed linear model predicts for a whole run of a law that needs no plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Largest swing (rad).
    pub max_swing: f64,
    /// Largest swing in the `window` s after the reference reaches the end (rad).
    pub residual: f64,
    /// When the reference reaches the end (s after the motion start).
    pub completion: f64,
}

/// The run of the plan alone (`off`) or of plain DRC on it (`drc`, eq. 13), from rest, in
/// the believed linear model of `s`, at step `dt`, with the residual taken over `window` s.
///
/// Plain DRC reads the model's swing through `s.sensor`: sampled, late, quantised and
/// noisy, the noise a draw of the model's own ([`MODEL_NOISE_SEED`]). The sensor changes
/// what DRC does: `l̇ ≤ 1` clips the τ̇ that noise asks for on one side only, so on a
/// slow path (small β, a large gain on the noise, eq. 13) noise alone delays the motion,
/// and the quantisation hides swings below half a step. On seeds 0–119 of the random
/// family, with the cable length known, this model puts plain DRC's largest swing within
/// 3.5 % RMS of the simulated run's, where DRC on the model's own swing is 10 % off and
/// above it by more than 2 % in 59 of 120 cases (a law held below it then swings more
/// than the real DRC).
pub fn predict_outcome(
    path: &PlannedPath,
    s: &LawSettings,
    drc: Option<&crate::drc::DrcConfig>,
    dt: f64,
    window: f64,
) -> Outcome {
    let mut model = PlanStart::at_rest(path);
    let mut law = drc.map(|c| crate::drc::Drc::new(*c, 0.0));
    // Only plain DRC reads the sensor; the plan alone does not.
    let mut sensor = drc
        .and(s.sensor)
        .map(|p| crate::sensor::SwingSensor::new(crate::sensor::SensorParams { seed: p.seed ^ MODEL_NOISE_SEED, ..p }));
    let mut seen = Vector2::zeros();
    let (mut max, mut residual, mut completion) = (0.0f64, 0.0f64, None::<f64>);
    // Plain DRC may delay without bound; give up at 4× the plan.
    let n_max = ((4.0 * path.end() + window) / dt).ceil() as usize;
    for k in 0..n_max {
        let t = k as f64 * dt;
        seen = match &mut sensor {
            Some(sn) => sn.update(t, model.theta).map_or(seen, |m| m.theta),
            None => model.theta,
        };
        let l = match &mut law {
            Some(d) => d.step(dt, seen, path).l,
            None => t + dt,
        };
        model.advance(path.position(l), dt, s);
        let swing = model.theta.norm();
        max = max.max(swing);
        if completion.is_none() && l >= path.end() {
            completion = Some(t + dt);
        }
        if let Some(c) = completion {
            if t + dt > c + window {
                break;
            }
            residual = residual.max(swing);
        }
    }
    Outcome { max_swing: max, residual, completion: completion.unwrap_or(f64::INFINITY) }
}

/// What the plan alone and plain DRC do from rest in the believed model at each swing
/// frequency `ω (1 + k band)`, k in `BAND_CHECK_POINTS`: the yardstick
/// [`TimeLaw::beats_off_and_drc`] holds a law to, computed once for all the laws it judges.
#[derive(Debug, Clone)]
pub struct BandOutcomes {
    /// The model at each frequency, with the plan alone's and plain DRC's outcomes there.
    at: Vec<(LawSettings, Outcome, Outcome)>,
}

impl BandOutcomes {
    /// For `path` in the model of `s`, plain DRC's law `drc`, at step `dt` with the residual
    /// over `window` s (as [`predict_outcome`]), over `ω (1 ± band)`.
    pub fn new(
        path: &PlannedPath,
        s: &LawSettings,
        drc: &crate::drc::DrcConfig,
        dt: f64,
        window: f64,
        band: f64,
    ) -> Self {
        let at = BAND_CHECK_POINTS
            .iter()
            .map(|k| {
                let sf = s.faster(1.0 + k * band);
                (sf, predict_outcome(path, &sf, None, dt, window), predict_outcome(path, &sf, Some(drc), dt, window))
            })
            .collect();
        Self { at }
    }
}

/// A solve for a weight, warm-started from dwells `(l, s)` when given.
type PlanFn<'a> = dyn Fn(f64, Option<&[(f64, f64)]>) -> TimeLaw + 'a;

/// A time law `l(ν)` on a clock `ν` (s from the start of the law), sampled every `dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeLaw {
    dt: f64,
    /// `l` at `ν = k dt`; the last entry is `L`.
    l: Vec<f64>,
    /// Swing the believed model predicts at `ν = k dt` (rad), for `k` up to `theta.len()`.
    theta: Vec<Vector2<f64>>,
    /// How far the swing may stray from `theta` at `ν = k dt` (rad), for the frequency
    /// uncertainty given to [`TimeLaw::with_uncertainty`]; empty: not recorded.
    band: Vec<f64>,
    /// The largest of `theta` (rad).
    peak: f64,
    /// Dwells: `(l, seconds)`, sorted by `l`.
    dwells: Vec<(f64, f64)>,
    /// `|V(ω)|` left, relative to the path length (0: the model's swing is cancelled).
    pub residual_ratio: f64,
    /// The swing weight (s/deg²) it was planned with.
    pub swing_weight: f64,
    /// The weight (s/deg² per swing period) of the swing above the peak target it was
    /// planned with ([`PeakTarget`]).
    pub hinge_weight: f64,
}

impl TimeLaw {
    /// Plan the law for the whole of `path`, from rest (see [`LawSettings`]), sampled every
    /// `dt` (s), with its nominal swing recorded for `tail` s past the end.
    ///
    /// With a peak target and plain DRC's law ([`PeakTarget::drc`]), a law that cannot keep
    /// below the target competes with laws that run as plain DRC would up to a splice point
    /// (each interior vertex and a quarter, half and three quarters of the path) and are
    /// planned from the model's state there. A law that leaves no more residual wins over
    /// one that leaves more, then one that ends by the target's `latest`, then one that
    /// swings no more than the target; the shortest of those, or the one that swings least.
    /// The splice points are tried in order, and the first that meets all three ends the
    /// search (each costs a plan: a 17.6 s path took 17 s to plan with all of them).
    pub fn plan(path: &PlannedPath, settings: &LawSettings, dt: f64, tail: f64) -> Self {
        let law = Self::plan_from(path, settings, dt, tail, &PlanStart::at_rest(path));
        let Some(target @ PeakTarget { drc: Some(drc), .. }) = settings.peak_target else { return law };
        let allowed = law.predicted_residual().max(RESIDUAL_TOLERANCE);
        let fits = |l: &TimeLaw| l.duration() <= target.latest + 1e-9 && l.predicted_residual() <= allowed;
        if fits(&law) && law.peak_swing() <= PEAK_MARGIN * target.swing {
            return law;
        }
        // Rank: leaves no more residual, then ends in time, then keeps below the target,
        // then the shorter (below) or the lower peak (above).
        let rank = |l: &TimeLaw| {
            let below = l.peak_swing() <= target.swing;
            let settles = l.predicted_residual() <= allowed;
            ((!settles, !fits(l), !below), if below { l.duration() } else { l.peak_swing() })
        };
        let mut best = law;
        for l_s in Self::splice_points(path) {
            let Some(spliced) = Self::after_drc(path, settings, dt, tail, &drc, l_s) else { continue };
            if rank(&spliced).partial_cmp(&rank(&best)) == Some(std::cmp::Ordering::Less) {
                best = spliced;
            }
            // The earliest splice that meets everything is taken: each costs a plan.
            if rank(&best).0 == (false, false, false) {
                break;
            }
        }
        best
    }

    /// Where no law that cancels the swing ends in time: of the laws from rest that end
    /// by `end` (s after the motion start), the one that leaves the least swing. The
    /// weight on the swing left (`SOFTNESS_PER_RAD2`) is lowered, by bisection in log scale
    /// over `PARTIAL_SOFTNESS_RANGE`, until the dwells it buys fit; each dwell then buys as
    /// much cancellation as it can (a short move cannot cancel within half a period, but a
    /// pause part-way through still takes off part of what it leaves). `None` if even the
    /// least weight does not end by `end`. A law at the full weight that ends in time and
    /// that `accept` takes is returned without the search. The swing on the way weighs
    /// nothing (a mean square would buy dwells of its own), except, with a peak target and
    /// `hinge_weight > 0`, the swing above it, at `hinge_weight` (s/deg² per swing period).
    pub fn plan_by(
        path: &PlannedPath,
        settings: &LawSettings,
        dt: f64,
        tail: f64,
        end: f64,
        hinge_weight: f64,
        accept: &dyn Fn(&TimeLaw) -> bool,
    ) -> Option<Self> {
        let hinged = settings.peak_target.is_some() && hinge_weight > 0.0;
        let peak_target = settings.peak_target.filter(|_| hinged);
        let settings = LawSettings { deadline: None, peak_target, ..*settings };
        let weights = (0.0, if hinged { hinge_weight } else { 0.0 });
        let start = PlanStart::at_rest(path);
        let plan = |scale: f64, warm: Option<&[(f64, f64)]>| {
            let warm = warm.map(|d| (d, false));
            Self::plan_weighted(path, &settings, dt, tail, &start, warm, (weights.0, weights.1, scale))
        };
        let (lo, hi) = PARTIAL_SOFTNESS_RANGE;
        // The full weight first: where its law ends in time (it cancelled, but swung above
        // a target) and `accept` takes it, there is nothing to search.
        let full = plan(hi, None);
        if full.duration() <= end + 1e-9 && accept(&full) {
            return Some(full);
        }
        let least = plan(lo, Some(full.dwells()));
        if least.duration() > end + 1e-9 {
            return None;
        }
        let (mut lo, mut hi, mut best) = (lo.ln(), hi.ln(), least);
        for _ in 0..PARTIAL_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            let law = plan(mid.exp(), Some(best.dwells()));
            if law.duration() <= end + 1e-9 {
                (lo, best) = (mid, law);
            } else {
                hi = mid;
            }
        }
        Some(best)
    }

    /// The largest residual (rad) this law, planned from `start`, leaves in the model of `s`
    /// with the swing frequency anywhere in ω(1 ± rel) (at [`BAND_CHECK_POINTS`]): what a
    /// law that cancels over a band is compared by with one that cancels at ω alone.
    pub fn band_residual_from(&self, path: &PlannedPath, s: &LawSettings, start: &PlanStart, rel: f64) -> f64 {
        let k_end = self.l.len() - 1;
        BAND_CHECK_POINTS
            .iter()
            .map(|&u| {
                let theta = self.predict(path, &s.faster(1.0 + u * rel), start, 0.0, self.theta.len());
                theta.get(k_end..).unwrap_or(&[]).iter().map(|t| t.norm()).fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
    }

    /// Whether this law, planned from rest, swings no more on the way and leaves no more
    /// residual than both the plan alone and plain DRC at each frequency of `band`
    /// ([`BandOutcomes`]): so that a cable off by as much as the band allows does not make
    /// it the worse choice.
    pub fn beats_off_and_drc(&self, path: &PlannedPath, band: &BandOutcomes) -> bool {
        let start = PlanStart::at_rest(path);
        let k_end = self.l.len() - 1;
        let norm = |t: &[Vector2<f64>]| t.iter().map(|t| t.norm()).fold(0.0, f64::max);
        band.at.iter().all(|(sf, off, with_drc)| {
            let theta = self.predict(path, sf, &start, 0.0, self.theta.len());
            let (peak, residual) = (norm(&theta), norm(theta.get(k_end..).unwrap_or(&[])));
            residual <= off.residual.min(with_drc.residual) && peak <= off.max_swing.min(with_drc.max_swing)
        })
    }

    /// The largest ratio, over the frequencies of `band`, of the swing this law (planned
    /// from rest) reaches on the way to the less of what the plan alone and plain DRC reach
    /// there: above 1, a cable off by as much as the band allows would have the law swing
    /// more than one of them on it.
    pub fn peak_ratio_to_off_and_drc(&self, path: &PlannedPath, band: &BandOutcomes) -> f64 {
        let start = PlanStart::at_rest(path);
        band.at
            .iter()
            .map(|(sf, off, with_drc)| {
                let theta = self.predict(path, sf, &start, 0.0, self.theta.len());
                let least = off.max_swing.min(with_drc.max_swing).max(f64::MIN_POSITIVE);
                theta.iter().map(|t| t.norm()).fold(0.0, f64::max) / least
            })
            .fold(0.0, f64::max)
    }

    /// Where a law may hand over from plain DRC's motion to a plan: the interior vertices
    /// and a quarter, half and three quarters of the path.
    fn splice_points(path: &PlannedPath) -> Vec<f64> {
        let end = path.end();
        let mut at: Vec<f64> = SPLICE_FRACTIONS.iter().map(|f| f * end).collect();
        if let PlannedPath::Polyline(p) = path {
            let k = p.knots();
            at.extend(k[1..k.len() - 1].iter().copied());
        }
        at.sort_by(f64::total_cmp);
        at.dedup_by(|a, b| (*a - *b).abs() < DWELL_DL);
        at
    }

    /// The law that runs as plain DRC would in the believed model up to `l_s` (its delay
    /// as dwells on the `DWELL_DL` grid, and the vertex stops), planned from the model's
    /// state there to the end. `None` if DRC never gets to `l_s`.
    fn after_drc(
        path: &PlannedPath,
        settings: &LawSettings,
        dt: f64,
        tail: f64,
        drc: &crate::drc::DrcConfig,
        l_s: f64,
    ) -> Option<Self> {
        // DRC's delay, binned on the grid; speed-ups (negative delay) are carried forward.
        let mut model = PlanStart::at_rest(path);
        let mut law = crate::drc::Drc::new(*drc, 0.0);
        let bins = (l_s / DWELL_DL).ceil() as usize;
        let mut delay = vec![0.0; bins.max(1)];
        let (mut l, mut reached) = (0.0f64, false);
        for _ in 0..((4.0 * path.end()) / dt).ceil() as usize {
            let next = law.step(dt, model.theta, path).l.clamp(l, l + dt).min(l_s);
            let j = ((l / DWELL_DL) as usize).min(delay.len() - 1);
            delay[j] += dt - (next - l);
            l = next;
            model.advance(path.position(l), dt, settings);
            if l >= l_s - 1e-12 {
                reached = true;
                break;
            }
        }
        if !reached {
            return None;
        }
        let mut dwells = Vec::new();
        let mut carry = 0.0;
        for (j, d) in delay.iter().enumerate() {
            carry += d;
            if carry > 1e-6 {
                dwells.push((j as f64 * DWELL_DL, carry));
                carry = 0.0;
            }
        }
        if let PlannedPath::Polyline(p) = path {
            let k = p.knots();
            dwells.extend(k[1..k.len() - 1].iter().filter(|v| **v < l_s).map(|v| (*v, settings.vertex_dwell.max(0.0))));
        }
        // The model's state when that motion reaches l_s, and the plan from there.
        let first = Self::from_dwells(0.0, path.end(), dwells.clone(), dt, 0.0);
        let start = first.state_at(path, settings, first.clock_at(l_s));
        let rest = Self::plan_from(path, settings, dt, tail, &start);
        dwells.retain(|d| d.0 < start.l - 1e-9);
        dwells.extend(rest.dwells().iter().copied());
        let mut law = Self::from_dwells(0.0, path.end(), dwells, dt, rest.residual_ratio).nominal_swing(
            path,
            settings,
            &PlanStart::at_rest(path),
            tail,
        );
        law.swing_weight = rest.swing_weight;
        law.hinge_weight = rest.hinge_weight;
        Some(law)
    }

    /// Plan the rest of `path` from `start`. With a deadline, time
    /// left before it goes to a smaller swing: the swing weight is raised from
    /// `swing_weight` to the largest (up to `MAX_SWING_WEIGHT`) whose law still ends by the
    /// deadline, found by bisection in log scale.
    pub fn plan_from(path: &PlannedPath, settings: &LawSettings, dt: f64, tail: f64, start: &PlanStart) -> Self {
        Self::plan_from_warm(path, settings, dt, tail, start, None)
    }

    /// [`Self::plan_from`], warm-started from `warm` dwells when given.
    fn plan_from_warm(
        path: &PlannedPath,
        settings: &LawSettings,
        dt: f64,
        tail: f64,
        start: &PlanStart,
        warm: Option<&[(f64, f64)]>,
    ) -> Self {
        // A law for a swing weight (mean square) and a hinge weight (above the peak target).
        let weighted = |w: f64, hinge_w: f64, warm: Option<&[(f64, f64)]>| {
            Self::plan_weighted(path, settings, dt, tail, start, warm.map(|d| (d, false)), (w, hinge_w, 1.0))
        };
        // With a peak target the swing weight weighs the swing above it (a hinge) instead
        // of the mean square: below the target, swing costs nothing.
        let hinged = |w: f64, warm: Option<&[(f64, f64)]>| weighted(HINGED_MEAN_SQUARE_WEIGHT, w, warm);
        let plan = |w: f64, warm: Option<&[(f64, f64)]>| {
            if settings.peak_target.is_some() {
                hinged(w, warm)
            } else {
                weighted(w, 0.0, warm)
            }
        };
        let base = plan(settings.swing_weight, warm);
        if let Some(target) = settings.peak_target {
            // The fastest law (no swing weight) may still keep below the target by the
            // deadline where the base does not.
            let fastest = plan(0.0, Some(base.dwells()));
            return Self::plan_for_peak(fastest, base, settings, start, target, &hinged);
        }
        let Some(deadline) = settings.deadline else { return base };
        let available = deadline - start.elapsed;
        if base.duration() > available || settings.swing_weight >= MAX_SWING_WEIGHT {
            return base;
        }
        // A heavier swing weight buys less swing on the way, never more at the end: a law
        // whose predicted residual exceeds the base's (or the tolerance) does not count.
        let allowed = base.predicted_residual().max(RESIDUAL_TOLERANCE);
        let fits = |law: &TimeLaw| law.duration() <= available && law.predicted_residual() <= allowed;
        let heavy = plan(MAX_SWING_WEIGHT, Some(base.dwells()));
        if fits(&heavy) {
            return heavy;
        }
        let (mut lo, mut hi, mut best) =
            (settings.swing_weight.max(MIN_SWING_WEIGHT).ln(), MAX_SWING_WEIGHT.ln(), base);
        for _ in 0..WEIGHT_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            let law = plan(mid.exp(), Some(best.dwells()));
            if fits(&law) {
                (lo, best) = (mid, law);
            } else {
                hi = mid;
            }
        }
        best
    }

    /// The law for a peak target: the swing weight is raised by continuation (each solve
    /// warm-started from the last, so the solver stays near `V = 0`) from `base`'s. Of the
    /// laws that leave no more residual than the tolerance (or `base`), the first wins that
    /// keeps below the margin's bound by the deadline, else below the target itself by the
    /// deadline, else the same two by `latest`; otherwise the lowest peak that ends by
    /// `latest`; otherwise `base`.
    fn plan_for_peak(
        fastest: TimeLaw,
        base: TimeLaw,
        settings: &LawSettings,
        start: &PlanStart,
        target: PeakTarget,
        plan: &PlanFn,
    ) -> Self {
        let bound = PEAK_MARGIN * target.swing;
        let allowed = base.predicted_residual().max(RESIDUAL_TOLERANCE);
        let latest = target.latest - start.elapsed;
        let deadline = settings.deadline.map_or(latest, |d| (d - start.elapsed).min(latest));
        let fits = |law: &TimeLaw, by: f64| law.duration() <= by + 1e-9 && law.predicted_residual() <= allowed;
        if fits(&base, deadline) && base.peak_swing() <= bound {
            return base;
        }
        let mut laws = vec![fastest, base];
        let mut w = settings.swing_weight.max(MIN_SWING_WEIGHT);
        while w < MAX_PEAK_WEIGHT {
            w = (w * PEAK_WEIGHT_STEP).min(MAX_PEAK_WEIGHT);
            let law = plan(w, Some(laws[laws.len() - 1].dwells()));
            let (done, late) = (law.peak_swing() <= bound, law.duration() > latest);
            laws.push(law);
            if done || late {
                break;
            }
        }
        let below = |by: f64, swing: f64| laws.iter().position(|l| fits(l, by) && l.peak_swing() <= swing);
        let first =
            below(deadline, bound).or_else(|| below(deadline, target.swing)).or_else(|| below(latest, target.swing));
        if let Some(k) = first {
            return laws.swap_remove(k);
        }
        let lowest = (0..laws.len())
            .filter(|&k| fits(&laws[k], latest))
            .min_by(|&a, &b| laws[a].peak_swing().total_cmp(&laws[b].peak_swing()));
        laws.swap_remove(lowest.unwrap_or(1))
    }

    /// Replan the rest of this law from `start` (its clock at `nu`). `quick`: one
    /// warm-started solve of at most `REPLAN_ITERATIONS` steps with the swing weight this
    /// law was planned with, keeping the old rest if that cancels better (a few ms, for
    /// small corrections). Otherwise (a new swing frequency) as a new plan warm-started from
    /// the old rest, the deadline's weight search included (tens of ms).
    pub fn replan(
        &self,
        path: &PlannedPath,
        settings: &LawSettings,
        tail: f64,
        start: &PlanStart,
        nu: f64,
        quick: bool,
    ) -> Self {
        let rest = self.remaining_dwells(nu);
        if quick {
            Self::plan_weighted(
                path,
                settings,
                self.dt,
                tail,
                start,
                Some((&rest, true)),
                (self.swing_weight, self.hinge_weight, 1.0),
            )
        } else {
            Self::plan_from_warm(path, settings, self.dt, tail, start, Some(&rest))
        }
    }

    fn plan_weighted(
        path: &PlannedPath,
        settings: &LawSettings,
        dt: f64,
        tail: f64,
        start: &PlanStart,
        warm: Option<(&[(f64, f64)], bool)>,
        (swing_weight, hinge_weight, softness_scale): (f64, f64, f64),
    ) -> Self {
        let wn = settings.wn();
        let l0 = start.l.clamp(0.0, path.end());
        // Dwell candidates: now, the grid after now, and the vertices after now.
        let mut candidates: Vec<(f64, f64)> = vec![(l0, start.hold.max(0.0))];
        candidates.extend(
            (1..)
                .map(|j| (j as f64 * DWELL_DL, 0.0))
                .skip_while(|p| p.0 <= l0 + 1e-9)
                .take_while(|p| p.0 < path.end() - 0.5 * DWELL_DL),
        );
        if let PlannedPath::Polyline(p) = path {
            let k = p.knots();
            candidates.extend(
                k[1..k.len() - 1].iter().filter(|v| **v > l0 + 1e-9).map(|v| (*v, settings.vertex_dwell.max(0.0))),
            );
        }
        // The final approach at reduced speed: the platform lags the reference by 2v/ω_c,
        // and arriving at full speed would leave that lag over h as swing when l reaches L
        // (the residual counts from then). Once the reference stops, the lag decays as
        // (1 + k) e^{−k} after k/ω_c: the approach lasts the least such k (2 to 8) that
        // takes it below APPROACH_LAG_SWING, with fixed waits spread over it.
        if settings.approach_speed > 0.0 && settings.approach_speed < 1.0 {
            let v_end = path.beta(path.end() - 1e-9).norm();
            let lag_swing = 2.0 * v_end / settings.omega / settings.cable_length;
            let k = (0..=(2.0 * MAX_APPROACH_TIME_CONSTANTS) as usize)
                .map(|i| 0.5 * i as f64)
                .find(|k| lag_swing * (1.0 + k) * (-k).exp() <= APPROACH_LAG_SWING)
                .unwrap_or(MAX_APPROACH_TIME_CONSTANTS);
            let time = k.max(APPROACH_TIME_CONSTANTS) / settings.omega;
            let len = time * settings.approach_speed;
            let from = path.end() - len;
            candidates.retain(|c| c.0 < from || c.0 == l0);
            let n = APPROACH_STEPS;
            let wait = (time - len) / n as f64;
            candidates.extend((0..n).map(|i| (from + len * i as f64 / n as f64, wait)).filter(|c| c.0 > l0 + 1e-9));
        }
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (at, lower): (Vec<f64>, Vec<f64>) = candidates.into_iter().unzip();
        let cells = Cells::new(path, l0, &at);
        let at_freq = |f: f64| {
            // The same start seen by a pendulum f times as fast (cable length h/f²).
            let s = settings.faster(f);
            (wn * f, start.equivalent_sum(&s) / cells.scale)
        };
        let robust = if settings.robustness > 0.0 {
            vec![at_freq(1.0 - settings.robustness), at_freq(1.0 + settings.robustness)]
        } else {
            Vec::new()
        };
        // The envelope |P| · scale / h is the swing amplitude (rad); the weight is per deg².
        let weight =
            swing_weight * (cells.scale / settings.cable_length).powi(2) * (180.0 / std::f64::consts::PI).powi(2);
        let softness = softness_scale * SOFTNESS_PER_RAD2 * (cells.scale / settings.cable_length).powi(2);
        // The envelope's hinge, in units of the scaled sums (amplitude × h / scale).
        let hinge = settings.peak_target.map_or(0.0, |t| PEAK_MARGIN * t.swing * settings.cable_length / cells.scale);
        let per_deg2 = (cells.scale / settings.cable_length).powi(2) * (180.0 / std::f64::consts::PI).powi(2);
        let problem = Problem {
            cells: &cells,
            at: &at,
            lower: &lower,
            nominal: at_freq(1.0),
            robust,
            weight,
            softness,
            hinge_weight: if hinge > 0.0 { hinge_weight * per_deg2 } else { 0.0 },
            hinge,
            bases: RefCell::default(),
        };
        let quick = warm.is_some_and(|w| w.1);
        let warm_start: Option<Vec<f64>> = warm.map(|(w, _)| {
            // Each old dwell goes to the nearest candidate at or after it.
            let mut d = lower.clone();
            for (p, secs) in w.iter().filter(|(p, _)| *p >= l0 - 1e-9) {
                if let Some(j) = at.iter().position(|a| *a >= p - 1e-9) {
                    d[j] = d[j].max(*secs);
                }
            }
            d
        });
        // Candidates compete on the merit the solver minimises: dwell + weighted envelope +
        // μ|V|²/2. A warm start that leaves more than 0.05° of swing gets fresh starts too.
        let mut best: Option<(f64, Vec<f64>, f64)> = None;
        let consider = |best: &mut Option<(f64, Vec<f64>, f64)>, dwell: Vec<f64>| {
            let ev = problem.evaluate(&dwell);
            let ratio = ev.v.norm();
            let merit = dwell.iter().sum::<f64>() + ev.envelope + 0.5 * softness * ev.v.norm_squared();
            if best.as_ref().is_none_or(|b| merit < b.0) {
                *best = Some((merit, dwell, ratio));
            }
        };
        let left_rad = |ratio: f64| ratio * cells.scale / settings.cable_length;
        if let Some(w) = warm_start {
            consider(&mut best, w.clone());
            let sol = problem.solve(w, 0.05, if quick { REPLAN_ITERATIONS } else { 600 });
            consider(&mut best, sol);
        }
        if !quick && best.as_ref().is_none_or(|b| left_rad(b.2) > 0.05f64.to_radians()) {
            for (start, rho) in [(0.005, 0.05), (0.002, 0.02), (0.01, 0.1)] {
                consider(&mut best, problem.solve(lower.iter().map(|lo| lo + start).collect(), rho, 600));
            }
        }
        let (_, dwell, ratio) = best.unwrap_or_else(|| (0.0, lower.clone(), 1.0));
        let dwells: Vec<(f64, f64)> =
            at.iter().zip(&dwell).filter(|(_, d)| **d > 1e-6).map(|(p, d)| (*p, *d)).collect();
        let mut law = Self::from_dwells(l0, path.end(), dwells, dt, ratio).nominal_swing(path, settings, start, tail);
        law.swing_weight = swing_weight;
        law.hinge_weight = hinge_weight;
        law
    }

    /// The law that runs from `l0` to `l_end` at full speed with the given dwells `(l, s)`.
    pub fn from_dwells(l0: f64, l_end: f64, mut dwells: Vec<(f64, f64)>, dt: f64, residual_ratio: f64) -> Self {
        dwells.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total: f64 = dwells.iter().map(|d| d.1).sum();
        let n = ((l_end - l0 + total) / dt).ceil().max(0.0) as usize;
        let l = (0..=n)
            .map(|k| {
                let nu = k as f64 * dt;
                // Walk the dwells: before each one l runs with ν, during it l waits.
                let mut shift = 0.0;
                for (p, d) in &dwells {
                    if l0 + nu - shift <= *p {
                        break;
                    }
                    if l0 + nu - shift < p + d {
                        return *p;
                    }
                    shift += d;
                }
                (l0 + nu - shift).min(l_end)
            })
            .collect();
        Self {
            dt,
            l,
            theta: Vec::new(),
            band: Vec::new(),
            peak: 0.0,
            dwells,
            residual_ratio,
            swing_weight: 0.0,
            hinge_weight: 0.0,
        }
    }

    /// The believed model's state at clock time `nu` under this law from rest: where a
    /// (re)plan at `nu` would start.
    fn state_at(&self, path: &PlannedPath, s: &LawSettings, nu: f64) -> PlanStart {
        let n = (nu / self.dt).round() as usize;
        let mut st = PlanStart::at_rest(path);
        for k in 0..n {
            st.advance(path.position(self.l_at((k + 1) as f64 * self.dt)), self.dt, s);
        }
        PlanStart { l: self.l_at(n as f64 * self.dt), elapsed: nu, ..st }
    }

    /// The step (s) the law is sampled at.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Clock time (s) at which the law reaches `L`.
    pub fn duration(&self) -> f64 {
        (self.l.len() - 1) as f64 * self.dt
    }

    /// Total delay the law adds (s).
    pub fn added_delay(&self) -> f64 {
        self.dwells.iter().map(|d| d.1).sum()
    }

    /// The dwells still ahead at clock time `ν`: the rest of one in progress, and the later ones.
    pub fn remaining_dwells(&self, nu: f64) -> Vec<(f64, f64)> {
        let l_now = self.l_at(nu);
        let (k, _) = self.index(nu);
        let mut out = Vec::new();
        if self.speed_at(nu) == 0.0 && k + 1 < self.l.len() {
            let left = self.l[k..].iter().take_while(|l| **l == l_now).count();
            out.push((l_now, (left as f64 * self.dt - (nu - k as f64 * self.dt)).max(0.0)));
        }
        out.extend(self.dwells.iter().filter(|d| d.0 > l_now + 1e-12).copied());
        out
    }

    /// The dwells `(l, seconds)`.
    pub fn dwells(&self) -> &[(f64, f64)] {
        &self.dwells
    }

    fn index(&self, nu: f64) -> (usize, f64) {
        let x = (nu / self.dt).max(0.0);
        let k = x.floor() as usize;
        (k, x - k as f64)
    }

    /// `l(ν)`; `L` after the end.
    pub fn l_at(&self, nu: f64) -> f64 {
        let (k, f) = self.index(nu);
        match (self.l.get(k), self.l.get(k + 1)) {
            (Some(a), Some(b)) => a + (b - a) * f,
            _ => self.l[self.l.len() - 1],
        }
    }

    /// The first clock time at which the law reaches `l` (its duration if never).
    pub fn clock_at(&self, l: f64) -> f64 {
        match self.l.iter().position(|v| *v >= l - 1e-12) {
            Some(k) => k as f64 * self.dt,
            None => self.duration(),
        }
    }

    /// `dl/dν` ∈ [0, 1]; 0 after the end.
    pub fn speed_at(&self, nu: f64) -> f64 {
        let (k, _) = self.index(nu);
        match (self.l.get(k), self.l.get(k + 1)) {
            (Some(a), Some(b)) => (b - a) / self.dt,
            _ => 0.0,
        }
    }

    /// Record the swing the believed linear model predicts under the law from `start`, for
    /// `tail` s past its end (semi-implicit Euler at the law's step).
    fn nominal_swing(mut self, path: &PlannedPath, s: &LawSettings, start: &PlanStart, tail: f64) -> Self {
        let n = self.l.len() + (tail / self.dt).ceil() as usize;
        self.theta = self.predict(path, s, start, 0.0, n);
        self.peak = self.theta.iter().map(|t| t.norm()).fold(0.0, f64::max);
        self.band.clear();
        self
    }

    /// The swing the linear model of `s` predicts under the law from `start` at clock time
    /// `nu`, `n` steps.
    fn predict(&self, path: &PlannedPath, s: &LawSettings, start: &PlanStart, nu: f64, n: usize) -> Vec<Vector2<f64>> {
        let mut model = *start;
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            out.push(model.theta);
            model.advance(path.position(self.l_at(nu + (k + 1) as f64 * self.dt)), self.dt, s);
        }
        out
    }

    /// Record how far the swing may stray from the prediction under this law when the swing
    /// frequency is anywhere within `ω (1 ± rel)`: per step, the larger distance of the
    /// swings predicted at the two ends of that band from the nominal one. `start` and `s`
    /// must be those the law was planned from.
    pub fn with_uncertainty(mut self, path: &PlannedPath, s: &LawSettings, start: &PlanStart, rel: f64) -> Self {
        let n = self.theta.len();
        let at = |f: f64| {
            let sf = s.faster(f);
            self.predict(path, &sf, start, 0.0, n)
        };
        let (lo, hi) = (at(1.0 - rel), at(1.0 + rel));
        self.band = (0..n).map(|k| (lo[k] - self.theta[k]).norm().max((hi[k] - self.theta[k]).norm())).collect();
        self
    }

    /// How far (rad) the swing may stray from [`Self::theta_at`] at clock time `ν` (see
    /// [`Self::with_uncertainty`]); infinite where nothing was recorded.
    pub fn band_at(&self, nu: f64) -> f64 {
        let (k, _) = self.index(nu);
        self.band.get(k).copied().unwrap_or(f64::INFINITY)
    }

    /// The largest swing (rad) the law predicts.
    pub fn peak_swing(&self) -> f64 {
        self.peak
    }

    /// The largest swing (rad) the law predicts from clock time `nu` on.
    pub fn peak_from(&self, nu: f64) -> f64 {
        let (k, _) = self.index(nu);
        self.theta.get(k..).unwrap_or(&[]).iter().map(|t| t.norm()).fold(0.0, f64::max)
    }

    /// The largest swing (rad) the law predicts from the moment `l` reaches `L` to the end
    /// of its record: DESIGN.md's residual, in the believed model. This counts the swing
    /// while the platform still catches up with the reference, which `V(ω) = 0` does not.
    pub fn predicted_residual(&self) -> f64 {
        let k0 = self.l.len() - 1;
        self.theta.get(k0..).unwrap_or(&[]).iter().map(|t| t.norm()).fold(0.0, f64::max)
    }

    /// The residual (rad) the rest of this law, from clock time `nu` on, leaves in the model
    /// of `s` from `start`: the largest swing over the tail recorded past the law's end, as
    /// [`Self::predicted_residual`] takes it. A replan reports it for the law it replaces, so
    /// that a state that drifted out of reach of the law shows (`PlusEvent::Replanned`).
    pub fn residual_from(&self, path: &PlannedPath, s: &LawSettings, start: &PlanStart, nu: f64) -> f64 {
        let tail = self.theta.len().saturating_sub(self.l.len() - 1);
        let k_end = ((self.duration() - nu) / self.dt).ceil().max(0.0) as usize;
        let theta = self.predict(path, s, start, nu, k_end + tail);
        theta[k_end..].iter().map(|t| t.norm()).fold(0.0, f64::max)
    }

    /// The predicted swing at clock time `ν` (rad); zero past what was recorded.
    pub fn theta_at(&self, nu: f64) -> Vector2<f64> {
        let (k, f) = self.index(nu);
        match (self.theta.get(k), self.theta.get(k + 1)) {
            (Some(a), Some(b)) => a + (b - a) * f,
            _ => Vector2::zeros(),
        }
    }
}

/// The fine grid: displacement `b_k` of each cell and its midpoint.
struct Cells {
    l0: f64,
    b: Vec<Vector2<f64>>,
    mid: Vec<f64>,
    scale: f64,
    /// The grid's step before the splits (s): the weight of one cell in the envelope.
    dl: f64,
    /// The per-cell buffers [`Problem::sums`] fills at every evaluation, kept between them:
    /// allocated afresh, a long path's (megabytes) came back from the kernel page by page
    /// each time, a tenth of a plan's time in page faults.
    scratch: RefCell<CellScratch>,
}

/// One entry per cell: the terms of the sum, the running sums `P_k` and their norms.
#[derive(Default)]
struct CellScratch {
    terms: Vec<Vector4<f64>>,
    partial: Vec<Vector4<f64>>,
    partial_norm: Vec<f64>,
}

impl Cells {
    /// Cells over `[l0, L]`, about `FINE_DL` long and split at every dwell point in
    /// `breaks`, so that a dwell delays whole cells: a dwell inside a cell would delay part
    /// of it in the law and all or none of it in the sums, an error of up to a cell's
    /// displacement per dwell. `mid` are path parameters, `scale` the whole path's length.
    fn new(path: &PlannedPath, l0: f64, breaks: &[f64]) -> Self {
        let len = (path.end() - l0).max(0.0);
        let n = (len / FINE_DL).ceil().max(1.0) as usize;
        let mut edges: Vec<f64> = (0..=n).map(|k| l0 + len * k as f64 / n as f64).collect();
        edges.extend(breaks.iter().copied().filter(|b| *b > l0 && *b < l0 + len));
        edges.sort_by(f64::total_cmp);
        edges.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        let b: Vec<Vector2<f64>> = edges.windows(2).map(|w| path.position(w[1]) - path.position(w[0])).collect();
        let mid = edges.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
        let m = 512;
        let scale = (0..m)
            .map(|k| {
                (path.position(path.end() * (k + 1) as f64 / m as f64)
                    - path.position(path.end() * k as f64 / m as f64))
                .norm()
            })
            .sum::<f64>()
            .max(1e-12);
        Self { l0, b, mid, scale, dl: len / n as f64, scratch: RefCell::default() }
    }
}

/// What the solver needs at one set of dwells: `V(ω)` as (re x, im x, re y, im y), scaled by
/// the path length; its Jacobian (one column per candidate); the swing envelope penalty
/// `E = mean_k |P_k|²` of the running sums `P_k` (the envelope of the swing the law leaves
/// at cell k is `|P_k| · scale / h`) and its gradient.
struct Eval {
    v: DVector<f64>,
    /// ∂V/∂δ: one column per candidate (one matrix, so that the solver's sums over the
    /// candidates allocate nothing).
    jac: DMatrix<f64>,
    envelope: f64,
    envelope_grad: Vec<f64>,
}

/// One frequency's sums: `V` (re x, im x, re y, im y), its Jacobian per candidate, and the
/// envelope with its gradient.
struct Sums {
    v: Vector4<f64>,
    jac: Vec<Vector4<f64>>,
    envelope: f64,
    envelope_grad: Vec<f64>,
}

/// One frequency's sums with no dwell: each cell's term `b_k e^{−iω(mid_k − l0)}` (scaled),
/// and their sums over the runs of cells between candidates (`runs[j]`: the cells after `j`
/// candidates). A dwell only turns the terms after it, by `e^{−iωδ}`: with these, an
/// evaluation takes one sine and cosine per candidate instead of one per cell (the phases
/// were a quarter of drc-plus's time), and the frequencies without an envelope need only
/// the runs.
struct Basis {
    wn: f64,
    terms: Vec<Vector4<f64>>,
    /// Each cell's run: how many candidates lie at or before its midpoint.
    run: Vec<usize>,
    runs: Vec<Vector4<f64>>,
}

/// `z` (re x, im x, re y, im y) turned by `e^{iφ}`, given `(sin φ, cos φ)`.
fn turned(z: &Vector4<f64>, (s, c): (f64, f64)) -> Vector4<f64> {
    Vector4::new(z[0] * c - z[1] * s, z[0] * s + z[1] * c, z[2] * c - z[3] * s, z[2] * s + z[3] * c)
}

/// One planning problem: cells, dwell candidates with their lower bounds, the envelope
/// weight, and the frequencies with the sum `p0` the law must cancel besides its own at
/// each (scaled by the path length). The envelope is taken at `nominal`; `V = 0` is asked at
/// `nominal`, or, when `robust` is not empty, at each of those instead.
struct Problem<'a> {
    cells: &'a Cells,
    at: &'a [f64],
    lower: &'a [f64],
    nominal: (f64, Vector4<f64>),
    robust: Vec<(f64, Vector4<f64>)>,
    weight: f64,
    /// μ of `|V|²/2` (V scaled by the path length), from [`SOFTNESS_PER_RAD2`].
    softness: f64,
    /// Weight of the hinge penalty, per deg² of excess per swing period.
    hinge_weight: f64,
    /// The hinge (scaled sums): only the envelope above it counts in that penalty.
    hinge: f64,
    /// Per frequency, the sums' part that does not depend on the dwells ([`Problem::basis`]).
    bases: RefCell<Vec<Basis>>,
}

impl Problem<'_> {
    fn evaluate(&self, dwell: &[f64]) -> Eval {
        let nominal = self.sums(self.nominal.0, self.nominal.1, dwell, true);
        // Only V and its Jacobian are read at the robust frequencies: no envelope there.
        let parts: Vec<Sums> = self.robust.iter().map(|(w, p0)| self.sums(*w, *p0, dwell, false)).collect();
        let parts = if parts.is_empty() { std::slice::from_ref(&nominal) } else { &parts[..] };
        let rows = 4 * parts.len();
        let v = DVector::from_iterator(rows, parts.iter().flat_map(|p| p.v.iter().copied()));
        let jac = DMatrix::from_fn(rows, dwell.len(), |r, j| parts[r / 4].jac[j][r % 4]);
        Eval { v, jac, envelope: nominal.envelope, envelope_grad: nominal.envelope_grad }
    }

    /// The dwell-free part of the sums at ω = `wn`, computed at the first evaluation there.
    fn basis(&self, wn: f64) -> Ref<'_, Basis> {
        let found = self.bases.borrow().iter().position(|b| b.wn.to_bits() == wn.to_bits());
        let i = found.unwrap_or_else(|| {
            let (cells, candidates) = (self.cells, self.at);
            let mut runs = vec![Vector4::zeros(); candidates.len() + 1];
            let mut j = 0usize;
            let (terms, run) = cells
                .b
                .iter()
                .zip(&cells.mid)
                .map(|(b, mid)| {
                    while j < candidates.len() && candidates[j] <= *mid {
                        j += 1;
                    }
                    let (s, c) = (-wn * (mid - cells.l0)).sin_cos();
                    let t = Vector4::new(b.x * c, b.x * s, b.y * c, b.y * s) / cells.scale;
                    runs[j] += t;
                    (t, j)
                })
                .unzip();
            let mut bases = self.bases.borrow_mut();
            bases.push(Basis { wn, terms, run, runs });
            bases.len() - 1
        });
        Ref::map(self.bases.borrow(), |b| &b[i])
    }

    /// The sums at ω = `wn`; the envelope and its gradient only `with_envelope` (else 0 and
    /// empty, and `V` with its Jacobian come from the runs of the basis alone: one step per
    /// candidate, not per cell).
    fn sums(&self, wn: f64, p0: Vector4<f64>, dwell: &[f64], with_envelope: bool) -> Sums {
        let (cells, candidates) = (self.cells, self.at);
        let m = candidates.len();
        let n = cells.b.len();
        let basis = self.basis(wn);
        // e^{−iω D_j} as (sin, cos), D_j the dwell before run j: run 0 is not turned.
        let mut shift = 0.0;
        let rotor: Vec<(f64, f64)> = std::iter::once((0.0, 1.0))
            .chain(dwell.iter().map(|d| {
                shift += d;
                (-wn * shift).sin_cos()
            }))
            .collect();
        // −iω z as a real pair: (re, im) → (ω im, −ω re).
        let rot = |z: Vector4<f64>| Vector4::new(z[1], -z[0], z[3], -z[2]) * wn;
        let mut jac = vec![Vector4::zeros(); m];
        if !with_envelope {
            // V and ∂V/∂δ_j (−iω times the sum after candidate j) from the runs alone.
            let mut suffix = Vector4::zeros();
            for j in (0..m).rev() {
                suffix += turned(&basis.runs[j + 1], rotor[j + 1]);
                jac[j] = rot(suffix);
            }
            let v = p0 + turned(&basis.runs[0], rotor[0]) + suffix;
            return Sums { v, jac, envelope: 0.0, envelope_grad: Vec::new() };
        }
        let mut scratch = cells.scratch.borrow_mut();
        let CellScratch { terms, partial, partial_norm } = &mut *scratch;
        terms.clear();
        terms.extend(basis.terms.iter().zip(&basis.run).map(|(t, j)| turned(t, rotor[*j])));
        // Running sums P_k, and suffix sums of the terms and of P.
        partial.clear();
        let mut acc = p0;
        for t in terms.iter() {
            acc += t;
            partial.push(acc);
        }
        let v = acc;
        {
            let mut suffix_t = Vector4::zeros();
            let mut k = n;
            for jj in (0..m).rev() {
                while k > 0 && cells.mid[k - 1] >= candidates[jj] {
                    k -= 1;
                    suffix_t += terms[k];
                }
                jac[jj] = rot(suffix_t);
            }
        }
        // The swing also persists through a dwell: dwell j counts as δ_j / dl cells at the sum
        // Q_j reached before it.
        let dl = cells.dl;
        let before: Vec<Vector4<f64>> = {
            let mut k = 0;
            candidates
                .iter()
                .map(|c| {
                    while k < n && cells.mid[k] < *c {
                        k += 1;
                    }
                    if k > 0 {
                        partial[k - 1]
                    } else {
                        p0
                    }
                })
                .collect()
        };
        // The envelope penalty E(c) of the sums, with its gradient: the mean of f(P) =
        // (|P| − c)₊² over the motion (c = 0: the mean square), or with `per_period` their
        // sum per swing period, so that a short excess (a corner) weighs as much on a long
        // path. ∇f = g(P) P with g = 2 (1 − c/|P|)₊. dP_i/dδ_j = −iω (P_i − Q_j) for every
        // sum after dwell j, so d Σ f(P_i)/dδ_j = Q_j · rot(Σ_i g_i P_i); a mean's
        // denominator grows by 1/dl.
        // |P| once for both penalties (the norms took a tenth of a plan's time).
        partial_norm.clear();
        partial_norm.extend(partial.iter().map(|p| p.norm()));
        let (partial, partial_norm) = (&partial[..], &partial_norm[..]);
        let before_norm: Vec<f64> = before.iter().map(|q| q.norm()).collect();
        let penalty = |c: f64, per_period: bool| -> (f64, Vec<f64>) {
            let (weight_sum, growing) = if per_period {
                (std::f64::consts::TAU / wn / dl, 0.0)
            } else {
                (n as f64 + dwell.iter().sum::<f64>() / dl, 1.0)
            };
            // f and g of |P|.
            let f = |norm: f64| {
                let e = (norm - c).max(0.0);
                e * e
            };
            let g = |norm: f64| if c == 0.0 { 2.0 } else { 2.0 * (1.0 - c / norm.max(1e-300)).max(0.0) };
            let e = (partial_norm.iter().map(|p| f(*p)).sum::<f64>()
                + before_norm.iter().zip(dwell).map(|(q, d)| f(*q) * d / dl).sum::<f64>())
                / weight_sum;
            let mut grad = vec![0.0; m];
            let mut suffix_p = Vector4::zeros();
            let mut k = n;
            for jj in (0..m).rev() {
                while k > 0 && cells.mid[k - 1] >= candidates[jj] {
                    k -= 1;
                    suffix_p += partial[k] * g(partial_norm[k]);
                }
                let (q, q_norm) = (before[jj], before_norm[jj]);
                grad[jj] = (q.dot(&rot(suffix_p)) + f(q_norm) / dl - growing * e / dl) / weight_sum;
                suffix_p += q * (g(q_norm) * dwell[jj] / dl);
            }
            (e, grad)
        };
        // The weighted mean square, plus the weighted hinge above `hinge`.
        let (e_ms, g_ms) = penalty(0.0, false);
        let mut envelope = self.weight * e_ms;
        let mut envelope_grad: Vec<f64> = g_ms.iter().map(|g| self.weight * g).collect();
        if self.hinge_weight > 0.0 {
            let (e_h, g_h) = penalty(self.hinge, true);
            envelope += self.hinge_weight * e_h;
            envelope_grad.iter_mut().zip(&g_h).for_each(|(g, h)| *g += self.hinge_weight * h);
        }
        Sums { v, jac, envelope, envelope_grad }
    }

    /// Proximal SQP. Each step minimises `cᵀΔ + |Δ|² / (2ρ)` subject to `V + J Δ = 0` over the
    /// dwells not held at their lower bounds, with `c = 1 + w ∇E` the linearised cost, then projects onto
    /// `δ ≥ lower`. Steps are cut to at most `MAX_STEP` seconds in total, where the phase
    /// `ω D` is still close to linear. Returns the dwells and `|V|`.
    fn solve(&self, mut dwell: Vec<f64>, rho: f64, iterations: usize) -> Vec<f64> {
        const MAX_STEP: f64 = 0.05;
        const TRUST_SHRINKS: usize = 3;
        let (lower, softness) = (self.lower, self.softness);
        let m = dwell.len();
        // Stop once the merit (cost + μ|V|²/2) has not improved by 0.1 ms in 30 steps.
        let (mut best_merit, mut since) = (f64::INFINITY, 0);
        for _ in 0..iterations {
            let ev = self.evaluate(&dwell);
            let merit = dwell.iter().sum::<f64>() + ev.envelope + 0.5 * softness * ev.v.norm_squared();
            if merit < best_merit - 1e-4 {
                (best_merit, since) = (merit, 0);
            } else {
                since += 1;
                if since >= 30 {
                    break;
                }
            }
            let cost: Vec<f64> = ev.envelope_grad.iter().map(|g| 1.0 + g).collect();
            // J_F J_Fᵀ and J_F c_F over the free dwells. With every dwell free (each try's
            // first pass) they do not depend on ρ: computed once for all the trust tries.
            let normal = |free: &[bool]| {
                let rows = ev.v.len();
                let mut jjt = DMatrix::zeros(rows, rows);
                let mut jc = DVector::zeros(rows);
                for j in (0..m).filter(|&j| free[j]) {
                    let col = ev.jac.column(j);
                    jjt.ger(1.0, &col, &col, 1.0);
                    jc.axpy(cost[j], &col, 1.0);
                }
                (jjt, jc)
            };
            let all_free = normal(&vec![true; m]);
            let step_for = |rho: f64| -> Vec<f64> {
                let mut free = vec![true; m];
                let mut step = vec![0.0; m];
                for pass in 0..8 {
                    let rows = ev.v.len();
                    let (jjt, jc) = if pass == 0 { all_free.clone() } else { normal(&free) };
                    // Δ_j = −ρ (c_j + J_jᵀ ν), with ν from (ρ J_F J_Fᵀ + I/μ) ν = V − ρ J_F c_F:
                    // the step of cᵀΔ + |Δ|²/2ρ + μ|V + JΔ|²/2.
                    let Some(inv) = (jjt * rho + DMatrix::identity(rows, rows) / softness).try_inverse() else {
                        break;
                    };
                    let nu = inv * (&ev.v - jc * rho);
                    let mut changed = false;
                    for j in 0..m {
                        step[j] = if free[j] { -rho * (cost[j] + ev.jac.column(j).dot(&nu)) } else { 0.0 };
                        // A dwell at its lower bound that would go below stays there.
                        if free[j] && dwell[j] <= lower[j] && step[j] < 0.0 {
                            free[j] = false;
                            step[j] = 0.0;
                            changed = true;
                        }
                    }
                    if !changed {
                        break;
                    }
                }
                step
            };
            // A step too long for the linearisation shrinks ρ (the cost's share) first, so
            // that the correction of V is kept whole: cutting the whole step instead lets
            // a heavy swing weight walk the dwells off V = 0.
            let size_of = |step: &[f64]| step.iter().map(|s| s.abs()).sum::<f64>();
            let mut r = rho;
            let mut step = step_for(r);
            for _ in 0..TRUST_SHRINKS {
                let size = size_of(&step);
                if size <= MAX_STEP {
                    break;
                }
                r *= MAX_STEP / size;
                step = step_for(r);
            }
            let size: f64 = step.iter().map(|s| s.abs()).sum();
            let scale = if size > MAX_STEP { MAX_STEP / size } else { 1.0 };
            for j in 0..m {
                dwell[j] = (dwell[j] + scale * step[j]).max(lower[j]);
            }
            if size < 1e-7 {
                break;
            }
        }
        dwell
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::{FigureEight, Polyline};

    fn settings(h: f64) -> LawSettings {
        LawSettings {
            cable_length: h,
            g: 9.81,
            omega: 40.0,
            swing_weight: 0.1,
            vertex_dwell: 0.05,
            approach_speed: 0.5,
            deadline: None,
            robustness: 0.0,
            peak_target: None,
            sensor: None,
        }
    }

    fn paths() -> [PlannedPath; 2] {
        [PlannedPath::Polyline(Polyline::test1()), PlannedPath::FigureEight(FigureEight::test2())]
    }

    /// The largest predicted swing from `from` s after the law ends to the end of its record.
    fn swing_after(law: &TimeLaw, from: f64) -> f64 {
        let k0 = ((law.duration() + from) / law.dt) as usize;
        law.theta[k0.min(law.theta.len())..].iter().map(|t| t.norm()).fold(0.0, f64::max)
    }

    /// In the believed model (inner loop included) the planned law leaves no swing once the
    /// platform has caught up, for test1 and test2 and three cable lengths. Measured:
    /// 0.004–0.008° in every case, for 1.16–1.66 s (test1) and 0.49–0.94 s (test2) of added delay.
    #[test]
    fn planned_law_leaves_no_swing_in_the_model() {
        for h in [0.76, 0.95, 1.14] {
            for path in paths() {
                let law = TimeLaw::plan(&path, &settings(h), 0.001, 4.0);
                let left = swing_after(&law, 0.3);
                assert!(
                    left < 0.02f64.to_radians(),
                    "h {h}, L {}: {:.4}° left, {law:?}",
                    path.end(),
                    left.to_degrees()
                );
                // Without the plan the same model keeps swinging by degrees.
                let unplanned = TimeLaw::from_dwells(0.0, path.end(), Vec::new(), 0.001, 1.0).nominal_swing(
                    &path,
                    &settings(h),
                    &PlanStart::at_rest(&path),
                    4.0,
                );
                assert!(swing_after(&unplanned, 0.3) > 1f64.to_radians());
                assert!(law.added_delay() < 0.6 * path.end(), "h {h}: {}", law.added_delay());
            }
        }
    }

    /// Replanning from the state the law itself predicts asks for (almost) nothing new: the
    /// rest of the old law still cancels. This checks the start's equivalent sum, inner
    /// loop and all. Measured |V| ≤ 1.3e-3 against |p0| up to 0.13.
    #[test]
    fn a_replan_from_the_predicted_state_keeps_the_rest_of_the_law() {
        for path in paths() {
            let s = settings(0.95);
            let law = TimeLaw::plan(&path, &s, 0.001, 4.0);
            for nu in [0.3, 1.05, 1.19, 1.25, 1.7, 2.5, 3.3] {
                let st = law.state_at(&path, &s, nu);
                let (at, d): (Vec<f64>, Vec<f64>) = law.remaining_dwells(nu).into_iter().unzip();
                let cells = Cells::new(&path, st.l.max(0.0), &at);
                let lower = vec![0.0; at.len()];
                let p0 = st.equivalent_sum(&s) / cells.scale;
                let pr = Problem {
                    cells: &cells,
                    at: &at,
                    lower: &lower,
                    nominal: (s.wn(), p0),
                    robust: Vec::new(),
                    weight: 0.0,
                    softness: SOFTNESS_PER_RAD2,
                    hinge_weight: 0.0,
                    hinge: 0.0,
                    bases: RefCell::default(),
                };
                let v = pr.evaluate(&d).v.norm();
                assert!(v < 2e-3, "L {} ν {nu}: |V| {v:.2e}, |p0| {:.2e}", path.end(), p0.norm());
            }
        }
    }

    /// Regression: just before test1's vertex, a swing error along the first segment can
    /// only be cancelled by the few millimetres of it left. The hard-constrained steps used
    /// to wander off there: |V| 0.094 and 0.25 s more dwell. Measured with the soft steps:
    /// |V| 0.009 (the error's own size) and 0.02 s more.
    #[test]
    fn a_replan_that_cannot_cancel_does_not_blow_up_the_dwells() {
        let path = PlannedPath::Polyline(Polyline::test1());
        let s = settings(0.95);
        let law = TimeLaw::plan(&path, &s, 0.001, 4.0);
        let nu = (0..).map(|k| k as f64 * 1e-3).find(|nu| law.l_at(*nu) >= 0.400).unwrap();
        let mut start = law.state_at(&path, &s, nu);
        start.theta.x += 0.2f64.to_radians();
        let before: f64 = law.remaining_dwells(nu).iter().map(|d| d.1).sum();
        let replan = law.replan(&path, &s, 4.0, &start, nu, true);
        assert!(replan.residual_ratio < 0.03, "{replan:?}");
        assert!(replan.added_delay() < before + 0.1, "{before} → {replan:?}");
    }

    /// The envelope gradient and the Jacobian agree with finite differences, for the mean
    /// square alone and with the hinge above a peak (both below and across the sums' range).
    #[test]
    fn gradients_match_finite_differences() {
        let path = PlannedPath::Polyline(Polyline::test1());
        let at: Vec<f64> = (1..12).map(|j| j as f64 * 0.25).collect();
        let cells = Cells::new(&path, 0.0, &at);
        let lower = vec![0.0; at.len()];
        for (weight, hinge_weight, hinge) in [(1.0, 0.0, 0.0), (0.5, 2.0, 0.05), (0.0, 3.0, 0.02)] {
            let pr = Problem {
                cells: &cells,
                at: &at,
                lower: &lower,
                nominal: (3.2, Vector4::zeros()),
                robust: Vec::new(),
                weight,
                softness: SOFTNESS_PER_RAD2,
                hinge_weight,
                hinge,
                bases: RefCell::default(),
            };
            let dwell: Vec<f64> = (0..11).map(|j| 0.05 * (j % 3) as f64).collect();
            let ev = pr.evaluate(&dwell);
            assert!(ev.envelope > 1e-6, "nothing to check: {}", ev.envelope);
            for j in [0usize, 4, 9] {
                let mut d2 = dwell.clone();
                d2[j] += 1e-6;
                let ev2 = pr.evaluate(&d2);
                let fd = (ev2.envelope - ev.envelope) / 1e-6;
                assert!(
                    (fd - ev.envelope_grad[j]).abs() < 1e-4 * fd.abs().max(1e-3),
                    "envelope ({weight}, {hinge_weight}, {hinge}) j {j}: {fd} vs {}",
                    ev.envelope_grad[j]
                );
                let fdv = (&ev2.v - &ev.v) / 1e-6;
                assert!((&fdv - ev.jac.column(j)).norm() < 1e-4, "V j {j}: {fdv} vs {}", ev.jac.column(j));
            }
        }
    }

    /// `V(ω)` from the basis, turned by the dwells, against the sum written out cell by cell
    /// (each cell's phase `−ω(mid − l0 + D(mid))`, `D` the dwells at or before it), with and
    /// without the envelope, at the nominal frequency and off it, with a start sum `p0`; the
    /// Jacobian of the runs alone against finite differences of that sum.
    #[test]
    fn the_sums_from_the_basis_are_the_sums_cell_by_cell() {
        let path = PlannedPath::Polyline(Polyline::test1());
        let at: Vec<f64> = (1..12).map(|j| j as f64 * 0.25 + 0.01).collect();
        let cells = Cells::new(&path, 0.1, &at);
        let lower = vec![0.0; at.len()];
        let p0 = Vector4::new(0.01, -0.02, 0.005, 0.03);
        let pr = Problem {
            cells: &cells,
            at: &at,
            lower: &lower,
            nominal: (3.2, p0),
            robust: vec![(2.9, p0), (3.5, -p0)],
            weight: 1.0,
            softness: SOFTNESS_PER_RAD2,
            hinge_weight: 0.0,
            hinge: 0.0,
            bases: RefCell::default(),
        };
        let direct = |wn: f64, p0: Vector4<f64>, dwell: &[f64]| -> Vector4<f64> {
            let mut v = p0;
            for (b, mid) in cells.b.iter().zip(&cells.mid) {
                let d: f64 = at.iter().zip(dwell).filter(|(a, _)| **a <= *mid).map(|(_, d)| d).sum();
                let phase = -wn * (mid - cells.l0 + d);
                v += Vector4::new(b.x * phase.cos(), b.x * phase.sin(), b.y * phase.cos(), b.y * phase.sin())
                    / cells.scale;
            }
            v
        };
        let dwell: Vec<f64> = (0..at.len()).map(|j| 0.03 * ((j * 7) % 5) as f64).collect();
        for (wn, p0) in [(3.2, p0), (2.9, p0), (3.5, -p0)] {
            let truth = direct(wn, p0, &dwell);
            for with_envelope in [true, false] {
                let sums = pr.sums(wn, p0, &dwell, with_envelope);
                assert!((sums.v - truth).norm() < 1e-12, "ω {wn} envelope {with_envelope}: {} vs {truth}", sums.v);
                for j in [0usize, 5, 10] {
                    let mut d2 = dwell.clone();
                    d2[j] += 1e-7;
                    let fd = (direct(wn, p0, &d2) - truth) / 1e-7;
                    assert!((fd - sums.jac[j]).norm() < 1e-5, "ω {wn} j {j}: {fd} vs {}", sums.jac[j]);
                }
            }
        }
        assert_eq!(pr.bases.borrow().len(), 3, "one basis per frequency, kept");
    }

    /// The settings `drc-plus` plans a random case with, without the peak target.
    fn random_settings(seed: u64) -> (PlannedPath, LawSettings) {
        let sc = crate::random::random_case(seed).scenario;
        let s = LawSettings {
            cable_length: sc.plant.cable_length,
            g: sc.plant.g,
            omega: sc.plant.omega,
            swing_weight: 0.0,
            vertex_dwell: 2.0 / sc.plant.omega,
            approach_speed: 0.01,
            deadline: None,
            robustness: 0.0,
            peak_target: None,
            sensor: None,
        };
        (sc.path, s)
    }

    /// Regression: the sums put a dwell inside a fine cell before or after all of the
    /// cell, while the law splits it there. On seed 12 of the random family (a 0.34 m cable,
    /// swinging up to 12°) that left 0.12° of free swing where the planner saw none; with the
    /// cells split at every dwell point the model's free swing is 0.000°.
    #[test]
    fn a_dwell_inside_a_cell_no_longer_leaves_swing_the_planner_does_not_see() {
        let (path, s) = random_settings(12);
        let law = TimeLaw::plan(&path, &s, 0.001, 4.0);
        let left = swing_after(&law, 0.5);
        assert!(left < 0.005f64.to_radians(), "{:.4}° left", left.to_degrees());
    }

    /// Regression: the residual counts from the moment `l` reaches `L`, while the platform
    /// still lags the reference. Arriving at half speed (the old final approach) left
    /// 0.5–1° there on short cables although the free swing was cancelled; waiting for the
    /// platform at 1 % speed leaves what the planner's model predicts for the law, within
    /// 0.02° (measured: 0.118° against 0.118° predicted on seed 7, whose law trades a little
    /// residual for its peak target; 0.063° against 0.065°, 0.062° against 0.062°). Checked
    /// in the simulator's own plant (the linear one, ideal sensor, no feedback), not the
    /// planner's model.
    #[test]
    fn the_law_arrives_with_the_load_at_rest() {
        for seed in [7u64, 12, 27] {
            let mut sc = crate::random::random_case(seed).scenario;
            sc.plant.model = crate::plant::PlantModel::Linear;
            sc.sensor = crate::sensor::SensorParams::ideal();
            sc.controller.cable_length = None;
            sc.controller.plus_identify = false;
            sc.controller.gains = Some(nalgebra::Matrix2::zeros());
            let residual = |a: f64| {
                let mut sc = sc.clone();
                sc.controller.plus_approach_speed = a;
                let m = crate::sim::simulate(&sc, crate::sim::Controller::DrcPlus).unwrap().metrics;
                m.residual_peak_rad.unwrap()
            };
            let (slow, half) = (residual(0.01), residual(0.5));
            let plus = crate::sim::drc_plus_for(&sc, sc.start_time).unwrap();
            let predicted = plus.controller.law().map(|l| l.predicted_residual()).unwrap();
            assert!(slow - predicted < 0.02f64.to_radians(), "seed {seed}: {:.3}°", slow.to_degrees());
            assert!(
                half > 3.0 * slow,
                "seed {seed}: {:.3}° at half speed, {:.3}° slow, {:.3}° predicted",
                half.to_degrees(),
                slow.to_degrees(),
                predicted.to_degrees()
            );
        }
    }

    /// A peak target is met where the law without one swings more: seed 28 of the random
    /// family swings 7.4° under the fastest law, more than plain DRC's 5.1° in the same
    /// model; with DRC's swing as the target the law stays below it, and still cancels
    /// (measured: 0.056° left in the model).
    #[test]
    fn a_peak_target_keeps_the_law_below_plain_drc() {
        let (path, s) = random_settings(28);
        let drc = crate::drc::DrcConfig::from_damping(1.0, s.cable_length, s.g, 1e-4);
        let target = predict_outcome(&path, &s, Some(&drc), 0.001, 4.0).max_swing;
        let free = TimeLaw::plan(&path, &s, 0.001, 4.0);
        assert!(free.peak_swing() > target, "{} vs {target}", free.peak_swing());
        let peak_target = Some(PeakTarget { swing: target, latest: 2.0 * path.end(), drc: Some(drc) });
        let law = TimeLaw::plan(&path, &LawSettings { peak_target, swing_weight: 0.1, ..s }, 0.001, 4.0);
        assert!(law.peak_swing() <= target, "{:.2}° vs {:.2}°", law.peak_swing().to_degrees(), target.to_degrees());
        assert!(law.predicted_residual() < 0.1f64.to_radians(), "{}°", law.predicted_residual().to_degrees());
        assert!(law.duration() <= 2.0 * path.end());
    }

    /// A deadline with time to spare buys a smaller swing on the way, and is kept.
    #[test]
    fn a_deadline_spends_spare_time_on_less_swing() {
        let path = PlannedPath::FigureEight(FigureEight::test2());
        let free = TimeLaw::plan(&path, &settings(0.95), 0.001, 4.0);
        let deadline = 1.4 * path.end();
        let slow = TimeLaw::plan(&path, &LawSettings { deadline: Some(deadline), ..settings(0.95) }, 0.001, 4.0);
        let max = |l: &TimeLaw| l.theta.iter().map(|t| t.norm()).fold(0.0, f64::max);
        assert!(slow.duration() <= deadline + 1e-9 && slow.duration() > free.duration());
        assert!(max(&slow) < 0.7 * max(&free), "{} vs {}", max(&slow), max(&free));
    }

    /// What the rest of a law leaves from a state ([`TimeLaw::residual_from`]) is, from rest,
    /// its own prediction, and past its end the free linear pendulum's amplitude.
    #[test]
    fn what_a_law_leaves_from_a_state_is_its_own_prediction_from_rest_and_a_free_swing_past_its_end() {
        let s = settings(0.95);
        for path in paths() {
            let law = TimeLaw::plan(&path, &s, 0.001, 4.0);
            let from_rest = law.residual_from(&path, &s, &PlanStart::at_rest(&path), 0.0);
            assert!((from_rest - law.predicted_residual()).abs() < 1e-9, "{from_rest} vs {}", law.predicted_residual());
            // Past its end the law holds the platform at L: the linear pendulum then keeps
            // its amplitude √(θ² + (θ̇/ω)²) (0.5° here, from θ = 0.3°, θ̇/ω = 0.4°).
            let end = path.position(path.end());
            let w = s.wn();
            let (theta, theta_dot) = (Vector2::new(0.3f64, 0.0), Vector2::new(0.4 * w, 0.0));
            let start = PlanStart {
                l: path.end(),
                theta: theta.map(f64::to_radians),
                theta_dot: theta_dot.map(f64::to_radians),
                q: end,
                q_dot: Vector2::zeros(),
                r: end,
                hold: 0.0,
                elapsed: law.duration(),
            };
            let free = law.residual_from(&path, &s, &start, law.duration()).to_degrees();
            assert!((free - 0.5).abs() < 0.005, "{free}° against 0.5°");
        }
    }

    /// A move too short to cancel within its time still loses part of its swing to a pause:
    /// 0.25 m at 0.25 m/s on a 1.6 m cable (period 2.54 s) by 1.5 s. Truth from the linear
    /// pendulum on its own: each half of the move (0.5 s) leaves `2 v/(ωh) sin(ω·0.25)`, and
    /// two halves whose starts lie `s` apart leave `|2 cos(ωs/2)|` times that. With 0.3 s of
    /// pause between them (what is left of 1.5 s after the move and the slowest final
    /// approach, 8/ω_c) that is 0.67 of what the move leaves on its own; the law may do no
    /// worse. A law that ends later than it may is not returned, and the law that does not
    /// pause loses to plain DRC.
    #[test]
    fn a_move_too_short_to_cancel_loses_part_of_its_swing_to_a_pause() {
        let (h, v, d) = (1.6, 0.25, 0.25);
        let path =
            PlannedPath::Polyline(Polyline::with_axis_speed(vec![Vector2::zeros(), Vector2::new(d, 0.0)], v).unwrap());
        let s = settings(h);
        let w = s.wn();
        let off = predict_outcome(&path, &s, None, 0.001, 4.0);
        let alone = 2.0 * v / (w * h) * (w * d / v / 2.0).sin();
        assert!((off.residual - alone).abs() < 0.03 * alone, "{} vs {alone}", off.residual);
        let end = 1.5;
        let sep = 0.5 * d / v + end - d / v - MAX_APPROACH_TIME_CONSTANTS / s.omega;
        let two_halves = 2.0 * (2.0 * v / (w * h) * (w * d / v / 4.0).sin()) * (w * sep / 2.0).cos().abs();
        let law = TimeLaw::plan_by(&path, &s, 0.001, 4.0, end, 0.0, &|_| true).expect("a law ends by 1.5 s");
        assert!(law.duration() <= end + 1e-9, "{}", law.duration());
        assert!(
            law.predicted_residual() <= two_halves,
            "{}° vs {}°",
            law.predicted_residual().to_degrees(),
            two_halves.to_degrees()
        );
        assert!(TimeLaw::plan_by(&path, &s, 0.001, 4.0, 0.9 * d / v, 0.0, &|_| true).is_none());
        let drc = crate::drc::DrcConfig::from_damping(1.0, h, s.g, 1e-4);
        let no_pause = TimeLaw::from_dwells(0.0, path.end(), Vec::new(), 0.001, 1.0).nominal_swing(
            &path,
            &s,
            &PlanStart::at_rest(&path),
            4.0,
        );
        assert!(!no_pause.beats_off_and_drc(&path, &BandOutcomes::new(&path, &s, &drc, 0.001, 4.0, 0.12)));
    }
}
