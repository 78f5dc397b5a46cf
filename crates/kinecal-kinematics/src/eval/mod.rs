//! Forward kinematics and analytic Jacobians, evaluated on a [`Program`] compiled from a [`Robot`](crate::Robot).
//!
//! One formula serves every parameter of every convention (DESIGN.md §1): a rotation element about the unit axis `w`
//! through the point `o` moves the reference point `p` by `w × (p − o)` per radian and turns the frame by `w`; a
//! translation element along `w` moves `p` by `w` per metre and does not turn it. `w` and `o` are read off the running
//! frame at the element, so the Jacobian costs one forward pass plus one cross product per column.
//!
//! All results are in the world frame (the frame the base parameters are expressed in; the robot base frame when the
//! model has no base parameters or the base is left out). Pose Jacobian rows are `[dp; dω]` per configuration.
//!
//! Where things are: [`Program`] (`program.rs`) is a robot compiled by `compile.rs` for one span and parameter
//! selection; `kernel.rs` holds the element loop and the Jacobian column formula, generic over [`Lane`] (`lane.rs`:
//! `f64` or a SIMD group, with the vector sine and cosine of `sin_cos.rs`) and running on [`FrameT`] (`frame.rs`);
//! `batch.rs` holds the batch drivers, `joint_errors.rs` the joint-error layer (compliance under gravity; backlash and periodic terms in
//! `joint_terms.rs`, the approach directions in `directions.rs`) that feeds them effective joint values and
//! completes their Jacobians by the chain rule, `joints.rs` the one check of joint arrays, `workspace.rs` the caller-owned
//! scratch space.

mod batch;
mod compile;
mod directions;
mod frame;
mod gravity_pass;
mod joint_errors;
mod joint_terms;
mod joints;
mod kernel;
mod lane;
mod program;
mod sin_cos;
mod workspace;

pub use batch::{
    fk_batch, identification_jacobian_batch, identification_jacobian_blocked, joint_jacobian_batch,
    positions_batch,
};
pub use directions::{
    approach_directions, check_directions, direction_thresholds, DIRECTION_THRESHOLD_M,
    DIRECTION_THRESHOLD_RAD,
};
pub use frame::{rotation_error, Frame, FrameT};
pub use joint_errors::{
    effective_joints, joint_error_jacobian_batch, joint_torques, EffectiveJoints,
    JointErrorJacobian,
};
pub use joints::{check_joint_values, check_joints, MAX_JOINT_VALUE};
pub use lane::{Lane, JAC_LANES, LANES};
pub use program::{fk, Program};
pub use workspace::Workspace;

/// Which part of the chain to evaluate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Span {
    /// Include the base frame (world ← robot base). Without it, results are in the robot base frame.
    pub base: bool,
    /// Include the tool frame (flange ← TCP). Without it, the reference point is the flange.
    pub tool: bool,
}

impl Default for Span {
    /// World frame to TCP.
    fn default() -> Self {
        Span {
            base: true,
            tool: true,
        }
    }
}

/// What an identification Jacobian differentiates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianKind {
    /// TCP position: 3 rows per configuration.
    Position,
    /// TCP position then small rotation (world frame): 6 rows per configuration.
    Pose,
}

impl JacobianKind {
    /// Rows per configuration.
    pub fn rows(self) -> usize {
        match self {
            JacobianKind::Position => 3,
            JacobianKind::Pose => 6,
        }
    }
}
