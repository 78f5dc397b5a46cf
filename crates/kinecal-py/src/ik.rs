//! `kinecal._core.ik`: batch inverse kinematics (n poses → n × k solutions), parallel over rayon's global pool with
//! the interpreter detached; compensation ([`compensate`]) and probe configurations ([`probe`]) beside it.
//!
//! Every pose is solved on its own, with per-thread scratch space that carries nothing from one pose to the next,
//! so a batch cut into chunks gives the same bits as one serial run (tests/test_ik.py checks it with 1, 2 and 3
//! threads).

pub(crate) mod compensate;
pub(crate) mod probe;

use crate::errors::{attached, detached, raise, CoreError, Kind};
use crate::robot::PyRobot;
use kinecal_kinematics::ik::{
    solve_batch_into, targets_from_rows, ClosedForm, ClosedFormOptions, IkError, IkOptions,
    IkSolver, Method, Mode, NumericalOptions, PoseStatus, Solutions, SolverWorkspace, Target,
    Turns,
};
use kinecal_kinematics::Robot;
use numpy::{
    PyArray, PyArray1, PyArrayMethods, PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use rayon::prelude::*;

impl CoreError for IkError {
    fn kind(&self) -> Kind {
        match self {
            IkError::Kinematics(e) => e.kind(),
            IkError::NotApplicable { .. } => Kind::Model,
            IkError::Unreachable { .. }
            | IkError::OutsideLimits { .. }
            | IkError::Singular { .. }
            | IkError::NotConverged { .. }
            | IkError::JointErrorsNotInverted { .. } => Kind::Convergence,
            _ => Kind::Data,
        }
    }
    fn row(&self) -> Option<usize> {
        match self {
            IkError::InvalidTarget { index, .. } => index.checked_sub(1),
            _ => None,
        }
    }
}

/// The short code of a pose's or target's outcome: `"solved"`, `"truncated"`, `"unreachable"`,
/// `"outside_limits"`, `"singular"`, `"not_converged"` or `"error"`.
pub(crate) fn error_code(e: &IkError) -> &'static str {
    match e {
        IkError::Unreachable { .. } => "unreachable",
        IkError::OutsideLimits { .. } => "outside_limits",
        IkError::Singular { .. } => "singular",
        IkError::NotConverged { .. } | IkError::JointErrorsNotInverted { .. } => "not_converged",
        _ => "error",
    }
}

/// Poses per parallel chunk at least: ≥ 0.1 ms of closed-form work (≈ 0.5 µs a pose), well above rayon's fork/join
/// on a virtual machine whose workers have gone to sleep (10–90 µs).
const MIN_CHUNK: usize = 256;

/// Most solution slots per pose when every turn is asked for (8 branches × the turns inside the limits); a pose
/// with more is reported `"truncated"` with the number found.
const MAX_SLOTS: usize = 512;

/// Poses per parallel chunk for a batch of `n`, or `None` to run serially: the FK batches' rule (a multiple of the
/// thread count of about equal chunks, at most 4 per thread, each ≥ `min_chunk`), so that both threads get the same
/// work (7 chunks on 2 threads left one thread a third idle at the end).
pub(crate) fn chunk_len(n: usize, min_chunk: usize) -> Option<usize> {
    crate::batch::chunk_len(n, rayon::current_num_threads(), min_chunk)
}

/// A fallible `vec![value; len]` (MemoryError instead of an abort for a huge batch).
pub(crate) fn filled<T: Clone>(len: usize, value: T, what: &str) -> PyResult<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        pyo3::exceptions::PyMemoryError::new_err(format!(
            "cannot allocate the {what}: {len} values"
        ))
    })?;
    v.resize(len, value);
    Ok(v)
}

/// `a` with its numpy `writeable` flag cleared (results are frozen).
pub(crate) fn frozen<'py, T, D>(a: Bound<'py, PyArray<T, D>>) -> PyResult<Py<PyArray<T, D>>> {
    a.getattr("flags")?.setattr("writeable", false)?;
    Ok(a.unbind())
}

