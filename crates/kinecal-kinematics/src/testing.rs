//! Test support shared with other crates (feature `testing`): proptest strategies for random robots and joint
//! vectors, an independent textbook forward kinematics (4 × 4 link matrices, not the transform sequence), and
//! central-difference Jacobians.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use crate::eval::{rotation_error, Frame, Program, Span};
use crate::robot::{Convention, FramePose, JointType, LinkSpec, Robot, RobotSpec};
use nalgebra::{Matrix4, Vector3};
use proptest::prelude::*;
use std::f64::consts::PI;

/// Icli 2020, Table 5.1: the identified joint compliances of the KUKA KR6 R700 sixx, in its unit 10⁻³ °/(N·m)
/// (multiply by `1e-3 · π / 180` for rad/(N·m)).
pub const ICLI2020_COMPLIANCE: [(&str, f64); 5] = [
    ("j2.c", 2.987),
    ("j3.c", -3.238),
    ("j4.c", -8.723),
    ("j5.c", -25.489),
    ("j6.c", -28.161),
];

/// `n` deterministic joint vectors (row-major `n × J`), uniform inside the joint limits, `unlimited` for a joint
/// without limits: splitmix64 from `seed`, reproducible without a random-number dependency.
pub fn joint_samples(robot: &Robot, n: usize, seed: u64, unlimited: (f64, f64)) -> Vec<f64> {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut q = Vec::with_capacity(n * robot.n_joints());
    for _ in 0..n {
        for l in robot.joint_limits() {
            let (lo, hi) = l.unwrap_or(unlimited);
            q.push(lo + (hi - lo) * next());
        }
    }
    q
}

/// Angles that are often exactly special (0, ±π/2, π) or anything.
pub fn angle() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(0.0),
        1 => Just(PI / 2.0),
        1 => Just(-PI / 2.0),
        1 => Just(PI),
        4 => -PI..PI,
    ]
}

/// Lengths in metres, often exactly zero.
pub fn length() -> impl Strategy<Value = f64> {
    prop_oneof![1 => Just(0.0), 3 => -0.6..0.6f64]
}

pub fn frame() -> impl Strategy<Value = FramePose> {
    (length(), length(), length(), angle(), -1.4..1.4f64, angle()).prop_map(
        |(x, y, z, rz, ry, rx)| FramePose {
            x,
            y,
            z,
            rz,
            ry,
            rx,
        },
    )
}

fn link(conv: Convention) -> impl Strategy<Value = LinkSpec> {
    let jt = prop_oneof![6 => Just(JointType::Revolute), 2 => Just(JointType::Prismatic), 1 => Just(JointType::Fixed)];
    let beta = if conv == Convention::Mdh {
        prop_oneof![2 => Just(None), 1 => (-0.3..0.3f64).prop_map(Some)].boxed()
    } else {
        Just(None).boxed()
    };
    (jt, length(), angle(), length(), angle(), beta, 0.9..1.1f64).prop_map(
        |(joint_type, a, alpha, d, theta, beta, gain)| LinkSpec {
            joint_type,
            a,
            alpha,
            d,
            theta,
            beta,
            gain: if joint_type == JointType::Fixed {
                1.0
            } else {
                gain
            },
            limits: None,
        },
    )
}

/// A random robot: DH or MDH, 1–7 links (at least one moving), optional base and tool frames, random gains.
pub fn robot_spec() -> impl Strategy<Value = RobotSpec> {
    prop_oneof![Just(Convention::Dh), Just(Convention::Mdh)]
        .prop_flat_map(|conv| {
            (
                Just(conv),
                prop::collection::vec(link(conv), 1..=7),
                prop::option::of(frame()),
                prop::option::of(frame()),
            )
        })
        .prop_map(|(convention, mut links, base, tool)| {
            if links.iter().all(|l| l.joint_type == JointType::Fixed) {
                links[0].joint_type = JointType::Revolute;
            }
            RobotSpec {
                name: "random".into(),
                convention,
                links,
                base,
                tool,
            }
        })
}

/// A random robot and `n` joint vectors for it.
pub fn robot_and_joints(n: usize) -> impl Strategy<Value = (Robot, Vec<f64>)> {
    robot_spec().prop_flat_map(move |spec| {
        let r = Robot::new(&spec).unwrap(); // allow-panic: test support (feature `testing`)
        let nj = r.n_joints();
        (Just(r), prop::collection::vec(-PI..PI, n * nj))
    })
}

fn rx(a: f64) -> Matrix4<f64> {
    let (s, c) = a.sin_cos();
    Matrix4::new(
        1.0, 0.0, 0.0, 0.0, 0.0, c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, 1.0,
    )
}
fn ry(a: f64) -> Matrix4<f64> {
    let (s, c) = a.sin_cos();
    Matrix4::new(
        c, 0.0, s, 0.0, 0.0, 1.0, 0.0, 0.0, -s, 0.0, c, 0.0, 0.0, 0.0, 0.0, 1.0,
    )
}
fn rz(a: f64) -> Matrix4<f64> {
    let (s, c) = a.sin_cos();
    Matrix4::new(
        c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    )
}
fn tr(x: f64, y: f64, z: f64) -> Matrix4<f64> {
    Matrix4::new_translation(&Vector3::new(x, y, z))
}

