//! One entry point for any model: the closed form when the model has one, otherwise the numerical solver, seeded by
//! the closed form of the model's nominal values (a calibrated robot) or by given configurations.
//!
//! The solve from several seeds is in `solver/converge.rs`, the passage through the joint-error layer (compliance,
//! ...) in `solver/layer.rs`, the scratch space in `solver/workspace.rs`.

mod converge;
mod layer;
mod workspace;

use super::chain::JointMap;
use super::closed_form::{ClosedForm, ClosedFormOptions, Turns};
use super::compliance::ComplianceLayer;
use super::error::{IkError, IkResult};
use super::joint_errors::effective;
use super::numerical::{Numerical, NumericalOptions};
use super::structure::StructureTolerance;
use super::{SolutionInfo, Solutions, Target};
use crate::error::shape;
use crate::robot::Robot;
use layer::{Layer, LAYER_MARGIN};
use workspace::direction_rows;
pub use workspace::SolverWorkspace;

/// How an [`IkSolver`] solves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The model itself has a closed form: exact, all solutions.
    ClosedForm,
    /// The numerical solver on the model, seeded by every branch of a closed form: of the model's ideal structure
    /// when it deviates from one by little (a calibrated arm: axes within millimetres of meeting, a degree of
    /// parallel), otherwise of the seed model (its nominal values).
    SeededNumerical,
    /// The numerical solver only, seeded by the reference configuration or by given seeds.
    Numerical,
}

/// Options of [`IkSolver`] calls.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IkOptions {
    /// Closed-form options (also for the seeds: its `reference`, `limits`, `singular_tolerance`).
    pub closed_form: ClosedFormOptions,
    /// Numerical options (tolerances, iterations, damping, pose/position).
    pub numerical: NumericalOptions,
}

impl IkOptions {
    /// Check both option sets (every solve checks what it uses; callers that validate before any work call this).
    ///
    /// # Errors
    /// [`IkError::InvalidOption`] naming the first bad field.
    pub fn check(&self) -> IkResult<()> {
        self.closed_form.check()?;
        self.numerical.check()
    }
}
/// The inverse kinematics of one model.
#[derive(Clone, Debug)]
pub struct IkSolver {
    method: Method,
    closed: Option<ClosedForm>,
    numerical: Numerical,
    /// Reading map per joint (revolute joints; prismatic: period ∞), with the limits of the geometric solve.
    maps: Vec<JointMap>,
    /// The joint-error layer, when active at the robot's values (`None`: the geometric solve is the answer).
    layer: Option<Box<Layer>>,
}
/// The structural deviations a calibrated model may have (axes a few millimetres from meeting, a degree from
/// parallel) for the closed form of its ideal structure to seed the numerical solver: those seeds are off by about
/// the deviations themselves, not by the whole calibration correction.
const SEED_TOLERANCE: StructureTolerance = StructureTolerance {
    length: 5e-3,
    angle: 0.02,
};

impl IkSolver {
    /// The solver for `robot` at its current values: [`Method::ClosedForm`] if they have a closed form,
    /// [`Method::SeededNumerical`] if they are close to a structure that has one, or the nominal values have one,
    /// [`Method::Numerical`] otherwise.
    ///
    /// # Errors
    /// Errors of [`Numerical::new`].
    pub fn new(robot: &Robot) -> IkResult<IkSolver> {
        IkSolver::build(robot, &robot.with_values(&robot.nominal())?)
    }

    /// The solver for `robot`, seeded (when `robot` itself has no closed form) by the closed form of `seed_model`
    /// — e.g. the nominal robot, for a calibrated model stored with its identified values as nominal ones.
    ///
    /// # Errors
    /// Errors of [`Numerical::new`]; [`IkError::InvalidOption`] if the joint counts differ.
    pub fn with_seed_model(robot: &Robot, seed_model: &Robot) -> IkResult<IkSolver> {
        if seed_model.n_joints() != robot.n_joints() {
            return Err(super::error::invalid_option(
                "seed_model",
                format!(
                    "has {} joints, the robot {}",
                    seed_model.n_joints(),
                    robot.n_joints()
                ),
            ));
        }
        IkSolver::build(robot, seed_model)
    }

