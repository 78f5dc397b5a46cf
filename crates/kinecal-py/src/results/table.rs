//! The one parameter table of kinecal: names, SI units, nominal and current values, identify flags.

use kinecal_identify::Parameter;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyList, PyTuple};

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
