//! `kinecal._core.compensate`: fake targets and corrected joints for a controller that knows only the nominal
//! model (targets split over rayon's global pool, interpreter detached).

use super::{chunk_len, error_code, filled, frozen, options, targets};
use crate::errors::{detached, raise, Kind};
use crate::robot::PyRobot;
use kinecal_kinematics::ik::{
    compensate as core_compensate, Compensation, CompensationOptions, Configuration, IkError,
    Selection, Turns,
};
use kinecal_kinematics::Robot;
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use rayon::prelude::*;

/// Targets per parallel chunk at least (each chunk builds both models' solvers, ≈ 0.1 ms; a target costs a few µs).
const MIN_CHUNK: usize = 128;

/// The compensation of n targets: corrected joints, fake targets, shifts and per-target status. Immutable.
#[pyclass(name = "Compensation", module = "kinecal._core", frozen)]
pub struct PyCompensation {
    joints: Py<PyArray2<f64>>,
    nominal_joints: Py<PyArray2<f64>>,
    fake_targets: Py<PyArray3<f64>>,
    position_shift: Py<PyArray1<f64>>,
    rotation_shift: Py<PyArray1<f64>>,
    status: Vec<Result<(), IkError>>,
}

#[pymethods]
impl PyCompensation {
    /// Joints of the calibrated model that reach the desired poses (n, J), rad: the joint-level correction.
    #[getter]
    fn joints(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.joints.clone_ref(py)
    }
    /// Joints the nominal model uses for the desired poses (n, J), rad.
    #[getter]
    fn nominal_joints(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.nominal_joints.clone_ref(py)
    }
    /// Fake targets FK_nominal(joints) (n, 4, 4), world frame, m.
    #[getter]
    fn fake_targets(&self, py: Python<'_>) -> Py<PyArray3<f64>> {
        self.fake_targets.clone_ref(py)
    }
    /// Distance from each desired position to its fake target (n,), m.
    #[getter]
    fn position_shift(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.position_shift.clone_ref(py)
    }
    /// Rotation angle from each desired orientation to its fake target (n,), rad.
    #[getter]
    fn rotation_shift(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.rotation_shift.clone_ref(py)
    }
    /// Outcome code per target: "ok", "unreachable", "outside_limits", "singular", "not_converged" or "error".
    #[getter]
    fn status(&self) -> Vec<&'static str> {
        self.status
            .iter()
            .map(|s| s.as_ref().map_or_else(error_code, |()| "ok"))
            .collect()
    }
    /// Message per target: "" when compensated, the error otherwise.
    #[getter]
    fn messages(&self) -> Vec<String> {
        self.status
            .iter()
            .map(|s| s.as_ref().err().map_or_else(String::new, |e| e.to_string()))
            .collect()
    }
    fn __repr__(&self) -> String {
        let ok = self.status.iter().filter(|s| s.is_ok()).count();
        format!("Compensation(n={}, ok={ok})", self.status.len())
    }
}

/// Copy chunk `c` (starting at target `start`) into the whole-batch result `all`.
fn place(all: &mut Compensation, start: usize, c: Compensation) {
    let nj = all.n_joints;
    let n = c.position_shift.len();
    all.joints[start * nj..(start + n) * nj].copy_from_slice(&c.joints);
    all.nominal_joints[start * nj..(start + n) * nj].copy_from_slice(&c.nominal_joints);
    all.fake_targets[start * 16..(start + n) * 16].copy_from_slice(&c.fake_targets);
    all.position_shift[start..start + n].copy_from_slice(&c.position_shift);
    all.rotation_shift[start..start + n].copy_from_slice(&c.rotation_shift);
    for (k, s) in c.status.into_iter().enumerate() {
        all.status[start + k] = s;
    }
}

/// Core compensation of every target, in parallel chunks unless the selection runs in sequence. An error in a chunk
/// re-runs the whole batch serially, so that it names the row a serial call names.
fn run(
    nominal: &Robot,
    calibrated: &Robot,
    poses: &[f64],
    approach: Option<&[f64]>,
    opts: &CompensationOptions,
    mut all: Compensation,
) -> Result<Compensation, IkError> {
    let nj = all.n_joints;
    let n = poses.len() / 16;
    // validate the options once (joint counts, selection lengths) before any chunk runs
    let empty = match &opts.selection {
        Selection::NearestEach(_) => CompensationOptions {
            selection: Selection::NearestEach(Vec::new()),
            ..opts.clone()
        },
        _ => opts.clone(),
    };
    core_compensate(nominal, calibrated, &[], None, &empty)?;
    let chunk = match opts.selection {
        Selection::Sequence(_) => None,
        _ => chunk_len(n, MIN_CHUNK),
    };
    let Some(c) = chunk else {
        return core_compensate(nominal, calibrated, poses, approach, opts);
    };
    let starts: Vec<usize> = (0..n).step_by(c).collect();
    let parts: Result<Vec<Compensation>, IkError> = starts
        .par_iter()
        .map(|&s| {
            let e = (s + c).min(n);
            let sel = match &opts.selection {
                Selection::NearestEach(r) => Selection::NearestEach(r[s * nj..e * nj].to_vec()),
                other => other.clone(),
            };
            let o = CompensationOptions {
                selection: sel,
                ..opts.clone()
            };
            core_compensate(
                nominal,
                calibrated,
                &poses[s * 16..e * 16],
                approach.map(|a| &a[s * nj..e * nj]),
                &o,
            )
        })
        .collect();
    match parts {
        Ok(parts) => {
            for (&s, p) in starts.iter().zip(parts) {
                place(&mut all, s, p);
            }
            Ok(all)
        }
        Err(_) => core_compensate(nominal, calibrated, poses, approach, opts),
    }
}

