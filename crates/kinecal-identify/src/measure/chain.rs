//! The robot and the joint vectors shared by every serial measurement model: forward kinematics and the stacked
//! identification Jacobian at trial parameter values.

use crate::alloc;
use crate::error::{data, shape, Result};
use faer::reborrow::ReborrowMut;
use faer::MatMut;
use kinecal_kinematics::eval::{
    check_directions, check_joints, effective_joints, fk_batch, joint_error_jacobian_batch,
    positions_batch,
};
use kinecal_kinematics::{JacobianKind, Parameter, Program, Robot, Span};

/// The robot and the joint vectors (row-major `n × J`, SI) of a measurement model.
#[derive(Clone, Debug)]
pub(crate) struct Chain {
    pub robot: Robot,
    pub joints: Vec<f64>,
    /// Number of configurations.
    pub n: usize,
    /// Number of robot parameters (they come first in every model's parameter vector).
    pub np: usize,
    /// The approach direction of every joint at every configuration (`n × J`, −1/0/+1), for backlash (`jN.b`).
    pub directions: Option<Vec<f64>>,
}

impl Chain {
    pub fn new(robot: &Robot, joints: &[f64]) -> Result<Chain> {
        let n = check_joints(joints, robot.n_joints())?;
        if n == 0 {
            return Err(data("joints", "at least one configuration is needed"));
        }
        Ok(Chain {
            robot: robot.clone(),
            joints: alloc::copy("joint readings", joints)?,
            n,
            np: robot.parameters().len(),
            directions: None,
        })
    }

    /// Set the approach directions of the configurations (`n × J`, each −1, 0 or +1).
    ///
    /// # Errors
    /// Shape and value errors naming `directions` (row and column of a bad value).
    pub fn set_directions(&mut self, directions: &[f64]) -> Result<()> {
        check_directions(
            "directions",
            directions,
            self.n,
            self.robot.n_joints(),
            false,
        )?;
        self.directions = Some(alloc::copy("approach directions", directions)?);
        Ok(())
    }

    /// The robot's parameters (the start of every serial model's parameter table).
    pub fn params(&self) -> Vec<Parameter> {
        self.robot.parameters().to_vec()
    }

