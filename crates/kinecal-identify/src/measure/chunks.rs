//! Chunked evaluation of the serial measurement models through the joint-error layer: residuals, and the fused
//! normal equations `[W J | W r]ᵀ[W J | W r]` of models whose Jacobian comes from the joint-error layer's
//! [`JointErrorJacobian`] (joint compliance, and models with several measured points per pose).
//!
//! Measurements (3 residual rows each) are taken in chunks of consecutive measurements; a chunk evaluates
//! the chain once for every run of consecutive measurements at the same configuration (the several points of a pose
//! measured one after the other), through the batch kernels on that chunk's joint rows only, and the model turns the
//! chunk's end-frame Jacobian into its rows of `[J | r]`, which are weighted and multiplied into the Gram matrix
//! while they are in cache. `J` is never stored, and no temporary grows with the number of measurements. Chunks are
//! grouped into tasks that run in parallel (rayon) and are summed in a fixed order; the partition depends on the
//! number of measurements only, so the result does not depend on the number of threads.

use super::chain::Chain;
use crate::error::Result;
use faer::{Mat, MatMut};
use kinecal_kinematics::eval::{fk_batch, positions_batch, EffectiveJoints, JointErrorJacobian};
use kinecal_kinematics::JacobianKind;
use rayon::prelude::*;
use std::cell::RefCell;

/// Measurements per chunk of the residuals.
const CHUNK: usize = 128;
/// Chunks per parallel task of the residuals.
const TASK_CHUNKS: usize = 8;
/// Configurations per chunk of the normal equations of small problems (up to [`SMALL`] measurements, one chunk per
/// task; times the measurements per configuration). The joint-error kernel costs 0.4–0.6 µs per configuration with the
/// 31 TriCal columns (3–5 times the geometric one, `cargo bench -p kinecal-identify --bench identify -- kernel`), and
/// a problem of 80 poses still splits into tasks for both cores.
const GRAM_CHUNK_SMALL: usize = 32;
/// Measurements per chunk, and chunks per task, of larger problems (fewer kernel calls and Gram products).
const GRAM_CHUNK: usize = 128;
const GRAM_TASK_CHUNKS: usize = 4;
/// Problems up to this many measurements take small chunks, one per task.
const SMALL: usize = 1024;
/// Problems up to this many measurements run their tasks on the calling thread: below it, waking the pool's
/// threads costs more than the second core saves (80 poses × 3 points: 1.0–1.2 ms on two threads, 0.86–0.93 ms on
/// one, `cargo bench -p kinecal-identify --bench identify -- identify_kr6_31_compliance`). The partition into
/// tasks, and so the result, is the same either way.
const SEQUENTIAL: usize = 384;

/// The configuration of each measurement: measurement `k` at configuration `k`, or at `config[k]`.
#[derive(Clone, Copy)]
pub(crate) enum Configs<'a> {
    /// One measurement per configuration, in order.
    Identity,
    /// The configuration index of each measurement.
    Of(&'a [usize]),
}

impl Configs<'_> {
    #[inline]
    fn of(&self, k: usize) -> usize {
        match self {
            Configs::Identity => k,
            Configs::Of(c) => c[k],
        }
    }
}

/// Per-thread scratch space of one chunk (reused between calls; every part is written before it is read).
#[derive(Default)]
struct Scratch {
    /// `[J | r]` of the chunk, row-major (rows of `k + 1` entries, 3 per measurement).
    a: Vec<f64>,
    /// The kernel's Jacobian, row-major `(rows · configurations) × robot columns`.
    jac: Vec<f64>,
    /// End frames (row-major 4 × 4) or positions of the chunk's configurations.
    poses: Vec<f64>,
    /// The chunk's joint rows (gathered) and their effective values.
    q: Vec<f64>,
    qe: Vec<f64>,
    /// The chunk's approach directions (gathered like `q`), when the chain has them.
    d: Vec<f64>,
    /// Local configuration of each measurement of the chunk.
    local: Vec<usize>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// Run `f` with this thread's scratch space.
fn with_scratch<T>(f: impl FnOnce(&mut Scratch) -> T) -> T {
    let mut s = SCRATCH.with(|b| std::mem::take(&mut *b.borrow_mut()));
    let out = f(&mut s);
    SCRATCH.with(|b| *b.borrow_mut() = s);
    out
}

/// What a model writes for one measurement: its 3 rows of `[J | r]` (row-major, zero where not written).
pub(crate) struct RowsOut<'a> {
    a: &'a mut [f64],
    /// Row length: the columns of `[J | r]`.
    ld: usize,
    row0: usize,
}

