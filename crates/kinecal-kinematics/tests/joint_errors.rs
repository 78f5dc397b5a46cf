//! The joint-error layer (joint compliance under gravity) on random robots: the static Newton–Euler torques agree
//! with the derivative of the potential energy (computed independently, from forward kinematics of truncated
//! chains), and the analytic identification Jacobian — compliance columns, gain columns, and the coupling of the
//! compliance terms with every geometric parameter — agrees with central differences of the exact model.
#![allow(clippy::unwrap_used, missing_docs)]

mod joint_errors_common;

use joint_errors_common::{fd_jacobian, max_rel};
use kinecal_kinematics::eval::{
    effective_joints, joint_error_jacobian_batch, joint_torques, JacobianKind, Program, Span,
};
use kinecal_kinematics::robot::{GravitySpec, Mass};
use kinecal_kinematics::testing::robot_spec;
use kinecal_kinematics::{builtin, FramePose, JointType, KinematicsError, Robot, RobotSpec, Unit};
use proptest::prelude::*;
use std::f64::consts::PI;

const N: usize = 3;

/// A random robot with random masses, payload, gravity direction and compliance values, and `N` configurations.
fn gravity_robot() -> impl Strategy<Value = (Robot, Vec<f64>)> {
    robot_spec()
        .prop_flat_map(|spec| {
            let nl = spec.links.len();
            let mass = (0.0..20.0f64, prop::array::uniform3(-0.3..0.3f64));
            (
                Just(spec),
                prop::collection::vec(prop::option::of(mass.clone()), nl),
                mass,
                prop::array::uniform3(-1.0..1.0f64),
                prop::collection::vec(-2e-3..2e-3f64, nl),
                prop::collection::vec(-PI..PI, N * 8),
            )
        })
        .prop_map(|(spec, masses, payload, dir, comp, q)| {
            let r = Robot::new(&spec).unwrap();
            let mut g = GravitySpec::new(spec.links.len());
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
                    g.compliance[i] = Some(comp[i]);
                }
            }
            let r = r.with_gravity(&g).unwrap();
            let nj = r.n_joints();
            (r, q[..N * nj].to_vec())
        })
}

/// End frames of the exact model (joint errors included) at parameter values `v`.
fn analytic(robot: &Robot, q: &[f64], cols: &[usize]) -> Vec<f64> {
    let v = robot.values();
    let prog = Program::with_values(robot, &v, Span::default(), cols).unwrap();
    let n = q.len() / robot.n_joints();
    let mut jac = vec![0.0; 6 * n * cols.len()];
    joint_error_jacobian_batch(
        &prog,
        robot,
        &v,
        cols,
        q,
        None,
        JacobianKind::Pose,
        &mut jac,
        None,
    )
    .unwrap();
    jac
}

/// The world positions of every mass (links' and payload) from forward kinematics of truncated chains.
fn potential(spec: &RobotSpec, g: &GravitySpec, q: &[f64]) -> f64 {
    let mut u = 0.0;
    let mut put = |k: usize, m: &Mass| {
        let sub = RobotSpec {
            links: spec.links[..k].to_vec(),
            tool: Some(FramePose {
                x: m.com[0],
                y: m.com[1],
                z: m.com[2],
                ..FramePose::default()
            }),
            ..spec.clone()
        };
        let Ok(r) = Robot::new(&sub) else { return }; // a prefix without a moving joint: nothing moves it
        let nj = r.n_joints();
        let c = Program::new(&r, Span::default(), &[])
            .unwrap()
            .fk(&q[..nj])
            .unwrap()
            .t;
        u -= m.mass * (g.gravity[0] * c[0] + g.gravity[1] * c[1] + g.gravity[2] * c[2]);
    };
    for (k, m) in g.links.iter().enumerate() {
        if let Some(m) = m {
            put(k + 1, m);
        }
    }
    if let Some(p) = &g.payload {
        put(spec.links.len(), p);
    }
    u
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// τⱼ = (1/gainⱼ) ∂U/∂qⱼ (virtual work), U the potential energy of every mass.
    #[test]
    fn torques_are_the_gradient_of_the_potential_energy(rq in gravity_robot()) {
        let (robot, q) = rq;
        let spec = robot.to_spec();
        let g = robot.gravity_spec().unwrap();
        let nj = robot.n_joints();
        let tau = joint_torques(&robot, &robot.values(), &q).unwrap();
        let gains: Vec<f64> = spec.links.iter().filter(|l| l.joint_type != JointType::Fixed).map(|l| l.gain).collect();
        for i in 0..N {
            let qi = &q[i * nj..(i + 1) * nj];
            for j in 0..nj {
                if robot.joint_types()[j] != JointType::Revolute {
                    continue;
                }
                let h = 1e-6;
                let (mut qp, mut qm) = (qi.to_vec(), qi.to_vec());
                qp[j] += h;
                qm[j] -= h;
                let du = (potential(&spec, &g, &qp) - potential(&spec, &g, &qm)) / (2.0 * h) / gains[j];
                let t = tau[i * nj + j];
                prop_assert!((t - du).abs() <= 1e-6 * du.abs().max(1.0), "joint {}: τ {t} vs ∂U/∂θ {du}", j + 1);
            }
        }
    }

    /// Every column, compliance and geometric (with the coupling through the torques), against central differences.
    #[test]
    fn jacobian_matches_central_differences(rq in gravity_robot()) {
        let (robot, q) = rq;
        let cols: Vec<usize> = (0..robot.parameters().len()).collect();
        let a = analytic(&robot, &q, &cols);
        let f = fd_jacobian(&robot, &q, None, &cols);
        let e = max_rel(&a, &f, cols.len());
        prop_assert!(e <= 1e-6, "max relative column error {e:e}");
    }
}

