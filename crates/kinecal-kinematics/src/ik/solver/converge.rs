//! An [`IkSolver`]'s numerical solve from several seeds: the closed-form branches of the nominal model (or given
//! configurations), each converged by the numerical solver, distinct solutions inside the limits kept; near the
//! shoulder and wrist singularities, retries from seeds with joint 1, or the split between joints 4 and 6, turned.

use super::{IkOptions, IkSolver, SolverWorkspace};
use crate::ik::chain::JointMap;
use crate::ik::closed_form::{ClosedFormOptions, Turns};
use crate::ik::error::{IkError, IkResult};
use crate::ik::numerical::NumericalOptions;
use crate::ik::{SolutionInfo, Solutions, Target};

/// Two solutions closer than this in every joint (modulo turns) are the same.
const SAME: f64 = 1e-6;

/// A failed solve that came this close (m) to the target triggers the wrist-split retry of `converge`.
const RESCUE: f64 = 0.01;

/// What the seeds of one solve came to.
struct Tally {
    best: Option<IkError>,
    violation: Option<IkError>,
    converged: usize,
}
impl IkSolver {
    /// Closed-form branches of the nominal model (no joint limits: a branch just outside them may converge
    /// inside) into `ws.seeds`; the reference configuration if the nominal model cannot reach the target.
    pub(super) fn seeds(
        &self,
        target: &Target,
        opts: &IkOptions,
        ws: &mut SolverWorkspace,
    ) -> IkResult<()> {
        let Some(c) = &self.closed else {
            return Ok(());
        };
        let cf = ClosedFormOptions {
            turns: Turns::Nearest,
            limits: false,
            reject_singular: false,
            ..opts.closed_form
        };
        match c.solve_seeds(target, &cf, &mut ws.seeds) {
            Ok(_) => Ok(()),
            Err(IkError::Unreachable { .. }) | Err(IkError::OutsideLimits { .. }) => {
                ws.seeds.reset(6);
                let r = opts.closed_form.reference.unwrap_or([0.0; 6]);
                ws.seeds.push(
                    &r,
                    SolutionInfo {
                        configuration: None,
                        singular: false,
                        iterations: 0,
                        residual: None,
                        joint_errors: None,
                    },
                );
                Ok(())
            }
            Err(e) => Err(e),
        }
    }

