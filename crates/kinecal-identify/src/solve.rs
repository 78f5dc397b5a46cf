//! The solvers: Hayes' iterative truncated-SVD least squares, Levenberg–Marquardt (default), damped/Tikhonov least
//! squares, with box bounds, robust losses by IRLS, refusal of rank-deficient problems or the identifiable-subspace
//! update, and the uncertainty of the result.
//!
//! All solvers work on the weighted (`1/σ` per row, times `√w` of the robust weight of the block), column-scaled
//! Jacobian `J_s = J_w D⁻¹` (unit columns, see [`crate::analysis`]) and its SVD `J_s = U S Vᵀ`, obtained without
//! forming `U` — from the Householder QR of `[J_s | r_w]` and the SVD of its small triangular factor, or, for tall
//! problems under the default relative rank tolerance, from the Gram matrix `[J_s | r_w]ᵀ[J_s | r_w]` and its
//! eigendecomposition ([`Factorization`]); `g = Uᵀ r_w`. `D` holds the current column norms, re-evaluated at every
//! iterate (so LM's damping is Marquardt's and scale-invariant).
//!
//! On the Gram path the model supplies the normal equations directly ([`Model::normal_equations`]: the serial
//! measurement models fuse Jacobian and product chunk by chunk, in parallel, never storing `J`), and LM and
//! Tikhonov without `subspace` take their steps by a Cholesky factorisation of `J_sᵀJ_s + μI` (all directions: the
//! problem is full rank or refused). The spectrum — singular values, null and weak directions, the rank test — is
//! then computed at the start and at the solution only, and a problem that is rank deficient at either is refused.
//! While steps still reduce the cost by more than 0.1 %, LM evaluates each trial point with its normal equations at
//! once (a trial is almost always accepted there); near the optimum, trials cost one residual evaluation.
//! With `r` the identifiable rank (all singular values above the threshold):
//! * **SVD** (Hayes, seed 000): `δ_s = Σ_{i≤r} v_i g_i / s_i`, i.e. `Δρ = V Σ⁺ Uᵀ Δx` with the singular values
//!   below the threshold annihilated; every step is taken.
//! * **LM** (default): `δ_s = Σ_{i≤r} v_i s_i g_i / (s_i² + μ)`: Marquardt's diagonal scaling, since `μ I` in the
//!   scaled space is `μ diag(JᵀJ)` in parameter space. Steps are accepted when the actual reduction of the weighted
//!   sum of squares is more than 10⁻⁴ of the predicted one; μ is updated by Nielsen's rule
//!   (`μ ← μ·max(1/3, 1 − (2ρ − 1)³)` on success, `μ ← μ·ν, ν ← 2ν` on failure), `μ₀ = 10⁻⁶ s_1²` (calibration starts
//!   close to the answer).
//! * **Tikhonov** (seed 001 eq. 11–12): `δ_s = (J_sᵀJ_s + λI)⁻¹(J_sᵀ r_w − λ z)` with fixed λ (relative to the unit
//!   columns) and `z = D (x − x_nominal)` when pulling towards nominal, else `z = 0` (then the fixed point is the
//!   ordinary least-squares optimum and λ only damps the steps); every step is taken.
//!
//! Convergence (any of): weighted residual norm `≤ κ` (Hayes' test, evaluated on the *actual* residual at the new
//! parameters — the linearised `‖JΔρ − Δx‖` is ≈ 0 after the first step of a noise-free problem, long before the
//! non-linear problem has converged); scaled step `‖D δ‖ ≤ xtol (‖D x‖ + xtol)`; relative reduction of the sum of
//! squares (actual and predicted) `≤ ftol`; largest cosine between a Jacobian column and the residual `≤ gtol`; for
//! LM, a rejected step already below the step tolerance ("no further reduction possible"). Otherwise
//! [`IdentifyError::NotConverged`]; a residual that grows by 10¹² or becomes non-finite in the undamped solvers is
//! [`IdentifyError::Diverged`].
//!
//! **Bounds** (seed 003): `|x_k − nominal_k| ≤ e_k`, by projection with an active set. At each iterate a parameter
//! at a bound whose descent direction (the gradient `Jᵀ r_w` component) points out of the box is *active* and held
//! fixed; the step is computed for the others, the trial point is projected onto the box, and its predicted reduction
//! is recomputed for the projected step. Iterates are always feasible.
//!
//! **Rank deficiency**: when the numerical rank of the scaled Jacobian of the parameters being updated is below their
//! number, the solvers return [`IdentifyError::RankDeficient`] naming the unidentifiable combinations, unless
//! `subspace` is set: then every step is the minimum-norm step in the scaled space, confined to the identifiable
//! directions (the null-space components of the parameters do not move), and the result lists what was not
//! identified.
//!
//! **Robust losses** by iteratively reweighted least squares on blocks ("points"): with `t_b` the σ-weighted norm of
//! block b (d rows) and `s` a robust per-row scale (the median of `t_b / √med(χ²_d)`, or `Options::robust_scale`),
//! the block weight is 1 while `t_b / s ≤ c`, else `c / (t_b / s)`, with `c = k √d` for Huber and `c = 0.01` for L1
//! (a smooth L1: minimises Σ t_b up to blocks within 0.01 s). The scale is corrected for the fit by `√(m/(m − p))`.
//! Each reweighting runs the chosen solver to convergence from the previous solution; reweighting stops when no
//! weight changes by more than 1e-9 or the scaled parameter change is below `xtol`. Blocks with `(t_b/s)²` above the
//! `1 − 0.01/n_blocks` quantile of χ²_d are reported as outliers — a 1 % chance of any false report under Gaussian
//! noise (robust losses only: with perfect simulated data the scale is rounding noise).

use crate::analysis::{from_factor, Identifiability, RankThreshold, DEFAULT_WEAK_RTOL};
use crate::error::{option, IdentifyError, Result};
use crate::linalg::{factor, factor_from_gram, Factor, Factorization};
use crate::model::{check_free, check_model, BlockKind, Model, Unit};
use faer::Mat;

/// The solver.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Method {
    /// Levenberg–Marquardt with Marquardt (diagonal) scaling.
    #[default]
    Lm,
    /// Hayes' iterative linearised least squares with a truncated SVD (seed 000).
    Svd,
    /// Damped least squares `(JᵀJ + λI)⁻¹Jᵀe` in the scaled space (seed 001), λ fixed.
    Tikhonov {
        /// The damping λ (relative to unit columns; > 0).
        lambda: f64,
        /// Also penalise `λ‖D(x − x_nominal)‖²`: a regularised estimate pulled towards nominal.
        toward_nominal: bool,
    },
}

