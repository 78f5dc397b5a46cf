//! n poses at once over row-major arrays: the layout a parallel caller splits into independent chunks of poses.

use super::error::{IkError, IkResult};
use super::solver::{IkOptions, IkSolver, SolverWorkspace};
use super::{Solutions, Target};
use crate::error::shape;

/// Per-solution flag bits of the batch output (`flags[i·max + k]`): bits 0–2 are [`super::Configuration::index`].
pub const FLAG_SINGULAR: u8 = 8;
/// The solution has no configuration flags (numerical solution from a given seed).
pub const FLAG_NO_CONFIGURATION: u8 = 16;
/// The solution went through the joint-error layer (compliance, ...): solved for the effective joint values, the
/// readings found by inverting the layer and checked by the full forward kinematics.
pub const FLAG_JOINT_ERRORS: u8 = 32;
/// The slot holds no solution (its joint values are NaN).
pub const FLAG_EMPTY: u8 = 128;

/// The outcome of one pose of a batch.
#[derive(Clone, Debug, PartialEq)]
pub enum PoseStatus {
    /// Solved; `counts[i]` solutions are written.
    Solved,
    /// More solutions than slots: the first `max_solutions` are written, `found` exist.
    Truncated {
        /// How many solutions were found.
        found: usize,
    },
    /// No solution; the error says why (unreachable, outside limits, not converged, ...).
    Failed(IkError),
}

/// The result of [`ik_batch`]: dense arrays with `max_solutions` slots per pose.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchOutput {
    /// Joint-vector width J.
    pub n_joints: usize,
    /// Slots per pose.
    pub max_solutions: usize,
    /// `n × max_solutions × J` joint values (rad / m), row-major; empty slots are NaN.
    pub q: Vec<f64>,
    /// Solutions per pose (`n`).
    pub counts: Vec<usize>,
    /// `n × max_solutions` flag bytes: configuration index | [`FLAG_SINGULAR`] | [`FLAG_NO_CONFIGURATION`] |
    /// [`FLAG_JOINT_ERRORS`], or [`FLAG_EMPTY`].
    pub flags: Vec<u8>,
    /// Per pose.
    pub status: Vec<PoseStatus>,
}

/// Check a row-major `n × 16` pose array (each a rigid 4 × 4 transform): returns the targets.
///
/// # Errors
/// [`crate::KinematicsError::ShapeMismatch`] for a length that is not a multiple of 16;
/// [`IkError::InvalidTarget`] naming the first bad row (1-based).
pub fn targets_from_rows(poses: &[f64]) -> IkResult<Vec<Target>> {
    if !poses.len().is_multiple_of(16) {
        return Err(shape(
            "poses",
            "n × 16 values (row-major 4 × 4 matrices)",
            format!("{} values", poses.len()),
        )
        .into());
    }
    poses
        .chunks_exact(16)
        .enumerate()
        .map(|(i, m)| Target::from_row_major(m, "poses", i + 1))
        .collect()
}

/// Solve every pose of `poses` (row-major `n × 16`) into caller-owned slices: `q` (`n × max × J`), `counts`
/// (`n`), `flags` (`n × max`), `status` (`n`). Poses are independent, so a parallel caller gives each thread a
/// chunk of poses with the matching chunks of the outputs and its own workspace.
///
/// # Errors
/// Shape errors naming the output whose length does not match; the pose checks of [`targets_from_rows`] (every
/// pose is checked before any is solved). Failures of single poses are not errors: they are in `status`.
#[allow(clippy::too_many_arguments)]
pub fn ik_batch_into(
    solver: &IkSolver,
    poses: &[f64],
    opts: &IkOptions,
    max_solutions: usize,
    q: &mut [f64],
    counts: &mut [usize],
    flags: &mut [u8],
    status: &mut [PoseStatus],
    ws: &mut SolverWorkspace,
) -> IkResult<()> {
    let targets = targets_from_rows(poses)?;
    let nj = solver.n_joints();
    solve_batch_into(
        &targets,
        nj,
        max_solutions,
        q,
        counts,
        flags,
        status,
        |_, t, sols| solver.solve(t, opts, ws, sols),
    )
}

