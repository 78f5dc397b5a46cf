//! Numerical inverse kinematics: Levenberg–Marquardt (damped least squares) on a [`Program`]'s forward kinematics
//! and joint Jacobian.
//!
//! The error of a configuration q is `e = [p* − p(q); L·ω]` with `ω = Log(R*·R(q)ᵀ)` the world-frame rotation
//! vector from the current to the target orientation and L the orientation weight (m/rad); position-only solves use
//! the first three rows. A step solves `(J Jᵀ + λI) y = e`, `δ = Jᵀy` (rows ≤ joints: the minimum-norm step of a
//! redundant or position-only problem) or `(JᵀJ + λI) δ = Jᵀe` (more rows than joints), and λ follows Nielsen's
//! gain-ratio rule (Madsen, Nielsen & Tingleff 2004, "Methods for non-linear least squares problems", §3.2), so it
//! vanishes near a regular solution and the last steps are Gauss–Newton steps (quadratic convergence). Joint limits
//! are kept by an active set (a joint on a limit that the step would push outward is held for that step) and by
//! projecting every trial point onto them (fixed-size kernel, ≤ 8 joints; the general kernel only projects).
//! A solve held at a limit on its way (a step that overshoots a limit close to the solution stalls there) is
//! repeated without the limits from the same seed, and its solution kept if whole turns bring it inside them.
//!
//! The solver sees the model only through `program_fk` / `program_jacobian` (the module's two evaluation hooks):
//! joint error terms evaluated inside the program, with their derivative in the joint Jacobian, are handled
//! unchanged.

use super::error::{invalid_option, IkError, IkResult};
use super::{program_jacobian, rotation_vector, Pose, Residual, Target};
use crate::error::shape;
use crate::eval::{Program, Span, Workspace};
use crate::robot::{JointType, Robot};
use nalgebra::{SMatrix, SVector};
use std::f64::consts::TAU;

/// Consecutive steps at a limit whose linear model predicts less than 10 % reduction of the cost (a minimum on the
/// limit with a non-zero residual) before the solver gives up.
pub(super) const STALL: usize = 4;

/// What the numerical solver matches.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mode {
    /// Position and orientation (6 equations).
    #[default]
    Pose,
    /// TCP position only (3 equations); the orientation is left free (minimum-norm steps).
    Position,
}

/// Options of [`Numerical::solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumericalOptions {
    /// Full pose or position only. Default [`Mode::Pose`].
    pub mode: Mode,
    /// Converged when the TCP is this close (m). Default 1e-10 m.
    pub position_tolerance: f64,
    /// ... and its orientation this close (rad, pose mode). Default 1e-10 rad.
    pub orientation_tolerance: f64,
    /// Jacobian evaluations allowed. Default 100.
    pub max_iterations: usize,
    /// Initial damping relative to the largest diagonal entry of `J Jᵀ`. Default 1e-6 (a good seed: nearly
    /// Gauss–Newton from the start; the gain-ratio rule raises it when a step fails).
    pub damping: f64,
    /// Metres per radian of orientation error in the least-squares cost. Default 1 m/rad.
    pub orientation_weight: f64,
    /// Keep every iterate inside the joint limits (if that stalls at a limit, the solve is repeated without them
    /// and its solution kept when whole turns bring it inside). Solutions are always inside. Default true.
    pub limits: bool,
}

impl Default for NumericalOptions {
    fn default() -> Self {
        NumericalOptions {
            mode: Mode::Pose,
            position_tolerance: 1e-10,
            orientation_tolerance: 1e-10,
            max_iterations: 100,
            damping: 1e-6,
            orientation_weight: 1.0,
            limits: true,
        }
    }
}

