//! Validation of joint arrays: the one place where every evaluation checks the joints it is given (length and
//! finiteness), so that errors name the same row and column whichever entry point was called.

use crate::error::{shape, KinematicsError, Result};

/// The largest magnitude of a joint reading (rad or m): beyond it no joint moves, and a gain times the reading could
/// overflow the kinematics.
pub const MAX_JOINT_VALUE: f64 = 1e6;

fn implausible(what: &str, location: String, value: f64) -> KinematicsError {
    KinematicsError::Implausible {
        what: what.into(),
        location,
        value,
        limit: MAX_JOINT_VALUE,
        unit: "rad or m",
    }
}

/// Not within ±[`MAX_JOINT_VALUE`]: NaN, ±∞ or too large. One negated comparison on purpose: NaN fails every
/// comparison, so `!(|x| ≤ limit)` catches it too, and a single compare per value is what lets block scans
/// vectorise (half the instructions of `is_nan() | (|x| > limit)`, measured).
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn out_of_range(x: f64) -> bool {
    !(x.abs() <= MAX_JOINT_VALUE)
}

/// Index of the first value out of range. Scans blocks without an early exit inside a block, so the test
/// vectorises (it runs on every joint array every evaluation sees), and only searches a block that has one.
fn first_out_of_range(q: &[f64]) -> Option<usize> {
    const BLOCK: usize = 64;
    for (b, block) in q.chunks(BLOCK).enumerate() {
        if block.iter().fold(false, |bad, x| bad | out_of_range(*x)) {
            return block
                .iter()
                .position(|x| out_of_range(*x))
                .map(|i| b * BLOCK + i);
        }
    }
    None
}

/// Check joint values named `what` (a seed, a reference configuration, …) for NaN, ±∞ and values beyond
/// [`MAX_JOINT_VALUE`]; `location(i)` names the i-th value in messages. A joint value far beyond any joint's range
/// is refused rather than evaluated: its sine and cosine carry no digits (at 1e25 rad the nearest doubles are 2³²
/// apart), so a solver started there would report meaningless precision.
///
/// # Errors
/// [`KinematicsError::NonFinite`] or [`KinematicsError::Implausible`] for the first offending value.
pub fn check_joint_values(what: &str, q: &[f64], location: impl Fn(usize) -> String) -> Result<()> {
    if let Some(i) = first_out_of_range(q) {
        if !q[i].is_finite() {
            return Err(KinematicsError::NonFinite {
                what: what.into(),
                location: location(i),
                value: q[i],
            });
        }
        return Err(implausible(what, location(i), q[i]));
    }
    Ok(())
}

/// Check a row-major `n × J` joint array: returns `n`.
///
/// # Errors
/// [`KinematicsError::ShapeMismatch`] if the length is not a multiple of J; [`KinematicsError::NonFinite`] naming the
/// row and column (1-based) of the first NaN or infinity.
pub fn check_joints(q: &[f64], n_joints: usize) -> Result<usize> {
    if n_joints == 0 || !q.len().is_multiple_of(n_joints) {
        return Err(shape(
            "joints",
            format!("a multiple of {n_joints} values (n configurations × {n_joints} joints)"),
            format!("{} values", q.len()),
        ));
    }
    if let Some(i) = first_out_of_range(q) {
        let location = format!("row {}, column {}", i / n_joints + 1, i % n_joints + 1);
        if !q[i].is_finite() {
            return Err(KinematicsError::NonFinite {
                what: "joints".into(),
                location,
                value: q[i],
            });
        }
        return Err(implausible("joints", location, q[i]));
    }
    Ok(q.len() / n_joints)
}

/// Check one joint vector: [`Program::n_joints`](super::Program::n_joints) finite values.
///
/// # Errors
/// [`KinematicsError::ShapeMismatch`] for a wrong length; [`KinematicsError::NonFinite`] naming the (1-based) joint
/// of the first NaN or infinity.
pub(super) fn check_configuration(q: &[f64], n_joints: usize) -> Result<()> {
    if q.len() != n_joints {
        return Err(shape(
            "q",
            format!("length {n_joints} (one value per joint)"),
            format!("{} values", q.len()),
        ));
    }
    if let Some(i) = first_out_of_range(q) {
        let location = format!("joint {}", i + 1);
        if !q[i].is_finite() {
            return Err(KinematicsError::NonFinite {
                what: "q".into(),
                location,
                value: q[i],
            });
        }
        return Err(implausible("q", location, q[i]));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_out_of_range_finds_the_first_bad_value_across_blocks() {
        let mut q = vec![0.5; 300];
        assert_eq!(first_out_of_range(&q), None);
        q[299] = -MAX_JOINT_VALUE; // the limit itself is allowed
        assert_eq!(first_out_of_range(&q), None);
        for (i, bad) in [
            (0, f64::NAN),
            (63, f64::INFINITY),
            (64, f64::NEG_INFINITY),
            (200, 2.0 * MAX_JOINT_VALUE),
            (299, -1.5 * MAX_JOINT_VALUE),
        ] {
            let mut q = vec![0.5; 300];
            q[i] = bad;
            q[299.min(i + 7)] = f64::NAN; // a later bad value does not hide the first
            assert_eq!(first_out_of_range(&q), Some(i), "value {bad} at {i}");
        }
        assert_eq!(first_out_of_range(&[]), None);
    }
}
