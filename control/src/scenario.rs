//! Scenarios: a path, plant, sensor, controller settings and an optional obstacle.
//! Built-ins `test1` and `test2` follow the paper (docs/paper.md); any other run is a TOML file (SI units),
//! see `testdata/scenarios/example.toml` for every field with its default.

use crate::drc::{DrcLimits, LqrWeights};
use crate::error::{invalid, ControlError, Result};
use crate::path::{FigureEight, PlannedPath, Polyline};
use crate::plant::{Barrier, PlantModel, PlantParams};
use crate::sensor::SensorParams;
use nalgebra::{Matrix2, Vector2};
use serde::Deserialize;

/// The robot's base may sit at most this far from the world origin (mm): 10 km.
const MAX_ROBOT_ORIGIN_MM: f64 = 1e7;

// What a scenario may ask of a run. A scenario file comes from outside: each of these is
// checked before anything is allocated, so that an absurd value gives an error naming its
// field instead of a failed allocation (or hours of computing).

/// Most control steps one run may take, `duration / dt`: one `Sample` (≈ 130 B) per step is
/// kept, so about 0.5 GB per controller run; an hour at the default 1 ms fits.
pub const MAX_SIM_STEPS: f64 = 4.0e6;
/// Longest plan `L` (s): the time the path takes at its planned speeds.
pub const MAX_PLAN_S: f64 = 3600.0;
/// Largest `start_time` and `residual_window` (s).
pub const MAX_WINDOW_S: f64 = 3600.0;
/// Largest path coordinate or figure-eight amplitude (m).
pub const MAX_PATH_EXTENT_M: f64 = 1.0e4;
/// Most polyline points: every step measures the platform's distance to each segment.
pub const MAX_PATH_POINTS: usize = 1000;
/// Most knots of a hoisting profile: the plant looks h(t) up in them several times a step.
pub const MAX_HOIST_KNOTS: usize = 1000;
/// Most samples of sensor latency (the sensor keeps that many in a queue).
pub const MAX_LATENCY_SAMPLES: usize = 10_000;
/// Most samples of a `drc-plus` time law, `(plan + its dwells + tail) / dt`; two vectors
/// of that length (24 B per sample) per law, and a replan builds a new one.
pub const MAX_LAW_STEPS: f64 = 4.0e6;
/// Longest plan `L` (s) that `drc-plus` plans a time law over. Planning and replanning grow
/// faster than the path: a whole `simulate --controller drc-plus` run took 4.8 s for a 30 s
/// plan, 15 s for 120 s and 42 s for 300 s on the 2-core dev machine.
pub const MAX_PLUS_PLAN_S: f64 = 300.0;
/// Longest scenario `name` (bytes).
pub const MAX_NAME_LEN: usize = 100;

/// Controller settings shared by DRC and the shapers.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerParams {
    /// Desired damping ratio for eq. (17) (ignored when `gains` or `lqr` is set).
    pub xi: f64,
    /// λ of eq. (12) (m²/s²).
    pub lambda: f64,
    /// Explicit 2×2 K (m/s), overriding ξ.
    pub gains: Option<Matrix2<f64>>,
    /// LQR weights; K is synthesised from them (overrides ξ, not `gains`).
    pub lqr: Option<LqrWeights>,
    /// DRC rate limits.
    pub limits: DrcLimits,
    /// The cable length the controller believes (m); `None`: the true one. Gains and shaper
    /// frequencies use it, so it models a cable-length error.
    pub cable_length: Option<f64>,
    /// Damping ratio the shapers are tuned for.
    pub shaper_damping: f64,
    /// The shaper `drc-plus` applies to its time law along the path.
    pub plus_shaper: crate::shaper::ShaperKind,
    /// `drc-plus` passes polyline vertices with the shaper's stop-and-go steps.
    pub plus_vertices: bool,
    /// `drc-plus` runs segments too short for the steps at the speed that makes them last
    /// one swing period (cancels their swing, costs time). Off by default.
    pub plus_slow_segments: bool,
    /// `drc-plus` time law: planned (default; see `timelaw`) or the shaped σ(l) of `plus`.
    pub plus_time_law: PlusTimeLaw,
    /// Planned law: seconds of travel worth one deg² of mean-square swing envelope.
    pub plus_swing_weight: f64,
    /// Planned law: stop at each polyline vertex (s); `None`: the inner loop's lag time 2/ω.
    pub plus_vertex_dwell: Option<f64>,
    /// Planned law: speed of the final approach, as a fraction of the plan's.
    pub plus_approach_speed: f64,
    /// Planned law: time up to this multiple of the plan's duration goes to a smaller swing
    /// (the swing weight is raised while the law still ends by then); `None`: no target.
    pub plus_completion_target: Option<f64>,
    /// Planned law: relative frequency band to cancel over (0: at ω only).
    pub plus_robustness: f64,
    /// Planned law: the band to cancel over until an identification is adopted, where that
    /// law still ends by the completion target (`plus::PRIOR_ROBUSTNESS`; 0: none).
    pub plus_prior_robustness: f64,
    /// Planned law: after an adoption, cancel over ω(1 ± this many standard deviations of the
    /// estimate) where that law still ends by the completion target and leaves less over
    /// twice that band (`plus::IDENTIFIED_ROBUSTNESS_STDS`; 0: at the new ω only).
    pub plus_identified_robustness: f64,
    /// Planned law: the band of swing frequencies over which the first law is held below the
    /// plan alone's and plain DRC's swing (`plus::PEAK_BAND`; 0: at the believed ω only).
    pub plus_peak_band: f64,
    /// Planned law: identify the swing frequency online and replan when it differs.
    pub plus_identify: bool,
}

/// The time law `drc-plus` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlusTimeLaw {
    /// Dwells planned to cancel the swing at the end ([`crate::timelaw`]).
    Planned,
    /// σ(l) in the steps of an impulse shaper ([`crate::plus`]).
    Shaped,
}

