//! One entry point for any model: the closed form when the model has one, otherwise the numerical solver, seeded by
//! the closed form of the model's nominal values (a calibrated robot) or by given configurations.

use super::chain::{JointMap, LIMIT_SLACK};
use super::closed_form::{push_combinations, ClosedForm, ClosedFormOptions, Turns};
use super::error::{IkError, IkResult};
use super::joint_errors::{check_directions, effective, invert_into, Inversion};
use super::numerical::{Mode, Numerical, NumericalOptions, NumericalWorkspace};
use super::structure::StructureTolerance;
use super::{program_fk, rotation_vector, Residual, SolutionInfo, Solutions, Target};
use crate::error::shape;
use crate::robot::Robot;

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

/// Scratch space of [`IkSolver`] calls; reuse one per thread.
#[derive(Clone, Debug)]
pub struct SolverWorkspace {
    num: NumericalWorkspace,
    seeds: Solutions,
    q: Vec<f64>,
    start: Vec<f64>,
    /// The joint-error layer: the geometric solutions (effective joint values), their readings, the effective
    /// values at those readings, the inversion reports, the approach directions and their per-row copies, the
    /// effective values of given seeds, the turns of each joint.
    geo: Solutions,
    lq: Vec<f64>,
    le: Vec<f64>,
    rep: Vec<Inversion>,
    directions: Option<Vec<f64>>,
    dir_rows: Vec<f64>,
    eff_seeds: Vec<f64>,
    turns: [Vec<f64>; 6],
}

impl SolverWorkspace {
    /// The direction each joint approached the configuration from (length J, each −1, 0 or +1) for the solves that
    /// follow, for direction-dependent joint-error terms (backlash); `None` (the default) when unknown. Robots
    /// without such terms ignore it.
    ///
    /// # Errors
    /// A shape error for a length other than J; [`IkError::InvalidOption`] naming `directions` for another value.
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
fn direction_rows<'a>(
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

/// The joint-error layer of a robot whose layer is active: what the inversion evaluates, and the reading maps with
/// the robot's own limits (the geometric solvers get them widened by [`LAYER_MARGIN`]).
#[derive(Clone, Debug)]
struct Layer {
    robot: Robot,
    values: Vec<f64>,
    maps: Vec<JointMap>,
}

/// How far (rad, or m) the limits of the effective joint values are widened for the geometric solvers of a robot
/// with joint errors, so that every solution whose *reading* is inside the limits is found (deflections are
/// milliradians); the limits are then applied exactly to the readings.
const LAYER_MARGIN: f64 = 0.1;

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
                order[..n].sort_by(|&a, &b| {
                    distance(seeds.q(a), reference).total_cmp(&distance(seeds.q(b), reference))
                });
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
                let dirs = direction_rows(&ws.directions, &mut ws.dir_rows, seeds.len() / nj);
                let r = effective(&layer.robot, &layer.values, seeds, dirs, &mut eff);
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

    /// The solutions of the geometry (effective joint values, in `out`) → their readings, by inverting the layer
    /// for all of them at once; each kept if the inversion converged, the full forward kinematics at the readings
    /// meets the numerical tolerances, and the readings are inside the limits. `closed`: the geometric solutions
    /// are closed-form branches without limits, and turns are chosen here as the closed-form options ask
    /// (nearest to the reference, or all inside the limits); otherwise each reading keeps its turn unless it lies
    /// outside the limits and a whole turn brings it inside.
    #[allow(clippy::too_many_arguments)]
    fn through_layer(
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
        let m = ws.geo.len();
        if m == 0 {
            return Ok(0);
        }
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
        let dirs = direction_rows(&ws.directions, &mut ws.dir_rows, m);
        let inv = invert_into(
            &layer.robot,
            &layer.values,
            ws.geo.joints(),
            dirs,
            &mut ws.lq,
            &mut le,
            &mut ws.rep,
        );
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
                    solutions: m,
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

    /// Closed-form branches of the nominal model (no joint limits: a branch just outside them may converge
    /// inside) into `ws.seeds`; the reference configuration if the nominal model cannot reach the target.
    fn seeds(&self, target: &Target, opts: &IkOptions, ws: &mut SolverWorkspace) -> IkResult<()> {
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
    fn converge(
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
                ws.q[j] >= lo - super::chain::LIMIT_SLACK
                    && ws.q[j] <= hi + super::chain::LIMIT_SLACK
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
    fn contains(&self, out: &Solutions, q: &[f64]) -> bool {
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

/// `(1-based joint, the turn of q nearest to the limits, min, max)` of a reading outside the limits of `map`.
fn violation_of(map: &JointMap, q: f64, j: usize) -> (usize, f64, f64, f64) {
    let (v, _) = map.violation(q);
    let (lo, hi) = map.limits.unwrap_or((v, v));
    (j + 1, v, lo, hi)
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
