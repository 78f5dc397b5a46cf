//! Known target points (the datum balls of a ball-probing device) and unknown fixed points (a sphere held in a socket).

use super::base::{model_accessors, serial_model_methods, Base};
use super::chain::{put, tcp, Chain};
use super::chunks::Configs;
use crate::error::{check_finite, data, data_at, shape, Result};
use crate::model::{check_call, check_normal_call, BlockKind, Model};
use faer::reborrow::ReborrowMut;
use faer::MatMut;
use kinecal_kinematics::{JacobianKind, Parameter, Robot, Unit};

/// Known target points (the datum balls of the TriCal ball-probing device): each configuration names a target whose
/// world coordinates are given, and the TCP must coincide with it; residual `target_xyz − FK(q)`, 3 rows (m).
///
/// The target coordinates are model parameters `target.<name>.x/y/z`, held fixed by default. Marking them for
/// identification ([`TargetModel::with_unknown_targets`]) turns the model into the "fixed unknown point" (sphere in a
/// socket) measurement: the TCP is brought to the same unknown point in several configurations and the point is
/// identified with the robot.
#[derive(Clone, Debug)]
pub struct TargetModel {
    base: Base,
    targets: Vec<usize>,
    n_targets: usize,
}

impl TargetModel {
    /// A target model: joints (`n × J`), the target index of each configuration (0-based, `n`), and the target
    /// coordinates (`k × 3`, m, world frame); targets are named `1`, `2`, … (parameters `target.1.x`, …).
    ///
    /// # Errors
    /// Shape and finiteness errors; [`crate::IdentifyError::InvalidData`] naming the row of an unknown target.
    pub fn new(
        robot: &Robot,
        joints: &[f64],
        targets: &[usize],
        target_xyz: &[f64],
    ) -> Result<Self> {
        let k = target_xyz.len() / 3;
        let names: Vec<String> = (1..=k).map(|t| t.to_string()).collect();
        Self::with_names(robot, joints, targets, target_xyz, &names)
    }

    /// [`TargetModel::new`] with a name per target (the user's names, e.g. `ball1`): parameters
    /// `target.<name>.x/y/z`.
    ///
    /// # Errors
    /// As [`TargetModel::new`]; [`crate::IdentifyError::InvalidData`] for a missing, empty or repeated name.
    pub fn with_names(
        robot: &Robot,
        joints: &[f64],
        targets: &[usize],
        target_xyz: &[f64],
        names: &[impl AsRef<str>],
    ) -> Result<Self> {
        let chain = Chain::new(robot, joints)?;
        if targets.len() != chain.n {
            return Err(shape(
                "targets",
                format!("length {} (one target index per configuration)", chain.n),
                targets.len().to_string(),
            ));
        }
        if target_xyz.is_empty() || !target_xyz.len().is_multiple_of(3) {
            return Err(shape(
                "target_xyz",
                "a non-empty k × 3 array (metres)",
                format!("{} values", target_xyz.len()),
            ));
        }
        check_finite("target_xyz", target_xyz, 3)?;
        let k = target_xyz.len() / 3;
        if names.len() != k {
            return Err(shape(
                "target_names",
                format!("{k} names (one per target)"),
                names.len().to_string(),
            ));
        }
        for (i, n) in names.iter().enumerate() {
            let n = n.as_ref();
            if n.is_empty() || names[..i].iter().any(|m| m.as_ref() == n) {
                return Err(data(
                    "target_names",
                    format!(
                        "target names must be non-empty and distinct, got {n:?} twice or empty"
                    ),
                ));
            }
        }
        if let Some(i) = targets.iter().position(|&t| t >= k) {
            return Err(data_at(
                "targets",
                i,
                format!(
                    "names target {} but only {k} targets are given (indices are 0-based)",
                    targets[i]
                ),
            ));
        }
        let mut extra = Vec::with_capacity(3 * k);
        for (t, name) in names.iter().enumerate() {
            for (c, axis) in ["x", "y", "z"].iter().enumerate() {
                let v = target_xyz[3 * t + c];
                extra.push(Parameter {
                    name: format!("target.{}.{axis}", name.as_ref()),
                    unit: Unit::Metre,
                    nominal: v,
                    value: v,
                    identify: false,
                });
            }
        }
        let n = chain.n;
        Ok(TargetModel {
            base: Base::new(chain, BlockKind::Position, n, extra)?,
            targets: crate::alloc::copy("target indices", targets)?,
            n_targets: k,
        })
    }

    /// The same model with the target coordinates marked for identification (unknown fixed points).
    pub fn with_unknown_targets(mut self) -> Self {
        let np = self.base.chain.np;
        for p in self.base.params[np..].iter_mut() {
            p.identify = true;
        }
        self
    }

    /// Number of targets.
    pub fn n_targets(&self) -> usize {
        self.n_targets
    }
}

serial_model_methods!(TargetModel);

impl Model for TargetModel {
    model_accessors!();

    fn residuals(&self, x: &[f64], r: &mut [f64]) -> Result<()> {
        check_call(self, x, r, None)?;
        let np = self.base.chain.np;
        let targets = &self.targets;
        self.base.chain.chunked_residuals(
            x,
            Configs::Identity,
            false,
            |i, p, out| {
                for c in 0..3 {
                    out[c] = x[np + 3 * targets[i] + c] - p[c];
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
        let np = chain.np;
        let split = chain.split_free(free);
        let (j, poses) = chain.jacobian(x, &split.robot, JacobianKind::Position)?;
        for (i, &t) in self.targets.iter().enumerate() {
            let p = tcp(&poses, i);
            for c in 0..3 {
                r[3 * i + c] = x[np + 3 * t + c] - p[c];
            }
        }
        put(&j, split.robot.len(), &split.robot_at, &mut jac);
        for (k, c) in split.extra {
            let (t, axis) = ((k - np) / 3, (k - np) % 3);
            let mut col = jac.rb_mut().col_mut(c);
            col.fill(0.0);
            for (i, &ti) in self.targets.iter().enumerate() {
                if ti == t {
                    // r = target − FK, so J = −∂r/∂target = −1 on the matching coordinate.
                    col[3 * i + axis] = -1.0;
                }
            }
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
        let chain = &self.base.chain;
        let np = chain.np;
        let targets = &self.targets;
        if free.iter().any(|&k| k >= np) || !chain.fused(x, free) {
            // Joint-error terms or unknown target coordinates: the joint-error Jacobian chunk by chunk, and the
            // target columns (−1 on the coordinate of the configuration's target).
            let split = chain.split_free(free);
            let (mc, k) = (split.robot.len(), free.len());
            return chain.chunked_normal_equations(
                x,
                &split.robot,
                k,
                JacobianKind::Position,
                Configs::Identity,
                |i, jac, pose, out| {
                    let t = targets[i];
                    for d in 0..3 {
                        for (col, &at) in split.robot_at.iter().enumerate() {
                            out.set(d, at, jac[d * mc + col]);
                        }
                        out.set(d, k, x[np + 3 * t + d] - pose[4 * d + 3]);
                    }
                    for &(q, at) in &split.extra {
                        let (tq, axis) = ((q - np) / 3, (q - np) % 3);
                        if tq == t {
                            out.set(axis, at, -1.0);
                        }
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
            |i, d| x[np + 3 * targets[i] + d],
            row_weights,
            r,
            gram,
        )
    }
}