/// The loss on the residual blocks.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Loss {
    /// Ordinary (weighted) least squares.
    #[default]
    Squared,
    /// Huber: quadratic while a block's RMS standardised residual is ≤ k, linear beyond.
    Huber {
        /// Threshold in units of the robust per-row scale (e.g. 1.5).
        k: f64,
    },
    /// Sum of block norms (seed 003's sum of absolute errors), as a smooth L1 (see the module docs).
    L1,
}

/// Solver options. `Options::default()` is LM, relative rank threshold 1e-5, refusal of rank-deficient problems,
/// no bounds, squared loss.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The solver.
    pub method: Method,
    /// The numerical-rank rule on the scaled singular values.
    pub threshold: RankThreshold,
    /// Confine updates to the identifiable subspace instead of refusing a rank-deficient problem.
    pub subspace: bool,
    /// Free parameters (indices into `Model::parameters`); `None`: those marked `identify`.
    pub free: Option<Vec<usize>>,
    /// Box bounds on deviations from nominal, one per model parameter (`f64::INFINITY` for none); free
    /// parameters only.
    pub bounds: Option<Vec<f64>>,
    /// The loss.
    pub loss: Loss,
    /// Robust per-row scale (in σ units of the rows); `None`: estimated from the residuals at each reweighting.
    pub robust_scale: Option<f64>,
    /// Iteration limit of the solver (per reweighting for robust losses).
    pub max_iterations: usize,
    /// Reweighting limit of robust losses.
    pub max_reweightings: usize,
    /// Relative step tolerance.
    pub xtol: f64,
    /// Relative reduction tolerance of the sum of squares.
    pub ftol: f64,
    /// Gradient (cosine) tolerance.
    pub gtol: f64,
    /// Absolute tolerance on the weighted residual norm (Hayes' κ).
    pub kappa: f64,
    /// Directions with `σ ≤ weak_rtol · σ_1` are reported as weakly identifiable.
    pub weak_rtol: f64,
    /// How the stacked Jacobian is factored (default: Gram path for tall problems under a relative rank tolerance
    /// ≥ 1e-8, Householder QR otherwise).
    pub factorization: Factorization,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            method: Method::Lm,
            threshold: RankThreshold::default(),
            subspace: false,
            free: None,
            bounds: None,
            loss: Loss::Squared,
            robust_scale: None,
            max_iterations: 100,
            max_reweightings: 200,
            xtol: 1e-10,
            ftol: 1e-14,
            gtol: 1e-12,
            kappa: 1e-14,
            weak_rtol: DEFAULT_WEAK_RTOL,
            factorization: Factorization::Auto,
        }
    }
}

/// Which test ended the iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Convergence {
    /// Weighted residual norm ≤ κ.
    ResidualBelowKappa,
    /// Scaled step below `xtol`.
    SmallStep,
    /// Relative reduction below `ftol`.
    SmallReduction,
    /// Gradient cosine below `gtol`.
    SmallGradient,
    /// LM: a rejected step below the step tolerance; the sum of squares cannot be reduced further.
    NoFurtherReduction,
}

/// One parameter of the result.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamEstimate {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: Unit,
    /// Nominal value.
    pub nominal: f64,
    /// Starting value.
    pub initial: f64,
    /// Identified value (the starting value for fixed parameters).
    pub value: f64,
    /// Standard error, for free parameters that are individually identifiable (and with redundant data).
    pub std_error: Option<f64>,
    /// Whether it was free.
    pub free: bool,
    /// Whether it is individually identifiable from the data at the solution.
    pub identifiable: bool,
    /// Whether it ended on a bound.
    pub at_bound: bool,
}

/// Statistics of the norms of one kind of error over the blocks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormStats {
    /// Number of blocks.
    pub n: usize,
    /// Mean norm.
    pub mean: f64,
    /// Root mean square of the norms.
    pub rms: f64,
    /// Largest norm.
    pub max: f64,
    /// Sample standard deviation of the norms (n − 1).
    pub std: f64,
}