    fn build(robot: &Robot, seed_model: &Robot) -> IkResult<IkSolver> {
        let numerical = Numerical::new(robot)?;
        let values = robot.values();
        let (numerical, layer) = if robot.joint_errors_active(&values, &[]) {
            let maps = numerical
                .periods()
                .iter()
                .zip(numerical.limits())
                .map(|(p, l)| JointMap::new(0.0, 1.0, p.unwrap_or(f64::INFINITY), *l))
                .collect();
            let wide = numerical
                .limits()
                .iter()
                .map(|l| l.map(|(lo, hi)| (lo - LAYER_MARGIN, hi + LAYER_MARGIN)))
                .collect();
            let periods = numerical.periods().to_vec();
            (
                Numerical::from_program(numerical.program().clone(), wide, periods)?,
                Some(Box::new(Layer {
                    fast: ComplianceLayer::new(robot, &values),
                    robot: robot.clone(),
                    values,
                    maps,
                })),
            )
        } else {
            (numerical, None)
        };
        let (method, closed) = match ClosedForm::new(robot) {
            Ok(c) => (Method::ClosedForm, Some(c)),
            Err(IkError::NotApplicable { .. }) => {
                match ClosedForm::with_tolerance(robot, SEED_TOLERANCE)
                    .or_else(|_| ClosedForm::new(seed_model))
                {
                    Ok(c) => (Method::SeededNumerical, Some(c)),
                    Err(IkError::NotApplicable { .. }) => (Method::Numerical, None),
                    Err(e) => return Err(e),
                }
            }
            Err(e) => return Err(e),
        };
        let maps = numerical
            .periods()
            .iter()
            .zip(numerical.limits())
            .map(|(p, l)| JointMap::new(0.0, 1.0, p.unwrap_or(f64::INFINITY), *l))
            .collect();
        Ok(IkSolver {
            method,
            closed,
            numerical,
            maps,
            layer,
        })
    }

    /// Whether the robot's joint-error layer (compliance, ...) is active: solutions are then found for the
    /// effective joint values, their readings by inverting the layer, and each is checked by the full forward
    /// kinematics and the limits of the readings ([`SolutionInfo::joint_errors`]).
    pub fn joint_errors(&self) -> bool {
        self.layer.is_some()
    }

    /// How this solver solves.
    pub fn method(&self) -> Method {
        self.method
    }
    /// The closed form used (of the model, or of its nominal values for seeding).
    pub fn closed_form(&self) -> Option<&ClosedForm> {
        self.closed.as_ref()
    }
    /// The numerical solver of the model.
    pub fn numerical(&self) -> &Numerical {
        &self.numerical
    }
    /// Width of a joint vector.
    pub fn n_joints(&self) -> usize {
        self.numerical.n_joints()
    }

    /// Scratch space for this solver.
    pub fn workspace(&self) -> SolverWorkspace {
        SolverWorkspace {
            num: self.numerical.workspace(),
            seeds: Solutions::new(self.n_joints()),
            q: vec![0.0; self.n_joints()],
            start: vec![0.0; self.n_joints()],
            geo: Solutions::new(self.n_joints()),
            lq: Vec::new(),
            le: Vec::new(),
            rep: Vec::new(),
            directions: None,
            dir_rows: Vec::new(),
            eff_seeds: Vec::new(),
            turns: Default::default(),
        }
    }

