//! An [`IkSolver`] through the joint-error layer of its robot (compliance under gravity, ...): the geometry is solved
//! for the effective joint values, and the layer inverted for the readings (Newton's method on the compiled
//! compliance layer when the robot's only joint errors are compliances, the general fixed-point inversion
//! otherwise).

use super::workspace::direction_rows;
use super::{IkOptions, IkSolver, SolverWorkspace};
use crate::eval::check_joint_values;
use crate::ik::chain::{JointMap, LIMIT_SLACK};
use crate::ik::closed_form::{push_combinations, Turns};
use crate::ik::compliance::ComplianceLayer;
use crate::ik::error::{IkError, IkResult};
use crate::ik::joint_errors::{invert_into, Inversion};
use crate::ik::numerical::Mode;
use crate::ik::{program_fk, rotation_vector, Residual, SolutionInfo, Solutions, Target};
use crate::robot::Robot;

/// The joint-error layer of a robot whose layer is active: what the inversion evaluates, and the reading maps with
/// the robot's own limits (the geometric solvers get them widened by [`LAYER_MARGIN`]).
#[derive(Clone, Debug)]
pub(super) struct Layer {
    /// The layer compiled for one configuration at a time (compliance alone, the usual case), `None` otherwise.
    pub(super) fast: Option<ComplianceLayer>,
    pub(super) robot: Robot,
    pub(super) values: Vec<f64>,
    pub(super) maps: Vec<JointMap>,
}

