//! Inverse kinematics: closed forms for six-axis arms, a numerical solver for any chain (calibrated models
//! included), compensation by corrected ("fake") targets, and configurations that probe a point.
//!
//! * [`ClosedForm`] — every solution (up to 8 per turn) of a 6R arm with a spherical wrist and the usual shoulder,
//!   elbow and wrist offsets (KUKA, ABB, Fanuc, Stäubli, PUMA, Meca500), or of a Universal-Robots-type arm (axes
//!   2, 3, 4 parallel). The structure is read off the model's joint axes, so DH, modified DH, joint offsets and gains,
//!   base and tool frames are handled; other robots are refused with the failing condition
//!   ([`IkError::NotApplicable`]).
//! * [`Numerical`] — damped least squares (Levenberg–Marquardt) on a [`Program`]'s forward kinematics and joint
//!   Jacobian, with joint limits, full pose or position only: the geometry (joint values are the effective ones).
//! * [`IkSolver`] — the closed form when the model has one, otherwise the numerical solver seeded by the closed
//!   form of the model's nominal values (a calibrated robot) or by given configurations.
//!   A robot with active joint errors (compliance under gravity, with its payload) is solved through its
//!   joint-error layer: the geometry for the effective joint values, then the readings by inverting the layer
//!   (compliance alone: by Newton's method on the layer compiled once per solver, `compliance.rs`; with backlash
//!   or periodic terms: [`invert_joint_errors`]), each solution checked by the full forward kinematics and by the
//!   limits of the readings. [`ClosedForm`] and [`Numerical`] alone solve the geometry.
//! * [`compensate()`] — desired TCP poses → joints on the calibrated model → the targets to send to a controller
//!   that only knows the nominal model (Geuens et al. 1997's "fake targets"), with per-target displacement.
//! * [`probe_configurations`] — joint configurations that put the TCP on a point with many tool orientations,
//!   inside the joint limits and away from singularities (the candidate pool of an optimal selection).
//! * [`ik_batch`] — n poses at once over row-major arrays, for parallel callers.
//!
//! Targets are TCP poses in the world frame (base and tool frames included, as [`Program`] with
//! [`crate::Span::default`]); joint values are readings q (θ = gain·q + offset), in radians.
//!
//! ```
//! use kinecal_kinematics::{builtin, ik::{ClosedForm, ClosedFormOptions, Solutions, Target}};
//! let robot = builtin::load("abb_irb120").unwrap();
//! let ik = ClosedForm::new(&robot).unwrap();
//! let q = [0.3, -0.4, 0.2, 0.5, 0.7, -0.2];
//! let t = Target::from_isometry(&kinecal_kinematics::eval::fk(&robot, &q).unwrap());
//! let mut sols = Solutions::new(6);
//! let n = ik.solve(&t, &ClosedFormOptions::default(), &mut sols).unwrap();
//! assert!(n >= 1 && sols.iter().any(|(s, _)| s.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9)));
//! ```

mod batch;
mod chain;
mod closed_form;
mod compensate;
mod compliance;
mod error;
mod joint_errors;
mod numerical;
mod numerical_fixed;
mod probe;
mod solver;
mod structure;

pub use batch::{
    ik_batch, ik_batch_into, solve_batch_into, targets_from_rows, BatchOutput, PoseStatus,
    FLAG_EMPTY, FLAG_JOINT_ERRORS, FLAG_NO_CONFIGURATION, FLAG_SINGULAR,
};
pub use closed_form::{ClosedForm, ClosedFormOptions, Turns};
pub use compensate::{compensate, Compensation, CompensationOptions, Selection};
pub use error::{IkError, IkResult};
pub use joint_errors::{
    invert_joint_errors, Inversion, INVERSION_TOLERANCE, MAX_INVERSION_ITERATIONS,
};
pub use numerical::{Mode, Numerical, NumericalOptions, NumericalWorkspace};
pub use probe::{probe_configurations, ProbeConfiguration, ProbeOptions};
pub use solver::{IkOptions, IkSolver, Method, SolverWorkspace};
pub use structure::{Structure, StructureTolerance};

use crate::eval::{Program, Workspace};
use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};

