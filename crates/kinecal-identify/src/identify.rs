//! [`identify`]: the identifiability at the start, the solver (reweighted for robust losses), and the analysis,
//! covariance and statistics at the solution.
//!
//! All solvers work on the weighted (`1/σ` per row, times `√w` of the robust weight of the block), column-scaled
//! Jacobian `J_s = J_w D⁻¹` (unit columns, see [`crate::analysis`]) and its SVD `J_s = U S Vᵀ`, obtained without
//! forming `U` — from the Householder QR of `[J_s | r_w]` and the SVD of its small triangular factor, or, for tall
//! problems under the default relative rank tolerance, from the Gram matrix `[J_s | r_w]ᵀ[J_s | r_w]` and its
//! eigendecomposition ([`crate::Factorization`]); `g = Uᵀ r_w`. `D` holds the current column norms, re-evaluated at
//! every iterate (so LM's damping is Marquardt's and scale-invariant).
//!
//! On the Gram path the model supplies the normal equations directly ([`Model::normal_equations`]: the serial
//! measurement models fuse Jacobian and product chunk by chunk, in parallel, never storing `J`), and LM and
//! Tikhonov without `subspace` take their steps by a Cholesky factorisation of `J_sᵀJ_s + μI` (all directions: the
//! problem is full rank or refused). The spectrum — singular values, null and weak directions, the rank test — is
//! then computed at the start and at the solution only, and a problem that is rank deficient at either is refused.
//! While steps still reduce the cost by more than 0.1 %, LM evaluates each trial point with its normal equations at
//! once (a trial is almost always accepted there); near the optimum, trials cost one residual evaluation.
//! With `r` the identifiable rank (all singular values above the threshold):
//! * **SVD** (Hayes 2002): `δ_s = Σ_{i≤r} v_i g_i / s_i`, i.e. `Δρ = V Σ⁺ Uᵀ Δx` with the singular values below
//!   the threshold annihilated; every step is taken.
//! * **LM** (default): `δ_s = Σ_{i≤r} v_i s_i g_i / (s_i² + μ)`: Marquardt's diagonal scaling, since `μ I` in the
//!   scaled space is `μ diag(JᵀJ)` in parameter space. Steps are accepted when the actual reduction of the weighted
//!   sum of squares is more than 10⁻⁴ of the predicted one; μ is updated by Nielsen's rule
//!   (`μ ← μ·max(1/3, 1 − (2ρ − 1)³)` on success, `μ ← μ·ν, ν ← 2ν` on failure), `μ₀ = 10⁻⁶ s_1²` (calibration starts
//!   close to the answer).
//! * **Tikhonov** (damped least squares): `δ_s = (J_sᵀJ_s + λI)⁻¹(J_sᵀ r_w − λ z)` with fixed λ (relative to the
//!   unit columns) and `z = D (x − x_nominal)` when pulling towards nominal, else `z = 0` (then the fixed point is
//!   the ordinary least-squares optimum and λ only damps the steps); every step is taken.
//!
//! Convergence (any of): weighted residual norm `≤ κ` (Hayes' test, evaluated on the *actual* residual at the new
//! parameters — the linearised `‖JΔρ − Δx‖` is ≈ 0 after the first step of a noise-free problem, long before the
//! non-linear problem has converged); scaled step `‖D δ‖ ≤ xtol (‖D x‖ + xtol)`; relative reduction of the sum of
//! squares (actual and predicted) `≤ ftol`; largest cosine between a Jacobian column and the residual `≤ gtol`; for
//! LM, a rejected step already below the step tolerance ("no further reduction possible"). Otherwise
//! [`IdentifyError::NotConverged`]; a residual that grows by 10¹² or becomes non-finite in the undamped solvers is
//! [`IdentifyError::Diverged`].
//!
//! **Bounds**: `|x_k − nominal_k| ≤ e_k`, by projection with an active set. At each iterate a parameter at a bound
//! whose descent direction (the gradient `Jᵀ r_w` component) points out of the box is *active* and held fixed; the
//! step is computed for the others, the trial point is projected onto the box, and its predicted reduction is
//! recomputed for the projected step. Iterates are always feasible.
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

