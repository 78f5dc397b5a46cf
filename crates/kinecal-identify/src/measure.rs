//! Measurement models of a serial robot, built on `kinecal-kinematics`: TCP position, full pose, relative
//! displacements between poses (seed 000) and known target points (seed 004's datum balls).
//!
//! Every model's parameters are the robot's parameters (names, units, nominal and current values, identify flags from
//! the [`Robot`]) followed by any parameters the model adds itself. Predictions are the TCP of the world ← TCP chain
//! ([`Span::default`]): if the robot's `base.*` parameters are marked for identification they play the role of the
//! unknown measuring frame. Joint arrays are row-major `n × J` in SI units; measured points are row-major `n × 3` in
//! metres.

#![allow(non_snake_case)]

use crate::error::{check_finite, data, shape, Result};
use crate::model::{check_call, check_free, check_gram_call, BlockKind, Model, ParamInfo};
use faer::{Accum, Mat, MatMut, Par};
use kinecal_kinematics::eval::{
    check_joints, fk_batch, identification_jacobian_batch, identification_jacobian_blocked,
    positions_batch, rotation_error,
};
use kinecal_kinematics::{JacobianKind, Program, Robot, Span, Unit};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// The robot and the joint vectors shared by every serial measurement model.
#[derive(Clone, Debug)]
struct Chain {
    robot: Robot,
    joints: Vec<f64>,
    n: usize,
    np: usize,
}

impl Chain {
    fn new(robot: &Robot, joints: &[f64]) -> Result<Chain> {
        let n = check_joints(joints, robot.n_joints())?;
        if n == 0 {
            return Err(data("joints", "at least one configuration is needed"));
        }
        Ok(Chain {
            robot: robot.clone(),
            joints: joints.to_vec(),
            n,
            np: robot.parameters().len(),
        })
    }

    fn params(&self) -> Vec<ParamInfo> {
        self.robot
            .parameters()
            .iter()
            .map(ParamInfo::from)
            .collect()
    }

    fn robot_at(&self, x: &[f64]) -> Result<Robot> {
        Ok(self.robot.with_values(&x[..self.np])?)
    }

    /// The chain compiled at `x` with Jacobian columns `cols`.
    fn program(&self, x: &[f64], cols: &[usize]) -> Result<Program> {
        Ok(Program::with_values(
            &self.robot,
            &x[..self.np],
            Span::default(),
            cols,
        )?)
    }

    /// TCP positions (`n × 3`) at `x`.
    fn positions(&self, x: &[f64]) -> Result<Vec<f64>> {
        let prog = self.program(x, &[])?;
        let mut out = vec![0.0; 3 * self.n];
        positions_batch(&prog, &self.joints, &mut out)?;
        Ok(out)
    }

    /// TCP frames (`n` row-major 4 × 4) at `x`.
    fn frames(&self, x: &[f64]) -> Result<Vec<f64>> {
        let prog = self.program(x, &[])?;
        let mut out = vec![0.0; 16 * self.n];
        fk_batch(&prog, &self.joints, &mut out)?;
        Ok(out)
    }

    /// Split `free` into robot columns and model-specific columns: returns (robot parameter indices, their jac
    /// columns, (extra parameter index, jac column)).
    fn split_free(&self, free: &[usize]) -> (Vec<usize>, Vec<usize>, Vec<(usize, usize)>) {
        let mut cols = Vec::new();
        let mut at = Vec::new();
        let mut extra = Vec::new();
        for (c, &k) in free.iter().enumerate() {
            if k < self.np {
                cols.push(k);
                at.push(c);
            } else {
                extra.push((k, c));
            }
        }
        (cols, at, extra)
    }

    /// Stacked identification Jacobian (row-major `(rows·n) × cols.len()`) and the TCP frames at `x`.
    fn jacobian(
        &self,
        x: &[f64],
        cols: &[usize],
        kind: JacobianKind,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let prog = self.program(x, cols)?;
        let mut jac = vec![0.0; kind.rows() * self.n * cols.len()];
        let mut poses = vec![0.0; 16 * self.n];
        identification_jacobian_batch(&prog, &self.joints, kind, &mut jac, Some(&mut poses))?;
        Ok((jac, poses))
    }
}

