//! The [`Model`] trait: all the identification engine knows about a calibration problem (DESIGN.md §1).
//!
//! A model is a parameter vector with names, units, nominal values and an identify mask, plus a function that returns
//! the stacked residuals of a data set and their Jacobian. Serial-robot measurement models ([`crate::measure`]) are
//! one family; a fixed unknown point (sphere in a socket: the point's coordinates are extra parameters, see
//! [`crate::measure::TargetModel::with_unknown_targets`]), a known distance between two measured points, plane contact
//! and the Delta robot's closure equations fit the same trait: they declare their own parameters (robot geometry plus
//! any unknown frames, points or planes), their residual blocks, and compute residuals and Jacobian.
//!
//! # Conventions
//! * Residual `r = measured − predicted` (for implicit models such as closure equations: `r = −g(x)`, the value the
//!   equation should have, 0, minus what it has).
//! * Jacobian `J = ∂predicted/∂x = −∂r/∂x`, so that the Gauss–Newton step solves `J·Δx ≈ r` (Hayes' `Δρ = J⁺Δx`).
//! * Residuals are grouped into consecutive [`BlockKind`] blocks ("points": a 3-row position, a 6-row pose, or
//!   anything else); statistics, robust weights and outlier reports work per block.
//! * Optional per-row standard deviations [`Model::sigmas`] (in the row's unit) weight the rows by `1/σ`; without them
//!   every row has weight 1 in its SI unit.

use crate::error::{check_finite, shape, IdentifyError, Result};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, Par};
pub use kinecal_kinematics::{Parameter, Unit};

/// What a block of consecutive residual rows is: the unit of statistics and robust weighting ("a point").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlockKind {
    /// Three rows: a position (or displacement) error, metres.
    Position,
    /// Six rows `[dp; dω]`: position error (m) then rotation-vector error (rad), world frame.
    Pose,
    /// `rows` rows of one unit: e.g. a distance or plane-contact error (1 row, m), closure equations.
    Other {
        /// Number of rows.
        rows: usize,
        /// Unit of the rows.
        unit: Unit,
    },
}

impl BlockKind {
    /// Number of residual rows of the block.
    pub fn rows(self) -> usize {
        match self {
            BlockKind::Position => 3,
            BlockKind::Pose => 6,
            BlockKind::Other { rows, .. } => rows,
        }
    }
}

/// A calibration problem: parameters, residuals and their Jacobian for one data set.
///
/// Implementations are immutable values; the engine calls [`Model::residuals`] and [`Model::jacobian`] with trial
/// parameter vectors `x` holding one value per [`Model::parameters`] entry.
pub trait Model {
    /// All parameters, including any the model adds itself (unknown frames, points, planes). Their `identify` flags
    /// are the default free set; `value` is the starting point.
    fn parameters(&self) -> &[Parameter];

    /// Number of residual rows.
    fn n_residuals(&self) -> usize;

    /// Residual blocks in row order; their row counts sum to [`Model::n_residuals`].
    fn blocks(&self) -> &[BlockKind];

    /// Standard deviation of each residual row (its unit), or `None` for unit weights.
    fn sigmas(&self) -> Option<&[f64]> {
        None
    }

    /// Residuals `r = measured − predicted` at `x` (one value per parameter) into `r` (length
    /// [`Model::n_residuals`]).
    ///
    /// # Errors
    /// Shape errors for wrong lengths; model-specific errors for values the model cannot evaluate.
    fn residuals(&self, x: &[f64], r: &mut [f64]) -> Result<()>;

    /// Residuals at `x` into `r`, and the Jacobian `J = ∂predicted/∂x = −∂r/∂x` of the parameters `free` (indices
    /// into [`Model::parameters`]) into `jac` (`n_residuals × free.len()`; column `k` is parameter `free[k]`).
    ///
    /// # Errors
    /// As [`Model::residuals`], and a shape error if `jac` has the wrong shape.
    fn jacobian(
        &self,
        x: &[f64],
        free: &[usize],
        r: &mut [f64],
        jac: MatMut<'_, f64>,
    ) -> Result<()>;