/// A row-major float64 array of any shape, borrowed as a slice with its shape, or `DataError` naming `what`.
pub(crate) fn slice_dyn<'a>(
    py: Python<'_>,
    a: &'a PyReadonlyArrayDyn<'_, f64>,
    what: &str,
) -> PyResult<(&'a [f64], Vec<usize>)> {
    let s = a.as_slice().map_err(|_| {
        raise(
            py,
            Kind::Data,
            format!("`{what}` must be a C-contiguous float64 array"),
        )
    })?;
    if let Some(k) = s.iter().position(|v| !v.is_finite()) {
        return Err(raise(
            py,
            Kind::Data,
            format!("`{what}` must be finite, got {} at flat index {k}", s[k]),
        ));
    }
    Ok((s, a.shape().to_vec()))
}

/// `poses` (n, 16): row-major 4 × 4 matrices, checked as rigid transforms (the error names the 0-based row).
pub(crate) fn targets(py: Python<'_>, poses: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Target>> {
    if poses.shape()[1] != 16 {
        return Err(raise(
            py,
            Kind::Data,
            format!(
                "`poses` must have shape (n, 16) (row-major 4 × 4 matrices), got {:?}",
                poses.shape()
            ),
        ));
    }
    let s = poses.as_slice().map_err(|_| {
        raise(
            py,
            Kind::Data,
            "`poses` must be a C-contiguous float64 array".into(),
        )
    })?;
    targets_from_rows(s).map_err(|e| e.to_py(py))
}

/// The solver for `robot`, seeded by `seed_robot` when given.
pub(crate) fn make_solver(robot: &Robot, seed_robot: Option<&Robot>) -> Result<IkSolver, IkError> {
    match seed_robot {
        Some(s) => IkSolver::with_seed_model(robot, s),
        None => IkSolver::new(robot),
    }
}

/// The inverse-kinematics options of a call.
pub(crate) fn options(
    limits: bool,
    turns: Turns,
    position_only: bool,
    tolerance: (f64, f64),
    max_iterations: usize,
    (reject_singular, singular_tolerance): (bool, f64),
) -> IkOptions {
    IkOptions {
        closed_form: ClosedFormOptions {
            turns,
            reference: None,
            limits,
            singular_tolerance,
            reject_singular,
        },
        numerical: NumericalOptions {
            mode: if position_only {
                Mode::Position
            } else {
                Mode::Pose
            },
            position_tolerance: tolerance.0,
            orientation_tolerance: tolerance.1,
            max_iterations,
            limits,
            ..NumericalOptions::default()
        },
    }
}

/// Per-pose joint vectors: one `(J,)` for every pose, or `(n, J)` — or, with `per_pose_rows`, `(k, J)` for every
/// pose or `(n, k, J)` (seeds).
struct PerPose<'a> {
    data: &'a [f64],
    /// Values per pose.
    width: usize,
    /// Whether every pose has its own.
    each: bool,
}

impl PerPose<'_> {
    fn get(&self, i: usize) -> &[f64] {
        if self.each {
            &self.data[i * self.width..(i + 1) * self.width]
        } else {
            self.data
        }
    }
}

/// Check `reference` ((J,) or (n, J)) or `seeds` ((k, J) or (n, k, J)).
fn per_pose<'a>(
    py: Python<'_>,
    a: &'a PyReadonlyArrayDyn<'_, f64>,
    what: &str,
    n: usize,
    nj: usize,
    seeds: bool,
) -> PyResult<PerPose<'a>> {
    let (s, shape) = slice_dyn(py, a, what)?;
    // Values far beyond any joint's range (their sines and cosines carry no digits) are refused by name.
    attached(
        py,
        kinecal_kinematics::eval::check_joint_values(what, s, |i| {
            format!("value {}, joint {}", i / nj.max(1) + 1, i % nj.max(1) + 1)
        }),
    )?;
    let ok = |each: bool, width: usize| PerPose {
        data: s,
        width,
        each,
    };
    match (seeds, shape.as_slice()) {
        (false, [j]) if *j == nj => Ok(ok(false, nj)),
        (false, [m, j]) if *m == n && *j == nj => Ok(ok(true, nj)),
        (true, [k, j]) if *k >= 1 && *j == nj => Ok(ok(false, k * nj)),
        (true, [m, k, j]) if *m == n && *k >= 1 && *j == nj => Ok(ok(true, k * nj)),
        _ => {
            Err(raise(
                py,
                Kind::Data,
                if seeds {
                    format!("`seeds` must have shape (k, {nj}) or ({n}, k, {nj}) with k ≥ 1, got {shape:?}")
                } else {
                    format!("`reference` must have shape ({nj},) or ({n}, {nj}), got {shape:?}")
                },
            ))
        }
    }
}