impl NormStats {
    fn from(v: &[f64]) -> Option<NormStats> {
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let rms = (v.iter().map(|a| a * a).sum::<f64>() / n as f64).sqrt();
        let max = v.iter().cloned().fold(0.0, f64::max);
        let std = if n > 1 {
            (v.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Some(NormStats {
            n,
            mean,
            rms,
            max,
            std,
        })
    }
}

/// Residual statistics of a model at one parameter vector (unweighted, SI units).
#[derive(Clone, Debug, PartialEq)]
pub struct ResidualStats {
    /// Number of blocks (points).
    pub n_points: usize,
    /// Per-block norm of the metre rows (position, displacement, distance errors), m.
    pub position: Option<NormStats>,
    /// Per-block norm of the radian rows (orientation errors), rad.
    pub orientation: Option<NormStats>,
    /// Per-block norm of any other rows.
    pub other: Option<NormStats>,
    /// Norm of the σ-weighted residual vector (robust weights not applied).
    pub weighted_norm: f64,
}

/// Residual statistics of `model` at `x` (for identification or validation data sets).
///
/// # Errors
/// Model errors.
pub fn residual_stats<M: Model + ?Sized>(model: &M, x: &[f64]) -> Result<ResidualStats> {
    check_model(model)?;
    let mut r = vec![0.0; model.n_residuals()];
    model.residuals(x, &mut r)?;
    Ok(stats_of(model, &r))
}

fn stats_of<M: Model + ?Sized>(model: &M, r: &[f64]) -> ResidualStats {
    let mut pos = Vec::new();
    let mut ori = Vec::new();
    let mut oth = Vec::new();
    let mut row = 0;
    let norm = |s: &[f64]| s.iter().map(|v| v * v).sum::<f64>().sqrt();
    for b in model.blocks() {
        let d = b.rows();
        let blk = &r[row..row + d];
        match *b {
            BlockKind::Position => pos.push(norm(blk)),
            BlockKind::Pose => {
                pos.push(norm(&blk[..3]));
                ori.push(norm(&blk[3..]));
            }
            BlockKind::Other { unit, .. } => match unit {
                Unit::Metre => pos.push(norm(blk)),
                Unit::Radian => ori.push(norm(blk)),
                Unit::Dimensionless => oth.push(norm(blk)),
            },
        }
        row += d;
    }
    let weighted_norm = match model.sigmas() {
        Some(s) => r
            .iter()
            .zip(s)
            .map(|(a, b)| (a / b) * (a / b))
            .sum::<f64>()
            .sqrt(),
        None => norm(r),
    };
    ResidualStats {
        n_points: model.blocks().len(),
        position: NormStats::from(&pos),
        orientation: NormStats::from(&ori),
        other: NormStats::from(&oth),
        weighted_norm,
    }
}

/// The result of an identification.
#[derive(Clone, Debug)]
pub struct Identification {
    /// All parameter values (fixed ones unchanged).
    pub x: Vec<f64>,
    /// Per parameter: nominal, initial, identified value, standard error, flags.
    pub parameters: Vec<ParamEstimate>,
    /// The free parameters (indices into `parameters`), in the column order of `covariance`.
    pub free: Vec<usize>,
    /// Covariance `σ̂² (J_wᵀ J_w)⁺` of the free parameters on the identifiable subspace (parameter units);
    /// rows and columns of parameters that are not individually identifiable are NaN.
    pub covariance: Mat<f64>,
    /// Correlation matrix of the free parameters (NaN where the covariance is NaN).
    pub correlation: Mat<f64>,
    /// `σ̂² = RSS_w / (m − rank)` (NaN when m = rank).
    pub sigma2: f64,
    /// Degrees of freedom `m − rank`.
    pub dof: usize,
    /// Identifiability at the starting point.
    pub before: Identifiability,
    /// Identifiability at the solution (with the final robust weights).
    pub after: Identifiability,
    /// Residual statistics at the starting point.
    pub residuals_before: ResidualStats,
    /// Residual statistics at the solution.
    pub residuals_after: ResidualStats,
    /// Solver iterations (summed over reweightings).
    pub iterations: usize,
    /// Reweightings (robust losses; 0 for the squared loss).
    pub reweightings: usize,
    /// The test that ended the iteration.
    pub convergence: Convergence,
    /// Whether the data determined every free parameter at the solution.
    pub fully_identified: bool,
    /// What was not identified (empty when `fully_identified`), in words.
    pub unidentifiable: Vec<String>,
    /// Summary in words.
    pub message: String,
    /// Method used.
    pub method: Method,
    /// Loss used.
    pub loss: Loss,
    /// Final robust weight of each block (1 for the squared loss).
    pub weights: Vec<f64>,
    /// Residuals `measured − predicted` at the solution (unweighted, one per model row).
    pub residuals: Vec<f64>,
    /// Robust per-row scale (σ units) at the end.
    pub robust_scale: f64,
    /// Blocks flagged as outliers (indices into `Model::blocks`); robust losses only.
    pub outliers: Vec<usize>,
    /// Names of the parameters that ended on a bound.
    pub active_bounds: Vec<String>,
    /// Unmasked covariance on the identifiable subspace (for estimable combinations).
    cov_subspace: Mat<f64>,
    /// Column scale used for it (1 for zero columns).
    scale: Vec<f64>,
}

impl Identification {
    /// Standard errors of the free parameters (column order), NaN where not available.
    pub fn std_errors(&self) -> Vec<f64> {
        self.free
            .iter()
            .map(|&k| self.parameters[k].std_error.unwrap_or(f64::NAN))
            .collect()
    }

    /// Standard error of a linear combination `Σ c·x_k` of free parameters (`(parameter index, c)` pairs), if the
    /// data determine it — i.e. it does not change along any unidentifiable direction (e.g. `j2.d + j3.d` for
    /// parallel axes 2 and 3); `None` otherwise or without redundant data.
    pub fn combination_std(&self, coefficients: &[(usize, f64)]) -> Option<f64> {
        let n = self.free.len();
        let mut c = vec![0.0; n];
        for &(k, v) in coefficients {
            let j = self.free.iter().position(|&f| f == k)?;
            c[j] += v;
        }
        if self.dof == 0 {
            return None;
        }
        let cs: Vec<f64> = c.iter().zip(&self.scale).map(|(a, d)| a / d).collect();
        let norm = cs.iter().map(|v| v * v).sum::<f64>().sqrt();
        for d in &self.after.null_directions {
            let dot: f64 = cs.iter().zip(&d.scaled).map(|(a, b)| a * b).sum();
            if dot.abs() > crate::analysis::IDENTIFIABLE_NULL_TOL * norm {
                return None;
            }
        }
        let mut var = 0.0;
        for a in 0..n {
            for b in 0..n {
                var += c[a] * self.cov_subspace[(a, b)] * c[b];
            }
        }
        Some(var.max(0.0).sqrt())
    }

    /// A plain-text table: name, unit, nominal, identified, deviation, standard error.
    pub fn report(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(s, "{}", self.message);
        let _ = writeln!(
            s,
            "{:<14} {:>4} {:>16} {:>16} {:>13} {:>11}",
            "parameter", "unit", "nominal", "identified", "change", "std error"
        );
        for &k in &self.free {
            let p = &self.parameters[k];
            let se = match p.std_error {
                Some(v) => format!("{v:.3e}"),
                None if !p.identifiable => "not ident.".into(),
                None => "—".into(),
            };
            let _ = writeln!(
                s,
                "{:<14} {:>4} {:>16.9} {:>16.9} {:>13.3e} {:>11}{}",
                p.name,
                p.unit.symbol(),
                p.nominal,
                p.value,
                p.value - p.initial,
                se,
                if p.at_bound { "  (at bound)" } else { "" }
            );
        }
        let fmt = |st: &ResidualStats| match st.position {
            Some(p) => format!(
                "mean {:.4e} m, RMS {:.4e} m, max {:.4e} m, std {:.4e} m",
                p.mean, p.rms, p.max, p.std
            ),
            None => format!("weighted norm {:.4e}", st.weighted_norm),
        };
        let _ = writeln!(s, "position error before: {}", fmt(&self.residuals_before));
        let _ = writeln!(s, "position error after:  {}", fmt(&self.residuals_after));
        s
    }
}

// ---------------------------------------------------------------------------------------------------------------
// internals

/// The free parameter indices from an explicit list or the identify flags.
pub(crate) fn free_set<M: Model + ?Sized>(model: &M, free: Option<&[usize]>) -> Result<Vec<usize>> {
    let np = model.parameters().len();
    let f: Vec<usize> = match free {
        Some(f) => {
            check_free(f, np)?;
            f.to_vec()
        }
        None => model
            .parameters()
            .iter()
            .enumerate()
            .filter(|(_, p)| p.identify)
            .map(|(i, _)| i)
            .collect(),
    };
    if f.is_empty() {
        return Err(option(
            "free",
            "no parameter is free (none is marked `identify`)",
        ));
    }
    Ok(f)
}

fn row_weights<M: Model + ?Sized>(model: &M, block_w: &[f64]) -> Vec<f64> {
    let m = model.n_residuals();
    let mut w = vec![1.0; m];
    if let Some(s) = model.sigmas() {
        for (wi, si) in w.iter_mut().zip(s) {
            *wi = 1.0 / si;
        }
    }
    let mut row = 0;
    for (b, &bw) in model.blocks().iter().zip(block_w) {
        let sq = bw.sqrt();
        for wi in &mut w[row..row + b.rows()] {
            *wi *= sq;
        }
        row += b.rows();
    }
    w
}

/// A non-finite residual is an error naming its row.
fn finite_residuals(r: &[f64]) -> Result<()> {
    match r.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(IdentifyError::NonFinite {
            what: "residuals".into(),
            location: format!("row {}", i + 1),
            value: r[i],
        }),
        None => Ok(()),
    }
}

/// Residuals (raw) and `[J_w | r_w]` at `x` for the columns `free`, rows weighted by `√w_b / σ`.
pub(crate) fn evaluate<M: Model + ?Sized>(
    model: &M,
    x: &[f64],
    free: &[usize],
    block_w: &[f64],
) -> Result<(Vec<f64>, Mat<f64>)> {
    let m = model.n_residuals();
    let n = free.len();
    let mut a = Mat::<f64>::zeros(m, n + 1);
    let mut r = vec![0.0; m];
    model.jacobian(x, free, &mut r, a.as_mut().subcols_mut(0, n))?;
    finite_residuals(&r)?;
    let w = row_weights(model, block_w);
    for k in 0..n {
        for (v, wi) in a.col_mut(k).iter_mut().zip(&w) {
            *v *= wi;
        }
    }
    for (i, (ri, wi)) in r.iter().zip(&w).enumerate() {
        a[(i, n)] = ri * wi;
    }
    Ok((r, a))
}

/// Residuals (raw) and the Gram matrix `[J_w | r_w]ᵀ[J_w | r_w]` at `x` for the columns `free`, rows weighted by
/// `√w_b / σ` ([`Model::normal_equations`]).
pub(crate) fn evaluate_gram<M: Model + ?Sized>(
    model: &M,
    x: &[f64],
    free: &[usize],
    block_w: &[f64],
) -> Result<(Vec<f64>, Mat<f64>)> {
    let m = model.n_residuals();
    let n = free.len();
    let mut g = Mat::<f64>::zeros(n + 1, n + 1);
    let mut r = vec![0.0; m];
    let unit = model.sigmas().is_none() && block_w.iter().all(|&w| w == 1.0);
    let w = (!unit).then(|| row_weights(model, block_w));
    model.normal_equations(x, free, w.as_deref(), &mut r, g.as_mut())?;
    finite_residuals(&r)?;
    Ok((r, g))
}

/// Factor the free parameters `free` at `x`: the Gram path (spectral part only if `spectral`) or the QR path.
pub(crate) fn factor_cols<M: Model + ?Sized>(
    model: &M,
    x: &[f64],
    free: &[usize],
    block_w: &[f64],
    gram: bool,
    spectral: bool,
) -> Result<(Vec<f64>, Factor)> {
    if gram {
        let (r, g) = evaluate_gram(model, x, free, block_w)?;
        Ok((
            r,
            factor_from_gram(g.as_ref(), model.n_residuals(), spectral)?,
        ))
    } else {
        let (r, a) = evaluate(model, x, free, block_w)?;
        Ok((r, factor(a)?))
    }
}

/// Initial LM damping relative to `s_1²`.
const MU0: f64 = 1e-6;

fn weighted_ss(r: &[f64], w: &[f64]) -> f64 {
    r.iter().zip(w).map(|(a, b)| (a * b) * (a * b)).sum()
}

struct Ctx<'a, M: Model + ?Sized> {
    model: &'a M,
    opts: &'a Options,
    free: Vec<usize>,
    names: Vec<String>,
    nominal: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    bounded: bool,
    gram: bool,
    /// Gram path with Cholesky steps: LM or Tikhonov, refusing rank deficiency (no subspace): the spectrum is
    /// computed only at the start and at the solution.
    fast: bool,
}