    /// Every solution of `target` into `out` (cleared first); returns how many.
    ///
    /// [`Method::ClosedForm`]: all closed-form solutions. [`Method::SeededNumerical`]: every distinct solution the
    /// numerical solver converges to from the nominal closed form's branches, with the branch's configuration
    /// flags. [`Method::Numerical`]: the solution from the reference configuration (use
    /// [`IkSolver::solve_from`] with more seeds for more).
    ///
    /// With an active joint-error layer ([`IkSolver::joint_errors`]) every method solves the geometry for the
    /// effective joint values, inverts the layer for the readings (with the directions of
    /// [`SolverWorkspace::set_directions`]), and keeps the solutions whose full forward kinematics meets the
    /// numerical tolerances and whose readings are inside the limits (turns as the options ask, on the readings).
    ///
    /// # Errors
    /// [`ClosedForm::solve`]'s errors for the closed form; for the numerical methods
    /// [`IkError::OutsideLimits`] if every converged solution violates a limit, else [`IkError::NotConverged`]
    /// with the smallest remaining error (an unreachable target).
    pub fn solve(
        &self,
        target: &Target,
        opts: &IkOptions,
        ws: &mut SolverWorkspace,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        match (self.method, &self.closed) {
            (Method::ClosedForm, Some(c)) => match &self.layer {
                None => c.solve(target, &opts.closed_form, out),
                Some(layer) => {
                    // Turns and limits are the readings' business: one turn per branch here.
                    let cf = ClosedFormOptions {
                        limits: false,
                        turns: Turns::Nearest,
                        ..opts.closed_form
                    };
                    let r = c.solve(target, &cf, out);
                    self.through_layer(layer, target, opts, true, r, ws, out)
                }
            },
            (Method::SeededNumerical, Some(_)) => {
                self.seeds(target, opts, ws)?;
                let seeds = std::mem::take(&mut ws.seeds);
                let order: Vec<usize> = (0..seeds.len()).collect();
                let r = self.converge(target, &seeds, &order, opts, ws, out, usize::MAX);
                ws.seeds = seeds;
                self.finish(target, opts, r, ws, out)
            }
            _ => {
                let seed = opts
                    .closed_form
                    .reference
                    .map(|r| r.to_vec())
                    .unwrap_or_else(|| vec![0.0; self.n_joints()]);
                self.solve_from(target, &seed, opts, ws, out)
            }
        }
    }

    /// The one solution nearest (max-norm) to `reference` into `out`.
    ///
    /// Closed form: the nearest of all solutions. Seeded numerical: the numerical solution from the nominal
    /// branch nearest to `reference` (the next nearest if it does not converge). Numerical: from `reference`.
    ///
    /// # Errors
    /// As [`IkSolver::solve`]; shape and finiteness errors for `reference`.
    pub fn solve_near(
        &self,
        target: &Target,
        reference: &[f64],
        opts: &IkOptions,
        ws: &mut SolverWorkspace,
        out: &mut Solutions,
    ) -> IkResult<()> {
        let nj = self.n_joints();
        if reference.len() != nj {
            return Err(shape(
                "reference",
                format!("length {nj}"),
                reference.len().to_string(),
            )
            .into());
        }
        let mut o = *opts;
        if self.closed.is_some() {
            let mut r = [0.0; 6];
            r.copy_from_slice(&reference[..6]);
            o.closed_form.reference = Some(r);
        }
        match self.method {
            Method::ClosedForm => {
                // With joint errors, invert the layer for the nearest branch only when its reading is inside the
                // limits (it is then the nearest solution inside them); otherwise for every branch.
                if let (Some(layer), Some(c)) = (&self.layer, &self.closed) {
                    let cf = ClosedFormOptions {
                        limits: false,
                        turns: Turns::Nearest,
                        ..o.closed_form
                    };
                    if c.solve(target, &cf, out).is_ok() {
                        keep_nearest(out, reference);
                        let one = IkOptions {
                            closed_form: ClosedFormOptions {
                                turns: Turns::Nearest,
                                ..o.closed_form
                            },
                            ..o
                        };
                        if let Ok(1) = self.through_layer(layer, target, &one, true, Ok(1), ws, out)
                        {
                            return Ok(());
                        }
                    }
                }
                self.solve(target, &o, ws, out)?;
                keep_nearest(out, reference);
                Ok(())
            }
            Method::SeededNumerical => {
                self.seeds(target, &o, ws)?;
                let seeds = std::mem::take(&mut ws.seeds);
                let mut order = [0usize; 8];
                let n = seeds.len().min(8);
                for (i, o) in order.iter_mut().enumerate() {
                    *o = i;
                }
                // each distance once (in the comparator it was a tenth of a calibrated solve)
                let mut dist = [0.0f64; 8];
                for (i, d) in dist.iter_mut().enumerate().take(n) {
                    *d = distance(seeds.q(i), reference);
                }
                order[..n].sort_by(|&a, &b| dist[a].total_cmp(&dist[b]));
                let r = self.converge(target, &seeds, &order[..n], &o, ws, out, 1);
                ws.seeds = seeds;
                self.finish(target, &o, r, ws, out).map(|_| ())
            }
            Method::Numerical => self.solve_from(target, reference, &o, ws, out).map(|_| ()),
        }
    }