/// How far (rad, or m) the limits of the effective joint values are widened for the geometric solvers of a robot
/// with joint errors, so that every solution whose *reading* is inside the limits is found (deflections are
/// milliradians); the limits are then applied exactly to the readings.
pub(super) const LAYER_MARGIN: f64 = 0.1;
impl IkSolver {
    /// The solutions of the geometry (effective joint values, in `out`) → their readings, by inverting the layer
    /// for all of them at once; each kept if the inversion converged, the full forward kinematics at the readings
    /// meets the numerical tolerances, and the readings are inside the limits. `closed`: the geometric solutions
    /// are closed-form branches without limits, and turns are chosen here as the closed-form options ask
    /// (nearest to the reference, or all inside the limits), and with limits a branch that is outside them by more
    /// than [`LAYER_MARGIN`] is not inverted; otherwise each reading keeps its turn unless it lies outside the
    /// limits and a whole turn brings it inside.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn through_layer(
        &self,
        layer: &Layer,
        target: &Target,
        opts: &IkOptions,
        closed: bool,
        r: IkResult<usize>,
        ws: &mut SolverWorkspace,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        r?;
        let nj = self.n_joints();
        std::mem::swap(out, &mut ws.geo);
        out.reset(nj);
        let found = ws.geo.len();
        if found == 0 {
            return Ok(0);
        }
        if closed && opts.closed_form.limits {
            // Closed-form branches with a joint outside its limits by more than the deflections can be (see
            // [`LAYER_MARGIN`]) cannot have their readings inside: not inverted (when none is left, every branch
            // is, for the error to name the reading outside).
            for (q, info) in ws.geo.iter() {
                let inside = q.iter().zip(&layer.maps).all(|(&v, map)| match map.limits {
                    None => true,
                    Some((lo, hi)) => {
                        let wide = Some((lo - LAYER_MARGIN, hi + LAYER_MARGIN));
                        if map.period.is_finite() {
                            map.nearest_within(v, v, wide).is_some()
                        } else {
                            v >= lo - LAYER_MARGIN && v <= hi + LAYER_MARGIN
                        }
                    }
                });
                if inside {
                    out.push(q, *info);
                }
            }
            if !out.is_empty() && out.len() < found {
                std::mem::swap(out, &mut ws.geo);
            }
            out.reset(nj);
        }
        let m = ws.geo.len();
        ws.lq.resize(m * nj, 0.0);
        ws.rep.resize(
            m,
            Inversion {
                iterations: 0,
                residual: 0.0,
                joint: 1,
                converged: false,
            },
        );
        let mut le = std::mem::take(&mut ws.le);
        let inv = match &layer.fast {
            // Compliance alone: no direction-dependent term, one configuration at a time (Newton).
            Some(fast) => {
                le.resize(m * nj, 0.0);
                check_joint_values("q_eff", ws.geo.joints(), |k| {
                    format!("row {}, joint {}", k / nj + 1, k % nj + 1)
                })
                .map(|()| {
                    for (i, rep) in ws.rep.iter_mut().enumerate() {
                        let rows = i * nj..(i + 1) * nj;
                        *rep = fast.invert(
                            &ws.geo.joints()[rows.clone()],
                            &mut ws.lq[rows.clone()],
                            &mut le[rows],
                        );
                    }
                })
                .map_err(Into::into)
            }
            None => {
                let dirs = direction_rows(&ws.directions, &mut ws.dir_rows, m);
                invert_into(
                    &layer.robot,
                    &layer.values,
                    ws.geo.joints(),
                    dirs,
                    &mut ws.lq,
                    &mut le,
                    &mut ws.rep,
                )
            }
        };
        ws.le = le;
        inv?;
        let reference = opts.closed_form.reference.unwrap_or([0.0; 6]);
        let limits = opts.closed_form.limits;
        let mut failure: Option<IkError> = None;
        let mut violation: Option<(usize, f64, f64, f64)> = None;
        for i in 0..m {
            let rep = ws.rep[i];
            if let Some(e) = rep.error() {
                failure.get_or_insert(e);
                continue;
            }
            let ginfo = *ws.geo.info(i);
            let pose = program_fk(self.numerical.program(), &ws.le[i * nj..(i + 1) * nj])?;
            let dp = (pose.p - target.position).norm();
            let dr = match opts.numerical.mode {
                Mode::Position => 0.0,
                Mode::Pose => rotation_vector(&(pose.r * target.rotation.transpose())).norm(),
            };
            if !(dp <= opts.numerical.position_tolerance
                && dr <= opts.numerical.orientation_tolerance)
            {
                failure.get_or_insert(IkError::NotConverged {
                    iterations: ginfo.iterations,
                    position_error: dp,
                    orientation_error: dr,
                });
                continue;
            }
            let info = SolutionInfo {
                residual: Some(Residual {
                    position: dp,
                    orientation: dr,
                }),
                joint_errors: Some(rep),
                ..ginfo
            };
            let q = &mut ws.lq[i * nj..(i + 1) * nj];
            if closed && opts.closed_form.turns == Turns::All && nj == 6 {
                let mut ok = true;
                for (j, t) in ws.turns.iter_mut().enumerate() {
                    let map = &layer.maps[j];
                    let m = JointMap::new(0.0, 1.0, map.period, map.limits.filter(|_| limits));
                    m.all_turns(q[j], reference[j], t);
                    if t.is_empty() {
                        violation.get_or_insert_with(|| violation_of(map, q[j], j));
                        ok = false;
                        break;
                    }
                }
                if ok {
                    push_combinations(&ws.turns, info, out);
                }
                continue;
            }
            let mut ok = true;
            for j in 0..nj {
                let map = &layer.maps[j];
                let near = if closed && j < 6 { reference[j] } else { q[j] };
                if !limits {
                    if closed && map.period.is_finite() {
                        q[j] = map.nearest_within(q[j], near, None).unwrap_or(q[j]);
                    }
                    continue;
                }
                if map.period.is_finite() {
                    match map.nearest(q[j], near) {
                        Some(v) => q[j] = v,
                        None => ok = false,
                    }
                } else if let Some((lo, hi)) = map.limits {
                    if q[j] < lo - LIMIT_SLACK || q[j] > hi + LIMIT_SLACK {
                        ok = false;
                    } else {
                        q[j] = q[j].clamp(lo, hi);
                    }
                }
                if !ok {
                    violation.get_or_insert_with(|| violation_of(map, q[j], j));
                    break;
                }
            }
            if ok && !self.contains(out, q) {
                out.push(q, info);
            }
        }
        if out.is_empty() {
            if let Some((joint, value, min, max)) = violation {
                return Err(IkError::OutsideLimits {
                    solutions: found,
                    joint,
                    value,
                    min,
                    max,
                });
            }
            if let Some(e) = failure {
                return Err(e);
            }
        }
        Ok(out.len())
    }
}

/// `(1-based joint, the turn of q nearest to the limits, min, max)` of a reading outside the limits of `map`.
fn violation_of(map: &JointMap, q: f64, j: usize) -> (usize, f64, f64, f64) {
    let (v, _) = map.violation(q);
    let (lo, hi) = map.limits.unwrap_or((v, v));
    (j + 1, v, lo, hi)
}
