//! `kinecal._core.identify` and `kinecal._core.residual_stats`: the identification engine on measurement arrays.
//! Everything is checked in the core (its errors name the field and row); this file only borrows arrays and parses
//! option names.

use crate::errors::{detached, raise, Kind};
use crate::results::{final_jacobian, PyIdentification, PyResidualStats};
use crate::robot::PyRobot;
use kinecal_identify::measure::{
    average_repeats, build_model, check_values, constraint_notes, group_rows, MeasurementKind,
    MeasurementSet, Sigmas, SocketDistance, REPEAT_RESOLUTION,
};
use kinecal_identify::model::{bounds_by_name, select};
use kinecal_identify::{
    analyse, identify as run_identify, residual_stats as run_stats, IdentifyError, Loss, Method,
    Options, RankThreshold,
};
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

/// The measurement kinds, by name (the one list: files, Python and the engine use it).
#[pyfunction]
pub fn measurement_kinds() -> Vec<&'static str> {
    MeasurementKind::ALL.iter().map(|k| k.as_str()).collect()
}

/// The checks of measurement values that need no robot (finite points, unit quaternions, positive σ); errors carry
/// the 0-based `row` so that a file reader can name the line.
#[pyfunction]
#[pyo3(signature = (kind, points, quaternions, sigma))]
pub fn check_measurement_values<'py>(
    py: Python<'py>,
    kind: &str,
    points: PyReadonlyArray2<'py, f64>,
    quaternions: Option<PyReadonlyArray2<'py, f64>>,
    sigma: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<()> {
    let kind = parse_kind(py, kind)?;
    let p = slice2(py, &points, "points", 3)?;
    let q = match &quaternions {
        Some(q) => Some(slice2(py, q, "quaternions", 4)?),
        None => None,
    };
    let s = match &sigma {
        Some(s) => Some(slice1(py, s, "sigma")?),
        None => None,
    };
    crate::errors::attached(py, check_values(kind, p, q, s))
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

fn slice1<'a>(py: Python<'_>, a: &'a PyReadonlyArray1<'_, f64>, what: &str) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(|_| {
        raise(
            py,
            Kind::Data,
            format!("`{what}` must be a contiguous float64 array"),
        )
    })
}

/// The borrowed measurement arrays of a call.
struct Arrays<'py> {
    joints: PyReadonlyArray2<'py, f64>,
    points: PyReadonlyArray2<'py, f64>,
    quaternions: Option<PyReadonlyArray2<'py, f64>>,
    target_xyz: PyReadonlyArray2<'py, f64>,
    sigma: Option<PyReadonlyArray1<'py, f64>>,
    point_offsets: Option<PyReadonlyArray2<'py, f64>>,
    planes: Option<PyReadonlyArray2<'py, f64>>,
    directions: Option<PyReadonlyArray2<'py, f64>>,
}

/// The index arrays and names of a call.
struct Labels {
    pairs: Vec<(usize, usize)>,
    targets: Vec<usize>,
    target_names: Vec<String>,
    point_of_row: Vec<usize>,
    point_names: Vec<String>,
    distances: Vec<SocketDistance>,
    unknown_planes: bool,
}

