//! Approach directions for backlash (`jN.b`): the one rule by which every entry point — identification, validation,
//! forward kinematics, compensation — learns from which side each joint arrived at a measured configuration.
//!
//! # The order rule
//! Rows are taken in their order within their measurement set: the previous row of the same set is where the robot
//! came from. For joint j of row i with previous row p of the same set, `dⱼ = sign(qᵢⱼ − qₚⱼ)` if
//! `|qᵢⱼ − qₚⱼ| > thresholdⱼ`, else `dⱼ` of row p (a joint that did not move keeps the direction it arrived with, so
//! several points measured in one pose share it). The first row of a set has `d = 0` (unknown) unless an explicit
//! direction is given. Explicit directions (per cell: −1, 0, +1, or NaN for "not given") override the rule where
//! the motion between two measurements was not a direct move; rows after an explicit one continue from it.
//!
//! # Default thresholds
//! [`DIRECTION_THRESHOLD_RAD`] (1e-5 rad, 2 arcseconds) for revolute joints and [`DIRECTION_THRESHOLD_M`] (1e-6 m)
//! for prismatic ones: above the jitter of a reading at rest (controllers report joint angles to 1e-4° = 1.7e-6 rad,
//! and a servo at rest dithers by an encoder count or two), far below any deliberate move between calibration
//! poses (degrees, millimetres).

use crate::error::{check_len, shape, KinematicsError, Result};
use crate::{JointType, Robot};

/// Default direction threshold of a revolute joint (rad): smaller moves keep the previous direction.
pub const DIRECTION_THRESHOLD_RAD: f64 = 1e-5;
/// Default direction threshold of a prismatic joint (m).
pub const DIRECTION_THRESHOLD_M: f64 = 1e-6;

/// The default direction thresholds of a robot's joints: [`DIRECTION_THRESHOLD_RAD`] for revolute joints,
/// [`DIRECTION_THRESHOLD_M`] for prismatic ones.
pub fn direction_thresholds(robot: &Robot) -> Vec<f64> {
    robot
        .joint_types()
        .iter()
        .map(|t| match t {
            JointType::Prismatic => DIRECTION_THRESHOLD_M,
            _ => DIRECTION_THRESHOLD_RAD,
        })
        .collect()
}

/// Check explicit or given directions (row-major `n × J`): each cell −1, 0 or +1 (and NaN, "not given", when
/// `allow_missing`).
///
/// # Errors
/// [`KinematicsError::ShapeMismatch`] naming `what` for a wrong length; [`KinematicsError::InvalidField`] naming
/// `what` with the 1-based row and column of the first other value.
pub fn check_directions(
    what: &str,
    d: &[f64],
    n: usize,
    n_joints: usize,
    allow_missing: bool,
) -> Result<()> {
    check_len(what, d.len(), n * n_joints, || {
        format!("length {n} × {n_joints} (one direction per configuration and joint)")
    })?;
    if let Some(i) = d
        .iter()
        .position(|&v| !(v == -1.0 || v == 0.0 || v == 1.0 || (allow_missing && v.is_nan())))
    {
        return Err(KinematicsError::InvalidField {
            field: what.into(),
            reason: format!(
                "a direction must be -1, 0 or +1{}; got {} at row {}, column {}",
                if allow_missing { " (or empty)" } else { "" },
                d[i],
                i / n_joints + 1,
                i % n_joints + 1
            ),
        });
    }
    Ok(())
}

/// The approach direction of every joint at every configuration (row-major `n × J`, values −1, 0, +1) by the order
/// rule of this module: `q` are the joint readings (row-major `n × J`, SI), `set_of_row` the measurement set of each
/// row (empty: one set), `explicit` optional explicit directions (`n × J`, −1/0/+1, NaN where not given), `thresholds`
/// one per joint (SI; see [`direction_thresholds`]).
///
/// # Errors
/// Shape errors naming `joints`, `set_of_row`, `directions` or `thresholds`; [`KinematicsError::InvalidField`] naming
/// `directions` (row, column) for an explicit value other than −1, 0, +1, NaN, or `thresholds` for a negative or
/// non-finite threshold.
pub fn approach_directions(
    q: &[f64],
    n_joints: usize,
    set_of_row: &[usize],
    explicit: Option<&[f64]>,
    thresholds: &[f64],
) -> Result<Vec<f64>> {
    let n = super::check_joints(q, n_joints)?;
    if !set_of_row.is_empty() && set_of_row.len() != n {
        return Err(shape(
            "set_of_row",
            format!("length {n} (a set per row) or empty"),
            set_of_row.len().to_string(),
        ));
    }
    check_len("thresholds", thresholds.len(), n_joints, || {
        format!("length {n_joints} (one per joint)")
    })?;
    if let Some(t) = thresholds.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
        return Err(KinematicsError::InvalidField {
            field: "thresholds".into(),
            reason: format!("a direction threshold must be finite and ≥ 0, got {t}"),
        });
    }
    if let Some(e) = explicit {
        check_directions("directions", e, n, n_joints, true)?;
    }
    let mut d = vec![0.0; n * n_joints];
    // The last row seen of each set, by set id (a map: set ids need not be dense).
    let mut last: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    for i in 0..n {
        let set = set_of_row.get(i).copied().unwrap_or(0);
        let prev = last.insert(set, i);
        for j in 0..n_joints {
            let k = i * n_joints + j;
            if let Some(v) = explicit.map(|e| e[k]).filter(|v| !v.is_nan()) {
                d[k] = v;
                continue;
            }
            let Some(p) = prev else { continue };
            let dq = q[k] - q[p * n_joints + j];
            d[k] = if dq.abs() > thresholds[j] {
                dq.signum()
            } else {
                d[p * n_joints + j]
            };
        }
    }
    Ok(d)
}
