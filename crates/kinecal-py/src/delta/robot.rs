//! `kinecal._core.DeltaRobot`: the Delta robot model (Vischer & Clavel 1998 models 24 and 54) and its batch direct
//! and inverse problems.

use super::kinematics::{self, alloc};
use super::options::{self, DirectArgs};
use crate::errors::{attached, detached, raise, Kind};
use crate::results::PyParameterTable;
use kinecal_delta::robot_file::{self, FileUnits};
use kinecal_delta::{builtin, DeltaRobot, Kinematics};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use numpy::{PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;
use std::path::PathBuf;

/// `(output, ok)` of a batch call: the values, and per row whether it was solved (status mode).
type Batch<'py> = (Bound<'py, PyUntypedArray>, Bound<'py, PyArray1<bool>>);
/// `(motors, ok, poses or None)` of an inverse batch.
type InverseBatch<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<bool>>,
    Option<Bound<'py, PyUntypedArray>>,
);

/// A Delta robot model: kind (24 or 54), nominal and current parameters `chain1.Dx` … (SI), identify flags.
/// Immutable.
#[pyclass(name = "DeltaRobot", module = "kinecal._core", frozen)]
pub struct PyDeltaRobot {
    pub(crate) inner: DeltaRobot,
}

impl From<DeltaRobot> for PyDeltaRobot {
    fn from(inner: DeltaRobot) -> PyDeltaRobot {
        PyDeltaRobot { inner }
    }
}

/// A C-contiguous `(n, cols)` float64 array as a slice, or `DataError` naming `what` and its expected shape.
pub(crate) fn rows2<'a>(
    py: Python<'_>,
    a: &'a PyReadonlyArray2<'_, f64>,
    what: &str,
    cols: usize,
    meaning: &str,
) -> PyResult<(&'a [f64], usize)> {
    let s = a.shape();
    if s[1] != cols {
        return Err(raise(
            py,
            Kind::Data,
            format!(
                "`{what}` must have shape (n, {cols}){meaning}, got ({}, {})",
                s[0], s[1]
            ),
        ));
    }
    let v = a.as_slice().map_err(|_| {
        raise(
            py,
            Kind::Data,
            format!("`{what}` must be a C-contiguous float64 array"),
        )
    })?;
    Ok((v, s[0]))
}

fn memory(what: &str, n: usize) -> PyErr {
    PyMemoryError::new_err(format!("cannot allocate {what} for {n} rows"))
}

fn bools(py: Python<'_>, ok: Vec<bool>) -> Bound<'_, PyArray1<bool>> {
    PyArray1::from_vec(py, ok)
}

fn shaped<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    dims: &[usize],
) -> PyResult<Bound<'py, PyUntypedArray>> {
    let a = PyArray1::from_vec(py, v);
    Ok(a.reshape(dims.to_vec())?.into_any().cast_into()?)
}

fn units(py: Python<'_>, length: &str, angle: &str) -> PyResult<FileUnits> {
    match (length, angle) {
        ("m", "rad") => Ok(FileUnits::Si),
        ("mm", "deg") => Ok(FileUnits::MmDeg),
        _ => Err(raise(
            py,
            Kind::Data,
            format!(
                "a Delta robot file is written in (length, angle) = (\"m\", \"rad\") or (\"mm\", \"deg\"), got \
                 ({length:?}, {angle:?})"
            ),
        )),
    }
}

#[pymethods]
impl PyDeltaRobot {
    /// Read a Delta robot file (TOML, docs/delta.md).
    #[staticmethod]
    fn from_toml(py: Python<'_>, path: PathBuf) -> PyResult<PyDeltaRobot> {
        Ok(detached(py, || robot_file::load(&path))?.into())
    }

    /// Parse the text of a Delta robot file; `name` is used in error messages (and as the default robot name).
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml_str(py: Python<'_>, text: &str, name: &str) -> PyResult<PyDeltaRobot> {
        Ok(attached(py, robot_file::parse(text, name))?.into())
    }

    /// A built-in Delta robot by name (see `builtin_delta_robots()`).
    #[staticmethod]
    fn builtin(py: Python<'_>, name: &str) -> PyResult<PyDeltaRobot> {
        Ok(attached(py, builtin::load(name))?.into())
    }

    /// Robot name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }
    /// The model: 24 or 54.
    #[getter]
    fn model(&self) -> u32 {
        self.inner.kind().number()
    }
    /// The file's `description`, if any.
    #[getter]
    fn description(&self) -> Option<&str> {
        self.inner.description()
    }
    /// The file's `source`, if any.
    #[getter]
    fn source(&self) -> Option<&str> {
        self.inner.source()
    }
    /// The parameter table (names, SI units, nominal and current values, identify flags), chain-major.
    #[getter]
    fn parameters(&self) -> PyParameterTable {
        PyParameterTable::new(self.inner.parameters())
    }

