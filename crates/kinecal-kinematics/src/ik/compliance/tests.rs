//! Tests of the compiled compliance layer: against the general layer, central differences, the fixed-point
//! inversion and a dense solve.
use super::*;
use crate::builtin;
use crate::eval::effective_joints;
use crate::ik::invert_joint_errors;
use crate::robot::{GravitySpec, JointTermsSpec, JointType, LinkSpec, Mass, RobotSpec};
use crate::testing::{joint_samples, ICLI2020_COMPLIANCE};

/// The KR6 R700 sixx (masses and 6 kg payload of Icli 2020) with Icli's Table 5.1 geometry and compliances
/// times `scale`.
fn kr6(scale: f64) -> Robot {
    let nominal = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let truth = builtin::load("kuka_kr6_r700_sixx_icli2020").unwrap();
    let r = nominal.with_values(&truth.values()).unwrap();
    let mut v = r.values();
    for (name, c) in ICLI2020_COMPLIANCE {
        let k = r.parameters().iter().position(|p| p.name == name).unwrap();
        v[k] = scale * c * 1e-3 * std::f64::consts::PI / 180.0;
    }
    r.with_values(&v).unwrap()
}

/// A 5-joint arm with a prismatic third joint, gains ≠ 1, tilted gravity, a payload off the flange axis.
fn prismatic_arm() -> Robot {
    let links = vec![
        LinkSpec::revolute(0.0, 0.0, 0.4, 0.1),
        LinkSpec::revolute(0.05, -1.5, 0.0, -0.3),
        LinkSpec {
            joint_type: JointType::Prismatic,
            ..LinkSpec::revolute(0.3, 0.2, 0.1, 0.0)
        },
        LinkSpec {
            gain: -1.3,
            ..LinkSpec::revolute(0.02, 1.4, 0.25, 0.2)
        },
        LinkSpec::revolute(0.0, -1.2, 0.1, 0.0),
    ];
    let base = builtin::load("kuka_kr6_r700_sixx").unwrap().to_spec();
    let r = Robot::new(&RobotSpec {
        links,
        base: None,
        tool: None,
        ..base
    })
    .unwrap();
    let mut g = GravitySpec::new(5);
    for (l, m) in [(1, 8.0), (2, 5.0), (3, 3.0), (4, 1.5)] {
        g.links[l] = Some(Mass {
            mass: m,
            com: [0.05 * l as f64, -0.02, 0.1],
        });
    }
    g.gravity = [1.2, -0.7, -9.7];
    g.payload = Some(Mass {
        mass: 4.0,
        com: [0.03, 0.02, 0.12],
    });
    g.compliance = vec![Some(2e-4), Some(-3e-4), None, Some(5e-4), Some(-8e-4)];
    r.with_gravity(&g).unwrap()
}

fn configurations(robot: &Robot, n: usize, seed: u64) -> Vec<f64> {
    joint_samples(robot, n, seed, (-0.4, 0.4))
}

/// The compiled layer's effective values are the general layer's (same operations: equal to rounding).
#[test]
fn effective_values_match_the_general_layer() {
    for robot in [kr6(1.0), kr6(40.0), prismatic_arm()] {
        let nj = robot.n_joints();
        let v = robot.values();
        let layer = ComplianceLayer::new(&robot, &v).unwrap();
        let q = configurations(&robot, 200, 1);
        let mut want = vec![0.0; q.len()];
        effective_joints(&robot, &v, &q, None, &mut want).unwrap();
        let mut got = vec![0.0; nj];
        let mut moved = 0.0f64;
        for (qi, wi) in q.chunks_exact(nj).zip(want.chunks_exact(nj)) {
            layer.effective(qi, &mut got);
            for j in 0..nj {
                assert!((got[j] - wi[j]).abs() <= 1e-15, "{got:?} vs {wi:?}");
                moved = moved.max((wi[j] - qi[j]).abs());
            }
        }
        assert!(moved > 1e-4, "the layer must matter: {moved}");
    }
}

/// `∂q_eff/∂q` against central differences of the effective values.
#[test]
fn joint_jacobian_matches_central_differences() {
    for robot in [kr6(1.0), kr6(40.0), prismatic_arm()] {
        let nj = robot.n_joints();
        let layer = ComplianceLayer::new(&robot, &robot.values()).unwrap();
        let q = configurations(&robot, 50, 2);
        let (mut eff, mut jac) = (vec![0.0; nj], vec![0.0; nj * nj]);
        let (mut ep, mut em) = (vec![0.0; nj], vec![0.0; nj]);
        let h = 1e-5;
        for qi in q.chunks_exact(nj) {
            layer.effective_with_jacobian(qi, &mut eff, &mut jac);
            let mut worst = 0.0f64;
            let mut scale = 0.0f64;
            for k in 0..nj {
                let mut qp = qi.to_vec();
                let mut qm = qi.to_vec();
                qp[k] += h;
                qm[k] -= h;
                layer.effective(&qp, &mut ep);
                layer.effective(&qm, &mut em);
                for j in 0..nj {
                    // the layer's part of the derivative (the identity removed)
                    let fd = (ep[j] - em[j]) / (2.0 * h) - if j == k { 1.0 } else { 0.0 };
                    let an = jac[j * nj + k] - if j == k { 1.0 } else { 0.0 };
                    worst = worst.max((fd - an).abs());
                    scale = scale.max(an.abs());
                }
            }
            assert!(scale > 0.0);
            assert!(worst <= 1e-7 * scale, "{worst:e} against {scale:e}");
        }
    }
}

