//! Compensation for controllers that keep their nominal model: desired TCP poses → joints by inverse kinematics on
//! the calibrated model → the "fake targets" FK_nominal(those joints) to send instead (Geuens et al. 1997; used by
//! Icli 2020, the TriCal thesis §1.6.5). The joints themselves are the joint-level correction for controllers
//! that accept joint targets.
//!
//! A controller given the fake target computes IK_nominal(fake) on the same branch and so commands exactly the
//! calibrated joints; the real robot then lands on the desired pose up to the calibrated model's own error.
//!
//! Both models are evaluated with their joint-error layers (compliance under gravity with the payload, ...): the
//! calibrated joints are readings whose deflected configuration reaches the desired pose (inverse kinematics
//! inverts the layer, see [`super::IkSolver`]), and a fake target is the nominal model's full forward kinematics of
//! them (its own layer included when it has one), so that the controller's inverse kinematics of it returns them.

use super::batch::targets_from_rows;
use super::error::{invalid_option, IkError, IkResult};
use super::joint_errors::{check_directions, effective};
use super::solver::{IkOptions, IkSolver};
use super::{program_fk, Configuration, Solutions, Target};
use crate::error::shape;
use crate::eval::{Program, Span};
use crate::robot::Robot;
use crate::KinematicsError;

/// Joints 1–3 of a calibrated solution further than this (rad) from the nominal ones are on another branch.
const BRANCH: f64 = 0.3;

/// The calibrated joints for `t` on the branch of `q_nom`: the solution the numerical solver converges to from
/// `q_nom` without limits (held by limits it could slide to another branch, and the controller would take a
/// different configuration), moved to a turn inside the limits; [`IkError::OutsideLimits`] if the branch's
/// solution lies beyond one.
fn same_branch(
    cal: &IkSolver,
    robot: &Robot,
    t: &Target,
    q_nom: &[f64],
    ik: &IkOptions,
    ws: &mut super::solver::SolverWorkspace,
    one: &mut Solutions,
) -> IkResult<Vec<f64>> {
    let mut free = *ik;
    free.closed_form.limits = false;
    free.numerical.limits = false;
    cal.solve_from(t, q_nom, &free, ws, one)?;
    let mut q = one.q(0).to_vec();
    // The arm joints must have stayed on the nominal branch (the wrist joints may re-split near a singularity).
    let periods = cal.numerical().periods();
    let arm = q.len().min(3);
    for j in 0..arm {
        let d = q[j] - q_nom[j];
        let d = periods[j].map_or(d, |p| d - (d / p).round() * p);
        if d.abs() > BRANCH {
            return Err(IkError::Unreachable {
                reason: format!(
                    "no solution of the calibrated model near the nominal joints (joint {} moved {d:.3} rad)",
                    j + 1
                ),
                distance: 0.0,
            });
        }
    }
    for (j, x) in q.iter_mut().enumerate() {
        if let (Some(p), Some((lo, hi))) = (periods[j], robot.joint_limits()[j]) {
            let m = super::chain::JointMap::new(0.0, 1.0, p, Some((lo, hi)));
            if let Some(v) = m.nearest(*x, *x) {
                *x = v;
            }
        }
    }
    match robot.check_limits(&q) {
        Err(KinematicsError::JointOutOfRange {
            joint,
            value,
            min,
            max,
        }) => Err(IkError::OutsideLimits {
            solutions: 1,
            joint,
            value,
            min,
            max,
        }),
        Err(e) => Err(e.into()),
        Ok(()) => Ok(q),
    }
}

/// Which inverse-kinematics solution a target is compensated on (the one the controller's program would use).
#[derive(Clone, Debug, PartialEq)]
pub enum Selection {
    /// The nominal solution nearest to these joint readings (rad), for every target.
    Nearest(Vec<f64>),
    /// Per target, the nominal solution nearest to its own joint readings (`n × J`, row-major, rad): e.g. the
    /// joint values a robot program stores with each taught pose.
    NearestEach(Vec<f64>),
    /// The nominal solution with these configuration flags (needs a closed form of the nominal model).
    Configuration(Configuration),
    /// Targets in motion order: each nearest to the previous target's compensated joints, the first nearest to
    /// these readings.
    Sequence(Vec<f64>),
}