/// Configurations per Jacobian chunk of the fused normal equations: the chunk's `[W J | W r]` (384 × 27 for 26
/// columns, 83 kB) stays in L2 between the kernel writing it and the Gram product reading it.
const GRAM_CHUNK: usize = 128;
/// Chunks per parallel task; the partition into tasks is fixed, and their Gram matrices are summed in order, so the
/// result does not depend on the number of threads.
const GRAM_TASK_CHUNKS: usize = 8;

thread_local! {
    /// Per-thread chunk buffer of [`Chain::position_normal_equations`].
    static CHUNK_BUFFER: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl Chain {
    /// Fused normal equations of a TCP-position model: residual row `3i + k` is `target(i, k) − p_k(q_i)`.
    /// Evaluates the column-blocked Jacobian chunk by chunk, weights it and accumulates `[WJ | Wr]ᵀ[WJ | Wr]`
    /// without storing `J`; tasks of [`GRAM_TASK_CHUNKS`] chunks run in parallel (rayon).
    fn position_normal_equations(
        &self,
        x: &[f64],
        cols: &[usize],
        target: impl Fn(usize, usize) -> f64 + Sync,
        row_weights: Option<&[f64]>,
        r: &mut [f64],
        mut gram: MatMut<'_, f64>,
    ) -> Result<()> {
        let prog = self.program(x, cols)?;
        let nj = self.robot.n_joints();
        let k = cols.len();
        let task_len = GRAM_CHUNK * GRAM_TASK_CHUNKS;
        // Chunk buffer `[W J | W r]`, column-major with leading dimension `ld`; rows in the kernel's blocked order
        // (all x components of the chunk, then y, then z).
        let ld = 3 * GRAM_CHUNK.min(self.n);
        let task = |t: usize, rt: &mut [f64]| -> Result<Mat<f64>> {
            let i0 = t * task_len;
            let nt = rt.len() / 3;
            let mut g = Mat::<f64>::zeros(k + 1, k + 1);
            // The chunk buffer is reused between calls on the same thread (it is fully written before it is read).
            let mut a = CHUNK_BUFFER.with(|b| std::mem::take(&mut *b.borrow_mut()));
            a.resize(ld * (k + 1), 0.0);
            let mut pos = vec![0.0; ld];
            let mut wb = vec![0.0; if row_weights.is_some() { ld } else { 0 }];
            let mut c0 = 0;
            while c0 < nt {
                let len = (ld / 3).min(nt - c0);
                let rows = 3 * len;
                let first = i0 + c0;
                let q = &self.joints[first * nj..(first + len) * nj];
                identification_jacobian_blocked(
                    &prog,
                    q,
                    JacobianKind::Position,
                    &mut a,
                    ld,
                    Some(&mut pos[..rows]),
                )?;
                let (ja, ra) = a.split_at_mut(k * ld);
                for i in 0..len {
                    for d in 0..3 {
                        let v = target(first + i, d) - pos[d * len + i];
                        rt[3 * (c0 + i) + d] = v;
                        ra[d * len + i] = v;
                    }
                }
                if let Some(w) = row_weights {
                    // The chunk's weights in the blocked row order, then contiguous column products.
                    let wt = &w[3 * first..3 * (first + len)];
                    for i in 0..len {
                        for d in 0..3 {
                            wb[d * len + i] = wt[3 * i + d];
                        }
                    }
                    for col in ja.chunks_exact_mut(ld).chain(std::iter::once(&mut ra[..])) {
                        for (v, wi) in col[..rows].iter_mut().zip(&wb[..rows]) {
                            *v *= wi;
                        }
                    }
                }
                let av = faer::MatRef::from_column_major_slice_with_stride(
                    &a[..(k * ld + rows)],
                    rows,
                    k + 1,
                    ld,
                );
                faer::linalg::matmul::matmul(
                    g.as_mut(),
                    Accum::Add,
                    av.transpose(),
                    av,
                    1.0,
                    Par::Seq,
                );
                c0 += len;
            }
            CHUNK_BUFFER.with(|b| *b.borrow_mut() = a);
            Ok(g)
        };
        let n_tasks = self.n.div_ceil(task_len);
        let parts: Vec<Result<Mat<f64>>> = if n_tasks <= 1 {
            vec![task(0, r)]
        } else {
            r.par_chunks_mut(3 * task_len)
                .enumerate()
                .map(|(t, rt)| task(t, rt))
                .collect()
        };
        gram.fill(0.0);
        for p in parts {
            let p = p?;
            for j in 0..=k {
                for i in 0..=k {
                    gram[(i, j)] += p[(i, j)];
                }
            }
        }
        Ok(())
    }
}

fn tcp(poses: &[f64], i: usize) -> [f64; 3] {
    let p = &poses[16 * i..16 * i + 16];
    [p[3], p[7], p[11]]
}

fn rot(pose: &[f64]) -> Matrix3<f64> {
    Matrix3::new(
        pose[0], pose[1], pose[2], pose[4], pose[5], pose[6], pose[8], pose[9], pose[10],
    )
}

fn check_points(what: &str, v: &[f64], n: usize) -> Result<()> {
    if v.len() != 3 * n {
        return Err(shape(
            what,
            format!("length 3·{n} (n × 3, metres)"),
            v.len().to_string(),
        ));
    }
    check_finite(what, v, 3)
}

fn per_row_sigmas(m: usize, sigmas: Vec<f64>) -> Result<Vec<f64>> {
    if sigmas.len() != m {
        return Err(shape(
            "sigmas",
            format!("length {m}"),
            sigmas.len().to_string(),
        ));
    }
    if let Some(i) = sigmas.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(data(
            "sigmas",
            format!(
                "σ must be positive and finite, got {} at row {}",
                sigmas[i],
                i + 1
            ),
        ));
    }
    Ok(sigmas)
}

