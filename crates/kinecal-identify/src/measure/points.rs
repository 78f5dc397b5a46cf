//! Several measured points per pose: laser-tracker practice mounts two to four reflectors (SMRs) on the tool and
//! measures each in every pose, or in some poses only. One chain evaluation per configuration serves all its points:
//! a point at offset `o` in the end frame (the TCP frame, or the flange without a tool) is at `P = R·o + t`, and its
//! identification Jacobian follows from the end frame's pose Jacobian as `∂P = ∂t + ∂ω × (P − t)`.

#![allow(non_snake_case)]

use super::base::{model_accessors, serial_model_methods, Base};
use super::chain::Chain;
use super::chunks::Configs;
use crate::alloc;
use crate::error::{check_finite, data, data_at, shape, Result};
use crate::model::{check_call, check_normal_call, BlockKind, Model};
use faer::MatMut;
use kinecal_kinematics::{JacobianKind, Parameter, Robot, Unit};

/// Points measured on the end frame in the world frame: row `k` measures point `point[k]` at configuration
/// `config[k]`; residual `measured − (R(q)·o_p + t(q))`, 3 rows (m) per measurement.
///
/// The point offsets `o_p` (in the end frame: the TCP frame of the robot's tool, or the flange without one) are
/// model parameters `point.<name>.x/y/z`, fixed by default; [`PointsModel::with_unknown_points`] marks them for
/// identification (an SMR whose position on the tool is not known).
#[derive(Clone, Debug)]
pub struct PointsModel {
    base: Base,
    config: Vec<usize>,
    point: Vec<usize>,
    measured: Vec<f64>,
    n_points: usize,
}

impl PointsModel {
    /// A model of measurements `measured` (`m × 3`, m, world frame) of points `point` (`m`, indices into `names`)
    /// at configurations `config` (`m`, indices into the rows of `joints`, `n × J`); `offsets` (`k × 3`, m) are the
    /// starting offsets of the `k` points in the end frame, `names` their names.
    ///
    /// # Errors
    /// Shape and finiteness errors; [`crate::IdentifyError::InvalidData`] naming the row of an index out of range, a
    /// configuration no measurement uses, or bad names.
    pub fn new(
        robot: &Robot,
        joints: &[f64],
        config: &[usize],
        point: &[usize],
        measured: &[f64],
        offsets: &[f64],
        names: &[impl AsRef<str>],
    ) -> Result<Self> {
        let chain = Chain::new(robot, joints)?;
        let m = config.len();
        if point.len() != m || measured.len() != 3 * m {
            return Err(shape(
                "measured",
                format!("{m} rows: a configuration index, a point index and 3 coordinates each"),
                format!(
                    "{} point indices and {} values",
                    point.len(),
                    measured.len()
                ),
            ));
        }
        if m == 0 {
            return Err(data("measured", "at least one measured point is needed"));
        }
        check_finite("measured", measured, 3)?;
        let k = names.len();
        if offsets.len() != 3 * k || k == 0 {
            return Err(shape(
                "offsets",
                format!("{k} × 3 values (one offset per named point)"),
                offsets.len().to_string(),
            ));
        }
        check_finite("offsets", offsets, 3)?;
        for (i, n) in names.iter().enumerate() {
            let n = n.as_ref();
            if n.is_empty() || names[..i].iter().any(|o| o.as_ref() == n) {
                return Err(data(
                    "point_names",
                    format!("point names must be non-empty and distinct, got {n:?}"),
                ));
            }
        }
        if let Some(r) = config.iter().position(|&c| c >= chain.n) {
            return Err(data_at(
                "config",
                r,
                format!("configuration {} of {} given", config[r], chain.n),
            ));
        }
        if let Some(r) = point.iter().position(|&p| p >= k) {
            return Err(data_at(
                "point",
                r,
                format!("point {} but only {k} points are named", point[r]),
            ));
        }
        let mut used = alloc::filled("configurations", false, chain.n)?;
        for &c in config {
            used[c] = true;
        }
        if let Some(c) = used.iter().position(|u| !u) {
            return Err(data(
                "config",
                format!("configuration {c} has no measured point"),
            ));
        }
        let mut extra = Vec::with_capacity(3 * k);
        for (p, name) in names.iter().enumerate() {
            for (c, axis) in ["x", "y", "z"].iter().enumerate() {
                extra.push(Parameter {
                    name: format!("point.{}.{axis}", name.as_ref()),
                    unit: Unit::Metre,
                    nominal: offsets[3 * p + c],
                    value: offsets[3 * p + c],
                    identify: false,
                });
            }
        }
        Ok(PointsModel {
            base: Base::new(chain, BlockKind::Position, m, extra)?,
            config: alloc::copy("configuration indices", config)?,
            point: alloc::copy("point indices", point)?,
            measured: alloc::copy("measured points", measured)?,
            n_points: k,
        })
    }

    /// The same model with the point offsets marked for identification.
    pub fn with_unknown_points(mut self) -> Self {
        let np = self.base.chain.np;
        for p in self.base.params[np..].iter_mut() {
            p.identify = true;
        }
        self
    }

    /// Number of named points.
    pub fn n_points(&self) -> usize {
        self.n_points
    }