fn frame_matrix(f: &FramePose) -> Matrix4<f64> {
    tr(f.x, f.y, f.z) * rz(f.rz) * ry(f.ry) * rx(f.rx)
}

/// Textbook forward kinematics from a [`RobotSpec`]: the closed-form DH link matrix (the cube-vertex report "Definition 2"), the
/// MDH matrix (Icli 2020 eq. 3.2) and the Hayati product (eq. 3.3), multiplied as 4 × 4 matrices.
pub fn reference_fk(spec: &RobotSpec, q: &[f64]) -> Matrix4<f64> {
    let mut t = spec
        .base
        .map(|b| frame_matrix(&b))
        .unwrap_or_else(Matrix4::identity);
    let mut j = 0;
    for l in &spec.links {
        let (mut theta, mut d) = (l.theta, l.d);
        match l.joint_type {
            JointType::Revolute => {
                theta += l.gain * q[j];
                j += 1;
            }
            JointType::Prismatic => {
                d += l.gain * q[j];
                j += 1;
            }
            JointType::Fixed => {}
        }
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = l.alpha.sin_cos();
        let a = l.a;
        let m = match spec.convention {
            Convention::Dh => Matrix4::new(
                ct,
                -st * ca,
                st * sa,
                a * ct, //
                st,
                ct * ca,
                -ct * sa,
                a * st, //
                0.0,
                sa,
                ca,
                d, //
                0.0,
                0.0,
                0.0,
                1.0,
            ),
            Convention::Mdh => match l.beta {
                None => Matrix4::new(
                    ct,
                    -st,
                    0.0,
                    a, //
                    st * ca,
                    ct * ca,
                    -sa,
                    -d * sa, //
                    st * sa,
                    ct * sa,
                    ca,
                    d * ca, //
                    0.0,
                    0.0,
                    0.0,
                    1.0,
                ),
                Some(b) => rx(l.alpha) * tr(a, 0.0, 0.0) * ry(b) * rz(theta) * tr(0.0, 0.0, d),
            },
            Convention::Urdf => panic!("the textbook forward kinematics covers DH and MDH links"),
        };
        t *= m;
    }
    if let Some(tool) = spec.tool {
        t *= frame_matrix(&tool);
    }
    t
}

/// Central-difference identification Jacobian (rows `[dp; dω]`, 6 × m row-major) of the TCP w.r.t. the parameters
/// `cols`, step `h` in SI units.
pub fn fd_identification_jacobian(robot: &Robot, q: &[f64], cols: &[usize], h: f64) -> Vec<f64> {
    let m = cols.len();
    let mut out = vec![0.0; 6 * m];
    let base = robot.values();
    let fk_with = |values: &[f64]| {
        let r = robot.with_values(values).unwrap(); // allow-panic: test support (feature `testing`)
        Program::new(&r, Span::default(), &[])
            .unwrap()
            .fk(q)
            .unwrap() // allow-panic: test support (feature `testing`)
    };
    for (k, &p) in cols.iter().enumerate() {
        let (mut vp, mut vm) = (base.clone(), base.clone());
        vp[p] += h;
        vm[p] -= h;
        store_central(&mut out, m, k, &fk_with(&vp), &fk_with(&vm), h);
    }
    out
}

/// Central-difference geometric joint Jacobian (6 × J row-major).
pub fn fd_joint_jacobian(robot: &Robot, q: &[f64], h: f64) -> Vec<f64> {
    let prog = Program::new(robot, Span::default(), &[]).unwrap(); // allow-panic: test support (feature `testing`)
    let nj = q.len();
    let mut out = vec![0.0; 6 * nj];
    for j in 0..nj {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[j] += h;
        qm[j] -= h;
        let (fp, fm) = (prog.fk(&qp).unwrap(), prog.fk(&qm).unwrap()); // allow-panic: test support (feature `testing`)
        store_central(&mut out, nj, j, &fp, &fm, h);
    }
    out
}

/// Column `k` of a row-major `6 × m` central-difference Jacobian from the end frames one step `h` either side:
/// position rows, then the rotation vector from `minus` to `plus`.
fn store_central(out: &mut [f64], m: usize, k: usize, plus: &Frame, minus: &Frame, h: f64) {
    for r in 0..3 {
        out[r * m + k] = (plus.t[r] - minus.t[r]) / (2.0 * h);
    }
    let w = rotation_error(&minus.rotation(), &plus.rotation()) / (2.0 * h);
    for r in 0..3 {
        out[(3 + r) * m + k] = w[r];
    }
}

/// Largest column-wise relative difference `max_k ‖a_k − b_k‖∞ / max(‖b_k‖∞, 1)` between two row-major
/// `rows × m` matrices.
pub fn max_rel_col_error(a: &[f64], b: &[f64], rows: usize, m: usize) -> f64 {
    let mut worst = 0.0f64;
    for k in 0..m {
        let mut diff = 0.0f64;
        let mut scale = 1.0f64;
        for r in 0..rows {
            diff = diff.max((a[r * m + k] - b[r * m + k]).abs());
            scale = scale.max(b[r * m + k].abs());
        }
        worst = worst.max(diff / scale);
    }
    worst
}