impl Arrays<'_> {
    #[allow(clippy::too_many_arguments)]
    fn set<'a>(
        &'a self,
        py: Python<'_>,
        robot: &kinecal_kinematics::Robot,
        kind: MeasurementKind,
        labels: &'a Labels,
    ) -> PyResult<MeasurementSet<'a>> {
        let (pairs, targets, target_names) = (&labels.pairs, &labels.targets, &labels.target_names);
        let joints = slice2(py, &self.joints, "joints", robot.n_joints())?;
        let nj = robot.n_joints();
        Ok(MeasurementSet {
            kind,
            joints,
            directions: crate::joint_errors::directions_slice(
                py,
                &self.directions,
                joints.len() / nj.max(1),
                nj,
            )?,
            points: slice2(py, &self.points, "points", 3)?,
            quaternions: match &self.quaternions {
                Some(q) => Some(slice2(py, q, "quaternions", 4)?),
                None => None,
            },
            pairs,
            targets,
            target_xyz: slice2(py, &self.target_xyz, "target_xyz", 3)?,
            target_names,
            sigma: match &self.sigma {
                Some(s) => Some(slice1(py, s, "sigma")?),
                None => None,
            },
            point_of_row: &labels.point_of_row,
            point_names: &labels.point_names,
            point_offsets: match &self.point_offsets {
                Some(o) => slice2(py, o, "point_offsets", 3)?,
                None => &[],
            },
            distances: &labels.distances,
            planes: match &self.planes {
                Some(p) => slice2(py, p, "planes", 4)?,
                None => &[],
            },
            unknown_planes: labels.unknown_planes,
        })
    }
}

/// The approach directions of averaged repeats (those of each group's first row), after checking that the rows of
/// every group share them: a configuration reached from two sides is not a repeat for a model with backlash.
fn averaged_directions(
    set: &MeasurementSet<'_>,
    nj: usize,
    first_rows: &[usize],
) -> Result<Option<Vec<f64>>, IdentifyError> {
    let Some(d) = set.directions else {
        return Ok(None);
    };
    let n = set.joints.len() / nj.max(1);
    let tag = |i: usize| match set.kind {
        MeasurementKind::Target => set.targets.get(i).map_or(0, |&t| t as i64),
        _ => set.point_of_row.get(i).map_or(0, |&p| p as i64),
    };
    let key = |i: usize, with_d: bool, out: &mut Vec<i64>| {
        out.extend(
            set.joints[i * nj..(i + 1) * nj]
                .iter()
                .map(|v| (v / REPEAT_RESOLUTION).round() as i64),
        );
        out.push(tag(i));
        if with_d {
            out.extend(d[i * nj..(i + 1) * nj].iter().map(|&v| v as i64));
        }
    };
    let (mut plain, mut with) = (Vec::new(), Vec::new());
    for i in 0..n {
        key(i, false, &mut plain);
        key(i, true, &mut with);
    }
    let (_, g) = group_rows(&plain, nj + 1)?;
    let (_, gd) = group_rows(&with, 2 * nj + 1)?;
    if g != gd {
        return Err(IdentifyError::InvalidData {
            what: "directions".into(),
            row: None,
            reason: "some repeated configurations were approached from different directions, which a model with \
                     backlash tells apart: calibrate with repeats=\"keep\""
                .into(),
        });
    }
    let mut out = Vec::with_capacity(first_rows.len() * nj);
    for &r in first_rows {
        out.extend_from_slice(&d[r * nj..(r + 1) * nj]);
    }
    Ok(Some(out))
}

fn socket_distances(d: Vec<(usize, usize, f64)>) -> Vec<SocketDistance> {
    d.into_iter()
        .map(|(a, b, distance)| SocketDistance { a, b, distance })
        .collect()
}

fn parse_kind(py: Python<'_>, kind: &str) -> PyResult<MeasurementKind> {
    MeasurementKind::parse(kind).map_err(|e| raise(py, Kind::Data, e.to_string()))
}

pub(crate) fn parse_method(
    py: Python<'_>,
    method: &str,
    damping: f64,
    toward_nominal: bool,
) -> PyResult<Method> {
    match method {
        "lm" => Ok(Method::Lm),
        "svd" => Ok(Method::Svd),
        "tikhonov" => Ok(Method::Tikhonov {
            lambda: damping,
            toward_nominal,
        }),
        o => Err(raise(
            py,
            Kind::Data,
            format!("`method` must be \"lm\", \"svd\" or \"tikhonov\", got {o:?}"),
        )),
    }
}

