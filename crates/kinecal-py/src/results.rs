//! The typed, frozen result classes of `kinecal._core` (DESIGN.md §7: results cross the boundary as pyclasses, never as
//! dicts). Each wraps the core value and converts a field when it is read.

use faer::Mat;
use kinecal_identify::measure::Repeats;
use kinecal_identify::{
    Direction, Dropped, Identifiability, Identification, NormStats, Parameter, ResidualStats,
};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyList, PyTuple};

/// A copy of `s` as a new float64 array; `MemoryError` (not an abort) if it does not fit.
pub(crate) fn array<'py>(py: Python<'py>, s: &[f64]) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let mut v = Vec::new();
    v.try_reserve_exact(s.len()).map_err(|_| {
        pyo3::exceptions::PyMemoryError::new_err(format!(
            "cannot allocate {} float64 values",
            s.len()
        ))
    })?;
    v.extend_from_slice(s);
    Ok(PyArray1::from_vec(py, v))
}

/// A matrix as a new (rows, cols) float64 array.
pub(crate) fn mat<'py>(py: Python<'py>, m: &Mat<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (r, c) = (m.nrows(), m.ncols());
    let mut v = Vec::new();
    v.try_reserve_exact(r * c).map_err(|_| {
        pyo3::exceptions::PyMemoryError::new_err(format!(
            "cannot allocate a {r} × {c} float64 matrix"
        ))
    })?;
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    PyArray1::from_vec(py, v).reshape([r, c])
}

/// Mean, RMS, max and sample standard deviation of per-point error norms (m or rad).
#[pyclass(name = "NormStats", module = "kinecal._core", frozen)]
#[derive(Clone)]
pub struct PyNormStats(pub NormStats);

#[pymethods]
impl PyNormStats {
    /// Number of points.
    #[getter]
    fn n(&self) -> usize {
        self.0.n
    }
    /// Mean norm.
    #[getter]
    fn mean(&self) -> f64 {
        self.0.mean
    }
    /// Root mean square of the norms.
    #[getter]
    fn rms(&self) -> f64 {
        self.0.rms
    }
    /// Largest norm.
    #[getter]
    fn max(&self) -> f64 {
        self.0.max
    }
    /// Sample standard deviation of the norms (n − 1).
    #[getter]
    fn std(&self) -> f64 {
        self.0.std
    }
    fn __repr__(&self) -> String {
        let s = &self.0;
        format!(
            "NormStats(n={}, mean={:.6e}, rms={:.6e}, max={:.6e}, std={:.6e})",
            s.n, s.mean, s.rms, s.max, s.std
        )
    }
}

/// Residual statistics of a model on a data set: per-point norms of the position (m) and orientation (rad) errors.
#[pyclass(name = "ResidualStats", module = "kinecal._core", frozen)]
pub struct PyResidualStats(pub ResidualStats);

#[pymethods]
impl PyResidualStats {
    /// Number of points (residual blocks).
    #[getter]
    fn n_points(&self) -> usize {
        self.0.n_points
    }
    /// Statistics of the position-error norms (m), if the data have positions.
    #[getter]
    fn position(&self) -> Option<PyNormStats> {
        self.0.position.map(PyNormStats)
    }
    /// Statistics of the orientation-error norms (rad), if the data have orientations.
    #[getter]
    fn orientation(&self) -> Option<PyNormStats> {
        self.0.orientation.map(PyNormStats)
    }
    /// Statistics of any other rows.
    #[getter]
    fn other(&self) -> Option<PyNormStats> {
        self.0.other.map(PyNormStats)
    }
    /// Norm of the σ-weighted residual vector.
    #[getter]
    fn weighted_norm(&self) -> f64 {
        self.0.weighted_norm
    }
}

/// A direction in parameter space (a right singular vector of the column-scaled Jacobian), in parameter names.
#[pyclass(name = "Direction", module = "kinecal._core", frozen)]
#[derive(Clone)]
pub struct PyDirection(pub Direction);