impl NumericalOptions {
    /// Check the options (every solve does; callers that validate before any work call it first).
    ///
    /// # Errors
    /// [`IkError::InvalidOption`] naming the first bad field.
    pub fn check(&self) -> IkResult<()> {
        for (name, v) in [
            ("position_tolerance", self.position_tolerance),
            ("orientation_tolerance", self.orientation_tolerance),
            ("orientation_weight", self.orientation_weight),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid_option(
                    name,
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return Err(invalid_option(
                "damping",
                format!("must be finite and ≥ 0, got {}", self.damping),
            ));
        }
        if self.max_iterations == 0 {
            return Err(invalid_option("max_iterations", "must be at least 1"));
        }
        Ok(())
    }
}

/// A numerical solver for one compiled model (world frame to TCP).
#[derive(Clone, Debug)]
pub struct Numerical {
    program: Program,
    n_joints: usize,
    limits: Vec<Option<(f64, f64)>>,
    /// One turn in reading units for revolute joints (2π/|gain|), `None` for prismatic ones.
    periods: Vec<Option<f64>>,
}

/// Caller-owned scratch space of [`Numerical::solve`]; reuse one per thread.
#[derive(Clone, Debug)]
pub struct NumericalWorkspace {
    pub(super) ws: Workspace,
    pub(super) jac: Vec<f64>,
    jac_trial: Vec<f64>,
    q: Vec<f64>,
    q_trial: Vec<f64>,
    delta: Vec<f64>,
}

impl Numerical {
    /// The solver for `robot` at its current parameter values.
    ///
    /// # Errors
    /// Errors of [`Program::new`].
    pub fn new(robot: &Robot) -> IkResult<Numerical> {
        let program = Program::new(robot, Span::default(), &[])?;
        let values = robot.values();
        let mut periods = Vec::with_capacity(robot.n_joints());
        for l in robot.links() {
            if let (Some(_), Some(g)) = (l.joint, l.gain) {
                periods.push((l.joint_type == JointType::Revolute).then(|| TAU / values[g].abs()));
            }
        }
        Numerical::from_program(program, robot.joint_limits().to_vec(), periods)
    }

    /// A solver for an already compiled program (e.g. one with joint error terms), with the joint limits and the
    /// turn periods (`Some(2π/|gain|)` for revolute joints) of its joints.
    ///
    /// # Errors
    /// [`KinematicsError::ShapeMismatch`](crate::KinematicsError::ShapeMismatch) if `limits` or `periods` do not
    /// have one entry per joint.
    pub fn from_program(
        program: Program,
        limits: Vec<Option<(f64, f64)>>,
        periods: Vec<Option<f64>>,
    ) -> IkResult<Numerical> {
        let nj = program.n_joints();
        for (what, len) in [("limits", limits.len()), ("periods", periods.len())] {
            if len != nj {
                return Err(shape(
                    what,
                    format!("length {nj} (one per joint)"),
                    len.to_string(),
                )
                .into());
            }
        }
        Ok(Numerical {
            program,
            n_joints: nj,
            limits,
            periods,
        })
    }

    /// Width of a joint vector.
    pub fn n_joints(&self) -> usize {
        self.n_joints
    }

    /// The compiled model.
    pub fn program(&self) -> &Program {
        &self.program
    }

    /// Joint limits.
    pub fn limits(&self) -> &[Option<(f64, f64)>] {
        &self.limits
    }

    /// Turn periods (reading units) of revolute joints.
    pub fn periods(&self) -> &[Option<f64>] {
        &self.periods
    }

    /// Scratch space for evaluations of the program.
    pub(crate) fn eval_workspace(&self) -> Workspace {
        Workspace::new(&self.program)
    }

    /// Scratch space for this solver.
    pub fn workspace(&self) -> NumericalWorkspace {
        let nj = self.n_joints;
        NumericalWorkspace {
            ws: Workspace::new(&self.program),
            jac: vec![0.0; 6 * nj],
            jac_trial: vec![0.0; 6 * nj],
            q: vec![0.0; nj],
            q_trial: vec![0.0; nj],
            delta: vec![0.0; nj],
        }
    }

    /// Project `q` onto the limits; whether any joint moved.
    fn clamp(&self, q: &mut [f64]) -> bool {
        let mut moved = false;
        for (x, lim) in q.iter_mut().zip(&self.limits) {
            if let Some((lo, hi)) = *lim {
                let c = x.clamp(lo, hi);
                moved |= c != *x;
                *x = c;
            }
        }
        moved
    }

