//! The typed, frozen result classes of `kinecal._core` (DESIGN.md §7: results cross the boundary as pyclasses, never as
//! dicts). Each wraps the core value and converts a field when it is read: residual statistics (`stats`), what the
//! data determine (`analysis`), the parameter table (`table`) and the identification result (`identification`).

mod analysis;
mod identification;
mod stats;
mod table;

pub use analysis::{PyDirection, PyDropped, PyIdentifiability};
pub(crate) use identification::final_jacobian;
pub use identification::{PyIdentification, PyRepeats};
pub use stats::{PyNormStats, PyResidualStats};
pub use table::PyParameterTable;

use faer::Mat;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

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
