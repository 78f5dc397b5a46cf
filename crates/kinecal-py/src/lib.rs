//! Python bindings of kinecal: a thin shim. Inputs are borrowed as numpy views, the core runs with the interpreter
//! detached, core errors map to the `kinecal.exceptions` hierarchy in one place (`errors.rs`).
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pyo3::prelude::*;

mod arrays;
mod batch;
mod delta;
mod design;
mod errors;
mod frames;
mod identify;
mod ik;
mod io;
mod joint_errors;
mod parse;
mod results;
mod robot;
mod urdf;

/// The native core of kinecal (`kinecal._core`). Use the `kinecal` package, not this module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<robot::PyRobot>()?;
    m.add_function(wrap_pyfunction!(robot::builtin_robots, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify, m)?)?;
    m.add_function(wrap_pyfunction!(identify::residual_stats, m)?)?;
    m.add_function(wrap_pyfunction!(identify::measurement_kinds, m)?)?;
    m.add_function(wrap_pyfunction!(identify::check_measurement_values, m)?)?;
    m.add_class::<results::PyIdentification>()?;
    m.add_class::<results::PyIdentifiability>()?;
    m.add_class::<results::PyDirection>()?;
    m.add_class::<results::PyDropped>()?;
    m.add_class::<results::PyResidualStats>()?;
    m.add_class::<results::PyNormStats>()?;
    m.add_class::<results::PyParameterTable>()?;
    m.add_class::<results::PyRepeats>()?;
    m.add_class::<frames::PyRegistration>()?;
    m.add_function(wrap_pyfunction!(frames::register_frames, m)?)?;
    m.add_function(wrap_pyfunction!(io::read_csv_body, m)?)?;
    m.add_class::<ik::PyIkBatch>()?;
    m.add_class::<ik::compensate::PyCompensation>()?;
    m.add_class::<ik::probe::PyProbeConfigurations>()?;
    m.add_function(wrap_pyfunction!(ik::ik, m)?)?;
    m.add_function(wrap_pyfunction!(ik::compensate::compensate, m)?)?;
    m.add_function(wrap_pyfunction!(ik::probe::probe_configurations, m)?)?;
    // Delta robot (kinecal-delta)
    m.add_class::<delta::robot::PyDeltaRobot>()?;
    m.add_class::<delta::measurements::PyDeltaMeasurements>()?;
    m.add_class::<delta::factors::PyDeltaFactors>()?;
    m.add_function(wrap_pyfunction!(delta::robot::builtin_delta_robots, m)?)?;
    m.add_function(wrap_pyfunction!(delta::calibrate::delta_calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(delta::calibrate::delta_pose_errors, m)?)?;
    m.add_function(wrap_pyfunction!(delta::calibrate::delta_fit_factors, m)?)?;
    m.add_function(wrap_pyfunction!(delta::calibrate::delta_reproduction, m)?)?;
    m.add_function(wrap_pyfunction!(delta::calibrate::delta_paper_noise, m)?)?;
    m.add_function(wrap_pyfunction!(urdf::urdf_robot, m)?)?;
    m.add_function(wrap_pyfunction!(urdf::write_urdf, m)?)?;
    m.add_function(wrap_pyfunction!(urdf::robot_to_urdf, m)?)?;
    m.add_function(wrap_pyfunction!(urdf::robot_to_mdh, m)?)?;
    m.add_function(wrap_pyfunction!(urdf::urdf_link_form, m)?)?;
    m.add_function(wrap_pyfunction!(urdf::urdf_link_form_robot, m)?)?;
    m.add_function(wrap_pyfunction!(urdf::urdf_with_mdh_kinematics, m)?)?;
    m.add_class::<design::PyPool>()?;
    m.add_class::<design::PyIndices>()?;
    m.add_class::<design::PySelection>()?;
    m.add_class::<design::PyStartReport>()?;
    m.add_class::<design::PyProgress>()?;
    m.add_function(wrap_pyfunction!(design::design_indices, m)?)?;
    m.add_function(wrap_pyfunction!(design::detmax, m)?)?;
    m.add_function(wrap_pyfunction!(design::random_selection, m)?)?;
    m.add_function(wrap_pyfunction!(joint_errors::approach_directions, m)?)?;
    Ok(())
}