pub(crate) fn parse_loss(py: Python<'_>, loss: &str, huber_k: f64) -> PyResult<Loss> {
    match loss {
        "squared" => Ok(Loss::Squared),
        "huber" => Ok(Loss::Huber { k: huber_k }),
        "l1" => Ok(Loss::L1),
        o => Err(raise(
            py,
            Kind::Data,
            format!("`loss` must be \"squared\", \"huber\" or \"l1\", got {o:?}"),
        )),
    }
}

/// Identify the robot's parameters from measurements; returns an `Identification`.
#[pyfunction]
#[pyo3(signature = (robot, kind, joints, points, quaternions, pairs, targets, target_xyz, target_names, sigma, *,
    point_of_row = Vec::new(), point_names = Vec::new(), point_offsets = None, distances = Vec::new(), planes = None,
    unknown_planes = false, method = "lm", subspace = false, rank_rtol = None, hayes_threshold = false, loss = "squared", huber_k = 1.5,
    bounds = None, damping = 1e-6, toward_nominal = false, free = None, sigma_position = None,
    sigma_orientation = None, max_iterations = 100, return_jacobian = false, repeats = "average",
    directions = None))]
#[allow(clippy::too_many_arguments)]
pub fn identify<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    kind: &str,
    joints: PyReadonlyArray2<'py, f64>,
    points: PyReadonlyArray2<'py, f64>,
    quaternions: Option<PyReadonlyArray2<'py, f64>>,
    pairs: Vec<(usize, usize)>,
    targets: Vec<usize>,
    target_xyz: PyReadonlyArray2<'py, f64>,
    target_names: Vec<String>,
    sigma: Option<PyReadonlyArray1<'py, f64>>,
    point_of_row: Vec<usize>,
    point_names: Vec<String>,
    point_offsets: Option<PyReadonlyArray2<'py, f64>>,
    distances: Vec<(usize, usize, f64)>,
    planes: Option<PyReadonlyArray2<'py, f64>>,
    unknown_planes: bool,
    method: &str,
    subspace: bool,
    rank_rtol: Option<f64>,
    hayes_threshold: bool,
    loss: &str,
    huber_k: f64,
    bounds: Option<Vec<(String, f64)>>,
    damping: f64,
    toward_nominal: bool,
    free: Option<Vec<String>>,
    sigma_position: Option<f64>,
    sigma_orientation: Option<f64>,
    max_iterations: usize,
    return_jacobian: bool,
    repeats: &str,
    directions: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<PyIdentification> {
    let average = match repeats {
        "average" => true,
        "keep" => false,
        o => {
            return Err(raise(
                py,
                Kind::Data,
                format!("`repeats` must be \"average\" or \"keep\", got {o:?}"),
            ))
        }
    };
    let r = &robot.inner;
    let kind = parse_kind(py, kind)?;
    let arrays = Arrays {
        joints,
        points,
        quaternions,
        target_xyz,
        sigma,
        point_offsets,
        planes,
        directions,
    };
    let labels = Labels {
        pairs,
        targets,
        target_names,
        point_of_row,
        point_names,
        distances: socket_distances(distances),
        unknown_planes,
    };
    let set = arrays.set(py, r, kind, &labels)?;
    let method = parse_method(py, method, damping, toward_nominal)?;
    let loss = parse_loss(py, loss, huber_k)?;
    let threshold = match (hayes_threshold, rank_rtol) {
        (true, _) => RankThreshold::Hayes,
        (false, Some(t)) => RankThreshold::Relative(t),
        (false, None) => RankThreshold::default(),
    };
    let sigmas = Sigmas {
        position: sigma_position,
        orientation: sigma_orientation,
    };
    let (res, jac, rows, summary) = detached(py, || {
        let averaged = if average {
            average_repeats(&set, r.n_joints(), sigmas.position)?
        } else {
            None
        };
        let avg_dirs = match &averaged {
            Some(a) => averaged_directions(&set, r.n_joints(), &a.first_rows)?,
            None => None,
        };
        let (model, rows, summary) = match &averaged {
            Some(a) => {
                let avg = MeasurementSet {
                    joints: &a.joints,
                    directions: avg_dirs.as_deref(),
                    points: &a.points,
                    targets: &a.targets,
                    sigma: Some(&a.sigma),
                    point_of_row: &a.point_of_row,
                    ..set
                };
                let sig = Sigmas {
                    position: None,
                    ..sigmas
                };
                (
                    build_model(r, &avg, sig)?,
                    a.first_rows.clone(),
                    Some(a.summary.clone()),
                )
            }
            None => {
                let n = set.joints.len() / r.n_joints().max(1);
                (build_model(r, &set, sigmas)?, (0..n).collect(), None)
            }
        };
        let params = model.parameters();
        let free = free.as_deref().map(|p| select(params, p)).transpose()?;
        let bounds = bounds
            .as_deref()
            .map(|b| bounds_by_name(params, free.as_deref(), b))
            .transpose()?;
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
        let constraint = matches!(kind, MeasurementKind::FixedPoint | MeasurementKind::Plane);
        let res = match run_identify(&*model, &options) {
            // constraint data: say plainly what they cannot determine (base frame, scale)
            Err(IdentifyError::RankDeficient {
                rank,
                n_params,
                n_equations,
                sigma_min,
                rows_per_point,
                summary,
                combinations,
            }) if constraint => {
                let ident = analyse(&*model, None, options.free.as_deref(), threshold)?;
                let mut notes = constraint_notes(&ident, !set.distances.is_empty());
                notes.extend(summary);
                return Err(IdentifyError::RankDeficient {
                    rank,
                    n_params,
                    n_equations,
                    sigma_min,
                    rows_per_point,
                    summary: notes,
                    combinations,
                });
            }
            other => other?,
        };
        let jac = if return_jacobian {
            Some(final_jacobian(&*model, &res)?)
        } else {
            None
        };
        Ok::<_, IdentifyError>((res, jac, rows, summary))
    })?;
    Ok(PyIdentification {
        res,
        jac,
        data_rows: rows,
        repeats: summary,
        table: PyOnceLock::new(),
    })
}