/// A TCP pose to reach, in the world frame: rotation matrix and position (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// TCP orientation (columns: the TCP axes in world coordinates).
    pub rotation: Matrix3<f64>,
    /// TCP position, metres.
    pub position: Vector3<f64>,
}

/// Largest accepted `|RᵀR − I|` (max entry) of a target's rotation.
const ORTHONORMAL_TOL: f64 = 1e-6;

impl Target {
    /// From an isometry (e.g. [`crate::eval::fk`]).
    pub fn from_isometry(iso: &Isometry3<f64>) -> Target {
        Target {
            rotation: *iso.rotation.to_rotation_matrix().matrix(),
            position: iso.translation.vector,
        }
    }

    /// From a row-major 4 × 4 homogeneous matrix (16 values, the layout of [`crate::eval::fk_batch`]).
    ///
    /// # Errors
    /// [`IkError::InvalidTarget`] (named `what`, 1-based row `index`) for a wrong length, a non-finite value, a
    /// last row other than `0 0 0 1`, or a rotation that is not orthonormal with determinant +1 (to 1e-6).
    pub fn from_row_major(m: &[f64], what: &str, index: usize) -> IkResult<Target> {
        let bad = |reason: String| IkError::InvalidTarget {
            what: what.to_string(),
            index,
            reason,
        };
        if m.len() != 16 {
            return Err(bad(format!("expected 16 values, got {}", m.len())));
        }
        if let Some(k) = m.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "value ({}, {}) is {}",
                k / 4 + 1,
                k % 4 + 1,
                m[k]
            )));
        }
        if m[12] != 0.0 || m[13] != 0.0 || m[14] != 0.0 || m[15] != 1.0 {
            return Err(bad(format!(
                "last row must be 0 0 0 1, got {} {} {} {}",
                m[12], m[13], m[14], m[15]
            )));
        }
        let rotation = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
        let dev = (rotation.transpose() * rotation - Matrix3::identity()).amax();
        if dev > ORTHONORMAL_TOL || rotation.determinant() < 0.0 {
            return Err(bad(format!(
                "rotation is not a rotation matrix (|RᵀR − I| = {dev:.2e}, det = {:.3})",
                rotation.determinant()
            )));
        }
        Ok(Target {
            rotation,
            position: Vector3::new(m[3], m[7], m[11]),
        })
    }

    /// As a row-major 4 × 4 homogeneous matrix.
    pub fn to_row_major(&self) -> [f64; 16] {
        let r = &self.rotation;
        let p = &self.position;
        [
            r[(0, 0)],
            r[(0, 1)],
            r[(0, 2)],
            p.x,
            r[(1, 0)],
            r[(1, 1)],
            r[(1, 2)],
            p.y,
            r[(2, 0)],
            r[(2, 1)],
            r[(2, 2)],
            p.z,
            0.0,
            0.0,
            0.0,
            1.0,
        ]
    }

    /// Distance (m) and rotation angle (rad) from `other` to `self`.
    pub fn distance_to(&self, other: &Target) -> (f64, f64) {
        (
            (self.position - other.position).norm(),
            rotation_vector(&(self.rotation * other.rotation.transpose())).norm(),
        )
    }
}

/// Which side of axis 1 the wrist is on.
///
/// `Front`: the wrist point (wrist centre, or where axes 5 and 6 meet) lies on the same side of the plane through
/// axis 1 and the axis-2 direction as axis 2 itself (the shoulder offset); for an arm without a shoulder offset, on
/// the side it has at q = 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shoulder {
    /// Wrist on the shoulder-offset side.
    Front,
    /// Wrist reached over the top, behind axis 1.
    Back,
}

/// The bend of the arm in the plane of joints 2 and 3.
///
/// `Up`: the elbow (axis 3) lies on the upper side of the line from the shoulder (axis 2) to the wrist point, "up"
/// being the direction along axis 1 from the robot base towards the shoulder and "forward" pointing from axis 1 to
/// the wrist point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Elbow {
    /// Elbow above the shoulder–wrist line.
    Up,
    /// Elbow below it.
    Down,
}

