//! The exact URDF → modified DH (Hayati β) → URDF conversion: the same forward kinematics for random joint readings
//! on the four data-set URDFs, every built-in robot, random URDF chains (signed and arbitrary axes, prismatic
//! joints, fixed joints anywhere) and random DH/MDH robots (proptest); the identification Jacobians of both forms
//! span the same space (the MDH parameters are a reparametrisation of the URDF placements), with the same rank.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use kinecal_kinematics::eval::{Program, Span, Workspace};
use kinecal_kinematics::robot_file::urdf;
use kinecal_kinematics::{eval, Convention, FramePose, JacobianKind, Robot};
use nalgebra::{DMatrix, Isometry3};
use proptest::prelude::*;

fn fixture(name: &str) -> (String, String) {
    let p = format!(
        "{}/../../data/fixtures/urdf/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    (std::fs::read_to_string(&p).unwrap(), p)
}

const CHAINS: [(&str, &str, &str); 5] = [
    ("iiwa14.urdf", "base_link", "ball_link"),
    ("panda.urdf", "panda_link0", "ball_link"),
    ("panda.urdf", "panda_link0", "panda_link7"),
    ("gen3lite.urdf", "kinova_base_link", "ball_link"),
    ("ur10e.urdf", "base_link", "tool0"),
];

/// Uniform random numbers in [-1, 1) (a fixed-seed LCG: reproducible, no dependency).
fn rng(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed.wrapping_mul(6364136223846793005) ^ 0x9E37_79B9_7F4A_7C15;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Random joint readings: revolute joints in ±π, prismatic in ±0.5 m.
fn random_configs(robot: &Robot, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            robot
                .joint_types()
                .iter()
                .map(|t| match t {
                    kinecal_kinematics::JointType::Prismatic => 0.5 * r(),
                    _ => std::f64::consts::PI * r(),
                })
                .collect()
        })
        .collect()
}

fn close(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let d = a.inverse() * b;
    d.translation.vector.norm().max(d.rotation.angle())
}

/// Largest pose difference over random readings.
fn worst(a: &Robot, b: &Robot, seed: u64) -> f64 {
    random_configs(a, 50, seed)
        .iter()
        .map(|q| close(&eval::fk(a, q).unwrap(), &eval::fk(b, q).unwrap()))
        .fold(0.0, f64::max)
}

/// URDF → MDH → new URDF → URDF form: the same kinematics at every step.
fn round_trip(robot: &Robot, what: &str) -> Robot {
    let mdh = robot.to_mdh().unwrap();
    assert_eq!(mdh.convention(), Convention::Mdh);
    assert_eq!(mdh.n_joints(), robot.n_joints());
    assert_eq!(mdh.joint_types(), robot.joint_types());
    assert_eq!(mdh.joint_limits(), robot.joint_limits());
    let e = worst(robot, &mdh, 1);
    assert!(e < 1e-12, "{what}: to MDH {e}");
    let text = urdf::to_urdf(&mdh).unwrap();
    let back = urdf::parse(&text, "new.urdf", "world", "tip_link").unwrap();
    let e = worst(robot, &back, 2);
    assert!(e < 1e-12, "{what}: MDH → URDF {e}");
    // and once more: the MDH form of the URDF read back has the same parameters
    let again = back.to_mdh().unwrap();
    let e = worst(robot, &again, 3);
    assert!(e < 1e-12, "{what}: second MDH {e}");
    mdh
}

fn perturbed(robot: &Robot, seed: u64) -> Robot {
    let mut r = rng(seed);
    let v: Vec<f64> = robot
        .values()
        .iter()
        .zip(robot.parameters())
        .map(|(x, p)| {
            if p.name.ends_with(".gain") {
                *x
            } else {
                x + 2e-3 * r()
            }
        })
        .collect();
    robot.with_values(&v).unwrap()
}

