//! The control crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `craneswing-control`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControlError {
    /// A scenario file is not valid TOML, or a field has the wrong type or an unknown name.
    /// The message carries the TOML parser's location (line, column, key).
    #[error("scenario {origin}: {message}")]
    ScenarioSyntax {
        /// Where the text came from (a file path, or `<string>`).
        origin: String,
        /// The parser's description, naming the offending key.
        message: String,
    },
    /// A scenario field parsed but its value is out of range, inconsistent with another field,
    /// or implies more steps or memory than a run can afford.
    #[error("scenario {}field `{field}`: {message}", in_file(.origin))]
    InvalidField {
        /// The scenario file (empty for a built-in or a scenario built in code).
        origin: String,
        /// Dotted name of the field, as written in the scenario file (`path.points`).
        field: String,
        /// What is wrong and what is expected.
        message: String,
    },
    /// A path could not be built: fewer than two points, a non-finite coordinate,
    /// a non-positive segment duration or speed.
    #[error("invalid path: {0}")]
    InvalidPath(String),
    /// LQR synthesis found no stabilising solution (bad weights or a non-converging iteration).
    #[error("LQR synthesis failed: {0}")]
    Lqr(String),
    /// The simulation state became non-finite (an unstable controller or absurd parameters).
    #[error("simulation diverged at t = {t:.3} s")]
    Diverged {
        /// Simulation time of the first non-finite state (s).
        t: f64,
    },
    /// A simulated drc-plus replan delay that is not above 0 and below the time after which
    /// a replan is given up: every replan would be dropped, silently.
    #[error("replan delay {0} s: give one above 0 and below {max} s (a replan not back by then is given up)", max = crate::plus::REPLAN_TIMEOUT_S)]
    InvalidReplanDelay(f64),
}

/// Shorthand for results in this crate.
pub type Result<T> = std::result::Result<T, ControlError>;

/// Build an [`ControlError::InvalidField`] (its file is filled in by [`ControlError::in_file`]).
pub(crate) fn invalid(field: &str, message: impl Into<String>) -> ControlError {
    ControlError::InvalidField { origin: String::new(), field: field.to_string(), message: message.into() }
}

/// `"FILE: "` for a named origin, nothing otherwise.
fn in_file(origin: &str) -> String {
    if origin.is_empty() {
        String::new()
    } else {
        format!("{origin}: ")
    }
}

impl ControlError {
    /// The same error, naming `origin` (a scenario file) if it does not name one yet.
    pub fn in_file(self, origin: &str) -> Self {
        match self {
            ControlError::InvalidField { origin: o, field, message } if o.is_empty() => {
                ControlError::InvalidField { origin: origin.to_string(), field, message }
            }
            other => other,
        }
    }
}