/// How the poses of a call are solved.
#[derive(Clone, Copy, PartialEq)]
enum Plan {
    /// Every solution ([`IkSolver::solve`]).
    All,
    /// The one nearest to the reference ([`IkSolver::solve_near`]).
    Near,
    /// The numerical solver from the seeds (or the reference, or zeros) ([`IkSolver::solve_from`]).
    From,
}

/// The upper bound of solutions per pose for `Turns::All`: 8 branches × the turns of each joint inside its limits.
fn all_turns_bound(s: &IkSolver) -> usize {
    let num = s.numerical();
    let mut b: usize = 8;
    for (p, l) in num.periods().iter().zip(num.limits()) {
        if let (Some(p), Some((lo, hi))) = (p, l) {
            let turns = ((hi - lo) / p + 1e-9).floor().max(0.0) as usize + 1;
            b = b.saturating_mul(turns);
        }
    }
    b.min(MAX_SLOTS)
}

/// The solutions of a batch: `joints (n, k, J)` (NaN in empty slots), `count (n,)`, `flags (n, k)`, per-pose
/// status, and how the poses were solved. Immutable: its arrays are read-only.
#[pyclass(name = "IkBatch", module = "kinecal._core", frozen)]
pub struct PyIkBatch {
    joints: Py<numpy::PyArray3<f64>>,
    count: Py<PyArray1<i64>>,
    flags: Py<numpy::PyArray2<u8>>,
    status: Vec<PoseStatus>,
    method: &'static str,
    joint_errors: bool,
}

#[pymethods]
impl PyIkBatch {
    /// Solutions (n, k, J), rad (m for prismatic joints); slots past `count[i]` are NaN.
    #[getter]
    fn joints(&self, py: Python<'_>) -> Py<numpy::PyArray3<f64>> {
        self.joints.clone_ref(py)
    }
    /// Solutions written per pose (n,).
    #[getter]
    fn count(&self, py: Python<'_>) -> Py<PyArray1<i64>> {
        self.count.clone_ref(py)
    }
    /// Flag byte per slot (n, k): bits 0–2 the configuration (1 shoulder back, 2 elbow down, 4 wrist flip), 8
    /// singular, 16 no configuration known, 32 solved through the joint-error layer, 128 empty slot.
    #[getter]
    fn flags(&self, py: Python<'_>) -> Py<numpy::PyArray2<u8>> {
        self.flags.clone_ref(py)
    }
    /// Outcome code per pose: "solved", "truncated", "unreachable", "outside_limits", "singular",
    /// "not_converged" or "error".
    #[getter]
    fn status(&self) -> Vec<&'static str> {
        self.status
            .iter()
            .map(|s| match s {
                PoseStatus::Solved => "solved",
                PoseStatus::Truncated { .. } => "truncated",
                PoseStatus::Failed(e) => error_code(e),
            })
            .collect()
    }
    /// Message per pose: "" when solved, the number found when truncated, the error otherwise.
    #[getter]
    fn messages(&self, py: Python<'_>) -> Vec<String> {
        let kept = self.flags.bind(py).shape()[1];
        self.status
            .iter()
            .map(|s| match s {
                PoseStatus::Solved => String::new(),
                PoseStatus::Truncated { found } => format!(
                    "{found} solutions found, the first {kept} kept (raise `max_solutions`)"
                ),
                PoseStatus::Failed(e) => e.to_string(),
            })
            .collect()
    }
    /// How the poses were solved: "closed_form", "seeded_numerical" or "numerical".
    #[getter]
    fn method(&self) -> &'static str {
        self.method
    }
    /// Whether the robot's joint-error layer (compliance under gravity, ...) is active: the geometry was solved for
    /// the effective joint values and the layer inverted for the readings, each solution checked by the full
    /// forward kinematics and the limits of the readings.
    #[getter]
    fn joint_errors(&self) -> bool {
        self.joint_errors
    }
    fn __repr__(&self) -> String {
        let ok = self
            .status
            .iter()
            .filter(|s| !matches!(s, PoseStatus::Failed(_)))
            .count();
        format!(
            "IkBatch(n={}, solved={ok}, method={:?}, joint_errors={})",
            self.status.len(),
            self.method,
            if self.joint_errors { "True" } else { "False" }
        )
    }
}

/// What the detached part of [`ik`] hands back.
struct Raw {
    q: Vec<f64>,
    counts: Vec<usize>,
    flags: Vec<u8>,
    status: Vec<PoseStatus>,
    k: usize,
    method: &'static str,
}