#[pymethods]
impl PyDirection {
    /// Its singular value (column-scaled Jacobian).
    #[getter]
    fn singular_value(&self) -> f64 {
        self.0.singular_value
    }
    /// The significant terms `(name, coefficient in parameter units)`, largest first; the leading term has
    /// coefficient 1.
    #[getter]
    fn terms(&self) -> Vec<(String, f64)> {
        self.0.terms.clone()
    }
    /// The combination in words, e.g. `"j2.d − 1.000·j3.d"`.
    #[getter]
    fn description(&self) -> String {
        self.0.description.clone()
    }
    /// The unit singular vector in scaled coordinates (one entry per free parameter, order of `parameter_names`).
    #[getter]
    fn scaled<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.scaled)
    }
    /// The direction in parameter units, scaled so that its leading entry is +1.
    #[getter]
    fn physical<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.physical)
    }
    fn __repr__(&self) -> String {
        format!(
            "Direction({:?}, singular_value={:.3e})",
            self.0.description, self.0.singular_value
        )
    }
}

/// A parameter left out of the base set, and what it is (nearly) a combination of.
#[pyclass(name = "Dropped", module = "kinecal._core", frozen)]
#[derive(Clone)]
pub struct PyDropped(pub Dropped);

#[pymethods]
impl PyDropped {
    /// The parameter.
    #[getter]
    fn name(&self) -> String {
        self.0.name.clone()
    }
    /// Whether its Jacobian column is zero (it moves no measured quantity).
    #[getter]
    fn zero_column(&self) -> bool {
        self.0.zero_column
    }
    /// Its column ≈ Σ coefficient · column of the named base parameter (parameter units).
    #[getter]
    fn combination(&self) -> Vec<(String, f64)> {
        self.0.combination.clone()
    }
    /// Norm of the part of its unit column the combination does not explain (0 = exactly redundant).
    #[getter]
    fn fit_residual(&self) -> f64 {
        self.0.fit_residual
    }
    /// In words.
    #[getter]
    fn description(&self) -> String {
        self.0.description.clone()
    }
    fn __repr__(&self) -> String {
        format!("Dropped({:?})", self.0.description)
    }
}

/// What the data can determine: the SVD and pivoted QR of the column-scaled identification Jacobian.
#[pyclass(name = "Identifiability", module = "kinecal._core", frozen)]
pub struct PyIdentifiability(pub Identifiability);

#[pymethods]
impl PyIdentifiability {
    /// The free parameters, in column order.
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.0.parameter_names.clone()
    }
    /// Column scaling: the Euclidean norm of each weighted Jacobian column (0 for a structurally zero column).
    #[getter]
    fn column_scale<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.column_scale)
    }
    /// Singular values of the column-scaled Jacobian, descending.
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.singular_values)
    }
    /// σ₁/σₙ (inf if σₙ = 0).
    #[getter]
    fn condition_number(&self) -> f64 {
        self.0.condition_number
    }
    /// σ₁/σ_rank over the identifiable directions.
    #[getter]
    fn condition_number_identifiable(&self) -> f64 {
        self.0.condition_number_identifiable
    }
    /// The absolute threshold applied to the singular values.
    #[getter]
    fn threshold(&self) -> f64 {
        self.0.threshold
    }
    /// The rank rule: "relative", "absolute" or "hayes".
    #[getter]
    fn threshold_rule(&self) -> &'static str {
        self.0.threshold_rule.rule_name()
    }
    /// The rule's tolerance (None for "hayes").
    #[getter]
    fn threshold_tolerance(&self) -> Option<f64> {
        self.0.threshold_rule.tolerance()
    }
    /// Numerical rank.
    #[getter]
    fn rank(&self) -> usize {
        self.0.rank
    }
    /// Number of free parameters.
    #[getter]
    fn n_params(&self) -> usize {
        self.0.n_params
    }
    /// Number of residual equations.
    #[getter]
    fn n_equations(&self) -> usize {
        self.0.n_equations
    }
    /// Directions the data cannot determine.
    #[getter]
    fn null_directions(&self) -> Vec<PyDirection> {
        self.0
            .null_directions
            .iter()
            .cloned()
            .map(PyDirection)
            .collect()
    }
    /// Identifiable but poorly determined directions.
    #[getter]
    fn weak_directions(&self) -> Vec<PyDirection> {
        self.0
            .weak_directions
            .iter()
            .cloned()
            .map(PyDirection)
            .collect()
    }
    /// Base parameters (pivoted QR), in pivot order.
    #[getter]
    fn base_parameters(&self) -> Vec<String> {
        self.0.base_parameters.clone()
    }
    /// The other free parameters and what they are (nearly) a combination of.
    #[getter]
    fn dropped(&self) -> Vec<PyDropped> {
        self.0.dropped.iter().cloned().map(PyDropped).collect()
    }
    /// Per free parameter: the norm of its projection onto the null space (0 identifiable … 1 not at all).
    #[getter]
    fn null_component<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.null_component)
    }
    /// Whether every free parameter is identifiable.
    #[getter]
    fn full_rank(&self) -> bool {
        self.0.full_rank()
    }
    /// The unidentifiable parameters and combinations, in words.
    fn combinations(&self) -> Vec<String> {
        self.0.combinations()
    }
    fn __repr__(&self) -> String {
        format!(
            "Identifiability(rank={}, n_params={}, n_equations={}, condition_number={:.3e})",
            self.0.rank, self.0.n_params, self.0.n_equations, self.0.condition_number
        )
    }
}