    /// Solve for `target` from `seed`; writes the solution into `q_out` and returns the iterations (Jacobian
    /// evaluations) and the remaining error.
    ///
    /// # Errors
    /// [`IkError::NotConverged`] with the remaining error if the tolerances are not met within `max_iterations`
    /// (an unreachable target ends here: no best effort is returned as a solution); shape and finiteness errors for
    /// `seed` or `q_out`; [`IkError::InvalidOption`] for bad options.
    pub fn solve(
        &self,
        target: &Target,
        seed: &[f64],
        opts: &NumericalOptions,
        ws: &mut NumericalWorkspace,
        q_out: &mut [f64],
    ) -> IkResult<(usize, Residual)> {
        let nj = self.n_joints;
        opts.check()?;
        for (what, len) in [("seed", seed.len()), ("q_out", q_out.len())] {
            if len != nj {
                return Err(shape(what, format!("length {nj}"), len.to_string()).into());
            }
        }
        crate::eval::check_joint_values("seed", seed, |j| format!("joint {}", j + 1))?;
        if ws.q.len() != nj {
            *ws = self.workspace();
        }
        let first = self.iterate(target, seed, opts, ws, q_out);
        match first {
            // Held at a limit on the way (a step that overshoots a limit near which the solution lies): iterate
            // without the limits from the same seed and keep the solution if whole turns bring it inside them.
            Err(IkError::NotConverged { iterations, .. })
                if opts.limits && self.limits.iter().any(Option::is_some) =>
            {
                let free = NumericalOptions {
                    limits: false,
                    ..*opts
                };
                match self.iterate(target, seed, &free, ws, q_out) {
                    Ok((more, res)) if self.turn_inside_limits(q_out) => {
                        Ok((iterations + more, res))
                    }
                    _ => first,
                }
            }
            other => other,
        }
    }

    /// Move each joint outside its limits by whole turns (revolute joints) to inside them; whether all are inside.
    fn turn_inside_limits(&self, q: &mut [f64]) -> bool {
        for ((x, lim), period) in q.iter_mut().zip(&self.limits).zip(&self.periods) {
            let Some((lo, hi)) = *lim else { continue };
            if *x >= lo && *x <= hi {
                continue;
            }
            let Some(p) = *period else { return false };
            let shifted = *x - ((*x - lo) / p).floor() * p;
            if shifted > hi {
                return false;
            }
            *x = shifted;
        }
        true
    }