/// On the KR6 with the compliances of Icli's Table 5.1: the analytic Jacobian matches central differences to 1e-7,
/// and the coupling of the compliance terms with the geometric parameters (what a Jacobian without ∂τ/∂p would miss)
/// is far above that: the test would catch its omission.
#[test]
fn kr6_coupling_is_included_and_matters() {
    let r = builtin::load("kuka_kr6_r700_sixx_trical31").unwrap();
    let mut v = r.values();
    let deg = PI / 180.0 * 1e-3;
    for (name, c) in kinecal_kinematics::testing::ICLI2020_COMPLIANCE {
        v[r.param_index(name).unwrap()] = c * deg;
    }
    let r = r.with_values(&v).unwrap();
    let q = [
        0.3, -1.2, 1.9, 0.4, -0.8, 1.1, -0.5, -0.6, 0.5, -1.5, 1.2, 0.3,
    ];
    let cols = r.identified_indices();
    let a = analytic(&r, &q, &cols);
    let f = fd_jacobian(&r, &q, None, &cols);
    let e = max_rel(&a, &f, cols.len());
    assert!(e <= 1e-7, "max relative column error {e:e}");
    // Without the coupling: the geometric kernels' columns at the effective joints, compliance columns as analytic.
    let mut qe = vec![0.0; q.len()];
    effective_joints(&r, &v, &q, None, &mut qe).unwrap();
    let prog = Program::with_values(&r, &v, Span::default(), &cols).unwrap();
    let mut plain = vec![0.0; a.len()];
    kinecal_kinematics::eval::identification_jacobian_batch(
        &prog,
        &qe,
        JacobianKind::Pose,
        &mut plain,
        None,
    )
    .unwrap();
    let m = cols.len();
    let comp: Vec<bool> = cols
        .iter()
        .map(|&p| r.parameters()[p].unit == Unit::Compliance)
        .collect();
    for row in 0..a.len() / m {
        for k in 0..m {
            if comp[k] {
                plain[row * m + k] = a[row * m + k];
            }
        }
    }
    let neglected = max_rel(&plain, &f, m);
    assert!(
        neglected > 1e-5,
        "the coupling should be visible: {neglected:e}"
    );
    eprintln!("KR6, Table 5.1 compliances: analytic vs FD {e:.1e}; without ∂τ/∂p {neglected:.1e} (relative per column)");
}

/// The torques do not depend on where the gravity model is attached: the world-frame gravity turns with the base.
#[test]
fn tilted_base_changes_the_torques_and_axis_one_has_none_when_vertical() {
    let r = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let q = [0.2, -1.0, 1.4, 0.3, 0.9, -0.4];
    let tau = joint_torques(&r, &r.values(), &q).unwrap();
    assert!(
        tau[0].abs() < 1e-9,
        "axis 1 parallel to gravity: τ1 = {}",
        tau[0]
    );
    assert!(tau[1].abs() > 10.0 && tau[2].abs() > 1.0, "{tau:?}");
    let mut v = r.values();
    v[r.param_index("base.ry").unwrap()] = 0.2;
    let tilted = joint_torques(&r, &v, &q).unwrap();
    assert!(
        tilted[0].abs() > 1.0,
        "a tilted base loads axis 1: {}",
        tilted[0]
    );
}