    /// Indices of the parameters matching names or `*`-patterns (`UnknownParameterError` for one matching
    /// nothing).
    fn select(&self, py: Python<'_>, patterns: Vec<String>) -> PyResult<Vec<usize>> {
        let p: Vec<&str> = patterns.iter().map(String::as_str).collect();
        attached(py, self.inner.select(&p))
    }

    /// A copy with new current values (SI, one per parameter, chain-major).
    fn with_values(
        &self,
        py: Python<'_>,
        values: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<PyDeltaRobot> {
        let v = values
            .as_slice()
            .map_err(|_| raise(py, Kind::Data, "`values` must be contiguous".into()))?;
        Ok(attached(py, self.inner.with_values(v))?.into())
    }

    /// A copy whose identify flags are exactly the parameters at `indices`.
    fn with_identify(&self, py: Python<'_>, indices: Vec<usize>) -> PyResult<PyDeltaRobot> {
        let n = self.inner.n_params();
        let mut mask = vec![false; n];
        for &k in &indices {
            if k >= n {
                return Err(raise(
                    py,
                    Kind::Data,
                    format!("`indices`: {k} is not a parameter index (the model has {n})"),
                ));
            }
            mask[k] = true;
        }
        Ok(attached(py, self.inner.with_identify(&mask))?.into())
    }

    /// A copy whose current values become its nominal values.
    fn values_as_nominal(&self) -> PyDeltaRobot {
        self.inner.as_nominal().into()
    }

    /// The robot as model 24 sees it (the first eight parameters of each chain).
    fn to_model24(&self) -> PyDeltaRobot {
        self.inner.to_model24().into()
    }

    /// A model-54 robot: the model-24 parameters (and P1 of a model-54 robot) from this one, the amplifying set
    /// P2 (`dz`, `bx`, `by`, `bz`) from `p2` (a model-54 robot).
    fn to_model54(&self, py: Python<'_>, p2: &PyDeltaRobot) -> PyResult<PyDeltaRobot> {
        Ok(attached(py, self.inner.to_model54(&p2.inner))?.into())
    }

    /// A copy with another name.
    fn with_name(&self, name: &str) -> PyDeltaRobot {
        self.inner.clone().with_name(name).into()
    }

    /// The robot file text (current values; `("m", "rad")` round-trips bit for bit, `("mm", "deg")` to a few ulps).
    #[pyo3(signature = (length = "mm", angle = "deg"))]
    fn to_toml(&self, py: Python<'_>, length: &str, angle: &str) -> PyResult<String> {
        Ok(robot_file::to_toml(&self.inner, units(py, length, angle)?))
    }

    /// Batch direct problem: motors (n, 3) rad → positions (n, 3) or, with `poses`, (n, 4, 4) (model 24: R = I),
    /// metres, base frame. Returns `(values, ok)`. With `raise_errors`, the first row the solver cannot solve raises
    /// (its `row` attribute set); otherwise such rows are NaN and `ok` false. Batches of ≥ 2048 rows run in parallel
    /// chunks (bit-identical to a serial run).
    #[pyo3(signature = (motors, *, poses, assembly, method, tolerance = None, max_iterations = None,
        half_steps = None, steps = None, raise_errors = true))]
    #[allow(clippy::too_many_arguments)]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        motors: PyReadonlyArray2<'py, f64>,
        poses: bool,
        assembly: &str,
        method: &str,
        tolerance: Option<f64>,
        max_iterations: Option<usize>,
        half_steps: Option<usize>,
        steps: Option<usize>,
        raise_errors: bool,
    ) -> PyResult<Batch<'py>> {
        let opts = options::direct(
            py,
            DirectArgs {
                assembly,
                method,
                tolerance,
                max_iterations,
                half_steps,
                steps,
            },
        )?;
        let (q, n) = rows2(py, &motors, "motors", 3, ": one angle per chain")?;
        let w = if poses { 16 } else { 3 };
        let mut out = alloc(n * w).ok_or_else(|| memory("the output", n))?;
        let mut ok = vec![true; n];
        let k = Kinematics::new(&self.inner);
        detached(py, || {
            kinematics::direct(&k, &opts, q, (&mut out, w), &mut ok, raise_errors)
        })?;
        let dims: &[usize] = if poses { &[n, 4, 4] } else { &[n, 3] };
        Ok((shaped(py, out, dims)?, bools(py, ok)))
    }

    /// Batch inverse problem: platform positions (n, 3) m → motor angles (n, 3) rad (arm `branch` "out" or
    /// "in"), and with `return_poses` the platform poses (n, 4, 4) the mechanism takes (model 54: its rotation).
    /// Returns `(motors, ok, poses or None)`; `raise_errors` as for `fk`.
    #[pyo3(signature = (positions, *, branch, tolerance = None, max_iterations = None, return_poses = false,
        raise_errors = true))]
    #[allow(clippy::too_many_arguments)]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        positions: PyReadonlyArray2<'py, f64>,
        branch: &str,
        tolerance: Option<f64>,
        max_iterations: Option<usize>,
        return_poses: bool,
        raise_errors: bool,
    ) -> PyResult<InverseBatch<'py>> {
        let (t, n) = rows2(py, &positions, "positions", 3, ": x, y, z")?;
        self.inverse(
            py,
            (t, n, 3),
            (branch, tolerance, max_iterations),
            0.0,
            return_poses,
            raise_errors,
        )
    }

    /// Batch inverse problem from target poses (n, 4, 4): as `ik`, and each pose's rotation must be the one the
    /// platform takes at that position within `rotation_tolerance` rad (a Delta robot has three degrees of freedom),
    /// else the row fails.
    #[pyo3(signature = (poses, *, branch, rotation_tolerance, tolerance = None, max_iterations = None,
        return_poses = false, raise_errors = true))]
    #[allow(clippy::too_many_arguments)]
    fn ik_poses<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray3<'py, f64>,
        branch: &str,
        rotation_tolerance: f64,
        tolerance: Option<f64>,
        max_iterations: Option<usize>,
        return_poses: bool,
        raise_errors: bool,
    ) -> PyResult<InverseBatch<'py>> {
        let s = poses.shape();
        if s[1] != 4 || s[2] != 4 {
            return Err(raise(
                py,
                Kind::Data,
                format!(
                    "`poses` must have shape (n, 4, 4), got ({}, {}, {})",
                    s[0], s[1], s[2]
                ),
            ));
        }
        let t = poses.as_slice().map_err(|_| {
            raise(
                py,
                Kind::Data,
                "`poses` must be a C-contiguous float64 array".into(),
            )
        })?;
        if rotation_tolerance.is_nan() || rotation_tolerance < 0.0 {
            return Err(raise(
                py,
                Kind::Data,
                format!("`rotation_tolerance` must be ≥ 0 (rad), got {rotation_tolerance}"),
            ));
        }
        self.inverse(
            py,
            (t, s[0], 16),
            (branch, tolerance, max_iterations),
            rotation_tolerance,
            return_poses,
            raise_errors,
        )
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "DeltaRobot(name={:?}, model={}, n_parameters={}, identified={})",
            r.name(),
            r.kind().number(),
            r.n_params(),
            r.identified_indices().len()
        )
    }
}

