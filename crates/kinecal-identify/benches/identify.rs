//! Identify the KR6 R700 sixx's 26 geometric parameters (its `[identify]` set, Icli 2020 Table 3.4/3.5) with LM from
//! n = 80 and n = 10 000 simulated TCP positions, end to end (Jacobians, factorisations, analysis before/after,
//! covariance, statistics).
//!
//! The flange point alone leaves three of the 26 unidentifiable (θ6 has no lever, and α6/d5, θ5/a6 move it alike),
//! so the TCP carries a fixed, known tool offset of the size of Icli 2020's probe (14.3, 33.8, 97.4 mm), as on the
//! TriCal cell where the tool frame is measured on a CMM. True robot = nominal + N(0, 0.1 mm / 0.1 mrad) on the 26;
//! 10 µm measurement noise; configurations uniform within the joint limits.
//!
//! A second group, `identify_kr6_31_compliance`, identifies the 31 parameters of the TriCal thesis (Icli 2020,
//! Tables 3.4/3.5: the 26 geometric ones and the joint compliances c2–c6) on `kuka_kr6_r700_sixx_trical31`, truth =
//! nominal + N(0, 0.1 mm / 0.1 mrad) on the geometry and Icli's Table 5.1 compliances, 6 kg payload: the joint-error
//! layer's path, with one measured point per pose (`1pt/n`) and with three SMRs per pose (`3pt/n`, 3n measurements).
//!
//! `cargo bench -p kinecal-identify`
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use kinecal_identify::measure::{PointsModel, PositionModel};
use kinecal_identify::{identify, Model, Options, Unit};
use kinecal_kinematics::eval::{fk_batch, positions_batch, Program, Span};
use kinecal_kinematics::{builtin, FramePose, Robot};
use std::hint::black_box;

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
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The KR6 with a tool offset, its 26 identified parameters free.
fn robot() -> Robot {
    let base = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let mut spec = base.to_spec();
    spec.tool = Some(FramePose {
        x: 0.0143,
        y: 0.0338,
        z: 0.097443,
        ..Default::default()
    });
    let r = Robot::new(&spec).unwrap();
    let names: Vec<String> = base
        .identified_indices()
        .iter()
        .map(|&k| base.parameters()[k].name.clone())
        .collect();
    let sel = r.select(&names).unwrap();
    assert_eq!(sel.len(), 26);
    r.with_identify(&sel).unwrap()
}

fn problem(n: usize) -> PositionModel {
    let nominal = robot();
    let mut rng = Rng(42 + n as u64);
    let mut v = nominal.values();
    for k in nominal.identified_indices() {
        v[k] += 1e-4 * rng.normal();
    }
    let truth = nominal.with_values(&v).unwrap();
    let mut q = Vec::with_capacity(6 * n);
    for _ in 0..n {
        for l in nominal.joint_limits() {
            let (lo, hi) = l.unwrap_or((-3.0, 3.0));
            q.push(lo + (hi - lo) * rng.uniform());
        }
    }
    let prog = Program::new(&truth, Span::default(), &[]).unwrap();
    let mut p = vec![0.0; 3 * n];
    positions_batch(&prog, &q, &mut p).unwrap();
    for x in p.iter_mut() {
        *x += 10e-6 * rng.normal();
    }
    let model = PositionModel::new(&nominal, &q, &p).unwrap();
    // The problem is well posed and the answer right, or the bench measures nothing useful.
    let res = identify(&model, &Options::default()).unwrap();
    assert!(res.fully_identified, "{:#?}", res.after);
    for &k in &res.free {
        let tol = match res.parameters[k].parameter.unit {
            Unit::Metre => 1e-4,
            _ => 1e-3,
        };
        assert!((res.x[k] - v[k]).abs() < tol, "{:#?}", res);
    }
    eprintln!(
        "n = {n}: {} iterations, {:?}, rank {} / 26, condition {:.1}, RMS {:.2} µm → {:.2} µm",
        res.iterations,
        res.convergence,
        res.after.rank,
        res.after.condition_number,
        res.residuals_before.position.unwrap().rms * 1e6,
        res.residuals_after.position.unwrap().rms * 1e6
    );
    model
}

/// The SMRs of the three-points problem, in the TCP frame of `kuka_kr6_r700_sixx_trical31` (m): the TCP itself and
/// two reflectors 45–60 mm from it on the same tool.
const SMR_OFFSETS: [f64; 9] = [
    0.0, 0.0, 0.0, -0.0443, -0.0138, 0.0174, 0.0107, -0.0738, 0.0374,
];