/// Everything one simulation needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Name used in reports and as the prefix of the files `--out` writes: no path
    /// separators, no `..`.
    pub name: String,
    /// The file the scenario was read from (empty for a built-in); validation errors name it.
    pub origin: String,
    /// The planned path.
    pub path: PlannedPath,
    /// Plant parameters.
    pub plant: PlantParams,
    /// Hoisting profile (cable length against time); `plant.cable_length` is then h(0).
    pub hoist: Option<crate::plant::Hoist>,
    /// Initial swing angles (rad).
    pub initial_theta: Vector2<f64>,
    /// Initial swing rates (rad/s).
    pub initial_theta_dot: Vector2<f64>,
    /// Sensor model.
    pub sensor: SensorParams,
    /// Controller settings.
    pub controller: ControllerParams,
    /// Optional obstacle.
    pub barrier: Option<Barrier>,
    /// Motion start (s).
    pub start_time: f64,
    /// Control and integration step (s).
    pub dt: f64,
    /// Simulated time (s); `None`: start + 2 L + residual window + 2 s, ending early
    /// `residual_window` after the plan completes.
    pub duration: Option<f64>,
    /// Window after completion over which the residual swing is measured (s).
    pub residual_window: f64,
    /// Where the crane's world frame sits on the robot's base frame (`[robot]`): the robot
    /// links (RSI, EGM) express every reference in the robot's frame.
    pub robot: RobotMount,
}

/// The world frame on the robot's base frame: an origin and a yaw about Z (`[robot]`
/// `origin_mm`, `yaw_deg`; the default is identity).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotMount {
    /// The world origin in the robot's base frame (mm).
    pub origin_mm: [f64; 3],
    /// The world X axis's angle from the base X axis, about Z up (degrees).
    pub yaw_deg: f64,
}

impl Scenario {
    fn base(name: &str, path: PlannedPath, lambda: f64) -> Self {
        Self {
            name: name.to_string(),
            origin: String::new(),
            robot: RobotMount::default(),
            path,
            plant: PlantParams::default(),
            hoist: None,
            initial_theta: Vector2::zeros(),
            initial_theta_dot: Vector2::zeros(),
            sensor: SensorParams::default(),
            controller: ControllerParams {
                xi: 1.0,
                lambda,
                gains: None,
                lqr: None,
                limits: DrcLimits::default(),
                cable_length: None,
                shaper_damping: 0.0,
                plus_shaper: crate::shaper::ShaperKind::Zv,
                plus_vertices: true,
                plus_slow_segments: false,
                plus_time_law: PlusTimeLaw::Planned,
                plus_swing_weight: 0.1,
                plus_vertex_dwell: None,
                plus_approach_speed: 0.01,
                plus_completion_target: Some(1.4),
                plus_robustness: 0.0,
                plus_prior_robustness: crate::plus::PRIOR_ROBUSTNESS,
                plus_identified_robustness: crate::plus::IDENTIFIED_ROBUSTNESS_STDS,
                plus_peak_band: crate::plus::PEAK_BAND,
                plus_identify: true,
            },
            barrier: None,
            start_time: 0.2,
            dt: 1e-3,
            duration: None,
            residual_window: 4.0,
        }
    }

    /// The seed's Table 1 path, λ = 1e-4.
    pub fn test1() -> Self {
        Self::base("test1", PlannedPath::Polyline(Polyline::test1()), 1e-4)
    }

    /// The seed's eq. (18) figure eight, λ = 1e-2.
    pub fn test2() -> Self {
        Self::base("test2", PlannedPath::FigureEight(FigureEight::test2()), 1e-2)
    }

    /// A built-in by name: `test1`, `test2`, or `random-<seed>`, the random family's case
    /// of that seed ([`crate::random::random_case`]), so that a row of the random-path
    /// study can be run again on its own, with plots.
    pub fn builtin(name: &str) -> Option<Self> {
        match name {
            "test1" => Some(Self::test1()),
            "test2" => Some(Self::test2()),
            _ => {
                let seed = name.strip_prefix("random-")?.parse::<u64>().ok()?;
                Some(crate::random::random_case(seed).scenario)
            }
        }
    }

    /// Put the default obstacle on the path: a compliant barrier at the load's height across
    /// the path at `fraction` of polyline segment `segment` (test1: 75 % of the second).
    pub fn add_obstacle(&mut self, segment: usize, fraction: f64) -> Result<()> {
        let origin = self.origin.clone();
        self.place_obstacle(segment, fraction).map_err(|e| e.in_file(&origin))
    }

    fn place_obstacle(&mut self, segment: usize, fraction: f64) -> Result<()> {
        let PlannedPath::Polyline(p) = &self.path else {
            return Err(invalid(
                "obstacle",
                "the default obstacle needs a polyline path; give obstacle.point and obstacle.normal",
            ));
        };
        let pts = p.points();
        if segment + 1 >= pts.len() {
            return Err(invalid("obstacle.segment", format!("the path has {} segments", pts.len() - 1)));
        }
        if !(0.0..=1.0).contains(&fraction) {
            return Err(invalid("obstacle.fraction", "must be in [0, 1]"));
        }
        let a = pts[segment];
        let b = pts[segment + 1];
        let point = a + (b - a) * fraction;
        let normal = (b - a).normalize();
        self.barrier = Some(self.default_barrier(point, normal));
        Ok(())
    }

    fn default_barrier(&self, point: Vector2<f64>, normal: Vector2<f64>) -> Barrier {
        Barrier {
            point,
            normal,
            z_top: -self.plant.cable_length + 0.02,
            thickness: 0.05,
            stiffness: 200.0,
            damping: 8.0,
            friction: 4.0,
        }
    }

    /// The same scenario with its sensor noise drawn from another seed (`k` XORed into the
    /// sensor's; 0: unchanged): a second draw of the same case, to tell what a change does
    /// from what the noise's draw does.
    pub fn with_noise_seed(mut self, k: u64) -> Self {
        self.sensor.seed ^= k;
        self
    }

    /// The plan's end `L` (s).
    pub fn plan_end(&self) -> f64 {
        self.path.end()
    }

    /// The simulated time span (s).
    pub fn sim_duration(&self) -> f64 {
        self.duration.unwrap_or(self.start_time + 2.0 * self.plan_end() + self.residual_window + 2.0)
    }

    /// Do the controller's gains follow the cable length (hoisting)? Only eq. (17) gains do;
    /// explicit and LQR gains stay as given.
    pub fn gains_follow_cable_length(&self) -> bool {
        self.controller.gains.is_none() && self.controller.lqr.is_none()
    }

    /// The eq. (17) gains for a cable length `h` (m).
    pub fn damping_gains(&self, h: f64) -> Matrix2<f64> {
        Matrix2::identity() * crate::drc::damping_gain(self.controller.xi, h, self.plant.g)
    }

