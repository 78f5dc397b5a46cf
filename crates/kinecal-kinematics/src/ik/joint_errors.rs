//! Inverse kinematics through the joint-error layer.
//!
//! A robot with joint-error terms (joint compliance under gravity, δθⱼ = cⱼ·τⱼ(q), Icli 2020 eq. 3.37; see
//! [`crate::eval::effective_joints`]) evaluates its geometry at the *effective* joint values
//! `q_eff = effective(q)`, not at the readings q. Inverse kinematics therefore solves the geometry for the effective
//! values the target needs, then inverts the layer: the readings q with `effective(q) = q_eff*`.
//!
//! The inversion is the fixed-point (Newton with the identity as Jacobian) iteration
//! `q ← q − (effective(q) − q_eff*)`, started at `q = q_eff*`. Its error contracts by `|∂(δθ/gain)/∂q|` per step,
//! about `c·∂τ/∂q` ≈ 1e-3 for industrial compliances (δθ of a few millirad over a joint turn), so three to five
//! evaluations reach [`INVERSION_TOLERANCE`]. The iteration is bounded ([`MAX_INVERSION_ITERATIONS`]) and stops when
//! the error stops decreasing (a layer too compliant to be inverted this way, |∂δθ/∂q| ≥ 1); such configurations are
//! reported, never looped on.
//!
//! Direction-dependent terms (backlash) need the direction each joint approached the configuration from: the
//! functions here take it (`directions`, row-major `n × J`, each −1, 0 or +1) and hand it to the layer. The
//! deflection of a revolute joint is periodic in its reading (one turn is 2π/|gain|), so the inversion commutes with
//! whole turns: a turn of the effective value is the same turn of the reading.

use super::error::{invalid_option, IkError, IkResult};
use crate::error::shape;
use crate::eval::{effective_joints, EffectiveJoints};
use crate::robot::Robot;

/// Converged when `max_j |effective(q)ⱼ − q_eff*ⱼ|` is below this (rad, or m for a prismatic joint), or 8 ulps of
/// the value if larger.
pub const INVERSION_TOLERANCE: f64 = 1e-13;

/// Most evaluations of the joint-error layer per inversion.
pub const MAX_INVERSION_ITERATIONS: usize = 50;

/// How one configuration's inversion ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inversion {
    /// Evaluations of the joint-error layer used.
    pub iterations: usize,
    /// `max_j |effective(q)ⱼ − q_eff*ⱼ|` at the returned readings (rad or m).
    pub residual: f64,
    /// 1-based joint where the residual is largest.
    pub joint: usize,
    /// Whether the residual met [`INVERSION_TOLERANCE`].
    pub converged: bool,
}

impl Inversion {
    /// The error of a failed inversion ([`IkError::JointErrorsNotInverted`]); `None` if it converged.
    pub fn error(&self) -> Option<IkError> {
        (!self.converged).then_some(IkError::JointErrorsNotInverted {
            iterations: self.iterations,
            joint: self.joint,
            residual: self.residual,
        })
    }
}

/// The readings of `n` configurations whose effective joint values are `q_eff` (row-major `n × J`): `q` such that
/// `effective_joints(robot, values, q) = q_eff` to [`INVERSION_TOLERANCE`], with one [`Inversion`] per
/// configuration in `report`. `directions` (optional, `n × J`, −1/0/+1) is the approach direction of every joint,
/// for direction-dependent joint terms. A robot whose joint-error layer is inactive at `values` copies `q_eff`.
///
/// Configurations that do not converge are not errors: their `report` entry says so (`converged == false`, with
/// the remaining residual) and `q` holds the last iterate.
///
/// # Errors
/// Shape errors naming `q_eff`, `q`, `report` or `directions`; a non-finite or implausible `q_eff` value;
/// [`IkError::InvalidOption`] naming `directions` for a value other than −1, 0, +1; the layer's own errors
/// ([`effective_joints`]: wrong `values` length, a zero gain on a compliant joint).
pub fn invert_joint_errors(
    robot: &Robot,
    values: &[f64],
    q_eff: &[f64],
    directions: Option<&[f64]>,
    q: &mut [f64],
    report: &mut [Inversion],
) -> IkResult<()> {
    let mut scratch = vec![0.0; q_eff.len()];
    invert_into(robot, values, q_eff, directions, q, &mut scratch, report)
}

