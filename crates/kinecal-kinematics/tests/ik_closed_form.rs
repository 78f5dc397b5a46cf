//! Closed-form inverse kinematics: round trips FK(IK(T)) = T over the workspace for every built-in arm it applies
//! to (and variants with random base/tool frames, joint offsets and gains, and random DH / MDH arms of both
//! structures), completeness against a brute-force numerical search, refusals, singular, unreachable and
//! out-of-limit targets, turns, flags and the batch API.
//!
//! Round trips use [`ik_common::ROUND_TRIP_POSES`] poses per model (10 000 with `--release`, 1 000 in debug).
#![allow(clippy::unwrap_used, clippy::panic, missing_docs)]

mod ik_common;

use ik_common::{fk, periods, program, same_up_to_turns, Rng, ROUND_TRIP_POSES};
use kinecal_kinematics::ik::{
    ik_batch, ClosedForm, ClosedFormOptions, Elbow, IkError, IkOptions, IkSolver, Numerical,
    NumericalOptions, PoseStatus, Shoulder, Solutions, Structure, Target, Turns, Wrist, FLAG_EMPTY,
};
use kinecal_kinematics::{builtin, Convention, FramePose, JointType, LinkSpec, Robot, RobotSpec};
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

const APPLICABLE: [(&str, Structure); 8] = [
    ("kuka_kr6_r700_sixx", Structure::SphericalWrist),
    ("abb_irb120", Structure::SphericalWrist),
    ("kuka_kr15_2", Structure::SphericalWrist),
    ("puma560", Structure::SphericalWrist),
    ("meca500", Structure::SphericalWrist),
    ("ur5", Structure::ThreeParallel),
    ("ur10", Structure::ThreeParallel),
    ("ur10e", Structure::ThreeParallel),
];

/// FK(IK(FK(q))) = FK(q) for every returned solution (≤ 1e-9 m / rad), q itself among them up to turns, and the
/// configuration flags of the solutions all different. Returns the mean number of solutions.
fn round_trip(robot: &Robot, n: usize, seed: u64, limits: bool) -> f64 {
    let ik = ClosedForm::new(robot).unwrap();
    let prog = program(robot);
    let per = periods(robot);
    let mut rng = Rng(seed);
    let mut sols = Solutions::new(6);
    let opts = ClosedFormOptions {
        limits,
        ..Default::default()
    };
    let mut total = 0;
    for _ in 0..n {
        let q = rng.joints(robot);
        let t = fk(&prog, &q);
        let k = ik
            .solve(&t, &opts, &mut sols)
            .unwrap_or_else(|e| panic!("{}: q = {q:?}: {e}", robot.name()));
        total += k;
        let mut seen = 0u8;
        let mut found = false;
        for (s, info) in sols.iter() {
            let (dp, dr) = fk(&prog, s).distance_to(&t);
            assert!(
                dp <= 1e-9 && dr <= 1e-9,
                "{}: q = {q:?} → {s:?}: {dp:e} m, {dr:e} rad",
                robot.name()
            );
            if limits {
                robot.check_limits(s).unwrap();
            }
            let bit = 1u8 << info.configuration.unwrap().index();
            assert_eq!(
                seen & bit,
                0,
                "{}: two solutions with the same flags",
                robot.name()
            );
            seen |= bit;
            found |= same_up_to_turns(s, &q, &per, 1e-7);
        }
        assert!(
            found,
            "{}: q = {q:?} not among {:?}",
            robot.name(),
            sols.joints()
        );
    }
    total as f64 / n as f64
}

#[test]
fn round_trips_builtin_robots() {
    for (k, (name, structure)) in APPLICABLE.iter().enumerate() {
        let robot = builtin::load(name).unwrap();
        assert_eq!(
            ClosedForm::new(&robot).unwrap().structure(),
            *structure,
            "{name}"
        );
        let mean = round_trip(&robot, ROUND_TRIP_POSES, 100 + k as u64, true);
        eprintln!("{name}: {mean:.2} solutions per pose within limits");
        assert!(mean > 2.0, "{name}: {mean}");
    }
}