    /// The cable length the controller believes (m).
    pub fn model_cable_length(&self) -> f64 {
        self.controller.cable_length.unwrap_or(self.plant.cable_length)
    }

    /// Parse a TOML scenario; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self> {
        let file: ScenarioFile = toml::from_str(text)
            .map_err(|e| ControlError::ScenarioSyntax { origin: origin.to_string(), message: e.to_string() })?;
        file.into_scenario(origin).map_err(|e| e.in_file(origin))
    }

    /// Check all values, and that the run they imply fits [`MAX_SIM_STEPS`] and the other
    /// limits at the top of this module; errors name the field and the file.
    pub fn validate(&self) -> Result<()> {
        self.validate_fields().map_err(|e| e.in_file(&self.origin))
    }

    /// What `drc-plus` adds to [`Scenario::validate`]: its planned time law is sampled every
    /// `dt` over the whole plan plus its dwells and the residual window, and planning time
    /// grows with the path, so both are bounded ([`MAX_LAW_STEPS`], [`MAX_PLUS_PLAN_S`]).
    pub fn validate_drc_plus(&self) -> Result<()> {
        self.validate()?;
        self.drc_plus_budget().map_err(|e| e.in_file(&self.origin))
    }

    fn drc_plus_budget(&self) -> Result<()> {
        let l_end = self.plan_end();
        if self.controller.plus_time_law != PlusTimeLaw::Planned || self.hoist.is_some() {
            return Ok(());
        }
        if l_end > MAX_PLUS_PLAN_S {
            return Err(invalid(
                "path",
                format!(
                    "the plan lasts {l_end:.0} s; drc-plus plans its time law over at most {MAX_PLUS_PLAN_S:.0} s \
                     (use drc, or split the path)"
                ),
            ));
        }
        let vertices = match &self.path {
            PlannedPath::Polyline(p) => p.points().len().saturating_sub(2),
            PlannedPath::FigureEight(_) => 0,
        };
        let dwell = self.controller.plus_vertex_dwell.unwrap_or(2.0 / self.plant.omega);
        let stretch = self.controller.plus_completion_target.unwrap_or(1.0).max(2.0);
        let law_s = l_end * stretch + vertices as f64 * dwell + self.residual_window + 2.0;
        let steps = law_s / self.dt;
        if !steps.is_finite() || steps > MAX_LAW_STEPS {
            let field = if law_s / 1e-3 <= MAX_LAW_STEPS { "dt" } else { "path" };
            return Err(invalid(
                field,
                format!(
                    "the drc-plus time law would hold {steps:.3e} samples ({law_s:.0} s of law at dt = {:e} s); \
                     at most {MAX_LAW_STEPS:.0e}: raise dt or shorten the path",
                    self.dt
                ),
            ));
        }
        Ok(())
    }

    fn validate_fields(&self) -> Result<()> {
        validate_name(&self.name)?;
        self.validate_path_extent()?;
        self.validate_plan_length()?;
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let p = &self.plant;
        if !pos(p.cable_length) {
            return Err(invalid("plant.cable_length", "must be positive (m)"));
        }
        if !pos(p.g) {
            return Err(invalid("plant.g", "must be positive (m/s²)"));
        }
        if !pos(p.omega) {
            return Err(invalid("plant.omega", "must be positive (rad/s)"));
        }
        if !pos(p.load_mass) {
            return Err(invalid("plant.load_mass", "must be positive (kg)"));
        }
        if !(p.mass_ratio.is_finite() && p.mass_ratio >= 0.0) {
            return Err(invalid("plant.mass_ratio", "must be ≥ 0"));
        }
        let half_pi = std::f64::consts::FRAC_PI_2;
        if !self.initial_theta.iter().all(|t| t.is_finite() && t.abs() < half_pi) {
            return Err(invalid("plant.initial_theta", "angles must be finite and below π/2 in magnitude"));
        }
        if !self.initial_theta_dot.iter().all(|t| t.is_finite()) {
            return Err(invalid("plant.initial_theta_dot", "must be finite"));
        }
        if !(pos(self.dt) && self.dt <= 0.01) {
            return Err(invalid("dt", "must be in (0, 0.01] s"));
        }
        if let Some(rate) = self.sensor.rate_hz {
            if !pos(rate) {
                return Err(invalid("sensor.rate_hz", "must be positive (0 means every step)"));
            }
            if rate * self.dt > 1.0 + 1e-9 {
                return Err(invalid("sensor.rate_hz", "cannot exceed the control rate 1/dt"));
            }
        }
        if !(self.sensor.quantum.is_finite() && self.sensor.quantum >= 0.0) {
            return Err(invalid("sensor.quantum", "must be ≥ 0 (rad)"));
        }
        if !(self.sensor.noise_std.is_finite() && self.sensor.noise_std >= 0.0) {
            return Err(invalid("sensor.noise_std", "must be ≥ 0 (rad)"));
        }
        if !(self.start_time.is_finite() && (0.0..=MAX_WINDOW_S).contains(&self.start_time)) {
            return Err(invalid("start_time", format!("must be in [0, {MAX_WINDOW_S:.0}] s")));
        }
        if let Some(d) = self.duration {
            if !(pos(d) && d < 3600.0) {
                return Err(invalid("duration", "must be in (0, 3600) s"));
            }
        }
        if !(self.residual_window.is_finite() && (0.0..=MAX_WINDOW_S).contains(&self.residual_window)) {
            return Err(invalid("residual_window", format!("must be in [0, {MAX_WINDOW_S:.0}] s")));
        }
        if let Some(h) = self.hoist.as_ref().filter(|h| h.knots.len() > MAX_HOIST_KNOTS) {
            return Err(invalid("plant.hoist", format!("{} knots; at most {MAX_HOIST_KNOTS}", h.knots.len())));
        }
        if self.sensor.latency_samples > MAX_LATENCY_SAMPLES {
            return Err(invalid("sensor.latency_samples", format!("must be at most {MAX_LATENCY_SAMPLES}")));
        }
        self.validate_steps()?;
        let c = &self.controller;
        if !(c.xi.is_finite() && c.xi >= 0.0) {
            return Err(invalid("controller.xi", "must be ≥ 0"));
        }
        if let Some(h) = c.cable_length {
            if !pos(h) {
                return Err(invalid("controller.cable_length", "must be positive (m)"));
            }
        }
        if !(0.0..1.0).contains(&c.shaper_damping) {
            return Err(invalid("controller.shaper_damping", "must be in [0, 1)"));
        }
        if !(c.plus_swing_weight.is_finite() && c.plus_swing_weight >= 0.0) {
            return Err(invalid("controller.plus_swing_weight", "must be ≥ 0 (s/deg²)"));
        }
        if let Some(d) = c.plus_vertex_dwell {
            if !(d.is_finite() && (0.0..=10.0).contains(&d)) {
                return Err(invalid("controller.plus_vertex_dwell", "must be in [0, 10] (s)"));
            }
        }
        if !(c.plus_approach_speed > 0.0 && c.plus_approach_speed <= 1.0) {
            return Err(invalid("controller.plus_approach_speed", "must be in (0, 1] (fraction of the plan's speed)"));
        }
        if let Some(v) = c.plus_completion_target {
            if !(v.is_finite() && v >= 1.0) {
                return Err(invalid(
                    "controller.plus_completion_target",
                    "must be ≥ 1 (multiple of the plan's duration), or 0 for none",
                ));
            }
        }
        if !(0.0..0.5).contains(&c.plus_robustness) {
            return Err(invalid("controller.plus_robustness", "must be in [0, 0.5)"));
        }
        if !(0.0..0.5).contains(&c.plus_prior_robustness) {
            return Err(invalid("controller.plus_prior_robustness", "must be in [0, 0.5)"));
        }
        if !(0.0..=5.0).contains(&c.plus_identified_robustness) {
            return Err(invalid("controller.plus_identified_robustness", "must be in [0, 5] (standard deviations)"));
        }
        if !(0.0..0.5).contains(&c.plus_peak_band) {
            return Err(invalid("controller.plus_peak_band", "must be in [0, 0.5)"));
        }
        let cfg = crate::drc::DrcConfig {
            gains: c.gains.unwrap_or_else(Matrix2::identity),
            lambda: c.lambda,
            limits: c.limits,
        };
        cfg.validate()?;
        if let Some(b) = &self.barrier {
            if !(b.stiffness.is_finite() && b.stiffness > 0.0 && b.damping.is_finite() && b.damping >= 0.0) {
                return Err(invalid("obstacle.stiffness", "stiffness must be > 0 and damping ≥ 0"));
            }
            if !(b.friction.is_finite() && b.friction >= 0.0) {
                return Err(invalid("obstacle.friction", "must be ≥ 0 (N·s/m)"));
            }
            if !pos(b.thickness) {
                return Err(invalid("obstacle.thickness", "must be positive (m)"));
            }
            let off_unit = (b.normal.norm() - 1.0).abs();
            if off_unit.is_nan() || off_unit >= 1e-6 {
                return Err(invalid("obstacle.normal", "must be a non-zero horizontal vector"));
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// The path's size: point count and coordinates within the module's limits.
    fn validate_path_extent(&self) -> Result<()> {
        match &self.path {
            PlannedPath::Polyline(p) => {
                if p.points().len() > MAX_PATH_POINTS {
                    return Err(invalid(
                        "path.points",
                        format!("{} points; at most {MAX_PATH_POINTS}", p.points().len()),
                    ));
                }
                if let Some(i) = p.points().iter().position(|q| q.amax() > MAX_PATH_EXTENT_M) {
                    return Err(invalid(
                        "path.points",
                        format!(
                            "point {i} lies {:.3e} m from the origin; coordinates must be within ±{MAX_PATH_EXTENT_M:.0e} m",
                            p.points()[i].amax()
                        ),
                    ));
                }
            }
            PlannedPath::FigureEight(f) => {
                for (k, v) in [("path.ax", f.ax), ("path.ay", f.ay)] {
                    if v.abs() > MAX_PATH_EXTENT_M {
                        return Err(invalid(k, format!("must be within ±{MAX_PATH_EXTENT_M:.0e} m")));
                    }
                }
            }
        }
        Ok(())
    }

    /// The plan's length within [`MAX_PLAN_S`].
    fn validate_plan_length(&self) -> Result<()> {
        let l_end = self.plan_end();
        if !(l_end.is_finite() && l_end <= MAX_PLAN_S) {
            return Err(invalid(
                "path",
                format!("the plan lasts {l_end:.3e} s at its speeds; at most {MAX_PLAN_S:.0} s"),
            ));
        }
        Ok(())
    }

    /// `duration / dt` within [`MAX_SIM_STEPS`], blaming the field that makes it too long:
    /// `dt` when the run would fit at the default 1 ms, else `duration` when given, else
    /// the largest term of the implied duration (start, plan, residual window).
    fn validate_steps(&self) -> Result<()> {
        let span = self.sim_duration();
        let steps = span / self.dt;
        if steps <= MAX_SIM_STEPS {
            return Ok(());
        }
        let field = if span / 1e-3 <= MAX_SIM_STEPS {
            "dt"
        } else if self.duration.is_some() {
            "duration"
        } else {
            let terms = [
                ("start_time", self.start_time),
                ("path", 2.0 * self.plan_end()),
                ("residual_window", self.residual_window),
            ];
            terms.iter().max_by(|a, b| a.1.total_cmp(&b.1)).map_or("duration", |t| t.0)
        };
        let how = match self.duration {
            Some(_) => "duration".to_string(),
            None => format!(
                "start_time {} + 2 × plan {:.3} s + residual_window {} + 2",
                self.start_time,
                self.plan_end(),
                self.residual_window
            ),
        };
        Err(invalid(
            field,
            format!(
                "the run would take {steps:.3e} steps ({how} = {span:.1} s at dt = {:e} s); at most {MAX_SIM_STEPS:.0e} \
                 (about 0.5 GB per controller): raise dt or shorten the run",
                self.dt
            ),
        ))
    }
}

/// A scenario's name becomes a file-name prefix under `--out`: one plain path component.
fn validate_name(name: &str) -> Result<()> {
    let bad = if name.is_empty() {
        Some("must not be empty")
    } else if name.len() > MAX_NAME_LEN {
        Some("is too long (at most 100 bytes)")
    } else if name.contains(['/', '\\']) {
        Some("must not contain a path separator (`/` or `\\`): it names files inside --out")
    } else if name.contains("..") {
        Some("must not contain `..`: it names files inside --out")
    } else if name.chars().any(char::is_control) {
        Some("must not contain control characters")
    } else {
        None
    };
    match bad {
        Some(m) => Err(invalid("name", format!("`{}` {m}", name.escape_debug()))),
        None => Ok(()),
    }
}

// ---- TOML file schema -------------------------------------------------------------------

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: Option<String>,
    start_time: Option<f64>,
    dt: Option<f64>,
    duration: Option<f64>,
    residual_window: Option<f64>,
    path: PathFile,
    #[serde(default)]
    plant: PlantFile,
    #[serde(default)]
    sensor: SensorFile,
    #[serde(default)]
    controller: ControllerFile,
    obstacle: Option<ObstacleFile>,
    robot: Option<RobotFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    origin_mm: Option<[f64; 3]>,
    yaw_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PathFile {
    kind: String,
    points: Option<Vec<[f64; 2]>>,
    axis_speed: Option<f64>,
    speeds: Option<Vec<f64>>,
    durations: Option<Vec<f64>>,
    ax: Option<f64>,
    ay: Option<f64>,
    period: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantFile {
    model: Option<String>,
    cable_length: Option<f64>,
    g: Option<f64>,
    omega: Option<f64>,
    load_mass: Option<f64>,
    mass_ratio: Option<f64>,
    initial_theta: Option<[f64; 2]>,
    initial_theta_dot: Option<[f64; 2]>,
    hoist: Option<Vec<[f64; 2]>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorFile {
    rate_hz: Option<f64>,
    latency_samples: Option<usize>,
    quantum: Option<f64>,
    noise_std: Option<f64>,
    seed: Option<u64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerFile {
    xi: Option<f64>,
    lambda: Option<f64>,
    gains: Option<[[f64; 2]; 2]>,
    lqr: Option<LqrFile>,
    ldot_min: Option<f64>,
    ldot_max: Option<f64>,
    tau_ddot_max: Option<f64>,
    cable_length: Option<f64>,
    shaper_damping: Option<f64>,
    plus_shaper: Option<String>,
    plus_vertices: Option<bool>,
    plus_slow_segments: Option<bool>,
    plus_time_law: Option<String>,
    plus_swing_weight: Option<f64>,
    plus_vertex_dwell: Option<f64>,
    plus_approach_speed: Option<f64>,
    plus_robustness: Option<f64>,
    plus_prior_robustness: Option<f64>,
    plus_identified_robustness: Option<f64>,
    plus_peak_band: Option<f64>,
    plus_identify: Option<bool>,
    plus_completion_target: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LqrFile {
    q_theta: [[f64; 2]; 2],
    q_theta_dot: [[f64; 2]; 2],
    r: [[f64; 2]; 2],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    segment: Option<usize>,
    fraction: Option<f64>,
    point: Option<[f64; 2]>,
    normal: Option<[f64; 2]>,
    height_above_load: Option<f64>,
    thickness: Option<f64>,
    stiffness: Option<f64>,
    damping: Option<f64>,
    friction: Option<f64>,
}

fn m2(a: [[f64; 2]; 2]) -> Matrix2<f64> {
    Matrix2::new(a[0][0], a[0][1], a[1][0], a[1][1])
}

/// The path field that sets the plan's timing, as written in the file.
fn timing_field(p: &PathFile) -> Option<&'static str> {
    match p.kind.as_str() {
        "polyline" if p.axis_speed.is_some() => Some("path.axis_speed"),
        "polyline" if p.speeds.is_some() => Some("path.speeds"),
        "polyline" => Some("path.durations"),
        "figure8" => Some("path.period"),
        _ => None,
    }
}

/// The path's length (m), for messages.
fn path_length(path: &PlannedPath) -> f64 {
    match path {
        PlannedPath::Polyline(p) => p.points().windows(2).map(|w| (w[1] - w[0]).norm()).sum(),
        PlannedPath::FigureEight(_) => {
            let n = 512;
            (0..n)
                .map(|k| {
                    let at = |k: usize| path.end() * k as f64 / n as f64;
                    (path.position(at(k + 1)) - path.position(at(k))).norm()
                })
                .sum()
        }
    }
}

fn path_err(e: ControlError) -> ControlError {
    match e {
        ControlError::InvalidPath(m) => invalid("path", m),
        other => other,
    }
}

impl ScenarioFile {
    fn into_scenario(self, origin: &str) -> Result<Scenario> {
        let p = &self.path;
        let mut sc = match p.kind.as_str() {
            "test1" => Scenario::test1(),
            "test2" => Scenario::test2(),
            "polyline" => {
                let pts: Vec<Vector2<f64>> = p
                    .points
                    .as_ref()
                    .ok_or_else(|| invalid("path.points", "a polyline needs points = [[x, y], ...] (m)"))?
                    .iter()
                    .map(|q| Vector2::new(q[0], q[1]))
                    .collect();
                let given = [p.axis_speed.is_some(), p.speeds.is_some(), p.durations.is_some()];
                if given.iter().filter(|g| **g).count() != 1 {
                    return Err(invalid("path", "give exactly one of axis_speed, speeds, durations"));
                }
                let poly = if let Some(s) = p.axis_speed {
                    Polyline::with_axis_speed(pts, s)
                } else if let Some(s) = &p.speeds {
                    if s.len() + 1 != pts.len() {
                        return Err(invalid(
                            "path.speeds",
                            format!("{} points need {} speeds", pts.len(), pts.len().saturating_sub(1)),
                        ));
                    }
                    Polyline::with_axis_speeds(pts, s.clone())
                } else {
                    Polyline::new(pts, p.durations.clone().unwrap_or_default())
                }
                .map_err(path_err)?;
                Scenario::base("polyline", PlannedPath::Polyline(poly), 1e-4)
            }
            "figure8" => {
                let f = FigureEight::new(
                    p.ax.unwrap_or(0.090),
                    p.ay.unwrap_or(0.045),
                    p.period.unwrap_or(2.0 * std::f64::consts::PI),
                )
                .map_err(path_err)?;
                Scenario::base("figure8", PlannedPath::FigureEight(f), 1e-2)
            }
            other => {
                return Err(invalid(
                    "path.kind",
                    format!("unknown kind `{other}`; use polyline, figure8, test1 or test2"),
                ))
            }
        };
        if matches!(p.kind.as_str(), "test1" | "test2")
            && (p.points.is_some()
                || p.axis_speed.is_some()
                || p.speeds.is_some()
                || p.durations.is_some()
                || p.ax.is_some()
                || p.ay.is_some()
                || p.period.is_some())
        {
            return Err(invalid(
                "path",
                format!("kind = \"{}\" is a built-in path and takes no other path fields", p.kind),
            ));
        }
        sc.origin = origin.to_string();
        sc.validate_path_extent()?;
        if let (Some(field), true) = (timing_field(p), sc.plan_end() > MAX_PLAN_S) {
            return Err(invalid(
                field,
                format!(
                    "the plan lasts {:.3e} s at these speeds (the path is {:.3e} m long); at most {MAX_PLAN_S:.0} s",
                    sc.plan_end(),
                    path_length(&sc.path)
                ),
            ));
        }
        sc.name = self.name.clone().unwrap_or_else(|| {
            std::path::Path::new(origin).file_stem().map_or("scenario".into(), |s| s.to_string_lossy().into_owned())
        });
        if let Some(v) = self.start_time {
            sc.start_time = v;
        }
        if let Some(v) = self.dt {
            sc.dt = v;
        }
        sc.duration = self.duration;
        if let Some(v) = self.residual_window {
            sc.residual_window = v;
        }
        let pl = &self.plant;
        if let Some(m) = &pl.model {
            sc.plant.model = match m.as_str() {
                "spherical" => PlantModel::Spherical,
                "linear" => PlantModel::Linear,
                o => return Err(invalid("plant.model", format!("unknown model `{o}`; use spherical or linear"))),
            };
        }
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        set(&mut sc.plant.cable_length, pl.cable_length);
        set(&mut sc.plant.g, pl.g);
        set(&mut sc.plant.omega, pl.omega);
        set(&mut sc.plant.load_mass, pl.load_mass);
        set(&mut sc.plant.mass_ratio, pl.mass_ratio);
        if let Some(t) = pl.initial_theta {
            sc.initial_theta = Vector2::new(t[0], t[1]);
        }
        if let Some(t) = pl.initial_theta_dot {
            sc.initial_theta_dot = Vector2::new(t[0], t[1]);
        }
        if let Some(k) = &pl.hoist {
            if k.is_empty()
                || k.windows(2).any(|w| w[1][0] <= w[0][0])
                || k.iter().any(|p| !(p[0].is_finite() && p[1].is_finite() && p[1] >= 0.05))
            {
                return Err(invalid("plant.hoist", "[[t, h], ...] with increasing t (s) and h ≥ 0.05 m"));
            }
            let hoist = crate::plant::Hoist { knots: k.iter().map(|p| (p[0], p[1])).collect() };
            sc.plant.cable_length = hoist.at(0.0).0;
            sc.hoist = Some(hoist);
        }
        let se = &self.sensor;
        if let Some(r) = se.rate_hz {
            sc.sensor.rate_hz = if r == 0.0 { None } else { Some(r) };
        }
        if let Some(v) = se.latency_samples {
            sc.sensor.latency_samples = v;
        }
        set(&mut sc.sensor.quantum, se.quantum);
        set(&mut sc.sensor.noise_std, se.noise_std);
        if let Some(v) = se.seed {
            sc.sensor.seed = v;
        }
        let c = &self.controller;
        set(&mut sc.controller.xi, c.xi);
        set(&mut sc.controller.lambda, c.lambda);
        sc.controller.gains = c.gains.map(m2);
        sc.controller.lqr =
            c.lqr.as_ref().map(|l| LqrWeights { q_theta: m2(l.q_theta), q_theta_dot: m2(l.q_theta_dot), r: m2(l.r) });
        set(&mut sc.controller.limits.ldot_min, c.ldot_min);
        set(&mut sc.controller.limits.ldot_max, c.ldot_max);
        sc.controller.limits.tau_ddot_max = c.tau_ddot_max;
        sc.controller.cable_length = c.cable_length;
        set(&mut sc.controller.shaper_damping, c.shaper_damping);
        if let Some(v) = c.plus_vertices {
            sc.controller.plus_vertices = v;
        }
        if let Some(v) = c.plus_slow_segments {
            sc.controller.plus_slow_segments = v;
        }
        set(&mut sc.controller.plus_swing_weight, c.plus_swing_weight);
        sc.controller.plus_vertex_dwell = c.plus_vertex_dwell.or(sc.controller.plus_vertex_dwell);
        set(&mut sc.controller.plus_approach_speed, c.plus_approach_speed);
        set(&mut sc.controller.plus_robustness, c.plus_robustness);
        set(&mut sc.controller.plus_prior_robustness, c.plus_prior_robustness);
        set(&mut sc.controller.plus_identified_robustness, c.plus_identified_robustness);
        set(&mut sc.controller.plus_peak_band, c.plus_peak_band);
        // 0 switches the target off.
        if let Some(v) = c.plus_completion_target {
            sc.controller.plus_completion_target = (v > 0.0).then_some(v);
        }
        if let Some(v) = c.plus_identify {
            sc.controller.plus_identify = v;
        }
        if let Some(k) = &c.plus_time_law {
            sc.controller.plus_time_law = match k.as_str() {
                "planned" => PlusTimeLaw::Planned,
                "shaped" => PlusTimeLaw::Shaped,
                o => return Err(invalid("controller.plus_time_law", format!("`{o}`: use planned or shaped"))),
            };
        }
        if let Some(k) = &c.plus_shaper {
            sc.controller.plus_shaper = match k.as_str() {
                "zv" => crate::shaper::ShaperKind::Zv,
                "zvd" => crate::shaper::ShaperKind::Zvd,
                "ei" => crate::shaper::ShaperKind::Ei,
                o => return Err(invalid("controller.plus_shaper", format!("`{o}`: use zv, zvd or ei"))),
            };
        }
        if let Some(r) = &self.robot {
            if let Some(o) = r.origin_mm {
                if !o.iter().all(|v| v.is_finite() && v.abs() <= MAX_ROBOT_ORIGIN_MM) {
                    return Err(invalid(
                        "robot.origin_mm",
                        format!("must be finite, within ±{MAX_ROBOT_ORIGIN_MM} mm"),
                    ));
                }
                sc.robot.origin_mm = o;
            }
            if let Some(y) = r.yaw_deg {
                if !(y.is_finite() && y.abs() <= 360.0) {
                    return Err(invalid("robot.yaw_deg", "must be finite, within ±360°"));
                }
                sc.robot.yaw_deg = y;
            }
        }
        if let Some(o) = &self.obstacle {
            match (o.point, o.normal) {
                (Some(pt), Some(n)) => {
                    let n = Vector2::new(n[0], n[1]);
                    if !(n.norm() > 0.0 && n.norm().is_finite()) {
                        return Err(invalid("obstacle.normal", "must be a non-zero horizontal vector"));
                    }
                    sc.barrier = Some(sc.default_barrier(Vector2::new(pt[0], pt[1]), n.normalize()));
                }
                (None, None) => sc.add_obstacle(o.segment.unwrap_or(1), o.fraction.unwrap_or(0.75))?,
                _ => return Err(invalid("obstacle.point", "give both point and normal, or neither")),
            }
            if let Some(b) = sc.barrier.as_mut() {
                if let Some(v) = o.height_above_load {
                    b.z_top = -sc.plant.cable_length + v;
                } else {
                    b.z_top = -sc.plant.cable_length + 0.02;
                }
                set(&mut b.thickness, o.thickness);
                set(&mut b.stiffness, o.stiffness);
                set(&mut b.damping, o.damping);
                set(&mut b.friction, o.friction);
            }
        }
        sc.validate()?;
        Ok(sc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_polyline_file_parses_with_defaults() {
        let sc = Scenario::from_toml_str(
            "[path]\nkind = \"polyline\"\npoints = [[0, 0], [0.1, 0]]\naxis_speed = 0.05\n",
            "mine.toml",
        )
        .expect("valid");
        assert_eq!(sc.name, "mine");
        assert!((sc.plan_end() - 2.0).abs() < 1e-12);
        assert_eq!(sc.controller.lambda, 1e-4);
        assert_eq!(sc.plant.cable_length, 0.95);
    }

    /// Another noise seed changes the sensor's seed and nothing else; 0 changes nothing.
    #[test]
    fn a_noise_seed_draws_the_same_case_with_other_noise() {
        let sc = crate::random::random_case(1).scenario;
        assert_eq!(sc.clone().with_noise_seed(0), sc);
        let other = sc.clone().with_noise_seed(3);
        assert_ne!(other.sensor.seed, sc.sensor.seed);
        assert_eq!(Scenario { sensor: SensorParams { seed: sc.sensor.seed, ..other.sensor }, ..other }, sc);
    }

    /// `random-<seed>` names the random family's case of that seed (the sweep's rows), and
    /// nothing else that starts so.
    #[test]
    fn a_random_case_is_a_builtin_by_its_seed() {
        let sc = Scenario::builtin("random-31").expect("a built-in");
        assert_eq!(sc, crate::random::random_case(31).scenario);
        assert_eq!(sc.name, "random-31");
        assert_ne!(sc, Scenario::builtin("random-32").expect("a built-in"));
        for name in ["random-", "random-x", "random--1", "random31", "test3"] {
            assert!(Scenario::builtin(name).is_none(), "{name}");
        }
    }

    #[test]
    fn errors_name_the_field() {
        let cases = [
            ("[path]\nkind = \"spiral\"\n", "path.kind"),
            ("[path]\nkind = \"polyline\"\npoints = [[0, 0]]\naxis_speed = 0.05\n", "path"),
            ("[path]\nkind = \"polyline\"\npoints = [[0, 0], [1, 0]]\n", "path"),
            ("[path]\nkind = \"test1\"\n[plant]\ncable_length = -1\n", "plant.cable_length"),
            ("[path]\nkind = \"test1\"\n[sensor]\nrate_hz = 5000\n", "sensor.rate_hz"),
            ("[path]\nkind = \"test1\"\n[controller]\nlambda = -1\n", "controller.lambda"),
            ("[path]\nkind = \"test1\"\n[controller]\nldot_max = 0.5\n", "controller.ldot_min/ldot_max"),
            ("[path]\nkind = \"test1\"\n[controller]\nldot_min = 1.0\n", "controller.ldot_min/ldot_max"),
            ("[path]\nkind = \"test2\"\n[obstacle]\n", "obstacle"),
            ("[path]\nkind = \"test1\"\npoints = [[0, 0], [1, 0]]\n", "path"),
            ("[path]\nkind = \"test1\"\n[controller]\nplus_time_law = \"fast\"\n", "controller.plus_time_law"),
            (
                "[path]\nkind = \"test1\"\n[controller]\nplus_completion_target = 0.5\n",
                "controller.plus_completion_target",
            ),
            ("[path]\nkind = \"test1\"\n[controller]\nplus_approach_speed = 0\n", "controller.plus_approach_speed"),
            ("[path]\nkind = \"test1\"\n[controller]\nplus_robustness = 0.6\n", "controller.plus_robustness"),
            (
                "[path]\nkind = \"test1\"\n[controller]\nplus_prior_robustness = -0.1\n",
                "controller.plus_prior_robustness",
            ),
            (
                "[path]\nkind = \"test1\"\n[controller]\nplus_identified_robustness = 6\n",
                "controller.plus_identified_robustness",
            ),
            ("[path]\nkind = \"test1\"\n[controller]\nplus_swing_weight = -1\n", "controller.plus_swing_weight"),
            ("[path]\nkind = \"test1\"\n[controller]\nplus_vertex_dwell = 20\n", "controller.plus_vertex_dwell"),
        ];
        for (text, field) in cases {
            match Scenario::from_toml_str(text, "x.toml") {
                Err(ControlError::InvalidField { field: f, .. }) => assert_eq!(f, field, "{text}"),
                other => panic!("{text}: expected InvalidField({field}), got {other:?}"),
            }
        }
    }

    #[test]
    fn syntax_errors_and_unknown_keys_are_reported_with_location() {
        for text in ["[path\nkind=", "[path]\nkind = \"test1\"\n[plant]\ncabel_length = 1\n", "[path]\nkind = 3\n"] {
            match Scenario::from_toml_str(text, "bad.toml") {
                Err(e @ ControlError::ScenarioSyntax { .. }) => {
                    let msg = e.to_string();
                    assert!(msg.contains("bad.toml") && msg.contains("line"), "{msg}");
                }
                other => panic!("{text}: {other:?}"),
            }
        }
    }

    #[test]
    fn drc_plus_settings_parse_and_zero_turns_the_completion_target_off() {
        let text = "[path]\nkind = \"test1\"\n[controller]\nplus_time_law = \"shaped\"\nplus_completion_target = 0\nplus_identify = false\nplus_vertex_dwell = 0.2\n";
        let c = Scenario::from_toml_str(text, "x.toml").unwrap().controller;
        assert_eq!(
            (c.plus_time_law, c.plus_completion_target, c.plus_identify, c.plus_vertex_dwell),
            (PlusTimeLaw::Shaped, None, false, Some(0.2))
        );
        let d = Scenario::test1().controller;
        assert_eq!(
            (d.plus_time_law, d.plus_completion_target, d.plus_identify, d.plus_vertex_dwell),
            (PlusTimeLaw::Planned, Some(1.4), true, None)
        );
    }

    #[test]
    fn obstacle_defaults_sit_at_75_percent_of_the_second_segment() {
        let mut sc = Scenario::test1();
        sc.add_obstacle(1, 0.75).unwrap();
        let b = sc.barrier.unwrap();
        assert!((b.point - Vector2::new(0.047 + 0.75 * 0.1655, 0.75 * 0.167)).norm() < 1e-12);
    }

    fn field_of(text: &str) -> (String, String) {
        match Scenario::from_toml_str(text, "my/scenario.toml") {
            Err(e @ ControlError::InvalidField { .. }) => {
                let msg = e.to_string();
                let ControlError::InvalidField { field, .. } = e else { unreachable!() };
                (field, msg)
            }
            other => panic!("{text}: expected InvalidField, got {other:?}"),
        }
    }

    /// Regression: these aborted `simulate` with a failed allocation (exit 134) or ran for
    /// hours; now each is refused before anything is allocated, naming the field and file.
    #[test]
    fn runs_too_big_to_afford_are_refused_naming_the_field() {
        let line = "[path]\nkind = \"polyline\"\npoints = [[0, 0], [0.1, 0]]\naxis_speed = 0.05\n";
        let cases = [
            (format!("dt = 1e-9\n{line}"), "dt"),
            (format!("dt = 1e-300\n{line}"), "dt"),
            (format!("duration = 3000\ndt = 1e-4\n{line}"), "dt"),
            (format!("start_time = 1e12\n{line}"), "start_time"),
            (format!("start_time = 3500\nresidual_window = 1000\n{line}"), "start_time"),
            (format!("residual_window = 1e300\n{line}"), "residual_window"),
            (line.replace("0.05", "1e-9"), "path.axis_speed"),
            ("[path]\nkind = \"polyline\"\npoints = [[0, 0], [0.1, 0]]\nspeeds = [1e-9]\n".into(), "path.speeds"),
            ("[path]\nkind = \"polyline\"\npoints = [[0, 0], [0.1, 0]]\ndurations = [1e9]\n".into(), "path.durations"),
            (line.replace("[0.1, 0]", "[1e9, 0]"), "path.points"),
            (line.replace("[0.1, 0]", "[1e300, 0]"), "path.points"),
            ("[path]\nkind = \"figure8\"\nperiod = 1e7\n".into(), "path.period"),
            ("[path]\nkind = \"figure8\"\nax = 1e12\n".into(), "path.ax"),
            (format!("{line}[sensor]\nlatency_samples = 1000000000000\n"), "sensor.latency_samples"),
        ];
        for (text, field) in &cases {
            let (f, msg) = field_of(text);
            assert_eq!(&f, field, "{text}");
            assert!(msg.contains("my/scenario.toml") && msg.contains(field), "{msg}");
        }
        let knots: Vec<String> = (0..=MAX_HOIST_KNOTS).map(|k| format!("[{}, 0.95]", k as f64 * 1e-3)).collect();
        let text = format!("[path]\nkind = \"test1\"\n[plant]\nhoist = [{}]\n", knots.join(", "));
        assert_eq!(field_of(&text).0, "plant.hoist");
        let many: Vec<String> = (0..=MAX_PATH_POINTS).map(|k| format!("[{}, 0]", k as f64 * 1e-3)).collect();
        let text = format!("[path]\nkind = \"polyline\"\npoints = [{}]\naxis_speed = 0.05\n", many.join(", "));
        assert_eq!(field_of(&text).0, "path.points");
        // Within the limits: an hour at 1 ms is still a run.
        assert!(Scenario::from_toml_str(&format!("duration = 3599\n{line}"), "x").is_ok());
    }

    /// drc-plus plans its time law over the whole path at dt: bounded separately, so that
    /// DRC can still run a long path.
    #[test]
    fn drc_plus_law_too_big_is_refused() {
        let long = "[path]\nkind = \"polyline\"\npoints = [[0, 0], [60, 0]]\naxis_speed = 0.06\n";
        let sc = Scenario::from_toml_str(long, "long.toml").unwrap();
        match sc.validate_drc_plus() {
            Err(e @ ControlError::InvalidField { .. }) => {
                let msg = e.to_string();
                assert!(msg.contains("long.toml") && msg.contains("`path`") && msg.contains("drc-plus"), "{msg}");
            }
            other => panic!("{other:?}"),
        }
        let fine = "dt = 2e-6\nduration = 4\n[path]\nkind = \"test1\"\n";
        let sc = Scenario::from_toml_str(fine, "fine.toml").unwrap();
        match sc.validate_drc_plus() {
            Err(ControlError::InvalidField { field, .. }) => assert_eq!(field, "dt"),
            other => panic!("{other:?}"),
        }
        assert!(Scenario::test1().validate_drc_plus().is_ok() && Scenario::test2().validate_drc_plus().is_ok());
    }

    /// Regression: `name` is the prefix of the files `--out` writes; `../x` wrote outside it.
    #[test]
    fn names_that_leave_the_output_folder_are_refused() {
        for name in ["../escape", "a/b", "..", "a\\\\b", "", "tab\\tname"] {
            let text = format!("name = \"{name}\"\n[path]\nkind = \"test1\"\n");
            assert_eq!(field_of(&text).0, "name", "{name}");
        }
        let text = "name = \"lab run 3.b\"\n[path]\nkind = \"test1\"\n";
        assert_eq!(Scenario::from_toml_str(text, "x").unwrap().name, "lab run 3.b");
    }

    /// Regression: field errors named the field but not the file.
    #[test]
    fn field_errors_name_the_file() {
        let (_, msg) = field_of("[path]\nkind = \"test1\"\n[plant]\ncable_length = -1\n");
        assert!(msg.contains("my/scenario.toml") && msg.contains("plant.cable_length"), "{msg}");
    }
}
