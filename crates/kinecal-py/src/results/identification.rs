//! The result of an identification and how repeated configurations were averaged before it.

use super::{array, mat, PyIdentifiability, PyParameterTable, PyResidualStats};
use faer::Mat;
use kinecal_identify::measure::Repeats;
use kinecal_identify::{Identification, IdentifyError, Model};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

/// The result of an identification (`kinecal.calibrate` wraps it in `CalibrationResult`).
#[pyclass(name = "Identification", module = "kinecal._core", frozen)]
pub struct PyIdentification {
    pub(crate) res: Identification,
    pub(crate) jac: Option<Mat<f64>>,
    pub(crate) data_rows: Vec<usize>,
    pub(crate) repeats: Option<Repeats>,
    /// The parameter table, made on first use (results are read many times by the Python wrapper and reports).
    pub(crate) table: PyOnceLock<Py<PyParameterTable>>,
}

/// How repeated configurations were averaged before the fit.
#[pyclass(name = "Repeats", module = "kinecal._core", frozen)]
pub struct PyRepeats(pub Repeats);

#[pymethods]
impl PyRepeats {
    /// Rows of the data.
    #[getter]
    fn rows(&self) -> usize {
        self.0.rows
    }
    /// Distinct configurations: the points of the fit.
    #[getter]
    fn configurations(&self) -> usize {
        self.0.configurations
    }
    /// Largest number of rows of one configuration.
    #[getter]
    fn max_repeats(&self) -> usize {
        self.0.max_repeats
    }
    /// Pooled standard deviation of the repeats about their means, per coordinate (m).
    #[getter]
    fn repeatability(&self) -> f64 {
        self.0.repeatability
    }
}