struct Inner {
    x: Vec<f64>,
    iterations: usize,
    convergence: Convergence,
    /// The factorisation at `x` (at the previous iterate when the last step was below the step tolerance) and its
    /// columns.
    last: (Factor, Vec<usize>),
}

impl<M: Model + ?Sized> Ctx<'_, M> {
    fn project(&self, x: &mut [f64]) {
        if !self.bounded {
            return;
        }
        for (c, &k) in self.free.iter().enumerate() {
            x[k] = x[k].clamp(self.lo[c], self.hi[c]);
        }
    }

    fn rank_deficient(&self, f: &Factor, cols: &[usize]) -> IdentifyError {
        let names: Vec<String> = cols.iter().map(|&c| self.names[c].clone()).collect();
        let a = from_factor(f, &names, self.opts.threshold, self.opts.weak_rtol);
        IdentifyError::RankDeficient {
            rank: a.rank,
            n_params: a.n_params,
            n_equations: a.n_equations,
            sigma_min: a.singular_values.last().copied().unwrap_or(0.0),
            combinations: a.combinations(),
        }
    }

    /// Evaluate and factor at `x`: columns are the free parameters not held at a bound. The Gram path computes
    /// the spectral part unless the solver is in its fast (Cholesky) mode.
    fn factor_at(&self, x: &[f64], block_w: &[f64]) -> Result<(Factor, Vec<usize>)> {
        let n = self.free.len();
        let spectral = !self.fast;
        if self.gram {
            let (_, g) = evaluate_gram(self.model, x, &self.free, block_w)?;
            let m = self.model.n_residuals();
            let cols = self.inactive(x, |c| g[(c, n)]);
            if cols.len() == n {
                return Ok((factor_from_gram(g.as_ref(), m, spectral)?, cols));
            }
            let k = cols.len();
            let idx = |j: usize| if j < k { cols[j] } else { n };
            let sub = Mat::from_fn(k + 1, k + 1, |i, j| g[(idx(i), idx(j))]);
            return Ok((factor_from_gram(sub.as_ref(), m, spectral)?, cols));
        }
        let (_, a) = evaluate(self.model, x, &self.free, block_w)?;
        if !self.bounded {
            return Ok((factor(a)?, (0..n).collect()));
        }
        let cols = self.inactive(x, |c| {
            a.col(c)
                .iter()
                .zip(a.col(n).iter())
                .map(|(p, q)| p * q)
                .sum()
        });
        if cols.len() == n {
            return Ok((factor(a)?, cols));
        }
        let m = a.nrows();
        let sub = Mat::from_fn(m, cols.len() + 1, |i, j| {
            if j < cols.len() {
                a[(i, cols[j])]
            } else {
                a[(i, n)]
            }
        });
        Ok((factor(sub)?, cols))
    }

    /// The free columns not held at a bound; `grad(c)` is the `c`-th entry of `J_wᵀ r_w`.
    fn inactive(&self, x: &[f64], grad: impl Fn(usize) -> f64) -> Vec<usize> {
        let n = self.free.len();
        if !self.bounded {
            return (0..n).collect();
        }
        (0..n)
            .filter(|&c| {
                let k = self.free[c];
                let g = grad(c);
                let active = (x[k] >= self.hi[c] && g > 0.0) || (x[k] <= self.lo[c] && g < 0.0);
                !active
            })
            .collect()
    }

    /// Iterate from `x0` with block weights `block_w`; `init` is the factorisation at `x0` if already known
    /// (unbounded problems only).
    fn run(
        &self,
        x0: &[f64],
        block_w: &[f64],
        init: Option<(Factor, Vec<usize>)>,
    ) -> Result<Inner> {
        let o = self.opts;
        let model = self.model;
        let wrow = row_weights(model, block_w);
        let mut x = x0.to_vec();
        self.project(&mut x);
        let (mut f, mut cols) = match init {
            Some(fc) if !self.bounded => fc,
            _ => self.factor_at(&x, block_w)?,
        };
        let mut cost = f.rss;
        let cost0 = cost;
        if cost.sqrt() <= o.kappa {
            return Ok(Inner {
                x,
                iterations: 0,
                convergence: Convergence::ResidualBelowKappa,
                last: (f, cols),
            });
        }
        f.ensure_values()?;
        let mut mu = MU0 * f.s_max() * f.s_max();
        let mut nu = 2.0;
        let mut rtrial = vec![0.0; model.n_residuals()];
        // Fast mode: while steps still reduce the cost substantially, a trial point is evaluated with its
        // Jacobian straight away (it is almost always accepted); near the optimum only its residuals.
        let mut far = true;
        for it in 1..=o.max_iterations {
            let nsub = cols.len();
            let mut ds = None;
            if self.fast && f.n == nsub {
                ds = match o.method {
                    Method::Lm => f.lm_step_chol(mu),
                    Method::Tikhonov {
                        lambda,
                        toward_nominal,
                    } => {
                        let z = toward_nominal.then(|| self.nominal_offset(&f, &cols, &x));
                        f.tikhonov_step_chol(lambda, z.as_deref())
                    }
                    Method::Svd => None,
                };
            }
            let ds = match ds {
                Some(ds) => ds,
                None => {
                    // The spectral step: truncated to the identifiable rank (refusing a deficient one unless
                    // `subspace`); also the fallback of a failed Cholesky.
                    f.ensure_spectral()?;
                    let tau = o.threshold.absolute(f.s_max(), nsub);
                    let rank = f.rank(tau);
                    if rank < nsub && !o.subspace {
                        return Err(self.rank_deficient(&f, &cols));
                    }
                    if rank == 0 {
                        // Nothing the data can determine (e.g. every column zero): the start is the answer.
                        return Ok(Inner {
                            x,
                            iterations: it - 1,
                            convergence: Convergence::SmallGradient,
                            last: (f, cols),
                        });
                    }
                    match o.method {
                        Method::Lm => f.lm_step(rank, mu),
                        Method::Svd => f.gn_step(rank),
                        Method::Tikhonov {
                            lambda,
                            toward_nominal,
                        } => {
                            let z = toward_nominal.then(|| self.nominal_offset(&f, &cols, &x));
                            f.tikhonov_step(rank, lambda, z.as_deref())
                        }
                    }
                }
            };
            let mut xt = x.clone();
            for (j, &c) in cols.iter().enumerate() {
                xt[self.free[c]] += ds[j] / f.scale[j];
            }
            self.project(&mut xt);
            // The step actually taken, scaled.
            let ps: Vec<f64> = cols
                .iter()
                .enumerate()
                .map(|(j, &c)| (xt[self.free[c]] - x[self.free[c]]) * f.scale[j])
                .collect();
            let step = ps.iter().map(|v| v * v).sum::<f64>().sqrt();
            let xnorm = cols
                .iter()
                .enumerate()
                .map(|(j, &c)| {
                    let v = x[self.free[c]] * f.scale[j];
                    v * v
                })
                .sum::<f64>()
                .sqrt();
            let small_step = step <= o.xtol * (xnorm + o.xtol);
            let pred = f.predicted_reduction(&ps);
            match o.method {
                Method::Lm => {
                    let mut trial_factor = None;
                    let ct = if self.fast && far && !small_step {
                        match self.factor_at(&xt, block_w) {
                            Ok(fc) if fc.0.rss.is_finite() => {
                                let c = fc.0.rss;
                                trial_factor = Some(fc);
                                c
                            }
                            Ok(_) | Err(IdentifyError::NonFinite { .. }) => f64::INFINITY,
                            Err(e) => return Err(e),
                        }
                    } else {
                        match model
                            .residuals(&xt, &mut rtrial)
                            .map(|_| weighted_ss(&rtrial, &wrow))
                        {
                            Ok(c) if c.is_finite() => c,
                            _ => f64::INFINITY,
                        }
                    };
                    let actual = cost - ct;
                    let rho = if pred > 0.0 { actual / pred } else { -1.0 };
                    if rho > 1e-4 {
                        x = xt;
                        let old = cost;
                        if self.fast && trial_factor.is_none() && small_step {
                            // Converged on the step test: the normal equations at the previous iterate serve at
                            // this one (the parameters moved by less than `xtol`, relative); only the residual sum
                            // of squares is updated.
                            f.rss = ct;
                            return Ok(Inner {
                                x,
                                iterations: it,
                                convergence: Convergence::SmallStep,
                                last: (f, cols),
                            });
                        }
                        (f, cols) = match trial_factor {
                            Some(fc) => fc,
                            None => self.factor_at(&x, block_w)?,
                        };
                        cost = f.rss;
                        far = actual > 1e-3 * old;
                        mu *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
                        nu = 2.0;
                        if let Some(c) = self.converged(&f, cost, old, actual, pred, small_step) {
                            return Ok(Inner {
                                x,
                                iterations: it,
                                convergence: c,
                                last: (f, cols),
                            });
                        }
                    } else {
                        far = false;
                        if small_step || pred <= f64::EPSILON * cost {
                            return Ok(Inner {
                                x,
                                iterations: it,
                                convergence: Convergence::NoFurtherReduction,
                                last: (f, cols),
                            });
                        }
                        mu *= nu;
                        nu *= 2.0;
                    }
                }
                Method::Svd | Method::Tikhonov { .. } => {
                    x = xt;
                    let old = cost;
                    let res = self.factor_at(&x, block_w);
                    let bad = match &res {
                        Ok((g, _)) => {
                            !g.rss.is_finite() || g.rss > 1e12 * (cost0 + f64::MIN_POSITIVE)
                        }
                        Err(IdentifyError::NonFinite { .. }) => true,
                        Err(_) => false,
                    };
                    if bad {
                        return Err(IdentifyError::Diverged {
                            iterations: it,
                            residual_norm: res.map(|(g, _)| g.rss.sqrt()).unwrap_or(f64::NAN),
                            initial_residual_norm: cost0.sqrt(),
                        });
                    }
                    (f, cols) = res?;
                    cost = f.rss;
                    let actual = old - cost;
                    if let Some(c) =
                        self.converged(&f, cost, old, actual.abs(), pred.abs(), small_step)
                    {
                        return Ok(Inner {
                            x,
                            iterations: it,
                            convergence: c,
                            last: (f, cols),
                        });
                    }
                }
            }
        }
        Err(IdentifyError::NotConverged {
            iterations: o.max_iterations,
            residual_norm: cost.sqrt(),
        })
    }

    /// The scaled deviation from nominal `D (x − x_nominal)` of the columns `cols` (Tikhonov towards nominal).
    fn nominal_offset(&self, f: &Factor, cols: &[usize], x: &[f64]) -> Vec<f64> {
        cols.iter()
            .enumerate()
            .map(|(j, &c)| f.scale[j] * (x[self.free[c]] - self.nominal[c]))
            .collect()
    }

    fn converged(
        &self,
        f: &Factor,
        cost: f64,
        old: f64,
        actual: f64,
        pred: f64,
        small_step: bool,
    ) -> Option<Convergence> {
        let o = self.opts;
        if cost.sqrt() <= o.kappa {
            return Some(Convergence::ResidualBelowKappa);
        }
        if actual <= o.ftol * old && pred <= o.ftol * old {
            return Some(Convergence::SmallReduction);
        }
        if small_step {
            return Some(Convergence::SmallStep);
        }
        let rn = cost.sqrt();
        if rn > 0.0 {
            let gmax = f.gradient().iter().fold(0.0f64, |a, g| a.max(g.abs()));
            if gmax <= o.gtol * rn {
                return Some(Convergence::SmallGradient);
            }
        }
        None
    }
}

