//! Dense kernels on the tall stacked Jacobian (faer): column scaling, the QR of `[J_s | r]`, the SVD of its small
//! triangular factor, pivoted QR for base parameters, and the step formulas of the solvers.
//!
//! Column scaling: every column of the weighted Jacobian is divided by its Euclidean norm `D_k = ‖J_w[:, k]‖`, so
//! `J_s = J_w D⁻¹` has unit columns and a metre column and a radian column become comparable. A column whose norm is
//! zero or below `1e-12 · max_k D_k` is *structurally zero* (the parameter moves no residual): it is set exactly to
//! zero and given `D_k = 1`. Scaled steps `δ_s` map back by `δ = D⁻¹ δ_s`; Levenberg–Marquardt with `λ I` in the
//! scaled space is Marquardt's `JᵀJ + λ diag(JᵀJ)`.
//!
//! Factorisation: `[J_s | r_w] = Q [R_J | c]` (Householder QR, m × (n+1)), then the SVD `R_J = U S Vᵀ` of the small
//! `k × n` factor (`k = min(m, n+1)`). Then `J_s = (Q U) S Vᵀ` is the SVD of the tall matrix without forming its
//! left singular vectors, `g = Uᵀ c` are the residual's coordinates on them, and every step below is a formula in
//! `(S, V, g)`.

#![allow(non_snake_case)]

use crate::error::{IdentifyError, Result};
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::qr::col_pivoting::factor as cpqr;
use faer::linalg::qr::no_pivoting::factor as qr;
use faer::linalg::solvers::Solve;
use faer::linalg::svd;
use faer::{Accum, Mat, MatRef, Par};

/// Below this relative norm a Jacobian column is structurally zero.
pub(crate) const ZERO_COLUMN_RTOL: f64 = 1e-12;

/// A dropped column of the pivoted QR: (column, coefficients on the base columns, norm of the remainder).
pub(crate) type DroppedColumn = (usize, Vec<f64>, f64);

/// The factorisation of one weighted, column-scaled Jacobian and its residual.
#[derive(Clone, Debug)]
pub(crate) struct Factor {
    /// Number of columns.
    pub n: usize,
    /// Number of rows of the stacked Jacobian.
    pub m: usize,
    /// Column scale `D_k` (1 for a structurally zero column).
    pub scale: Vec<f64>,
    /// Weighted column norms before scaling (0 for a structurally zero column).
    pub col_norm: Vec<f64>,
    /// Whether the column was structurally zero.
    pub zero_col: Vec<bool>,
    /// Singular values of `J_s`, descending, padded with zeros to length `n`.
    pub s: Vec<f64>,
    /// Right singular vectors (n × n, empty until spectral), column i belongs to `s[i]`.
    pub V: Mat<f64>,
    /// `Uᵀ c`, length n (0 where padded).
    pub g: Vec<f64>,
    /// The triangular factor `R_J` (k × n).
    pub RJ: Mat<f64>,
    /// `c = (Qᵀ r_w)[..k]`.
    pub c: Vec<f64>,
    /// `‖r_w‖²`.
    pub rss: f64,
    /// `J_sᵀ J_s` (n × n).
    pub gs: Mat<f64>,
    /// `J_sᵀ r_w` (the scaled gradient).
    pub b: Vec<f64>,
    /// Whether `s`, `V`, `g`, `RJ`, `c` are filled (the Gram path computes them only on demand,
    /// [`Factor::ensure_spectral`]).
    pub spectral: bool,
    /// Whether `s` is filled (always when `spectral`; [`Factor::ensure_values`] computes the singular values alone).
    pub has_values: bool,
    /// Whether `RJ`, `c` come from a QR of the tall matrix (more accurate predicted reductions).
    from_qr: bool,
}

/// How the tall matrix is factored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Factorization {
    /// Gram path for tall problems under a relative rank tolerance ≥ 1e-8, QR otherwise.
    #[default]
    Auto,
    /// Householder QR of `[J_s | r]`, then the SVD of the small factor: accurate to rounding, singular values
    /// resolved down to ~ε·σ₁.
    Qr,
    /// The Gram matrix `[J_s | r]ᵀ[J_s | r]` (one matrix product) and its symmetric eigendecomposition: several times
    /// faster for m ≫ n, but it squares the condition number, so singular values below ≈ 1e-8·σ₁ are not resolved
    /// (exactly redundant directions show up at that level instead of 0).
    Gram,
}