#[pymethods]
impl PyIdentification {
    /// All model parameter values after identification (SI; the robot's first, then the model's own, e.g.
    /// `target.<name>.x`).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.res.x)
    }
    /// The model's parameters with their identified values (`identify`: whether each was free).
    #[getter]
    fn parameters(&self, py: Python<'_>) -> PyResult<Py<PyParameterTable>> {
        let t = self.table.get_or_try_init(py, || {
            let params = self.res.parameters.iter().map(|e| e.parameter.clone());
            Py::new(py, PyParameterTable::new(params.collect()))
        })?;
        Ok(t.clone_ref(py))
    }
    /// Starting values.
    #[getter]
    fn initial<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.res.parameters.iter().map(|e| e.initial))
    }
    /// Standard error of every parameter (NaN for fixed or not individually identifiable ones).
    #[getter]
    fn std<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(
            py,
            self.res
                .parameters
                .iter()
                .map(|e| e.std_error.unwrap_or(f64::NAN)),
        )
    }
    /// Per parameter: individually determined by the data (false for fixed parameters).
    #[getter]
    fn identifiable(&self) -> Vec<bool> {
        self.res.parameters.iter().map(|e| e.identifiable).collect()
    }
    /// Per parameter: ended on its bound.
    #[getter]
    fn at_bound(&self) -> Vec<bool> {
        self.res.parameters.iter().map(|e| e.at_bound).collect()
    }
    /// Names of the free parameters, in the order of `covariance`.
    #[getter]
    fn free(&self) -> Vec<String> {
        self.res.after.parameter_names.clone()
    }
    /// Covariance of the free parameters on the identifiable subspace (NaN rows/columns for parameters that are not
    /// individually identifiable).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat(py, &self.res.covariance)
    }
    /// Correlation matrix of the free parameters.
    #[getter]
    fn correlation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat(py, &self.res.correlation)
    }
    /// σ̂² = weighted RSS / (equations − rank) (NaN without redundancy).
    #[getter]
    fn sigma2(&self) -> f64 {
        self.res.sigma2
    }
    /// Degrees of freedom: equations − rank.
    #[getter]
    fn dof(&self) -> usize {
        self.res.dof
    }
    /// Identifiability at the start.
    #[getter]
    fn before(&self) -> PyIdentifiability {
        PyIdentifiability(self.res.before.clone())
    }
    /// Identifiability at the solution.
    #[getter]
    fn after(&self) -> PyIdentifiability {
        PyIdentifiability(self.res.after.clone())
    }
    /// Residual statistics at the start.
    #[getter]
    fn residuals_before(&self) -> PyResidualStats {
        PyResidualStats(self.res.residuals_before.clone())
    }
    /// Residual statistics at the solution.
    #[getter]
    fn residuals_after(&self) -> PyResidualStats {
        PyResidualStats(self.res.residuals_after.clone())
    }
    /// Solver iterations (summed over reweightings).
    #[getter]
    fn iterations(&self) -> usize {
        self.res.iterations
    }
    /// Robust reweightings (0 for the squared loss).
    #[getter]
    fn reweightings(&self) -> usize {
        self.res.reweightings
    }
    /// The test that ended the iteration: "residual_below_kappa", "small_step", "small_reduction",
    /// "small_gradient" or "no_further_reduction".
    #[getter]
    fn convergence(&self) -> &'static str {
        self.res.convergence.as_str()
    }
    /// Whether the data determined every free parameter.
    #[getter]
    fn fully_identified(&self) -> bool {
        self.res.fully_identified
    }
    /// What the data do not determine, in words.
    #[getter]
    fn unidentifiable(&self) -> Vec<String> {
        self.res.unidentifiable.clone()
    }
    /// One line: how the iteration ended, rank, equations.
    #[getter]
    fn message(&self) -> String {
        self.res.message.clone()
    }
    /// "lm", "svd" or "tikhonov".
    #[getter]
    fn method(&self) -> &'static str {
        self.res.method.as_str()
    }
    /// "squared", "huber" or "l1".
    #[getter]
    fn loss(&self) -> &'static str {
        self.res.loss.as_str()
    }
    /// Final robust weight of each point (1 for the squared loss).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        array(py, &self.res.weights)
    }
    /// Final residuals measured − predicted (unweighted, SI), stacked per point.
    #[getter]
    fn residuals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        array(py, &self.res.residuals)
    }
    /// Robust per-row scale (σ units) at the end.
    #[getter]
    fn robust_scale(&self) -> f64 {
        self.res.robust_scale
    }
    /// Points flagged as outliers (0-based), robust losses only.
    #[getter]
    fn outliers(&self) -> Vec<usize> {
        self.res.outliers.clone()
    }
    /// Names of the parameters that ended on a bound.
    #[getter]
    fn active_bounds(&self) -> Vec<String> {
        self.res.active_bounds.clone()
    }
    /// For each point of the fit, the 0-based data row it came from (the first row of averaged repeats).
    #[getter]
    fn data_rows(&self) -> Vec<usize> {
        self.data_rows.clone()
    }
    /// How repeated configurations were averaged, if any were.
    #[getter]
    fn repeats(&self) -> Option<PyRepeats> {
        self.repeats.clone().map(PyRepeats)
    }
    /// Final Jacobian ∂predicted/∂x of the free parameters (columns in the order of `free`), if requested.
    #[getter]
    fn jac<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.jac.as_ref().map(|j| mat(py, j)).transpose()
    }
    /// Standard error of Σ cₖ·xₖ over free parameters, if the data determine it (None otherwise).
    fn combination_std(
        &self,
        py: Python<'_>,
        coefficients: Vec<(String, f64)>,
    ) -> PyResult<Option<f64>> {
        let mut c = Vec::with_capacity(coefficients.len());
        for (name, v) in coefficients {
            let k = self
                .res
                .parameters
                .iter()
                .position(|e| e.parameter.name == name)
                .ok_or_else(|| {
                    crate::errors::raise(
                        py,
                        crate::errors::Kind::UnknownParameter,
                        format!("unknown parameter `{name}`"),
                    )
                })?;
            c.push((k, v));
        }
        Ok(self.res.combination_std(&c))
    }
    fn __repr__(&self) -> String {
        format!(
            "Identification(rank={}, n_free={}, iterations={}, convergence={:?})",
            self.res.after.rank,
            self.res.free.len(),
            self.res.iterations,
            self.res.convergence.as_str()
        )
    }
}

/// The final Jacobian of the free parameters at the solution (the rows and weights of `model`), for results that
/// return it.
pub(crate) fn final_jacobian<M: Model + ?Sized>(
    model: &M,
    res: &Identification,
) -> Result<Mat<f64>, IdentifyError> {
    let (m, k) = (model.n_residuals(), res.free.len());
    let mut j = Mat::<f64>::new();
    j.try_reserve(m, k)
        .map_err(|_| IdentifyError::OutOfMemory {
            what: "the returned Jacobian",
            bytes: m.saturating_mul(k).saturating_mul(8),
        })?;
    j.resize_with(m, k, |_, _| 0.0);
    let mut r = Vec::new();
    r.try_reserve_exact(m)
        .map_err(|_| IdentifyError::OutOfMemory {
            what: "residuals",
            bytes: m.saturating_mul(8),
        })?;
    r.resize(m, 0.0);
    model.jacobian(&res.x, &res.free, &mut r, j.as_mut())?;
    Ok(j)
}