fn check_sigma(what: &str, s: f64) -> Result<f64> {
    if s.is_finite() && s > 0.0 {
        Ok(s)
    } else {
        Err(data(
            what,
            format!("σ must be positive and finite, got {s}"),
        ))
    }
}

/// Copy a row-major `rows × src_cols` array `src` into `jac`, column `k` of `src` going to column `at[k]`; blocked
/// over rows so both sides stay in cache.
fn put(src: &[f64], src_cols: usize, at: &[usize], jac: &mut MatMut<'_, f64>) {
    let rows = src.len().checked_div(src_cols).unwrap_or(0);
    const B: usize = 128;
    let mut r0 = 0;
    while r0 < rows {
        let r1 = (r0 + B).min(rows);
        for (k, &c) in at.iter().enumerate() {
            let col = jac.rb_mut().col_mut(c);
            match col.try_as_col_major_mut() {
                Some(col) => {
                    let dst = &mut col.as_slice_mut()[r0..r1];
                    for (i, d) in dst.iter_mut().enumerate() {
                        *d = src[(r0 + i) * src_cols + k];
                    }
                }
                None => {
                    let mut col = jac.rb_mut().col_mut(c);
                    for i in r0..r1 {
                        col[i] = src[i * src_cols + k];
                    }
                }
            }
        }
        r0 = r1;
    }
}

use faer::reborrow::ReborrowMut;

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
    chain: Chain,
    measured: Vec<f64>,
    params: Vec<ParamInfo>,
    blocks: Vec<BlockKind>,
    sigmas: Option<Vec<f64>>,
}

impl PositionModel {
    /// A position model from joints (`n × J`) and measured TCP positions (`n × 3`, m, world frame).
    ///
    /// # Errors
    /// Shape and finiteness errors naming `joints` or `measured`.
    pub fn new(robot: &Robot, joints: &[f64], measured: &[f64]) -> Result<Self> {
        let chain = Chain::new(robot, joints)?;
        check_points("measured", measured, chain.n)?;
        Ok(PositionModel {
            params: chain.params(),
            blocks: vec![BlockKind::Position; chain.n],
            measured: measured.to_vec(),
            chain,
            sigmas: None,
        })
    }

    /// The same model with one measurement standard deviation (m) for every coordinate.
    ///
    /// # Errors
    /// [`crate::IdentifyError::InvalidData`] for a non-positive or non-finite σ.
    pub fn with_sigma(mut self, sigma: f64) -> Result<Self> {
        let s = check_sigma("sigma", sigma)?;
        self.sigmas = Some(vec![s; 3 * self.chain.n]);
        Ok(self)
    }

