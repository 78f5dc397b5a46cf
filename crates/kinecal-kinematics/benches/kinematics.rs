//! Batch forward kinematics and FK + identification Jacobian on the KR6 R700 sixx model (Icli 2020), n = 10 000.
//!
//! `cargo bench -p kinecal-kinematics` — figures in docs/performance.md.
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use kinecal_kinematics::eval::{
    fk_batch, identification_jacobian_batch, identification_jacobian_blocked, positions_batch,
    JacobianKind, Program, Span,
};
use kinecal_kinematics::{builtin, Robot};
use std::hint::black_box;

/// Deterministic pseudo-random joint vectors inside the joint limits (splitmix64).
fn joints(robot: &Robot, n: usize) -> Vec<f64> {
    kinecal_kinematics::testing::joint_samples(robot, n, 0x9E37_79B9_7F4A_7C15, (-3.0, 3.0))
}

fn bench(c: &mut Criterion) {
    for n in [10_000, 1_000] {
        bench_n(c, n);
    }
}

/// n = 10 000 is the figure (outputs exceed L2: partly memory-bound); n = 1 000 stays in cache.
fn bench_n(c: &mut Criterion, n: usize) {
    let robot = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let q = joints(&robot, n);
    let mut g = c.benchmark_group("kr6_r700");
    g.throughput(Throughput::Elements(n as u64));
    let fk_prog = Program::new(&robot, Span::default(), &[]).unwrap();
    let mut poses = vec![0.0; 16 * n];
    g.bench_function(BenchmarkId::new("fk_4x4", n), |b| {
        b.iter(|| fk_batch(&fk_prog, black_box(&q), &mut poses).unwrap())
    });
    let mut pos = vec![0.0; 3 * n];
    g.bench_function(BenchmarkId::new("fk_positions", n), |b| {
        b.iter(|| positions_batch(&fk_prog, black_box(&q), &mut pos).unwrap())
    });
    // All 26 geometric parameters of Icli 2020 plus the five joint gains of axes 2-6 stand in for the 31 columns
    // until the compliance parameters exist.
    let mut cols = robot.identified_indices();
    for j in 2..=6 {
        cols.push(robot.param_index(&format!("j{j}.gain")).unwrap());
    }
    assert_eq!(cols.len(), 31);
    let jprog = Program::new(&robot, Span::default(), &cols).unwrap();
    let mut jac = vec![0.0; 3 * cols.len() * n];
    g.bench_function(BenchmarkId::new("fk_position_jacobian_3x31", n), |b| {
        b.iter(|| {
            identification_jacobian_batch(
                &jprog,
                black_box(&q),
                JacobianKind::Position,
                &mut jac,
                None,
            )
            .unwrap()
        })
    });
    // The same values in the column-blocked layout the identification engine consumes (contiguous SIMD stores).
    g.bench_function(
        BenchmarkId::new("fk_position_jacobian_3x31_blocked", n),
        |b| {
            b.iter(|| {
                identification_jacobian_blocked(
                    &jprog,
                    black_box(&q),
                    JacobianKind::Position,
                    &mut jac,
                    3 * n,
                    None,
                )
                .unwrap()
            })
        },
    );
    let mut jac6 = vec![0.0; 6 * cols.len() * n];
    g.bench_function(BenchmarkId::new("fk_pose_jacobian_6x31", n), |b| {
        b.iter(|| {
            identification_jacobian_batch(
                &jprog,
                black_box(&q),
                JacobianKind::Pose,
                &mut jac6,
                Some(&mut poses),
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
