//! The iteration of the solvers on the weighted, column-scaled Jacobian: Levenberg–Marquardt (trial steps accepted
//! or rejected) and the fixed-step solvers (Hayes' truncated SVD, Tikhonov: every step is taken), with box bounds by
//! projection and an active set. See the crate documentation of [`crate::identify`] for the formulas.

use crate::analysis::from_factor;
use crate::error::{IdentifyError, Result};
use crate::evaluate::{evaluate, evaluate_gram, row_weights, weighted_ss};
use crate::linalg::{factor, factor_from_gram, Factor};
use crate::model::Model;
use crate::options::{Method, Options};
use crate::result::Convergence;
use faer::Mat;

/// Initial LM damping relative to `s_1²`.
const MU0: f64 = 1e-6;

/// The fixed context of one identification: model, options, the free set and its bounds.
pub(crate) struct Ctx<'a, M: Model + ?Sized> {
    pub model: &'a M,
    pub opts: &'a Options,
    pub free: Vec<usize>,
    pub names: Vec<String>,
    pub nominal: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub bounded: bool,
    pub gram: bool,
    /// Gram path with Cholesky steps: LM or Tikhonov, refusing rank deficiency (no subspace): the spectrum is
    /// computed only at the start and at the solution.
    pub fast: bool,
}

/// The outcome of one solver run (one reweighting).
pub(crate) struct Inner {
    pub x: Vec<f64>,
    pub iterations: usize,
    pub convergence: Convergence,
    /// The factorisation at `x` (at the previous iterate when the last step was below the step tolerance) and its
    /// columns.
    pub last: (Factor, Vec<usize>),
    /// The (raw) residuals at `x`, from the evaluation that gave them: the analysis at the solution needs no
    /// further model evaluation.
    pub residuals: Vec<f64>,
}

/// One evaluation at an iterate: the factorisation, its columns (the free parameters not held at a bound) and the
/// raw residuals.
pub(crate) type At = (Factor, Vec<usize>, Vec<f64>);

/// A step of the scaled problem, or the end of the iteration.
enum Step {
    Take(Vec<f64>),
    Done(Convergence),
}

/// A trial point and what the linear model says of it.
struct Trial {
    x: Vec<f64>,
    /// Scaled step below the step tolerance.
    small_step: bool,
    /// Predicted reduction of the weighted sum of squares.
    pred: f64,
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

    /// The rank-deficiency error for the columns `cols` of the free set.
    pub fn rank_deficient(&self, f: &mut Factor, cols: &[usize]) -> IdentifyError {
        let names: Vec<String> = cols.iter().map(|&c| self.names[c].clone()).collect();
        match from_factor(f, &names, self.opts.threshold, self.opts.weak_rtol) {
            Ok(a) => {
                let blocks = self.model.blocks();
                let rows_per_point = blocks
                    .first()
                    .map(|b| b.rows())
                    .filter(|&r| blocks.iter().all(|b| b.rows() == r));
                IdentifyError::RankDeficient {
                    rank: a.rank,
                    n_params: a.n_params,
                    n_equations: a.n_equations,
                    sigma_min: a.singular_values.last().copied().unwrap_or(0.0),
                    rows_per_point,
                    summary: a.summary_lines(),
                    combinations: a.combinations(),
                }
            }
            Err(e) => e,
        }
    }