    /// The end frames at `x` (row-major 4 × 4 per configuration) and the predicted position of every measurement.
    fn predict(&self, poses: &[f64], x: &[f64], r: &mut [f64]) {
        let np = self.base.chain.np;
        for (k, (&c, &p)) in self.config.iter().zip(&self.point).enumerate() {
            let f = &poses[16 * c..16 * c + 16];
            let o = &x[np + 3 * p..np + 3 * p + 3];
            for i in 0..3 {
                let v = f[4 * i] * o[0] + f[4 * i + 1] * o[1] + f[4 * i + 2] * o[2] + f[4 * i + 3];
                r[3 * k + i] = self.measured[3 * k + i] - v;
            }
        }
    }
}

serial_model_methods!(PointsModel);

impl Model for PointsModel {
    model_accessors!();

    fn residuals(&self, x: &[f64], r: &mut [f64]) -> Result<()> {
        check_call(self, x, r, None)?;
        let np = self.base.chain.np;
        let (point, measured) = (&self.point, &self.measured);
        self.base.chain.chunked_residuals(
            x,
            Configs::Of(&self.config),
            true,
            |k, f, out| {
                let o = &x[np + 3 * point[k]..np + 3 * point[k] + 3];
                for i in 0..3 {
                    let v =
                        f[4 * i] * o[0] + f[4 * i + 1] * o[1] + f[4 * i + 2] * o[2] + f[4 * i + 3];
                    out[i] = measured[3 * k + i] - v;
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
        let mc = split.robot.len();
        let (j, poses) = chain.jacobian(x, &split.robot, JacobianKind::Pose)?;
        self.predict(&poses, x, r);
        for (k, (&c, &p)) in self.config.iter().zip(&self.point).enumerate() {
            let f = &poses[16 * c..16 * c + 16];
            let o = &x[np + 3 * p..np + 3 * p + 3];
            // d = P − t = R·o, in the world frame
            let d: [f64; 3] = std::array::from_fn(|i| {
                f[4 * i] * o[0] + f[4 * i + 1] * o[1] + f[4 * i + 2] * o[2]
            });
            let blk = &j[6 * c * mc..6 * (c + 1) * mc];
            for (col, &at) in split.robot_at.iter().enumerate() {
                let c = point_column(blk, mc, col, &d);
                for i in 0..3 {
                    jac[(3 * k + i, at)] = c[i];
                }
            }
            for &(q, at) in &split.extra {
                let (pp, axis) = ((q - np) / 3, (q - np) % 3);
                for i in 0..3 {
                    // ∂P/∂o = R (column `axis`) for this row's point, 0 for the others
                    jac[(3 * k + i, at)] = if pp == p { f[4 * i + axis] } else { 0.0 };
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
        let split = chain.split_free(free);
        let (mc, k) = (split.robot.len(), free.len());
        let (point, measured) = (&self.point, &self.measured);
        // The robot columns are the first `mc` of `free` (the usual order): each row is written whole, column by
        // column from the kernel's rows (contiguous, vectorised), else entry by entry.
        let prefix = split.robot_at.iter().enumerate().all(|(i, &c)| i == c);
        // The end frame's pose Jacobian once per configuration (a run of measurements at one pose), each point's
        // rows from it as in `jacobian`.
        chain.chunked_normal_equations(
            x,
            &split.robot,
            k,
            JacobianKind::Pose,
            Configs::Of(&self.config),
            |kk, blk, f, out| {
                let p = point[kk];
                let o = &x[np + 3 * p..np + 3 * p + 3];
                let d: [f64; 3] = std::array::from_fn(|i| {
                    f[4 * i] * o[0] + f[4 * i + 1] * o[1] + f[4 * i + 2] * o[2]
                });
                if prefix {
                    // Row i: the position row plus (ω × d)ᵢ = ω_{i+1} d_{i+2} − ω_{i+2} d_{i+1}.
                    for i in 0..3 {
                        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
                        let (p, w1, w2) = (
                            &blk[i * mc..(i + 1) * mc],
                            &blk[(3 + i1) * mc..(4 + i1) * mc],
                            &blk[(3 + i2) * mc..(4 + i2) * mc],
                        );
                        let row = &mut out.row(i)[..mc];
                        for (((o, &pv), &a), &b) in row.iter_mut().zip(p).zip(w1).zip(w2) {
                            *o = pv + (a * d[i2] - b * d[i1]);
                        }
                    }
                } else {
                    for (col, &at) in split.robot_at.iter().enumerate() {
                        let c = point_column(blk, mc, col, &d);
                        for (i, v) in c.into_iter().enumerate() {
                            out.set(i, at, v);
                        }
                    }
                }
                for &(q, at) in &split.extra {
                    let (pp, axis) = ((q - np) / 3, (q - np) % 3);
                    if pp == p {
                        for i in 0..3 {
                            out.set(i, at, f[4 * i + axis]);
                        }
                    }
                }
                for i in 0..3 {
                    out.set(i, k, measured[3 * kk + i] - (d[i] + f[4 * i + 3]));
                }
            },
            row_weights,
            r,
            gram,
        )
    }
}

/// Column `col` of a point's 3 rows from its configuration's pose Jacobian `blk` (row-major `6 × mc`, rows
/// `[∂t; ∂ω]`) and its offset `d = R·o` in the world frame: `∂P = ∂t + ∂ω × d`.
#[inline(always)]
fn point_column(blk: &[f64], mc: usize, col: usize, d: &[f64; 3]) -> [f64; 3] {
    let w = [blk[3 * mc + col], blk[4 * mc + col], blk[5 * mc + col]];
    let cross = [
        w[1] * d[2] - w[2] * d[1],
        w[2] * d[0] - w[0] * d[2],
        w[0] * d[1] - w[1] * d[0],
    ];
    std::array::from_fn(|i| blk[i * mc + col] + cross[i])
}