    /// The same model with one standard deviation per residual row (`3n`, m).
    ///
    /// # Errors
    /// Shape errors, or [`crate::IdentifyError::InvalidData`] for a non-positive σ.
    pub fn with_sigmas(mut self, sigmas: Vec<f64>) -> Result<Self> {
        self.sigmas = Some(per_row_sigmas(3 * self.chain.n, sigmas)?);
        Ok(self)
    }

    /// The robot the model was built from.
    pub fn robot(&self) -> &Robot {
        &self.chain.robot
    }

    /// The robot with the values `x` (e.g. an identification result's `x`).
    ///
    /// # Errors
    /// Kinematics errors for a wrong length or non-finite values.
    pub fn robot_at(&self, x: &[f64]) -> Result<Robot> {
        self.chain.robot_at(x)
    }
}

impl Model for PositionModel {
    fn parameters(&self) -> &[ParamInfo] {
        &self.params
    }
    fn n_residuals(&self) -> usize {
        3 * self.chain.n
    }
    fn blocks(&self) -> &[BlockKind] {
        &self.blocks
    }
    fn sigmas(&self) -> Option<&[f64]> {
        self.sigmas.as_deref()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) -> Result<()> {
        check_call(self, x, r, None)?;
        let p = self.chain.positions(x)?;
        for ((ri, m), pi) in r.iter_mut().zip(&self.measured).zip(&p) {
            *ri = m - pi;
        }
        Ok(())
    }
    fn jacobian(
        &self,
        x: &[f64],
        free: &[usize],
        r: &mut [f64],
        mut jac: MatMut<'_, f64>,
    ) -> Result<()> {
        check_call(self, x, r, Some((free, jac.nrows(), jac.ncols())))?;
        let (cols, at, extra) = self.chain.split_free(free);
        let (j, poses) = self.chain.jacobian(x, &cols, JacobianKind::Position)?;
        for i in 0..self.chain.n {
            let t = tcp(&poses, i);
            for k in 0..3 {
                r[3 * i + k] = self.measured[3 * i + k] - t[k];
            }
        }
        put(&j, cols.len(), &at, &mut jac);
        for (_, c) in extra {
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
        check_call(self, x, r, None)?;
        check_free(free, self.params.len())?;
        check_gram_call(3 * self.chain.n, free.len(), row_weights, &gram)?;
        let meas = &self.measured;
        self.chain
            .position_normal_equations(x, free, |i, d| meas[3 * i + d], row_weights, r, gram)
    }
}

/// The inverse right Jacobian of SO(3) at the rotation vector `w`: `Log(exp(w)·exp(b)) ≈ w + J_r⁻¹(w)·b`.
fn right_jacobian_inv(w: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = w.norm_squared();
    let t = t2.sqrt();
    let W = w.cross_matrix();
    let c = if t < 1e-4 {
        1.0 / 12.0 + t2 / 720.0
    } else {
        1.0 / t2 - (1.0 + t.cos()) / (2.0 * t * t.sin())
    };
    Matrix3::identity() + W * 0.5 + W * W * c
}

/// Full TCP poses measured in the world frame: residual `[p_m − p; Log(R_m·Rᵀ)]` per configuration (6 rows: m, then
/// rad as a world-frame rotation vector).
///
/// The Jacobian of the rotation rows is exact (`J_r⁻¹(ω)·J_ω`, with `J_r` the right Jacobian of SO(3)), not only
/// its small-residual limit. Weight metres against radians with [`PoseModel::with_sigmas`].
#[derive(Clone, Debug)]
pub struct PoseModel {
    chain: Chain,
    measured_t: Vec<[f64; 3]>,
    measured_r: Vec<Matrix3<f64>>,
    params: Vec<ParamInfo>,
    blocks: Vec<BlockKind>,
    sigmas: Option<Vec<f64>>,
}

impl PoseModel {
    /// A pose model from joints (`n × J`) and measured TCP poses (`n` row-major 4 × 4 homogeneous matrices, m).
    ///
    /// # Errors
    /// Shape and finiteness errors; [`crate::IdentifyError::InvalidData`] if a rotation block is not orthonormal
    /// (tolerance 1e-6).
    pub fn new(robot: &Robot, joints: &[f64], measured: &[f64]) -> Result<Self> {
        let chain = Chain::new(robot, joints)?;
        let n = chain.n;
        if measured.len() != 16 * n {
            return Err(shape(
                "measured",
                format!("length 16·{n} (n row-major 4 × 4 poses)"),
                measured.len().to_string(),
            ));
        }
        check_finite("measured", measured, 16)?;
        let mut measured_t = Vec::with_capacity(n);
        let mut measured_r = Vec::with_capacity(n);
        for (i, pose) in measured.chunks_exact(16).enumerate() {
            let r = rot(pose);
            let err = (r.transpose() * r - Matrix3::identity()).abs().max();
            if err > 1e-6 {
                return Err(data(
                    "measured",
                    format!("pose {} has a rotation block that is not orthonormal (‖RᵀR − I‖ = {err:.2e})", i + 1),
                ));
            }
            measured_t.push([pose[3], pose[7], pose[11]]);
            measured_r.push(r);
        }
        Ok(PoseModel {
            params: chain.params(),
            blocks: vec![BlockKind::Pose; n],
            measured_t,
            measured_r,
            chain,
            sigmas: None,
        })
    }

