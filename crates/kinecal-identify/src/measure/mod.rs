//! Measurement models of a serial robot, built on `kinecal-kinematics`: TCP position, full pose, relative
//! displacements between poses (Hayes 2002) and known or unknown target points.
//!
//! Every model's parameters are the robot's parameters (names, units, nominal and current values, identify flags from
//! the [`Robot`](kinecal_kinematics::Robot)) followed by any parameters the model adds itself. Predictions are the TCP
//! of the world ← TCP chain (`Span::default()`): if the robot's `base.*` parameters are marked for identification
//! they play the role of the unknown measuring frame. Joint arrays are row-major `n × J` in SI units; measured points
//! are row-major `n × 3` in metres.
//!
//! * [`PositionModel`], [`PoseModel`], [`DisplacementModel`], [`TargetModel`]: the models;
//! * [`FixedPointModel`] (the tool point in unknown sockets, known distances between them) and [`PlaneModel`] (the
//!   tool point on known or unknown planes): measurements without a tracker, with [`constraint_notes`] saying what
//!   such data cannot determine;
//! * [`MeasurementKind`], [`MeasurementSet`], [`build_model`]: a measurement set in arrays (a file, a Python call) and
//!   the model it makes — the one place where a kind name becomes a model.

mod base;
mod chain;
mod chunks;
mod displacement;
mod fixed_point;
mod gram;
mod notes;
mod plane;
mod points;
mod pose;
mod position;
mod repeats;
mod set;
mod target;

pub use displacement::DisplacementModel;
pub use fixed_point::{FixedPointModel, SocketDistance};
pub use notes::constraint_notes;
pub use plane::PlaneModel;
pub use points::PointsModel;
pub use pose::{rotations_from_quaternions, PoseModel, ROTATION_TOLERANCE};
pub use position::PositionModel;
pub use repeats::{average_repeats, group_rows, Averaged, Repeats, REPEAT_RESOLUTION};
pub use set::{build_model, check_values, MeasurementKind, MeasurementSet, Sigmas};
pub use target::TargetModel;

use crate::error::{check_finite, shape, Result};

/// Check a row-major `n × 3` array of points (m): length and finiteness, errors naming `what`.
pub(crate) fn check_points(what: &str, v: &[f64], n: usize) -> Result<()> {
    if v.len() != 3 * n {
        return Err(shape(
            what,
            format!("length 3·{n} (n × 3, metres)"),
            v.len().to_string(),
        ));
    }
    check_finite(what, v, 3)
}
