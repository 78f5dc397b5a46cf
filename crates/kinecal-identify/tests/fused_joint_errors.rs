//! The chunked (fused) normal equations of the joint-error path against the dense Jacobian they replace: the KR6 of
//! the TriCal thesis with 31 parameters (26 geometric, compliances c2–c6, 6 kg payload), one and three measured points
//! per pose, unit and per-row weights, unknown point offsets and unknown targets, and sizes that span several
//! chunks and parallel tasks (the result may not depend on the partition or the thread count). The dense reference
//! is each model's own `jacobian` (the stacked joint-error Jacobian over all configurations) through
//! `dense_normal_equations`; its residuals are the ones `jacobian` writes.
#![allow(clippy::unwrap_used, clippy::panic, missing_docs)]

mod common;

use faer::Mat;
use kinecal_identify::measure::{PointsModel, PositionModel, TargetModel};
use kinecal_identify::model::dense_normal_equations;
use kinecal_identify::{identify, BlockKind, Model, Options, Parameter};
use kinecal_kinematics::eval::{effective_joints, fk_batch, Program, Span};
use kinecal_kinematics::{builtin, Robot, Unit};

struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The SMR offsets in the flange frame (m): three reflectors on the tool.
const OFFSETS: [f64; 9] = [
    0.0143, 0.0338, -0.0974, -0.030, 0.020, -0.080, 0.025, -0.040, -0.060,
];

/// Nominal KR6 (31 parameters) and true values (geometry + N(0, 0.1 mm / 0.1 mrad), Icli's Table 5.1
/// compliances).
fn robots(rng: &mut Rng) -> (Robot, Vec<f64>) {
    let nominal = builtin::load("kuka_kr6_r700_sixx_trical31").unwrap();
    let mut v = nominal.values();
    for k in nominal.identified_indices() {
        if nominal.parameters()[k].unit != Unit::Compliance {
            v[k] += 1e-4 * rng.normal();
        }
    }
    let deg = std::f64::consts::PI / 180.0 * 1e-3;
    for (name, c) in common::TABLE51_COMPLIANCE {
        v[nominal.param_index(name).unwrap()] = c * deg;
    }
    (nominal, v)
}

fn configurations(r: &Robot, n: usize, rng: &mut Rng) -> Vec<f64> {
    let mut q = Vec::with_capacity(6 * n);
    for _ in 0..n {
        for l in r.joint_limits() {
            let (lo, hi) = l.unwrap();
            q.push(lo + (hi - lo) * rng.uniform());
        }
    }
    q
}

/// End frames of the true model (compliance included), row-major 4 × 4.
fn frames(r: &Robot, v: &[f64], q: &[f64]) -> Vec<f64> {
    let mut qe = vec![0.0; q.len()];
    effective_joints(r, v, q, None, &mut qe).unwrap();
    let prog = Program::with_values(r, v, Span::default(), &[]).unwrap();
    let mut f = vec![0.0; 16 * (q.len() / 6)];
    fk_batch(&prog, &qe, &mut f).unwrap();
    f
}

fn point(f: &[f64], o: &[f64]) -> [f64; 3] {
    std::array::from_fn(|i| {
        f[4 * i] * o[0] + f[4 * i + 1] * o[1] + f[4 * i + 2] * o[2] + f[4 * i + 3]
    })
}

/// The model's dense normal equations through its own `jacobian`, residuals included.
struct Dense<'a, M: Model>(&'a M);

impl<M: Model> Model for Dense<'_, M> {
    fn parameters(&self) -> &[Parameter] {
        self.0.parameters()
    }
    fn n_residuals(&self) -> usize {
        self.0.n_residuals()
    }
    fn blocks(&self) -> &[BlockKind] {
        self.0.blocks()
    }
    fn sigmas(&self) -> Option<&[f64]> {
        self.0.sigmas()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) -> kinecal_identify::Result<()> {
        let mut none = Mat::<f64>::zeros(r.len(), 0);
        self.0.jacobian(x, &[], r, none.as_mut())
    }
    fn jacobian(
        &self,
        x: &[f64],
        free: &[usize],
        r: &mut [f64],
        jac: faer::MatMut<'_, f64>,
    ) -> kinecal_identify::Result<()> {
        self.0.jacobian(x, free, r, jac)
    }
}

fn free_of(m: &dyn Model) -> Vec<usize> {
    (0..m.parameters().len())
        .filter(|&k| m.parameters()[k].identify)
        .collect()
}

