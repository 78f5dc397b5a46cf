//! The backlash and periodic terms of the joint-error layer (`robot/joint_terms.rs`): their deflections and their
//! Jacobian columns. They depend on the joint readings and the approach directions only, not on the geometry, so
//! their columns are the motion per unit value of the joint's element times the term's factor:
//! `∂P/∂bⱼ = colⱼ·dⱼ`, `∂P/∂sⱼₕ = colⱼ·sin(h·qⱼ)`, `∂P/∂cⱼₕ = colⱼ·cos(h·qⱼ)`, `colⱼ` the joint Jacobian column at
//! the effective joints divided by the joint's gain; and the gain column of a joint with terms loses `colⱼ·δθⱼ/gainⱼ`
//! (the kernel differentiates `gain·q_eff`, the model `gain·q`). `joint_errors.rs` puts these factors in the matrix of
//! joint-error derivatives it multiplies the joint columns by.

use super::directions::check_directions;
use super::gravity_pass::Lanes;
use crate::error::{invalid_field, Result};
use crate::robot::{JointTerms, Source};
use crate::Robot;

/// What a Jacobian column of a term parameter multiplies `colⱼ` by.
#[derive(Clone, Copy)]
pub(crate) enum TermCol {
    /// `jN.b` of joint j: `dⱼ`.
    Backlash(usize),
    /// `jN.h{h}s` of joint j: `sin(h·qⱼ)`.
    Sin(usize, f64),
    /// `jN.h{h}c` of joint j: `cos(h·qⱼ)`.
    Cos(usize, f64),
    /// The gain of joint j (a joint with terms): `−δθⱼ/gainⱼ`.
    Gain(usize),
}

/// The term parameters of a robot at given values, with the checked directions.
pub(crate) struct Terms<'a> {
    pub t: &'a JointTerms,
    values: &'a [f64],
    directions: Option<&'a [f64]>,
    /// Per moving joint, its gain value (1 for a joint without a gain parameter).
    pub gains: Vec<f64>,
}