/// A variant of a robot: random base and tool frames, joint offsets, gains (some negative).
fn variant(robot: &Robot, rng: &mut Rng) -> Robot {
    let mut spec = robot.to_spec();
    let frame = |rng: &mut Rng, s: f64| FramePose {
        x: rng.range(-s, s),
        y: rng.range(-s, s),
        z: rng.range(-s, s),
        rz: rng.range(-PI, PI),
        ry: rng.range(-1.4, 1.4),
        rx: rng.range(-PI, PI),
    };
    spec.base = Some(frame(rng, 1.0));
    spec.tool = Some(frame(rng, 0.2));
    for l in spec.links.iter_mut() {
        l.theta += rng.range(-0.5, 0.5);
        l.gain = rng.range(0.8, 1.25) * if rng.uniform() < 0.3 { -1.0 } else { 1.0 };
        // limits are of the reading q; keep them as ranges of the same width around the new zero
        l.limits = l.limits.map(|(lo, hi)| {
            let w = (hi - lo) / l.gain.abs();
            (-0.5 * w, 0.5 * w)
        });
    }
    Robot::new(&spec).unwrap()
}

#[test]
fn round_trips_with_frames_offsets_and_gains() {
    let mut rng = Rng(7);
    for (name, _) in APPLICABLE {
        let robot = variant(&builtin::load(name).unwrap(), &mut rng);
        round_trip(&robot, ROUND_TRIP_POSES / 4, 11, true);
        round_trip(&robot, ROUND_TRIP_POSES / 4, 12, false);
    }
}

/// A random arm of the spherical-wrist (`ur = false`) or three-parallel structure, in DH or MDH, with random
/// offsets (shoulder, elbow, wrist, lateral), twist signs, anti-parallel axes, joint offsets, gains and frames.
fn structured(conv: Convention, ur: bool, v: &[f64]) -> Robot {
    let sign = |x: f64| if x < 0.5 { -1.0 } else { 1.0 };
    let len = |x: f64, lo: f64| (lo + 0.5 * x) * sign((x * 7.0).fract());
    let half = FRAC_PI_2;
    // twists: α between consecutive axes (±90° or 0/180° for parallel pairs)
    let tw = [
        half * sign(v[0]),
        if v[1] < 0.5 { 0.0 } else { PI },
        if ur {
            if v[2] < 0.5 {
                0.0
            } else {
                PI
            }
        } else {
            half * sign(v[2])
        },
        half * sign(v[3]),
        half * sign(v[4]),
    ];
    // (a, d) per link, by structure; in DH link i carries the offset to axis i+1, in MDH row i+1 does.
    let a1 = len(v[5], 0.0);
    let a2 = len(v[6], 0.2);
    let a3 = len(v[7], if ur { 0.2 } else { 0.0 });
    let d_lat = len(v[8], 0.0);
    let d4 = len(v[9], if ur { 0.0 } else { 0.2 });
    let d5 = if ur { len(v[10], 0.05) } else { 0.0 };
    let a4 = if ur { len(v[11], 0.0) * 0.2 } else { 0.0 };
    let d6 = len(v[12], 0.0);
    let gains: Vec<f64> = (0..6)
        .map(|k| (0.8 + 0.4 * v[13 + k]) * sign(v[19 + k]))
        .collect();
    let thetas: Vec<f64> = (0..6).map(|k| PI * (2.0 * v[25 + k] - 1.0)).collect();
    let link = |k: usize, a: f64, alpha: f64, d: f64| LinkSpec {
        joint_type: JointType::Revolute,
        a,
        alpha,
        d,
        theta: thetas[k],
        beta: None,
        gain: gains[k],
        limits: None,
    };
    let links = match conv {
        Convention::Dh => vec![
            link(0, a1, tw[0], len(v[31], 0.1)),
            link(1, a2, tw[1], d_lat),
            link(2, a3, tw[2], len(v[32], 0.0) * 0.3),
            link(3, a4, tw[3], d4),
            link(4, 0.0, tw[4], d5),
            link(5, len(v[33], 0.0) * 0.2, PI * v[34], d6),
        ],
        Convention::Mdh => vec![
            link(0, 0.0, PI * v[34], len(v[31], 0.1)),
            link(1, a1, tw[0], d_lat),
            link(2, a2, tw[1], len(v[32], 0.0) * 0.3),
            link(3, a3, tw[2], d4),
            link(4, a4, tw[3], d5),
            link(5, 0.0, tw[4], d6),
        ],
        Convention::Urdf => unreachable!("the closed forms are checked on DH and MDH arms"),
    };
    let frame = |o: usize, s: f64| FramePose {
        x: s * (v[o] - 0.5),
        y: s * (v[o + 1] - 0.5),
        z: s * (v[o + 2] - 0.5),
        rz: PI * (2.0 * v[o + 3] - 1.0),
        ry: 1.4 * (2.0 * v[o + 4] - 1.0),
        rx: PI * (2.0 * v[o + 5] - 1.0),
    };
    Robot::new(&RobotSpec {
        name: "random".into(),
        convention: conv,
        links,
        base: Some(frame(35, 2.0)),
        tool: Some(frame(41, 0.4)),
    })
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: if cfg!(debug_assertions) { 24 } else { 200 }, ..ProptestConfig::default() })]

    /// Random arms of both structures in both conventions: detected, and exact round trips.
    #[test]
    fn random_structured_arms(
        v in prop::collection::vec(0.0..1.0f64, 47),
        mdh in any::<bool>(),
        ur in any::<bool>(),
    ) {
        let conv = if mdh { Convention::Mdh } else { Convention::Dh };
        let robot = structured(conv, ur, &v);
        let ik = ClosedForm::new(&robot).unwrap();
        prop_assert_eq!(ik.structure(), if ur { Structure::ThreeParallel } else { Structure::SphericalWrist });
        round_trip(&robot, 50, (v[0] * 1e9) as u64, false);
    }
}