/// Fused and dense normal equations and residuals agree at `x` (relative to the largest entry of each column pair).
fn agree<M: Model>(model: &M, x: &[f64], free: &[usize], w: Option<&[f64]>, tol: f64) {
    let m = model.n_residuals();
    let k = free.len();
    let (mut r1, mut r2, mut r3) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    let mut g1 = Mat::<f64>::zeros(k + 1, k + 1);
    let mut g2 = Mat::<f64>::zeros(k + 1, k + 1);
    model
        .normal_equations(x, free, w, &mut r1, g1.as_mut())
        .unwrap();
    dense_normal_equations(model, x, free, w, &mut r2, g2.as_mut()).unwrap();
    model.residuals(x, &mut r3).unwrap();
    // The paths evaluate the chain in different kernels (and SIMD groupings): positions of ~1 m agree to rounding.
    for i in 0..m {
        assert!(
            (r1[i] - r2[i]).abs() <= 1e-14,
            "residual {i}: {} vs {}",
            r1[i],
            r2[i]
        );
        assert!(
            (r3[i] - r2[i]).abs() <= 1e-14,
            "residual {i}: {} vs {}",
            r3[i],
            r2[i]
        );
    }
    for i in 0..=k {
        for j in 0..=k {
            let scale = (g2[(i, i)] * g2[(j, j)]).sqrt().max(f64::MIN_POSITIVE);
            let e = (g1[(i, j)] - g2[(i, j)]).abs() / scale;
            assert!(
                e <= tol,
                "gram ({i}, {j}): {} vs {} (rel {e:.1e})",
                g1[(i, j)],
                g2[(i, j)]
            );
        }
    }
}

