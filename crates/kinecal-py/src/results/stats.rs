//! Residual statistics: per-point error norms of a model on a data set.

use kinecal_identify::{NormStats, ResidualStats};
use pyo3::prelude::*;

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