use crate::alloc;
use crate::analysis::{from_factor, Identifiability};
use crate::error::{IdentifyError, Result};
use crate::evaluate::{factor_cols, free_set, row_weights, weighted_ss};
use crate::linalg::Factor;
use crate::model::{check_model, Model};
use crate::options::{validate, Loss, Options};
use crate::result::{Convergence, Estimate, Identification};
use crate::robust::{block_norms, robust_weights};
use crate::solver::{Ctx, Inner};
use crate::stats::stats_of;
use faer::Mat;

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
    let ctx = context(model, options)?;
    let free = &ctx.free;
    let x0: Vec<f64> = model.parameters().iter().map(|p| p.value).collect();
    let ones = alloc::filled("block weights", 1.0, model.blocks().len())?;

    // Identifiability at the start (all free parameters, unit robust weights).
    let all_cols: Vec<usize> = (0..free.len()).collect();
    let (r0, mut f0) = factor_cols(model, &x0, free, &ones, ctx.gram, !ctx.fast)?;
    let before = from_factor(&mut f0, &ctx.names, options.threshold, options.weak_rtol)?;
    if !before.full_rank() && !options.subspace {
        return Err(ctx.rank_deficient(&mut f0, &all_cols));
    }
    let column_scale = f0.scale.clone();
    let stats_before = stats_of(model, &r0)?;
    let first = ctx.run(&x0, &ones, Some((f0, all_cols, r0)))?;
    let solved = reweight(&ctx, first, &column_scale)?;
    finish(&ctx, solved, before, stats_before)
}

/// Check the model and options and set up the solver context.
fn context<'a, M: Model + ?Sized>(model: &'a M, options: &'a Options) -> Result<Ctx<'a, M>> {
    check_model(model)?;
    let params = model.parameters();
    validate(options, params.len())?;
    let free = free_set(model, options.free.as_deref())?;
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
    Ok(Ctx {
        model,
        opts: options,
        names: free.iter().map(|&k| params[k].name.clone()).collect(),
        nominal: free.iter().map(|&k| params[k].nominal).collect(),
        free,
        lo,
        hi,
        bounded,
        gram,
        fast: gram && !options.subspace && !matches!(options.method, crate::Method::Svd),
    })
}

/// Below this robust per-row scale (in σ units, when the data carry σ) the residuals of a squared-loss fit are
/// treated as rounding noise and no suspect is reported.
const SUSPECT_SCALE_FLOOR_SIGMA: f64 = 1e-6;
/// The same floor without σ (metres or radians): 0.1 nm.
const SUSPECT_SCALE_FLOOR_SI: f64 = 1e-10;

/// What the solver phase hands to the analysis at the solution.
struct Solved {
    inner: Inner,
    iterations: usize,
    reweightings: usize,
    weights: Vec<f64>,
    /// Residuals at the solution.
    residuals: Vec<f64>,
    robust_scale: f64,
    outliers: Vec<usize>,
}

/// Run the robust reweighting from the first solution (squared loss: nothing to do but measure the scale).
fn reweight<M: Model + ?Sized>(ctx: &Ctx<'_, M>, first: Inner, dscale: &[f64]) -> Result<Solved> {
    let (model, options, free) = (ctx.model, ctx.opts, &ctx.free);
    let mut inner = first;
    let mut iterations = inner.iterations;
    let mut reweightings = 0;
    let mut weights = alloc::filled("block weights", 1.0, model.blocks().len())?;
    let mut rr = std::mem::take(&mut inner.residuals);
    let (mut scale, _, suspects) = robust_weights(
        model,
        &block_norms(model, &rr)?,
        Loss::Squared,
        options.robust_scale,
        free.len(),
    )?;
    // Squared loss: the same screen names suspects (not down-weighted), unless the scale is the rounding noise of
    // perfect simulated data (then nothing is an outlier).
    let floor = if model.sigmas().is_some() {
        SUSPECT_SCALE_FLOOR_SIGMA
    } else {
        SUSPECT_SCALE_FLOOR_SI
    };
    let mut outliers = if scale > floor { suspects } else { Vec::new() };
    if options.loss != Loss::Squared {
        let mut x = inner.x.clone();
        loop {
            let t = block_norms(model, &rr)?;
            let (s, w, out) =
                robust_weights(model, &t, options.loss, options.robust_scale, free.len())?;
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
                    residual_norm: weighted_ss(&rr, &row_weights(model, &weights)?).sqrt(),
                });
            }
            weights = w;
            reweightings += 1;
            inner = ctx.run(&x, &weights, None)?;
            iterations += inner.iterations;
            rr = std::mem::take(&mut inner.residuals);
        }
    }
    Ok(Solved {
        inner,
        iterations,
        reweightings,
        weights,
        residuals: rr,
        robust_scale: scale,
        outliers,
    })
}

