//! The error type of the inverse-kinematics module.

use crate::error::KinematicsError;

/// Everything an inverse-kinematics call can report instead of a solution.
///
/// Messages name the quantity at fault and its value (SI units), so they can be shown to a user as they are.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IkError {
    /// A model, shape or value error from the kinematics core (wrong lengths, NaN, unknown parameter, ...).
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// The solver does not apply to this robot; `reason` names the failing structural condition.
    #[error("no closed-form inverse kinematics for this robot: {reason}")]
    NotApplicable {
        /// The condition that failed, with the measured deviation.
        reason: String,
    },
    /// No joint configuration reaches the target (before joint limits are considered).
    #[error("target unreachable: {reason} (short by {distance} m)")]
    Unreachable {
        /// What cannot be reached, in words.
        reason: String,
        /// How far the target (or the wrist centre) lies outside the reachable set, metres.
        distance: f64,
    },
    /// The target is reachable, but every solution violates a joint limit.
    #[error(
        "all {solutions} solutions violate joint limits; e.g. joint {joint} needs {value} rad, limits [{min}, {max}]"
    )]
    OutsideLimits {
        /// How many solutions were found before the limits were applied.
        solutions: usize,
        /// 1-based joint number of the first violation of the first solution.
        joint: usize,
        /// The joint value that solution needs (rad or m, the nearest turn to the limits).
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
    },
    /// Every solution is at a singularity and singular solutions were asked to be rejected.
    #[error("target at a singularity: {reason} (measure {measure})")]
    Singular {
        /// Which singularity (shoulder, elbow, wrist).
        reason: String,
        /// The vanishing quantity (a sine, or a distance in metres).
        measure: f64,
    },
    /// The numerical solver stopped without reaching the tolerances; the remaining error is reported.
    #[error(
        "inverse kinematics did not converge after {iterations} iterations: remaining position error {position_error} m, orientation error {orientation_error} rad"
    )]
    NotConverged {
        /// Jacobian evaluations made.
        iterations: usize,
        /// Remaining TCP position error, metres.
        position_error: f64,
        /// Remaining TCP orientation error (rotation angle), radians; 0 for position-only solves.
        orientation_error: f64,
    },
    /// The readings of a solution could not be found from its effective joint values: the inversion of the
    /// joint-error layer (compliance, ...) stalled or ran out of iterations (a layer too compliant to invert).
    #[error(
        "joint-error layer not inverted after {iterations} iterations: remaining joint error {residual} rad (or m) at joint {joint}"
    )]
    JointErrorsNotInverted {
        /// Evaluations of the joint-error layer made.
        iterations: usize,
        /// 1-based joint with the largest remaining error.
        joint: usize,
        /// `max_j |effective(q)ⱼ − q_eff*ⱼ|` at the last iterate (rad, or m for a prismatic joint).
        residual: f64,
    },
    /// A target pose that is not a rigid transform.
    #[error("`{what}` row {index}: {reason}")]
    InvalidTarget {
        /// The argument, e.g. `poses`.
        what: String,
        /// 1-based row (pose) number.
        index: usize,
        /// What is wrong, e.g. "rotation not orthonormal (|RᵀR − I| = 0.01)".
        reason: String,
    },
    /// An option outside its valid range.
    #[error("option `{name}`: {reason}")]
    InvalidOption {
        /// The option's field name.
        name: String,
        /// What is wrong.
        reason: String,
    },
}

/// Result alias of the inverse-kinematics module.
pub type IkResult<T> = std::result::Result<T, IkError>;

pub(crate) fn not_applicable(reason: impl Into<String>) -> IkError {
    IkError::NotApplicable {
        reason: reason.into(),
    }
}

pub(crate) fn invalid_option(name: &str, reason: impl Into<String>) -> IkError {
    IkError::InvalidOption {
        name: name.to_string(),
        reason: reason.into(),
    }
}
