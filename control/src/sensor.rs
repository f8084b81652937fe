//! Swing sensor model: sampled at a fixed rate, each value delivered a number of samples
//! late, quantised, with optional Gaussian noise. The default is the paper's camera system
//! (60 Hz, one sample late, 4e-3 rad resolution).

use nalgebra::Vector2;
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::collections::VecDeque;

/// Sensor parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams {
    /// Sample rate (Hz). `None`: every control step (an ideal, continuous sensor).
    pub rate_hz: Option<f64>,
    /// How many samples old the value in use is (0 = the newest sample).
    pub latency_samples: usize,
    /// Quantisation step (rad); 0 = none.
    pub quantum: f64,
    /// Standard deviation of additive Gaussian noise (rad).
    pub noise_std: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self { rate_hz: Some(60.0), latency_samples: 1, quantum: 4e-3, noise_std: 0.0, seed: 1 }
    }
}

impl SensorParams {
    /// An ideal sensor: every step, no latency, no quantisation, no noise.
    pub fn ideal() -> Self {
        Self { rate_hz: None, latency_samples: 0, quantum: 0.0, noise_std: 0.0, seed: 1 }
    }

    /// The age (s) of the value in use just after a sample, for a step of `dt`.
    pub fn latency_s(&self, dt: f64) -> f64 {
        self.latency_samples as f64 * self.rate_hz.map_or(dt, |r| 1.0 / r)
    }
}

/// A measured swing sample: when it was taken, and the value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingSample {
    /// Capture time (s, simulation clock).
    pub t: f64,
    /// Measured projection angles (rad).
    pub theta: Vector2<f64>,
}

/// The running sensor.
#[derive(Debug, Clone)]
pub struct SwingSensor {
    params: SensorParams,
    next_sample_t: f64,
    queue: VecDeque<SwingSample>,
    rng: StdRng,
    noise: Option<Normal<f64>>,
}

impl SwingSensor {
    /// A sensor whose first sample is taken at t = 0.
    pub fn new(params: SensorParams) -> Self {
        let noise = (params.noise_std > 0.0).then(|| Normal::new(0.0, params.noise_std).ok()).flatten();
        Self {
            params,
            next_sample_t: 0.0,
            queue: VecDeque::with_capacity(params.latency_samples + 2),
            rng: StdRng::seed_from_u64(params.seed),
            noise,
        }
    }

    /// Advance to time `t` with the true swing; returns the sample the controller sees now
    /// (`None` until `latency_samples + 1` samples exist).
    pub fn update(&mut self, t: f64, true_theta: Vector2<f64>) -> Option<SwingSample> {
        let due = match self.params.rate_hz {
            None => true,
            Some(_) => t + 1e-9 >= self.next_sample_t,
        };
        if due {
            let mut theta = true_theta;
            if let Some(n) = &self.noise {
                theta.x += n.sample(&mut self.rng);
                theta.y += n.sample(&mut self.rng);
            }
            if self.params.quantum > 0.0 {
                theta = theta.map(|v| (v / self.params.quantum).round() * self.params.quantum);
            }
            self.queue.push_back(SwingSample { t, theta });
            while self.queue.len() > self.params.latency_samples + 1 {
                self.queue.pop_front();
            }
            if let Some(rate) = self.params.rate_hz {
                self.next_sample_t += 1.0 / rate;
            }
        }
        (self.queue.len() == self.params.latency_samples + 1).then(|| self.queue[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_sensor_is_60hz_one_sample_late_and_quantised() {
        let mut s = SwingSensor::new(SensorParams::default());
        let mut seen = Vec::new();
        for k in 0..100 {
            let t = k as f64 * 1e-3;
            let theta = Vector2::new(t, -t); // ramp: value = capture time
            if let Some(v) = s.update(t, theta) {
                seen.push((t, v));
            }
        }
        // First usable value appears at the second sample (t = 1/60 s → k = 17).
        assert!((seen[0].0 - 0.017).abs() < 1e-9, "{:?}", seen[0]);
        assert_eq!(seen[0].1.t, 0.0);
        // At t = 0.05 the newest sample is from 0.05 (k=50), the one in use from 1/30 s.
        let at = seen.iter().find(|(t, _)| (*t - 0.060).abs() < 1e-9).unwrap().1;
        assert!((at.t - 2.0 / 60.0).abs() < 2e-3);
        assert!((at.theta.x / 4e-3 - (at.theta.x / 4e-3).round()).abs() < 1e-9);
    }

    #[test]
    fn noise_is_reproducible_from_the_seed() {
        let p = SensorParams { noise_std: 1e-3, quantum: 0.0, ..SensorParams::ideal() };
        let run = || {
            let mut s = SwingSensor::new(p);
            (0..10).filter_map(|k| s.update(k as f64, Vector2::zeros())).map(|v| v.theta.x).collect::<Vec<_>>()
        };
        let a = run();
        assert_eq!(a, run());
        assert!(a.iter().any(|v| v.abs() > 1e-5));
    }
}
