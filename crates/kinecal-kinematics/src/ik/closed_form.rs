//! Closed-form inverse kinematics of six-axis arms ([`Structure::SphericalWrist`], [`Structure::ThreeParallel`]).
//!
//! Spherical wrist (Pieper 1968; the KR6 derivation of Icli 2020, the TriCal thesis §3.4, generalised): the
//! wrist centre W is fixed in link 3, so joint 1 follows from the height of W along the parallel axes 2 ∥ 3 (two
//! roots: shoulder front/back), joints 2 and 3 from a planar two-link problem (two roots: elbow up/down), and joints
//! 4–6 from the remaining rotation (two roots: wrist flip).
//!
//! Three parallel axes (Hawkins 2013 for the UR5/UR10, generalised): the point where axes 5 and 6 meet is fixed in
//! link 4 and gives joint 1; the angle between axis 6 and the parallel axes gives joint 5, its direction joint 6;
//! the origin of the joint-4 frame then gives joints 2 and 3 by the same planar problem, and joint 4 closes the
//! rotation.
//!
//! Every equation is of the form `P cos θ + Q sin θ = R`, solved without inverse trigonometric functions until the
//! final `atan2` of each joint. The enumeration of the branches is in `closed_form/branches.rs`; here the options,
//! the reading map (offsets, gains, turns) and the joint limits.

mod branches;
mod roots;

use super::chain::{JointChain, JointMap};
use super::error::{IkError, IkResult};
use super::structure::{Geometry, Structure, StructureTolerance};
use super::{SolutionInfo, Solutions, Target};
use crate::robot::Robot;
use branches::angles;
use roots::Cs;

/// Which turns of a joint (q + k·2π/gain) are returned.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Turns {
    /// One per joint: the turn inside the limits nearest to the reference configuration (or to 0).
    #[default]
    Nearest,
    /// Every turn inside the limits, each combination a separate solution (a joint without limits: the nearest).
    All,
}

/// Options of [`ClosedForm::solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedFormOptions {
    /// Which turns to return. Default [`Turns::Nearest`].
    pub turns: Turns,
    /// Reference joint readings (rad): turns are chosen nearest to them, and a free joint at a singularity
    /// (joint 1 with the wrist point on axis 1, joint 4 or 6 with axes 4 and 6 aligned) takes its value. Default 0.
    pub reference: Option<[f64; 6]>,
    /// Drop solutions outside the joint limits. Default true.
    pub limits: bool,
    /// A solution is flagged singular when the sine measuring its nearness to the shoulder, elbow or wrist
    /// singularity is below this. Default 1e-6.
    pub singular_tolerance: f64,
    /// Drop singular solutions; if none is left, fail with [`IkError::Singular`]. Default false.
    pub reject_singular: bool,
}

impl ClosedFormOptions {
    /// Check the options (every solve does; callers that validate before any work call it first).
    ///
    /// # Errors
    /// [`IkError::InvalidOption`] for a negative or non-finite `singular_tolerance`.
    pub fn check(&self) -> IkResult<()> {
        if !(self.singular_tolerance.is_finite() && self.singular_tolerance >= 0.0) {
            return Err(super::error::invalid_option(
                "singular_tolerance",
                format!("must be finite and ≥ 0, got {}", self.singular_tolerance),
            ));
        }
        Ok(())
    }
}

impl Default for ClosedFormOptions {
    fn default() -> Self {
        ClosedFormOptions {
            turns: Turns::Nearest,
            reference: None,
            limits: true,
            singular_tolerance: 1e-6,
            reject_singular: false,
        }
    }
}

/// A closed-form inverse kinematics solver, built from a robot's current parameter values.
#[derive(Clone, Debug)]
pub struct ClosedForm {
    g: Geometry,
}

impl ClosedForm {
    /// The closed form of `robot` at its current parameter values, with the default [`StructureTolerance`].
    ///
    /// # Errors
    /// [`IkError::NotApplicable`] naming the failing structural condition (number or type of joints, axes 2 and 3
    /// not parallel, axes 4–6 not meeting, …).
    pub fn new(robot: &Robot) -> IkResult<ClosedForm> {
        ClosedForm::with_tolerance(robot, StructureTolerance::default())
    }

