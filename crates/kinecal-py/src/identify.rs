//! `kinecal._core.identify` and `kinecal._core.residual_stats`: the identification engine on measurement data.

use crate::errors::{detached, raise, Kind};
use crate::robot::PyRobot;
use faer::Mat;
use kinecal_identify::measure::{DisplacementModel, PoseModel, PositionModel, TargetModel};
use kinecal_identify::{
    identify as run_identify, residual_stats as run_stats, Direction, Identifiability,
    IdentifyError, Loss, Method, Model, NormStats, Options, RankThreshold, ResidualStats,
};
use kinecal_kinematics::Robot;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

type DynModel = Box<dyn Model + Send + Sync>;

/// Borrowed measurement arrays, as slices.
struct Data<'a> {
    kind: String,
    joints: &'a [f64],
    points: &'a [f64],
    poses: Option<&'a [f64]>,
    pairs: Vec<(usize, usize)>,
    targets: Vec<usize>,
    target_xyz: &'a [f64],
    sigma: Option<&'a [f64]>,
}

fn slice2<'a>(
    py: Python<'_>,
    a: &'a PyReadonlyArray2<'_, f64>,
    what: &str,
    cols: usize,
) -> PyResult<&'a [f64]> {
    if a.shape()[1] != cols {
        return Err(raise(
            py,
            Kind::Data,
            format!("`{what}` must have shape (n, {cols}), got {:?}", a.shape()),
        ));
    }
    a.as_slice().map_err(|_| {
        raise(
            py,
            Kind::Data,
            format!("`{what}` must be a C-contiguous float64 array"),
        )
    })
}

/// Build the measurement model. `sigma` (per configuration, from the data) wins over `sigma_opt` (one value for
/// all); for pose data the orientation σ must be given with the position σ. For relative data the σ on a row is that
/// of each coordinate of the displacement measured there (the later configuration of its pair).
fn build(
    robot: &Robot,
    d: &Data<'_>,
    sigma_orientation: Option<f64>,
    sigma_opt: Option<f64>,
) -> Result<DynModel, IdentifyError> {
    let n = d.joints.len() / robot.n_joints().max(1);
    if let Some(s) = d.sigma {
        if s.len() != n {
            return Err(IdentifyError::ShapeMismatch {
                what: "sigma".into(),
                expected: format!("length {n} (one per configuration)"),
                got: s.len().to_string(),
            });
        }
    }
    // σ of configuration i, if any.
    let sig = |i: usize| -> Option<f64> { d.sigma.map(|s| s[i]).or(sigma_opt) };
    let rows = |idx: &mut dyn Iterator<Item = usize>, per: usize| -> Option<Vec<f64>> {
        let mut out = Vec::new();
        for i in idx {
            out.extend(std::iter::repeat_n(sig(i)?, per));
        }
        Some(out)
    };
    let has_sigma = d.sigma.is_some() || sigma_opt.is_some();
    Ok(match d.kind.as_str() {
        "position" => {
            let m = PositionModel::new(robot, d.joints, d.points)?;
            Box::new(match rows(&mut (0..n), 3) {
                Some(s) if has_sigma => m.with_sigmas(s)?,
                _ => m,
            })
        }
        "pose" => {
            let poses = d.poses.ok_or_else(|| IdentifyError::InvalidData {
                what: "poses".into(),
                reason: "a pose measurement needs the measured poses".into(),
            })?;
            let m = PoseModel::new(robot, d.joints, poses)?;
            Box::new(match (has_sigma, sigma_orientation) {
                (true, Some(o)) => {
                    let mut s = Vec::with_capacity(6 * n);
                    for i in 0..n {
                        let p = sig(i).unwrap_or(f64::NAN);
                        s.extend_from_slice(&[p, p, p, o, o, o]);
                    }
                    m.with_row_sigmas(s)?
                }
                (false, None) => m,
                _ => {
                    return Err(IdentifyError::InvalidData {
                        what: "sigma".into(),
                        reason: "a pose calibration weighs metres against radians: give both the position and the \
                                 orientation standard deviation, or neither"
                            .into(),
                    })
                }
            })
        }
        "relative" => {
            let m = DisplacementModel::with_pairs(robot, d.joints, &d.pairs, d.points)?;
            Box::new(match rows(&mut d.pairs.iter().map(|&(_, j)| j), 3) {
                Some(s) if has_sigma => m.with_row_sigmas(s)?,
                _ => m,
            })
        }
        "target" => {
            let m = TargetModel::new(robot, d.joints, &d.targets, d.target_xyz)?;
            Box::new(match rows(&mut (0..n), 3) {
                Some(s) if has_sigma => m.with_row_sigmas(s)?,
                _ => m,
            })
        }
        other => {
            return Err(IdentifyError::InvalidData {
                what: "kind".into(),
                reason: format!(
                    "unknown measurement kind {other:?} (position, pose, relative, target)"
                ),
            })
        }
    })
}

