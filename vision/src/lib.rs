//! # craneswing-vision
//!
//! The OpenCV swing sensor (250-row band, blob analysis, sub-pixel cable fit, two-view
//! angles). Not built yet: this crate is a placeholder in the workspace so the layout of
//! DESIGN.md holds; the work is tracked in issue 3.

use thiserror::Error;

/// Errors of the vision crate.
#[derive(Debug, Error)]
pub enum VisionError {
    /// The requested capability is not implemented yet (issue 3).
    #[error("vision: {0} is not implemented yet")]
    NotImplemented(&'static str),
}