/// A table of named parameters: names, SI units, nominal and current values, identify flags — the one parameter
/// type of kinecal (robots and identification results use it).
#[pyclass(name = "ParameterTable", module = "kinecal._core", frozen)]
pub struct PyParameterTable {
    params: Vec<Parameter>,
    /// The names as Python strings, made on first use: `names` is read many times per calibration, and a new list
    /// of the same string objects costs a fraction of converting every name again.
    names: PyOnceLock<Py<PyTuple>>,
}

impl PyParameterTable {
    pub(crate) fn new(params: Vec<Parameter>) -> PyParameterTable {
        PyParameterTable {
            params,
            names: PyOnceLock::new(),
        }
    }
}

#[pymethods]
impl PyParameterTable {
    /// Parameter names (a new list each time).
    #[getter]
    fn names<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let t = self.names.get_or_try_init(py, || {
            PyTuple::new(py, self.params.iter().map(|p| p.name.as_str())).map(Bound::unbind)
        })?;
        PyList::new(py, t.bind(py).iter())
    }
    /// SI unit of each: "m", "rad", "1", …
    #[getter]
    fn units(&self) -> Vec<&'static str> {
        self.params.iter().map(|p| p.unit.symbol()).collect()
    }
    /// Nominal values (SI).
    #[getter]
    fn nominal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.params.iter().map(|p| p.nominal))
    }
    /// Current values (SI): for a result, the identified ones.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.params.iter().map(|p| p.value))
    }
    /// Identify flag of each parameter (for a result: whether it was free).
    #[getter]
    fn identify(&self) -> Vec<bool> {
        self.params.iter().map(|p| p.identify).collect()
    }
    /// The index of a parameter by name; `ModelError` naming known parameters if there is none.
    fn index(&self, py: Python<'_>, name: &str) -> PyResult<usize> {
        self.params
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self
                    .params
                    .iter()
                    .take(12)
                    .map(|p| p.name.as_str())
                    .collect();
                crate::errors::raise(
                    py,
                    crate::errors::Kind::UnknownParameter,
                    format!(
                        "unknown parameter `{name}`; the model has {}{}",
                        known.join(", "),
                        if self.params.len() > 12 { ", …" } else { "" }
                    ),
                )
            })
    }
    fn __len__(&self) -> usize {
        self.params.len()
    }
    fn __contains__(&self, name: &str) -> bool {
        self.params.iter().any(|p| p.name == name)
    }
    fn __repr__(&self) -> String {
        format!("ParameterTable({} parameters)", self.params.len())
    }
}

/// The result of an identification (`kinecal.calibrate` wraps it in `CalibrationResult`).
#[pyclass(name = "Identification", module = "kinecal._core", frozen)]
pub struct PyIdentification {
    pub(crate) res: Identification,
    pub(crate) jac: Option<Mat<f64>>,
    pub(crate) data_rows: Vec<usize>,
    pub(crate) repeats: Option<Repeats>,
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
    fn parameters(&self) -> PyParameterTable {
        PyParameterTable::new(
            self.res
                .parameters
                .iter()
                .map(|e| e.parameter.clone())
                .collect(),
        )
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