impl<'a> Terms<'a> {
    /// The terms of `robot` for `n` configurations, or `None` when the robot has none. Checks the directions
    /// (`n × J`, −1/0/+1) and requires them when some backlash is non-zero or in `columns`.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidField`](crate::KinematicsError) naming `directions` (missing, or a bad value with
    /// its row and column) or `jN.gain` (zero on a joint with terms); a shape error naming `directions`.
    pub fn new(
        robot: &'a Robot,
        values: &'a [f64],
        columns: &[usize],
        n: usize,
        directions: Option<&'a [f64]>,
    ) -> Result<Option<Terms<'a>>> {
        Terms::for_call(
            Terms::of(robot, values)?.as_ref(),
            robot,
            columns,
            n,
            directions,
        )
    }

    /// The terms of one call from those set up without directions (`base`, from [`Terms::of`]): `base` with the
    /// call's `n × J` directions, checked — also when the robot has no terms (then `None`).
    ///
    /// # Errors
    /// As [`Terms::new`] for the directions.
    pub fn for_call(
        base: Option<&Terms<'a>>,
        robot: &Robot,
        columns: &[usize],
        n: usize,
        directions: Option<&'a [f64]>,
    ) -> Result<Option<Terms<'a>>> {
        match base {
            Some(t) => t.with_directions(robot, columns, n, directions).map(Some),
            None => {
                if let Some(d) = directions {
                    check_directions("directions", d, n, robot.n_joints(), false)?;
                }
                Ok(None)
            }
        }
    }

    /// The terms of `robot` without directions (set per call with [`Terms::with_directions`]), or `None` when the
    /// robot has none.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidField`](crate::KinematicsError) naming `jN.gain` (zero on a joint with terms).
    pub fn of(robot: &'a Robot, values: &'a [f64]) -> Result<Option<Terms<'a>>> {
        let nj = robot.n_joints();
        let Some(t) = robot.joint_terms() else {
            return Ok(None);
        };
        let mut gains = vec![1.0; nj];
        for (j, g) in gains.iter_mut().enumerate() {
            let has = t.backlash[j].is_some() || !t.harmonics[j].is_empty();
            for el in robot.elements() {
                if let Source::Joint { joint, gain, .. } = el.source {
                    if joint == j {
                        *g = values[gain];
                        if has && *g == 0.0 {
                            return Err(invalid_field(
                                robot.parameters()[gain].name.clone(),
                                "a joint with backlash or periodic terms needs a non-zero gain",
                            ));
                        }
                    }
                }
            }
        }
        Ok(Some(Terms {
            t,
            values,
            directions: None,
            gains,
        }))
    }

    /// These terms for `n` configurations with `directions` (`n × J`, −1/0/+1, checked), required when some
    /// backlash is non-zero or in `columns`.
    ///
    /// # Errors
    /// As [`Terms::new`] for the directions.
    pub fn with_directions(
        &self,
        robot: &Robot,
        columns: &[usize],
        n: usize,
        directions: Option<&'a [f64]>,
    ) -> Result<Terms<'a>> {
        match directions {
            Some(d) => check_directions("directions", d, n, robot.n_joints(), false)?,
            None if robot.needs_directions(self.values, columns) => {
                let names: Vec<&str> = self
                    .t
                    .backlash
                    .iter()
                    .flatten()
                    .map(|&p| robot.parameters()[p].name.as_str())
                    .collect();
                return Err(invalid_field(
                    "directions",
                    format!(
                        "the model has backlash ({}) that is non-zero or identified: give the approach direction \
                         of every joint (`directions`, n × J of -1/0/+1, e.g. from the measurement order within \
                         each set)",
                        names.join(", ")
                    ),
                ));
            }
            None => {}
        }
        Ok(Terms {
            t: self.t,
            values: self.values,
            directions,
            gains: self.gains.clone(),
        })
    }

    /// The deflections δθ (rad or m) of every joint at configuration `i` (`qi` its readings) into `out` (length J).
    pub fn deflections(&self, i: usize, qi: &[f64], out: &mut [f64]) {
        let nj = qi.len();
        for (j, o) in out.iter_mut().enumerate() {
            let mut v = 0.0;
            if let (Some(p), Some(d)) = (self.t.backlash[j], self.directions) {
                v += self.values[p] * d[i * nj + j];
            }
            for &(h, s, c) in &self.t.harmonics[j] {
                let (sn, cs) = (h as f64 * qi[j]).sin_cos();
                v += self.values[s] * sn + self.values[c] * cs;
            }
            *o = v;
        }
    }

    /// [`Terms::deflections`] of the configurations `i0..i0 + T::N` at once (`q` their readings, one value per joint;
    /// `T::N` is 1 for `f64`, [`JAC_LANES`](super::JAC_LANES) for a SIMD group).
    #[inline(always)]
    pub fn deflections_lanes<T: Lanes>(&self, i0: usize, q: &[T], out: &mut [T]) {
        let nj = q.len();
        for (j, o) in out.iter_mut().enumerate() {
            let mut v = T::splat(0.0);
            if let (Some(p), Some(d)) = (self.t.backlash[j], self.directions) {
                v = T::splat(self.values[p]) * T::gather(|l| d[(i0 + l) * nj + j]);
            }
            for &(h, s, c) in &self.t.harmonics[j] {
                let (sn, cs) = (T::splat(h as f64) * q[j]).sin_cos();
                v = T::splat(self.values[s]).fma(sn, T::splat(self.values[c]).fma(cs, v));
            }
            *o = v;
        }
    }

    /// The factor of a term column at the configurations `i0..i0 + T::N` (`q` their readings, one value per joint,
    /// `delta` their term deflections): `(joint, factor)`.
    #[inline(always)]
    pub fn factor_lanes<T: Lanes>(
        &self,
        c: TermCol,
        i0: usize,
        q: &[T],
        delta: &[T],
    ) -> (usize, T) {
        let nj = q.len();
        match c {
            TermCol::Backlash(j) => (
                j,
                self.directions
                    .map_or(T::splat(0.0), |d| T::gather(|l| d[(i0 + l) * nj + j])),
            ),
            TermCol::Sin(j, h) => (j, (T::splat(h) * q[j]).sin_cos().0),
            TermCol::Cos(j, h) => (j, (T::splat(h) * q[j]).sin_cos().1),
            TermCol::Gain(j) => (j, T::splat(0.0) - delta[j] * T::splat(1.0 / self.gains[j])),
        }
    }

    /// The term columns among `columns` (Jacobian column index, what it multiplies `colⱼ` by); gain columns of
    /// joints with terms included.
    pub fn columns(&self, robot: &Robot, columns: &[usize]) -> Vec<(usize, TermCol)> {
        let mut out = Vec::new();
        for (k, &p) in columns.iter().enumerate() {
            for j in 0..robot.n_joints() {
                if self.t.backlash[j] == Some(p) {
                    out.push((k, TermCol::Backlash(j)));
                }
                for &(h, s, c) in &self.t.harmonics[j] {
                    if s == p {
                        out.push((k, TermCol::Sin(j, h as f64)));
                    } else if c == p {
                        out.push((k, TermCol::Cos(j, h as f64)));
                    }
                }
                let has = self.t.backlash[j].is_some() || !self.t.harmonics[j].is_empty();
                if has
                    && robot
                        .links()
                        .iter()
                        .any(|l| l.joint == Some(j) && l.gain == Some(p))
                {
                    out.push((k, TermCol::Gain(j)));
                }
            }
        }
        out
    }
}
