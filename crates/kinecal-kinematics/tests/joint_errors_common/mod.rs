//! Shared by the joint-error tests: the exact model's poses through the joint-error layer, its central-difference
//! Jacobian (one Richardson step) and the column-wise comparison.
#![allow(dead_code, clippy::unwrap_used)]

use kinecal_kinematics::eval::{effective_joints, fk_batch, rotation_error, Program, Span};
use kinecal_kinematics::{Robot, Unit};
use nalgebra::Matrix3;

/// Row-major 4 × 4 poses of `q` at parameter values `v`, through the joint-error layer with directions `d`.
pub fn frames(robot: &Robot, v: &[f64], q: &[f64], d: Option<&[f64]>) -> Vec<f64> {
    let mut qe = vec![0.0; q.len()];
    effective_joints(robot, v, q, d, &mut qe).unwrap();
    let prog = Program::with_values(robot, v, Span::default(), &[]).unwrap();
    let mut out = vec![0.0; 16 * (q.len() / robot.n_joints())];
    fk_batch(&prog, &qe, &mut out).unwrap();
    out
}

pub fn rot(f: &[f64]) -> Matrix3<f64> {
    Matrix3::new(f[0], f[1], f[2], f[4], f[5], f[6], f[8], f[9], f[10])
}

/// Central-difference pose Jacobian (rows `[dp; dω]`, row-major `(6n) × m`) of the exact model, with one Richardson
/// step (steps h and h/2: truncation error O(h⁴)).
pub fn fd_jacobian(robot: &Robot, q: &[f64], d: Option<&[f64]>, cols: &[usize]) -> Vec<f64> {
    let n = q.len() / robot.n_joints();
    let m = cols.len();
    let v0 = robot.values();
    let mut out = vec![0.0; 6 * n * m];
    let central = |p: usize, h: f64| {
        let (mut vp, mut vm) = (v0.clone(), v0.clone());
        vp[p] += h;
        vm[p] -= h;
        let (fp, fm) = (frames(robot, &vp, q, d), frames(robot, &vm, q, d));
        let mut c = vec![0.0; 6 * n];
        for i in 0..n {
            let (a, b) = (&fp[16 * i..16 * i + 16], &fm[16 * i..16 * i + 16]);
            for r in 0..3 {
                c[6 * i + r] = (a[4 * r + 3] - b[4 * r + 3]) / (2.0 * h);
            }
            let w = rotation_error(&rot(b), &rot(a)) / (2.0 * h);
            for r in 0..3 {
                c[6 * i + 3 + r] = w[r];
            }
        }
        c
    };
    for (k, &p) in cols.iter().enumerate() {
        let h = if robot.parameters()[p].unit == Unit::Compliance {
            1e-7
        } else {
            1e-4
        };
        let (c1, c2) = (central(p, h), central(p, h / 2.0));
        for r in 0..6 * n {
            out[r * m + k] = (4.0 * c2[r] - c1[r]) / 3.0;
        }
    }
    out
}

/// Largest column-wise relative difference over all rows.
pub fn max_rel(a: &[f64], b: &[f64], m: usize) -> f64 {
    let rows = a.len() / m;
    (0..m)
        .map(|k| {
            let d = (0..rows)
                .map(|r| (a[r * m + k] - b[r * m + k]).abs())
                .fold(0.0, f64::max);
            let s = (0..rows).map(|r| b[r * m + k].abs()).fold(1.0, f64::max);
            d / s
        })
        .fold(0.0, f64::max)
}
