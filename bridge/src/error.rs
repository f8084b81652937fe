//! The bridge crate's one error type.

use std::path::PathBuf;
use thiserror::Error;

/// Everything the bridge library can fail with.
#[derive(Debug, Error)]
pub enum BridgeError {
    /// A control-crate error (bad scenario, diverged simulation, …).
    #[error(transparent)]
    Control(#[from] craneswing_control::ControlError),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Writing a CSV file failed.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The CSV writer's error.
        source: csv::Error,
    },
    /// A vision-crate error (bad rig, unreadable recording, camera failure).
    #[error(transparent)]
    Vision(#[from] craneswing_vision::VisionError),
    /// An inconsistent configuration (a controller that cannot run live, a missing camera).
    #[error("{0}")]
    Config(String),
    /// Drawing a plot failed (including: no usable font for the labels).
    #[error("plot {path}: {message}")]
    Plot {
        /// The PNG being drawn.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Shorthand for results in this crate.
pub type Result<T> = std::result::Result<T, BridgeError>;