fn norm_stats<'py>(py: Python<'py>, s: &Option<NormStats>) -> PyResult<Bound<'py, PyAny>> {
    match s {
        None => Ok(py.None().into_bound(py)),
        Some(s) => {
            let d = PyDict::new(py);
            d.set_item("n", s.n)?;
            d.set_item("mean", s.mean)?;
            d.set_item("rms", s.rms)?;
            d.set_item("max", s.max)?;
            d.set_item("std", s.std)?;
            Ok(d.into_any())
        }
    }
}

fn stats_dict<'py>(py: Python<'py>, s: &ResidualStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("n_points", s.n_points)?;
    d.set_item("position", norm_stats(py, &s.position)?)?;
    d.set_item("orientation", norm_stats(py, &s.orientation)?)?;
    d.set_item("other", norm_stats(py, &s.other)?)?;
    d.set_item("weighted_norm", s.weighted_norm)?;
    Ok(d)
}

fn descriptions(v: &[Direction]) -> Vec<String> {
    v.iter()
        .map(|d| {
            format!(
                "{} (singular value {:.3e})",
                d.description, d.singular_value
            )
        })
        .collect()
}

/// The analysis as a dict; `names` is the Python list of `a.parameter_names` (one list object serves every entry
/// naming the free parameters: the Python layer copies what it keeps).
fn ident_dict<'py>(
    py: Python<'py>,
    a: &Identifiability,
    names: &Bound<'py, PyList>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("parameter_names", names)?;
    d.set_item("column_scale", a.column_scale.clone())?;
    d.set_item("singular_values", a.singular_values.clone())?;
    d.set_item("condition_number", a.condition_number)?;
    d.set_item("rank", a.rank)?;
    d.set_item("n_params", a.n_params)?;
    d.set_item("n_equations", a.n_equations)?;
    d.set_item("threshold", a.threshold)?;
    d.set_item("threshold_rule", format!("{:?}", a.threshold_rule))?;
    d.set_item("null_directions", descriptions(&a.null_directions))?;
    d.set_item("weak_directions", descriptions(&a.weak_directions))?;
    if a.base_parameters == a.parameter_names {
        d.set_item("base_parameters", names)?;
    } else {
        d.set_item("base_parameters", a.base_parameters.clone())?;
    }
    d.set_item(
        "dropped",
        a.dropped
            .iter()
            .map(|x| x.description.clone())
            .collect::<Vec<_>>(),
    )?;
    Ok(d)
}

fn mat<'py>(py: Python<'py>, m: &Mat<f64>) -> PyResult<Bound<'py, PyAny>> {
    let (r, c) = (m.nrows(), m.ncols());
    let mut v = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    Ok(PyArray1::from_vec(py, v).reshape([r, c])?.into_any())
}