    /// Residuals at `x` into `r`, and the Gram matrix of the row-weighted Jacobian of `free` and residuals,
    /// `gram = [W J | W r]ᵀ [W J | W r]` (`(k + 1) × (k + 1)`, `k = free.len()`, both triangles), with
    /// `W = diag(row_weights)` (`None`: unit weights).
    ///
    /// The engine's normal-equation path (tall problems, [`crate::Factorization::Gram`]) calls only this. The
    /// default forms `J` with [`Model::jacobian`]; a model may fuse the two so that `J` is never stored (and
    /// parallelise over configurations: the serial measurement models do). Implementations must give the same
    /// result, up to rounding, for any thread count.
    ///
    /// # Errors
    /// As [`Model::jacobian`]; a shape error if `gram` or `row_weights` have the wrong size.
    fn normal_equations(
        &self,
        x: &[f64],
        free: &[usize],
        row_weights: Option<&[f64]>,
        r: &mut [f64],
        gram: MatMut<'_, f64>,
    ) -> Result<()> {
        dense_normal_equations(self, x, free, row_weights, r, gram)
    }
}

/// [`Model::normal_equations`] through the dense Jacobian of [`Model::jacobian`]: the trait's default, and the
/// fallback of models whose fused path does not cover every parameter set. For implementers.
///
/// # Errors
/// As [`Model::normal_equations`].
pub fn dense_normal_equations<M: Model + ?Sized>(
    model: &M,
    x: &[f64],
    free: &[usize],
    row_weights: Option<&[f64]>,
    r: &mut [f64],
    gram: MatMut<'_, f64>,
) -> Result<()> {
    let m = model.n_residuals();
    let k = free.len();
    check_gram_call(m, k, row_weights, &gram)?;
    let mut a = Mat::<f64>::zeros(m, k + 1);
    model.jacobian(x, free, r, a.as_mut().subcols_mut(0, k))?;
    gram_of(a.as_mut(), r, row_weights, gram)
}

/// `gram = [W J | W r]ᵀ [W J | W r]` for `a = [J | ·]` (`m × (k + 1)`, the last column is overwritten with `r`):
/// the default [`Model::normal_equations`] once `J` is formed. For implementers.
///
/// # Errors
/// A shape error for inconsistent sizes.
pub fn gram_of(
    mut a: MatMut<'_, f64>,
    r: &[f64],
    row_weights: Option<&[f64]>,
    gram: MatMut<'_, f64>,
) -> Result<()> {
    let m = a.nrows();
    let k = a.ncols().saturating_sub(1);
    if r.len() != m || a.ncols() == 0 {
        return Err(shape("r", format!("length {m}"), r.len().to_string()));
    }
    check_gram_call(m, k, row_weights, &gram)?;
    for i in 0..m {
        a[(i, k)] = r[i];
    }
    if let Some(w) = row_weights {
        for c in 0..=k {
            for (v, wi) in a.rb_mut().col_mut(c).iter_mut().zip(w) {
                *v *= wi;
            }
        }
    }
    let par = if m * (k + 1) >= 100_000 {
        faer::get_global_parallelism()
    } else {
        Par::Seq
    };
    faer::linalg::matmul::matmul(gram, Accum::Replace, a.rb().transpose(), a.rb(), 1.0, par);
    Ok(())
}

/// Check the sizes of a [`Model::normal_equations`] call: `m` residual rows, `k` free columns. For implementers.
///
/// # Errors
/// [`IdentifyError::ShapeMismatch`] naming `row_weights` or `gram`.
pub fn check_gram_call(
    m: usize,
    k: usize,
    row_weights: Option<&[f64]>,
    gram: &MatMut<'_, f64>,
) -> Result<()> {
    if let Some(w) = row_weights {
        if w.len() != m {
            return Err(shape(
                "row_weights",
                format!("length {m}"),
                w.len().to_string(),
            ));
        }
    }
    if gram.nrows() != k + 1 || gram.ncols() != k + 1 {
        return Err(shape(
            "gram",
            format!("shape ({}, {})", k + 1, k + 1),
            format!("({}, {})", gram.nrows(), gram.ncols()),
        ));
    }
    Ok(())
}