    /// The same model with standard deviations for position (m) and orientation (rad) rows.
    ///
    /// # Errors
    /// [`crate::IdentifyError::InvalidData`] for a non-positive or non-finite σ.
    pub fn with_sigmas(mut self, position: f64, orientation: f64) -> Result<Self> {
        let sp = check_sigma("position sigma", position)?;
        let so = check_sigma("orientation sigma", orientation)?;
        let mut s = Vec::with_capacity(6 * self.chain.n);
        for _ in 0..self.chain.n {
            s.extend_from_slice(&[sp, sp, sp, so, so, so]);
        }
        self.sigmas = Some(s);
        Ok(self)
    }

    /// The same model with one standard deviation per residual row (`6n`: three position rows in m, then three
    /// orientation rows in rad, per configuration).
    ///
    /// # Errors
    /// Shape errors, or [`crate::IdentifyError::InvalidData`] for a non-positive σ.
    pub fn with_row_sigmas(mut self, sigmas: Vec<f64>) -> Result<Self> {
        self.sigmas = Some(per_row_sigmas(6 * self.chain.n, sigmas)?);
        Ok(self)
    }

    /// The robot the model was built from.
    pub fn robot(&self) -> &Robot {
        &self.chain.robot
    }

    /// The robot with the values `x`.
    ///
    /// # Errors
    /// Kinematics errors for a wrong length or non-finite values.
    pub fn robot_at(&self, x: &[f64]) -> Result<Robot> {
        self.chain.robot_at(x)
    }

