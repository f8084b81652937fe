//! The one controller runtime: every rule of a running controller, for `simulate` and for
//! the live loop alike.
//!
//! [`Runtime`] owns the controller choice (off, drc, drc-plus or a shaper) and decides, in one
//! place:
//! - **the first sample:** a controller that acts on the swing (drc, drc-plus) holds the plan
//!   at its start until the first valid swing sample has arrived: the crane does not move
//!   blind. The time-based ones (off, the shapers) start at `start_time` regardless;
//! - **stale swing data:** when the newest valid sample is older than
//!   [`RuntimeSettings::stale_after_s`], drc and drc-plus hold `l` (the reference stays at its
//!   point on the path), flagged `HOLD | STALE_SWING`; they move on when fresh data returns;
//! - **link loss:** no robot state for [`RuntimeSettings::link_timeout_s`] holds every
//!   controller (`HOLD | LINK_LOST`); after another timeout the run ends with
//!   [`EndReason::LinkLost`];
//! - **missed ticks:** the robot kept the last reference meanwhile, so every controller holds
//!   for that long and then takes one ordinary step (stepping the whole gap at once would make
//!   the reference jump along the path and the platform cut across it);
//! - **hoisting:** gains (eq. 17), the estimator and drc-plus follow the cable length the
//!   robot reports, scaled by the scenario's belief ratio;
//! - **the end:** when `l` reaches the path's end (less a shaper's delay) and the residual
//!   window has passed (unless the scenario fixes a duration), at the time limit, on link loss,
//!   or when no valid swing sample arrived for [`RuntimeSettings::swing_timeout_s`].
//!
//! Its inputs are the time, the newest swing sample with its capture time, the robot's state
//! and missed ticks; its output is the reference, the flags and the log row. It knows nothing
//! of threads, sockets or clocks: `simulate` steps it in simulated time, the live loop in
//! real time, and the robot-clocked links in the robot's time.

use crate::drc::{Drc, DrcConfig};
use crate::error::Result;
use crate::plus::{DrcPlusLoop, PlanRequest, PlusEvent, SolvedPlan};
use crate::scenario::Scenario;
use crate::shaper::Shaper;
use crate::sim::{drc_plus_for, scenario_gains, Controller};
use nalgebra::{Matrix2, Vector2};

/// Default bound on the age of the swing sample in use (s).
pub const DEFAULT_STALE_AFTER_S: f64 = 0.1;
/// Default robot-link silence that counts as lost (s).
pub const DEFAULT_LINK_TIMEOUT_S: f64 = 0.1;
/// Default time without any valid swing sample after which a run ends (s).
pub const DEFAULT_SWING_TIMEOUT_S: f64 = 5.0;
/// `l` within this of 0 counts as the path's start (s): the pre-start clock sums 1 ms steps.
const PRE_START_TOLERANCE_S: f64 = 1e-9;
/// Reported cable-length changes smaller than this are not followed (m): the gains and the
/// estimator's model are rebuilt at most once per 0.1 mm of hoisting.
const CABLE_FOLLOW_STEP_M: f64 = 1e-4;
/// Reported cable lengths below this are taken as a robot that does not report one (m).
const MIN_REPORTED_CABLE_M: f64 = 0.05;

/// Reference and log flags. Bits 0–2 are protocol v1's reference flags and go to the robot;
/// the others are for the log only.
pub mod flags {
    /// The reference is being held (stale swing data, link loss, a missed tick).
    pub const HOLD: u32 = 1 << 0;
    /// The swing data is stale (or there has been none yet).
    pub const STALE_SWING: u32 = 1 << 1;
    /// The final reference: the controller is stopping.
    pub const STOP: u32 = 1 << 2;
    /// No robot state for the link timeout (log only).
    pub const LINK_LOST: u32 = 1 << 3;
    /// Ticks before this one were missed and held (log only).
    pub const MISSED: u32 = 1 << 4;
    /// The bits that protocol v1 carries to the robot.
    pub const PROTOCOL_MASK: u32 = HOLD | STALE_SWING | STOP;
    const NAMES: [(u32, &str); 5] =
        [(HOLD, "HOLD"), (STALE_SWING, "STALE_SWING"), (STOP, "STOP"), (LINK_LOST, "LINK_LOST"), (MISSED, "MISSED")];

