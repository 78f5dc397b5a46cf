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
//! nominal + N(0, 0.1 mm / 0.1 mrad) on the geometry and Icli's Table 5.1 compliances: the joint-error layer's path.
//!
//! `cargo bench -p kinecal-identify`
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use kinecal_identify::measure::PositionModel;
use kinecal_identify::{identify, Options, Unit};
use kinecal_kinematics::eval::{positions_batch, Program, Span};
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

/// The 31-parameter TriCal problem (geometry + compliance) with `n` poses.
fn compliance_problem(n: usize) -> PositionModel {
    let nominal = builtin::load("kuka_kr6_r700_sixx_trical31").unwrap();
    let mut rng = Rng(7 + n as u64);
    let mut v = nominal.values();
    for k in nominal.identified_indices() {
        if nominal.parameters()[k].unit != Unit::Compliance {
            v[k] += 1e-4 * rng.normal();
        }
    }
    let deg = std::f64::consts::PI / 180.0 * 1e-3;
    for (name, c) in [
        ("j2.c", 2.987),
        ("j3.c", -3.238),
        ("j4.c", -8.723),
        ("j5.c", -25.489),
        ("j6.c", -28.161),
    ] {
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
    let mut p = vec![0.0; 3 * n];
    positions_batch(&prog, &qe, &mut p).unwrap();
    for x in p.iter_mut() {
        *x += 10e-6 * rng.normal();
    }
    let model = PositionModel::new(&nominal, &q, &p).unwrap();
    let res = identify(&model, &Options::default()).unwrap();
    assert!(res.fully_identified, "{:#?}", res.after);
    eprintln!(
        "31 parameters, n = {n}: {} iterations, RMS {:.2} µm → {:.2} µm",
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
        let model = compliance_problem(n);
        let opts = Options::default();
        if n > 1000 {
            g.sample_size(10);
        }
        g.bench_with_input(BenchmarkId::from_parameter(n), &model, |b, m| {
            b.iter(|| identify(black_box(m), &opts).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