fn validate(opts: &Options, np: usize) -> Result<()> {
    opts.threshold.validate()?;
    let pos = |name: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(option(name, format!("must be finite and ≥ 0, got {v}")))
        }
    };
    pos("xtol", opts.xtol)?;
    pos("ftol", opts.ftol)?;
    pos("gtol", opts.gtol)?;
    pos("kappa", opts.kappa)?;
    pos("weak_rtol", opts.weak_rtol)?;
    if let Method::Tikhonov { lambda, .. } = opts.method {
        if !(lambda.is_finite() && lambda > 0.0) {
            return Err(option(
                "method",
                format!("Tikhonov λ must be finite and > 0, got {lambda}"),
            ));
        }
    }
    match opts.loss {
        Loss::Huber { k } if !(k.is_finite() && k > 0.0) => {
            return Err(option(
                "loss",
                format!("Huber k must be finite and > 0, got {k}"),
            ));
        }
        _ => {}
    }
    if let Some(s) = opts.robust_scale {
        if !(s.is_finite() && s > 0.0) {
            return Err(option(
                "robust_scale",
                format!("must be finite and > 0, got {s}"),
            ));
        }
    }
    if opts.max_iterations == 0 {
        return Err(option("max_iterations", "must be ≥ 1"));
    }
    if let Some(b) = &opts.bounds {
        if b.len() != np {
            return Err(crate::error::shape(
                "bounds",
                format!("length {np} (one per model parameter)"),
                b.len().to_string(),
            ));
        }
        if let Some(i) = b.iter().position(|v| v.is_nan() || *v < 0.0) {
            return Err(option(
                "bounds",
                format!("bound {} is {}: must be ≥ 0 (or +inf)", i + 1, b[i]),
            ));
        }
    }
    Ok(())
}