    fn residual_of(&self, i: usize, pose: &[f64], r: &mut [f64]) -> Vector3<f64> {
        let t = [pose[3], pose[7], pose[11]];
        for k in 0..3 {
            r[6 * i + k] = self.measured_t[i][k] - t[k];
        }
        let w = rotation_error(&rot(pose), &self.measured_r[i]);
        for k in 0..3 {
            r[6 * i + 3 + k] = w[k];
        }
        w
    }
}

impl Model for PoseModel {
    fn parameters(&self) -> &[ParamInfo] {
        &self.params
    }
    fn n_residuals(&self) -> usize {
        6 * self.chain.n
    }
    fn blocks(&self) -> &[BlockKind] {
        &self.blocks
    }
    fn sigmas(&self) -> Option<&[f64]> {
        self.sigmas.as_deref()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) -> Result<()> {
        check_call(self, x, r, None)?;
        let f = self.chain.frames(x)?;
        for i in 0..self.chain.n {
            self.residual_of(i, &f[16 * i..16 * i + 16], r);
        }
        Ok(())
    }
    fn jacobian(
        &self,
        x: &[f64],
        free: &[usize],
        r: &mut [f64],
        mut jac: MatMut<'_, f64>,
    ) -> Result<()> {
        check_call(self, x, r, Some((free, jac.nrows(), jac.ncols())))?;
        let (cols, at, extra) = self.chain.split_free(free);
        let m = cols.len();
        let (mut j, poses) = self.chain.jacobian(x, &cols, JacobianKind::Pose)?;
        for i in 0..self.chain.n {
            let w = self.residual_of(i, &poses[16 * i..16 * i + 16], r);
            let A = right_jacobian_inv(&w);
            let blk = &mut j[6 * i * m..6 * (i + 1) * m];
            for c in 0..m {
                let o = Vector3::new(blk[3 * m + c], blk[4 * m + c], blk[5 * m + c]);
                let t = A * o;
                for k in 0..3 {
                    blk[(3 + k) * m + c] = t[k];
                }
            }
        }
        put(&j, m, &at, &mut jac);
        for (_, c) in extra {
            jac.rb_mut().col_mut(c).fill(0.0);
        }
        Ok(())
    }
}

/// Relative measurements (Hayes, seed 000): the data are displacements `p_j − p_i` between pairs of configurations
/// (consecutive ones by default); residual `d_measured − (FK(q_j) − FK(q_i))`, 3 rows (m) per pair.
///
/// The measuring frame's position cancels out, so translations of the whole chain (e.g. `j1.d`, `base.x/y/z`) are
/// unidentifiable from displacements; the analysis names them.
#[derive(Clone, Debug)]
pub struct DisplacementModel {
    chain: Chain,
    pairs: Vec<(usize, usize)>,
    measured: Vec<f64>,
    params: Vec<ParamInfo>,
    blocks: Vec<BlockKind>,
    sigmas: Option<Vec<f64>>,
}

impl DisplacementModel {
    /// Displacements between consecutive configurations: `displacements` is `(n − 1) × 3`, row k = `p_{k+1} − p_k`.
    ///
    /// # Errors
    /// Shape and finiteness errors; fewer than two configurations.
    pub fn new(robot: &Robot, joints: &[f64], displacements: &[f64]) -> Result<Self> {
        let n = check_joints(joints, robot.n_joints())?;
        let pairs: Vec<(usize, usize)> = (1..n).map(|k| (k - 1, k)).collect();
        Self::with_pairs(robot, joints, &pairs, displacements)
    }

    /// Consecutive displacements computed from measured positions (`n × 3`) in an arbitrary fixed frame.
    ///
    /// # Errors
    /// As [`DisplacementModel::new`].
    pub fn from_positions(robot: &Robot, joints: &[f64], positions: &[f64]) -> Result<Self> {
        let n = check_joints(joints, robot.n_joints())?;
        check_points("positions", positions, n)?;
        let mut d = Vec::with_capacity(3 * n.saturating_sub(1));
        for k in 1..n {
            for c in 0..3 {
                d.push(positions[3 * k + c] - positions[3 * (k - 1) + c]);
            }
        }
        Self::new(robot, joints, &d)
    }

    /// Displacements `p_j − p_i` for arbitrary pairs `(i, j)` of configuration indices (0-based).
    ///
    /// # Errors
    /// Shape and finiteness errors; [`crate::IdentifyError::InvalidData`] for an index out of range or no pairs.
    pub fn with_pairs(
        robot: &Robot,
        joints: &[f64],
        pairs: &[(usize, usize)],
        displacements: &[f64],
    ) -> Result<Self> {
        let chain = Chain::new(robot, joints)?;
        if pairs.is_empty() {
            return Err(data(
                "pairs",
                "at least one pair of configurations is needed",
            ));
        }
        if let Some(&(i, j)) = pairs.iter().find(|(i, j)| *i >= chain.n || *j >= chain.n) {
            return Err(data(
                "pairs",
                format!(
                    "pair ({i}, {j}) refers to a configuration beyond the {} given",
                    chain.n
                ),
            ));
        }
        check_points("displacements", displacements, pairs.len())?;
        Ok(DisplacementModel {
            params: chain.params(),
            blocks: vec![BlockKind::Position; pairs.len()],
            pairs: pairs.to_vec(),
            measured: displacements.to_vec(),
            chain,
            sigmas: None,
        })
    }

