//! The binding side of the joint-error layer (joint compliance under gravity, backlash, periodic errors): effective
//! joint values for the FK-type batches, the directions and payload arguments, the approach-direction rule.

use crate::errors::{raise, Kind};
use kinecal_kinematics::eval::EffectiveJoints;
use kinecal_kinematics::robot::Mass;
use kinecal_kinematics::{KinematicsError, Robot};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// The joint-error layer of `robot` for the `n` configurations of `q` (n × J), set up once for a whole batch: its
/// [`EffectiveJoints::eval_rows`] gives each parallel chunk its effective joints with the approach directions of its
/// own rows. `directions` (n × J, −1/0/+1) are checked here over the whole array, so that their errors name the row
/// — also when the layer is inactive (an unused array is still refused when malformed).
///
/// # Errors
/// The directions check; the layer's set-up errors (a non-zero backlash without directions, a zero gain, …).
pub(crate) fn layer<'a>(
    robot: &'a Robot,
    values: &'a [f64],
    q: &[f64],
    directions: Option<&'a [f64]>,
) -> Result<EffectiveJoints<'a>, KinematicsError> {
    let nj = robot.n_joints();
    let n = q.len() / nj.max(1);
    if let Some(d) = directions {
        kinecal_kinematics::eval::check_directions("directions", d, n, nj, false)?;
    }
    EffectiveJoints::new(robot, values, n, directions)
}

/// A payload from Python arguments: both None is no payload; a centre of mass needs a mass and the reverse.
pub(crate) fn payload(
    py: Python<'_>,
    mass: Option<f64>,
    com: Option<Vec<f64>>,
) -> PyResult<Option<Mass>> {
    match (mass, com) {
        (None, None) => Ok(None),
        (Some(mass), Some(c)) if c.len() == 3 => Ok(Some(Mass {
            mass,
            com: [c[0], c[1], c[2]],
        })),
        (Some(_), Some(c)) => Err(raise(
            py,
            Kind::Data,
            format!("`payload.com` must have 3 values (x, y, z in the flange frame, m), got {}", c.len()),
        )),
        (None, Some(_)) => Err(raise(
            py,
            Kind::Data,
            "`payload.mass` is missing: a payload needs its mass (kg) with its centre of mass".into(),
        )),
        (Some(_), None) => Err(raise(
            py,
            Kind::Data,
            "`payload.com` is missing: a payload needs its centre of mass (x, y, z in the flange frame, m)".into(),
        )),
    }
}

/// Borrow an optional `directions` array of shape (n, J) as a slice.
pub(crate) fn directions_slice<'a>(
    py: Python<'_>,
    d: &'a Option<PyReadonlyArray2<'_, f64>>,
    n: usize,
    nj: usize,
) -> PyResult<Option<&'a [f64]>> {
    let Some(d) = d else { return Ok(None) };
    let shape = d.shape();
    if shape != [n, nj] {
        return Err(raise(
            py,
            Kind::Data,
            format!("`directions` must have shape ({n}, {nj}) like the joints, got {shape:?}"),
        ));
    }
    d.as_slice().map(Some).map_err(|_| {
        raise(
            py,
            Kind::Data,
            "`directions` must be a C-contiguous float64 array".into(),
        )
    })
}

/// The approach directions of joint readings by the order rule (`kinecal_kinematics::eval::approach_directions`):
/// joints (n, J), the set of each row (empty: one set), explicit directions (n, J; NaN where not given) or None,
/// thresholds (J) or None for the robot's defaults → (n, J) of −1/0/+1.
#[pyfunction]
#[pyo3(signature = (robot, joints, set_of_row, explicit = None, thresholds = None))]
pub fn approach_directions<'py>(
    py: Python<'py>,
    robot: &crate::robot::PyRobot,
    joints: PyReadonlyArray2<'py, f64>,
    set_of_row: Vec<usize>,
    explicit: Option<PyReadonlyArray2<'py, f64>>,
    thresholds: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let r = &robot.inner;
    let nj = r.n_joints();
    let (q, n) = crate::arrays::joints_slice(py, &joints, nj)?;
    let ex = directions_slice(py, &explicit, n, nj)?;
    let t = thresholds.unwrap_or_else(|| kinecal_kinematics::eval::direction_thresholds(r));
    let d = crate::errors::attached(
        py,
        kinecal_kinematics::eval::approach_directions(q, nj, &set_of_row, ex, &t),
    )?;
    PyArray1::from_vec(py, d).reshape([n, nj])
}