/// Options of [`compensate`].
#[derive(Clone, Debug, PartialEq)]
pub struct CompensationOptions {
    /// Branch selection. Default: nearest to the zero configuration.
    pub selection: Selection,
    /// Inverse-kinematics options (tolerances, limits, ...), for both models.
    pub ik: IkOptions,
}

impl CompensationOptions {
    /// Defaults for a robot with `n_joints` joints.
    pub fn new(n_joints: usize) -> CompensationOptions {
        CompensationOptions {
            selection: Selection::Nearest(vec![0.0; n_joints]),
            ik: IkOptions::default(),
        }
    }
}

/// The result of [`compensate`], one row per target (failed rows are NaN and their error is in `status`).
#[derive(Clone, Debug, PartialEq)]
pub struct Compensation {
    /// Joint-vector width J.
    pub n_joints: usize,
    /// Joints on the calibrated model that reach the desired poses (`n × J`): the joint-level correction.
    pub joints: Vec<f64>,
    /// Joints the nominal model would use for the desired poses (`n × J`).
    pub nominal_joints: Vec<f64>,
    /// Fake targets FK_nominal(joints), row-major 4 × 4 (`n × 16`), world frame.
    pub fake_targets: Vec<f64>,
    /// How far each target moved: fake − desired position distance (m).
    pub position_shift: Vec<f64>,
    /// ... and rotation angle (rad).
    pub rotation_shift: Vec<f64>,
    /// Per target: `Ok` or why it could not be compensated (unreachable, outside limits, not converged).
    pub status: Vec<Result<(), IkError>>,
}

impl Compensation {
    /// Number of targets compensated successfully.
    pub fn n_ok(&self) -> usize {
        self.status.iter().filter(|s| s.is_ok()).count()
    }
}

