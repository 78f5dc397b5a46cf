//! Backlash and periodic joint errors on random robots: every Jacobian column (backlash, sine and cosine terms, gain
//! and offset columns of joints with terms, mixed with compliance under gravity) against central differences of the
//! exact model; the approach-direction rule against a brute force; the fast path; and the typed errors.
#![allow(clippy::unwrap_used, clippy::panic, missing_docs)]

mod joint_errors_common;

use joint_errors_common::{fd_jacobian, max_rel};
use kinecal_kinematics::eval::{
    approach_directions, direction_thresholds, effective_joints, identification_jacobian_batch,
    joint_error_jacobian_batch, JacobianKind, Program, Span,
};
use kinecal_kinematics::robot::{GravitySpec, Harmonic, JointTermsSpec, Mass};
use kinecal_kinematics::testing::robot_spec;
use kinecal_kinematics::{JointType, KinematicsError, LinkSpec, Robot, RobotSpec, Unit};
use proptest::prelude::*;
use std::f64::consts::PI;

const N: usize = 4;

/// A random robot with backlash on every moving joint, harmonics 1 and 3 on every revolute joint (random values),
/// optionally compliance under gravity, `N` configurations and random directions.
fn terms_robot() -> impl Strategy<Value = (Robot, Vec<f64>, Vec<f64>)> {
    robot_spec()
        .prop_flat_map(|spec| {
            let nl = spec.links.len();
            (
                Just(spec),
                prop::collection::vec(-1e-3..1e-3f64, 5 * nl),
                any::<bool>(),
                prop::collection::vec(-PI..PI, N * 8),
                prop::collection::vec(-1i8..=1, N * 8),
            )
        })
        .prop_map(|(spec, vals, gravity, q, d)| {
            let mut r = Robot::new(&spec).unwrap();
            let nl = spec.links.len();
            if gravity {
                let mut g = GravitySpec::new(nl);
                g.payload = Some(Mass {
                    mass: 3.0,
                    com: [0.02, -0.01, 0.05],
                });
                g.gravity = [1.0, -2.0, -9.5];
                for (i, l) in spec.links.iter().enumerate() {
                    g.links[i] = Some(Mass {
                        mass: 2.0 + i as f64,
                        com: [0.05, 0.01 * i as f64, -0.02],
                    });
                    if l.joint_type == JointType::Revolute {
                        g.compliance[i] = Some(vals[5 * i + 4]);
                    }
                }
                r = r.with_gravity(&g).unwrap();
            }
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
                            order: 3,
                            sin: vals[5 * i + 3],
                            cos: -vals[5 * i + 1],
                        },
                    ];
                }
            }
            let r = r.with_joint_terms(&t).unwrap();
            let nj = r.n_joints();
            let d: Vec<f64> = d[..N * nj].iter().map(|&v| v as f64).collect();
            (r, q[..N * nj].to_vec(), d)
        })
}

fn analytic(robot: &Robot, q: &[f64], d: Option<&[f64]>, cols: &[usize]) -> Vec<f64> {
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
        d,
        JacobianKind::Pose,
        &mut jac,
        None,
    )
    .unwrap();
    jac
}