/// Every solution a numerical search finds from a dense set of seeds is one the closed form returns, and for
/// generic poses the search finds all of the closed form's (no limits, so all branches count).
#[test]
fn complete_against_brute_force() {
    let (poses, seeds) = if cfg!(debug_assertions) {
        (2, 200)
    } else {
        (12, 1500)
    };
    let opts = NumericalOptions {
        limits: false,
        damping: 1e-3,
        max_iterations: 300,
        ..Default::default()
    };
    for (k, (name, _)) in APPLICABLE.iter().enumerate() {
        let robot = builtin::load(name).unwrap();
        let ik = ClosedForm::new(&robot).unwrap();
        let num = Numerical::new(&robot).unwrap();
        let prog = program(&robot);
        let per = periods(&robot);
        let mut rng = Rng(500 + k as u64);
        let mut ws = num.workspace();
        let mut sols = Solutions::new(6);
        let (mut reached, mut total) = (0, 0);
        for _ in 0..poses {
            let q = rng.joints(&robot);
            let t = fk(&prog, &q);
            let n = ik
                .solve(
                    &t,
                    &ClosedFormOptions {
                        limits: false,
                        ..Default::default()
                    },
                    &mut sols,
                )
                .unwrap();
            let mut hit = vec![false; n];
            let mut out = [0.0; 6];
            for _ in 0..seeds {
                let s: Vec<f64> = (0..6).map(|_| rng.range(-PI, PI)).collect();
                if num.solve(&t, &s, &opts, &mut ws, &mut out).is_err() {
                    continue;
                }
                // Distinct branches differ by ≫ 1e-4 rad; near a double root (shoulder, elbow or wrist
                // singularity) the joint values of one branch are ill-conditioned to ~1e-5 rad.
                let i = (0..n).find(|&i| same_up_to_turns(sols.q(i), &out, &per, 1e-4));
                match i {
                    Some(i) => hit[i] = true,
                    None => panic!(
                        "{name}: the search found {out:?}, not among the closed form's {:?}",
                        sols.joints()
                    ),
                }
            }
            reached += hit.iter().filter(|h| **h).count();
            total += n;
        }
        eprintln!("{name}: brute force reached {reached} of {total} closed-form solutions");
        let need = if cfg!(debug_assertions) { 0.5 } else { 0.9 };
        assert!(
            reached as f64 >= need * total as f64,
            "{name}: {reached}/{total}"
        );
    }
}