/// Check `directions` for `n × nj` configurations.
pub(crate) fn check_directions(directions: &[f64], n: usize, nj: usize) -> IkResult<()> {
    if directions.len() != n * nj {
        return Err(shape(
            "directions",
            format!("length {n} × {nj}"),
            directions.len().to_string(),
        )
        .into());
    }
    if let Some(k) = directions
        .iter()
        .position(|&v| v != -1.0 && v != 0.0 && v != 1.0)
    {
        return Err(invalid_option(
            "directions",
            format!(
                "row {}, joint {}: directions are −1, 0 or +1, got {}",
                k / nj.max(1) + 1,
                k % nj.max(1) + 1,
                directions[k]
            ),
        ));
    }
    Ok(())
}

/// The module's one evaluation of the joint-error layer ([`effective_joints`], which also checks `directions` and
/// needs them for a non-zero backlash), with its error as an [`IkError`].
#[inline]
pub(crate) fn effective(
    robot: &Robot,
    values: &[f64],
    q: &[f64],
    directions: Option<&[f64]>,
    out: &mut [f64],
) -> IkResult<()> {
    effective_joints(robot, values, q, directions, out)?;
    Ok(())
}

/// [`invert_joint_errors`] with caller-owned scratch space (`eff`: resized to `q_eff.len()`); on return `eff` holds
/// `effective(q)` of every configuration (the values the geometry sees at the returned readings).
pub(crate) fn invert_into(
    robot: &Robot,
    values: &[f64],
    q_eff: &[f64],
    directions: Option<&[f64]>,
    q: &mut [f64],
    eff: &mut Vec<f64>,
    report: &mut [Inversion],
) -> IkResult<()> {
    let nj = robot.n_joints();
    if nj == 0 || !q_eff.len().is_multiple_of(nj) {
        return Err(shape(
            "q_eff",
            format!("n × {nj} values"),
            format!("{} values", q_eff.len()),
        )
        .into());
    }
    let n = q_eff.len() / nj;
    crate::eval::check_joint_values("q_eff", q_eff, |k| {
        format!("row {}, joint {}", k / nj + 1, k % nj + 1)
    })?;
    for (what, len, want) in [("q", q.len(), n * nj), ("report", report.len(), n)] {
        if len != want {
            return Err(shape(what, format!("length {want}"), len.to_string()).into());
        }
    }
    if let Some(d) = directions {
        check_directions(d, n, nj)?;
    }
    q.copy_from_slice(q_eff);
    eff.clear();
    eff.resize(q_eff.len(), 0.0);
    report.fill(Inversion {
        iterations: 0,
        residual: f64::INFINITY,
        joint: 1,
        converged: false,
    });
    // Rows are updated while open; a row closes when it converges, stalls or diverges (or is NaN), or runs out of
    // iterations, keeping its last iterate (at which `eff` is evaluated).
    let mut closed = vec![false; n];
    let mut open = n;
    // set up once (terms, gravity pass), evaluated every iteration
    let layer = EffectiveJoints::new(robot, values, n, directions)?;
    for it in 1..=MAX_INVERSION_ITERATIONS {
        layer.eval(q, eff)?;
        for i in 0..n {
            if closed[i] {
                continue;
            }
            let (qi, ei, ti) = (
                &mut q[i * nj..(i + 1) * nj],
                &eff[i * nj..(i + 1) * nj],
                &q_eff[i * nj..(i + 1) * nj],
            );
            let (mut worst, mut at, mut met) = (0.0f64, 0, true);
            for j in 0..nj {
                let d = (ei[j] - ti[j]).abs();
                met &= d <= INVERSION_TOLERANCE.max(8.0 * f64::EPSILON * ti[j].abs());
                // NaN counts as the worst
                if d > worst || d.is_nan() {
                    worst = d;
                    at = j;
                }
            }
            let previous = report[i].residual;
            report[i] = Inversion {
                iterations: it,
                residual: worst,
                joint: at + 1,
                converged: met,
            };
            let improving = worst < previous;
            if met || !improving || it == MAX_INVERSION_ITERATIONS {
                closed[i] = true;
                open -= 1;
                continue;
            }
            for j in 0..nj {
                qi[j] -= ei[j] - ti[j];
            }
        }
        if open == 0 {
            break;
        }
    }
    Ok(())
}
