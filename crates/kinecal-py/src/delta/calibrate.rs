//! `kinecal._core.delta_calibrate` (implicit, forward and semiparametric calibration of a Delta robot on the
//! identification engine, returning the engine's `Identification` as serial calibrations do),
//! `delta_pose_errors` (the direct problem's pose errors on a measurement set, as the engine's `ResidualStats`)
//! and `delta_reproduction` (the simulated reproduction of Vischer & Clavel 1998).

use super::factors::PyDeltaFactors;
use super::measurements::PyDeltaMeasurements;
use super::options;
use super::robot::PyDeltaRobot;
use super::{AtRow, Located};
use crate::errors::{detached, raise, Kind};
use crate::identify::{parse_loss, parse_method};
use crate::results::{final_jacobian, PyIdentification, PyResidualStats};
use kinecal_delta::calibrate::{
    calibrate_forward, calibrate_implicit, calibrate_semiparametric_then_physical,
};
use kinecal_delta::semiparametric::fit_factors;
use kinecal_delta::{
    DeltaRobot, DirectOptions, ForwardModel, ImplicitModel, Kinematics, Measurements, ModelKind,
    Noise,
};
use kinecal_identify::model::{bounds_by_name, select};
use kinecal_identify::{residual_stats, Options, RankThreshold};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

#[derive(Clone, Copy, PartialEq)]
enum Method {
    Implicit,
    Forward,
    Semiparametric,
}

/// `(identification, calibrated robot, semiparametric factors or None)`.
type Calibrated = (PyIdentification, PyDeltaRobot, Option<PyDeltaFactors>);

/// The first measurement whose motor angles `robot`'s direct problem cannot solve, as an error naming its row.
fn first_direct_failure(
    robot: &DeltaRobot,
    data: &Measurements,
    options: &DirectOptions,
) -> Option<AtRow> {
    let k = Kinematics::new(robot);
    data.motors().iter().enumerate().find_map(|(j, q)| {
        k.direct(q, options).err().map(|err| AtRow {
            what: "measurements",
            row: j,
            err,
        })
    })
}

/// A forward model of `robot` on `data`, a failing direct problem reported at its row.
fn forward_model(
    robot: &DeltaRobot,
    data: &Measurements,
    options: &DirectOptions,
) -> Result<ForwardModel, Located> {
    if let Some(at) = first_direct_failure(robot, data, options) {
        return Err(at.into());
    }
    Ok(ForwardModel::new(robot, data, options)?)
}

/// Calibrate `robot` from `data` by `method` (`"implicit"`, `"forward"` or `"semiparametric"`), rows weighted by
/// the propagated instrument `noise` `(position m, orientation rad, motor rad)` if given; the engine options as for
/// serial calibration. Returns `(identification, calibrated robot, factors)`: the calibrated robot keeps the nominal
/// values and identify flags of `robot` (for `"semiparametric"`, a model-24 robot: the physical fit started from
/// the factors, which are returned too).
#[pyfunction]
#[pyo3(signature = (robot, data, *, method, noise = None, assembly = "below", solver = "lm", subspace = false,
    rank_rtol = None, loss = "squared", huber_k = 1.5, bounds = None, damping = 1e-6, toward_nominal = false,
    free = None, max_iterations = 100, return_jacobian = false))]
