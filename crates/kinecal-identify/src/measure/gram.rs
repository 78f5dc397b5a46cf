//! The fused normal equations of TCP-position models: the column-blocked identification Jacobian is evaluated in
//! cache-sized chunks, weighted and multiplied into `[W J | W r]ᵀ[W J | W r]` without ever storing `J`; fixed tasks of
//! chunks run in parallel (rayon) and are summed in order, so the result does not depend on the thread count.

use super::chain::Chain;
use crate::error::Result;
use faer::{Accum, Mat, MatMut, Par};
use kinecal_kinematics::eval::identification_jacobian_blocked;
use kinecal_kinematics::JacobianKind;
use rayon::prelude::*;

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
    pub(crate) fn position_normal_equations(
        &self,
        x: &[f64],
        cols: &[usize],
        target: impl Fn(usize, usize) -> f64 + Sync,
        row_weights: Option<&[f64]>,
        r: &mut [f64],
        gram: MatMut<'_, f64>,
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
                add_gram(g.as_mut(), &a, rows, k + 1, ld);
                c0 += len;
            }
            CHUNK_BUFFER.with(|b| *b.borrow_mut() = a);
            Ok(g)
        };
        sum_of_tasks(r, 3 * task_len, true, task, gram)
    }
}

/// `g += AᵀA` for the chunk matrix `A` (`rows × cols`, column-major in `a` with leading dimension `ld`): the product
/// every fused normal-equation chunk ends with, on the calling thread (chunks already run in parallel).
pub(crate) fn add_gram(g: MatMut<'_, f64>, a: &[f64], rows: usize, cols: usize, ld: usize) {
    let av = faer::MatRef::from_column_major_slice_with_stride(
        &a[..((cols - 1) * ld + rows)],
        rows,
        cols,
        ld,
    );
    faer::linalg::matmul::matmul(g, Accum::Add, av.transpose(), av, 1.0, Par::Seq);
}

/// `g += AᵀA` for the chunk matrix `A` (`rows × cols`, row-major in `a`).
pub(crate) fn add_gram_rows(g: MatMut<'_, f64>, a: &[f64], rows: usize, cols: usize) {
    let av = faer::MatRef::from_row_major_slice(a, rows, cols);
    faer::linalg::matmul::matmul(g, Accum::Add, av.transpose(), av, 1.0, Par::Seq);
}

/// Run `task(t, rows)` on consecutive pieces of `r` of `piece` entries (in parallel when there are several and
/// `parallel`) and write the sum of the Gram matrices they return into `gram`, in task order (the result does not
/// depend on the number of threads).
pub(crate) fn sum_of_tasks(
    r: &mut [f64],
    piece: usize,
    parallel: bool,
    task: impl Fn(usize, &mut [f64]) -> Result<Mat<f64>> + Sync,
    mut gram: MatMut<'_, f64>,
) -> Result<()> {
    let parts: Vec<Result<Mat<f64>>> = if r.len() <= piece {
        vec![task(0, r)]
    } else if !parallel {
        r.chunks_mut(piece)
            .enumerate()
            .map(|(t, rt)| task(t, rt))
            .collect()
    } else {
        r.par_chunks_mut(piece)
            .enumerate()
            .map(|(t, rt)| task(t, rt))
            .collect()
    };
    gram.fill(0.0);
    for p in parts {
        let p = p?;
        for j in 0..p.ncols() {
            for i in 0..p.nrows() {
                gram[(i, j)] += p[(i, j)];
            }
        }
    }
    Ok(())
}