/// The order rule, brute force: for each row and joint, walk back through the rows of its set (found by scanning
/// the whole array) to the latest explicit direction or above-threshold move.
fn brute_directions(q: &[f64], nj: usize, set: &[usize], ex: &[f64], thr: &[f64]) -> Vec<f64> {
    let n = q.len() / nj;
    let mut out = vec![0.0; n * nj];
    for i in 0..n {
        let rows: Vec<usize> = (0..=i).filter(|&r| set[r] == set[i]).collect();
        for j in 0..nj {
            let mut k = rows.len() - 1;
            out[i * nj + j] = loop {
                let r = rows[k];
                if !ex[r * nj + j].is_nan() {
                    break ex[r * nj + j];
                }
                if k == 0 {
                    break 0.0;
                }
                let dq = q[r * nj + j] - q[rows[k - 1] * nj + j];
                if dq > thr[j] {
                    break 1.0;
                }
                if dq < -thr[j] {
                    break -1.0;
                }
                k -= 1;
            };
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Every column — backlash, sine, cosine, compliance, gains, offsets and every geometric parameter — against
    /// central differences.
    #[test]
    fn jacobian_matches_central_differences(rqd in terms_robot()) {
        let (robot, q, d) = rqd;
        let cols: Vec<usize> = (0..robot.parameters().len()).collect();
        let a = analytic(&robot, &q, Some(&d), &cols);
        let f = fd_jacobian(&robot, &q, Some(&d), &cols);
        let e = max_rel(&a, &f, cols.len());
        prop_assert!(e <= 1e-7, "max relative column error {e:e}");
    }

    /// The order rule against the brute force: random set orders (interleaved sets), repeated rows (joints that do
    /// not move, or move by less than the threshold), explicit directions overriding it.
    #[test]
    fn direction_rule_matches_brute_force(
        nj in 1usize..4,
        steps in prop::collection::vec((0usize..3, prop::collection::vec((0u8..4, -1.0..1.0f64, 0u8..8), 3)), 1..40),
    ) {
        let thr: Vec<f64> = (0..nj).map(|j| if j == 1 { 1e-6 } else { 1e-5 }).collect();
        let mut last = [[0.0f64; 3]; 3];
        let (mut q, mut set, mut ex) = (Vec::new(), Vec::new(), Vec::new());
        for (s, cells) in &steps {
            for (j, &(mode, dq, e)) in cells.iter().take(nj).enumerate() {
                // 0: repeat, 1: move below the threshold, 2–3: a real move
                let v = match mode {
                    0 => last[*s][j],
                    1 => last[*s][j] + 0.5 * thr[j] * dq.signum(),
                    _ => last[*s][j] + dq,
                };
                last[*s][j] = v;
                q.push(v);
                ex.push(match e { 0 => -1.0, 1 => 0.0, 2 => 1.0, _ => f64::NAN });
            }
            set.push(*s);
        }
        let got = approach_directions(&q, nj, &set, Some(&ex), &thr).unwrap();
        prop_assert_eq!(&got, &brute_directions(&q, nj, &set, &ex, &thr));
        let none = vec![f64::NAN; ex.len()];
        let got = approach_directions(&q, nj, &set, None, &thr).unwrap();
        prop_assert_eq!(got, brute_directions(&q, nj, &set, &none, &thr));
    }
}

fn two_link(second: JointType) -> Robot {
    let mut l2 = LinkSpec::revolute(0.3, 0.0, 0.0, 0.0);
    l2.joint_type = second;
    Robot::new(&RobotSpec {
        name: "t".into(),
        convention: kinecal_kinematics::Convention::Mdh,
        links: vec![LinkSpec::revolute(0.0, 0.0, 0.1, 0.0), l2],
        base: None,
        tool: None,
    })
    .unwrap()
}

fn field(e: KinematicsError) -> (String, String) {
    match e {
        KinematicsError::InvalidField { field, reason } => (field, reason),
        o => panic!("expected InvalidField, got {o:?}"),
    }
}

/// A hand case of the rule: one set, a pose measured twice, a joint that stays, an explicit override.
#[test]
fn direction_rule_by_hand() {
    let q = [0.0, 0.0, 0.1, 0.0, 0.1, 0.0, 0.05, 0.2, 0.05, 0.2];
    let d = approach_directions(&q, 2, &[], None, &[1e-5, 1e-5]).unwrap();
    assert_eq!(d, [0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 1.0, -1.0, 1.0]);
    let ex = [
        f64::NAN,
        1.0,
        f64::NAN,
        f64::NAN,
        f64::NAN,
        -1.0,
        f64::NAN,
        f64::NAN,
        f64::NAN,
        f64::NAN,
    ];
    let d = approach_directions(&q, 2, &[], Some(&ex), &[1e-5, 1e-5]).unwrap();
    assert_eq!(d, [0.0, 1.0, 1.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0, 1.0]);
    // two sets: each starts unknown
    let d = approach_directions(&q, 2, &[0, 1, 0, 1, 1], None, &[1e-5, 1e-5]).unwrap();
    assert_eq!(d, [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 1.0, -1.0, 1.0]);
    let r = two_link(JointType::Prismatic);
    assert_eq!(direction_thresholds(&r), [1e-5, 1e-6]);
}

/// Terms at zero and not differentiated: the geometric kernels, bit for bit (the fast path), with or without
/// directions.
#[test]
fn zero_terms_take_the_geometric_path() {
    let r = two_link(JointType::Revolute);
    let mut t = JointTermsSpec::new(2);
    t.backlash = vec![Some(0.0), Some(0.0)];
    t.harmonics[1] = vec![Harmonic {
        order: 2,
        sin: 0.0,
        cos: 0.0,
    }];
    let rt = r.with_joint_terms(&t).unwrap();
    let v = rt.values();
    assert!(!rt.joint_errors_active(&v, &[0, 1, 2]));
    let q = [0.3, -0.7, 1.1, 0.2];
    let cols = [0usize, 1, 2, 3];
    let plain = {
        let prog = Program::with_values(&rt, &v, Span::default(), &cols).unwrap();
        let mut j = vec![0.0; 12 * cols.len()];
        identification_jacobian_batch(&prog, &q, JacobianKind::Pose, &mut j, None).unwrap();
        j
    };
    assert_eq!(analytic(&rt, &q, None, &cols), plain);
    assert_eq!(
        analytic(&rt, &q, Some(&[1.0, -1.0, 0.0, 1.0]), &cols),
        plain
    );
    // a backlash column asked for needs the directions
    let b = rt.param_index("j1.b").unwrap();
    let prog = Program::with_values(&rt, &v, Span::default(), &[b]).unwrap();
    let mut j = vec![0.0; 12];
    let e = joint_error_jacobian_batch(
        &prog,
        &rt,
        &v,
        &[b],
        &q,
        None,
        JacobianKind::Pose,
        &mut j,
        None,
    );
    assert_eq!(field(e.unwrap_err()).0, "directions");
}

/// Bad input: harmonics on a prismatic joint, backlash without directions, a malformed direction, a duplicate or
/// out-of-range harmonic, backlash on a fixed link.
#[test]
fn bad_input_is_a_typed_error() {
    let p = two_link(JointType::Prismatic);
    let mut t = JointTermsSpec::new(2);
    t.harmonics[1] = vec![Harmonic {
        order: 1,
        sin: 0.0,
        cos: 0.0,
    }];
    let (f, why) = field(p.with_joint_terms(&t).unwrap_err());
    assert_eq!(f, "j2.harmonics");
    assert!(why.contains("joint 2 is prismatic"), "{why}");
    // prismatic backlash is fine and in metres
    let mut t = JointTermsSpec::new(2);
    t.backlash[1] = Some(1e-5);
    let pb = p.with_joint_terms(&t).unwrap();
    assert_eq!(
        pb.parameters()[pb.param_index("j2.b").unwrap()].unit,
        Unit::Metre
    );
    let q = [0.1, 0.2];
    let mut qe = [0.0; 2];
    let (f, why) = field(effective_joints(&pb, &pb.values(), &q, None, &mut qe).unwrap_err());
    assert_eq!(f, "directions");
    assert!(why.contains("j2.b"), "{why}");
    let (f, why) =
        field(effective_joints(&pb, &pb.values(), &q, Some(&[1.0, 0.5]), &mut qe).unwrap_err());
    assert_eq!(f, "directions");
    assert!(why.contains("row 1, column 2"), "{why}");
    effective_joints(&pb, &pb.values(), &q, Some(&[1.0, -1.0]), &mut qe).unwrap();
    assert_eq!(qe, [0.1, 0.2 - 1e-5]);
    let r = two_link(JointType::Revolute);
    let mut t = JointTermsSpec::new(2);
    t.harmonics[0] = vec![
        Harmonic {
            order: 2,
            sin: 0.0,
            cos: 0.0,
        },
        Harmonic {
            order: 2,
            sin: 0.0,
            cos: 0.0,
        },
    ];
    assert_eq!(field(r.with_joint_terms(&t).unwrap_err()).0, "j1.harmonics");
    t.harmonics[0] = vec![Harmonic {
        order: 0,
        sin: 0.0,
        cos: 0.0,
    }];
    assert_eq!(field(r.with_joint_terms(&t).unwrap_err()).0, "j1.harmonics");
    let f = two_link(JointType::Fixed);
    let mut t = JointTermsSpec::new(2);
    t.backlash[1] = Some(0.0);
    assert_eq!(field(f.with_joint_terms(&t).unwrap_err()).0, "j2.b");
    // explicit direction cells: only -1, 0, +1 or NaN
    let e = approach_directions(&[0.0, 1.0], 1, &[], Some(&[f64::NAN, 2.0]), &[1e-5]).unwrap_err();
    assert!(field(e).1.contains("row 2, column 1"));
}

/// Terms survive rebuilding: a new tool frame or gravity model keeps them, with their identify flags.
#[test]
fn terms_survive_frames_and_gravity() {
    let r = two_link(JointType::Revolute);
    let mut t = JointTermsSpec::new(2);
    t.backlash = vec![Some(1e-4), None];
    t.harmonics[1] = vec![Harmonic {
        order: 1,
        sin: 2e-4,
        cos: -1e-4,
    }];
    let rt = r.with_joint_terms(&t).unwrap();
    let rt = rt
        .with_identify(&rt.select(&["j*.b", "j2.h1s"]).unwrap())
        .unwrap();
    let names = |r: &Robot| {
        r.parameters()
            .iter()
            .map(|p| (p.name.clone(), p.value, p.identify))
            .collect::<Vec<_>>()
    };
    let tool = kinecal_kinematics::FramePose {
        z: 0.1,
        ..Default::default()
    };
    let rf = rt.with_frames(None, Some(tool)).unwrap();
    let tail: Vec<_> = names(&rf).into_iter().rev().take(3).collect();
    let want: Vec<_> = names(&rt).into_iter().rev().take(3).collect();
    assert_eq!(tail, want);
    let mut g = GravitySpec::new(2);
    g.payload = Some(Mass {
        mass: 1.0,
        com: [0.0; 3],
    });
    let rg = rt.with_gravity(&g).unwrap();
    assert_eq!(rg.joint_terms_spec(), rt.joint_terms_spec());
    assert!(rg.param_index("j1.c").unwrap() < rg.param_index("j1.b").unwrap());
    assert!(rg.parameters()[rg.param_index("j2.h1s").unwrap()].identify);
}

/// Robot files: `backlash`, `harmonics`, `harmonic_sin`, `harmonic_cos` are read (file units), written back and
/// refused with the file's field and line.
#[test]
fn robot_file_keys() {
    use kinecal_kinematics::robot_file::{parse, to_toml, FileUnits};
    let head = "links = 2\nconvention = \"mdh\"\n[units]\nlength = \"mm\"\nangle = \"deg\"\n";
    let j1 = "[[joints]]\na = 0\nalpha = 0\nd = 100\ntheta = 0\nbacklash = 0.01\nharmonics = [1, 2]\nharmonic_sin = [0.002, 0]\n";
    let j2 = "[[joints]]\ntype = \"prismatic\"\na = 300\nalpha = 90\nd = 0\ntheta = 0\nbacklash = 0.005\n";
    let text = format!("{head}{j1}{j2}[identify]\ninclude = [\"j1.b\", \"j1.h*\"]\n");
    let r = parse(&text, "t.toml").unwrap().robot;
    let v = |n: &str| r.parameters()[r.param_index(n).unwrap()].value;
    assert!((v("j1.b") - 0.01f64.to_radians()).abs() < 1e-18);
    assert!((v("j1.h1s") - 0.002f64.to_radians()).abs() < 1e-18);
    assert_eq!(v("j1.h2c"), 0.0);
    assert!((v("j2.b") - 5e-6).abs() < 1e-18);
    let ids: Vec<&str> = r
        .identified_indices()
        .iter()
        .map(|&i| r.parameters()[i].name.as_str())
        .collect();
    assert_eq!(ids, ["j1.b", "j1.h1s", "j1.h1c", "j1.h2s", "j1.h2c"]);
    for (mm, deg) in [(true, true), (false, false)] {
        let back = parse(&to_toml(&r, FileUnits { mm, deg }, None, None), "w.toml")
            .unwrap()
            .robot;
        assert_eq!(back.identified_indices(), r.identified_indices());
        let orders = |r: &Robot| -> Vec<Vec<u32>> {
            let t = r.joint_terms_spec().unwrap();
            t.harmonics
                .iter()
                .map(|h| h.iter().map(|x| x.order).collect())
                .collect()
        };
        assert_eq!(orders(&back), [vec![1, 2], vec![]]);
        for (a, b) in r.values().iter().zip(back.values()) {
            assert!((a - b).abs() <= 1e-15 * a.abs().max(1.0), "{a} vs {b}");
        }
    }
    let bad = format!("{head}{j1}{j2}harmonics = [1]\n[identify]\n");
    let e = parse(&bad, "p.toml").unwrap_err().to_string();
    assert!(
        e.contains("joints[2].harmonics") && e.contains("prismatic") && e.contains("p.toml:"),
        "{e}"
    );
    let bad = format!("{head}{j1}harmonic_cos = [1]\n{j2}[identify]\n");
    let e = parse(&bad, "p.toml").unwrap_err().to_string();
    assert!(
        e.contains("joints[1].harmonic_cos") && e.contains("one value per harmonic"),
        "{e}"
    );
}