/// Residual statistics of a robot on measurements (e.g. a validation set).
#[pyfunction]
#[pyo3(signature = (robot, kind, joints, points, quaternions, pairs, targets, target_xyz, target_names, sigma, *,
    point_of_row = Vec::new(), point_names = Vec::new(), point_offsets = None, distances = Vec::new(), planes = None,
    unknown_planes = false, directions = None))]
#[allow(clippy::too_many_arguments)]
pub fn residual_stats<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    kind: &str,
    joints: PyReadonlyArray2<'py, f64>,
    points: PyReadonlyArray2<'py, f64>,
    quaternions: Option<PyReadonlyArray2<'py, f64>>,
    pairs: Vec<(usize, usize)>,
    targets: Vec<usize>,
    target_xyz: PyReadonlyArray2<'py, f64>,
    target_names: Vec<String>,
    sigma: Option<PyReadonlyArray1<'py, f64>>,
    point_of_row: Vec<usize>,
    point_names: Vec<String>,
    point_offsets: Option<PyReadonlyArray2<'py, f64>>,
    distances: Vec<(usize, usize, f64)>,
    planes: Option<PyReadonlyArray2<'py, f64>>,
    unknown_planes: bool,
    directions: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<PyResidualStats> {
    let r = &robot.inner;
    let kind = parse_kind(py, kind)?;
    let arrays = Arrays {
        joints,
        points,
        quaternions,
        target_xyz,
        sigma,
        point_offsets,
        planes,
        directions,
    };
    let labels = Labels {
        pairs,
        targets,
        target_names,
        point_of_row,
        point_names,
        distances: socket_distances(distances),
        unknown_planes,
    };
    let set = arrays.set(py, r, kind, &labels)?;
    let s = detached(py, || {
        let model = build_model(r, &set, Sigmas::default())?;
        let x: Vec<f64> = model.parameters().iter().map(|p| p.value).collect();
        run_stats(&*model, &x)
    })?;
    Ok(PyResidualStats(s))
}