    /// The iteration of [`Numerical::solve`] on checked arguments.
    fn iterate(
        &self,
        target: &Target,
        seed: &[f64],
        opts: &NumericalOptions,
        ws: &mut NumericalWorkspace,
        q_out: &mut [f64],
    ) -> IkResult<(usize, Residual)> {
        let nj = self.n_joints;
        let rows = match opts.mode {
            Mode::Pose => 6,
            Mode::Position => 3,
        };
        macro_rules! fixed {
            ($($n:literal)*) => {
                match (rows, nj) {
                    $(
                        (6, $n) => return super::numerical_fixed::solve::<6, $n>(self, target, seed, opts, ws, q_out),
                        (3, $n) => return super::numerical_fixed::solve::<3, $n>(self, target, seed, opts, ws, q_out),
                    )*
                    _ => {}
                }
            };
        }
        fixed!(1 2 3 4 5 6 7 8);
        // Longer chains: the same iteration on dynamically sized arrays.
        let w = opts.orientation_weight;
        ws.q.copy_from_slice(seed);
        if opts.limits {
            self.clamp(&mut ws.q);
        }
        let pose = program_jacobian(&self.program, &ws.q, &mut ws.jac, &mut ws.ws)?;
        weigh(&mut ws.jac, nj, w);
        let mut e = error(&pose, target, w, rows);
        let mut cost = 0.5 * norm2(&e[..rows]);
        let mut iterations = 1;
        let scale = gram_max(&ws.jac, nj, rows).max(1e-300);
        let mut lambda = opts.damping * scale;
        let mut nu = 2.0;
        let mut stalled = 0;
        loop {
            let res = residual(&e, w, rows);
            if res.position <= opts.position_tolerance
                && res.orientation <= opts.orientation_tolerance
            {
                q_out.copy_from_slice(&ws.q);
                return Ok((iterations, res));
            }
            if iterations >= opts.max_iterations || !lambda.is_finite() || lambda > 1e30 * scale {
                return Err(IkError::NotConverged {
                    iterations,
                    position_error: res.position,
                    orientation_error: res.orientation,
                });
            }
            if !step(&ws.jac, nj, rows, &e, lambda, &mut ws.delta) {
                // Not positive definite (λ = 0 at a singular configuration): damp more.
                lambda = if lambda == 0.0 {
                    1e-12 * scale
                } else {
                    lambda * nu
                };
                nu *= 2.0;
                continue;
            }
            for j in 0..nj {
                ws.q_trial[j] = ws.q[j] + ws.delta[j];
            }
            let clamped = opts.limits && self.clamp(&mut ws.q_trial);
            let mut dmax = 0.0f64;
            let mut qmax = 0.0f64;
            for j in 0..nj {
                ws.delta[j] = ws.q_trial[j] - ws.q[j];
                dmax = dmax.max(ws.delta[j].abs());
                qmax = qmax.max(ws.q[j].abs());
            }
            if dmax <= 1e-15 * (1.0 + qmax) {
                // No step left (pressed against a limit, or converged as far as rounding allows).
                return Err(IkError::NotConverged {
                    iterations,
                    position_error: res.position,
                    orientation_error: res.orientation,
                });
            }
            let predicted = cost - 0.5 * linear_residual2(&ws.jac, nj, rows, &e, &ws.delta);
            let pose_t =
                program_jacobian(&self.program, &ws.q_trial, &mut ws.jac_trial, &mut ws.ws)?;
            weigh(&mut ws.jac_trial, nj, w);
            iterations += 1;
            let e_t = error(&pose_t, target, w, rows);
            let cost_t = 0.5 * norm2(&e_t[..rows]);
            // Pressed against a limit with little reduction predicted: the solution lies outside the limits.
            if clamped && predicted < 0.1 * cost {
                stalled += 1;
                if stalled >= STALL {
                    let r = residual(&e, w, rows);
                    return Err(IkError::NotConverged {
                        iterations,
                        position_error: r.position,
                        orientation_error: r.orientation,
                    });
                }
            } else {
                stalled = 0;
            }
            if cost_t < cost {
                let rho = if predicted > 0.0 {
                    (cost - cost_t) / predicted
                } else {
                    1.0
                };
                std::mem::swap(&mut ws.q, &mut ws.q_trial);
                std::mem::swap(&mut ws.jac, &mut ws.jac_trial);
                e = e_t;
                cost = cost_t;
                let f = 1.0 - (2.0 * rho - 1.0).powi(3);
                lambda *= f.max(1.0 / 3.0);
                nu = 2.0;
            } else {
                lambda = if lambda == 0.0 {
                    1e-12 * scale
                } else {
                    lambda * nu
                };
                nu *= 2.0;
            }
        }
    }
}

/// `[p* − p; w·Log(R*·Rᵀ)]` (the orientation rows only in pose mode).
#[inline]
pub(super) fn error(pose: &Pose, target: &Target, w: f64, rows: usize) -> [f64; 6] {
    let dp = target.position - pose.p;
    let mut e = [dp.x, dp.y, dp.z, 0.0, 0.0, 0.0];
    if rows == 6 {
        let om = rotation_vector(&(target.rotation * pose.r.transpose()));
        e[3] = w * om.x;
        e[4] = w * om.y;
        e[5] = w * om.z;
    }
    e
}

fn residual(e: &[f64; 6], w: f64, rows: usize) -> Residual {
    Residual {
        position: norm2(&e[..3]).sqrt(),
        orientation: if rows == 6 {
            norm2(&e[3..]).sqrt() / w
        } else {
            0.0
        },
    }
}

#[inline]
fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// Scale the orientation rows of a 6 × J Jacobian by the orientation weight.
#[inline]
fn weigh(jac: &mut [f64], nj: usize, w: f64) {
    if w != 1.0 {
        for v in &mut jac[3 * nj..6 * nj] {
            *v *= w;
        }
    }
}

/// `|e − J δ|²`.
fn linear_residual2(jac: &[f64], nj: usize, rows: usize, e: &[f64; 6], d: &[f64]) -> f64 {
    (0..rows)
        .map(|r| {
            let jd: f64 = (0..nj).map(|j| jac[r * nj + j] * d[j]).sum();
            (e[r] - jd).powi(2)
        })
        .sum()
}

/// The largest diagonal entry of the Gram matrix the steps factor (`J Jᵀ` or `JᵀJ`): the scale of the damping.
fn gram_max(jac: &[f64], nj: usize, rows: usize) -> f64 {
    if rows <= nj {
        (0..rows)
            .map(|r| (0..nj).map(|j| jac[r * nj + j].powi(2)).sum::<f64>())
            .fold(0.0, f64::max)
    } else {
        (0..nj)
            .map(|j| (0..rows).map(|r| jac[r * nj + j].powi(2)).sum::<f64>())
            .fold(0.0, f64::max)
    }
}

/// One damped step into `delta`; false if the damped matrix is not positive definite (λ = 0 at a singular
/// configuration).
fn step(jac: &[f64], nj: usize, rows: usize, e: &[f64; 6], lambda: f64, delta: &mut [f64]) -> bool {
    let mut a = [0.0; 36];
    let mut b = [0.0; 6];
    let mut x = [0.0; 6];
    if rows <= nj {
        // (J Jᵀ + λI) y = e, δ = Jᵀ y.
        for r in 0..rows {
            for s in 0..=r {
                let v: f64 = (0..nj).map(|j| jac[r * nj + j] * jac[s * nj + j]).sum();
                a[r * rows + s] = v;
                a[s * rows + r] = v;
            }
            b[r] = e[r];
        }
        for r in 0..rows {
            a[r * rows + r] += lambda;
        }
        if !solve_spd(rows, &a, &b, &mut x) {
            return false;
        }
        for j in 0..nj {
            delta[j] = (0..rows).map(|r| jac[r * nj + j] * x[r]).sum();
        }
        true
    } else {
        // (JᵀJ + λI) δ = Jᵀ e.
        for i in 0..nj {
            for k in 0..=i {
                let v: f64 = (0..rows).map(|r| jac[r * nj + i] * jac[r * nj + k]).sum();
                a[i * nj + k] = v;
                a[k * nj + i] = v;
            }
            b[i] = (0..rows).map(|r| jac[r * nj + i] * e[r]).sum();
        }
        for i in 0..nj {
            a[i * nj + i] += lambda;
        }
        if !solve_spd(nj, &a, &b, &mut x) {
            return false;
        }
        delta.copy_from_slice(&x[..nj]);
        true
    }
}

fn spd<const K: usize>(a: &[f64; 36], b: &[f64; 6], x: &mut [f64; 6]) -> bool {
    let m = SMatrix::<f64, K, K>::from_fn(|i, j| a[i * K + j]);
    let v = SVector::<f64, K>::from_fn(|i, _| b[i]);
    match m.cholesky() {
        Some(c) => {
            let s = c.solve(&v);
            if s.iter().all(|v| v.is_finite()) {
                x[..K].copy_from_slice(s.as_slice());
                true
            } else {
                false
            }
        }
        None => false,
    }
}

/// Solve the `k × k` (k ≤ 6) symmetric positive definite system `a x = b` (fixed-size Cholesky).
fn solve_spd(k: usize, a: &[f64; 36], b: &[f64; 6], x: &mut [f64; 6]) -> bool {
    match k {
        1 => spd::<1>(a, b, x),
        2 => spd::<2>(a, b, x),
        3 => spd::<3>(a, b, x),
        4 => spd::<4>(a, b, x),
        5 => spd::<5>(a, b, x),
        6 => spd::<6>(a, b, x),
        _ => false,
    }
}