#[test]
fn dataset_urdfs_round_trip_exactly() {
    for (file, base, tip) in CHAINS {
        let (text, path) = fixture(file);
        let robot = urdf::parse(&text, &path, base, tip).unwrap();
        let mdh = round_trip(&robot, file);
        // calibrated chains (every placement and offset changed, nominal parallel axes no longer parallel) too,
        // with the same link structure: the Hayati links stay Hayati links
        let cal = perturbed(&robot, 7);
        let mdh_cal = round_trip(&cal, file);
        let names = |r: &Robot| {
            r.parameters()
                .iter()
                .map(|p| p.name.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(names(&mdh), names(&mdh_cal), "{file}");
        // and their parameters are close to the nominal conversion's (continuity)
        for ((a, b), p) in mdh
            .values()
            .iter()
            .zip(mdh_cal.values())
            .zip(mdh.parameters())
        {
            let mut d = (a - b).abs();
            if p.unit == kinecal_kinematics::Unit::Radian {
                d = d.min(2.0 * std::f64::consts::PI - d);
            }
            assert!(d < 0.1, "{file}: {a} vs {b}");
        }
    }
}

#[test]
fn nominally_parallel_axes_get_a_hayati_beta() {
    let (text, path) = fixture("ur10e.urdf");
    let robot = urdf::parse(&text, &path, "base_link", "tool0").unwrap();
    let mdh = robot.to_mdh().unwrap();
    let betas: Vec<&str> = mdh
        .parameters()
        .iter()
        .filter(|p| p.name.ends_with(".beta"))
        .map(|p| p.name.as_str())
        .collect();
    // UR: joints 2, 3, 4 are parallel
    assert_eq!(betas, ["j3.beta", "j4.beta"]);
    let v = |n: &str| mdh.parameters()[mdh.param_index(n).unwrap()].value;
    // the UR10e's link lengths a2 = 0.6127, a3 = 0.57155 m come out as the Hayati links' a
    assert!((v("j3.a").abs() - 0.6127).abs() < 1e-9, "{}", v("j3.a"));
    assert!((v("j4.a").abs() - 0.57155).abs() < 1e-9, "{}", v("j4.a"));
}

#[test]
fn every_builtin_robot_round_trips() {
    let mut with_masses = 0;
    for name in kinecal_kinematics::builtin::names() {
        let robot = kinecal_kinematics::builtin::load(name).unwrap();
        let mdh = robot.to_mdh().unwrap();
        let e = worst(&robot, &mdh, 4);
        assert!(e < 1e-12, "{name}: {e}");
        if robot.gravity().is_some() {
            with_masses += 1;
            // masses moved into the MDH frames: the same holding torques, and with compliance the same kinematics
            let mut v = robot.values();
            let mut vm = mdh.values();
            for (k, p) in robot.parameters().iter().enumerate() {
                if p.name.ends_with(".c") {
                    v[k] = 1e-4 * (k as f64 % 3.0 - 1.0);
                    vm[mdh.param_index(&p.name).unwrap()] = v[k];
                }
            }
            let (robot, mdh) = (
                robot.with_values(&v).unwrap(),
                mdh.with_values(&vm).unwrap(),
            );
            for q in random_configs(&robot, 20, 8) {
                let (a, b) = (
                    eval::joint_torques(&robot, &robot.values(), &q).unwrap(),
                    eval::joint_torques(&mdh, &mdh.values(), &q).unwrap(),
                );
                for (x, y) in a.iter().zip(&b) {
                    assert!(
                        (x - y).abs() < 1e-9 * (1.0 + x.abs()),
                        "{name}: torques {a:?} vs {b:?}"
                    );
                }
            }
            let e = worst(&robot, &mdh, 9);
            assert!(e < 1e-12, "{name}: with compliance {e}");
        }
        // and without masses, through a URDF
        let robot = Robot::new(&robot.to_spec()).unwrap();
        // through a URDF: builtin → URDF → URDF form → MDH → URDF
        let text = urdf::to_urdf(&robot).unwrap();
        let base = if robot.has_base() {
            "world"
        } else {
            "base_link"
        };
        let u = urdf::parse(&text, "new.urdf", base, "tip_link").unwrap();
        round_trip(&u, name);
    }
    assert!(
        with_masses > 0,
        "no built-in robot with masses was converted"
    );
}

#[test]
fn gains_and_axes_along_minus_z_carry_over() {
    // the UR10e with a joint gain: the MDH robot keeps the gain (the sign of an axis goes into α/β, not the gain)
    let (text, path) = fixture("ur10e.urdf");
    let text = text.replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 -1\"/>", 2);
    let robot = urdf::parse(&text, &path, "base_link", "tool0").unwrap();
    let mut v = robot.values();
    v[robot.param_index("j2.gain").unwrap()] = 1.001;
    let robot = robot.with_values(&v).unwrap();
    let mdh = robot.to_mdh().unwrap();
    let g = mdh.parameters()[mdh.param_index("j2.gain").unwrap()].value;
    assert_eq!(g, 1.001);
    assert!(worst(&robot, &mdh, 5) < 1e-12);
}

/// Random URDF chains: signed and arbitrary axes, revolute/continuous/prismatic joints, fixed joints between them.
fn random_urdf(seed: u64, n: usize) -> String {
    let mut r = rng(seed);
    let axes = ["1 0 0", "-1 0 0", "0 1 0", "0 -1 0", "0 0 1", "0 0 -1"];
    let mut out =
        String::from("<?xml version=\"1.0\"?>\n<robot name=\"random\">\n  <link name=\"l0\"/>\n");
    let mut k = 0;
    let mut joint = |out: &mut String, ty: &str, axis: String, r: &mut dyn FnMut() -> f64| {
        let o = [
            0.3 * r(),
            0.3 * r(),
            0.3 * r(),
            3.0 * r(),
            1.5 * r(),
            3.0 * r(),
        ];
        // half the placements are axis-aligned (parallel and perpendicular consecutive axes, as in real robots)
        let snap = r() > 0.0;
        let a = |x: f64| {
            if snap {
                (x / std::f64::consts::FRAC_PI_2).round() * std::f64::consts::FRAC_PI_2
            } else {
                x
            }
        };
        out.push_str(&format!(
            "  <link name=\"l{}\"/>\n  <joint name=\"j{k}\" type=\"{ty}\">\n    <parent link=\"l{k}\"/>\n    <child link=\"l{}\"/>\n    <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>\n    <axis xyz=\"{axis}\"/>\n    <limit lower=\"-1\" upper=\"1\" effort=\"0\" velocity=\"0\"/>\n  </joint>\n",
            k + 1,
            k + 1,
            o[0], o[1], o[2], a(o[3]), a(o[4]), a(o[5])
        ));
        k += 1;
    };
    for i in 0..n {
        if r() > 0.3 {
            joint(&mut out, "fixed", "1 0 0".into(), &mut r);
        }
        let axis = if r() > -0.3 {
            axes[((r() + 1.0) * 3.0) as usize % 6].to_string()
        } else {
            format!("{} {} {}", r(), r(), r())
        };
        let ty = ["revolute", "continuous", "prismatic", "revolute"][i % 4];
        joint(&mut out, ty, axis, &mut r);
    }
    joint(&mut out, "fixed", "1 0 0".into(), &mut r);
    out.push_str("</robot>\n");
    out
}

#[test]
fn random_urdf_chains_round_trip() {
    for seed in 0..60u64 {
        let n = 1 + (seed as usize % 7);
        let text = random_urdf(seed, n);
        let tip = format!("l{}", text.matches("<joint").count());
        let robot = urdf::parse(&text, "random.urdf", "l0", &tip).unwrap();
        round_trip(&robot, &format!("seed {seed}\n{text}"));
        round_trip(&perturbed(&robot, seed), &format!("seed {seed} perturbed"));
    }
}

/// Stacked pose identification Jacobian (6 rows per reading) of the given parameters.
fn stacked(robot: &Robot, cols: &[usize], qs: &[Vec<f64>]) -> DMatrix<f64> {
    let prog = Program::new(robot, Span::default(), cols).unwrap();
    let mut ws = Workspace::new(&prog);
    let m = cols.len();
    let mut out = DMatrix::zeros(6 * qs.len(), m);
    let mut jac = vec![0.0; 6 * m];
    for (k, q) in qs.iter().enumerate() {
        prog.identification_jacobian(q, JacobianKind::Pose, &mut jac, &mut ws)
            .unwrap();
        for r in 0..6 {
            for c in 0..m {
                out[(6 * k + r, c)] = jac[r * m + c];
            }
        }
    }
    out
}

/// Rank at a relative tolerance, and the largest relative residual of `b`'s columns projected on `a`'s span.
fn rank_and_residual(a: &DMatrix<f64>, b: &DMatrix<f64>) -> (usize, f64) {
    let svd = a.clone().svd(true, false);
    let smax = svd.singular_values.max();
    let u = svd.u.unwrap();
    let keep: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| svd.singular_values[i] > 1e-9 * smax)
        .collect();
    let basis = DMatrix::from_fn(a.nrows(), keep.len(), |r, c| u[(r, keep[c])]);
    let mut worst: f64 = 0.0;
    for c in 0..b.ncols() {
        let col = b.column(c).into_owned();
        let n = col.norm();
        if n > 0.0 {
            let res = &col - &basis * (basis.transpose() * &col);
            worst = worst.max(res.norm() / n);
        }
    }
    (keep.len(), worst)
}