/// Bad input is refused with a typed error naming the field.
#[test]
fn refusals_name_the_field() {
    let r = builtin::load("puma560").unwrap();
    let nl = r.n_links();
    let field = |e: KinematicsError| match e {
        KinematicsError::InvalidField { field, reason } => (field, reason),
        other => panic!("expected a field error, got {other:?}"),
    };
    // compliance without masses
    let (f, why) = field(r.with_gravity(&GravitySpec::new(nl)).unwrap_err());
    assert_eq!(f, "masses");
    assert!(why.contains("compliance"), "{why}");
    // a payload on a robot without gravity model
    let (f, _) = field(
        r.with_payload(Some(Mass {
            mass: 1.0,
            com: [0.0; 3],
        }))
        .unwrap_err(),
    );
    assert_eq!(f, "payload");
    let mut g = GravitySpec::new(nl);
    g.links[1] = Some(Mass {
        mass: -1.0,
        com: [0.0; 3],
    });
    assert_eq!(field(r.with_gravity(&g).unwrap_err()).0, "j2.mass");
    g.links[1] = Some(Mass {
        mass: 1.0,
        com: [f64::NAN, 0.0, 0.0],
    });
    assert_eq!(field(r.with_gravity(&g).unwrap_err()).0, "j2.com");
    g.links[1] = Some(Mass {
        mass: 1.0,
        com: [0.0; 3],
    });
    g.gravity = [0.0; 3];
    assert_eq!(field(r.with_gravity(&g).unwrap_err()).0, "gravity");
    let kr6 = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let (f, _) = field(
        kr6.with_payload(Some(Mass {
            mass: f64::NAN,
            com: [0.0; 3],
        }))
        .unwrap_err(),
    );
    assert_eq!(f, "payload.mass");
    // compliance on a prismatic joint
    let spec = RobotSpec {
        links: vec![
            kinecal_kinematics::LinkSpec::revolute(0.0, 0.0, 0.0, 0.0),
            kinecal_kinematics::LinkSpec {
                joint_type: JointType::Prismatic,
                ..kinecal_kinematics::LinkSpec::revolute(0.3, 0.0, 0.0, 0.0)
            },
        ],
        ..r.to_spec()
    };
    let p = Robot::new(&RobotSpec {
        base: None,
        tool: None,
        ..spec
    })
    .unwrap();
    let mut g = GravitySpec::new(2);
    g.links[1] = Some(Mass {
        mass: 1.0,
        com: [0.0; 3],
    });
    g.compliance[1] = Some(1e-4);
    assert_eq!(field(p.with_gravity(&g).unwrap_err()).0, "j2.c");
}

/// Robot files: the gravity keys are read, written back and refused with the file's field and line.
#[test]
fn robot_file_keys() {
    use kinecal_kinematics::robot_file::{parse, to_toml, FileUnits};
    let f = builtin::load_file("kuka_kr6_r700_sixx_trical31").unwrap();
    let r = f.robot;
    assert_eq!(r.identified_indices().len(), 31);
    let g = r.gravity_spec().unwrap();
    assert_eq!(
        g.links[1],
        Some(Mass {
            mass: 10.0,
            com: [0.1575, 0.0, 0.0]
        })
    );
    assert!((g.links[3].unwrap().com[2] - 0.1825).abs() < 1e-15);
    assert_eq!(g.payload.unwrap().mass, 6.0);
    assert_eq!(g.gravity, [0.0, 0.0, -9.80665]);
    let mut v = r.values();
    v[r.param_index("j5.c").unwrap()] = -4.4e-4;
    let r = r.with_values(&v).unwrap();
    for (mm, deg) in [(true, true), (false, false)] {
        let text = to_toml(&r, FileUnits { mm, deg }, None, None);
        let back = parse(&text, "w.toml").unwrap().robot;
        assert_eq!(back.identified_indices(), r.identified_indices());
        for (a, b) in r.values().iter().zip(back.values()) {
            assert!((a - b).abs() <= 1e-15 * a.abs().max(1.0), "{a} vs {b}");
        }
        let gb = back.gravity_spec().unwrap();
        assert!((gb.payload.unwrap().com[2] + 0.097443).abs() < 1e-15);
    }
    let base = "links = 1\nconvention = \"mdh\"\n[units]\nlength = \"mm\"\nangle = \"deg\"\n";
    let joint = "[[joints]]\na = 0\nalpha = 0\nd = 0\ntheta = 0\n";
    let cases = [
        (
            format!(
                "{base}[payload]\ncom = [0, 0, 1]\n{joint}mass = 1\ncom = [1, 0, 0]\n[identify]\n"
            ),
            "payload.mass",
        ),
        (
            format!("{base}{joint}compliance = 0.001\n[identify]\n"),
            "joints[1].compliance",
        ),
        (
            format!("{base}{joint}mass = 1\n[identify]\n"),
            "joints[1].mass",
        ),
        (
            format!("{base}{joint}mass = 1\ncom = [1, 2]\n[identify]\n"),
            "joints[1].com",
        ),
        (
            format!("{base}{joint}mass = -1\ncom = [1, 2, 3]\n[identify]\n"),
            "joints[1].mass",
        ),
        (
            format!("{base}{joint}\n[identify]\ninclude = [\"j1.c\"]\n"),
            "has no masses",
        ),
    ];
    for (text, words) in cases {
        let e = parse(&text, "g.toml").unwrap_err().to_string();
        assert!(
            e.contains(words) && e.starts_with("g.toml:"),
            "{words}: {e}"
        );
    }
    let prismatic = format!("{base}[[joints]]\ntype = \"prismatic\"\na = 0\nalpha = 0\nd = 0\ntheta = 0\nmass = 1\ncom = [0, 0, 0]\ncompliance = 1\n[identify]\n");
    let e = parse(&prismatic, "g.toml").unwrap_err().to_string();
    assert!(
        e.contains("joints[1].compliance") && e.contains("revolute"),
        "{e}"
    );
}