#[test]
fn refusals_name_the_failing_condition() {
    let why = |r: &Robot| match ClosedForm::new(r) {
        Err(IkError::NotApplicable { reason }) => reason,
        other => panic!("{}: expected NotApplicable, got {other:?}", r.name()),
    };
    assert!(why(&builtin::load("kuka_iiwa14").unwrap()).contains("7 moving joints"));
    assert!(why(&builtin::load("springerplus2016_3dof").unwrap()).contains("3 moving joints"));
    assert!(why(&builtin::load("kuka_kr6_r700_sixx_icli2020").unwrap())
        .contains("axes 2 and 3 are not parallel"));
    // the KR6 with a wrist offset of 0.1 mm (j6.a): the wrist no longer meets in a point
    let kr6 = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let mut v = kr6.values();
    v[kr6.param_index("j6.a").unwrap()] = 1e-4;
    let r = why(&kr6.with_values(&v).unwrap());
    assert!(
        r.contains("axes 4, 5, 6 do not meet") && r.contains("numerical"),
        "{r}"
    );
    // a UR5 with j5.a ≠ 0: axis 4 ∦ ... still three parallel? no: axes 5 and 6 no longer meet
    let ur = builtin::load("ur5").unwrap();
    let mut v = ur.values();
    v[ur.param_index("j5.a").unwrap()] = 0.01;
    assert!(why(&ur.with_values(&v).unwrap()).contains("axes 5 and 6 do not meet"));
    let mut spec = kr6.to_spec();
    spec.links[2].joint_type = JointType::Prismatic;
    assert!(why(&Robot::new(&spec).unwrap()).contains("prismatic"));
    // a robot whose nominal has no closed form is solved numerically
    let s = IkSolver::new(&builtin::load("kuka_iiwa14").unwrap()).unwrap();
    assert_eq!(s.method(), kinecal_kinematics::ik::Method::Numerical);
}

#[test]
fn unreachable_and_outside_limits() {
    let robot = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let ik = ClosedForm::new(&robot).unwrap();
    let mut sols = Solutions::new(6);
    let far = Target {
        rotation: nalgebra::Matrix3::identity(),
        position: nalgebra::Vector3::new(1.5, 0.0, 0.5),
    };
    match ik.solve(&far, &ClosedFormOptions::default(), &mut sols) {
        Err(IkError::Unreachable { distance, reason }) => {
            assert!(distance > 0.5 && distance < 2.0, "{distance}: {reason}")
        }
        other => panic!("{other:?}"),
    }
    // joint 1 limited to ±10°: a pose at q1 = 90° has both shoulder branches (90°, −90°) outside
    let mut spec = robot.to_spec();
    spec.links[0].limits = Some((-0.1745, 0.1745));
    let narrow = Robot::new(&spec).unwrap();
    let t = fk(&program(&narrow), &[FRAC_PI_2, -1.2, 1.0, 0.3, 0.6, 0.2]);
    match ClosedForm::new(&narrow)
        .unwrap()
        .solve(&t, &ClosedFormOptions::default(), &mut sols)
    {
        Err(IkError::OutsideLimits {
            joint: 1,
            solutions,
            ..
        }) => assert!(solutions >= 4),
        other => panic!("{other:?}"),
    }
    // without limits it is solved
    let o = ClosedFormOptions {
        limits: false,
        ..Default::default()
    };
    assert!(
        ClosedForm::new(&narrow)
            .unwrap()
            .solve(&t, &o, &mut sols)
            .unwrap()
            >= 4
    );
}

/// Poses at a range of distances from the wrist singularity (q5 = 0 on the ABB IRB 120, axes 4 and 6 aligned),
/// on both sides of the angle where the solver switches from solving joints 4 and 6 independently to solving one
/// from the other (≈ 1.8°): every solution exact, the pose's own joints among them (from 1e-3 rad on), flagged
/// singular when the sine is below the tolerance asked and, close to the singularity, not when it is above. (Closer than ~1e-5 rad, joint 5 itself, a near-double root of its
/// equation, carries ~1e-16 / sin θ₅ of rounding: exactly at the singularity see `singular_targets`.)
#[test]
fn round_trips_near_the_wrist_singularity() {
    let robot = builtin::load("abb_irb120").unwrap();
    let ik = ClosedForm::new(&robot).unwrap();
    let prog = program(&robot);
    let per = periods(&robot);
    let mut rng = Rng(7);
    let mut sols = Solutions::new(6);
    for d in [
        1e-5, 1e-4, 1e-3, 0.02, 0.03, 0.0316, 0.0317, 0.033, 0.05, 0.2,
    ] {
        for sign in [1.0, -1.0] {
            for _ in 0..50 {
                let mut q = rng.joints(&robot);
                q[4] = sign * d;
                let t = fk(&prog, &q);
                for (tol, flagged) in [(0.5 * d, false), (2.0 * d, true)] {
                    let o = ClosedFormOptions {
                        singular_tolerance: tol,
                        ..Default::default()
                    };
                    ik.solve(&t, &o, &mut sols).unwrap();
                    let mut found = false;
                    for (s, info) in sols.iter() {
                        let (dp, dr) = fk(&prog, s).distance_to(&t);
                        assert!(
                            dp <= 1e-9 && dr <= 1e-9,
                            "d = {d}: {q:?} → {s:?}: {dp:e} m, {dr:e} rad"
                        );
                        if same_up_to_turns(s, &q, &per, 1e-6) {
                            found = true;
                            if flagged {
                                assert!(
                                    info.singular,
                                    "d = {d}, tolerance {tol}: {q:?} not flagged"
                                );
                            } else if d <= 1e-3 {
                                // (Shoulder and elbow are not within 5e-4 of singular on these poses.)
                                assert!(!info.singular, "d = {d}, tolerance {tol}: {q:?} flagged");
                            }
                        }
                    }
                    // Closer to the singularity θ₄ and θ₆ are ill-conditioned on their own (their sum is not).
                    if d >= 1e-3 {
                        assert!(found, "d = {d}: {q:?} not among {:?}", sols.joints());
                    }
                }
            }
        }
    }
}

