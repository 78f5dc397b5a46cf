//! Optimal selection of calibration configurations: which poses to measure.
//!
//! * [`Pool`]: N candidate configurations, each a block of σ-weighted identification-Jacobian rows (from raw rows
//!   or from any [`kinecal_identify::Model`] with [`Pool::from_model`]), column-scaled, with optional groups, joint
//!   vectors, must-include candidates and a filter.
//! * [`indices()`]: the observability indices O1–O5 of any set (Borm & Menq 1991, Driels & Pathre 1990, Nahvi,
//!   Hollerbach & Hayward 1994, Nahvi & Hollerbach 1996, Sun & Hollerbach 2008), exact from the singular values.
//! * [`detmax()`]: Mitchell's DETMAX (1974) with excursions and failure sets, exact rank-r determinant-lemma scoring on
//!   Cholesky factors with Woodbury-updated candidate scores, parallel pool sweeps and parallel seeded starts,
//!   cancellation and progress, per-group quotas, must-include candidates and a minimum joint-space distance.
//!
//! ```
//! use kinecal_design::{detmax, indices, random_selection, DetmaxOptions, Pool};
//! use kinecal_identify::measure::PositionModel;
//! let nominal = kinecal_kinematics::builtin::load("kuka_kr6_r700_sixx").unwrap();
//! let tool = kinecal_kinematics::FramePose { x: 0.03, y: 0.02, z: -0.1, ..Default::default() };
//! let robot = nominal.with_frames(nominal.to_spec().base, Some(tool)).unwrap();
//! let q: Vec<f64> = (0..200 * 6).map(|k| (((k * 7919) % 1000) as f64 / 1000.0 - 0.5) * 2.0).collect();
//! let model = PositionModel::new(&robot, &q, &vec![0.0; 600]).unwrap();
//! let pool = Pool::from_model(&model, None).unwrap();
//! let opts = DetmaxOptions::new(20);
//! let sel = detmax(&pool, &opts).unwrap();
//! let rnd = indices(&pool, &random_selection(&pool, &opts, 1).unwrap()).unwrap();
//! assert!(sel.indices.o1 > rnd.o1);
//! ```
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod constraints;
pub mod detmax;
pub mod error;
mod from_model;
pub mod indices;
mod info;
mod kernel;
pub mod options;
pub mod pool;
mod rng;
mod state;

pub use detmax::{detmax, detmax_with, random_selection};
pub use error::{DesignError, Result};
pub use indices::{indices, Index, Indices};
pub use options::{Control, DetmaxOptions, Progress, Quota, Selection, Start, StartReport};
pub use pool::{BlockRows, Candidate, Pool, Scaling};

/// Internals exposed for the criterion bench only (not a stable API): one pool sweep by each scoring path.
#[doc(hidden)]
pub mod bench_internals {
    use crate::error::Result;
    use crate::info::Info;
    use crate::kernel::{refresh, update_and_rank, Lanes, Update};
    use crate::pool::Pool;

    /// Prepared state: the pool in SIMD layout, a factored design of its first `n` candidates and a pending
    /// exchange (`q = 2r` columns).
    pub struct Sweeper {
        lanes: Lanes,
        g: Vec<wide::f64x4>,
        linv: Vec<f64>,
        upd: Update,
    }

    impl Sweeper {
        /// Prepare for `pool` with a design of its first `n` candidates.
        pub fn new(pool: &Pool, n: usize) -> Option<Sweeper> {
            let lanes = Lanes::new(pool);
            let set: Vec<usize> = (0..n).collect();
            let info = Info::from_set(&lanes, &set, 0.0)?;
            let r = lanes.r;
            let (w1, _) = info.w_and_g(&lanes.rows_of(n), r);
            let (w2, _) = info.w_and_g(&lanes.rows_of(n + 1), r);
            let q = 2 * r;
            let m = lanes.m;
            let mut u = vec![0.0; m * q];
            for c in 0..m {
                u[c * q..c * q + r].copy_from_slice(&w1[c * r..(c + 1) * r]);
                u[c * q + r..(c + 1) * q].copy_from_slice(&w2[c * r..(c + 1) * r]);
            }
            let mut k = vec![0.0; q * q];
            for a in 0..q {
                k[a * q + a] = if a < r { 1e-3 } else { -1e-3 };
            }
            let g = lanes.new_g();
            Some(Sweeper {
                linv: info.linv(),
                g,
                upd: Update { u, k, q },
                lanes,
            })
        }

        /// One sweep recomputing every `J̃_x M⁻¹ J̃_xᵀ` from `L⁻¹` (`r·m²/2` multiply-adds per candidate).
        ///
        /// # Errors
        /// Never (no cancellation flag).
        pub fn direct(&mut self) -> Result<usize> {
            Ok(refresh(&self.lanes, &mut self.g, &self.linv, 1, &|_| true, None)?.len())
        }

        /// One sweep applying a pending exchange by the Woodbury update (`r·q·m + r·q² + r²·q`, `q = 2r`).
        ///
        /// # Errors
        /// Never (no cancellation flag).
        pub fn woodbury(&mut self) -> Result<usize> {
            Ok(update_and_rank(
                &self.lanes,
                &mut self.g,
                Some(&self.upd),
                1,
                &|_| true,
                None,
            )?
            .len())
        }
    }
}
