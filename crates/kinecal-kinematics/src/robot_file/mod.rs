//! The TOML robot description file (docs/formats.md): reading with errors that name the file, line and field, and
//! writing a model back (for calibrated robots).
//!
//! The reader (`read.rs`) maps the file onto a [`RobotSpec`](crate::RobotSpec) and leaves its validation to
//! [`Robot::new`](crate::Robot::new), adding the file, line and the file's field name to its errors; the writer
//! (`write.rs`) is its inverse.

mod gravity;
mod joint_terms;
mod read;
pub mod urdf;
mod write;

pub use read::{load, parse};
pub use write::{to_toml, FileUnits};

use crate::robot::Robot;

/// A robot read from a file, with the file's descriptive fields.
#[derive(Clone, Debug)]
pub struct RobotFile {
    /// The model (nominal values from the file, identify flags from `[identify]`).
    pub robot: Robot,
    /// `description`, if given.
    pub description: Option<String>,
    /// `source`, if given.
    pub source: Option<String>,
    /// Which identify set the robot carries and where it comes from, in words (results report it).
    pub identify_source: String,
}