#[test]
fn identification_jacobians_span_the_same_space() {
    for (file, base, tip) in CHAINS {
        let (text, path) = fixture(file);
        let robot = urdf::parse(&text, &path, base, tip).unwrap();
        // base and tool frames identified in both forms; every geometric parameter free (gains are not geometry)
        let tool = robot.to_urdf_spec().unwrap().tool.unwrap_or_default();
        let robot = robot
            .with_frames(Some(FramePose::default()), Some(tool))
            .unwrap();
        let geometric = |r: &Robot| -> Vec<usize> {
            (0..r.parameters().len())
                .filter(|&i| !r.parameters()[i].name.ends_with(".gain"))
                .collect()
        };
        let robot = robot.with_identify(&geometric(&robot)).unwrap();
        let mdh = robot.to_mdh().unwrap();
        let qs = random_configs(&robot, 40, 9);
        let ju = stacked(&robot, &geometric(&robot), &qs);
        let jm = stacked(&mdh, &geometric(&mdh), &qs);
        let (ru, res_m) = rank_and_residual(&ju, &jm);
        let (rm, res_u) = rank_and_residual(&jm, &ju);
        assert_eq!(ru, rm, "{file}: ranks");
        assert!(res_m < 1e-8 && res_u < 1e-8, "{file}: {res_m} {res_u}");
        // a complete model: 4 per revolute joint + 6 (Everett, Driels & Mooring 1987)
        let nr = robot.n_joints();
        assert_eq!(ru, 4 * nr + 6, "{file}: rank");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Random DH and MDH robots (any twist, Hayati β, base and tool frames): the MDH conversion is exact.
    #[test]
    fn random_robots_convert_exactly((robot, q) in kinecal_kinematics::testing::robot_and_joints(1)) {
        let mdh = robot.to_mdh().unwrap();
        let e = close(&eval::fk(&robot, &q).unwrap(), &eval::fk(&mdh, &q).unwrap());
        prop_assert!(e < 1e-12, "{e}");
        prop_assert!(worst(&robot, &mdh, 11) < 1e-12);
    }
}

#[test]
fn link_form_documents_rebuild_the_robot_bit_for_bit() {
    for (file, base, tip) in CHAINS {
        let (text, path) = fixture(file);
        let robot = urdf::parse(&text, &path, base, tip).unwrap();
        let robot = perturbed(&robot, 3)
            .with_frames(
                Some(FramePose {
                    x: 0.1,
                    rz: 0.3,
                    ..FramePose::default()
                }),
                None,
            )
            .unwrap();
        let doc = urdf::to_link_form(&robot).unwrap();
        let back = urdf::parse_link_form(&doc, "model").unwrap();
        assert_eq!(back.values(), robot.values(), "{file}");
        assert_eq!(
            back.identified_indices(),
            robot.identified_indices(),
            "{file}"
        );
        let names = |r: &Robot| {
            r.parameters()
                .iter()
                .map(|p| p.name.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(names(&back), names(&robot));
        assert_eq!(back.joint_limits(), robot.joint_limits());
        for q in random_configs(&robot, 10, 6) {
            assert_eq!(
                eval::fk(&robot, &q).unwrap(),
                eval::fk(&back, &q).unwrap(),
                "{file}"
            );
        }
    }
    // a DH robot has no link form; bad documents name the field
    let dh = kinecal_kinematics::builtin::load(kinecal_kinematics::builtin::names()[0]).unwrap();
    assert!(urdf::to_link_form(&Robot::new(&dh.to_spec()).unwrap()).is_err());
    let (text, path) = fixture("ur10e.urdf");
    let doc =
        urdf::to_link_form(&urdf::parse(&text, &path, "base_link", "tool0").unwrap()).unwrap();
    for (bad, want) in [
        (doc.replacen("kinecal-urdf-link-form", "other", 1), "format"),
        (
            doc.replacen("type = \"revolute\"", "type = \"floating\"", 1),
            "type",
        ),
        (
            doc.replacen("identify = [", "identify = [\"j9.x\", ", 1),
            "j9.x",
        ),
        (doc.replacen("offset = ", "offsett = ", 1), "offsett"),
        (doc.replacen("gain = 1.0", "gain = nan", 1), "j1.gain"),
    ] {
        let e = urdf::parse_link_form(&bad, "model.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{want}: {e}");
    }
}

/// Back from a changed MDH robot into the URDF chain's own form, and into a copy of the original file.
#[test]
fn calibrated_mdh_goes_back_into_the_original_urdf() {
    for (file, base, tip) in CHAINS {
        let (text, path) = fixture(file);
        let robot = urdf::parse(&text, &path, base, tip).unwrap();
        let mdh = robot.to_mdh().unwrap();
        // unchanged: the same parameters (to rounding)
        let same = robot.with_mdh_kinematics(&mdh).unwrap();
        let names = |r: &Robot| {
            r.parameters()
                .iter()
                .map(|p| p.name.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(names(&same), names(&robot), "{file}");
        for (a, b) in same.values().iter().zip(robot.values()) {
            let d = (a - b).abs();
            assert!(
                d.min((2.0 * std::f64::consts::PI - d).abs()) < 1e-9,
                "{file}: {a} vs {b}"
            );
        }
        // calibrated in MDH form (the base frame as it was, and the tool where the chain has none): the same
        // chain, written into a copy of the file
        let mut v = perturbed(&mdh, 21).values();
        for (k, p) in mdh.parameters().iter().enumerate() {
            if p.name.starts_with("base.") || (p.name.starts_with("tool.") && !robot.has_tool()) {
                v[k] = mdh.values()[k];
            }
        }
        let cal = mdh.with_values(&v).unwrap();
        let back = robot.with_mdh_kinematics(&cal).unwrap();
        assert_eq!(names(&back), names(&robot), "{file}");
        assert!(worst(&back, &cal, 12) < 1e-12, "{file}");
        let out = urdf::write(&text, &path, base, tip, &back).unwrap();
        let reread = urdf::parse(&out, &path, base, tip).unwrap();
        let e = worst(&reread, &cal, 13);
        assert!(e < 1e-12, "{file}: written back {e}");
        // a changed base too: a base frame is added to the chain
        let back = robot.with_mdh_kinematics(&perturbed(&mdh, 22)).unwrap();
        assert!(
            back.has_base() && worst(&back, &perturbed(&mdh, 22), 14) < 1e-12,
            "{file}"
        );
    }
    // not this chain's MDH form: refused, naming the difference
    let (text, path) = fixture("ur10e.urdf");
    let robot = urdf::parse(&text, &path, "base_link", "tool0").unwrap();
    let other = kinecal_kinematics::builtin::load("kuka_kr6_r700_sixx").unwrap();
    let e = robot.with_mdh_kinematics(&other).unwrap_err().to_string();
    assert!(e.contains("parameter"), "{e}");
    assert!(other.with_mdh_kinematics(&robot.to_mdh().unwrap()).is_err());
}

#[test]
fn backlash_and_periodic_terms_carry_over() {
    use kinecal_kinematics::robot::{Harmonic, JointTermsSpec};
    for name in kinecal_kinematics::builtin::names() {
        let robot = kinecal_kinematics::builtin::load(name).unwrap();
        let mut spec = JointTermsSpec::new(robot.links().len());
        for (l, link) in robot.links().iter().enumerate() {
            if link.joint.is_some()
                && robot.joint_types()[link.joint.unwrap()]
                    == kinecal_kinematics::JointType::Revolute
            {
                spec.backlash[l] = Some(1e-4 * (l as f64 + 1.0));
                spec.harmonics[l] = vec![Harmonic {
                    order: 2,
                    sin: 3e-5,
                    cos: -2e-5,
                }];
            }
        }
        let robot = robot.with_joint_terms(&spec).unwrap();
        let mdh = robot.to_mdh().unwrap();
        for p in robot
            .parameters()
            .iter()
            .filter(|p| p.name.ends_with(".b") || p.name.contains(".h2"))
        {
            let k = mdh
                .param_index(&p.name)
                .unwrap_or_else(|e| panic!("{name}: {} lost: {e}", p.name));
            assert_eq!(mdh.parameters()[k].value, p.value, "{name}: {}", p.name);
        }
        let nj = robot.n_joints();
        for q in random_configs(&robot, 10, 5) {
            let d: Vec<f64> = (0..nj).map(|j| [-1.0, 1.0, 0.0][j % 3]).collect();
            let (mut a, mut b) = (vec![0.0; nj], vec![0.0; nj]);
            eval::effective_joints(&robot, &robot.values(), &q, Some(&d), &mut a).unwrap();
            eval::effective_joints(&mdh, &mdh.values(), &q, Some(&d), &mut b).unwrap();
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-15, "{name}: {a:?} vs {b:?}");
            }
        }
    }
}