/// Solve every target with `solve(ws, i, target, out)` into `slots` slots per pose, in parallel chunks when the
/// batch is large; then trim the slots to the most solutions any pose has (at least 1).
#[allow(clippy::too_many_arguments)]
fn solve_all<F>(
    solver: &IkSolver,
    targets: &[Target],
    slots: usize,
    q: &mut Vec<f64>,
    counts: &mut [usize],
    flags: &mut Vec<u8>,
    status: &mut [PoseStatus],
    solve: F,
) -> Result<usize, IkError>
where
    F: Fn(&mut SolverWorkspace, usize, &Target, &mut Solutions) -> Result<usize, IkError> + Sync,
{
    let n = targets.len();
    let nj = solver.n_joints();
    let chunk = chunk_len(n, MIN_CHUNK);
    let run = |start: usize,
               t: &[Target],
               q: &mut [f64],
               c: &mut [usize],
               f: &mut [u8],
               s: &mut [PoseStatus]| {
        let mut ws = solver.workspace();
        solve_batch_into(t, nj, slots, q, c, f, s, |i, t, out| {
            solve(&mut ws, start + i, t, out)
        })
    };
    match chunk {
        None => run(0, targets, q, counts, flags, status)?,
        Some(c) => q
            .par_chunks_mut(c * slots * nj)
            .zip(counts.par_chunks_mut(c))
            .zip(flags.par_chunks_mut(c * slots))
            .zip(status.par_chunks_mut(c))
            .enumerate()
            .try_for_each(|(ci, (((q, cn), f), s))| {
                let start = ci * c;
                run(start, &targets[start..start + cn.len()], q, cn, f, s)
            })?,
    }
    let k = counts.iter().copied().max().unwrap_or(0).max(1);
    if k < slots {
        for i in 0..n {
            q.copy_within(i * slots * nj..(i * slots + k) * nj, i * k * nj);
            flags.copy_within(i * slots..i * slots + k, i * k);
        }
        q.truncate(n * k * nj);
        flags.truncate(n * k);
    }
    Ok(k)
}