/// Median of χ²_d (Wilson–Hilferty).
fn chi2_median(d: usize) -> f64 {
    let d = d.max(1) as f64;
    d * (1.0 - 2.0 / (9.0 * d)).powi(3)
}

/// Upper-tail standard normal quantile: `P(Z > z) = q` (Abramowitz & Stegun 26.2.23, |error| < 4.5e-4).
fn z_upper(q: f64) -> f64 {
    let q = q.clamp(1e-300, 0.5);
    let t = (-2.0 * q.ln()).sqrt();
    t - (2.515517 + 0.802853 * t + 0.010328 * t * t)
        / (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t)
}

/// Upper-tail quantile of χ²_d with tail probability q (Wilson–Hilferty).
fn chi2_upper(d: usize, q: f64) -> f64 {
    let d = d.max(1) as f64;
    let a = 2.0 / (9.0 * d);
    d * (1.0 - a + z_upper(q) * a.sqrt()).powi(3)
}

/// Family-wise false-alarm probability of the outlier report under Gaussian noise.
const OUTLIER_ALPHA: f64 = 0.01;

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// σ-weighted block norms of raw residuals.
fn block_norms<M: Model + ?Sized>(model: &M, r: &[f64]) -> Vec<f64> {
    let sig = model.sigmas();
    let mut out = Vec::with_capacity(model.blocks().len());
    let mut row = 0;
    for b in model.blocks() {
        let mut acc = 0.0;
        for i in row..row + b.rows() {
            let v = match sig {
                Some(s) => r[i] / s[i],
                None => r[i],
            };
            acc += v * v;
        }
        out.push(acc.sqrt());
        row += b.rows();
    }
    out
}

