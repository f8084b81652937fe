//! `drc-plus`: Delayed Reference Control taken past the paper's stated limits.
//!
//! 1. **A shaped time law along the path.** Plain DRC runs `l̇ = 1 − τ̇`, so the plan starts
//!    and stops with velocity steps. Both steps excite swing; the one at the end is left
//!    behind, because once β = 0 nothing damps it. Here `l̇ = σ(l) − τ̇`. The nominal speed
//!    σ(l) ∈ [0, 1] rises and falls in the steps of an impulse shaper (ZV: half speed for
//!    T/2, T the swing period) and is 0 at `L`. Shaping the *scalar* path parameter,
//!    rather than the Cartesian reference as industrial anti-sway does, keeps every
//!    reference a point of the path, and it cancels the start and stop transients.
//!    τ̇ comes from eq. (13) exactly as in plain DRC, and the same linearisation holds.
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
use nalgebra::{Matrix2, Vector2};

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
    ended: bool,
    backoff: f64,
    tau_dot: f64,
    /// τ when `l` first reached `L` (the plan's total delay).
    tau_end: Option<f64>,
    up: Ramp,
    down: Ramp,
}

impl DrcPlus {
    /// Motion starts at `t0` (s).
    pub fn new(cfg: PlusConfig, t0: f64) -> Self {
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
        Self { cfg, t0, l: -t0, ended: false, backoff: 0.0, tau_dot: 0.0, tau_end: None, up, down }
    }

    /// Replace the gains (the cable length changed).
    pub fn set_gains(&mut self, gains: Matrix2<f64>) {
        self.cfg.drc.gains = gains;
    }

    /// One period with no usable swing data (stale sensor, silent link): `l` is frozen, so
    /// the reference holds its point on the path.
    pub fn hold(&mut self, t: f64, path: &PlannedPath) -> DrcOutput {
        let l_end = path.end();
        self.tau_dot = if self.ended { 0.0 } else { self.sigma(self.l, l_end) };
        let tau = self.tau_end.map_or((t - self.t0) - self.l, |te| te + self.backoff);
        DrcOutput { q_ref: path.position(self.l), tau, tau_dot: self.tau_dot, l: self.l, beta: path.beta(self.l), limited: true }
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

    /// One control step ending at time `t`, with the swing (estimate) `theta`.
    pub fn step(&mut self, t: f64, dt: f64, theta: Vector2<f64>, path: &PlannedPath) -> DrcOutput {
        let l_end = path.end();
        let lim = self.cfg.drc.limits;
        let law = |beta: Vector2<f64>| -(beta.transpose() * self.cfg.drc.gains * theta)[0] / (beta.norm_squared() + self.cfg.drc.lambda);
        let (beta, limited);
        if !self.ended {
            beta = path.beta(self.l);
            let sigma = self.sigma(self.l, l_end);
            let want = sigma - law(beta);
            // Never ahead of the shaped plan's own speed; back up at most at plan speed.
            let mut ldot = want.clamp(lim.ldot_min, lim.ldot_max * sigma);
            if let Some(a) = lim.tau_ddot_max {
                let prev = sigma - self.tau_dot;
                ldot = ldot.clamp(prev - a * dt, prev + a * dt);
            }
            limited = ldot != want;
            self.tau_dot = sigma - ldot;
            self.l += ldot * dt;
            if self.l >= l_end {
                self.l = l_end;
                self.ended = true;
            }
        } else {
            beta = path.beta(l_end - 1e-9);
            let want = law(beta) - self.backoff / self.cfg.t_restore;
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
}

impl DrcPlusLoop {
    /// A camera sample captured at `t_capture` (s); samples not newer than the last are ignored.
    pub fn observe(&mut self, t_capture: f64, theta: Vector2<f64>) {
        self.estimator.update(t_capture, theta);
    }

    /// The cable length changed (hoisting): new gains, and the estimator's model follows.
    pub fn follow_cable_length(&mut self, cable_length: f64, gains: Matrix2<f64>) {
        self.controller.set_gains(gains);
        self.estimator.set_cable_length(cable_length);
    }

    /// One control step ending at `t`, acting on the estimated current swing.
    pub fn step(&mut self, t: f64, dt: f64, path: &PlannedPath) -> DrcOutput {
        let out = self.controller.step(t, dt, self.estimator.theta(), path);
        self.estimator.predict(dt, out.q_ref);
        out
    }

    /// One step without usable swing data: the reference holds its point on the path.
    pub fn hold(&mut self, t: f64, dt: f64, path: &PlannedPath) -> DrcOutput {
        let out = self.controller.hold(t, path);
        self.estimator.predict(dt, out.q_ref);
        out
    }
}