    /// The same model with one standard deviation (m) for every displacement coordinate.
    ///
    /// # Errors
    /// [`crate::IdentifyError::InvalidData`] for a non-positive or non-finite σ.
    pub fn with_sigma(mut self, sigma: f64) -> Result<Self> {
        let s = check_sigma("sigma", sigma)?;
        self.sigmas = Some(vec![s; 3 * self.pairs.len()]);
        Ok(self)
    }

    /// The same model with one standard deviation per residual row (`3 × pairs`, m).
    ///
    /// # Errors
    /// Shape errors, or [`crate::IdentifyError::InvalidData`] for a non-positive σ.
    pub fn with_row_sigmas(mut self, sigmas: Vec<f64>) -> Result<Self> {
        self.sigmas = Some(per_row_sigmas(3 * self.pairs.len(), sigmas)?);
        Ok(self)
    }

    /// The robot the model was built from.
    pub fn robot(&self) -> &Robot {
        &self.chain.robot
    }
}

impl Model for DisplacementModel {
    fn parameters(&self) -> &[ParamInfo] {
        &self.params
    }
    fn n_residuals(&self) -> usize {
        3 * self.pairs.len()
    }
    fn blocks(&self) -> &[BlockKind] {
        &self.blocks
    }
    fn sigmas(&self) -> Option<&[f64]> {
        self.sigmas.as_deref()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) -> Result<()> {
        check_call(self, x, r, None)?;
        let p = self.chain.positions(x)?;
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            for c in 0..3 {
                r[3 * k + c] = self.measured[3 * k + c] - (p[3 * j + c] - p[3 * i + c]);
            }
        }
        Ok(())
    }
    fn jacobian(
        &self,
        x: &[f64],
        free: &[usize],
        r: &mut [f64],
        mut jac: MatMut<'_, f64>,
    ) -> Result<()> {
        check_call(self, x, r, Some((free, jac.nrows(), jac.ncols())))?;
        let (cols, at, extra) = self.chain.split_free(free);
        let m = cols.len();
        let (j, poses) = self.chain.jacobian(x, &cols, JacobianKind::Position)?;
        let mut d = vec![0.0; 3 * self.pairs.len() * m];
        for (k, &(a, b)) in self.pairs.iter().enumerate() {
            let (ta, tb) = (tcp(&poses, a), tcp(&poses, b));
            for c in 0..3 {
                r[3 * k + c] = self.measured[3 * k + c] - (tb[c] - ta[c]);
                for col in 0..m {
                    d[(3 * k + c) * m + col] = j[(3 * b + c) * m + col] - j[(3 * a + c) * m + col];
                }
            }
        }
        put(&d, m, &at, &mut jac);
        for (_, c) in extra {
            jac.rb_mut().col_mut(c).fill(0.0);
        }
        Ok(())
    }
}

/// Known target points (seed 004's datum balls): each configuration names a target whose world coordinates are
/// given, and the TCP must coincide with it; residual `target_xyz − FK(q)`, 3 rows (m).
///
/// The target coordinates are model parameters `target{k}.x/y/z` (k 1-based), held fixed by default. Marking them
/// for identification ([`TargetModel::with_unknown_targets`]) turns the model into the "fixed unknown point" (sphere
/// in a socket) measurement: the TCP is brought to the same unknown point in several configurations and the point is
/// identified with the robot.
#[derive(Clone, Debug)]
pub struct TargetModel {
    chain: Chain,
    targets: Vec<usize>,
    n_targets: usize,
    params: Vec<ParamInfo>,
    blocks: Vec<BlockKind>,
    sigmas: Option<Vec<f64>>,
}

impl TargetModel {
    /// A target model: joints (`n × J`), the target index of each configuration (0-based, `n`), and the target
    /// coordinates (`k × 3`, m, world frame).
    ///
    /// # Errors
    /// Shape and finiteness errors; [`crate::IdentifyError::InvalidData`] naming the row of an unknown target.
    pub fn new(
        robot: &Robot,
        joints: &[f64],
        targets: &[usize],
        target_xyz: &[f64],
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
        if let Some(i) = targets.iter().position(|&t| t >= k) {
            return Err(data(
                "targets",
                format!(
                    "row {} names target {} but only {k} targets are given (indices are 0-based)",
                    i + 1,
                    targets[i]
                ),
            ));
        }
        let mut params = chain.params();
        for t in 0..k {
            for (c, axis) in ["x", "y", "z"].iter().enumerate() {
                params.push(ParamInfo {
                    name: format!("target{}.{axis}", t + 1),
                    unit: Unit::Metre,
                    nominal: target_xyz[3 * t + c],
                    value: target_xyz[3 * t + c],
                    identify: false,
                });
            }
        }
        Ok(TargetModel {
            blocks: vec![BlockKind::Position; chain.n],
            targets: targets.to_vec(),
            n_targets: k,
            params,
            chain,
            sigmas: None,
        })
    }