/// Batch inverse kinematics: `poses` (n, 16) row-major 4 × 4 TCP poses (world frame, m) → an `IkBatch`.
///
/// `mode` "all" (every solution) or "near" (the one nearest to `reference`); `method` "auto", "closed_form"
/// (refused with the reason if the robot has none) or "numerical" (Levenberg–Marquardt from `seeds`, else from
/// `reference`, else from zeros). A robot with active joint errors (compliance) is solved through its joint-error
/// layer by every method (see `IkSolver`). Batches of ≥ 512 poses run in parallel on rayon's global pool
/// (`RAYON_NUM_THREADS`), bit-identical to a serial run.
#[pyfunction]
#[pyo3(signature = (robot, poses, mode = "all", method = "auto", seed_robot = None, reference = None, seeds = None, position_only = false, limits = true, turns = "nearest", tolerance = (1e-10, 1e-10), max_iterations = 100, max_solutions = None, reject_singular = false, singular_tolerance = 1e-6))]
#[allow(clippy::too_many_arguments)]
pub fn ik(
    py: Python<'_>,
    robot: &PyRobot,
    poses: PyReadonlyArray2<'_, f64>,
    mode: &str,
    method: &str,
    seed_robot: Option<PyRef<'_, PyRobot>>,
    reference: Option<PyReadonlyArrayDyn<'_, f64>>,
    seeds: Option<PyReadonlyArrayDyn<'_, f64>>,
    position_only: bool,
    limits: bool,
    turns: &str,
    tolerance: (f64, f64),
    max_iterations: usize,
    max_solutions: Option<usize>,
    reject_singular: bool,
    singular_tolerance: f64,
) -> PyResult<PyIkBatch> {
    let near = crate::parse::choice(py, "mode", mode, &[("all", false), ("near", true)])?;
    let forced = crate::parse::choice(
        py,
        "method",
        method,
        &[
            ("auto", None),
            ("closed_form", Some(Method::ClosedForm)),
            ("numerical", Some(Method::Numerical)),
        ],
    )?;
    let turns = crate::parse::choice(
        py,
        "turns",
        turns,
        &[("nearest", Turns::Nearest), ("all", Turns::All)],
    )?;
    if max_solutions == Some(0) {
        return Err(raise(
            py,
            Kind::Data,
            "`max_solutions` must be at least 1".into(),
        ));
    }
    let robot = &robot.inner;
    let nj = robot.n_joints();
    let targets = targets(py, &poses)?;
    let n = targets.len();
    let reference = reference
        .as_ref()
        .map(|r| per_pose(py, r, "reference", n, nj, false))
        .transpose()?;
    let seeds = seeds
        .as_ref()
        .map(|s| per_pose(py, s, "seeds", n, nj, true))
        .transpose()?;
    let seed_robot = seed_robot.as_ref().map(|s| s.inner.clone());
    let opts = options(
        limits,
        turns,
        position_only,
        tolerance,
        max_iterations,
        (reject_singular, singular_tolerance),
    );
    let solver = detached(py, || {
        opts.check()?;
        make_solver(robot, seed_robot.as_deref())
    })?;
    if forced == Some(Method::ClosedForm) {
        if position_only || seeds.is_some() {
            return Err(raise(
                py,
                Kind::Data,
                "`method=\"closed_form\"` solves full poses without seeds: drop `position_only` and `seeds`"
                    .into(),
            ));
        }
        if solver.method() != Method::ClosedForm {
            let why = ClosedForm::new(robot)
                .err()
                .map_or_else(|| "no closed form".to_string(), |e| e.to_string());
            return Err(raise(py, Kind::Model, why));
        }
    }
    let plan = if seeds.is_some() || position_only || forced == Some(Method::Numerical) {
        Plan::From
    } else if near {
        Plan::Near
    } else if solver.method() == Method::Numerical {
        Plan::From
    } else {
        Plan::All
    };
    let slots = max_solutions.unwrap_or(match plan {
        Plan::Near => 1,
        Plan::From => seeds.as_ref().map_or(1, |s| s.width / nj).max(2),
        Plan::All if solver.method() == Method::ClosedForm && turns == Turns::All => {
            all_turns_bound(&solver)
        }
        Plan::All => 8,
    });
    let method_name = match (plan, solver.method()) {
        (Plan::From, _) | (_, Method::Numerical) => "numerical",
        (_, Method::ClosedForm) => "closed_form",
        _ => "seeded_numerical",
    };
    let width = n
        .checked_mul(slots)
        .and_then(|v| v.checked_mul(nj))
        .ok_or_else(|| {
            pyo3::exceptions::PyMemoryError::new_err("the output does not fit in memory")
        })?;
    let mut q = filled(width, f64::NAN, "solutions")?;
    let mut flags = filled(n * slots, 0u8, "flags")?;
    let mut counts = filled(n, 0usize, "counts")?;
    let mut status = filled(n, PoseStatus::Solved, "status")?;
    let zeros = vec![0.0; nj];
    let raw = detached(py, || {
        let k = solve_all(
            &solver,
            &targets,
            slots,
            &mut q,
            &mut counts,
            &mut flags,
            &mut status,
            |ws, i, t, out| {
                let r = reference.as_ref().map_or(&zeros[..], |r| r.get(i));
                let mut o = opts;
                if nj == 6 && reference.is_some() {
                    let mut r6 = [0.0; 6];
                    r6.copy_from_slice(r);
                    o.closed_form.reference = Some(r6);
                }
                match plan {
                    Plan::All => solver.solve(t, &o, ws, out),
                    Plan::Near => solver.solve_near(t, r, &o, ws, out).map(|()| out.len()),
                    Plan::From => {
                        let s = seeds.as_ref().map_or(r, |s| s.get(i));
                        solver.solve_from(t, s, &o, ws, out)
                    }
                }
            },
        )?;
        Ok::<_, IkError>(Raw {
            q: std::mem::take(&mut q),
            counts: std::mem::take(&mut counts),
            flags: std::mem::take(&mut flags),
            status: std::mem::take(&mut status),
            k,
            method: method_name,
        })
    })?;
    let k = raw.k;
    let count: Vec<i64> = raw.counts.iter().map(|&c| c as i64).collect();
    Ok(PyIkBatch {
        joints: frozen(PyArray1::from_vec(py, raw.q).reshape([n, k, nj])?)?,
        count: frozen(PyArray1::from_vec(py, count))?,
        flags: frozen(PyArray1::from_vec(py, raw.flags).reshape([n, k])?)?,
        status: raw.status,
        method: raw.method,
        joint_errors: solver.joint_errors(),
    })
}