/// Compensate `targets` (row-major `n × 16`, world frame) for a controller that knows `nominal` while the robot
/// behaves like `calibrated` (same structure: `calibrated` is `nominal` with identified values).
///
/// `approach` (optional, `n × J`, each −1, 0 or +1) is the approach direction of every joint at every target, for
/// direction-dependent joint terms (backlash): it is handed to the joint-error layer of both models (inverse
/// kinematics of the calibrated model, forward kinematics of the nominal one). Joint compliance does not depend
/// on it.
///
/// # Errors
/// Shape errors (`targets`, `approach`, selection lengths), [`IkError::InvalidTarget`] for a non-rigid target,
/// [`IkError::InvalidOption`] for a bad option or a joint-count mismatch between the models. Targets that cannot be
/// reached are not errors: they are reported in `status` and left NaN.
pub fn compensate(
    nominal: &Robot,
    calibrated: &Robot,
    targets: &[f64],
    approach: Option<&[f64]>,
    opts: &CompensationOptions,
) -> IkResult<Compensation> {
    let nj = nominal.n_joints();
    if calibrated.n_joints() != nj {
        return Err(invalid_option(
            "calibrated",
            format!(
                "has {} joints, the nominal robot {nj}",
                calibrated.n_joints()
            ),
        ));
    }
    let desired = targets_from_rows(targets)?;
    let n = desired.len();
    if let Some(a) = approach {
        if a.len() != n * nj {
            return Err(shape(
                "approach",
                format!("length {n} × {nj}"),
                a.len().to_string(),
            )
            .into());
        }
        check_directions(a, n, nj).map_err(|e| match e {
            IkError::InvalidOption { reason, .. } => invalid_option("approach", reason),
            e => e,
        })?;
    }
    let mut reference = match &opts.selection {
        Selection::Nearest(r) | Selection::Sequence(r) => {
            if r.len() != nj {
                return Err(shape("selection", format!("length {nj}"), r.len().to_string()).into());
            }
            r.clone()
        }
        Selection::NearestEach(r) => {
            if r.len() != n * nj {
                return Err(shape(
                    "selection",
                    format!("length {n} × {nj} (one reference per target)"),
                    r.len().to_string(),
                )
                .into());
            }
            crate::eval::check_joint_values("selection", r, |k| {
                format!("row {}, joint {}", k / nj + 1, k % nj + 1)
            })?;
            vec![0.0; nj]
        }
        Selection::Configuration(_) => vec![0.0; nj],
    };
    let nom = IkSolver::new(nominal)?;
    let cal = IkSolver::new(calibrated)?;
    let nominal_fk = Program::new(nominal, Span::default(), &[])?;
    let nominal_values = nominal.values();
    let nominal_layer = nominal.joint_errors_active(&nominal_values, &[]);
    let mut q_fake = vec![0.0; nj];
    let mut out = Compensation {
        n_joints: nj,
        joints: vec![f64::NAN; n * nj],
        nominal_joints: vec![f64::NAN; n * nj],
        fake_targets: vec![f64::NAN; n * 16],
        position_shift: vec![f64::NAN; n],
        rotation_shift: vec![f64::NAN; n],
        status: Vec::with_capacity(n),
    };
    let (mut ws_n, mut ws_c) = (nom.workspace(), cal.workspace());
    let (mut sols, mut one) = (Solutions::new(nj), Solutions::new(nj));
    for (i, t) in desired.iter().enumerate() {
        let dirs = approach.map(|a| &a[i * nj..(i + 1) * nj]);
        ws_n.set_directions(dirs)?;
        ws_c.set_directions(dirs)?;
        // The nominal controller's joints for the desired pose (the branch its program would take).
        let q_nom = match &opts.selection {
            Selection::Configuration(c) => {
                nom.solve(t, &opts.ik, &mut ws_n, &mut sols).and_then(|_| {
                    sols.iter()
                        .find(|(_, info)| info.configuration == Some(*c))
                        .map(|(q, _)| q.to_vec())
                        .ok_or_else(|| IkError::Unreachable {
                            reason: format!(
                            "no nominal solution with configuration {c:?} within the joint limits"
                        ),
                            distance: 0.0,
                        })
                })
            }
            Selection::NearestEach(r) => nom
                .solve_near(t, &r[i * nj..(i + 1) * nj], &opts.ik, &mut ws_n, &mut sols)
                .map(|_| sols.q(0).to_vec()),
            _ => nom
                .solve_near(t, &reference, &opts.ik, &mut ws_n, &mut sols)
                .map(|_| sols.q(0).to_vec()),
        };
        let q_nom = match q_nom {
            Ok(q) => q,
            Err(e @ IkError::InvalidOption { .. }) => return Err(e),
            Err(e) => {
                out.status.push(Err(e));
                continue;
            }
        };
        // The calibrated model's joints for the same pose on the same branch, from the nominal joints.
        let q_cal = match same_branch(&cal, calibrated, t, &q_nom, &opts.ik, &mut ws_c, &mut one) {
            Ok(q) => q,
            Err(e @ IkError::InvalidOption { .. }) => return Err(e),
            Err(e) => {
                out.status.push(Err(e));
                continue;
            }
        };
        // The nominal model's full forward kinematics (its own joint errors too, if it has active ones).
        q_fake.copy_from_slice(&q_cal);
        if nominal_layer {
            effective(nominal, &nominal_values, &q_cal, dirs, &mut q_fake)?;
        }
        let fake = program_fk(&nominal_fk, &q_fake)?;
        let fake = Target {
            rotation: fake.r,
            position: fake.p,
        };
        let (dp, dr) = fake.distance_to(t);
        out.joints[i * nj..(i + 1) * nj].copy_from_slice(&q_cal);
        out.nominal_joints[i * nj..(i + 1) * nj].copy_from_slice(&q_nom);
        out.fake_targets[i * 16..(i + 1) * 16].copy_from_slice(&fake.to_row_major());
        out.position_shift[i] = dp;
        out.rotation_shift[i] = dr;
        out.status.push(Ok(()));
        if let Selection::Sequence(_) = opts.selection {
            reference.copy_from_slice(&q_cal);
        }
    }
    Ok(out)
}