/// Newton's inversion reaches the tolerance in a few evaluations and agrees with the fixed-point inversion.
#[test]
fn newton_inversion_round_trips() {
    for (robot, most) in [(kr6(1.0), 3), (kr6(40.0), 5), (prismatic_arm(), 5)] {
        let nj = robot.n_joints();
        let v = robot.values();
        let layer = ComplianceLayer::new(&robot, &v).unwrap();
        let q = configurations(&robot, 200, 3);
        let mut q_eff = vec![0.0; q.len()];
        effective_joints(&robot, &v, &q, None, &mut q_eff).unwrap();
        let mut fixed = vec![0.0; q.len()];
        let none = Inversion {
            iterations: 0,
            residual: 0.0,
            joint: 1,
            converged: false,
        };
        let mut rep = vec![none; q.len() / nj];
        invert_joint_errors(&robot, &v, &q_eff, None, &mut fixed, &mut rep).unwrap();
        let (mut back, mut eff) = (vec![0.0; nj], vec![0.0; nj]);
        for (i, (ti, qi)) in q_eff.chunks_exact(nj).zip(q.chunks_exact(nj)).enumerate() {
            let r = layer.invert(ti, &mut back, &mut eff);
            assert!(r.converged && r.iterations <= most, "{r:?}");
            assert!(r.residual <= INVERSION_TOLERANCE);
            let mut again = vec![0.0; nj];
            layer.effective(&back, &mut again);
            assert_eq!(again, eff);
            for j in 0..nj {
                assert!((eff[j] - ti[j]).abs() <= INVERSION_TOLERANCE);
                assert!((back[j] - qi[j]).abs() <= 1e-12, "{back:?} vs {qi:?}");
                assert!((back[j] - fixed[i * nj + j]).abs() <= 1e-12);
            }
        }
    }
}

/// The Newton system against a dense solve: near the identity (the Neumann branch), far from it (LU), singular.
#[test]
fn newton_step_solves() {
    for scale in [1e-3, 0.07, 3.0] {
        let m = nalgebra::Matrix6::<f64>::from_fn(|i, k| {
            let e = ((i * 7 + k * 3) % 11) as f64 - 5.0;
            if i == k {
                1.0 + scale * e
            } else {
                scale * e
            }
        });
        let mut jac = [[0.0; MAX_JOINTS]; MAX_JOINTS];
        for i in 0..6 {
            for k in 0..6 {
                jac[i][k] = m[(i, k)];
            }
        }
        let b = nalgebra::Vector6::new(1.0, -2.0, 0.5, 3.0, -1.5, 0.25);
        let want = m.lu().solve(&b).unwrap();
        let mut r = [0.0; MAX_JOINTS];
        r[..6].copy_from_slice(b.as_slice());
        assert!(newton_step(6, &jac, &mut r));
        for i in 0..6 {
            assert!(
                (r[i] - want[i]).abs() <= 1e-9 * want.amax(),
                "{scale}: {r:?} vs {want}"
            );
        }
    }
    let mut jac = [[0.0; MAX_JOINTS]; MAX_JOINTS];
    jac[0][0] = 1.0;
    let mut r = [1.0; MAX_JOINTS];
    assert!(!newton_step(2, &jac, &mut r));
}

/// A layer too compliant to invert everywhere is reported, bounded, never looped on.
#[test]
fn too_compliant_is_reported() {
    let robot = kr6(1500.0);
    let nj = 6;
    let v = robot.values();
    let layer = ComplianceLayer::new(&robot, &v).unwrap();
    let q = configurations(&robot, 100, 4);
    let mut q_eff = vec![0.0; q.len()];
    effective_joints(&robot, &v, &q, None, &mut q_eff).unwrap();
    let (mut back, mut eff) = (vec![0.0; nj], vec![0.0; nj]);
    for ti in q_eff.chunks_exact(nj) {
        let r = layer.invert(ti, &mut back, &mut eff);
        assert!(r.iterations <= MAX_INVERSION_ITERATIONS);
        let worst = eff
            .iter()
            .zip(ti)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if r.converged {
            assert!(worst <= INVERSION_TOLERANCE, "{r:?}");
        } else {
            assert!(r.error().is_some());
            assert_eq!(r.residual, worst);
        }
    }
}

/// Not compiled (the general layer applies) without active compliance or with active backlash/periodic terms.
#[test]
fn applies_to_compliance_alone() {
    let geometric = builtin::load("kuka_kr6_r700_sixx").unwrap();
    assert!(ComplianceLayer::new(&geometric, &geometric.values()).is_none());
    let robot = kr6(1.0);
    let mut spec = JointTermsSpec::new(robot.links().len());
    spec.backlash[2] = Some(1e-4);
    let terms = robot.with_joint_terms(&spec).unwrap();
    assert!(ComplianceLayer::new(&terms, &terms.values()).is_none());
    // zero-valued terms change nothing: the compiled layer applies
    spec.backlash[2] = Some(0.0);
    let zero = robot.with_joint_terms(&spec).unwrap();
    assert!(ComplianceLayer::new(&zero, &zero.values()).is_some());
}
