//! # craneswing-control
//!
//! The control half of craneswing: planned paths `q_ref(l)`, Delayed Reference Control
//! (DRC, the seed paper's section 3), input-shaping baselines, and a crane simulator
//! (3-D spherical pendulum on a platform driven by an industrial position loop, with a
//! sensor model and a compliant obstacle). No OpenCV, no threads, no sockets: every
//! algorithm is a pure struct stepped by its caller.
//!
//! Conventions (docs/conventions.md): world X, Y horizontal, Z up; SI units; swing angles are
//! projection angles `θ_X = atan2(d_x, −d_z)`, `θ_Y = atan2(d_y, −d_z)`.

#![deny(missing_docs)]

pub mod bound;
pub mod drc;
pub mod error;
pub mod estimator;
pub mod identify;
pub mod path;
pub mod plant;
pub mod plus;
pub mod random;
pub mod runtime;
pub mod scenario;
pub mod sensor;
pub mod shaper;
pub mod sim;
pub mod sweep;
pub mod timelaw;

pub use drc::{damping_gain, lqr_gains, Drc, DrcConfig, DrcLimits, DrcOutput, LqrWeights};
pub use error::{ControlError, Result};
pub use path::{FigureEight, PlannedPath, Polyline};
pub use plant::{Barrier, Hoist, Plant, PlantModel, PlantParams, PlantState};
pub use runtime::{EndReason, Runtime, RuntimeSettings, Tick};
pub use scenario::{ControllerParams, RobotMount, Scenario};
pub use sensor::{SensorParams, SwingSample, SwingSensor};
pub use shaper::{Shaper, ShaperKind};
pub use sim::{
    drc_plus_for, metrics_of, scenario_gains, simulate, simulate_with, simulate_with_progress, Controller, Disturbance,
    DisturbedRun, Metrics, NoDisturbance, Run, Sample,
};