/// Robust scale, weights and outliers from block norms; `p` parameters were fitted.
fn robust_weights<M: Model + ?Sized>(
    model: &M,
    t: &[f64],
    loss: Loss,
    fixed_scale: Option<f64>,
    p: usize,
) -> (f64, Vec<f64>, Vec<usize>) {
    let dims: Vec<usize> = model.blocks().iter().map(|b| b.rows()).collect();
    let s = match fixed_scale {
        Some(s) => s,
        None => {
            let mut u: Vec<f64> = t
                .iter()
                .zip(&dims)
                .map(|(ti, &d)| ti / chi2_median(d).sqrt())
                .collect();
            // Fitted residuals are smaller than the noise: correct by √(m / (m − p)).
            let m = model.n_residuals();
            let corr = if m > p {
                (m as f64 / (m - p) as f64).sqrt()
            } else {
                1.0
            };
            median(&mut u) * corr
        }
    };
    let q = OUTLIER_ALPHA / t.len().max(1) as f64;
    let s_eff = if s > 0.0 { s } else { f64::MIN_POSITIVE };
    let w = t
        .iter()
        .zip(&dims)
        .map(|(&ti, &d)| {
            let u = ti / s_eff;
            let c = match loss {
                Loss::Squared => return 1.0,
                Loss::Huber { k } => k * (d as f64).sqrt(),
                Loss::L1 => 0.01,
            };
            if u <= c {
                1.0
            } else {
                c / u
            }
        })
        .collect();
    let outliers = t
        .iter()
        .zip(&dims)
        .enumerate()
        .filter(|(_, (&ti, &d))| s > 0.0 && (ti / s).powi(2) > chi2_upper(d, q))
        .map(|(b, _)| b)
        .collect();
    (s, w, outliers)
}

