//! The options, controls and results of a DETMAX run, and the checks of the options against a pool.

use crate::error::{option, Result};
use crate::indices::{Index, Indices};
use crate::pool::Pool;
use std::sync::atomic::AtomicBool;

/// How a start design is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Start {
    /// A few random candidates, then sequential best additions.
    Sequential,
    /// `n` random admissible candidates (the default: on the KR6 pools of the bench it needs ~35 % fewer sweeps
    /// over the pool than [`Start::Sequential`] for the same or a better O1).
    #[default]
    Random,
}

/// Per-group quotas: the number of configurations of each group in the selection.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Quota {
    /// The same number for every group (`n = k · groups`), e.g. 20 per datum ball.
    PerGroup(usize),
    /// One number per group (summing to `n`).
    Each(Vec<usize>),
}

/// DETMAX options. `DetmaxOptions::new(n)` gives O1, automatic starts, seed 0, random starts, excursions up to ±4.
#[derive(Clone, Debug, PartialEq)]
pub struct DetmaxOptions {
    /// Number of configurations to select.
    pub n: usize,
    /// The objective (see [`crate::indices()`]); O2–O5 use a D-criterion screening for additions (module docs).
    pub objective: Index,
    /// Independent starts, run in parallel; the best design is kept. `None` (the default): 2 for pools of 2 000
    /// candidates or more (the cores of the reference machine: each start costs a full run), more for small pools,
    /// where a start is cheap: `clamp(4000 / N, 2, 16)`.
    pub starts: Option<usize>,
    /// Seed: the same seed gives the same selection, whatever the number of threads.
    pub seed: u64,
    /// How start designs are built.
    pub start: Start,
    /// Largest excursion `K` (≥ 1): designs between `n − K` and `n + K` points are visited.
    pub max_excursion: usize,
    /// Limit on additions and removals per start (a safety net; the run reports whether it converged).
    pub max_moves: usize,
    /// Moves between refactorisations of `M` and recomputations of every `J̃_x M⁻¹ J̃_xᵀ`.
    pub refactor_every: usize,
    /// Candidates screened by the D-criterion before the exact O2–O5 evaluation of an addition.
    pub screen: usize,
    /// Per-group quotas (the pool needs groups).
    pub quota: Option<Quota>,
    /// Minimum joint-space distance between chosen configurations (Euclidean norm, rad or m; the pool needs joints).
    pub min_distance: Option<f64>,
}

impl DetmaxOptions {
    /// Defaults for selecting `n` configurations.
    pub fn new(n: usize) -> DetmaxOptions {
        DetmaxOptions {
            n,
            objective: Index::O1,
            starts: None,
            seed: 0,
            start: Start::Random,
            max_excursion: 4,
            max_moves: 1_000_000,
            refactor_every: 128,
            screen: 64,
            quota: None,
            min_distance: None,
        }
    }
}

/// Progress of a run, reported after every excursion and every 16 start additions.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// Which start.
    pub start: usize,
    /// Number of starts.
    pub starts: usize,
    /// Starts finished so far.
    pub finished: usize,
    /// Additions and removals of this start so far.
    pub moves: usize,
    /// Excursions of this start so far (0 while the start design is built).
    pub excursions: usize,
    /// Best objective of this start so far (`ln det M` for O1; NaN while the start is built).
    pub objective: f64,
}

/// Cancellation flag and progress callback of a run (both optional).
#[derive(Clone, Copy, Default)]
pub struct Control<'a> {
    /// Set to true (from any thread) to stop the run with [`DesignError::Cancelled`](crate::DesignError::Cancelled).
    pub cancel: Option<&'a AtomicBool>,
    /// Called from worker threads with the progress of each start.
    pub progress: Option<&'a (dyn Fn(&Progress) + Sync)>,
}

