//! TCP positions measured in the world frame (a laser tracker, a CMM).

use super::base::{model_accessors, serial_model_methods, Base};
use super::chain::{put, tcp, Chain};
use super::check_points;
use super::chunks::Configs;
use crate::error::Result;
use crate::model::{check_call, check_normal_call, BlockKind, Model};
use faer::reborrow::ReborrowMut;
use faer::MatMut;
use kinecal_kinematics::{JacobianKind, Robot};

/// TCP positions measured in the world frame: residual `p_measured − FK(q)` per configuration (3 rows, m).
///
/// # Example
/// ```
/// use kinecal_identify::measure::PositionModel;
/// use kinecal_identify::Model;
/// let robot = kinecal_kinematics::builtin::load("kuka_kr15_2").unwrap();
/// let q = [0.0, -1.5707963267948966, 0.0, 0.0, 0.0, 0.0];
/// let p = kinecal_kinematics::eval::fk(&robot, &q).unwrap().translation.vector;
/// let model = PositionModel::new(&robot, &q, &[p.x, p.y, p.z]).unwrap();
/// let mut r = [1.0; 3];
/// model.residuals(&robot.values(), &mut r).unwrap();
/// assert!(r.iter().all(|v| v.abs() < 1e-15));
/// ```
#[derive(Clone, Debug)]
pub struct PositionModel {
    base: Base,
    measured: Vec<f64>,
}

impl PositionModel {
    /// A position model from joints (`n × J`) and measured TCP positions (`n × 3`, m, world frame).
    ///
    /// # Errors
    /// Shape and finiteness errors naming `joints` or `measured`.
    pub fn new(robot: &Robot, joints: &[f64], measured: &[f64]) -> Result<Self> {
        let chain = Chain::new(robot, joints)?;
        check_points("measured", measured, chain.n)?;
        let n = chain.n;
        Ok(PositionModel {
            base: Base::new(chain, BlockKind::Position, n, Vec::new())?,
            measured: crate::alloc::copy("measured positions", measured)?,
        })
    }
}

serial_model_methods!(PositionModel);

impl Model for PositionModel {
    model_accessors!();

    fn residuals(&self, x: &[f64], r: &mut [f64]) -> Result<()> {
        check_call(self, x, r, None)?;
        let meas = &self.measured;
        self.base.chain.chunked_residuals(
            x,
            Configs::Identity,
            false,
            |k, p, out| {
                for d in 0..3 {
                    out[d] = meas[3 * k + d] - p[d];
                }
            },
            r,
        )
    }

    fn jacobian(
        &self,
        x: &[f64],
        free: &[usize],
        r: &mut [f64],
        mut jac: MatMut<'_, f64>,
    ) -> Result<()> {
        check_call(self, x, r, Some((free, jac.nrows(), jac.ncols())))?;
        let chain = &self.base.chain;
        let split = chain.split_free(free);
        let (j, poses) = chain.jacobian(x, &split.robot, JacobianKind::Position)?;
        for i in 0..chain.n {
            let t = tcp(&poses, i);
            for k in 0..3 {
                r[3 * i + k] = self.measured[3 * i + k] - t[k];
            }
        }
        put(&j, split.robot.len(), &split.robot_at, &mut jac);
        for (_, c) in split.extra {
            jac.rb_mut().col_mut(c).fill(0.0);
        }
        Ok(())
    }

    fn normal_equations(
        &self,
        x: &[f64],
        free: &[usize],
        row_weights: Option<&[f64]>,
        r: &mut [f64],
        gram: MatMut<'_, f64>,
    ) -> Result<()> {
        check_normal_call(self, x, free, row_weights, r, &gram)?;
        let meas = &self.measured;
        if !self.base.chain.fused(x, free) {
            // Joint-error terms (compliance): the joint-error Jacobian, chunk by chunk.
            let k = free.len();
            return self.base.chain.chunked_normal_equations(
                x,
                free,
                k,
                JacobianKind::Position,
                Configs::Identity,
                |i, jac, pose, out| {
                    for d in 0..3 {
                        for c in 0..k {
                            out.set(d, c, jac[d * k + c]);
                        }
                        out.set(d, k, meas[3 * i + d] - pose[4 * d + 3]);
                    }
                },
                row_weights,
                r,
                gram,
            );
        }
        self.base.chain.position_normal_equations(
            x,
            free,
            |i, d| meas[3 * i + d],
            row_weights,
            r,
            gram,
        )
    }
}