#[allow(clippy::too_many_arguments)]
fn data<'a>(
    py: Python<'_>,
    robot: &Robot,
    kind: String,
    joints: &'a PyReadonlyArray2<'_, f64>,
    points: &'a PyReadonlyArray2<'_, f64>,
    poses: &'a Option<PyReadonlyArray2<'_, f64>>,
    pairs: Vec<(usize, usize)>,
    targets: Vec<usize>,
    target_xyz: &'a PyReadonlyArray2<'_, f64>,
    sigma: &'a Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<Data<'a>> {
    Ok(Data {
        kind,
        joints: slice2(py, joints, "joints", robot.n_joints())?,
        points: slice2(py, points, "points", 3)?,
        poses: match poses {
            Some(p) => Some(slice2(py, p, "poses", 16)?),
            None => None,
        },
        pairs,
        targets,
        target_xyz: slice2(py, target_xyz, "target_xyz", 3)?,
        sigma: match sigma {
            Some(s) => Some(
                s.as_slice()
                    .map_err(|_| raise(py, Kind::Data, "`sigma` must be contiguous".into()))?,
            ),
            None => None,
        },
    })
}

/// Identify the robot's parameters from measurements; returns a dict (see kinecal/calibration.py).
#[pyfunction]
#[pyo3(signature = (robot, kind, joints, points, poses, pairs, targets, target_xyz, sigma, *, method = "lm",
    subspace = false, rank_rtol = None, hayes_threshold = false, loss = "squared", huber_k = 1.5, bounds = None,
    damping = 1e-6, toward_nominal = false, free = None, sigma_position = None, sigma_orientation = None,
    max_iterations = 100, return_jacobian = false))]