/// Identify the free parameters of `model`.
///
/// Starts from the parameters' current values. Refuses (unless `options.subspace`) when the data do not determine
/// every free parameter, see [`IdentifyError::RankDeficient`].
///
/// # Errors
/// [`IdentifyError::RankDeficient`], [`IdentifyError::NotConverged`], [`IdentifyError::Diverged`]; option, shape
/// and model errors.
///
/// # Example
/// ```
/// use kinecal_identify::{identify, measure::PositionModel, Options};
/// let nominal = kinecal_kinematics::builtin::load("kuka_kr6_r700_sixx").unwrap();
/// let k = |n: &str| nominal.param_index(n).unwrap();
/// let mut v = nominal.values();
/// v[k("j3.a")] += 1e-4;
/// v[k("j4.d")] -= 2e-4;
/// let truth = nominal.with_values(&v).unwrap();
/// let prog = kinecal_kinematics::Program::new(&truth, Default::default(), &[]).unwrap();
/// let q: Vec<f64> = (0..60).flat_map(|i| (0..6).map(move |j| ((7 * i + 3 * j) % 11) as f64 * 0.1 - 0.5)).collect();
/// let mut p = vec![0.0; 180];
/// kinecal_kinematics::eval::positions_batch(&prog, &q, &mut p).unwrap();
/// let model = PositionModel::new(&nominal, &q, &p).unwrap();
/// let opts = Options { free: Some(vec![k("j2.a"), k("j3.a"), k("j4.d")]), ..Default::default() };
/// let res = identify(&model, &opts).unwrap();
/// assert!((res.x[k("j3.a")] - v[k("j3.a")]).abs() < 1e-9);
/// assert!(res.fully_identified);
/// ```
pub fn identify<M: Model + ?Sized>(model: &M, options: &Options) -> Result<Identification> {
    check_model(model)?;
    let params = model.parameters();
    let np = params.len();
    validate(options, np)?;
    let free = free_set(model, options.free.as_deref())?;
    let names: Vec<String> = free.iter().map(|&k| params[k].name.clone()).collect();
    let nominal: Vec<f64> = free.iter().map(|&k| params[k].nominal).collect();
    let x0: Vec<f64> = params.iter().map(|p| p.value).collect();
    crate::error::check_finite("initial parameter values", &x0, 1)?;
    let (lo, hi, bounded) = match &options.bounds {
        Some(b) => {
            let lo = free.iter().map(|&k| params[k].nominal - b[k]).collect();
            let hi = free.iter().map(|&k| params[k].nominal + b[k]).collect();
            (lo, hi, free.iter().any(|&k| b[k].is_finite()))
        }
        None => (
            vec![f64::NEG_INFINITY; free.len()],
            vec![f64::INFINITY; free.len()],
            false,
        ),
    };
    let gram = options.factorization.gram(
        model.n_residuals(),
        free.len(),
        options.threshold.needs_accuracy(),
    );
    let ctx = Ctx {
        model,
        opts: options,
        free: free.clone(),
        names: names.clone(),
        nominal,
        lo,
        hi,
        bounded,
        gram,
        fast: gram && !options.subspace && !matches!(options.method, Method::Svd),
    };
    let nb = model.blocks().len();
    let ones = vec![1.0; nb];

    // Identifiability at the start (all free parameters, unit robust weights).
    let all_cols: Vec<usize> = (0..free.len()).collect();
    let (r0, mut f0) = factor_cols(model, &x0, &free, &ones, ctx.gram, !ctx.fast)?;
    f0.ensure_analysis(options.threshold, options.weak_rtol)?;
    let before = from_factor(&f0, &names, options.threshold, options.weak_rtol);
    if !before.full_rank() && !options.subspace {
        return Err(ctx.rank_deficient(&f0, &all_cols));
    }
    let mut weights = ones.clone();
    let mut x = x0.clone();
    let first = ctx.run(&x, &weights, Some((f0.clone(), all_cols.clone())));
    let residuals_before = stats_of(model, &r0);

    // Solve, reweighting for robust losses.
    let mut iterations = 0;
    let mut reweightings = 0;
    let mut inner = first?;
    iterations += inner.iterations;
    let mut rr = vec![0.0; model.n_residuals()];
    model.residuals(&inner.x, &mut rr)?;
    let (mut scale, _, _) = robust_weights(
        model,
        &block_norms(model, &rr),
        Loss::Squared,
        options.robust_scale,
        free.len(),
    );
    let mut outliers = Vec::new();
    if options.loss != Loss::Squared {
        let dscale: Vec<f64> = free.iter().enumerate().map(|(c, _)| f0.scale[c]).collect();
        loop {
            let t = block_norms(model, &rr);
            let (s, w, out) =
                robust_weights(model, &t, options.loss, options.robust_scale, free.len());
            scale = s;
            outliers = out;
            let dw = w
                .iter()
                .zip(&weights)
                .fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
            let dx = free
                .iter()
                .enumerate()
                .map(|(c, &k)| ((inner.x[k] - x[k]) * dscale[c]).powi(2))
                .sum::<f64>()
                .sqrt();
            let xn = free
                .iter()
                .enumerate()
                .map(|(c, &k)| (inner.x[k] * dscale[c]).powi(2))
                .sum::<f64>()
                .sqrt();
            x = inner.x.clone();
            if reweightings > 0 && (dw <= 1e-9 || dx <= options.xtol * (xn + options.xtol)) {
                break;
            }
            if reweightings >= options.max_reweightings {
                return Err(IdentifyError::NotConverged {
                    iterations,
                    residual_norm: weighted_ss(&rr, &row_weights(model, &weights)).sqrt(),
                });
            }
            weights = w;
            reweightings += 1;
            inner = ctx.run(&x, &weights, None)?;
            iterations += inner.iterations;
            model.residuals(&inner.x, &mut rr)?;
        }
    }
    x = inner.x.clone();

    // Analysis, covariance and statistics at the solution.
    // `rr` holds the residuals at the solution.
    let rf = rr;
    let mut ff = match inner.last {
        (f, cols) if cols.len() == free.len() => f,
        _ => factor_cols(model, &x, &free, &weights, ctx.gram, true)?.1,
    };
    ff.ensure_analysis(options.threshold, options.weak_rtol)?;
    let after = from_factor(&ff, &names, options.threshold, options.weak_rtol);
    if ctx.fast && !after.full_rank() {
        // The fast path checks the rank at the start and here, at the solution.
        return Err(ctx.rank_deficient(&ff, &(0..free.len()).collect::<Vec<_>>()));
    }
    let n = free.len();
    let m = model.n_residuals();
    // Parameters held on a bound are not estimated by the data at the solution: the covariance is that of the other
    // free parameters (computed without the active columns); the active ones get no standard error.
    let active: Vec<bool> = (0..n)
        .map(|c| options.bounds.is_some() && (x[free[c]] <= ctx.lo[c] || x[free[c]] >= ctx.hi[c]))
        .collect();
    let inactive: Vec<usize> = (0..n).filter(|&c| !active[c]).collect();
    let full_scale = ff.scale.clone();
    let (mut f_in, a_in) = if inactive.len() == n {
        (ff, after.clone())
    } else {
        let sub: Vec<usize> = inactive.iter().map(|&c| free[c]).collect();
        let sub_names: Vec<String> = inactive.iter().map(|&c| names[c].clone()).collect();
        let f = factor_cols(model, &x, &sub, &weights, ctx.gram, true)?.1;
        let a = from_factor(&f, &sub_names, options.threshold, options.weak_rtol);
        (f, a)
    };
    let rank = a_in.rank;
    let dof = m.saturating_sub(rank);
    let sigma2 = if dof > 0 {
        f_in.rss / dof as f64
    } else {
        f64::NAN
    };
    let cov_in = f_in.covariance(rank)?;
    let mut cov = Mat::from_fn(n, n, |_, _| f64::NAN);
    let mut cov_subspace = Mat::from_fn(n, n, |_, _| 0.0);
    let ident_in = |c: usize| {
        inactive
            .iter()
            .position(|&i| i == c)
            .is_some_and(|k| a_in.is_identifiable(k))
    };
    for (ka, &a) in inactive.iter().enumerate() {
        for (kb, &b) in inactive.iter().enumerate() {
            let v = cov_in[(ka, kb)] * sigma2;
            cov_subspace[(a, b)] = v;
            if a_in.is_identifiable(ka) && a_in.is_identifiable(kb) {
                cov[(a, b)] = v;
            }
        }
    }
    let corr = Mat::from_fn(n, n, |a, b| {
        cov[(a, b)] / (cov[(a, a)] * cov[(b, b)]).sqrt()
    });
    let col_of: Vec<Option<usize>> = (0..np).map(|k| free.iter().position(|&f| f == k)).collect();
    let mut active_bounds = Vec::new();
    let parameters: Vec<_> = params
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let c = col_of[k];
            let at_bound = c.is_some_and(|c| active[c]);
            if at_bound {
                active_bounds.push(p.name.clone());
            }
            let identifiable = c.is_some_and(|c| after.is_identifiable(c));
            let estimated = c.is_some_and(ident_in);
            ParamEstimate {
                name: p.name.clone(),
                unit: p.unit,
                nominal: p.nominal,
                initial: p.value,
                value: x[k],
                std_error: match c {
                    Some(c) if estimated && dof > 0 => Some(cov[(c, c)].sqrt()),
                    _ => None,
                },
                free: c.is_some(),
                identifiable,
                at_bound,
            }
        })
        .collect();
    let fully_identified = after.full_rank();
    let unidentifiable = if fully_identified {
        Vec::new()
    } else {
        after.combinations()
    };
    let residuals_after = stats_of(model, &rf);
    let residuals = rf;
    let mut message = format!(
        "converged ({:?}) after {} iterations{} with {:?}; rank {} of {} free parameters, {} equations",
        inner.convergence,
        iterations,
        if reweightings > 0 {
            format!(" and {reweightings} reweightings")
        } else {
            String::new()
        },
        options.method,
        rank,
        n,
        m
    );
    if !fully_identified {
        message.push_str(&format!(
            ". NOT FULLY IDENTIFIED: the update was confined to the identifiable subspace; the data do not \
             determine: {}",
            unidentifiable.join("; ")
        ));
    }
    if !after.weak_directions.is_empty() {
        message.push_str(&format!(
            ". Weakly identifiable (condition > {:.0e}): {}",
            1.0 / options.weak_rtol,
            after
                .weak_directions
                .iter()
                .map(|d| d.description.clone())
                .collect::<Vec<_>>()
                .join("; ")
        ));
    }
    if !outliers.is_empty() {
        message.push_str(&format!(". {} outlier point(s)", outliers.len()));
    }
    Ok(Identification {
        x,
        parameters,
        free,
        covariance: cov,
        correlation: corr,
        sigma2,
        dof,
        before,
        after,
        residuals_before,
        residuals_after,
        iterations,
        reweightings,
        convergence: inner.convergence,
        fully_identified,
        unidentifiable,
        message,
        method: options.method,
        loss: options.loss,
        weights,
        residuals,
        robust_scale: scale,
        outliers,
        active_bounds,
        cov_subspace,
        scale: full_scale,
    })
}