#[allow(clippy::too_many_arguments)]
pub fn delta_calibrate(
    py: Python<'_>,
    robot: &PyDeltaRobot,
    data: &PyDeltaMeasurements,
    method: &str,
    noise: Option<(f64, f64, f64)>,
    assembly: &str,
    solver: &str,
    subspace: bool,
    rank_rtol: Option<f64>,
    loss: &str,
    huber_k: f64,
    bounds: Option<Vec<(String, f64)>>,
    damping: f64,
    toward_nominal: bool,
    free: Option<Vec<String>>,
    max_iterations: usize,
    return_jacobian: bool,
) -> PyResult<Calibrated> {
    let method = crate::parse::choice(
        py,
        "method",
        method,
        &[
            ("implicit", Method::Implicit),
            ("forward", Method::Forward),
            ("semiparametric", Method::Semiparametric),
        ],
    )?;
    let robot = &robot.inner;
    if method == Method::Semiparametric && robot.kind() != ModelKind::Model24 {
        return Err(raise(
            py,
            Kind::Data,
            "semiparametric calibration identifies model 24 (its factors expand model 24's closure equation): \
             pass a model-24 robot (`robot.to_model24()`, on the command line `--model 24`)"
                .into(),
        ));
    }
    let noise = options::noise(py, noise)?;
    let direct = options::direct(
        py,
        options::DirectArgs {
            assembly,
            method: "cascaded",
            ..Default::default()
        },
    )?;
    let solver = parse_method(py, solver, damping, toward_nominal)?;
    let loss = parse_loss(py, loss, huber_k)?;
    let data = &data.inner;
    let n = data.len();
    let (res, calibrated, jac, factors) = detached(py, || {
        let params = robot.parameters();
        let free = free.as_deref().map(|p| select(&params, p)).transpose()?;
        let bounds = bounds
            .as_deref()
            .map(|b| bounds_by_name(&params, free.as_deref(), b))
            .transpose()?;
        let opts = Options {
            method: solver,
            threshold: rank_rtol.map_or_else(RankThreshold::default, RankThreshold::Relative),
            subspace,
            free,
            bounds,
            loss,
            max_iterations,
            ..Options::default()
        };
        let implicit = |r: &DeltaRobot| -> Result<ImplicitModel, Located> {
            let m = ImplicitModel::new(r, data)?;
            Ok(match &noise {
                Some(nz) => m.with_noise(nz)?,
                None => m,
            })
        };
        let (cal, factors) = match method {
            Method::Implicit => (
                calibrate_implicit(robot, data, noise.as_ref(), &opts)?,
                None,
            ),
            Method::Forward => {
                // Located errors for the direct problem at the start; the core's own check follows.
                forward_model(robot, data, &direct)?;
                (
                    calibrate_forward(robot, data, noise.as_ref(), &direct, &opts)?,
                    None,
                )
            }
            Method::Semiparametric => {
                let (fit, cal) =
                    calibrate_semiparametric_then_physical(robot, data, noise.as_ref(), &opts)?;
                (cal, Some(fit))
            }
        };
        let jac = if return_jacobian {
            Some(match method {
                Method::Forward => {
                    let m = forward_model(robot, data, &direct)?;
                    let m = match &noise {
                        Some(nz) => m.with_noise(nz)?,
                        None => m,
                    };
                    final_jacobian(&m, &cal.identification)?
                }
                _ => final_jacobian(&implicit(robot)?, &cal.identification)?,
            })
        } else {
            None
        };
        Ok::<_, Located>((cal.identification, cal.robot, jac, factors))
    })?;
    Ok((
        PyIdentification {
            res,
            jac,
            data_rows: (0..n).collect(),
            repeats: None,
            table: PyOnceLock::new(),
        },
        calibrated.into(),
        factors.map(PyDeltaFactors),
    ))
}

/// Pose errors of `robot` on `data`: measured pose − the direct problem at the measured motor angles (positions,
/// and orientations for a model-54 robot on data with orientations), as the engine's residual statistics.
#[pyfunction]
#[pyo3(signature = (robot, data, *, assembly = "below"))]
pub fn delta_pose_errors(
    py: Python<'_>,
    robot: &PyDeltaRobot,
    data: &PyDeltaMeasurements,
    assembly: &str,
) -> PyResult<PyResidualStats> {
    let direct = options::direct(
        py,
        options::DirectArgs {
            assembly,
            method: "cascaded",
            ..Default::default()
        },
    )?;
    let (robot, data) = (&robot.inner, &data.inner);
    let s = detached(py, || {
        let model = forward_model(robot, data, &direct)?;
        Ok::<_, Located>(residual_stats(&model, &robot.values())?)
    })?;
    Ok(PyResidualStats(s))
}

/// The semiparametric factors of `data` by SVD (rows weighted by the propagated `noise` if given).
#[pyfunction]
#[pyo3(signature = (data, *, noise = None))]
pub fn delta_fit_factors(
    py: Python<'_>,
    data: &PyDeltaMeasurements,
    noise: Option<(f64, f64, f64)>,
) -> PyResult<PyDeltaFactors> {
    let noise = options::noise(py, noise)?;
    let data = &data.inner;
    let fit = detached(py, || fit_factors(data, None, noise.as_ref()))?;
    Ok(PyDeltaFactors(fit))
}

/// The simulated reproduction of Vischer & Clavel 1998 (Tables III, V, VI side by side with the simulation, the
/// improvement factors, accuracy against the number of points) as text.
#[pyfunction]
#[pyo3(signature = (seed = 1998))]
pub fn delta_reproduction(py: Python<'_>, seed: u64) -> PyResult<String> {
    let config = kinecal_delta::reproduction::Config {
        seed,
        ..Default::default()
    };
    let r = detached(py, || kinecal_delta::reproduction::run(&config))?;
    Ok(r.table())
}

/// The paper's instruments as standard deviations `(position m, orientation rad, motor rad)`.
#[pyfunction]
pub fn delta_paper_noise() -> (f64, f64, f64) {
    let n = Noise::vischer_clavel();
    (n.position, n.orientation, n.motor)
}