/// The outcome of one start.
#[derive(Clone, Debug, PartialEq)]
pub struct StartReport {
    /// Its selection (sorted pool indices).
    pub selected: Vec<usize>,
    /// Its objective (`ln det M` of the scaled information matrix for O1, the index itself otherwise).
    pub objective: f64,
    /// Additions and removals.
    pub moves: usize,
    /// Excursions.
    pub excursions: usize,
    /// Sweeps over the pool.
    pub sweeps: usize,
    /// Refactorisations of `M`.
    pub refactors: usize,
    /// Whether the excursion rule stopped it (false: `max_moves` reached).
    pub converged: bool,
}

/// A DETMAX selection.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// The chosen configurations, sorted pool indices.
    pub selected: Vec<usize>,
    /// The same in the unfiltered pool's numbering ([`Pool::origin`]).
    pub origin: Vec<usize>,
    /// Their exact observability indices (SVD of the scaled stacked Jacobian).
    pub indices: Indices,
    /// The objective used.
    pub objective: Index,
    /// The start that found it.
    pub best_start: usize,
    /// Every start's outcome.
    pub starts: Vec<StartReport>,
}

impl Selection {
    /// Additions and removals over all starts.
    pub fn moves(&self) -> usize {
        self.starts.iter().map(|s| s.moves).sum()
    }
}

/// Resolved per-group quotas.
fn quotas(pool: &Pool, o: &DetmaxOptions) -> Result<Option<Vec<usize>>> {
    let Some(q) = &o.quota else { return Ok(None) };
    let ng = pool.n_groups();
    if pool.groups().is_none() {
        return Err(option(
            "quota",
            "the pool has no groups (Pool::with_groups)",
        ));
    }
    let q = match q {
        Quota::PerGroup(k) => vec![*k; ng],
        Quota::Each(v) if v.len() == ng => v.clone(),
        Quota::Each(v) => {
            return Err(option(
                "quota",
                format!("{} quotas for {ng} groups", v.len()),
            ))
        }
    };
    if q.iter().sum::<usize>() != o.n {
        return Err(option(
            "quota",
            format!("quotas sum to {}, but n = {}", q.iter().sum::<usize>(), o.n),
        ));
    }
    let mut size = vec![0; ng];
    let mut must = vec![0; ng];
    for i in 0..pool.len() {
        if let Some(g) = pool.group(i) {
            size[g] += 1;
        }
    }
    for &i in pool.must_include() {
        if let Some(g) = pool.group(i) {
            must[g] += 1;
        }
    }
    for g in 0..ng {
        if q[g] > size[g] || must[g] > q[g] {
            return Err(option(
                "quota",
                format!(
                    "group {g}: quota {} but {} candidates and {} must-include",
                    q[g], size[g], must[g]
                ),
            ));
        }
    }
    Ok(Some(q))
}

pub(crate) fn validate(pool: &Pool, o: &DetmaxOptions) -> Result<Option<Vec<usize>>> {
    if o.n == 0 || o.n > pool.len() {
        return Err(option(
            "n",
            format!("must be in 1..={} (the pool size), got {}", pool.len(), o.n),
        ));
    }
    if o.n * pool.max_rows() < pool.n_params() {
        return Err(option(
            "n",
            format!(
                "{} configurations of at most {} rows cannot determine {} parameters",
                o.n,
                pool.max_rows(),
                pool.n_params()
            ),
        ));
    }
    if pool.must_include().len() > o.n {
        return Err(option(
            "n",
            format!(
                "{} is fewer than the {} must-include candidates",
                o.n,
                pool.must_include().len()
            ),
        ));
    }
    if o.starts == Some(0) {
        return Err(option("starts", "at least one start is needed"));
    }
    if o.max_excursion == 0 {
        return Err(option("max_excursion", "must be ≥ 1 (1: plain exchange)"));
    }
    if o.screen == 0 {
        return Err(option("screen", "must be ≥ 1"));
    }
    if let Some(d) = o.min_distance {
        if !(d.is_finite() && d >= 0.0) {
            return Err(option(
                "min_distance",
                format!("must be finite and ≥ 0, got {d}"),
            ));
        }
        if pool.joints(0).is_none() {
            return Err(option(
                "min_distance",
                "the pool has no joint vectors (Pool::with_joints)",
            ));
        }
    }
    quotas(pool, o)
}