/// Identification through the fused path and through the dense one: the same iterations, statistics and solution.
/// The two paths differ by rounding (different kernels and summation orders), so the last, near-converged steps
/// differ at the level of the stopping rule: the solutions agree within the step tolerance `xtol` (1e-10) in the
/// solver's column-scaled metric.
fn same_identification<M: Model>(model: &M, opts: &Options) {
    let a = identify(model, opts).unwrap();
    let b = identify(&Dense(model), opts).unwrap();
    assert!(a.fully_identified && b.fully_identified);
    assert_eq!(a.iterations, b.iterations);
    // In the solver's own metric, the column-scaled parameters D x (D: the column norms of the weighted Jacobian):
    // within the step tolerance of the stopping rule.
    let m = model.n_residuals();
    let mut jac = Mat::<f64>::zeros(m, a.free.len());
    let mut r = vec![0.0; m];
    model.jacobian(&a.x, &a.free, &mut r, jac.as_mut()).unwrap();
    let w: Vec<f64> = model
        .sigmas()
        .map_or(vec![1.0; m], |s| s.iter().map(|v| 1.0 / v).collect());
    let (mut dd, mut xd, mut worst_sigma) = (0.0f64, 0.0f64, 0.0f64);
    for (c, &k) in a.free.iter().enumerate() {
        let scale = (0..m)
            .map(|i| (jac[(i, c)] * w[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let s = a.parameters[k].std_error.unwrap();
        let d = (a.x[k] - b.x[k]).abs();
        dd += (d * scale).powi(2);
        xd += (a.x[k] * scale).powi(2);
        worst_sigma = worst_sigma.max(d / s);
        let sb = b.parameters[k].std_error.unwrap();
        assert!(
            (s - sb).abs() <= 1e-8 * s,
            "σ of {}",
            a.parameters[k].parameter.name
        );
    }
    let rel = (dd / xd).sqrt();
    eprintln!(
        "fused vs dense: ‖D Δx‖ / ‖D x‖ = {rel:.1e} (xtol {:.0e}), |Δx| ≤ {worst_sigma:.1e} σ",
        opts.xtol
    );
    assert!(rel <= 10.0 * opts.xtol && worst_sigma <= 1e-4);
    let (ra, rb) = (
        a.residuals_after.position.unwrap(),
        b.residuals_after.position.unwrap(),
    );
    assert!((ra.rms - rb.rms).abs() <= 1e-10 * ra.rms);
    assert!((a.sigma2 - b.sigma2).abs() <= 1e-9 * a.sigma2);
}

fn position_model(n: usize, seed: u64) -> (PositionModel, Vec<f64>) {
    let mut rng = Rng(seed);
    let (nominal, v) = robots(&mut rng);
    let q = configurations(&nominal, n, &mut rng);
    let f = frames(&nominal, &v, &q);
    let tool = [0.0; 3];
    let mut p = Vec::with_capacity(3 * n);
    for i in 0..n {
        p.extend(
            point(&f[16 * i..16 * i + 16], &tool)
                .iter()
                .map(|c| c + 10e-6 * rng.normal()),
        );
    }
    (PositionModel::new(&nominal, &q, &p).unwrap(), v)
}

/// Three points per pose, pose-major rows (point-major with `point_major`); `drop` leaves out every `drop`-th
/// measurement of the second and third points (0: none).
fn points_model(n: usize, seed: u64, drop: usize, point_major: bool) -> (PointsModel, Vec<f64>) {
    let mut rng = Rng(seed);
    let (nominal, v) = robots(&mut rng);
    // The robot file's TCP is the first SMR; the offsets are given in the TCP frame (tool rotation zero).
    let q = configurations(&nominal, n, &mut rng);
    let f = frames(&nominal, &v, &q);
    let offsets: Vec<f64> = (0..3)
        .flat_map(|s| (0..3).map(move |c| OFFSETS[3 * s + c] - OFFSETS[c]))
        .collect();
    let mut rows: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (0..3).map(move |s| (i, s)))
        .filter(|&(i, s)| drop == 0 || s == 0 || (3 * i + s) % drop != drop - 1)
        .collect();
    if point_major {
        rows.sort_by_key(|&(i, s)| (s, i));
    }
    let (mut config, mut pt, mut meas) = (Vec::new(), Vec::new(), Vec::new());
    for (i, s) in rows {
        config.push(i);
        pt.push(s);
        let p = point(&f[16 * i..16 * i + 16], &offsets[3 * s..3 * s + 3]);
        meas.extend(p.iter().map(|c| c + 10e-6 * rng.normal()));
    }
    let m = PointsModel::new(
        &nominal,
        &q,
        &config,
        &pt,
        &meas,
        &offsets,
        &["a", "b", "c"],
    )
    .unwrap();
    (m, v)
}

#[test]
fn position_model_fused_equals_dense() {
    // 80: one chunk; 2 500: several chunks and parallel tasks with a partial last one.
    for n in [80, 2500] {
        let (model, v) = position_model(n, 11 + n as u64);
        let free = free_of(&model);
        assert_eq!(free.len(), 31);
        let mut x = model
            .parameters()
            .iter()
            .map(|p| p.value)
            .collect::<Vec<_>>();
        agree(&model, &x, &free, None, 1e-12);
        x.copy_from_slice(&v);
        let w: Vec<f64> = (0..model.n_residuals())
            .map(|i| 1.0 + (i % 7) as f64 * 0.1)
            .collect();
        agree(&model, &x, &free, Some(&w), 1e-12);
        // A subset of the columns, compliance columns first in model order or not at all.
        let some: Vec<usize> = free.iter().copied().step_by(3).collect();
        agree(&model, &x, &some, Some(&w), 1e-12);
    }
}

#[test]
fn points_model_fused_equals_dense() {
    for (n, drop, point_major) in [(80, 0, false), (700, 4, false), (300, 5, true)] {
        let (model, v) = points_model(n, 23 + n as u64, drop, point_major);
        let free = free_of(&model);
        let x0 = model
            .parameters()
            .iter()
            .map(|p| p.value)
            .collect::<Vec<_>>();
        agree(&model, &x0, &free, None, 1e-12);
        let mut x = x0.clone();
        x[..v.len()].copy_from_slice(&v);
        let w: Vec<f64> = (0..model.n_residuals())
            .map(|i| 1.0 + (i % 5) as f64 * 0.2)
            .collect();
        agree(&model, &x, &free, Some(&w), 1e-12);
        // Unknown point offsets: their columns too, alone and with the robot's.
        let unknown = model.clone().with_unknown_points();
        agree(&unknown, &x, &free_of(&unknown), Some(&w), 1e-12);
        let points: Vec<usize> = (v.len()..unknown.parameters().len()).collect();
        agree(&unknown, &x, &points, None, 1e-12);
        // Robot columns not first and not in parameter order (rows written entry by entry).
        let mut mixed = free_of(&unknown);
        mixed.reverse();
        agree(&unknown, &x, &mixed, Some(&w), 1e-12);
    }
}

#[test]
fn target_model_fused_equals_dense_with_unknown_targets() {
    let mut rng = Rng(5);
    let (nominal, v) = robots(&mut rng);
    let n = 300;
    let q = configurations(&nominal, n, &mut rng);
    let f = frames(&nominal, &v, &q);
    let targets: Vec<usize> = (0..n).map(|i| i % 4).collect();
    // Target coordinates: the predicted point of the first configuration naming each (a consistent start).
    let xyz: Vec<f64> = (0..4)
        .flat_map(|t| point(&f[16 * t..16 * t + 16], &[0.0; 3]))
        .collect();
    let model = TargetModel::new(&nominal, &q, &targets, &xyz)
        .unwrap()
        .with_unknown_targets();
    let mut x = model
        .parameters()
        .iter()
        .map(|p| p.value)
        .collect::<Vec<_>>();
    x[..v.len()].copy_from_slice(&v);
    let comp: Vec<usize> = (0..model.parameters().len())
        .filter(|&k| {
            let p = &model.parameters()[k];
            p.name.starts_with("target.") || p.unit == Unit::Compliance && p.identify
        })
        .collect();
    agree(&model, &x, &comp, None, 1e-12);
    let known = TargetModel::new(&nominal, &q, &targets, &xyz).unwrap();
    agree(&known, &x, &free_of(&known), None, 1e-12);
}

#[test]
fn identification_is_the_same_on_both_paths() {
    let opts = Options::default();
    let (model, _) = position_model(80, 3);
    same_identification(&model, &opts);
    let (model, _) = points_model(80, 4, 0, false);
    same_identification(&model, &opts);
    let (model, _) = points_model(1500, 6, 4, false);
    let model = model.with_sigma(10e-6).unwrap();
    same_identification(&model, &opts);
}

#[test]
fn result_does_not_depend_on_the_thread_count() {
    let (model, v) = points_model(1200, 31, 4, false);
    let mut x = model
        .parameters()
        .iter()
        .map(|p| p.value)
        .collect::<Vec<_>>();
    x[..v.len()].copy_from_slice(&v);
    let free = free_of(&model);
    let m = model.n_residuals();
    let k = free.len();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut r = vec![0.0; m];
            let mut g = Mat::<f64>::zeros(k + 1, k + 1);
            model
                .normal_equations(&x, &free, None, &mut r, g.as_mut())
                .unwrap();
            let mut rr = vec![0.0; m];
            model.residuals(&x, &mut rr).unwrap();
            (r, g, rr)
        })
    };
    let (r1, g1, rr1) = run(1);
    let (r3, g3, rr3) = run(3);
    assert_eq!(r1, r3);
    assert_eq!(rr1, rr3);
    assert!(g1 == g3, "Gram matrices differ between 1 and 3 threads");
}