/// Analysis, covariance and statistics at the solution.
fn finish<M: Model + ?Sized>(
    ctx: &Ctx<'_, M>,
    solved: Solved,
    before: Identifiability,
    residuals_before: crate::stats::ResidualStats,
) -> Result<Identification> {
    let (model, options, free, names) = (ctx.model, ctx.opts, &ctx.free, &ctx.names);
    let params = model.parameters();
    let np = params.len();
    let n = free.len();
    let m = model.n_residuals();
    let x = solved.inner.x.clone();
    let convergence: Convergence = solved.inner.convergence;
    let mut ff: Factor = match solved.inner.last {
        (f, cols) if cols.len() == n => f,
        _ => factor_cols(model, &x, free, &solved.weights, ctx.gram, true)?.1,
    };
    let after = from_factor(&mut ff, names, options.threshold, options.weak_rtol)?;
    if ctx.fast && !after.full_rank() {
        // The fast path checks the rank at the start and here, at the solution.
        return Err(ctx.rank_deficient(&mut ff, &(0..n).collect::<Vec<_>>()));
    }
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
        let mut f = factor_cols(model, &x, &sub, &solved.weights, ctx.gram, true)?.1;
        let a = from_factor(&mut f, &sub_names, options.threshold, options.weak_rtol)?;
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
    let parameters: Vec<Estimate> = params
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let c = col_of[k];
            let at_bound = c.is_some_and(|c| active[c]);
            if at_bound {
                active_bounds.push(p.name.clone());
            }
            let estimated = c.is_some_and(ident_in);
            let mut parameter = p.clone();
            parameter.value = x[k];
            parameter.identify = c.is_some();
            Estimate {
                parameter,
                initial: p.value,
                std_error: match c {
                    Some(c) if estimated && dof > 0 => Some(cov[(c, c)].sqrt()),
                    _ => None,
                },
                identifiable: c.is_some_and(|c| after.is_identifiable(c)),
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
    let mut message = format!(
        "converged after {} iterations{} ({}); rank {rank} of {n} free parameters, {m} equations",
        solved.iterations,
        if solved.reweightings > 0 {
            format!(" and {} reweightings", solved.reweightings)
        } else {
            String::new()
        },
        convergence.describe(),
    );
    if !fully_identified {
        message.push_str(&format!(
            "; NOT FULLY IDENTIFIED: {} combination(s) the data do not determine kept their starting values",
            unidentifiable.len()
        ));
    }
    Ok(Identification {
        x,
        parameters,
        free: free.clone(),
        covariance: cov,
        correlation: corr,
        sigma2,
        dof,
        before,
        after,
        residuals_before,
        residuals_after: stats_of(model, &solved.residuals)?,
        iterations: solved.iterations,
        reweightings: solved.reweightings,
        convergence,
        fully_identified,
        unidentifiable,
        message,
        method: options.method,
        loss: options.loss,
        weights: solved.weights,
        residuals: solved.residuals,
        robust_scale: solved.robust_scale,
        outliers: solved.outliers,
        active_bounds,
        cov_subspace,
        scale: full_scale,
    })
}