    /// Run the numerical solver from each seed; keep distinct converged solutions (inside the limits, at the turn
    /// nearest to the seed) until `want` are found. If none converges but one came within [`RESCUE`] of the
    /// target (a pose near the shoulder or wrist singularity, where a seed's joint 1, or its split between joints
    /// 4 and 6, is arbitrary), seeds with joint 1 held at multiples of π/4 (only when the seeds are the closed
    /// form's branches), then the seeds with that split turned by multiples of π/4, are tried.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn converge(
        &self,
        target: &Target,
        seeds: &Solutions,
        order: &[usize],
        opts: &IkOptions,
        ws: &mut SolverWorkspace,
        out: &mut Solutions,
        want: usize,
    ) -> IkResult<usize> {
        let nj = self.n_joints();
        out.reset(nj);
        let mut tally = Tally {
            best: None,
            violation: None,
            converged: 0,
        };
        for &k in order {
            self.attempt(target, seeds.q(k), seeds.info(k), opts, ws, out, &mut tally)?;
            if out.len() >= want {
                break;
            }
        }
        let near = matches!(tally.best, Some(IkError::NotConverged { position_error, .. }) if position_error < RESCUE);
        let closed_seeds = order.len() <= 8 && seeds.iter().all(|(_, i)| i.configuration.is_some());
        if let (true, true, Some(c)) = (
            out.is_empty() && near && closed_seeds,
            nj == 6,
            &self.closed,
        ) {
            // Near the shoulder singularity joint 1 of the seeds is arbitrary: seeds with joint 1 held around the
            // circle.
            let cf = ClosedFormOptions {
                turns: Turns::Nearest,
                limits: false,
                reject_singular: false,
                ..opts.closed_form
            };
            let mut extra = Solutions::new(6);
            'shoulder: for k in 0..8 {
                let th1 = k as f64 * std::f64::consts::FRAC_PI_4;
                if c.solve_seeds_at_joint1(target, th1, &cf, &mut extra)
                    .is_err()
                {
                    continue;
                }
                for i in 0..extra.len() {
                    self.attempt(target, extra.q(i), extra.info(i), opts, ws, out, &mut tally)?;
                    if out.len() >= want.min(2) {
                        break 'shoulder;
                    }
                }
            }
        }
        if out.is_empty() && near && nj == 6 && self.closed.is_some() {
            let mut variant = [0.0; 6];
            'rescue: for &k in order {
                for step in 1..8 {
                    for sign in [1.0, -1.0] {
                        let d = step as f64 * std::f64::consts::FRAC_PI_4;
                        variant.copy_from_slice(seeds.q(k));
                        variant[3] += d;
                        variant[5] += sign * d;
                        self.attempt(target, &variant, seeds.info(k), opts, ws, out, &mut tally)?;
                        if out.len() >= want.min(2) {
                            break 'rescue;
                        }
                    }
                }
            }
        }
        if out.is_empty() {
            if let Some(IkError::OutsideLimits {
                joint,
                value,
                min,
                max,
                ..
            }) = tally.violation
            {
                return Err(IkError::OutsideLimits {
                    solutions: tally.converged,
                    joint,
                    value,
                    min,
                    max,
                });
            }
            return Err(tally.best.unwrap_or(IkError::NotConverged {
                iterations: 0,
                position_error: f64::INFINITY,
                orientation_error: f64::INFINITY,
            }));
        }
        Ok(out.len())
    }

    /// One numerical solve from `seed`; a distinct solution inside the limits is pushed to `out`.
    #[allow(clippy::too_many_arguments)]
    fn attempt(
        &self,
        target: &Target,
        seed: &[f64],
        sinfo: &SolutionInfo,
        opts: &IkOptions,
        ws: &mut SolverWorkspace,
        out: &mut Solutions,
        tally: &mut Tally,
    ) -> IkResult<()> {
        let nj = self.n_joints();
        let num = NumericalOptions {
            limits: opts.numerical.limits && opts.closed_form.limits,
            ..opts.numerical
        };
        let start = &mut ws.start;
        start.resize(nj, 0.0);
        // A seed turn outside the limits is moved inside when a turn of it is, else to the turn nearest to them
        // (and then clamped by the solver).
        for j in 0..nj {
            start[j] = seed[j];
            let m = &self.maps[j];
            if num.limits && m.period.is_finite() {
                start[j] = m
                    .nearest(seed[j], seed[j])
                    .unwrap_or_else(|| m.violation(seed[j]).0);
            }
        }
        let (iterations, residual) =
            match self
                .numerical
                .solve(target, start, &num, &mut ws.num, &mut ws.q)
            {
                Ok(r) => r,
                Err(e @ IkError::NotConverged { .. }) => {
                    if worse(&tally.best, &e) {
                        tally.best = Some(e);
                    }
                    return Ok(());
                }
                Err(e) => return Err(e),
            };
        tally.converged += 1;
        for j in 0..nj {
            let m = if opts.closed_form.limits {
                self.maps[j]
            } else {
                JointMap::new(0.0, 1.0, self.maps[j].period, None)
            };
            let ok = if m.period.is_finite() {
                match m.nearest(ws.q[j], start[j]) {
                    Some(v) => {
                        ws.q[j] = v;
                        true
                    }
                    None => false,
                }
            } else if let Some((lo, hi)) = m.limits {
                ws.q[j] >= lo - crate::ik::chain::LIMIT_SLACK
                    && ws.q[j] <= hi + crate::ik::chain::LIMIT_SLACK
            } else {
                true
            };
            if !ok {
                if tally.violation.is_none() {
                    let (v, _) = m.violation(ws.q[j]);
                    let (lo, hi) = m.limits.unwrap_or((v, v));
                    tally.violation = Some(IkError::OutsideLimits {
                        solutions: 0,
                        joint: j + 1,
                        value: v,
                        min: lo,
                        max: hi,
                    });
                }
                return Ok(());
            }
        }
        if !self.contains(out, &ws.q) {
            out.push(
                &ws.q,
                SolutionInfo {
                    configuration: sinfo.configuration,
                    singular: sinfo.singular,
                    iterations,
                    residual: Some(residual),
                    joint_errors: None,
                },
            );
        }
        Ok(())
    }

    /// Whether `q` is already in `out` (modulo turns).
    pub(super) fn contains(&self, out: &Solutions, q: &[f64]) -> bool {
        out.iter().any(|(s, _)| {
            s.iter().zip(q).zip(&self.maps).all(|((a, b), m)| {
                let d = a - b;
                let d = if m.period.is_finite() {
                    d - (d / m.period).round() * m.period
                } else {
                    d
                };
                d.abs() < SAME
            })
        })
    }
}

/// Whether `e` has a larger remaining error than `best` (or there is no best yet).
fn worse(best: &Option<IkError>, e: &IkError) -> bool {
    let err = |x: &IkError| match x {
        IkError::NotConverged {
            position_error,
            orientation_error,
            ..
        } => position_error + orientation_error,
        _ => f64::INFINITY,
    };
    match best {
        None => true,
        Some(b) => err(e) < err(b),
    }
}
