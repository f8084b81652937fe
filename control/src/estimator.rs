//! Swing estimator at the control rate: a Kalman filter per axis on the pendulum of eq. (5),
//! `θ̈ = −(g/h) θ − q̈ / h`. It is driven by the platform acceleration, which the controller
//! knows: it runs a model of the inner position loop, `q̈ = ω²(r − q) − 2ω q̇`, on the
//! references it sends.
//!
//! Camera samples arrive 17–50 ms after capture. Each is applied at its *capture* time: the
//! filter rolls back to the state it stored for that instant, updates, and replays the
//! stored inputs up to now. DRC then acts on the current θ instead of an old one, which
//! restores the phase margin the sensor latency takes away (the paper's section 3 names
//! this loss).

use nalgebra::{Matrix2, Vector2};
use std::collections::VecDeque;

/// drc-plus's process noise (rad/s²/√Hz), the model error the filter allows for. Less
/// trusts the model more and averages the camera's 4 mrad step better (0.01: test1's
/// estimate 0.055° RMS off the truth instead of 0.075°), but follows what the model does
/// not explain more slowly: at 0.01 test1's platform goes 28 mm on after the load meets
/// the obstacle (19 mm at 0.05), and the shaped law's corner leaves 0.32° (0.28°). The
/// README's "Measured and left out" has the random family's counts for both.
pub const DRC_PLUS_ACCEL_STD: f64 = 0.05;

/// Estimator settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorParams {
    /// Believed cable length (m).
    pub cable_length: f64,
    /// Gravity (m/s²).
    pub g: f64,
    /// Believed inner-loop bandwidth (rad/s).
    pub omega: f64,
    /// Measurement noise σ (rad): quantisation step / √12 plus sensor noise.
    pub meas_std: f64,
    /// Process noise: white angular acceleration density (rad/s²/√Hz), for model error.
    pub accel_std: f64,
    /// History kept for late samples (s).
    pub history_s: f64,
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    t: f64,
    x: [Vector2<f64>; 2],
    p: [Matrix2<f64>; 2],
    /// Platform acceleration applied from this entry to the next.
    accel: Vector2<f64>,
    dt: f64,
}

/// The estimator.
#[derive(Debug, Clone)]
pub struct SwingEstimator {
    prm: EstimatorParams,
    t: f64,
    x: [Vector2<f64>; 2],
    p: [Matrix2<f64>; 2],
    q: Vector2<f64>,
    q_dot: Vector2<f64>,
    hist: VecDeque<Entry>,
    last_sample_t: f64,
}

impl SwingEstimator {
    /// Start at time `t` with the platform at `q0`, at rest, swing unknown (±0.05 rad).
    pub fn new(prm: EstimatorParams, t: f64, q0: Vector2<f64>) -> Self {
        let p0 = Matrix2::new(0.05f64.powi(2), 0.0, 0.0, 0.2f64.powi(2));
        Self {
            prm,
            t,
            x: [Vector2::zeros(); 2],
            p: [p0; 2],
            q: q0,
            q_dot: Vector2::zeros(),
            hist: VecDeque::new(),
            last_sample_t: f64::NEG_INFINITY,
        }
    }

    /// Follow a new believed cable length (hoisting).
    pub fn set_cable_length(&mut self, h: f64) {
        self.prm.cable_length = h;
    }

    fn propagate(
        prm: &EstimatorParams,
        x: &mut [Vector2<f64>; 2],
        p: &mut [Matrix2<f64>; 2],
        accel: Vector2<f64>,
        dt: f64,
    ) {
        let w2 = prm.g / prm.cable_length;
        // Second-order discretisation of ẋ = A x + B u, A = [[0,1],[−w²,0]], B = [0, −1/h].
        let a = Matrix2::new(0.0, 1.0, -w2, 0.0);
        let f = Matrix2::identity() + a * dt + a * a * (dt * dt / 2.0);
        let s2 = prm.accel_std * prm.accel_std;
        let qn = Matrix2::new(dt * dt * dt / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt) * s2;
        for i in 0..2 {
            let u = -accel[i] / prm.cable_length;
            let b = Vector2::new(0.5 * dt * dt * u, dt * u);
            x[i] = f * x[i] + b;
            p[i] = f * p[i] * f.transpose() + qn;
        }
    }

    /// The estimator's clock (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Advance by `dt` with the reference `r` sent for this step (m); returns the platform
    /// acceleration the inner-loop model applies over it (m/s²).
    pub fn predict(&mut self, dt: f64, r: Vector2<f64>) -> Vector2<f64> {
        let w = self.prm.omega;
        let accel = (r - self.q) * (w * w) - self.q_dot * (2.0 * w);
        self.hist.push_back(Entry { t: self.t, x: self.x, p: self.p, accel, dt });
        while self.hist.front().is_some_and(|e| e.t < self.t - self.prm.history_s) {
            self.hist.pop_front();
        }
        Self::propagate(&self.prm, &mut self.x, &mut self.p, accel, dt);
        self.q_dot += accel * dt;
        self.q += self.q_dot * dt;
        self.t += dt;
        accel
    }

    /// A camera sample `theta` captured at `t_capture` (only new samples are used).
    pub fn update(&mut self, t_capture: f64, theta: Vector2<f64>) {
        if t_capture <= self.last_sample_t {
            return;
        }
        self.last_sample_t = t_capture;
        let r = self.prm.meas_std * self.prm.meas_std;
        // Captured now (no latency): update the current state directly.
        if t_capture >= self.t - 1e-9 {
            let (mut x, mut p) = (self.x, self.p);
            Self::correct(&mut x, &mut p, theta, r);
            self.x = x;
            self.p = p;
            return;
        }
        // The stored state at the capture instant.
        let Some(i) = self.hist.iter().rposition(|e| e.t <= t_capture + 1e-9) else { return };
        let (mut x, mut p) = (self.hist[i].x, self.hist[i].p);
        Self::correct(&mut x, &mut p, theta, r);
        // Replay the stored inputs to now, rewriting the history on the way.
        for j in i..self.hist.len() {
            self.hist[j].x = x;
            self.hist[j].p = p;
            let (a, dt) = (self.hist[j].accel, self.hist[j].dt);
            Self::propagate(&self.prm, &mut x, &mut p, a, dt);
        }
        self.x = x;
        self.p = p;
    }

    /// The Kalman measurement update, H = [1, 0] per axis.
    fn correct(x: &mut [Vector2<f64>; 2], p: &mut [Matrix2<f64>; 2], theta: Vector2<f64>, r: f64) {
        for k in 0..2 {
            let s = p[k][(0, 0)] + r;
            let gain = Vector2::new(p[k][(0, 0)], p[k][(1, 0)]) / s;
            let innov = theta[k] - x[k][0];
            x[k] += gain * innov;
            p[k] -= gain * Vector2::new(p[k][(0, 0)], p[k][(0, 1)]).transpose();
        }
    }

    /// Current swing estimate θ̂ (rad).
    pub fn theta(&self) -> Vector2<f64> {
        Vector2::new(self.x[0][0], self.x[1][0])
    }

    /// The inner-loop model's platform position (m) and velocity (m/s).
    pub fn platform(&self) -> (Vector2<f64>, Vector2<f64>) {
        (self.q, self.q_dot)
    }

    /// Current swing-rate estimate (rad/s).
    pub fn theta_dot(&self) -> Vector2<f64> {
        Vector2::new(self.x[0][1], self.x[1][1])
    }
}