#[allow(clippy::too_many_arguments)]
pub fn identify<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    kind: String,
    joints: PyReadonlyArray2<'py, f64>,
    points: PyReadonlyArray2<'py, f64>,
    poses: Option<PyReadonlyArray2<'py, f64>>,
    pairs: Vec<(usize, usize)>,
    targets: Vec<usize>,
    target_xyz: PyReadonlyArray2<'py, f64>,
    sigma: Option<PyReadonlyArray1<'py, f64>>,
    method: &str,
    subspace: bool,
    rank_rtol: Option<f64>,
    hayes_threshold: bool,
    loss: &str,
    huber_k: f64,
    bounds: Option<PyReadonlyArray1<'py, f64>>,
    damping: f64,
    toward_nominal: bool,
    free: Option<Vec<usize>>,
    sigma_position: Option<f64>,
    sigma_orientation: Option<f64>,
    max_iterations: usize,
    return_jacobian: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let r = &robot.inner;
    let d = data(
        py,
        r,
        kind,
        &joints,
        &points,
        &poses,
        pairs,
        targets,
        &target_xyz,
        &sigma,
    )?;
    let method = match method {
        "lm" => Method::Lm,
        "svd" => Method::Svd,
        "tikhonov" => Method::Tikhonov {
            lambda: damping,
            toward_nominal,
        },
        o => {
            return Err(raise(
                py,
                Kind::Data,
                format!("`method` must be \"lm\", \"svd\" or \"tikhonov\", got {o:?}"),
            ))
        }
    };
    let loss = match loss {
        "squared" => Loss::Squared,
        "huber" => Loss::Huber { k: huber_k },
        "l1" => Loss::L1,
        o => {
            return Err(raise(
                py,
                Kind::Data,
                format!("`loss` must be \"squared\", \"huber\" or \"l1\", got {o:?}"),
            ))
        }
    };
    let threshold = match (hayes_threshold, rank_rtol) {
        (true, _) => RankThreshold::Hayes,
        (false, Some(t)) => RankThreshold::Relative(t),
        (false, None) => RankThreshold::default(),
    };
    let bounds = match &bounds {
        Some(b) => Some(
            b.as_slice()
                .map_err(|_| raise(py, Kind::Data, "`bounds` must be contiguous".into()))?
                .to_vec(),
        ),
        None => None,
    };
    let options = Options {
        method,
        threshold,
        subspace,
        free,
        bounds,
        loss,
        max_iterations,
        ..Options::default()
    };
    let (res, resid, jac) = detached(py, || {
        let model = build(r, &d, sigma_orientation, sigma_position)?;
        let mut res = run_identify(&*model, &options)?;
        let resid = std::mem::take(&mut res.residuals);
        let jac = if return_jacobian {
            let mut j = Mat::zeros(model.n_residuals(), res.free.len());
            let mut r = vec![0.0; model.n_residuals()];
            model.jacobian(&res.x, &res.free, &mut r, j.as_mut())?;
            Some(j)
        } else {
            None
        };
        Ok::<_, IdentifyError>((res, resid, jac))
    })?;
    // The robot's parameters come first in every measurement model; extra model parameters (e.g. unknown target
    // points) follow and are reported under their own names in `free`/`x_model`.
    let rn = r.parameters().len().min(res.x.len());
    let out = PyDict::new(py);
    let names = PyList::new(py, &res.after.parameter_names)?;
    out.set_item("x", PyArray1::from_slice(py, &res.x[..rn]))?;
    out.set_item("x_model", PyArray1::from_slice(py, &res.x))?;
    let std: Vec<f64> = res.parameters[..rn]
        .iter()
        .map(|p| p.std_error.unwrap_or(f64::NAN))
        .collect();
    out.set_item("std", PyArray1::from_vec(py, std))?;
    out.set_item("free", &names)?; // the free parameters' names, column order
    out.set_item(
        "identifiable",
        res.free
            .iter()
            .map(|&k| res.parameters[k].identifiable)
            .collect::<Vec<_>>(),
    )?;
    out.set_item("covariance", mat(py, &res.covariance)?)?;
    out.set_item("correlation", mat(py, &res.correlation)?)?;
    out.set_item("success", true)?;
    out.set_item("status", format!("{:?}", res.convergence))?;
    out.set_item("message", res.message.clone())?;
    out.set_item(
        "method",
        match res.method {
            Method::Lm => "lm",
            Method::Svd => "svd",
            Method::Tikhonov { .. } => "tikhonov",
        },
    )?;
    out.set_item(
        "loss",
        match res.loss {
            Loss::Squared => "squared",
            Loss::Huber { .. } => "huber",
            Loss::L1 => "l1",
        },
    )?;
    out.set_item("iterations", res.iterations)?;
    out.set_item("fully_identified", res.fully_identified)?;
    out.set_item("unidentifiable", res.unidentifiable.clone())?;
    out.set_item("before", ident_dict(py, &res.before, &names)?)?;
    out.set_item("after", ident_dict(py, &res.after, &names)?)?;
    out.set_item("residuals_before", stats_dict(py, &res.residuals_before)?)?;
    out.set_item("residuals_after", stats_dict(py, &res.residuals_after)?)?;
    out.set_item("sigma2", res.sigma2)?;
    out.set_item("dof", res.dof)?;
    out.set_item(
        "cost",
        0.5 * res.residuals_after.weighted_norm * res.residuals_after.weighted_norm,
    )?;
    out.set_item("outliers", PyList::new(py, res.outliers.clone())?)?;
    out.set_item("active_bounds", res.active_bounds.clone())?;
    out.set_item("residuals", PyArray1::from_vec(py, resid))?;
    out.set_item(
        "jac",
        match &jac {
            Some(j) => mat(py, j)?,
            None => py.None().into_bound(py),
        },
    )?;
    Ok(out)
}

/// Residual statistics of a robot on measurements (e.g. a validation set); returns a dict.
#[pyfunction]
#[pyo3(signature = (robot, kind, joints, points, poses, pairs, targets, target_xyz, sigma))]
#[allow(clippy::too_many_arguments)]
pub fn residual_stats<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    kind: String,
    joints: PyReadonlyArray2<'py, f64>,
    points: PyReadonlyArray2<'py, f64>,
    poses: Option<PyReadonlyArray2<'py, f64>>,
    pairs: Vec<(usize, usize)>,
    targets: Vec<usize>,
    target_xyz: PyReadonlyArray2<'py, f64>,
    sigma: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let r = &robot.inner;
    let d = data(
        py,
        r,
        kind,
        &joints,
        &points,
        &poses,
        pairs,
        targets,
        &target_xyz,
        &sigma,
    )?;
    let s = detached(py, || {
        let model = build(r, &d, None, None)?;
        let x: Vec<f64> = model.parameters().iter().map(|p| p.value).collect();
        run_stats(&*model, &x)
    })?;
    stats_dict(py, &s)
}