    /// The flags by name, `|`-separated (`HOLD|STALE_SWING`); empty when none is set.
    pub fn names(bits: u32) -> String {
        let mut s = String::new();
        for (bit, name) in NAMES {
            if bits & bit != 0 {
                if !s.is_empty() {
                    s.push('|');
                }
                s.push_str(name);
            }
        }
        s
    }
}

/// The runtime's rules that are not in the scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RuntimeSettings {
    /// Swing data older than this is stale (s).
    pub stale_after_s: f64,
    /// Robot-link silence that counts as lost (s).
    pub link_timeout_s: f64,
    /// End the run when no valid swing sample arrived for this long (s); `None`: never.
    pub swing_timeout_s: Option<f64>,
    /// End the run at this time (s since the runtime's clock zero).
    pub max_time_s: f64,
    /// Hand drc-plus replans out ([`Runtime::take_plan_request`]) instead of solving them in
    /// the step: a live loop solves them on another thread.
    pub defer_replans: bool,
}

impl RuntimeSettings {
    /// The defaults for a scenario: 100 ms stale bound and link timeout, 5 s swing timeout,
    /// the simulator's time cap (start + 2 L + residual window + 2 s, or the fixed duration).
    pub fn for_scenario(sc: &Scenario) -> Self {
        Self {
            stale_after_s: DEFAULT_STALE_AFTER_S,
            link_timeout_s: DEFAULT_LINK_TIMEOUT_S,
            swing_timeout_s: Some(DEFAULT_SWING_TIMEOUT_S),
            max_time_s: (sc.sim_duration() / sc.dt).ceil() * sc.dt,
            defer_replans: false,
        }
    }
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndReason {
    /// The plan completed and its residual window (or the fixed duration) passed.
    Completed,
    /// The time limit was reached first.
    TimeLimit,
    /// The robot link was silent for two timeouts; `heard` is false when it never answered.
    LinkLost {
        /// Whether any robot state had arrived before.
        heard: bool,
    },
    /// No valid swing sample for the swing timeout; `seen` is false when there never was one.
    NoSwing {
        /// Whether any valid sample had arrived before.
        seen: bool,
    },
    /// The caller stopped the run ([`Runtime::abort`]): a fault outside the runtime.
    Aborted,
}

impl EndReason {
    /// True for the endings that are faults (link lost, no swing data).
    pub fn is_fault(self) -> bool {
        matches!(self, EndReason::LinkLost { .. } | EndReason::NoSwing { .. } | EndReason::Aborted)
    }
}

/// One tick's output: the reference to send and its log row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// Tick time (s, the runtime's clock).
    pub t: f64,
    /// Reference to send, a point of the planned path (m).
    pub q_ref: Vector2<f64>,
    /// τ (s); 0 for the time-based controllers.
    pub tau: f64,
    /// Path parameter of the reference (s).
    pub l: f64,
    /// [`flags`] of this tick.
    pub flags: u32,
    /// The swing sample in use (rad), if a fresh one exists.
    pub theta: Option<Vector2<f64>>,
    /// Age of the newest valid swing sample at this tick (s), if any.
    pub swing_age_s: Option<f64>,
    /// The robot's last reported position (m), if any.
    pub q: Option<Vector2<f64>>,
    /// Set on the run's last tick.
    pub end: Option<EndReason>,
}

/// Counters over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RuntimeCounts {
    /// Ticks stepped (missed ones not included).
    pub ticks: u64,
    /// Ticks missed (and held).
    pub missed_ticks: u64,
    /// Ticks held for stale swing data (or before the first sample).
    pub stale_ticks: u64,
    /// Ticks held for a silent robot link.
    pub link_lost_ticks: u64,
    /// Valid swing samples taken.
    pub swing_samples: u64,
    /// Swing samples refused (non-finite, or not newer than the last).
    pub swing_refused: u64,
}

enum Outer {
    Off,
    Drc(Drc),
    Shaped(Shaper),
    Plus(Box<DrcPlusLoop>),
}

/// The controller runtime (module doc).
pub struct Runtime {
    sc: Scenario,
    controller: Controller,
    settings: RuntimeSettings,
    outer: Outer,
    gains: Option<Matrix2<f64>>,
    /// A shaper's added delay (s); 0 otherwise.
    extra_delay: f64,
    /// Time the time-based controllers have been held (s): their `l` is `t − start − held`.
    held_s: f64,
    /// The latest tick's time (s).
    last_t: f64,
    /// Newest valid swing sample: (capture time, θ), and whether drc-plus has seen it.
    swing: Option<(f64, Vector2<f64>)>,
    swing_observed: bool,
    /// Robot: time of the last state, position, and the cable length followed.
    robot_heard: Option<f64>,
    robot_q: Option<Vector2<f64>>,
    followed_cable_length: f64,
    belief_ratio: f64,
    /// First tick's time (s).
    t_first: Option<f64>,
    completed_at: Option<f64>,
    link_lost_at: Option<f64>,
    ended: Option<EndReason>,
    last: Option<Tick>,
    counts: RuntimeCounts,
}