impl Factorization {
    /// Whether to use the Gram path for an `m × n` problem; `accurate` when the rank rule needs small singular
    /// values resolved (absolute thresholds, relative ones below 1e-8).
    pub(crate) fn gram(self, m: usize, n: usize, accurate: bool) -> bool {
        match self {
            Factorization::Qr => false,
            Factorization::Gram => true,
            Factorization::Auto => !accurate && m >= 4 * (n + 1),
        }
    }
}

/// Parallelism for an operation on `m × n` data: sequential below ~1e5 entries (rayon's fork/join costs more than
/// the work on small matrices).
fn par_for(m: usize, n: usize) -> Par {
    if m * n >= 100_000 {
        faer::get_global_parallelism()
    } else {
        Par::Seq
    }
}

fn svd_err(e: impl std::fmt::Debug) -> IdentifyError {
    IdentifyError::Linalg {
        what: "decomposition of the scaled Jacobian".into(),
        reason: format!("{e:?}"),
    }
}

/// Full SVD of a small matrix, sequential: (U, s, V).
fn small_svd(a: MatRef<'_, f64>) -> Result<(Mat<f64>, Vec<f64>, Mat<f64>)> {
    let (m, n) = a.shape();
    let k = m.min(n);
    let mut u = Mat::<f64>::zeros(m, m);
    let mut v = Mat::<f64>::zeros(n, n);
    let mut sd = Diag::<f64>::zeros(k);
    let mut mem = MemBuffer::new(svd::svd_scratch::<f64>(
        m,
        n,
        svd::ComputeSvdVectors::Full,
        svd::ComputeSvdVectors::Full,
        Par::Seq,
        Default::default(),
    ));
    svd::svd(
        a,
        sd.as_mut(),
        Some(u.as_mut()),
        Some(v.as_mut()),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    )
    .map_err(svd_err)?;
    let s = (0..k).map(|i| sd.column_vector()[i]).collect();
    Ok((u, s, v))
}