    /// The robot's part of a model parameter vector `x`.
    pub fn robot_values<'x>(&self, x: &'x [f64]) -> Result<&'x [f64]> {
        x.get(..self.np).ok_or_else(|| {
            shape(
                "x",
                format!("at least {} values (the robot's parameters first)", self.np),
                x.len().to_string(),
            )
        })
    }

    /// The robot with the values of `x` (its first `np` entries).
    pub fn robot_at(&self, x: &[f64]) -> Result<Robot> {
        Ok(self.robot.with_values(self.robot_values(x)?)?)
    }

    /// The chain compiled at `x` with Jacobian columns `cols` (robot parameter indices).
    pub fn program(&self, x: &[f64], cols: &[usize]) -> Result<Program> {
        Ok(Program::with_values(
            &self.robot,
            self.robot_values(x)?,
            Span::default(),
            cols,
        )?)
    }

    /// The joint values the geometric kernels see at `x`: the readings, or, for a robot with joint-error terms
    /// (compliance, backlash, periodic errors), the effective readings that include them.
    fn kernel_joints(&self, x: &[f64]) -> Result<std::borrow::Cow<'_, [f64]>> {
        if !self.robot.joint_errors_active(self.robot_values(x)?, &[]) {
            return Ok(std::borrow::Cow::Borrowed(&self.joints));
        }
        let mut q = alloc::zeros("effective joint values", self.joints.len())?;
        effective_joints(
            &self.robot,
            self.robot_values(x)?,
            &self.joints,
            self.directions.as_deref(),
            &mut q,
        )?;
        Ok(std::borrow::Cow::Owned(q))
    }

    /// Whether the fused normal equations (which see only the geometric kernels) are exact at `x` for the free
    /// parameters `free`: no joint-error term is active.
    pub fn fused(&self, x: &[f64], free: &[usize]) -> bool {
        match self.robot_values(x) {
            Ok(v) => !self.robot.joint_errors_active(v, free),
            Err(_) => true,
        }
    }

    /// TCP positions (`n × 3`) at `x`.
    pub fn positions(&self, x: &[f64]) -> Result<Vec<f64>> {
        let prog = self.program(x, &[])?;
        let mut out = alloc::zeros("TCP positions", 3 * self.n)?;
        positions_batch(&prog, &self.kernel_joints(x)?, &mut out)?;
        Ok(out)
    }

    /// TCP frames (`n` row-major 4 × 4) at `x`.
    pub fn frames(&self, x: &[f64]) -> Result<Vec<f64>> {
        let prog = self.program(x, &[])?;
        let mut out = alloc::zeros("TCP poses", 16 * self.n)?;
        fk_batch(&prog, &self.kernel_joints(x)?, &mut out)?;
        Ok(out)
    }

    /// Split `free` into robot columns and model-specific ones.
    pub fn split_free(&self, free: &[usize]) -> FreeSplit {
        let mut s = FreeSplit::default();
        for (c, &k) in free.iter().enumerate() {
            if k < self.np {
                s.robot.push(k);
                s.robot_at.push(c);
            } else {
                s.extra.push((k, c));
            }
        }
        s
    }

    /// Stacked identification Jacobian (row-major `(rows·n) × cols.len()`) and the TCP frames at `x`.
    pub fn jacobian(
        &self,
        x: &[f64],
        cols: &[usize],
        kind: JacobianKind,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let prog = self.program(x, cols)?;
        let mut jac = alloc::zeros(
            "the stacked Jacobian",
            (kind.rows() * self.n).saturating_mul(cols.len()),
        )?;
        let mut poses = alloc::zeros("TCP poses", 16 * self.n)?;
        joint_error_jacobian_batch(
            &prog,
            &self.robot,
            self.robot_values(x)?,
            cols,
            &self.joints,
            self.directions.as_deref(),
            kind,
            &mut jac,
            Some(&mut poses),
        )?;
        Ok((jac, poses))
    }
}

/// The free parameters of a model split into the robot's and the model's own.
#[derive(Default)]
pub(crate) struct FreeSplit {
    /// Robot parameter indices.
    pub robot: Vec<usize>,
    /// Their Jacobian columns.
    pub robot_at: Vec<usize>,
    /// (model parameter index, Jacobian column) of the model's own parameters.
    pub extra: Vec<(usize, usize)>,
}

/// The TCP position of pose `i` of row-major 4 × 4 poses.
pub(crate) fn tcp(poses: &[f64], i: usize) -> [f64; 3] {
    let p = &poses[16 * i..16 * i + 16];
    [p[3], p[7], p[11]]
}

/// Copy a row-major `rows × src_cols` array `src` into `jac`, column `k` of `src` going to column `at[k]`; blocked
/// over rows so both sides stay in cache.
pub(crate) fn put(src: &[f64], src_cols: usize, at: &[usize], jac: &mut MatMut<'_, f64>) {
    let rows = src.len().checked_div(src_cols).unwrap_or(0);
    const B: usize = 128;
    let mut r0 = 0;
    while r0 < rows {
        let r1 = (r0 + B).min(rows);
        for (k, &c) in at.iter().enumerate() {
            let mut col = jac.rb_mut().col_mut(c);
            match col.rb_mut().try_as_col_major_mut() {
                Some(col) => {
                    let dst = &mut col.as_slice_mut()[r0..r1];
                    for (i, d) in dst.iter_mut().enumerate() {
                        *d = src[(r0 + i) * src_cols + k];
                    }
                }
                None => {
                    for i in r0..r1 {
                        col[i] = src[i * src_cols + k];
                    }
                }
            }
        }
        r0 = r1;
    }
}