impl Runtime {
    /// A runtime for a scenario and controller; the scenario is validated here.
    pub fn new(sc: &Scenario, controller: Controller, settings: RuntimeSettings) -> Result<Self> {
        sc.validate()?;
        for (field, v) in [("stale_after_s", settings.stale_after_s), ("link_timeout_s", settings.link_timeout_s)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(crate::error::invalid(
                    &format!("runtime.{field}"),
                    format!("must be a positive number of seconds, got {v}"),
                ));
            }
        }
        let t0 = sc.start_time;
        let mut gains = None;
        let outer = match controller {
            Controller::Off => Outer::Off,
            Controller::Drc => {
                let k = scenario_gains(sc)?;
                gains = Some(k);
                Outer::Drc(Drc::new(
                    DrcConfig { gains: k, lambda: sc.controller.lambda, limits: sc.controller.limits },
                    -t0,
                ))
            }
            Controller::DrcPlus => {
                gains = Some(scenario_gains(sc)?);
                let mut p = drc_plus_for(sc, 0.0)?;
                p.defer_replans = settings.defer_replans;
                Outer::Plus(Box::new(p))
            }
            c => {
                let wn = (sc.plant.g / sc.model_cable_length()).sqrt();
                let kind = c
                    .shaper_kind()
                    .ok_or_else(|| crate::error::invalid("controller", format!("{} is not a shaper", c.name())))?;
                Outer::Shaped(Shaper::design(kind, wn, sc.controller.shaper_damping))
            }
        };
        let extra_delay = match &outer {
            Outer::Shaped(s) => s.duration(),
            _ => 0.0,
        };
        Ok(Self {
            controller,
            settings,
            outer,
            gains,
            extra_delay,
            held_s: 0.0,
            last_t: 0.0,
            swing: None,
            swing_observed: true,
            robot_heard: None,
            robot_q: None,
            followed_cable_length: sc.model_cable_length(),
            belief_ratio: sc.model_cable_length() / sc.plant.cable_length,
            t_first: None,
            completed_at: None,
            link_lost_at: None,
            ended: None,
            last: None,
            counts: RuntimeCounts::default(),
            sc: sc.clone(),
        })
    }

    /// The controller running.
    pub fn controller(&self) -> Controller {
        self.controller
    }

    /// The scenario it runs.
    pub fn scenario(&self) -> &Scenario {
        &self.sc
    }

    /// The DRC gains in use at the start, for drc and drc-plus (m/s).
    pub fn gains(&self) -> Option<Matrix2<f64>> {
        self.gains
    }

    /// A shaper's added delay (s): completion is `l − extra_delay ≥ L`.
    pub fn extra_delay(&self) -> f64 {
        self.extra_delay
    }

    /// When `l` first reached the path's end (s), if it has.
    pub fn completed_at(&self) -> Option<f64> {
        self.completed_at
    }

    /// Counters so far.
    pub fn counts(&self) -> RuntimeCounts {
        self.counts
    }

    /// Why the run ended, once it has.
    pub fn ended(&self) -> Option<EndReason> {
        self.ended
    }

    /// The last tick's output.
    pub fn last(&self) -> Option<&Tick> {
        self.last.as_ref()
    }

    /// drc-plus's own decisions (identification, replans), in order.
    pub fn plus_events(&self) -> &[PlusEvent] {
        match &self.outer {
            Outer::Plus(p) => &p.events,
            _ => &[],
        }
    }

    /// drc-plus's controller and estimator, for inspection.
    pub fn plus(&self) -> Option<&DrcPlusLoop> {
        match &self.outer {
            Outer::Plus(p) => Some(p),
            _ => None,
        }
    }

    /// A valid swing sample captured at `t_capture` (s, the runtime's clock). Non-finite
    /// values and samples not newer than the newest are refused and counted.
    /// The same sample offered again (a sensor that holds its value) is ignored.
    pub fn swing(&mut self, t_capture: f64, theta: Vector2<f64>) {
        if self.swing.is_some_and(|(t, _)| t == t_capture) {
            return;
        }
        let newer = self.swing.is_none_or(|(t, _)| t_capture > t);
        if !(t_capture.is_finite() && theta.x.is_finite() && theta.y.is_finite() && newer) {
            self.counts.swing_refused += 1;
            return;
        }
        self.swing = Some((t_capture, theta));
        self.swing_observed = false;
        self.counts.swing_samples += 1;
    }

    /// A valid robot state received at `t` (s): the platform position (m) and the cable
    /// length it reports (m), if it reports one.
    pub fn robot_state(&mut self, t: f64, q: Vector2<f64>, cable_length: Option<f64>) {
        self.robot_heard = Some(t);
        self.robot_q = Some(q);
        let Some(h) = cable_length.filter(|h| h.is_finite() && *h > MIN_REPORTED_CABLE_M) else { return };
        let h_model = h * self.belief_ratio;
        if self.sc.gains_follow_cable_length() && (h_model - self.followed_cable_length).abs() > CABLE_FOLLOW_STEP_M {
            self.followed_cable_length = h_model;
            let k = self.sc.damping_gains(h_model);
            match &mut self.outer {
                Outer::Drc(d) => d.set_gains(k),
                Outer::Plus(p) => p.follow_cable_length(h_model, k),
                _ => {}
            }
        }
    }

    /// End the run now (a fault the caller found: a camera, a socket): the next tick holds
    /// the reference, flagged `STOP`, with [`EndReason::Aborted`].
    pub fn abort(&mut self) {
        self.ended.get_or_insert(EndReason::Aborted);
    }

    /// With `defer_replans`: a drc-plus replan to solve elsewhere, `(id, request)`.
    pub fn take_plan_request(&mut self) -> Option<(u64, PlanRequest)> {
        match &mut self.outer {
            Outer::Plus(p) => p.take_request(),
            _ => None,
        }
    }

    /// A solved replan handed back at `t` (s); put in force if it is the one awaited.
    pub fn offer_plan(&mut self, t: f64, id: u64, plan: SolvedPlan) {
        if let Outer::Plus(p) = &mut self.outer {
            p.offer(t, id, plan);
        }
    }

    /// One control tick at `t` (s), after `missed` ticks that could not run (held). The
    /// output is applied during `[t, t + dt)`. After the run has ended, the last output is
    /// repeated, held and flagged `STOP`.
    pub fn tick(&mut self, t: f64, missed: u32) -> Tick {
        if self.ended.is_some() {
            return self.stop_tick(t);
        }
        let dt = self.sc.dt;
        let t_first = *self.t_first.get_or_insert(t);
        self.last_t = t;
        self.counts.ticks += 1;
        self.counts.missed_ticks += missed as u64;
        let mut flags = 0;
        // Missed ticks: the robot held the last reference; every controller holds as long.
        if missed > 0 {
            flags |= flags::MISSED;
            self.hold(t, missed as f64 * dt);
        }
        if let Outer::Plus(p) = &mut self.outer {
            if let (Some((tc, theta)), false) = (self.swing, self.swing_observed) {
                p.observe(tc, theta);
            }
        }
        self.swing_observed = true;
        let link_down = t - self.robot_heard.unwrap_or(t_first) > self.settings.link_timeout_s;
        let fresh = self.swing.filter(|(tc, _)| t - tc <= self.settings.stale_after_s).map(|s| s.1);
        let uses_swing = matches!(self.outer, Outer::Drc(_) | Outer::Plus(_));
        let (q_ref, tau, l) = match fresh {
            _ if link_down => {
                flags |= flags::HOLD | flags::LINK_LOST;
                self.counts.link_lost_ticks += 1;
                self.hold_step(t, dt)
            }
            None if uses_swing && self.plan_starting(dt) => {
                flags |= flags::HOLD | flags::STALE_SWING;
                self.counts.stale_ticks += 1;
                self.hold_step(t, dt)
            }
            theta => self.step(t, dt, theta.unwrap_or_else(Vector2::zeros)),
        };
        let end = self.end_rule(t, l, link_down);
        if end.is_some() {
            flags |= flags::STOP | flags::HOLD;
        }
        self.ended = end;
        let tick = Tick {
            t,
            q_ref,
            tau,
            l,
            flags,
            theta: fresh,
            swing_age_s: self.swing.map(|(tc, _)| t - tc),
            q: self.robot_q,
            end,
        };
        self.last = Some(tick);
        tick
    }

    /// Whether a step of `dt` would take the reference onto the path (l > 0). Before that,
    /// stale or missing swing data holds nothing: the platform does not move yet, and the
    /// plan keeps its start time when the first sample arrives in time.
    fn plan_starting(&self, dt: f64) -> bool {
        let l = match &self.outer {
            Outer::Drc(d) => d.l(),
            Outer::Plus(p) => p.controller.l(),
            Outer::Off | Outer::Shaped(_) => self.last_t - self.sc.start_time - self.held_s,
        };
        l + dt > PRE_START_TOLERANCE_S
    }

    /// Hold every controller for `span` seconds (missed ticks): `l` stays.
    fn hold(&mut self, t: f64, span: f64) {
        let path = &self.sc.path;
        match &mut self.outer {
            Outer::Drc(d) => {
                d.hold(span, path);
            }
            Outer::Plus(p) => {
                p.hold(t, span, path);
            }
            Outer::Off | Outer::Shaped(_) => self.held_s += span,
        }
    }

    /// One ordinary step with the swing `theta` (ignored by the time-based controllers).
    fn step(&mut self, t: f64, dt: f64, theta: Vector2<f64>) -> (Vector2<f64>, f64, f64) {
        let path = &self.sc.path;
        match &mut self.outer {
            Outer::Off => {
                let l = t - self.sc.start_time - self.held_s;
                (path.position(l), 0.0, l)
            }
            Outer::Shaped(s) => {
                let l = t - self.sc.start_time - self.held_s;
                (s.shape(l, |tt| path.position(tt)), 0.0, l)
            }
            Outer::Drc(d) => {
                let o = d.step(dt, theta, path);
                (o.q_ref, o.tau, o.l)
            }
            Outer::Plus(p) => {
                let o = p.step(t + dt, dt, path);
                (o.q_ref, o.tau, o.l)
            }
        }
    }

    /// One held step: the reference stays at its point on the path.
    fn hold_step(&mut self, t: f64, dt: f64) -> (Vector2<f64>, f64, f64) {
        let path = &self.sc.path;
        match &mut self.outer {
            Outer::Drc(d) => {
                let o = d.hold(dt, path);
                (o.q_ref, o.tau, o.l)
            }
            Outer::Plus(p) => {
                let o = p.hold(t + dt, dt, path);
                (o.q_ref, o.tau, o.l)
            }
            Outer::Off | Outer::Shaped(_) => {
                self.held_s += dt;
                let l = t - self.sc.start_time - self.held_s;
                match &self.outer {
                    Outer::Shaped(s) => (s.shape(l, |tt| path.position(tt)), 0.0, l),
                    _ => (path.position(l), 0.0, l),
                }
            }
        }
    }

    fn end_rule(&mut self, t: f64, l: f64, link_down: bool) -> Option<EndReason> {
        if self.completed_at.is_none() && l - self.extra_delay >= self.sc.path.end() {
            self.completed_at = Some(t);
        }
        if let Some(tc) = self.completed_at {
            if self.sc.duration.is_none() && t >= tc + self.sc.residual_window {
                return Some(EndReason::Completed);
            }
        }
        if link_down {
            let since = *self.link_lost_at.get_or_insert(t);
            if t - since >= self.settings.link_timeout_s {
                return Some(EndReason::LinkLost { heard: self.robot_heard.is_some() });
            }
        } else {
            self.link_lost_at = None;
        }
        if let Some(limit) = self.settings.swing_timeout_s {
            let last = self.swing.map_or(self.t_first.unwrap_or(t), |s| s.0);
            if t - last >= limit {
                return Some(EndReason::NoSwing { seen: self.swing.is_some() });
            }
        }
        if t >= self.settings.max_time_s - 0.5 * self.sc.dt {
            return Some(if self.completed_at.is_some() { EndReason::Completed } else { EndReason::TimeLimit });
        }
        None
    }

    fn stop_tick(&mut self, t: f64) -> Tick {
        let mut tick = self.last.unwrap_or(Tick {
            t,
            q_ref: self.sc.path.start(),
            tau: 0.0,
            l: -self.sc.start_time,
            flags: 0,
            theta: None,
            swing_age_s: None,
            q: self.robot_q,
            end: self.ended,
        });
        tick.t = t;
        tick.flags |= flags::STOP | flags::HOLD;
        tick.end = self.ended;
        tick
    }
}