/// The 31-parameter TriCal problem (geometry + compliance, 6 kg payload) with `n` poses and `points` (1 or 3)
/// measured points per pose, pose-major: a [`PositionModel`] for one point, a [`PointsModel`] for three.
fn compliance_problem(n: usize, points: usize) -> Box<dyn Model + Send + Sync> {
    let nominal = builtin::load("kuka_kr6_r700_sixx_trical31").unwrap();
    let mut rng = Rng(7 + n as u64);
    let mut v = nominal.values();
    for k in nominal.identified_indices() {
        if nominal.parameters()[k].unit != Unit::Compliance {
            v[k] += 1e-4 * rng.normal();
        }
    }
    let deg = std::f64::consts::PI / 180.0 * 1e-3;
    for (name, c) in kinecal_kinematics::testing::ICLI2020_COMPLIANCE {
        v[nominal.param_index(name).unwrap()] = c * deg;
    }
    let mut q = Vec::with_capacity(6 * n);
    for _ in 0..n {
        for l in nominal.joint_limits() {
            let (lo, hi) = l.unwrap_or((-3.0, 3.0));
            q.push(lo + (hi - lo) * rng.uniform());
        }
    }
    let mut qe = vec![0.0; q.len()];
    kinecal_kinematics::eval::effective_joints(&nominal, &v, &q, None, &mut qe).unwrap();
    let prog = Program::with_values(&nominal, &v, Span::default(), &[]).unwrap();
    let mut f = vec![0.0; 16 * n];
    fk_batch(&prog, &qe, &mut f).unwrap();
    let (mut config, mut point, mut p) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        let t = &f[16 * i..16 * i + 16];
        for s in 0..points {
            let o = &SMR_OFFSETS[3 * s..3 * s + 3];
            for r in 0..3 {
                let x = t[4 * r] * o[0] + t[4 * r + 1] * o[1] + t[4 * r + 2] * o[2] + t[4 * r + 3];
                p.push(x + 10e-6 * rng.normal());
            }
            config.push(i);
            point.push(s);
        }
    }
    let model: Box<dyn Model + Send + Sync> = if points == 1 {
        Box::new(PositionModel::new(&nominal, &q, &p).unwrap())
    } else {
        let names: Vec<String> = (0..points).map(|s| format!("smr{}", s + 1)).collect();
        Box::new(
            PointsModel::new(
                &nominal,
                &q,
                &config,
                &point,
                &p,
                &SMR_OFFSETS[..3 * points],
                &names,
            )
            .unwrap(),
        )
    };
    let res = identify(&*model, &Options::default()).unwrap();
    assert!(res.fully_identified, "{:#?}", res.after);
    for (name, _) in [("j5.c", 0), ("j6.c", 0)] {
        let k = nominal.param_index(name).unwrap();
        let s = res.parameters[k].std_error.unwrap();
        assert!(
            (res.x[k] - v[k]).abs() < 5.0 * s,
            "{name}: {} vs {} ± {s}",
            res.x[k],
            v[k]
        );
    }
    eprintln!(
        "31 parameters, n = {n}, {points} point(s) per pose: {} iterations, RMS {:.2} µm → {:.2} µm",
        res.iterations,
        res.residuals_before.position.unwrap().rms * 1e6,
        res.residuals_after.position.unwrap().rms * 1e6
    );
    model
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("identify_kr6_26_lm");
    for n in [80usize, 10_000] {
        let model = problem(n);
        let opts = Options::default();
        if n > 1000 {
            g.sample_size(20);
        }
        g.bench_with_input(BenchmarkId::from_parameter(n), &model, |b, m| {
            b.iter(|| identify(black_box(m), &opts).unwrap())
        });
    }
    g.finish();
    let mut g = c.benchmark_group("identify_kr6_31_compliance");
    for n in [80usize, 10_000] {
        for points in [1usize, 3] {
            let model = compliance_problem(n, points);
            let opts = Options::default();
            g.sample_size(if n > 1000 { 10 } else { 100 });
            g.bench_with_input(
                BenchmarkId::new(format!("{points}pt"), n),
                &model,
                |b, m| b.iter(|| identify(black_box(&**m), &opts).unwrap()),
            );
        }
    }
    g.finish();
    // What one identification is made of: its evaluations (counted) and what each costs, on both the chunked
    // path and the dense stacked Jacobian it replaced.
    let mut g = c.benchmark_group("identify_kr6_31_parts");
    for n in [80usize, 10_000] {
        let model = compliance_problem(n, 3);
        let counting = Counting(&*model, Default::default(), Default::default());
        let t0 = std::time::Instant::now();
        let solved = identify(&counting, &Options::default()).unwrap();
        let total = t0.elapsed();
        eprintln!(
            "n = {n}, 3 points: one identification ({:.2} ms) = {} residual ({:.2} ms) and {} normal-equation \
             ({:.2} ms) evaluations",
            total.as_secs_f64() * 1e3,
            counting.1.get().0,
            counting.1.get().1.as_secs_f64() * 1e3,
            counting.2.get().0,
            counting.2.get().1.as_secs_f64() * 1e3,
        );
        // At the solution (non-zero compliances: the joint-error layer active in the residuals too).
        let x = solved.x.clone();
        let free: Vec<usize> = (0..x.len())
            .filter(|&k| model.parameters()[k].identify)
            .collect();
        let m = model.n_residuals();
        let mut r = vec![0.0; m];
        let mut gram = faer::Mat::<f64>::zeros(free.len() + 1, free.len() + 1);
        g.sample_size(if n > 1000 { 10 } else { 100 });
        g.bench_function(BenchmarkId::new("residuals", n), |b| {
            b.iter(|| model.residuals(black_box(&x), &mut r).unwrap())
        });
        g.bench_function(BenchmarkId::new("normal_equations", n), |b| {
            b.iter(|| {
                model
                    .normal_equations(black_box(&x), &free, None, &mut r, gram.as_mut())
                    .unwrap()
            })
        });
        g.bench_function(BenchmarkId::new("dense_normal_equations", n), |b| {
            b.iter(|| {
                kinecal_identify::model::dense_normal_equations(
                    &*model,
                    black_box(&x),
                    &free,
                    None,
                    &mut r,
                    gram.as_mut(),
                )
                .unwrap()
            })
        });
    }
    // The joint-error layer's kernel on one chunk (128 configurations, pose Jacobian of the 26 robot columns
    // and the 5 compliances) against the geometric kernel it wraps, and the effective joints alone.
    let robot = builtin::load("kuka_kr6_r700_sixx_trical31").unwrap();
    let mut v = robot.values();
    for (name, c) in [("j2.c", 3e-5), ("j4.c", -1.5e-4), ("j6.c", -5e-4)] {
        v[robot.param_index(name).unwrap()] = c;
    }
    let cols = robot.identified_indices();
    let prog = Program::with_values(&robot, &v, Span::default(), &cols).unwrap();
    let mut rng = Rng(99);
    let q: Vec<f64> = (0..128)
        .flat_map(|_| robot.joint_limits().to_vec())
        .map(|l| {
            let (lo, hi) = l.unwrap();
            lo + (hi - lo) * rng.uniform()
        })
        .collect();
    let mut jac = vec![0.0; 6 * 128 * cols.len()];
    let mut poses = vec![0.0; 16 * 128];
    let mut qe = vec![0.0; q.len()];
    g.bench_function("kernel/joint_error_jacobian_batch/128", |b| {
        b.iter(|| {
            kinecal_kinematics::eval::joint_error_jacobian_batch(
                &prog,
                &robot,
                &v,
                &cols,
                black_box(&q),
                None,
                kinecal_kinematics::JacobianKind::Pose,
                &mut jac,
                Some(&mut poses),
            )
            .unwrap()
        })
    });
    g.bench_function("kernel/identification_jacobian_batch/128", |b| {
        b.iter(|| {
            kinecal_kinematics::eval::identification_jacobian_batch(
                &prog,
                black_box(&q),
                kinecal_kinematics::JacobianKind::Pose,
                &mut jac,
                Some(&mut poses),
            )
            .unwrap()
        })
    });
    let mut jq = vec![0.0; 6 * 6 * 128];
    g.bench_function("kernel/joint_jacobian_batch/128", |b| {
        b.iter(|| {
            kinecal_kinematics::eval::joint_jacobian_batch(&prog, black_box(&q), &mut jq).unwrap()
        })
    });
    g.bench_function("kernel/effective_joints/128", |b| {
        b.iter(|| {
            kinecal_kinematics::eval::effective_joints(&robot, &v, black_box(&q), None, &mut qe)
                .unwrap()
        })
    });
    g.finish();
}

