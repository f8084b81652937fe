//! # craneswing-bridge
//!
//! The live side of craneswing: the `craneswing` binary, the real-time pipeline around the
//! control crate's `Runtime` (camera threads, lock-free channels, the 1 kHz loop, the UDP
//! robot link, the real-time option), `robot-sim`, and the reports (comparison tables, the
//! JSON metrics contract, CSV time series, plots).

#![deny(missing_docs)]

pub mod clock;
pub mod demo;
pub mod error;
pub mod offline_report;
pub mod parallel;
pub mod pipeline;
pub mod plot;
/// Protocol v1, now in `craneswing-link` (re-exported so existing paths keep working).
pub use craneswing_link::v1 as protocol;
pub mod progress;
pub mod render_args;
pub mod report;
pub mod robot_sim;
pub mod rt;
pub mod stats;
pub mod stdout;
pub mod vcam;

pub use error::BridgeError;
