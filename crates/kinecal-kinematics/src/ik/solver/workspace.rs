//! The scratch space of [`IkSolver`](super::IkSolver) calls.

use crate::ik::error::IkResult;
use crate::ik::joint_errors::{check_directions, Inversion};
use crate::ik::numerical::NumericalWorkspace;
use crate::ik::Solutions;

/// Scratch space of [`IkSolver`](super::IkSolver) calls; reuse one per thread.
#[derive(Clone, Debug)]
pub struct SolverWorkspace {
    pub(super) num: NumericalWorkspace,
    pub(super) seeds: Solutions,
    pub(super) q: Vec<f64>,
    pub(super) start: Vec<f64>,
    /// The joint-error layer: the geometric solutions (effective joint values), their readings, the effective
    /// values at those readings, the inversion reports, the approach directions and their per-row copies, the
    /// effective values of given seeds, the turns of each joint.
    pub(super) geo: Solutions,
    pub(super) lq: Vec<f64>,
    pub(super) le: Vec<f64>,
    pub(super) rep: Vec<Inversion>,
    pub(super) directions: Option<Vec<f64>>,
    pub(super) dir_rows: Vec<f64>,
    pub(super) eff_seeds: Vec<f64>,
    pub(super) turns: [Vec<f64>; 6],
}

impl SolverWorkspace {
    /// The direction each joint approached the configuration from (length J, each −1, 0 or +1) for the solves that
    /// follow, for direction-dependent joint-error terms (backlash); `None` (the default) when unknown. Robots
    /// without such terms ignore it.
    ///
    /// # Errors
    /// A shape error for a length other than J; [`IkError::InvalidOption`](crate::ik::IkError::InvalidOption) naming `directions` for another value.
    pub fn set_directions(&mut self, directions: Option<&[f64]>) -> IkResult<()> {
        match directions {
            None => self.directions = None,
            Some(d) => {
                check_directions(d, 1, self.q.len())?;
                self.directions = Some(d.to_vec());
            }
        }
        Ok(())
    }
}

/// The directions of [`SolverWorkspace::set_directions`] repeated for `rows` configurations (into `buf`).
pub(super) fn direction_rows<'a>(
    directions: &Option<Vec<f64>>,
    buf: &'a mut Vec<f64>,
    rows: usize,
) -> Option<&'a [f64]> {
    let d = directions.as_ref()?;
    buf.clear();
    for _ in 0..rows {
        buf.extend_from_slice(d);
    }
    Some(buf)
}