#[test]
fn singular_targets() {
    // Wrist singularity (q5 = 0 on the ABB IRB 120): flagged, exact, joint 4 kept at the reference.
    let robot = builtin::load("abb_irb120").unwrap();
    let ik = ClosedForm::new(&robot).unwrap();
    let prog = program(&robot);
    let q = [0.3, 0.2, -0.1, 0.4, 0.0, 0.2];
    let t = fk(&prog, &q);
    let mut sols = Solutions::new(6);
    ik.solve(&t, &ClosedFormOptions::default(), &mut sols)
        .unwrap();
    let sing: Vec<_> = sols.iter().filter(|(_, i)| i.singular).collect();
    assert!(!sing.is_empty());
    for (s, _) in &sing {
        let (dp, dr) = fk(&prog, s).distance_to(&t);
        assert!(dp < 1e-9 && dr < 1e-9);
    }
    let reference = [0.3, 0.2, -0.1, 0.7, 0.0, 0.0];
    let o = ClosedFormOptions {
        reference: Some(reference),
        ..Default::default()
    };
    ik.solve(&t, &o, &mut sols).unwrap();
    let (s, _) = sols
        .iter()
        .find(|(s, i)| i.singular && (s[0] - 0.3).abs() < 1e-9)
        .unwrap();
    assert!(
        (s[3] - 0.7).abs() < 1e-9 && (s[3] + s[5] - 0.6).abs() < 1e-9,
        "{s:?}"
    );
    // Shoulder singularity (KR6 wrist centre on axis 1): every branch singular; rejected on request.
    let kr6 = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let ik = ClosedForm::new(&kr6).unwrap();
    let prog = program(&kr6);
    // q2 = -90°, q3 = 90° - atan(35/365) would put the forearm exactly vertical above the offset shoulder; find
    // the pose numerically: the wrist centre over the base origin.
    let base = nalgebra::Vector3::new(-0.536320, -0.021901, -0.058349);
    let rot = nalgebra::Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
    // the wrist centre lies 80 mm behind the flange along the flange z axis (MDH frame 6 z points into the wrist)
    let w = base + nalgebra::Vector3::new(0.0, 0.0, 0.4 + 0.6);
    let tz = rot.column(2).into_owned();
    let t = Target {
        rotation: rot,
        position: w - tz * 0.08,
    };
    let o = ClosedFormOptions {
        limits: false,
        ..Default::default()
    };
    let n = ik.solve(&t, &o, &mut sols).unwrap();
    assert!(n >= 2);
    for (s, info) in sols.iter() {
        assert!(info.singular);
        assert_eq!(s[0], 0.0, "joint 1 takes the reference");
        let (dp, dr) = fk(&prog, s).distance_to(&t);
        assert!(dp < 1e-9 && dr < 1e-9, "{dp} {dr}");
    }
    let o = ClosedFormOptions {
        limits: false,
        reject_singular: true,
        ..Default::default()
    };
    assert!(matches!(
        ik.solve(&t, &o, &mut sols),
        Err(IkError::Singular { .. })
    ));
}