    /// [`ClosedForm::new`] with a given structure tolerance.
    ///
    /// # Errors
    /// As [`ClosedForm::new`]; [`IkError::InvalidOption`] for a negative or non-finite tolerance.
    pub fn with_tolerance(robot: &Robot, tol: StructureTolerance) -> IkResult<ClosedForm> {
        for (name, v) in [("length", tol.length), ("angle", tol.angle)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(super::error::invalid_option(
                    name,
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        let chain = JointChain::new(robot)?;
        Ok(ClosedForm {
            g: Geometry::detect(&chain, tol)?,
        })
    }

    /// The structure found.
    pub fn structure(&self) -> Structure {
        self.g.structure
    }

    /// Every solution for `target` (world frame), with its configuration flags, written into `out` (cleared
    /// first) in order of [`Configuration::index`](super::Configuration::index); returns how many.
    ///
    /// # Errors
    /// [`IkError::Unreachable`] if no branch reaches the target (with the shortfall); [`IkError::OutsideLimits`] if
    /// every solution violates a joint limit; [`IkError::Singular`] with `reject_singular` when only singular
    /// solutions exist; [`IkError::InvalidOption`] for a bad option.
    pub fn solve(
        &self,
        target: &Target,
        opts: &ClosedFormOptions,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        self.solve_impl(target, opts, out, false, None)
    }

    /// [`ClosedForm::solve`] for seeding a neighbouring model: targets slightly out of reach get the boundary
    /// configuration.
    pub(crate) fn solve_seeds(
        &self,
        target: &Target,
        opts: &ClosedFormOptions,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        self.solve_impl(target, opts, out, true, None)
    }

    /// [`ClosedForm::solve_seeds`] with joint 1 held at rotation `theta1` (seeds near the shoulder singularity,
    /// where joint 1 of a neighbouring model can be anywhere).
    pub(crate) fn solve_seeds_at_joint1(
        &self,
        target: &Target,
        theta1: f64,
        opts: &ClosedFormOptions,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        self.solve_impl(target, opts, out, true, Some(Cs::of(theta1)))
    }

    fn solve_impl(
        &self,
        target: &Target,
        opts: &ClosedFormOptions,
        out: &mut Solutions,
        clamp: bool,
        joint1: Option<Cs>,
    ) -> IkResult<usize> {
        out.reset(6);
        opts.check()?;
        let reference = opts.reference.unwrap_or([0.0; 6]);
        if let Some(k) = reference
            .iter()
            .position(|v| !(v.is_finite() && v.abs() <= crate::eval::MAX_JOINT_VALUE))
        {
            return Err(super::error::invalid_option(
                "reference",
                format!(
                    "joint {} is {} (must be finite, within ±{:e})",
                    k + 1,
                    reference[k],
                    crate::eval::MAX_JOINT_VALUE
                ),
            ));
        }
        let raw = self.raw(target, &reference, opts.singular_tolerance, clamp, joint1);
        if raw.n == 0 {
            return Err(IkError::Unreachable {
                reason: raw.why.to_string(),
                distance: raw.short.max(0.0),
            });
        }
        let lanes = angles(&raw);
        // In order of configuration index (a counting sort; a merged pair with equal flags keeps both).
        let mut count = [0usize; 9];
        let mut index = [0u8; 8];
        for i in 0..raw.n {
            index[i] = raw.sol[i].config.index();
            count[index[i] as usize + 1] += 1;
        }
        for b in 0..8 {
            count[b + 1] += count[b];
        }
        let mut order = [0usize; 8];
        for i in 0..raw.n {
            let b = index[i] as usize;
            order[count[b]] = i;
            count[b] += 1;
        }
        let mut first_violation: Option<(usize, f64, f64, f64)> = None;
        let mut singular_dropped: Option<f64> = None;
        let mut turns: [Vec<f64>; 6] = Default::default();
        for &i in &order[..raw.n] {
            let r = &raw.sol[i];
            if opts.reject_singular && r.singular {
                singular_dropped = Some(0.0);
                continue;
            }
            let info = SolutionInfo {
                configuration: Some(r.config),
                singular: r.singular,
                iterations: 0,
                residual: None,
                joint_errors: None,
            };
            let mut q = [0.0; 6];
            let mut ok = true;
            for (j, jm) in self.g.joints.iter().enumerate() {
                let q0 = jm.reading(lanes[r.lane[j] as usize]);
                let limits = if opts.limits { jm.limits } else { None };
                match jm.nearest_within(q0, reference[j], limits) {
                    Some(v) => q[j] = v,
                    None => {
                        if first_violation.is_none() {
                            let (v, _) = jm.violation(q0);
                            let (lo, hi) = jm.limits.unwrap_or((v, v));
                            first_violation = Some((j + 1, v, lo, hi));
                        }
                        ok = false;
                        break;
                    }
                }
                if opts.turns == Turns::All {
                    let m = JointMap::new(jm.offset, jm.gain, jm.period, limits);
                    m.all_turns(q0, reference[j], &mut turns[j]);
                }
            }
            if !ok {
                continue;
            }
            match opts.turns {
                Turns::Nearest => out.push(&q, info),
                Turns::All => push_combinations(&turns, info, out),
            }
        }
        if out.is_empty() {
            if let Some((joint, value, min, max)) = first_violation {
                return Err(IkError::OutsideLimits {
                    solutions: raw.n,
                    joint,
                    value,
                    min,
                    max,
                });
            }
            if singular_dropped.is_some() {
                return Err(IkError::Singular {
                    reason: "every solution is at a shoulder, elbow or wrist singularity".into(),
                    measure: opts.singular_tolerance,
                });
            }
        }
        Ok(out.len())
    }
}

/// Every combination of the per-joint turns.
pub(crate) fn push_combinations(turns: &[Vec<f64>; 6], info: SolutionInfo, out: &mut Solutions) {
    let mut idx = [0usize; 6];
    loop {
        let q: [f64; 6] = std::array::from_fn(|j| turns[j][idx[j]]);
        out.push(&q, info);
        let mut j = 0;
        loop {
            idx[j] += 1;
            if idx[j] < turns[j].len() {
                break;
            }
            idx[j] = 0;
            j += 1;
            if j == 6 {
                return;
            }
        }
    }
}
