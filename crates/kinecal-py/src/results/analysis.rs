//! What the data determine: the SVD and pivoted QR of the column-scaled identification Jacobian, its directions
//! and the parameters left out of the base set.

use kinecal_identify::{Direction, Dropped, Identifiability};
use numpy::PyArray1;
use pyo3::prelude::*;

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