    /// Every distinct solution the numerical solver reaches from the given seeds (`k × n_joints`, row-major).
    ///
    /// # Errors
    /// As [`IkSolver::solve`]; shape errors for `seeds`.
    pub fn solve_from(
        &self,
        target: &Target,
        seeds: &[f64],
        opts: &IkOptions,
        ws: &mut SolverWorkspace,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        let nj = self.n_joints();
        if seeds.is_empty() || !seeds.len().is_multiple_of(nj) {
            return Err(shape(
                "seeds",
                format!("a non-empty k × {nj} array"),
                format!("{} values", seeds.len()),
            )
            .into());
        }
        let mut s = std::mem::take(&mut ws.seeds);
        s.reset(nj);
        // With joint errors the seeds (readings) start the geometric solve at their effective values.
        let seeds = match &self.layer {
            None => seeds,
            Some(layer) => {
                crate::eval::check_joint_values("seed", seeds, |k| {
                    format!("seed {}, joint {}", k / nj + 1, k % nj + 1)
                })?;
                let mut eff = std::mem::take(&mut ws.eff_seeds);
                eff.resize(seeds.len(), 0.0);
                let r = match &layer.fast {
                    Some(fast) => {
                        for (q, e) in seeds.chunks_exact(nj).zip(eff.chunks_exact_mut(nj)) {
                            fast.effective(q, e);
                        }
                        Ok(())
                    }
                    None => {
                        let dirs =
                            direction_rows(&ws.directions, &mut ws.dir_rows, seeds.len() / nj);
                        effective(&layer.robot, &layer.values, seeds, dirs, &mut eff)
                    }
                };
                ws.eff_seeds = eff;
                r?;
                &ws.eff_seeds[..]
            }
        };
        for q in seeds.chunks_exact(nj) {
            s.push(
                q,
                SolutionInfo {
                    configuration: None,
                    singular: false,
                    iterations: 0,
                    residual: None,
                    joint_errors: None,
                },
            );
        }
        let order: Vec<usize> = (0..s.len()).collect();
        let r = self.converge(target, &s, &order, opts, ws, out, usize::MAX);
        ws.seeds = s;
        self.finish(target, opts, r, ws, out)
    }

    /// The geometric result `r` (solutions in `out`) through the joint-error layer, if it is active.
    fn finish(
        &self,
        target: &Target,
        opts: &IkOptions,
        r: IkResult<usize>,
        ws: &mut SolverWorkspace,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        match &self.layer {
            None => r,
            Some(layer) => self.through_layer(layer, target, opts, false, r, ws, out),
        }
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn keep_nearest(out: &mut Solutions, reference: &[f64]) {
    if let Some(i) = super::nearest_solution(out, reference) {
        if i != 0 {
            let nj = out.n_joints();
            let q: Vec<f64> = out.q(i).to_vec();
            let info = *out.info(i);
            out.reset(nj);
            out.push(&q, info);
        }
        out.truncate(1);
    }
}