#[test]
fn all_turns() {
    let robot = builtin::load("ur5").unwrap();
    let ik = ClosedForm::new(&robot).unwrap();
    let prog = program(&robot);
    let t = fk(&prog, &[0.3, -1.0, 1.2, 0.2, 0.8, -0.4]);
    let mut sols = Solutions::new(6);
    let n1 = ik
        .solve(&t, &ClosedFormOptions::default(), &mut sols)
        .unwrap();
    let o = ClosedFormOptions {
        turns: Turns::All,
        ..Default::default()
    };
    let n = ik.solve(&t, &o, &mut sols).unwrap();
    assert_eq!(n, 64 * n1, "±360° limits: two turns of every joint");
    for (s, _) in sols.iter() {
        robot.check_limits(s).unwrap();
        let (dp, dr) = fk(&prog, s).distance_to(&t);
        assert!(dp < 1e-9 && dr < 1e-9);
    }
}

#[test]
fn configuration_flags_mean_what_they_say() {
    // Home poses of the ABB IRB 120 and Meca500 (q5 = 30°): shoulder front, elbow up, wrist not flipped.
    for name in ["abb_irb120", "meca500"] {
        let robot = builtin::load(name).unwrap();
        let q = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
        let t = fk(&program(&robot), &q);
        let mut sols = Solutions::new(6);
        ClosedForm::new(&robot)
            .unwrap()
            .solve(&t, &ClosedFormOptions::default(), &mut sols)
            .unwrap();
        let (_, info) = sols
            .iter()
            .find(|(s, _)| s.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9))
            .unwrap();
        let c = info.configuration.unwrap();
        assert_eq!(
            (c.shoulder, c.elbow, c.wrist),
            (Shoulder::Front, Elbow::Up, Wrist::NoFlip),
            "{name}"
        );
    }
    // On every built-in arm, NoFlip is the solution with q5 > 0.
    for (k, (name, _)) in APPLICABLE.iter().enumerate() {
        let robot = builtin::load(name).unwrap();
        let ik = ClosedForm::new(&robot).unwrap();
        let prog = program(&robot);
        let mut rng = Rng(900 + k as u64);
        let mut sols = Solutions::new(6);
        for _ in 0..200 {
            let t = fk(&prog, &rng.joints(&robot));
            ik.solve(&t, &ClosedFormOptions::default(), &mut sols)
                .unwrap();
            for (s, info) in sols.iter() {
                let flip = info.configuration.unwrap().wrist == Wrist::Flip;
                assert_eq!(flip, s[4].sin() < 0.0, "{name}: {s:?}");
            }
        }
    }
}

#[test]
fn batch_reports_every_pose() {
    let robot = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let solver = IkSolver::new(&robot).unwrap();
    let prog = program(&robot);
    let mut rng = Rng(3);
    let mut poses = Vec::new();
    for k in 0..5 {
        let t = if k == 2 {
            Target {
                rotation: nalgebra::Matrix3::identity(),
                position: nalgebra::Vector3::new(3.0, 0.0, 0.0),
            }
        } else {
            fk(&prog, &rng.joints(&robot))
        };
        poses.extend_from_slice(&t.to_row_major());
    }
    let out = ik_batch(&solver, &poses, &IkOptions::default(), 8).unwrap();
    assert_eq!(out.counts.len(), 5);
    assert!(matches!(
        out.status[2],
        PoseStatus::Failed(IkError::Unreachable { .. })
    ));
    assert_eq!(out.counts[2], 0);
    for i in [0, 1, 3, 4] {
        assert_eq!(out.status[i], PoseStatus::Solved);
        let t = Target::from_row_major(&poses[16 * i..16 * i + 16], "poses", i + 1).unwrap();
        for k in 0..8 {
            let q = &out.q[(i * 8 + k) * 6..(i * 8 + k + 1) * 6];
            if k < out.counts[i] {
                assert!(out.flags[i * 8 + k] < 8);
                let (dp, _) = fk(&prog, q).distance_to(&t);
                assert!(dp < 1e-9);
            } else {
                assert_eq!(out.flags[i * 8 + k], FLAG_EMPTY);
                assert!(q.iter().all(|v| v.is_nan()));
            }
        }
    }
    // a truncated pose keeps the first solutions and says how many exist
    let out = ik_batch(&solver, &poses[..16], &IkOptions::default(), 1).unwrap();
    assert!(matches!(out.status[0], PoseStatus::Truncated { found } if found > 1));
    // a bad row is refused before any work, naming the row
    let mut bad = poses.clone();
    bad[16 + 5] = 3.0;
    assert!(matches!(
        ik_batch(&solver, &bad, &IkOptions::default(), 8),
        Err(IkError::InvalidTarget { index: 2, .. })
    ));
    assert!(ik_batch(&solver, &poses[..15], &IkOptions::default(), 8).is_err());
}