/// The slot filling of [`ik_batch_into`] for checked `targets` and any per-pose solve: `solve(i, target, out)`
/// writes the solutions of pose `i` (0-based within `targets`) into `out` and returns how many were found (e.g.
/// [`IkSolver::solve_near`], [`IkSolver::solve_from`] with per-pose seeds). Outputs as in [`ik_batch_into`]
/// (`n_joints` is the width J); a solve's [`IkError::InvalidOption`] aborts the batch, every other error is that
/// pose's [`PoseStatus::Failed`].
///
/// # Errors
/// [`IkError::InvalidOption`] for `max_solutions == 0` or from `solve`; shape errors naming the output whose
/// length does not match.
#[allow(clippy::too_many_arguments)]
pub fn solve_batch_into<F>(
    targets: &[Target],
    n_joints: usize,
    max_solutions: usize,
    q: &mut [f64],
    counts: &mut [usize],
    flags: &mut [u8],
    status: &mut [PoseStatus],
    mut solve: F,
) -> IkResult<()>
where
    F: FnMut(usize, &Target, &mut Solutions) -> IkResult<usize>,
{
    let n = targets.len();
    let nj = n_joints;
    if max_solutions == 0 {
        return Err(super::error::invalid_option(
            "max_solutions",
            "must be at least 1",
        ));
    }
    for (what, len, want) in [
        ("q", q.len(), n * max_solutions * nj),
        ("counts", counts.len(), n),
        ("flags", flags.len(), n * max_solutions),
        ("status", status.len(), n),
    ] {
        if len != want {
            return Err(shape(what, format!("length {want}"), len.to_string()).into());
        }
    }
    let mut sols = Solutions::new(nj);
    for (i, t) in targets.iter().enumerate() {
        let qi = &mut q[i * max_solutions * nj..(i + 1) * max_solutions * nj];
        let fi = &mut flags[i * max_solutions..(i + 1) * max_solutions];
        qi.fill(f64::NAN);
        fi.fill(FLAG_EMPTY);
        match solve(i, t, &mut sols) {
            Ok(found) => {
                let k = found.min(max_solutions).min(sols.len());
                for (s, (qs, info)) in sols.iter().take(k).enumerate() {
                    qi[s * nj..(s + 1) * nj].copy_from_slice(qs);
                    fi[s] = match info.configuration {
                        Some(c) => c.index(),
                        None => FLAG_NO_CONFIGURATION,
                    } | if info.singular { FLAG_SINGULAR } else { 0 }
                        | if info.joint_errors.is_some() {
                            FLAG_JOINT_ERRORS
                        } else {
                            0
                        };
                }
                counts[i] = k;
                status[i] = if found > max_solutions {
                    PoseStatus::Truncated { found }
                } else {
                    PoseStatus::Solved
                };
            }
            Err(e @ IkError::InvalidOption { .. }) => return Err(e),
            Err(e) => {
                counts[i] = 0;
                status[i] = PoseStatus::Failed(e);
            }
        }
    }
    Ok(())
}

/// [`ik_batch_into`] with freshly allocated outputs (sequential; see [`ik_batch_into`] for chunked callers).
///
/// # Errors
/// As [`ik_batch_into`].
pub fn ik_batch(
    solver: &IkSolver,
    poses: &[f64],
    opts: &IkOptions,
    max_solutions: usize,
) -> IkResult<BatchOutput> {
    let n = poses.len() / 16;
    let nj = solver.n_joints();
    let mut out = BatchOutput {
        n_joints: nj,
        max_solutions,
        q: vec![f64::NAN; n * max_solutions * nj],
        counts: vec![0; n],
        flags: vec![FLAG_EMPTY; n * max_solutions],
        status: vec![PoseStatus::Solved; n],
    };
    let mut ws = solver.workspace();
    ik_batch_into(
        solver,
        poses,
        opts,
        max_solutions,
        &mut out.q,
        &mut out.counts,
        &mut out.flags,
        &mut out.status,
        &mut ws,
    )?;
    Ok(out)
}