impl PyDeltaRobot {
    /// The shared body of `ik` and `ik_poses`: targets `(values, n, width 3 | 16)`.
    fn inverse<'py>(
        &self,
        py: Python<'py>,
        (t, n, width): (&[f64], usize, usize),
        (branch, tolerance, max_iterations): (&str, Option<f64>, Option<usize>),
        rotation_tolerance: f64,
        return_poses: bool,
        raise_errors: bool,
    ) -> PyResult<InverseBatch<'py>> {
        let opts = options::inverse(py, branch, tolerance, max_iterations)?;
        let mut motors = alloc(3 * n).ok_or_else(|| memory("the motor angles", n))?;
        let mut poses = if return_poses {
            Some(alloc(16 * n).ok_or_else(|| memory("the poses", n))?)
        } else {
            None
        };
        let mut ok = vec![true; n];
        let k = Kinematics::new(&self.inner);
        detached(py, || {
            kinematics::inverse(
                &k,
                &opts,
                (t, width),
                rotation_tolerance,
                &mut motors,
                poses.as_deref_mut(),
                &mut ok,
                raise_errors,
            )
        })?;
        let m = PyArray1::from_vec(py, motors).reshape([n, 3])?;
        let p = poses.map(|p| shaped(py, p, &[n, 4, 4])).transpose()?;
        Ok((m, bools(py, ok), p))
    }
}

/// (name, description) of every built-in Delta robot.
#[pyfunction]
pub fn builtin_delta_robots(py: Python<'_>) -> PyResult<Vec<(String, String)>> {
    let mut out = Vec::new();
    for n in builtin::names() {
        let r = attached(py, builtin::load(n))?;
        out.push((
            n.to_string(),
            r.description().unwrap_or_default().to_string(),
        ));
    }
    Ok(out)
}
