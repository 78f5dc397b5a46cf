//! The joint-error layer on batches that fill its SIMD groups (9 configurations: two groups of four and one left
//! over) on random robots with masses, compliance, backlash and periodic terms: the batch Jacobian, effective joints
//! and torques equal the same functions called one configuration at a time (the scalar path) to rounding, and the
//! batch Jacobian agrees with central differences of the exact model. (The other joint-error tests use three
//! configurations, which never reach the SIMD groups.)
#![allow(clippy::unwrap_used, missing_docs)]

mod joint_errors_common;

use joint_errors_common::{fd_jacobian, max_rel};
use kinecal_kinematics::eval::{
    effective_joints, joint_error_jacobian_batch, joint_torques, JacobianKind, Program, Span,
};
use kinecal_kinematics::robot::{GravitySpec, Harmonic, JointTermsSpec, Mass};
use kinecal_kinematics::testing::robot_spec;
use kinecal_kinematics::{JointType, Robot};
use proptest::prelude::*;
use std::f64::consts::PI;

const N: usize = 9;

/// A random robot with random masses, payload, gravity, compliance, and (optionally) backlash and harmonics 1 and 2
/// on every joint; `N` configurations and random approach directions.
fn robot() -> impl Strategy<Value = (Robot, Vec<f64>, Vec<f64>)> {
    robot_spec()
        .prop_flat_map(|spec| {
            let nl = spec.links.len();
            let mass = (0.0..20.0f64, prop::array::uniform3(-0.3..0.3f64));
            (
                Just(spec),
                prop::collection::vec(prop::option::of(mass.clone()), nl),
                mass,
                prop::array::uniform3(-1.0..1.0f64),
                prop::collection::vec(-2e-3..2e-3f64, 5 * nl),
                any::<bool>(),
                prop::collection::vec(-PI..PI, N * 8),
                prop::collection::vec(-1i8..=1, N * 8),
            )
        })
        .prop_map(|(spec, masses, payload, dir, vals, terms, q, d)| {
            let nl = spec.links.len();
            let mut g = GravitySpec::new(nl);
            for (i, m) in masses.into_iter().enumerate() {
                g.links[i] = m.map(|(mass, com)| Mass { mass, com });
            }
            g.payload = Some(Mass {
                mass: payload.0 + 0.5,
                com: payload.1,
            });
            let n = dir.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-3);
            g.gravity = dir.map(|v| 9.81 * v / n);
            for (i, l) in spec.links.iter().enumerate() {
                if l.joint_type == JointType::Revolute {
                    g.compliance[i] = Some(vals[5 * i + 4]);
                }
            }
            let mut r = Robot::new(&spec).unwrap().with_gravity(&g).unwrap();
            if terms {
                let mut t = JointTermsSpec::new(nl);
                for (i, l) in spec.links.iter().enumerate() {
                    if l.joint_type != JointType::Fixed {
                        t.backlash[i] = Some(vals[5 * i]);
                    }
                    if l.joint_type == JointType::Revolute {
                        t.harmonics[i] = vec![
                            Harmonic {
                                order: 1,
                                sin: vals[5 * i + 1],
                                cos: vals[5 * i + 2],
                            },
                            Harmonic {
                                order: 2,
                                sin: vals[5 * i + 3],
                                cos: -vals[5 * i + 1],
                            },
                        ];
                    }
                }
                r = r.with_joint_terms(&t).unwrap();
            }
            let nj = r.n_joints();
            let d = d[..N * nj].iter().map(|&v| v as f64).collect();
            (r, q[..N * nj].to_vec(), d)
        })
}

fn jacobian(robot: &Robot, q: &[f64], d: &[f64], cols: &[usize], kind: JacobianKind) -> Vec<f64> {
    let v = robot.values();
    let prog = Program::with_values(robot, &v, Span::default(), cols).unwrap();
    let n = q.len() / robot.n_joints();
    let mut jac = vec![0.0; kind.rows() * n * cols.len()];
    let mut poses = vec![0.0; 16 * n];
    joint_error_jacobian_batch(
        &prog,
        robot,
        &v,
        cols,
        q,
        Some(d),
        kind,
        &mut jac,
        Some(&mut poses),
    )
    .unwrap();
    jac.extend_from_slice(&poses);
    jac
}

/// The same, one configuration per call.
fn jacobian_one_by_one(
    robot: &Robot,
    q: &[f64],
    d: &[f64],
    cols: &[usize],
    kind: JacobianKind,
) -> Vec<f64> {
    let nj = robot.n_joints();
    let n = q.len() / nj;
    let (mut jac, mut poses) = (Vec::new(), Vec::new());
    for i in 0..n {
        let j = jacobian(
            robot,
            &q[i * nj..(i + 1) * nj],
            &d[i * nj..(i + 1) * nj],
            cols,
            kind,
        );
        let split = j.len() - 16;
        jac.extend_from_slice(&j[..split]);
        poses.extend_from_slice(&j[split..]);
    }
    jac.extend_from_slice(&poses);
    jac
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Batch (SIMD groups) against one configuration per call (the scalar path), both Jacobian kinds, every
    /// parameter a column; effective joints and torques likewise.
    #[test]
    fn batch_equals_one_by_one(rqd in robot()) {
        let (robot, q, d) = rqd;
        let nj = robot.n_joints();
        let cols: Vec<usize> = (0..robot.parameters().len()).collect();
        for kind in [JacobianKind::Position, JacobianKind::Pose] {
            let a = jacobian(&robot, &q, &d, &cols, kind);
            let b = jacobian_one_by_one(&robot, &q, &d, &cols, kind);
            let e = a.iter().zip(&b).map(|(x, y)| (x - y).abs() / (1.0 + y.abs())).fold(0.0, f64::max);
            prop_assert!(e <= 1e-12, "{kind:?}: batch vs one by one {e:e}");
        }
        let v = robot.values();
        let mut qa = vec![0.0; q.len()];
        effective_joints(&robot, &v, &q, Some(&d), &mut qa).unwrap();
        let ta = joint_torques(&robot, &v, &q).unwrap();
        for i in 0..N {
            let (qi, di) = (&q[i * nj..(i + 1) * nj], &d[i * nj..(i + 1) * nj]);
            let mut qb = vec![0.0; nj];
            effective_joints(&robot, &v, qi, Some(di), &mut qb).unwrap();
            let tb = joint_torques(&robot, &v, qi).unwrap();
            for j in 0..nj {
                prop_assert!((qa[i * nj + j] - qb[j]).abs() <= 1e-14 * (1.0 + qb[j].abs()));
                prop_assert!((ta[i * nj + j] - tb[j]).abs() <= 1e-12 * (1.0 + tb[j].abs()));
            }
        }
    }

    /// The batch Jacobian (SIMD groups included) against central differences, every parameter a column.
    #[test]
    fn batch_jacobian_matches_central_differences(rqd in robot()) {
        let (robot, q, d) = rqd;
        let cols: Vec<usize> = (0..robot.parameters().len()).collect();
        let a = jacobian(&robot, &q, &d, &cols, JacobianKind::Pose);
        let a = &a[..a.len() - 16 * N];
        let f = fd_jacobian(&robot, &q, Some(&d), &cols);
        let e = max_rel(a, &f, cols.len());
        prop_assert!(e <= 1e-7, "max relative column error {e:e}");
    }
}