/// Backlash (with approach directions) and periodic joint errors next to the compliances: the chunked path gathers
/// each chunk's directions with its joint rows, so fused and dense agree (one chunk and several, weighted).
#[test]
fn backlash_and_periodic_terms_fused_equals_dense() {
    use kinecal_kinematics::robot::{Harmonic, JointTermsSpec};
    let mut rng = Rng(77);
    let (nominal, v0) = robots(&mut rng);
    let mut spec = JointTermsSpec::new(nominal.links().len());
    for l in 1..4 {
        spec.backlash[l] = Some(0.0);
        spec.harmonics[l] = vec![Harmonic {
            order: 1,
            sin: 0.0,
            cos: 0.0,
        }];
    }
    let robot = nominal.with_joint_terms(&spec).unwrap();
    let np0 = nominal.parameters().len();
    let terms: Vec<usize> = (np0..robot.parameters().len()).collect();
    let mut ident = robot.identified_indices();
    ident.extend(&terms);
    let robot = robot.with_identify(&ident).unwrap();
    for n in [80, 2500] {
        let q = configurations(&robot, n, &mut rng);
        let d: Vec<f64> = (0..q.len())
            .map(|k| [-1.0, 0.0, 1.0][(k * 7 + k / 6) % 3])
            .collect();
        let mut v = robot.values();
        v[..np0].copy_from_slice(&v0);
        for &k in &terms {
            v[k] = 2e-4 * rng.normal();
        }
        let p: Vec<f64> = (0..3 * n).map(|_| 0.5 * rng.normal()).collect();
        let model = PositionModel::new(&robot, &q, &p)
            .unwrap()
            .with_directions(&d)
            .unwrap();
        let free = free_of(&model);
        assert_eq!(free.len(), 31 + terms.len());
        agree(&model, &v, &free, None, 1e-12);
        let w: Vec<f64> = (0..model.n_residuals())
            .map(|i| 1.0 + (i % 5) as f64 * 0.2)
            .collect();
        agree(&model, &v, &free, Some(&w), 1e-12);
    }
}