/// Column-pivoted QR of a small matrix, sequential: (R (upper part), forward permutation).
fn small_col_piv_qr(a: MatRef<'_, f64>) -> (Mat<f64>, Vec<usize>) {
    let (m, n) = a.shape();
    let k = m.min(n);
    let mut qr = a.to_owned();
    let bs = qr::recommended_block_size::<f64>(m, n);
    let mut h = Mat::<f64>::zeros(bs, k);
    let mut fwd = vec![0usize; n];
    let mut inv = vec![0usize; n];
    let mut mem = MemBuffer::new(cpqr::qr_in_place_scratch::<usize, f64>(
        m,
        n,
        bs,
        Par::Seq,
        Default::default(),
    ));
    let _ = cpqr::qr_in_place(
        qr.as_mut(),
        h.as_mut(),
        &mut fwd,
        &mut inv,
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    let r = Mat::from_fn(k, n, |i, j| if i <= j { qr[(i, j)] } else { 0.0 });
    (r, fwd)
}

/// The QR path: factor `a` = `[J_w | r_w]` (m × (n+1)) with unit-norm column scaling; `a` is overwritten. (The
/// Gram path starts from the normal equations instead: [`factor_from_gram`].)
pub(crate) fn factor(mut a: Mat<f64>) -> Result<Factor> {
    let m = a.nrows();
    let n = a.ncols().saturating_sub(1);
    let mut col_norm = vec![0.0; n];
    for (k, cn) in col_norm.iter_mut().enumerate() {
        *cn = a.col(k).norm_l2();
    }
    if let Some(k) = col_norm.iter().position(|v| !v.is_finite()) {
        return Err(IdentifyError::NonFinite {
            what: "Jacobian".into(),
            location: format!("column {}", k + 1),
            value: col_norm[k],
        });
    }
    let max_norm = col_norm.iter().cloned().fold(0.0, f64::max);
    let mut scale = vec![1.0; n];
    let mut zero_col = vec![false; n];
    for k in 0..n {
        let d = col_norm[k];
        if col_norm[k] == 0.0 || col_norm[k] <= ZERO_COLUMN_RTOL * max_norm {
            zero_col[k] = true;
            col_norm[k] = 0.0;
            a.col_mut(k).fill(0.0);
        } else {
            scale[k] = d;
            let inv = 1.0 / d;
            for v in a.col_mut(k).iter_mut() {
                *v *= inv;
            }
        }
    }
    let rss = a.col(n).squared_norm_l2();
    if !rss.is_finite() {
        return Err(IdentifyError::NonFinite {
            what: "residuals".into(),
            location: "weighted residual vector".into(),
            value: rss,
        });
    }
    let k = m.min(n + 1);
    if m > 0 {
        let par = par_for(m, n + 1);
        let bs = qr::recommended_block_size::<f64>(m, n + 1);
        let mut h = Mat::<f64>::zeros(bs, k);
        let mut mem = MemBuffer::new(qr::qr_in_place_scratch::<f64>(
            m,
            n + 1,
            bs,
            par,
            Default::default(),
        ));
        qr::qr_in_place(
            a.as_mut(),
            h.as_mut(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
    }
    let RJ = Mat::from_fn(k, n, |i, j| if i <= j { a[(i, j)] } else { 0.0 });
    let c: Vec<f64> = (0..k).map(|i| a[(i, n)]).collect();
    let mut s = vec![0.0; n];
    let mut g = vec![0.0; n];
    let V;
    if k == 0 || n == 0 {
        V = Mat::identity(n, n);
    } else {
        let (U, S, Vs) = small_svd(RJ.as_ref())?;
        for i in 0..k.min(n) {
            s[i] = S[i];
            let mut acc = 0.0;
            for j in 0..k {
                acc += U[(j, i)] * c[j];
            }
            g[i] = acc;
        }
        V = Vs;
    }
    let mut gs = Mat::<f64>::zeros(n, n);
    if k > 0 && n > 0 {
        faer::linalg::matmul::matmul(
            gs.as_mut(),
            Accum::Replace,
            RJ.as_ref().transpose(),
            RJ.as_ref(),
            1.0,
            Par::Seq,
        );
    }
    let b = (0..n)
        .map(|j| (0..k).map(|i| RJ[(i, j)] * c[i]).sum())
        .collect();
    Ok(Factor {
        n,
        m,
        scale,
        col_norm,
        zero_col,
        s,
        V,
        g,
        RJ,
        c,
        rss,
        gs,
        b,
        spectral: true,
        has_values: true,
        from_qr: true,
    })
}

/// The Gram path from the tall matrix `a = [J_w | r_w]`: one matrix product, then [`factor_from_gram`] (the tests'
/// reference for the two paths' agreement; the engine gets the Gram matrix from the model).
#[cfg(test)]
fn factor_gram(a: Mat<f64>) -> Result<Factor> {
    factor_from_gram(gram(a.as_ref()).as_ref(), a.nrows(), true)
}

/// `aᵀa` (tests).
#[cfg(test)]
fn gram(a: faer::MatRef<'_, f64>) -> Mat<f64> {
    let mut g = Mat::<f64>::zeros(a.ncols(), a.ncols());
    faer::linalg::matmul::matmul(
        g.as_mut(),
        Accum::Replace,
        a.transpose(),
        a,
        1.0,
        par_for(a.nrows(), a.ncols()),
    );
    g
}

/// The Gram path: `G = [J_w | r_w]ᵀ[J_w | r_w]` (`(n+1) × (n+1)`, from [`crate::Model::normal_equations`]) of an
/// `m`-row problem, scaled to unit diagonal on the Jacobian block: `G_s = J_sᵀ J_s`, `b = J_sᵀ r_w`. With
/// `spectral`, also the symmetric eigendecomposition `G_s = V S² Vᵀ`, and `R_J = S Vᵀ`, `c = g = S⁻¹ Vᵀ b` play
/// the roles of the QR path's factor and projected residual (every formula only uses `R_Jᵀ R_J = G_s` and
/// `R_Jᵀ c = b`). Without it, only the Cholesky steps ([`Factor::lm_step_chol`]) are available until
/// [`Factor::ensure_spectral`].
pub(crate) fn factor_from_gram(G: MatRef<'_, f64>, m: usize, spectral: bool) -> Result<Factor> {
    let n = G.nrows().saturating_sub(1);
    let rss = G[(n, n)];
    let mut col_norm: Vec<f64> = (0..n).map(|k| G[(k, k)].max(0.0).sqrt()).collect();
    if let Some(k) = col_norm.iter().position(|v| !v.is_finite()) {
        return Err(IdentifyError::NonFinite {
            what: "Jacobian".into(),
            location: format!("column {}", k + 1),
            value: col_norm[k],
        });
    }
    if !rss.is_finite() {
        return Err(IdentifyError::NonFinite {
            what: "residuals".into(),
            location: "weighted residual vector".into(),
            value: rss,
        });
    }
    let max_norm = col_norm.iter().cloned().fold(0.0, f64::max);
    let mut scale = vec![1.0; n];
    let mut zero_col = vec![false; n];
    for k in 0..n {
        if col_norm[k] == 0.0 || col_norm[k] <= ZERO_COLUMN_RTOL * max_norm {
            zero_col[k] = true;
            col_norm[k] = 0.0;
        } else {
            scale[k] = col_norm[k];
        }
    }
    let gs = Mat::from_fn(n, n, |i, j| {
        if zero_col[i] || zero_col[j] {
            0.0
        } else {
            G[(i, j)] / (scale[i] * scale[j])
        }
    });
    let b: Vec<f64> = (0..n)
        .map(|i| {
            if zero_col[i] {
                0.0
            } else {
                G[(i, n)] / scale[i]
            }
        })
        .collect();
    let mut f = Factor {
        n,
        m,
        scale,
        col_norm,
        zero_col,
        s: vec![0.0; n],
        V: Mat::zeros(0, 0),
        g: vec![0.0; n],
        RJ: Mat::zeros(0, 0),
        c: Vec::new(),
        rss,
        gs,
        b,
        spectral: false,
        has_values: false,
        from_qr: false,
    };
    if spectral {
        f.ensure_spectral()?;
    }
    Ok(f)
}

/// Eigenvalues of the symmetric tridiagonal matrix with diagonal `d` and off-diagonal `e` (`e[i]` couples rows `i`
/// and `i + 1`; `e.len() == d.len()`, the last entry is workspace), in place into `d` (unsorted): the rational
/// (square-root-free) QL algorithm of Pal, Walker and Kahan with implicit shifts (EISPACK `tqlrat`), O(n²), on the
/// squared off-diagonal. nalgebra's and faer's eigenvalue-only paths take 20–30 µs at n = 26 (mostly this step); this
/// one about 9 µs, the plain QL (`tql1`) 15.
///
/// # Errors
/// [`IdentifyError::Linalg`] if an eigenvalue needs more than 60 iterations (never for finite input).
pub(crate) fn tridiagonal_eigenvalues(d: &mut [f64], e: &mut [f64]) -> Result<()> {
    let n = d.len();
    if e.len() != n {
        return Err(svd_err("tridiagonal: off-diagonal length"));
    }
    if n == 0 {
        return Ok(());
    }
    // e becomes the squared off-diagonal e².
    for v in e.iter_mut() {
        *v *= *v;
    }
    e[n - 1] = 0.0;
    let (mut f, mut t, mut b, mut c) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for l in 0..n {
        let h0 = d[l].abs() + e[l].sqrt();
        if t < h0 {
            t = h0;
            b = f64::EPSILON * t;
            c = b * b;
        }
        // Look for a small squared off-diagonal element.
        let mut m = l;
        while m + 1 < n && e[m] > c {
            m += 1;
        }
        if m != l {
            let mut iter = 0;
            loop {
                iter += 1;
                if iter > 60 {
                    return Err(svd_err("tridiagonal QL iteration did not converge"));
                }
                // Shift (plain square roots: the scaled Gram matrices are far from overflow).
                let s0 = e[l].sqrt();
                let g0 = d[l];
                let p0 = (d[l + 1] - g0) / (2.0 * s0);
                let r0 = (p0 * p0 + 1.0).sqrt();
                d[l] = s0 / (p0 + r0.copysign(p0));
                let h1 = g0 - d[l];
                for di in d[l + 1..].iter_mut() {
                    *di -= h1;
                }
                f += h1;
                // Rational QL transformation.
                let mut g = d[m];
                if g == 0.0 {
                    g = b;
                }
                let mut h = g;
                let mut s = 0.0;
                for i in (l..m).rev() {
                    let p = g * h;
                    let r = p + e[i];
                    e[i + 1] = s * r;
                    s = e[i] / r;
                    d[i + 1] = h + s * (h + d[i]);
                    g = d[i] - e[i] / g;
                    if g == 0.0 {
                        g = b;
                    }
                    h = g * p / r;
                }
                e[l] = s * g;
                d[l] = h;
                // Convergence, guarded against underflow.
                if h == 0.0 || e[l].abs() <= (c / h).abs() {
                    break;
                }
                e[l] *= h;
                if e[l] == 0.0 {
                    break;
                }
            }
        }
        d[l] += f;
    }
    Ok(())
}

/// Symmetric eigendecomposition of a small matrix (nalgebra's implicit QR; measured 2.6× faster than faer's at
/// n = 26): eigenvalues descending and the matching eigenvectors as columns.
fn small_sym_evd(a: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
    let n = a.nrows();
    let na = nalgebra::DMatrix::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
    let e = nalgebra::SymmetricEigen::try_new(na, f64::EPSILON, 10_000)
        .ok_or_else(|| svd_err("symmetric eigenvalue iteration did not converge"))?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| e.eigenvalues[j].total_cmp(&e.eigenvalues[i]));
    let lam = order.iter().map(|&i| e.eigenvalues[i]).collect();
    let V = Mat::from_fn(n, n, |k, i| e.eigenvectors[(k, order[i])]);
    Ok((lam, V))
}

impl Factor {
    /// Fill the spectral part (`s`, `V`, `g`, `R_J`, `c`) of a Gram-path factor from `G_s` and `b`.
    ///
    /// # Errors
    /// [`IdentifyError::Linalg`] if the eigenvalue iteration fails.
    pub fn ensure_spectral(&mut self) -> Result<()> {
        if self.spectral {
            return Ok(());
        }
        let n = self.n;
        if n > 0 {
            let (lam, V) = small_sym_evd(self.gs.as_ref())?;
            let s: Vec<f64> = lam.iter().map(|l| l.max(0.0).sqrt()).collect();
            let g: Vec<f64> = (0..n)
                .map(|i| {
                    let vb: f64 = (0..n).map(|k| V[(k, i)] * self.b[k]).sum();
                    if s[i] > 0.0 {
                        vb / s[i]
                    } else {
                        0.0
                    }
                })
                .collect();
            self.RJ = Mat::from_fn(n, n, |i, j| s[i] * V[(j, i)]);
            self.c = g.clone();
            self.s = s;
            self.g = g;
            self.V = V;
        }
        self.spectral = true;
        self.has_values = true;
        Ok(())
    }

    /// Fill the singular values `s` alone (eigenvalues of `G_s`: Householder tridiagonalisation, then the implicit
    /// QL iteration), a fraction of the cost of the full decomposition.
    ///
    /// # Errors
    /// [`IdentifyError::Linalg`] if the iteration fails.
    pub fn ensure_values(&mut self) -> Result<()> {
        if self.spectral || self.has_values {
            return Ok(());
        }
        let n = self.n;
        if n > 0 {
            let a =
                nalgebra::DMatrix::from_fn(n, n, |i, j| 0.5 * (self.gs[(i, j)] + self.gs[(j, i)]));
            let t = nalgebra::linalg::SymmetricTridiagonal::new(a);
            let mut d: Vec<f64> = t.diagonal().iter().copied().collect();
            let mut e: Vec<f64> = t.off_diagonal().iter().copied().collect();
            e.resize(n, 0.0);
            tridiagonal_eigenvalues(&mut d, &mut e)?;
            d.sort_by(|a, b| b.total_cmp(a));
            self.s = d.iter().map(|l| l.max(0.0).sqrt()).collect();
        }
        self.has_values = true;
        Ok(())
    }

    /// Make the factor ready for [`crate::analysis`] under `rule`: the singular values, and the singular vectors
    /// too when some direction is unidentifiable or weak (`σ ≤ weak_rtol · σ_1`), the only case they are read.
    ///
    /// # Errors
    /// [`IdentifyError::Linalg`] if a decomposition fails.
    pub fn ensure_analysis(&mut self, rule: crate::RankThreshold, weak_rtol: f64) -> Result<()> {
        self.ensure_values()?;
        let tau = rule.absolute(self.s_max(), self.n);
        let rank = self.rank(tau);
        let weak = self.s[..rank]
            .iter()
            .any(|&v| v <= weak_rtol * self.s_max());
        if rank < self.n || weak {
            self.ensure_spectral()?;
        }
        Ok(())
    }

    /// Levenberg–Marquardt step in scaled coordinates by a Cholesky factorisation: `(G_s + μI) δ_s = b` (all
    /// directions; for full-rank problems). `None` if the matrix is not numerically positive definite.
    pub fn lm_step_chol(&self, mu: f64) -> Option<Vec<f64>> {
        self.damped_solve(mu, |k| self.b[k])
    }

    /// Tikhonov step `(G_s + λI) δ_s = b − λ z` by Cholesky (all directions; full-rank problems).
    pub fn tikhonov_step_chol(&self, lambda: f64, z: Option<&[f64]>) -> Option<Vec<f64>> {
        self.damped_solve(lambda, |k| self.b[k] - z.map_or(0.0, |z| lambda * z[k]))
    }

    fn damped_solve(&self, mu: f64, rhs: impl Fn(usize) -> f64) -> Option<Vec<f64>> {
        // nalgebra's Cholesky: at n ≈ 26 about half the time of faer's (no aligned scratch allocations).
        let n = self.n;
        let a = nalgebra::DMatrix::from_fn(n, n, |i, j| {
            self.gs[(i, j)] + if i == j { mu } else { 0.0 }
        });
        let llt = a.cholesky()?;
        let x = llt.solve(&nalgebra::DVector::from_fn(n, |i, _| rhs(i)));
        let out: Vec<f64> = x.iter().copied().collect();
        out.iter().all(|v| v.is_finite()).then_some(out)
    }

    /// Largest singular value.
    pub fn s_max(&self) -> f64 {
        self.s.first().copied().unwrap_or(0.0)
    }

    /// Number of singular values above the absolute threshold `tau`.
    pub fn rank(&self, tau: f64) -> usize {
        self.s.iter().filter(|&&v| v > tau).count()
    }

    /// `Σ_{i<rank} v_i · f_i` as a length-n vector.
    fn combine(&self, rank: usize, f: impl Fn(usize) -> f64) -> Vec<f64> {
        let mut out = vec![0.0; self.n];
        for i in 0..rank {
            let fi = f(i);
            if fi == 0.0 {
                continue;
            }
            for (k, o) in out.iter_mut().enumerate() {
                *o += self.V[(k, i)] * fi;
            }
        }
        out
    }

    /// Levenberg–Marquardt step in scaled coordinates: `Σ_{i<rank} v_i s_i g_i / (s_i² + μ)`.
    pub fn lm_step(&self, rank: usize, mu: f64) -> Vec<f64> {
        self.combine(rank, |i| {
            self.s[i] * self.g[i] / (self.s[i] * self.s[i] + mu)
        })
    }

    /// Truncated-SVD Gauss–Newton step (Hayes): `Σ_{i<rank} v_i g_i / s_i`, i.e. `V Σ⁺ Uᵀ r`.
    pub fn gn_step(&self, rank: usize) -> Vec<f64> {
        self.combine(rank, |i| self.g[i] / self.s[i])
    }

    /// Tikhonov step `(J_sᵀJ_s + λI)⁻¹ (J_sᵀ r − λ z)` restricted to the first `rank` singular directions; `z` is
    /// the scaled deviation from nominal (pull towards nominal) or `None`.
    pub fn tikhonov_step(&self, rank: usize, lambda: f64, z: Option<&[f64]>) -> Vec<f64> {
        self.combine(rank, |i| {
            let vz = match z {
                Some(z) => (0..self.n).map(|k| self.V[(k, i)] * z[k]).sum::<f64>(),
                None => 0.0,
            };
            (self.s[i] * self.g[i] - lambda * vz) / (self.s[i] * self.s[i] + lambda)
        })
    }

    /// `‖r‖² − ‖r − J_s δ_s‖²`: the reduction of the weighted sum of squares the linear model predicts.
    pub fn predicted_reduction(&self, ds: &[f64]) -> f64 {
        if !self.from_qr {
            // 2 δᵀb − δᵀ G_s δ
            let n = self.n;
            let mut red = 0.0;
            for i in 0..n {
                let gi: f64 = (0..n).map(|j| self.gs[(i, j)] * ds[j]).sum();
                red += ds[i] * (2.0 * self.b[i] - gi);
            }
            return red;
        }
        let k = self.RJ.nrows();
        let mut red = 0.0;
        for i in 0..k {
            let mut y = 0.0;
            for j in 0..self.n {
                y += self.RJ[(i, j)] * ds[j];
            }
            red += 2.0 * self.c[i] * y - y * y;
        }
        red
    }

    /// Scaled gradient `J_sᵀ r = R_Jᵀ c` (its k-th entry is the cosine between column k and `r`, times `‖r‖`).
    pub fn gradient(&self) -> Vec<f64> {
        self.b.clone()
    }

    /// Scaled covariance `Σ_{i<rank} v_i v_iᵀ / s_i²` (the pseudo-inverse of `J_sᵀ J_s` on the identifiable
    /// subspace), unscaled to parameter units: `D⁻¹ (·) D⁻¹`.
    pub fn covariance(&mut self, rank: usize) -> Result<Mat<f64>> {
        let n = self.n;
        if !self.spectral && rank == n {
            // Full rank without singular vectors: (J_sᵀJ_s)⁻¹ by Cholesky, unscaled.
            if let Ok(llt) = self.gs.as_ref().llt(faer::Side::Lower) {
                let inv = llt.solve(Mat::<f64>::identity(n, n).as_ref());
                if inv.col_iter().all(|c| c.iter().all(|v| v.is_finite())) {
                    return Ok(Mat::from_fn(n, n, |a, b| {
                        0.5 * (inv[(a, b)] + inv[(b, a)]) / (self.scale[a] * self.scale[b])
                    }));
                }
            }
        }
        self.ensure_spectral()?;
        // W = D⁻¹ V_r S_r⁻¹, covariance W Wᵀ.
        let w = Mat::from_fn(n, rank, |a, i| self.V[(a, i)] / (self.s[i] * self.scale[a]));
        let mut c = Mat::<f64>::zeros(n, n);
        faer::linalg::matmul::matmul(
            c.as_mut(),
            Accum::Replace,
            w.as_ref(),
            w.as_ref().transpose(),
            1.0,
            Par::Seq,
        );
        Ok(c)
    }

    /// Norm of the projection of the unit vector `e_k` (scaled space) onto the null space `span(v_i, i ≥ rank)`.
    pub fn null_component(&self, rank: usize, k: usize) -> f64 {
        (rank..self.n)
            .map(|i| self.V[(k, i)] * self.V[(k, i)])
            .sum::<f64>()
            .sqrt()
    }

    /// Base parameters by QR with column pivoting of `R_J` (equivalent to pivoting `J_s`, since `Q` preserves norms
    /// and projections); at full rank, all columns in their order. Returns the base columns in pivot order and, for each dropped column, its expansion on the
    /// base columns in scaled units `J_s[:, d] ≈ Σ coef_i J_s[:, base_i]` and the norm of the remainder.
    pub fn base_parameters(&self, rank: usize) -> (Vec<usize>, Vec<DroppedColumn>) {
        let n = self.n;
        if n == 0 {
            return (Vec::new(), Vec::new());
        }
        if rank >= n {
            // Full rank: every parameter is a base parameter (listed in column order).
            return ((0..n).collect(), Vec::new());
        }
        let (R, fwd) = small_col_piv_qr(self.RJ.as_ref());
        let k = R.nrows();
        let r = rank.min(k).min(n);
        let base: Vec<usize> = fwd[..r].to_vec();
        let mut dropped = Vec::with_capacity(n - r);
        for p in r..n {
            // Back-substitution R11 · coef = R12[:, p].
            let mut coef = vec![0.0; r];
            for i in (0..r).rev() {
                let mut acc = R[(i, p)];
                for j in i + 1..r {
                    acc -= R[(i, j)] * coef[j];
                }
                let d = R[(i, i)];
                coef[i] = if d != 0.0 { acc / d } else { 0.0 };
            }
            let resid = (r..k)
                .filter(|&i| i <= p)
                .map(|i| R[(i, p)] * R[(i, p)])
                .sum::<f64>()
                .sqrt();
            dropped.push((fwd[p], coef, resid));
        }
        (base, dropped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    /// Singular values and `g` agree with a direct thin SVD of the scaled matrix, also for a rank-deficient matrix
    /// with a duplicated column (where faer's QR skips a column) and a zero column.
    #[test]
    fn factor_matches_direct_svd() {
        let mut seed = 7;
        for (m, n) in [(40usize, 6usize), (5, 8), (300, 25)] {
            let mut a = Mat::from_fn(m, n + 1, |_, _| lcg(&mut seed));
            if n > 3 {
                for i in 0..m {
                    a[(i, 2)] = 2.0 * a[(i, 1)];
                    a[(i, 3)] = 0.0;
                }
            }
            let f = factor(a.clone()).unwrap();
            let fg = factor_gram(a.clone()).unwrap();
            let js = Mat::from_fn(m, n, |i, j| a[(i, j)] / f.scale[j]);
            let svd = js.as_ref().thin_svd().unwrap();
            let sd = svd.S().column_vector();
            for i in 0..m.min(n) {
                assert!((f.s[i] - sd[i]).abs() <= 1e-12 * f.s[0], "{m}x{n} σ{i}");
            }
            // residual-projection invariant: Σ g_i² over nonzero σ equals ‖U_thinᵀ r‖².
            let u = svd.U();
            let mut p1 = 0.0;
            for i in 0..m.min(n) {
                if sd[i] > 1e-10 * sd[0] {
                    let d: f64 = (0..m).map(|j| u[(j, i)] * a[(j, n)]).sum();
                    p1 += d * d;
                }
            }
            let p2: f64 = (0..n)
                .filter(|&i| f.s[i] > 1e-10 * f.s[0])
                .map(|i| f.g[i] * f.g[i])
                .sum();
            assert!((p1 - p2).abs() <= 1e-10 * (1.0 + p1), "{p1} vs {p2}");
            assert!((f.rss - a.col(n).squared_norm_l2()).abs() <= 1e-12 * f.rss);
            // The Gram path agrees where it can (σ above √ε·σ₁), and its step formulas use the same quantities.
            for i in 0..m.min(n) {
                if f.s[i] > 1e-6 * f.s[0] {
                    assert!((fg.s[i] - f.s[i]).abs() <= 1e-9 * f.s[0], "gram σ{i}");
                }
            }
            let ds: Vec<f64> = (0..n).map(|k| 0.1 * (k as f64 - 2.0)).collect();
            let (p1, p2) = (f.predicted_reduction(&ds), fg.predicted_reduction(&ds));
            assert!((p1 - p2).abs() <= 1e-9 * (1.0 + p1.abs()), "{p1} vs {p2}");
            let (g1, g2) = (f.gradient(), fg.gradient());
            for k in 0..n {
                assert!((g1[k] - g2[k]).abs() <= 1e-9 * (1.0 + g1[k].abs()));
            }
            let r = f.rank(1e-8 * f.s[0]);
            let (s1, s2) = (f.lm_step(r, 1e-3), fg.lm_step(r, 1e-3));
            for k in 0..n {
                assert!(
                    (s1[k] - s2[k]).abs() <= 1e-8 * (1.0 + s1[k].abs()),
                    "lm step {k}"
                );
            }
        }
    }

    /// The eigenvalue-only path (tridiagonalisation + QL) agrees with the full decomposition, also for a singular
    /// matrix, a diagonal one and a 1 × 1 one.
    #[test]
    fn eigenvalues_match_full_decomposition() {
        let mut seed = 5;
        for (m, n) in [(300usize, 26usize), (40, 12), (8, 12), (50, 1), (60, 3)] {
            let mut a = Mat::from_fn(m, n + 1, |_, _| lcg(&mut seed));
            if n > 4 {
                for i in 0..m {
                    a[(i, 4)] = a[(i, 1)] - 0.5 * a[(i, 2)];
                }
            }
            let g = gram(a.as_ref());
            let full = factor_from_gram(g.as_ref(), m, true).unwrap();
            let mut vals = factor_from_gram(g.as_ref(), m, false).unwrap();
            vals.ensure_values().unwrap();
            for i in 0..n {
                assert!(
                    (vals.s[i] - full.s[i]).abs() <= 1e-7 * full.s[0],
                    "{m}x{n} σ{i}: {} vs {}",
                    vals.s[i],
                    full.s[i]
                );
                assert!(
                    (vals.s[i] * vals.s[i] - full.s[i] * full.s[i]).abs()
                        <= 1e-13 * full.s[0] * full.s[0]
                );
            }
        }
        let mut d = vec![3.0, 1.0, 2.0];
        let mut e = vec![0.0; 3];
        tridiagonal_eigenvalues(&mut d, &mut e).unwrap();
        d.sort_by(f64::total_cmp);
        assert_eq!(d, vec![1.0, 2.0, 3.0]);
    }

    /// The Cholesky covariance of a full-rank factor without vectors equals the spectral one.
    #[test]
    fn cholesky_covariance_matches_spectral() {
        let mut seed = 9;
        let a = Mat::from_fn(200, 11, |_, _| lcg(&mut seed));
        let g = gram(a.as_ref());
        let mut full = factor_from_gram(g.as_ref(), 200, true).unwrap();
        let mut chol = factor_from_gram(g.as_ref(), 200, false).unwrap();
        let (c1, c2) = (full.covariance(10).unwrap(), chol.covariance(10).unwrap());
        assert!(!chol.spectral);
        for i in 0..10 {
            for j in 0..10 {
                assert!(
                    (c1[(i, j)] - c2[(i, j)]).abs()
                        <= 1e-12 * c1[(i, i)].abs().max(c1[(j, j)].abs())
                );
            }
        }
    }

    /// faer's pivot permutation: column i of the pivoted R is original column `fwd[i]` (norms are preserved).
    #[test]
    fn col_piv_convention() {
        let mut seed = 3;
        let a = Mat::from_fn(12, 5, |i, j| {
            lcg(&mut seed) * (1.0 + j as f64 * (i % 3) as f64)
        });
        let qr = a.as_ref().col_piv_qr();
        let (fwd, _) = qr.P().arrays();
        let r = qr.R();
        for i in 0..5 {
            let nr = (0..r.nrows())
                .filter(|&k| k <= i)
                .map(|k| r[(k, i)] * r[(k, i)])
                .sum::<f64>()
                .sqrt();
            assert!((nr - a.col(fwd[i]).norm_l2()).abs() < 1e-12);
        }
    }
}