/// The sense of the wrist bend.
///
/// `NoFlip` when `(z₄ × z₆)·z₅ ≥ 0`, with `z_i` the direction of joint i's axis in the positive sense of its reading
/// (gain signs included): the two wrist solutions of a pose have opposite signs. On every built-in arm (KUKA KR6 R700
/// and KR-15/2, ABB IRB 120, PUMA 560, Meca500, UR5/UR10/UR10e) `NoFlip` is the solution with sin q₅ > 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrist {
    /// `(z₄ × z₆)·z₅ ≥ 0`.
    NoFlip,
    /// `(z₄ × z₆)·z₅ < 0`.
    Flip,
}

/// The configuration flags of a closed-form solution; the eight solutions of a generic pose have eight different
/// flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Configuration {
    /// Shoulder front/back.
    pub shoulder: Shoulder,
    /// Elbow up/down.
    pub elbow: Elbow,
    /// Wrist flip.
    pub wrist: Wrist,
}

impl Configuration {
    /// Bits `shoulder (1 = Back) | elbow (2 = Down) | wrist (4 = Flip)`: 0..8.
    pub fn index(self) -> u8 {
        (self.shoulder == Shoulder::Back) as u8
            | (((self.elbow == Elbow::Down) as u8) << 1)
            | (((self.wrist == Wrist::Flip) as u8) << 2)
    }

    /// Inverse of [`Configuration::index`] (bits above 2 are ignored).
    pub fn from_index(i: u8) -> Configuration {
        Configuration {
            shoulder: if i & 1 == 0 {
                Shoulder::Front
            } else {
                Shoulder::Back
            },
            elbow: if i & 2 == 0 { Elbow::Up } else { Elbow::Down },
            wrist: if i & 4 == 0 {
                Wrist::NoFlip
            } else {
                Wrist::Flip
            },
        }
    }
}

/// The remaining error of a solution, as evaluated by the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Residual {
    /// TCP position error, metres.
    pub position: f64,
    /// TCP orientation error (rotation angle), radians; 0 for position-only solves.
    pub orientation: f64,
}

/// What is known about one solution besides its joint values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolutionInfo {
    /// Configuration flags: of the closed-form branch (or of the closed-form seed a numerical solution came from).
    pub configuration: Option<Configuration>,
    /// At (or within `singular_tolerance` of) a singularity: the solution is valid but not isolated, or nearly so.
    pub singular: bool,
    /// Iterations of the numerical solver (0 for a closed-form solution).
    pub iterations: usize,
    /// The remaining error where the solver evaluated it (numerical solutions, and every solution of a robot with
    /// joint errors, checked by the full forward kinematics); `None` for closed-form solutions of a robot without
    /// joint errors, which are exact up to rounding for a model that has the structure.
    pub residual: Option<Residual>,
    /// For a robot whose joint-error layer is active (compliance, ...): how its inversion went, i.e. how the readings
    /// were found from the effective joint values the geometry was solved for. `None` without joint errors.
    pub joint_errors: Option<Inversion>,
}

/// A reusable set of solutions: joint vectors (`len × n_joints`, flat) and their [`SolutionInfo`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Solutions {
    n_joints: usize,
    q: Vec<f64>,
    info: Vec<SolutionInfo>,
}

impl Solutions {
    /// An empty set for joint vectors of length `n_joints`.
    pub fn new(n_joints: usize) -> Solutions {
        Solutions {
            n_joints,
            q: Vec::with_capacity(8 * n_joints),
            info: Vec::with_capacity(8),
        }
    }
    /// Width of a joint vector.
    pub fn n_joints(&self) -> usize {
        self.n_joints
    }
    /// Number of solutions.
    pub fn len(&self) -> usize {
        self.info.len()
    }
    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.info.is_empty()
    }
    /// Joint vector `i` (panics if `i >= len()`, like slice indexing).
    pub fn q(&self, i: usize) -> &[f64] {
        &self.q[i * self.n_joints..(i + 1) * self.n_joints]
    }
    /// Information on solution `i`.
    pub fn info(&self, i: usize) -> &SolutionInfo {
        &self.info[i]
    }
    /// All joint vectors, flat (`len × n_joints`).
    pub fn joints(&self) -> &[f64] {
        &self.q
    }
    /// (joint vector, info) pairs.
    pub fn iter(&self) -> impl Iterator<Item = (&[f64], &SolutionInfo)> {
        self.q.chunks_exact(self.n_joints.max(1)).zip(&self.info)
    }
    /// Remove every solution (keeps the allocation); `n_joints` is reset.
    pub fn reset(&mut self, n_joints: usize) {
        self.n_joints = n_joints;
        self.q.clear();
        self.info.clear();
    }
    pub(crate) fn push(&mut self, q: &[f64], info: SolutionInfo) {
        debug_assert_eq!(q.len(), self.n_joints);
        self.q.extend_from_slice(q);
        self.info.push(info);
    }
    pub(crate) fn truncate(&mut self, n: usize) {
        self.q.truncate(n * self.n_joints);
        self.info.truncate(n);
    }
}

