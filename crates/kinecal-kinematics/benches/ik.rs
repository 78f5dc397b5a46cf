//! Inverse kinematics per pose, 1 000 poses FK(q) of q uniform inside the joint limits:
//!
//! * `closed_form_all/<robot>` — every closed-form solution (up to 8, limits and turns applied, with flags);
//! * `calibrated_kr6/near` — the KR6 R700 sixx with the identified values of Icli 2020 (the TriCal thesis, Table 5.1: its
//!   axes no longer meet or stay parallel, so no closed form): the one solution nearest to a reference, Levenberg–
//!   Marquardt seeded by the closed form of the model's ideal structure;
//! * `calibrated_kr6/all` — the same model, every branch (all eight seeds);
//! * `calibrated_kr6/from_seed` — the numerical solver alone from a seed 0.01 rad off the solution;
//! * `compliant_kr6/closed_all`, `compliant_kr6/closed_near` — the nominal KR6 with the joint compliances c2…c6 of
//!   Icli 2020 Table 5.1 and the 6 kg payload ([`IkSolver`]: closed form of the geometry, then the joint-error
//!   layer inverted and every solution checked by the full FK); `compliant_kr6/calibrated_near`,
//!   `compliant_kr6/calibrated_all` — the calibrated KR6 with those compliances (seeded numerical, then the layer;
//!   the nearest solution, every branch).
//!
//! Tolerances 1e-10 m / 1e-10 rad. Throughput is poses per second; time per pose = 1 / throughput.
//! `cargo bench -p kinecal-kinematics --bench ik`
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use kinecal_kinematics::eval::{Program, Span};
use kinecal_kinematics::ik::{
    ClosedForm, ClosedFormOptions, IkOptions, IkSolver, Numerical, NumericalOptions, Solutions,
    Target,
};
use kinecal_kinematics::testing::{joint_samples, ICLI2020_COMPLIANCE};
use kinecal_kinematics::{builtin, Robot};
use std::hint::black_box;

const N: usize = 1000;

/// Deterministic joint vectors inside the limits (splitmix64).
fn joints(robot: &Robot, n: usize, seed: u64) -> Vec<f64> {
    joint_samples(robot, n, seed, (-3.0, 3.0))
}

fn targets(robot: &Robot, q: &[f64]) -> Vec<Target> {
    let p = Program::new(robot, Span::default(), &[]).unwrap();
    q.chunks_exact(robot.n_joints())
        .map(|qi| {
            let f = p.fk(qi).unwrap();
            Target {
                rotation: f.rotation(),
                position: f.origin(),
            }
        })
        .collect()
}

fn closed_form(c: &mut Criterion) {
    let mut g = c.benchmark_group("closed_form_all");
    g.throughput(Throughput::Elements(N as u64));
    for name in ["kuka_kr6_r700_sixx", "abb_irb120", "puma560", "ur5"] {
        let robot = builtin::load(name).unwrap();
        let t = targets(&robot, &joints(&robot, N, 1));
        let ik = ClosedForm::new(&robot).unwrap();
        let opts = ClosedFormOptions::default();
        let mut sols = Solutions::new(6);
        g.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                let mut n = 0;
                for ti in &t {
                    n += ik.solve(black_box(ti), &opts, &mut sols).unwrap_or(0);
                }
                n
            })
        });
    }
    g.finish();
}

fn calibrated(c: &mut Criterion) {
    let nominal = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let truth = builtin::load("kuka_kr6_r700_sixx_icli2020").unwrap();
    let robot = nominal.with_values(&truth.values()).unwrap();
    let q = joints(&robot, N, 2);
    let t = targets(&robot, &q);
    let solver = IkSolver::new(&robot).unwrap();
    let opts = IkOptions::default();
    let mut ws = solver.workspace();
    let mut sols = Solutions::new(6);
    let mut g = c.benchmark_group("calibrated_kr6");
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function("near", |b| {
        b.iter(|| {
            let mut ok = 0;
            for (ti, qi) in t.iter().zip(q.chunks_exact(6)) {
                ok += solver
                    .solve_near(black_box(ti), qi, &opts, &mut ws, &mut sols)
                    .is_ok() as usize;
            }
            ok
        })
    });
    g.bench_function("all", |b| {
        b.iter(|| {
            let mut n = 0;
            for ti in &t {
                n += solver
                    .solve(black_box(ti), &opts, &mut ws, &mut sols)
                    .unwrap_or(0);
            }
            n
        })
    });
    let num = Numerical::new(&robot).unwrap();
    let mut nws = num.workspace();
    let seeds: Vec<f64> = q
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.01 * if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let nopts = NumericalOptions::default();
    let mut out = [0.0; 6];
    g.bench_function("from_seed", |b| {
        b.iter(|| {
            let mut ok = 0;
            for (ti, si) in t.iter().zip(seeds.chunks_exact(6)) {
                ok += num
                    .solve(black_box(ti), si, &nopts, &mut nws, &mut out)
                    .is_ok() as usize;
            }
            ok
        })
    });
    g.finish();
}

/// `robot` with the compliances of Icli 2020 Table 5.1 (10⁻³ °/(N·m) → rad/(N·m)).
fn compliant(robot: &Robot) -> Robot {
    let mut v = robot.values();
    for (name, c) in ICLI2020_COMPLIANCE {
        let k = robot
            .parameters()
            .iter()
            .position(|p| p.name == name)
            .unwrap();
        v[k] = c * 1e-3 * std::f64::consts::PI / 180.0;
    }
    robot.with_values(&v).unwrap()
}

/// Full FK targets (the deflections included).
fn full_targets(robot: &Robot, q: &[f64]) -> Vec<Target> {
    let mut e = vec![0.0; q.len()];
    kinecal_kinematics::eval::effective_joints(robot, &robot.values(), q, None, &mut e).unwrap();
    targets(robot, &e)
}

fn compliant_kr6(c: &mut Criterion) {
    let nominal = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let truth = builtin::load("kuka_kr6_r700_sixx_icli2020").unwrap();
    let opts = IkOptions::default();
    let mut g = c.benchmark_group("compliant_kr6");
    g.throughput(Throughput::Elements(N as u64));
    for (label, robot) in [
        ("closed", compliant(&nominal)),
        (
            "calibrated",
            compliant(&nominal.with_values(&truth.values()).unwrap()),
        ),
    ] {
        let q = joints(&robot, N, 3);
        let t = full_targets(&robot, &q);
        let solver = IkSolver::new(&robot).unwrap();
        assert!(solver.joint_errors());
        let mut ws = solver.workspace();
        let mut sols = Solutions::new(6);
        g.bench_function(format!("{label}_all"), |b| {
            b.iter(|| {
                let mut n = 0;
                for ti in &t {
                    n += solver
                        .solve(black_box(ti), &opts, &mut ws, &mut sols)
                        .unwrap_or(0);
                }
                n
            })
        });
        g.bench_function(format!("{label}_near"), |b| {
            b.iter(|| {
                let mut ok = 0;
                for (ti, qi) in t.iter().zip(q.chunks_exact(6)) {
                    ok += solver
                        .solve_near(black_box(ti), qi, &opts, &mut ws, &mut sols)
                        .is_ok() as usize;
                }
                ok
            })
        });
    }
    g.finish();
}

criterion_group!(benches, closed_form, calibrated, compliant_kr6);
criterion_main!(benches);
