//! A measurement set in arrays — what a file or a Python call holds — and the model it makes.

use super::{DisplacementModel, PointsModel, PoseModel, PositionModel, TargetModel};
use super::{FixedPointModel, PlaneModel, SocketDistance};
use crate::error::{data, shape, IdentifyError, Result};
use crate::model::Model;
use kinecal_kinematics::Robot;

/// The kinds of measurement, by the names used in files, results and the Python API.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MeasurementKind {
    /// TCP positions in the world frame ([`PositionModel`]).
    Position,
    /// TCP positions and orientations ([`PoseModel`]).
    Pose,
    /// The TCP on known target points ([`TargetModel`]).
    Target,
    /// Displacements between consecutive configurations of a set ([`DisplacementModel`]).
    Relative,
    /// The TCP held in unknown sockets, with known distances between them ([`FixedPointModel`]).
    FixedPoint,
    /// The TCP touching known or unknown planes ([`PlaneModel`]).
    Plane,
}

impl MeasurementKind {
    /// Every kind, in the order of the documentation.
    pub const ALL: [MeasurementKind; 6] = [
        MeasurementKind::Position,
        MeasurementKind::Pose,
        MeasurementKind::Target,
        MeasurementKind::Relative,
        MeasurementKind::FixedPoint,
        MeasurementKind::Plane,
    ];

    /// The name: `"position"`, `"pose"`, `"target"`, `"relative"`, `"fixed_point"` or `"plane"`.
    pub fn as_str(self) -> &'static str {
        match self {
            MeasurementKind::Position => "position",
            MeasurementKind::Pose => "pose",
            MeasurementKind::Target => "target",
            MeasurementKind::Relative => "relative",
            MeasurementKind::FixedPoint => "fixed_point",
            MeasurementKind::Plane => "plane",
        }
    }

    /// The kind of a name.
    ///
    /// # Errors
    /// [`IdentifyError::InvalidData`] listing the kinds.
    pub fn parse(name: &str) -> Result<MeasurementKind> {
        MeasurementKind::ALL
            .into_iter()
            .find(|k| k.as_str() == name)
            .ok_or_else(|| {
                data(
                    "kind",
                    format!(
                        "unknown measurement kind {name:?}; the kinds are {}",
                        MeasurementKind::ALL.map(|k| k.as_str()).join(", ")
                    ),
                )
            })
    }
}

/// A measurement set in arrays (SI units, row-major). Which fields are read depends on `kind`.
#[derive(Clone, Copy, Debug)]
pub struct MeasurementSet<'a> {
    /// The kind of measurement.
    pub kind: MeasurementKind,
    /// Joint readings, `n × J`.
    pub joints: &'a [f64],
    /// `n × 3` measured positions (position, pose) or, for relative data, one displacement per pair (`pairs × 3`).
    pub points: &'a [f64],
    /// Pose data: `n × 4` unit quaternions `w, x, y, z`.
    pub quaternions: Option<&'a [f64]>,
    /// Relative data: the configuration pairs `(i, j)` (0-based) of the displacements.
    pub pairs: &'a [(usize, usize)],
    /// Target data: the target index of each configuration.
    pub targets: &'a [usize],
    /// Target data: the target coordinates, `k × 3`.
    pub target_xyz: &'a [f64],
    /// Target data: the targets' names (parameters `target.<name>.x/y/z`).
    pub target_names: &'a [String],
    /// Standard deviation of each position coordinate, one per configuration (m); for relative data the σ of the
    /// displacement measured at the later configuration of a pair.
    pub sigma: Option<&'a [f64]>,
    /// Position data with several measured points per pose: the point index of each row (empty: one point, the
    /// TCP). Rows with the same joint readings are one pose.
    pub point_of_row: &'a [usize],
    /// The points' names (parameters `point.<name>.x/y/z`).
    pub point_names: &'a [String],
    /// The points' starting offsets in the end frame, `k × 3` (m).
    pub point_offsets: &'a [f64],
    /// Fixed-point data (`targets` and `target_names` are the socket of each row and the sockets' names): the known
    /// distances between sockets.
    pub distances: &'a [SocketDistance],
    /// Plane data (`targets` and `target_names` are the plane of each row and the planes' names): `k × 4`
    /// `(nx, ny, nz, d)`, unit normals, metres.
    pub planes: &'a [f64],
    /// Plane data: the planes are unknown (their normals and offsets are identified, starting from `planes`).
    pub unknown_planes: bool,
    /// The approach direction of every joint at every row (`n × J`, −1/0/+1; see
    /// `kinecal_kinematics::eval::approach_directions`), for backlash (`jN.b`); `None`: not known.
    pub directions: Option<&'a [f64]>,
}

impl MeasurementSet<'_> {
    /// A set of `kind` with only joints and points (every other field empty).
    pub fn new<'a>(
        kind: MeasurementKind,
        joints: &'a [f64],
        points: &'a [f64],
    ) -> MeasurementSet<'a> {
        MeasurementSet {
            kind,
            joints,
            points,
            quaternions: None,
            pairs: &[],
            targets: &[],
            target_xyz: &[],
            target_names: &[],
            sigma: None,
            point_of_row: &[],
            point_names: &[],
            point_offsets: &[],
            distances: &[],
            planes: &[],
            unknown_planes: false,
            directions: None,
        }
    }
}