/// Check the arguments of a [`Model`] call: `x` length and finiteness, `r` length, and (if given) the Jacobian shape
/// and the `free` indices. For implementers.
///
/// # Errors
/// [`IdentifyError::ShapeMismatch`], [`IdentifyError::NonFinite`] or [`IdentifyError::InvalidData`] naming the
/// argument.
pub fn check_call<M: Model + ?Sized>(
    model: &M,
    x: &[f64],
    r: &[f64],
    jac: Option<(&[usize], usize, usize)>,
) -> Result<()> {
    let np = model.parameters().len();
    if x.len() != np {
        return Err(shape(
            "x",
            format!("length {np} (one per parameter)"),
            x.len().to_string(),
        ));
    }
    check_finite("x", x, 1)?;
    let m = model.n_residuals();
    if r.len() != m {
        return Err(shape("r", format!("length {m}"), r.len().to_string()));
    }
    if let Some((free, nrows, ncols)) = jac {
        if nrows != m || ncols != free.len() {
            return Err(shape(
                "jac",
                format!("shape ({m}, {})", free.len()),
                format!("({nrows}, {ncols})"),
            ));
        }
        check_free(free, np)?;
    }
    Ok(())
}

/// Check the arguments of a [`Model::normal_equations`] call: those of [`check_call`], the `free` indices and the
/// sizes of `row_weights` and `gram` ([`check_gram_call`]). For implementers.
///
/// # Errors
/// As [`check_call`] and [`check_gram_call`].
pub fn check_normal_call<M: Model + ?Sized>(
    model: &M,
    x: &[f64],
    free: &[usize],
    row_weights: Option<&[f64]>,
    r: &[f64],
    gram: &MatMut<'_, f64>,
) -> Result<()> {
    check_call(model, x, r, None)?;
    check_free(free, model.parameters().len())?;
    check_gram_call(model.n_residuals(), free.len(), row_weights, gram)
}

/// Check that `free` holds distinct parameter indices below `np`.
pub(crate) fn check_free(free: &[usize], np: usize) -> Result<()> {
    let mut seen = vec![false; np];
    for &k in free {
        if k >= np {
            return Err(crate::error::data(
                "free",
                format!("parameter index {k} out of range (model has {np} parameters)"),
            ));
        }
        if seen[k] {
            return Err(crate::error::data(
                "free",
                format!("parameter index {k} listed twice"),
            ));
        }
        seen[k] = true;
    }
    Ok(())
}

/// Check a model's self-description: blocks sum to the residual count, sigmas positive and finite.
pub(crate) fn check_model<M: Model + ?Sized>(model: &M) -> Result<()> {
    let m = model.n_residuals();
    let rows: usize = model.blocks().iter().map(|b| b.rows()).sum();
    if rows != m {
        return Err(shape(
            "blocks",
            format!("row counts summing to n_residuals = {m}"),
            rows.to_string(),
        ));
    }
    if let Some(s) = model.sigmas() {
        if s.len() != m {
            return Err(shape("sigmas", format!("length {m}"), s.len().to_string()));
        }
        check_sigmas(s)?;
    }
    Ok(())
}

/// The index of the first σ that is not positive and finite.
pub(crate) fn bad_sigma(s: &[f64]) -> Option<usize> {
    s.iter().position(|v| !(v.is_finite() && *v > 0.0))
}

/// The one check of measurement standard deviations: every σ positive and finite. The error names the residual row
/// (1-based) in words and its block's first row as the data row is not known here.
pub(crate) fn check_sigmas(s: &[f64]) -> Result<()> {
    match bad_sigma(s) {
        Some(i) => Err(IdentifyError::InvalidData {
            what: "sigma".into(),
            row: None,
            reason: format!(
                "σ must be positive and finite, got {} on residual row {}",
                s[i],
                i + 1
            ),
        }),
        None => Ok(()),
    }
}