/// A model that counts and times its evaluations (residuals, normal equations).
struct Counting<'a>(
    &'a (dyn Model + Send + Sync),
    std::cell::Cell<(usize, std::time::Duration)>,
    std::cell::Cell<(usize, std::time::Duration)>,
);

/// Count and time one call of `f` into `c`.
fn counted<T>(c: &std::cell::Cell<(usize, std::time::Duration)>, f: impl FnOnce() -> T) -> T {
    let t0 = std::time::Instant::now();
    let out = f();
    let (k, d) = c.get();
    c.set((k + 1, d + t0.elapsed()));
    out
}

impl Model for Counting<'_> {
    fn parameters(&self) -> &[kinecal_identify::Parameter] {
        self.0.parameters()
    }
    fn n_residuals(&self) -> usize {
        self.0.n_residuals()
    }
    fn blocks(&self) -> &[kinecal_identify::BlockKind] {
        self.0.blocks()
    }
    fn sigmas(&self) -> Option<&[f64]> {
        self.0.sigmas()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) -> kinecal_identify::Result<()> {
        counted(&self.1, || self.0.residuals(x, r))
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
    fn normal_equations(
        &self,
        x: &[f64],
        free: &[usize],
        w: Option<&[f64]>,
        r: &mut [f64],
        gram: faer::MatMut<'_, f64>,
    ) -> kinecal_identify::Result<()> {
        counted(&self.2, || self.0.normal_equations(x, free, w, r, gram))
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