/// Measurement standard deviations given as options rather than with the data.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sigmas {
    /// σ of every position coordinate (m), unless the data carry their own.
    pub position: Option<f64>,
    /// σ of every orientation component (rad); pose data need it whenever a position σ is given.
    pub orientation: Option<f64>,
}

/// The checks of a measurement set's values that need no robot — finite points (positions, targets), unit
/// quaternions, positive σ — with errors naming the field and the 0-based row. [`build_model`] runs them too; a file
/// reader calls this to report the file and line before any model exists.
///
/// # Errors
/// [`IdentifyError::NonFinite`] or [`IdentifyError::InvalidData`] naming the field and row.
pub fn check_values(
    kind: MeasurementKind,
    points: &[f64],
    quaternions: Option<&[f64]>,
    sigma: Option<&[f64]>,
) -> Result<()> {
    if !matches!(
        kind,
        MeasurementKind::Relative | MeasurementKind::FixedPoint | MeasurementKind::Plane
    ) {
        crate::error::check_finite("points", points, 3)?;
    }
    if let Some(q) = quaternions {
        super::pose::rotations_from_quaternions(q)?;
    }
    if let Some(s) = sigma {
        if let Some(i) = crate::model::bad_sigma(s) {
            return Err(crate::error::data_at(
                "sigma",
                i,
                format!("σ must be positive and finite, got {}", s[i]),
            ));
        }
    }
    Ok(())
}

/// The points model of position rows with point indices: rows with equal joint readings are one pose.
fn points_model(robot: &Robot, set: &MeasurementSet<'_>, n: usize) -> Result<PointsModel> {
    let nj = robot.n_joints();
    if set.point_of_row.len() != n {
        return Err(shape(
            "point_of_row",
            format!("length {n} (a point index per row)"),
            set.point_of_row.len().to_string(),
        ));
    }
    crate::error::check_finite("joints", set.joints, nj)?;
    let keys = crate::alloc::collect(
        "pose grouping",
        set.joints.len(),
        set.joints
            .iter()
            .map(|v| (v / super::REPEAT_RESOLUTION).round() as i64),
    )?;
    let (config, g) = super::group_rows(&keys, nj)?;
    let mut joints = crate::alloc::zeros("pose grouping", g * nj)?;
    for (row, &c) in config.iter().enumerate() {
        joints[c * nj..(c + 1) * nj].copy_from_slice(&set.joints[row * nj..(row + 1) * nj]);
    }
    let m = PointsModel::new(
        robot,
        &joints,
        &config,
        set.point_of_row,
        set.points,
        set.point_offsets,
        set.point_names,
    )?;
    match set.directions {
        None => Ok(m),
        Some(d) => {
            if d.len() != set.joints.len() {
                return Err(shape(
                    "directions",
                    format!("length {n} × {nj} (one direction per row and joint)"),
                    d.len().to_string(),
                ));
            }
            // A pose's direction is its first row's; its other rows must agree (one pose is reached once).
            let mut pd = crate::alloc::filled("pose directions", f64::NAN, g * nj)?;
            for (row, &c) in config.iter().enumerate() {
                for j in 0..nj {
                    let (v, p) = (d[row * nj + j], &mut pd[c * nj + j]);
                    if p.is_nan() {
                        *p = v;
                    } else if *p != v {
                        return Err(crate::error::data_at(
                            "directions",
                            row,
                            format!(
                                "joint {}: the rows of one pose (equal joint readings) have different approach \
                                 directions ({} and {v}); measure a pose reached from another side as a new pose",
                                j + 1,
                                *p
                            ),
                        ));
                    }
                }
            }
            m.with_directions(&pd)
        }
    }
}

/// `model` with the set's approach directions (one per row and joint), if it has any.
fn dirs<M>(
    model: M,
    set: &MeasurementSet<'_>,
    n: usize,
    with: impl FnOnce(M, &[f64]) -> Result<M>,
) -> Result<M> {
    match set.directions {
        None => Ok(model),
        Some(d) => {
            let nj = set.joints.len() / n.max(1);
            if d.len() != set.joints.len() {
                return Err(shape(
                    "directions",
                    format!("length {n} × {nj} (one direction per row and joint)"),
                    d.len().to_string(),
                ));
            }
            with(model, d)
        }
    }
}