/// The index of the solution nearest (max-norm over joints) to `reference`, if any.
pub fn nearest_solution(solutions: &Solutions, reference: &[f64]) -> Option<usize> {
    solutions
        .iter()
        .map(|(q, _)| {
            q.iter()
                .zip(reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        })
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// A TCP pose as the evaluation functions below return it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pose {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

// The only two places this module evaluates a `Program`: keep every call going through them.

/// Forward kinematics of one configuration (world frame to TCP).
#[inline]
pub(crate) fn program_fk(program: &Program, q: &[f64]) -> IkResult<Pose> {
    let f = program.fk(q)?;
    Ok(Pose {
        r: f.rotation(),
        p: f.origin(),
    })
}

/// Forward kinematics and the 6 × J joint Jacobian (row-major, rows `[dp; dω]`, world frame) of one configuration.
#[inline]
pub(crate) fn program_jacobian(
    program: &Program,
    q: &[f64],
    jac: &mut [f64],
    ws: &mut Workspace,
) -> IkResult<Pose> {
    let f = program.joint_jacobian(q, jac, ws)?;
    Ok(Pose {
        r: f.rotation(),
        p: f.origin(),
    })
}

/// The rotation vector (axis × angle) of a rotation matrix, accurate near 0 and near π.
pub(crate) fn rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = v.norm();
    let c = 0.5 * (r.trace() - 1.0);
    if c > -0.9 {
        if s == 0.0 {
            return Vector3::zeros();
        }
        v * (s.atan2(c) / s)
    } else {
        Rotation3::from_matrix_unchecked(*r).scaled_axis()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_vector_matches_nalgebra() {
        for (axis, angle) in [
            (Vector3::new(1.0, 2.0, 3.0), 1e-9),
            (Vector3::new(-1.0, 0.5, 0.2), 0.7),
            (Vector3::new(0.3, -2.0, 1.0), 2.9),
            (Vector3::new(0.0, 0.0, 1.0), std::f64::consts::PI - 1e-7),
        ] {
            let w = axis.normalize() * angle;
            let r = *Rotation3::new(w).matrix();
            let err = (rotation_vector(&r) - w).norm();
            // near π the axis of a rounded matrix is ill-conditioned (error ~ ε / (π − angle))
            let tol = if angle > 3.0 {
                1e-9
            } else {
                1e-12 * angle.max(1e-3)
            };
            assert!(err < tol, "angle {angle}: error {err:e}");
        }
    }

    #[test]
    fn target_checks() {
        let t = Target {
            rotation: *Rotation3::new(Vector3::new(0.1, 0.2, 0.3)).matrix(),
            position: Vector3::new(0.4, 0.5, 0.6),
        };
        let m = t.to_row_major();
        assert_eq!(Target::from_row_major(&m, "poses", 1).unwrap(), t);
        let mut bad = m;
        bad[0] = 2.0;
        assert!(matches!(
            Target::from_row_major(&bad, "poses", 3),
            Err(IkError::InvalidTarget { index: 3, .. })
        ));
        bad = m;
        bad[5] = f64::NAN;
        assert!(Target::from_row_major(&bad, "poses", 1).is_err());
        assert!(Target::from_row_major(&m[..12], "poses", 1).is_err());
        for i in 0..8u8 {
            assert_eq!(Configuration::from_index(i).index(), i);
        }
    }
}