/// Compensate `poses` (n, 16) row-major desired TCP poses (world frame, m) for a controller that knows `nominal`
/// while the robot behaves like `calibrated`.
///
/// `selection` "nearest" (the nominal solution nearest to `reference`, (J,) for all targets or (n, J) one per
/// target; default zeros), "sequence" (targets in motion order, each nearest to the previous one's joints, the
/// first to `reference`) or "configuration" (the nominal solution with `configuration` flags 0–7). `approach`
/// (n, J) of −1, 0, +1 is handed to the joint-error layers for direction-dependent joint terms. Both models are
/// evaluated with their joint errors (compliance under gravity with the payload). Batches of ≥ 256 targets
/// (not in sequence) run in parallel on rayon's global pool, bit-identical to a serial run.
#[pyfunction]
#[pyo3(signature = (nominal, calibrated, poses, approach = None, selection = "nearest", reference = None, configuration = None, limits = true, tolerance = (1e-10, 1e-10), max_iterations = 100))]
#[allow(clippy::too_many_arguments)]
pub fn compensate(
    py: Python<'_>,
    nominal: &PyRobot,
    calibrated: &PyRobot,
    poses: PyReadonlyArray2<'_, f64>,
    approach: Option<PyReadonlyArray2<'_, f64>>,
    selection: &str,
    reference: Option<PyReadonlyArray2<'_, f64>>,
    configuration: Option<u8>,
    limits: bool,
    tolerance: (f64, f64),
    max_iterations: usize,
) -> PyResult<PyCompensation> {
    let kind = crate::parse::choice(
        py,
        "selection",
        selection,
        &[("nearest", 0), ("sequence", 1), ("configuration", 2)],
    )?;
    let (nom, cal) = (&nominal.inner, &calibrated.inner);
    let nj = nom.n_joints();
    let n = targets(py, &poses)?.len();
    let contiguous = |what: &str| {
        raise(
            py,
            Kind::Data,
            format!("`{what}` must be a C-contiguous float64 array"),
        )
    };
    let poses = poses.as_slice().map_err(|_| contiguous("poses"))?;
    let approach = match &approach {
        Some(a) => Some(a.as_slice().map_err(|_| contiguous("approach"))?),
        None => None,
    };
    // (1, J): one reference for every target; (n, J): one each
    let reference = match &reference {
        Some(r) => {
            let s = r.as_slice().map_err(|_| contiguous("reference"))?;
            Some((s.to_vec(), r.shape()[0] == 1))
        }
        None => None,
    };
    let selection = match (kind, reference, configuration) {
        (2, None, Some(c)) if c < 8 => Selection::Configuration(Configuration::from_index(c)),
        (2, _, _) => {
            return Err(raise(
                py,
                Kind::Data,
                "`selection=\"configuration\"` needs `configuration` (0–7: 1 shoulder back + 2 elbow down + 4 wrist flip) and no `reference`".into(),
            ))
        }
        (_, _, Some(_)) => {
            return Err(raise(
                py,
                Kind::Data,
                "`configuration` is only used with `selection=\"configuration\"`".into(),
            ))
        }
        (0, None, None) => Selection::Nearest(vec![0.0; nj]),
        (0, Some((r, true)), None) => Selection::Nearest(r),
        (0, Some((r, false)), None) => Selection::NearestEach(r),
        (_, None, None) => Selection::Sequence(vec![0.0; nj]),
        (_, Some((r, _)), None) => {
            if r.len() != nj {
                return Err(raise(
                    py,
                    Kind::Data,
                    format!("with `selection=\"sequence\"`, `reference` is the start: shape ({nj},), got {} values", r.len()),
                ));
            }
            Selection::Sequence(r)
        }
    };
    let opts = CompensationOptions {
        selection,
        ik: options(
            limits,
            Turns::Nearest,
            false,
            tolerance,
            max_iterations,
            (false, 1e-6),
        ),
    };
    let all = Compensation {
        n_joints: nj,
        joints: filled(n * nj, f64::NAN, "joints")?,
        nominal_joints: filled(n * nj, f64::NAN, "nominal joints")?,
        fake_targets: filled(n * 16, f64::NAN, "fake targets")?,
        position_shift: filled(n, f64::NAN, "shifts")?,
        rotation_shift: filled(n, f64::NAN, "shifts")?,
        status: filled(n, Ok(()), "status")?,
    };
    let c = detached(py, || {
        opts.ik.check()?;
        run(nom, cal, poses, approach, &opts, all)
    })?;
    Ok(PyCompensation {
        joints: frozen(PyArray1::from_vec(py, c.joints).reshape([n, nj])?)?,
        nominal_joints: frozen(PyArray1::from_vec(py, c.nominal_joints).reshape([n, nj])?)?,
        fake_targets: frozen(PyArray1::from_vec(py, c.fake_targets).reshape([n, 4, 4])?)?,
        position_shift: frozen(PyArray1::from_vec(py, c.position_shift))?,
        rotation_shift: frozen(PyArray1::from_vec(py, c.rotation_shift))?,
        status: c.status,
    })
}