    /// The same model with the target coordinates marked for identification (unknown fixed points).
    pub fn with_unknown_targets(mut self) -> Self {
        for p in self.params[self.chain.np..].iter_mut() {
            p.identify = true;
        }
        self
    }

    /// The same model with one standard deviation (m) for every coordinate.
    ///
    /// # Errors
    /// [`crate::IdentifyError::InvalidData`] for a non-positive or non-finite σ.
    pub fn with_sigma(mut self, sigma: f64) -> Result<Self> {
        let s = check_sigma("sigma", sigma)?;
        self.sigmas = Some(vec![s; 3 * self.chain.n]);
        Ok(self)
    }

    /// The same model with one standard deviation per residual row (`3n`, m).
    ///
    /// # Errors
    /// Shape errors, or [`crate::IdentifyError::InvalidData`] for a non-positive σ.
    pub fn with_row_sigmas(mut self, sigmas: Vec<f64>) -> Result<Self> {
        self.sigmas = Some(per_row_sigmas(3 * self.chain.n, sigmas)?);
        Ok(self)
    }

    /// Number of targets.
    pub fn n_targets(&self) -> usize {
        self.n_targets
    }

    /// The robot the model was built from.
    pub fn robot(&self) -> &Robot {
        &self.chain.robot
    }

    /// The robot with the values `x` (the target parameters at the end of `x` are ignored).
    ///
    /// # Errors
    /// Kinematics errors for non-finite values.
    pub fn robot_at(&self, x: &[f64]) -> Result<Robot> {
        self.chain.robot_at(x)
    }
}

impl Model for TargetModel {
    fn parameters(&self) -> &[ParamInfo] {
        &self.params
    }
    fn n_residuals(&self) -> usize {
        3 * self.chain.n
    }
    fn blocks(&self) -> &[BlockKind] {
        &self.blocks
    }
    fn sigmas(&self) -> Option<&[f64]> {
        self.sigmas.as_deref()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) -> Result<()> {
        check_call(self, x, r, None)?;
        let p = self.chain.positions(x)?;
        let np = self.chain.np;
        for (i, &t) in self.targets.iter().enumerate() {
            for c in 0..3 {
                r[3 * i + c] = x[np + 3 * t + c] - p[3 * i + c];
            }
        }
        Ok(())
    }
    fn jacobian(
        &self,
        x: &[f64],
        free: &[usize],
        r: &mut [f64],
        mut jac: MatMut<'_, f64>,
    ) -> Result<()> {
        check_call(self, x, r, Some((free, jac.nrows(), jac.ncols())))?;
        let np = self.chain.np;
        let (cols, at, extra) = self.chain.split_free(free);
        let (j, poses) = self.chain.jacobian(x, &cols, JacobianKind::Position)?;
        for (i, &t) in self.targets.iter().enumerate() {
            let p = tcp(&poses, i);
            for c in 0..3 {
                r[3 * i + c] = x[np + 3 * t + c] - p[c];
            }
        }
        put(&j, cols.len(), &at, &mut jac);
        for (k, c) in extra {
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
        check_call(self, x, r, None)?;
        check_free(free, self.params.len())?;
        check_gram_call(3 * self.chain.n, free.len(), row_weights, &gram)?;
        let np = self.chain.np;
        if free.iter().any(|&k| k >= np) {
            // Unknown target coordinates are free: the generic path (their columns are sparse).
            return crate::model::dense_normal_equations(self, x, free, row_weights, r, gram);
        }
        let targets = &self.targets;
        self.chain.position_normal_equations(
            x,
            free,
            |i, d| x[np + 3 * targets[i] + d],
            row_weights,
            r,
            gram,
        )
    }
}