/// Central-difference Jacobian `−∂r/∂x` of the parameters `free` at `x`, with step `h·max(1, |x_k|)`: the reference
/// an analytic [`Model::jacobian`] is tested against.
///
/// # Errors
/// Whatever [`Model::residuals`] returns.
pub fn numerical_jacobian<M: Model + ?Sized>(
    model: &M,
    x: &[f64],
    free: &[usize],
    h: f64,
) -> Result<Mat<f64>> {
    let m = model.n_residuals();
    check_free(free, model.parameters().len())?;
    let mut jac = Mat::zeros(m, free.len());
    let mut rp = vec![0.0; m];
    let mut rm = vec![0.0; m];
    let mut xp = x.to_vec();
    for (c, &k) in free.iter().enumerate() {
        let step = h * x[k].abs().max(1.0);
        xp[k] = x[k] + step;
        model.residuals(&xp, &mut rp)?;
        xp[k] = x[k] - step;
        model.residuals(&xp, &mut rm)?;
        xp[k] = x[k];
        for i in 0..m {
            jac[(i, c)] = -(rp[i] - rm[i]) / (2.0 * step);
        }
    }
    Ok(jac)
}

/// The error for a name or pattern that matches none of `params`, listing some of the known names.
fn unknown_parameter(params: &[Parameter], name: &str) -> IdentifyError {
    let mut known: Vec<&str> = params.iter().take(12).map(|p| p.name.as_str()).collect();
    if params.len() > 12 {
        known.push("…");
    }
    IdentifyError::UnknownParameter {
        name: name.to_string(),
        known: known.join(", "),
    }
}

/// Indices of the parameters whose names match any of `patterns` (`*` matches any run of characters, e.g.
/// `j*.theta`, `base.*`, `target.*`), in model order.
///
/// # Errors
/// [`IdentifyError::UnknownParameter`] for a pattern that matches nothing.
pub fn select(params: &[Parameter], patterns: &[impl AsRef<str>]) -> Result<Vec<usize>> {
    let mut hit = vec![false; params.len()];
    // Plain names (the usual case: a free list) by one lookup each instead of a pattern match against every name.
    let by_name: std::collections::HashMap<&str, usize> = if patterns.len() > 4 {
        params
            .iter()
            .enumerate()
            .map(|(i, p)| (p.name.as_str(), i))
            .collect()
    } else {
        Default::default()
    };
    for pat in patterns {
        let pat = pat.as_ref();
        if !by_name.is_empty() && !pat.contains('*') {
            match by_name.get(pat) {
                Some(&i) => hit[i] = true,
                None => return Err(unknown_parameter(params, pat)),
            }
            continue;
        }
        let mut any = false;
        for (i, p) in params.iter().enumerate() {
            if kinecal_kinematics::robot::glob_match(pat, &p.name) {
                hit[i] = true;
                any = true;
            }
        }
        if !any {
            return Err(unknown_parameter(params, pat));
        }
    }
    Ok((0..params.len()).filter(|&i| hit[i]).collect())
}

/// The bounds vector of [`crate::Options::bounds`] (one entry per parameter, `+∞` for none) from `(name, e)` pairs:
/// `|x − nominal| ≤ e` in the parameter's SI unit. Only free parameters (`free`, or those marked `identify`) can be
/// bounded.
///
/// # Errors
/// [`IdentifyError::UnknownParameter`] for an unknown name; [`IdentifyError::InvalidOption`] for a parameter that is
/// not free or a bound that is negative or not finite.
pub fn bounds_by_name(
    params: &[Parameter],
    free: Option<&[usize]>,
    bounds: &[(String, f64)],
) -> Result<Vec<f64>> {
    let marked: Vec<usize> = (0..params.len()).filter(|&k| params[k].identify).collect();
    let free = free.unwrap_or(&marked);
    let mut out = vec![f64::INFINITY; params.len()];
    for (name, e) in bounds {
        let k = params
            .iter()
            .position(|p| &p.name == name)
            .ok_or_else(|| unknown_parameter(params, name))?;
        if !free.contains(&k) {
            return Err(crate::error::option(
                "bounds",
                format!("`{name}` is not identified (fixed parameters cannot be bounded)"),
            ));
        }
        if !(e.is_finite() && *e >= 0.0) {
            return Err(crate::error::option(
                "bounds",
                format!("the bound of `{name}` must be finite and ≥ 0, got {e}"),
            ));
        }
        out[k] = *e;
    }
    Ok(out)
}