impl RowsOut<'_> {
    /// Set row `d` (0..3) of column `c` (`c = k` is the residual column).
    #[inline]
    pub fn set(&mut self, d: usize, c: usize, v: f64) {
        self.a[(self.row0 + d) * self.ld + c] = v;
    }

    /// Row `d` (0..3): its `k + 1` entries, the last the residual.
    #[inline]
    pub fn row(&mut self, d: usize) -> &mut [f64] {
        let o = (self.row0 + d) * self.ld;
        &mut self.a[o..o + self.ld]
    }
}

/// The runs of equal configurations among measurements `k0..k1`: gathers their joint rows into `s.q` (and their
/// approach directions into `s.d`; unless `Identity`) and the local configuration of each measurement into
/// `s.local`. Returns the joint rows to evaluate and their directions (when the chain has them).
fn gather<'q>(
    chain: &'q Chain,
    configs: Configs<'_>,
    k0: usize,
    k1: usize,
    s: &'q mut Scratch,
) -> (&'q [f64], Option<&'q [f64]>) {
    let nj = chain.robot.n_joints();
    let dirs = chain.directions.as_deref();
    s.local.clear();
    if let Configs::Identity = configs {
        s.local.extend(0..k1 - k0);
        return (
            &chain.joints[k0 * nj..k1 * nj],
            dirs.map(|d| &d[k0 * nj..k1 * nj]),
        );
    }
    s.q.clear();
    s.d.clear();
    let mut last = usize::MAX;
    for k in k0..k1 {
        let c = configs.of(k);
        if c != last {
            s.q.extend_from_slice(&chain.joints[c * nj..(c + 1) * nj]);
            if let Some(d) = dirs {
                s.d.extend_from_slice(&d[c * nj..(c + 1) * nj]);
            }
            last = c;
        }
        s.local.push(s.q.len() / nj - 1);
    }
    (&s.q, dirs.map(|_| &s.d[..]))
}

impl Chain {
    /// Residuals of a model with 3 rows per measurement, chunk by chunk (in parallel for large problems):
    /// `row(k, p, out)` writes the 3 residuals of measurement `k` from its end frame `p` (row-major 4 × 4 when
    /// `frames`, else the TCP position) into `out`.
    pub(crate) fn chunked_residuals(
        &self,
        x: &[f64],
        configs: Configs<'_>,
        frames: bool,
        row: impl Fn(usize, &[f64], &mut [f64]) + Sync,
        r: &mut [f64],
    ) -> Result<()> {
        let prog = self.program(x, &[])?;
        let values = self.robot_values(x)?;
        let active = self.robot.joint_errors_active(values, &[]);
        // The joint-error layer set up once for every chunk.
        let layer = EffectiveJoints::for_batches(&self.robot, values)?;
        let per = if frames { 16 } else { 3 };
        let task_len = CHUNK * TASK_CHUNKS;
        let task = |t: usize, rt: &mut [f64]| -> Result<()> {
            with_scratch(|s| {
                let k0t = t * task_len;
                let mt = rt.len() / 3;
                let mut c0 = 0;
                while c0 < mt {
                    let (k0, k1) = (k0t + c0, k0t + (c0 + CHUNK).min(mt));
                    let mut qe = std::mem::take(&mut s.qe);
                    let mut poses = std::mem::take(&mut s.poses);
                    let (q, d) = gather(self, configs, k0, k1, s);
                    let q = if active {
                        qe.resize(q.len(), 0.0);
                        layer.eval_with_directions(q, d, &mut qe)?;
                        &qe[..]
                    } else {
                        q
                    };
                    let nl = q.len() / self.robot.n_joints().max(1);
                    poses.resize(per * nl, 0.0);
                    if frames {
                        fk_batch(&prog, q, &mut poses)?;
                    } else {
                        positions_batch(&prog, q, &mut poses)?;
                    }
                    for k in k0..k1 {
                        let l = s.local[k - k0];
                        let o = 3 * (k - k0t);
                        row(k, &poses[per * l..per * (l + 1)], &mut rt[o..o + 3]);
                    }
                    s.qe = qe;
                    s.poses = poses;
                    c0 += CHUNK;
                }
                Ok(())
            })
        };
        if r.len() <= 3 * task_len {
            return task(0, r);
        }
        r.par_chunks_mut(3 * task_len)
            .enumerate()
            .map(|(t, rt)| task(t, rt))
            .collect::<Result<Vec<()>>>()?;
        Ok(())
    }

