//! `kinecal._core.urdf_robot` and `kinecal._core.write_urdf`: URDF import and write-back (the core's
//! `robot_file::urdf`); `robot_to_mdh` (the exact MDH/Hayati form of any robot) and the URDF link-form document
//! that calibration results store (`urdf_link_form`, `urdf_link_form_robot`).

use crate::errors::detached;
use crate::robot::PyRobot;
use kinecal_kinematics::robot_file::{urdf, RobotFile};
use pyo3::prelude::*;
use std::path::PathBuf;

/// The serial chain from `base_link` to `tip_link` of the URDF file at `path`, as a robot in the URDF link form.
#[pyfunction]
pub fn urdf_robot(
    py: Python<'_>,
    path: PathBuf,
    base_link: &str,
    tip_link: &str,
) -> PyResult<PyRobot> {
    let robot = detached(py, || urdf::load(&path, base_link, tip_link))?;
    Ok(RobotFile {
        robot,
        description: Some(format!(
            "URDF chain {base_link} → {tip_link} of {}",
            path.display()
        )),
        source: Some(path.display().to_string()),
        identify_source: "the URDF link form's default (every joint placement and offset)"
            .to_string(),
    }
    .into())
}

/// The text of the URDF file at `original` with the chain from `base_link` to `tip_link` set to `robot`'s current
/// values (only the changed `origin` numbers rewritten).
#[pyfunction]
pub fn write_urdf(
    py: Python<'_>,
    robot: &PyRobot,
    original: PathBuf,
    base_link: &str,
    tip_link: &str,
) -> PyResult<String> {
    let r = robot.inner.clone();
    detached(py, || {
        let p = original.display().to_string();
        let text = std::fs::read_to_string(&original).map_err(|e| {
            kinecal_kinematics::KinematicsError::RobotFile {
                path: p.clone(),
                line: None,
                message: format!("cannot read the file: {e}"),
            }
        })?;
        urdf::write(&text, &p, base_link, tip_link, &r)
    })
}

/// A new URDF text for any robot (`world`/`base_link` → `tip_link`; see the core's `robot_file::urdf::to_urdf`).
#[pyfunction]
pub fn robot_to_urdf(py: Python<'_>, robot: &PyRobot) -> PyResult<String> {
    crate::errors::attached(py, urdf::to_urdf(&robot.inner))
}

/// The exact equivalent modified-DH robot (Hayati β for nearly parallel axes, base and tool frames) of any robot
/// (the core's `Robot::to_mdh`).
#[pyfunction]
pub fn robot_to_mdh(py: Python<'_>, robot: &PyRobot) -> PyResult<PyRobot> {
    let r = robot.inner.clone();
    let mdh = detached(py, || r.to_mdh())?;
    Ok(RobotFile {
        robot: mdh,
        description: Some(format!(
            "modified DH (Hayati β) form of {}, exact conversion",
            robot.inner.name()
        )),
        source: None,
        identify_source:
            "the MDH form's default (the link geometry; base and tool as in the robot converted)"
                .to_string(),
    }
    .into())
}

/// The URDF link-form document (TOML, `format = "kinecal-urdf-link-form"`) of a URDF robot: every parameter and
/// identify flag, read back bit-identically by [`urdf_link_form_robot`].
#[pyfunction]
pub fn urdf_link_form(py: Python<'_>, robot: &PyRobot) -> PyResult<String> {
    crate::errors::attached(py, urdf::to_link_form(&robot.inner))
}

/// The robot of a URDF link-form document; `name` labels it in error messages.
#[pyfunction]
pub fn urdf_link_form_robot(py: Python<'_>, text: &str, name: &str) -> PyResult<PyRobot> {
    let robot = crate::errors::attached(py, urdf::parse_link_form(text, name))?;
    Ok(RobotFile {
        robot,
        description: Some(format!("URDF chain ({name})")),
        source: Some(name.to_string()),
        identify_source: "the identify list of the link-form document".to_string(),
    }
    .into())
}

/// The URDF robot `robot` with the kinematics of `mdh`, a changed copy of its MDH form (the core's
/// `Robot::with_mdh_kinematics`).
#[pyfunction]
pub fn urdf_with_mdh_kinematics(
    py: Python<'_>,
    robot: &PyRobot,
    mdh: &PyRobot,
) -> PyResult<PyRobot> {
    let (r, m) = (robot.inner.clone(), mdh.inner.clone());
    let out = detached(py, || r.with_mdh_kinematics(&m))?;
    Ok(RobotFile {
        robot: out,
        description: Some(format!(
            "URDF chain {} with the kinematics of an MDH robot",
            robot.inner.name()
        )),
        source: None,
        identify_source: "the URDF chain's identify flags".to_string(),
    }
    .into())
}