/// The model of a measurement set: the one place where a kind becomes a [`Model`].
///
/// Per-configuration σ in the data win over `sigmas.position`. Pose data weigh metres against radians, so they take
/// both a position and an orientation σ, or neither.
///
/// # Errors
/// Shape, finiteness and value errors of the data, naming the field (and the row where there is one).
pub fn build_model(
    robot: &Robot,
    set: &MeasurementSet<'_>,
    sigmas: Sigmas,
) -> Result<Box<dyn Model + Send + Sync>> {
    let n = set.joints.len() / robot.n_joints().max(1);
    if let Some(s) = set.sigma {
        if s.len() != n {
            return Err(shape(
                "sigma",
                format!("length {n} (one per configuration)"),
                s.len().to_string(),
            ));
        }
    }
    check_values(set.kind, set.points, set.quaternions, set.sigma)?;
    let sig = |i: usize| -> Option<f64> { set.sigma.map(|s| s[i]).or(sigmas.position) };
    let has_sigma = set.sigma.is_some() || sigmas.position.is_some();
    // Per-row σ for blocks of `per` rows measured at configurations `idx`.
    let rows = |idx: &mut dyn Iterator<Item = usize>, per: usize| -> Option<Result<Vec<f64>>> {
        if !has_sigma {
            return None;
        }
        let mut out = Vec::new();
        for i in idx {
            if out.try_reserve(per).is_err() {
                let len = out.len() + per;
                return Some(Err(crate::alloc::oom_error::<f64>(
                    "standard deviations",
                    len,
                )));
            }
            out.extend(std::iter::repeat_n(sig(i)?, per));
        }
        Some(Ok(out))
    };
    Ok(match set.kind {
        MeasurementKind::Position if !set.point_names.is_empty() => {
            let m = points_model(robot, set, n)?;
            match rows(&mut (0..n), 3) {
                Some(s) => Box::new(m.with_row_sigmas(s?)?),
                None => Box::new(m),
            }
        }
        MeasurementKind::Position => {
            let m = dirs(
                PositionModel::new(robot, set.joints, set.points)?,
                set,
                n,
                PositionModel::with_directions,
            )?;
            match rows(&mut (0..n), 3) {
                Some(s) => Box::new(m.with_row_sigmas(s?)?),
                None => Box::new(m),
            }
        }
        MeasurementKind::Pose => {
            let quat = set.quaternions.ok_or_else(|| {
                data(
                    "quaternions",
                    "pose measurements need the measured orientations",
                )
            })?;
            let m = dirs(
                PoseModel::from_quaternions(robot, set.joints, set.points, quat)?,
                set,
                n,
                PoseModel::with_directions,
            )?;
            match (has_sigma, sigmas.orientation) {
                (true, Some(o)) => {
                    let mut s = crate::alloc::with_capacity("standard deviations", 6 * n)?;
                    for i in 0..n {
                        let p = sig(i).unwrap_or(f64::NAN);
                        s.extend_from_slice(&[p, p, p, o, o, o]);
                    }
                    Box::new(m.with_row_sigmas(s)?)
                }
                (false, None) => Box::new(m),
                _ => {
                    return Err(IdentifyError::InvalidData {
                        what: "sigma".into(),
                        row: None,
                        reason: "a pose calibration weighs metres against radians: give both the position and the \
                                 orientation standard deviation, or neither"
                            .into(),
                    })
                }
            }
        }
        MeasurementKind::Relative => {
            let m = dirs(
                DisplacementModel::with_pairs(robot, set.joints, set.pairs, set.points)?,
                set,
                n,
                DisplacementModel::with_directions,
            )?;
            match rows(&mut set.pairs.iter().map(|&(_, j)| j), 3) {
                Some(s) => Box::new(m.with_row_sigmas(s?)?),
                None => Box::new(m),
            }
        }
        MeasurementKind::FixedPoint => {
            let m = FixedPointModel::new(
                robot,
                set.joints,
                set.targets,
                set.target_names,
                set.distances,
            )?;
            let m = dirs(m, set, n, FixedPointModel::with_directions)?;
            match has_sigma.then_some(()) {
                // σ of the socket rows per configuration; the distance rows take the first configuration's σ
                Some(()) => {
                    let mut s = match rows(&mut (0..n), 3) {
                        Some(s) => s?,
                        None => Vec::new(),
                    };
                    let d = s.first().copied().unwrap_or(f64::NAN);
                    s.extend(std::iter::repeat_n(d, set.distances.len()));
                    Box::new(m.with_row_sigmas(s)?)
                }
                None => Box::new(m),
            }
        }
        MeasurementKind::Plane => {
            let m = PlaneModel::new(robot, set.joints, set.targets, set.target_names, set.planes)?;
            let m = dirs(m, set, n, PlaneModel::with_directions)?;
            let m = if set.unknown_planes {
                m.with_unknown_planes()
            } else {
                m
            };
            match rows(&mut (0..n), 1) {
                Some(s) => Box::new(m.with_row_sigmas(s?)?),
                None => Box::new(m),
            }
        }
        MeasurementKind::Target => {
            let m = TargetModel::with_names(
                robot,
                set.joints,
                set.targets,
                set.target_xyz,
                set.target_names,
            )?;
            let m = dirs(m, set, n, TargetModel::with_directions)?;
            match rows(&mut (0..n), 3) {
                Some(s) => Box::new(m.with_row_sigmas(s?)?),
                None => Box::new(m),
            }
        }
    })
}