    /// Fused normal equations of a model with 3 rows per measurement whose rows come from the joint-error
    /// Jacobian of kind `kind` of the robot columns `robot_cols` (robot parameter indices): `row(k, jac, pose,
    /// out)` writes measurement `k`'s 3 rows of `[J | r]` (every robot column and the residual, the last column,
    /// and the non-zeros of the other `k_cols − robot_cols.len()` columns; the rest are zero) from its
    /// configuration's Jacobian rows (`kind.rows() × robot_cols.len()`,
    /// row-major) and end frame (row-major 4 × 4). Rows are weighted by `row_weights`, the residuals written to `r`
    /// and `[WJ | Wr]ᵀ[WJ | Wr]` to `gram`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn chunked_normal_equations(
        &self,
        x: &[f64],
        robot_cols: &[usize],
        k_cols: usize,
        kind: JacobianKind,
        configs: Configs<'_>,
        row: impl Fn(usize, &[f64], &[f64], &mut RowsOut<'_>) + Sync,
        row_weights: Option<&[f64]>,
        r: &mut [f64],
        gram: MatMut<'_, f64>,
    ) -> Result<()> {
        let prog = self.program(x, robot_cols)?;
        let values = self.robot_values(x)?;
        // The joint-error layer set up once for every chunk.
        let layer = JointErrorJacobian::new(&self.robot, values, robot_cols)?;
        let mc = robot_cols.len();
        let rows = kind.rows();
        let k = k_cols;
        let (chunk, task_len) = if r.len() / 3 <= SMALL {
            // About GRAM_CHUNK_SMALL configurations per chunk (whole SIMD groups of the kernels).
            let c = GRAM_CHUNK_SMALL * (r.len() / 3).div_ceil(self.n.max(1)).max(1);
            (c, c)
        } else {
            (GRAM_CHUNK, GRAM_CHUNK * GRAM_TASK_CHUNKS)
        };
        let ld = k + 1;
        let task = |t: usize, rt: &mut [f64]| -> Result<Mat<f64>> {
            let mut g = Mat::<f64>::zeros(k + 1, k + 1);
            with_scratch(|s| -> Result<()> {
                let k0t = t * task_len;
                let mt = rt.len() / 3;
                let mut a = std::mem::take(&mut s.a);
                let mut jac = std::mem::take(&mut s.jac);
                let mut poses = std::mem::take(&mut s.poses);
                a.resize(3 * chunk * ld, 0.0);
                let mut c0 = 0;
                while c0 < mt {
                    let (k0, k1) = (k0t + c0, k0t + (c0 + chunk).min(mt));
                    let nrows = 3 * (k1 - k0);
                    let (q, d) = gather(self, configs, k0, k1, s);
                    let nl = q.len() / self.robot.n_joints().max(1);
                    jac.resize(rows * nl * mc, 0.0);
                    poses.resize(16 * nl, 0.0);
                    layer.eval(&prog, q, d, kind, &mut jac, Some(&mut poses))?;
                    if k > mc {
                        // Model columns beyond the robot's: written only where non-zero.
                        a[..nrows * ld].fill(0.0);
                    }
                    for kk in k0..k1 {
                        let l = s.local[kk - k0];
                        let mut out = RowsOut {
                            a: &mut a,
                            ld,
                            row0: 3 * (kk - k0),
                        };
                        row(
                            kk,
                            &jac[rows * mc * l..rows * mc * (l + 1)],
                            &poses[16 * l..16 * (l + 1)],
                            &mut out,
                        );
                    }
                    let o = 3 * c0;
                    for (ri, row) in rt[o..o + nrows].iter_mut().zip(a.chunks_exact(ld)) {
                        *ri = row[k];
                    }
                    if let Some(w) = row_weights {
                        let wt = &w[3 * k0..3 * k1];
                        for (row, wi) in a.chunks_exact_mut(ld).zip(wt) {
                            for v in row.iter_mut() {
                                *v *= wi;
                            }
                        }
                    }
                    super::gram::add_gram_rows(g.as_mut(), &a[..nrows * ld], nrows, ld);
                    c0 += chunk;
                }
                s.a = a;
                s.jac = jac;
                s.poses = poses;
                Ok(())
            })?;
            Ok(g)
        };
        super::gram::sum_of_tasks(r, 3 * task_len, r.len() / 3 > SEQUENTIAL, task, gram)
    }
}