    /// Evaluate and factor at `x`: columns are the free parameters not held at a bound. The Gram path computes
    /// the spectral part unless the solver is in its fast (Cholesky) mode.
    fn factor_at(&self, x: &[f64], block_w: &[f64]) -> Result<At> {
        let n = self.free.len();
        let spectral = !self.fast;
        if self.gram {
            let (r, g) = evaluate_gram(self.model, x, &self.free, block_w)?;
            let m = self.model.n_residuals();
            let cols = self.inactive(x, |c| g[(c, n)]);
            if cols.len() == n {
                return Ok((factor_from_gram(g.as_ref(), m, spectral)?, cols, r));
            }
            let k = cols.len();
            let idx = |j: usize| if j < k { cols[j] } else { n };
            let sub = Mat::from_fn(k + 1, k + 1, |i, j| g[(idx(i), idx(j))]);
            return Ok((factor_from_gram(sub.as_ref(), m, spectral)?, cols, r));
        }
        let (r, a) = evaluate(self.model, x, &self.free, block_w)?;
        if !self.bounded {
            return Ok((factor(a)?, (0..n).collect(), r));
        }
        let cols = self.inactive(x, |c| {
            a.col(c)
                .iter()
                .zip(a.col(n).iter())
                .map(|(p, q)| p * q)
                .sum()
        });
        if cols.len() == n {
            return Ok((factor(a)?, cols, r));
        }
        let m = a.nrows();
        let mut sub = crate::alloc::mat("the stacked Jacobian", m, cols.len() + 1)?;
        for (j, &c) in cols.iter().chain(std::iter::once(&n)).enumerate() {
            sub.col_mut(j).copy_from(a.col(c));
        }
        Ok((factor(sub)?, cols, r))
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

    /// The scaled deviation from nominal `D (x − x_nominal)` of the columns `cols` (Tikhonov towards nominal).
    fn nominal_offset(&self, f: &Factor, cols: &[usize], x: &[f64]) -> Vec<f64> {
        cols.iter()
            .enumerate()
            .map(|(j, &c)| f.scale[j] * (x[self.free[c]] - self.nominal[c]))
            .collect()
    }

    /// The scaled step of the chosen method at the factorisation `f` (columns `cols`): by Cholesky in the fast
    /// mode, otherwise (and when Cholesky fails) from the spectrum truncated to the identifiable rank — refusing a
    /// deficient one unless `subspace`.
    fn step(&self, f: &mut Factor, cols: &[usize], x: &[f64], mu: f64) -> Result<Step> {
        let o = self.opts;
        let nsub = cols.len();
        if self.fast && f.n == nsub {
            let ds = match o.method {
                Method::Lm => f.lm_step_chol(mu),
                Method::Tikhonov {
                    lambda,
                    toward_nominal,
                } => {
                    let z = toward_nominal.then(|| self.nominal_offset(f, cols, x));
                    f.tikhonov_step_chol(lambda, z.as_deref())
                }
                Method::Svd => None,
            };
            if let Some(ds) = ds {
                return Ok(Step::Take(ds));
            }
        }
        f.spectral()?;
        let tau = o.threshold.absolute(f.s_max(), nsub);
        let rank = f.rank(tau);
        if rank < nsub && !o.subspace {
            return Err(self.rank_deficient(f, cols));
        }
        if rank == 0 {
            // Nothing the data can determine (e.g. every column zero): the start is the answer.
            return Ok(Step::Done(Convergence::SmallGradient));
        }
        Ok(Step::Take(match o.method {
            Method::Lm => f.lm_step(rank, mu)?,
            Method::Svd => f.gn_step(rank)?,
            Method::Tikhonov {
                lambda,
                toward_nominal,
            } => {
                let z = toward_nominal.then(|| self.nominal_offset(f, cols, x));
                f.tikhonov_step(rank, lambda, z.as_deref())?
            }
        }))
    }

    /// The (projected) trial point of the scaled step `ds` from `x`.
    fn trial(&self, f: &Factor, cols: &[usize], x: &[f64], ds: &[f64]) -> Trial {
        let o = self.opts;
        let mut xt = x.to_vec();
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
        Trial {
            small_step: step <= o.xtol * (xnorm + o.xtol),
            pred: f.predicted_reduction(&ps),
            x: xt,
        }
    }

    /// Iterate from `x0` with block weights `block_w`; `init` is the factorisation at `x0` if already known
    /// (unbounded problems only).
    pub fn run(&self, x0: &[f64], block_w: &[f64], init: Option<At>) -> Result<Inner> {
        let mut x = x0.to_vec();
        self.project(&mut x);
        let (mut f, cols, r) = match init {
            Some(at) if !self.bounded => at,
            _ => self.factor_at(&x, block_w)?,
        };
        if f.rss.sqrt() <= self.opts.kappa {
            return Ok(Inner {
                x,
                iterations: 0,
                convergence: Convergence::ResidualBelowKappa,
                last: (f, cols),
                residuals: r,
            });
        }
        f.values()?;
        match self.opts.method {
            Method::Lm => self.run_lm(x, block_w, (f, cols, r)),
            Method::Svd | Method::Tikhonov { .. } => self.run_fixed(x, block_w, (f, cols, r)),
        }
    }

    /// Levenberg–Marquardt: a trial is accepted when the actual reduction is more than 10⁻⁴ of the predicted one;
    /// μ follows Nielsen's rule.
    fn run_lm(&self, mut x: Vec<f64>, block_w: &[f64], at: At) -> Result<Inner> {
        let (mut f, mut cols, mut rx) = at;
        let o = self.opts;
        let wrow = row_weights(self.model, block_w)?;
        let mut cost = f.rss;
        let mut mu = MU0 * f.s_max() * f.s_max();
        let mut nu = 2.0;
        let mut rtrial = crate::alloc::zeros("residuals", self.model.n_residuals())?;
        // Fast mode: while steps still reduce the cost substantially, a trial point is evaluated with its
        // Jacobian straight away (it is almost always accepted); near the optimum only its residuals.
        let mut far = true;
        for it in 1..=o.max_iterations {
            let ds = match self.step(&mut f, &cols, &x, mu)? {
                Step::Take(ds) => ds,
                Step::Done(convergence) => {
                    return Ok(Inner {
                        x,
                        iterations: it - 1,
                        convergence,
                        last: (f, cols),
                        residuals: rx,
                    })
                }
            };
            let t = self.trial(&f, &cols, &x, &ds);
            let mut trial_factor = None;
            let ct = if self.fast && far && !t.small_step {
                match self.factor_at(&t.x, block_w) {
                    Ok(fc) if fc.0.rss.is_finite() => {
                        let c = fc.0.rss;
                        trial_factor = Some(fc);
                        c
                    }
                    Ok(_) | Err(IdentifyError::NonFinite { .. }) => f64::INFINITY,
                    Err(e) => return Err(e),
                }
            } else {
                match self
                    .model
                    .residuals(&t.x, &mut rtrial)
                    .map(|_| weighted_ss(&rtrial, &wrow))
                {
                    Ok(c) if c.is_finite() => c,
                    _ => f64::INFINITY,
                }
            };
            let actual = cost - ct;
            let rho = if t.pred > 0.0 { actual / t.pred } else { -1.0 };
            if rho > 1e-4 {
                x = t.x;
                let old = cost;
                if self.fast && trial_factor.is_none() && t.small_step {
                    // Converged on the step test: the normal equations at the previous iterate serve at this one
                    // (the parameters moved by less than `xtol`, relative); only the residual sum of squares is
                    // updated.
                    f.rss = ct;
                    return Ok(Inner {
                        x,
                        iterations: it,
                        convergence: Convergence::SmallStep,
                        last: (f, cols),
                        residuals: rtrial,
                    });
                }
                (f, cols, rx) = match trial_factor {
                    Some(fc) => fc,
                    None => self.factor_at(&x, block_w)?,
                };
                cost = f.rss;
                far = actual > 1e-3 * old;
                mu *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
                nu = 2.0;
                if let Some(c) = self.converged(&f, cost, old, actual, t.pred, t.small_step) {
                    return Ok(Inner {
                        x,
                        iterations: it,
                        convergence: c,
                        last: (f, cols),
                        residuals: rx,
                    });
                }
            } else {
                far = false;
                if t.small_step || t.pred <= f64::EPSILON * cost {
                    return Ok(Inner {
                        x,
                        iterations: it,
                        convergence: Convergence::NoFurtherReduction,
                        last: (f, cols),
                        residuals: rx,
                    });
                }
                mu *= nu;
                nu *= 2.0;
            }
        }
        Err(IdentifyError::NotConverged {
            iterations: o.max_iterations,
            residual_norm: cost.sqrt(),
        })
    }

    /// Hayes' truncated SVD and Tikhonov: every step is taken; a residual that grows by 10¹² or becomes non-finite
    /// is [`IdentifyError::Diverged`].
    fn run_fixed(&self, mut x: Vec<f64>, block_w: &[f64], at: At) -> Result<Inner> {
        let (mut f, mut cols, mut rx) = at;
        let o = self.opts;
        let mut cost = f.rss;
        let cost0 = cost;
        for it in 1..=o.max_iterations {
            let ds = match self.step(&mut f, &cols, &x, 0.0)? {
                Step::Take(ds) => ds,
                Step::Done(convergence) => {
                    return Ok(Inner {
                        x,
                        iterations: it - 1,
                        convergence,
                        last: (f, cols),
                        residuals: rx,
                    })
                }
            };
            let t = self.trial(&f, &cols, &x, &ds);
            x = t.x;
            let old = cost;
            let res = self.factor_at(&x, block_w);
            let bad = match &res {
                Ok((g, _, _)) => !g.rss.is_finite() || g.rss > 1e12 * (cost0 + f64::MIN_POSITIVE),
                Err(IdentifyError::NonFinite { .. }) => true,
                Err(_) => false,
            };
            if bad {
                return Err(IdentifyError::Diverged {
                    iterations: it,
                    residual_norm: res.map(|(g, _, _)| g.rss.sqrt()).unwrap_or(f64::NAN),
                    initial_residual_norm: cost0.sqrt(),
                });
            }
            (f, cols, rx) = res?;
            cost = f.rss;
            let actual = old - cost;
            if let Some(c) = self.converged(&f, cost, old, actual.abs(), t.pred.abs(), t.small_step)
            {
                return Ok(Inner {
                    x,
                    iterations: it,
                    convergence: c,
                    last: (f, cols),
                    residuals: rx,
                });
            }
        }
        Err(IdentifyError::NotConverged {
            iterations: o.max_iterations,
            residual_norm: cost.sqrt(),
        })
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
