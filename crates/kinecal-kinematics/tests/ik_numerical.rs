//! Numerical inverse kinematics on models without a closed form: the KR6 R700 sixx with the identified values of
//! Icli 2020 (the TriCal thesis, Table 5.1), randomly perturbed KR6 models (every geometric parameter, β included), a 7-axis
//! arm, random chains with prismatic and fixed links and gains; position-only solves; unreachable targets.
#![allow(clippy::unwrap_used, clippy::panic, missing_docs)]

mod ik_common;

use ik_common::{fk, periods, program, same_up_to_turns, sigma_min, Rng, ROUND_TRIP_POSES};
use kinecal_kinematics::ik::{
    IkError, IkOptions, IkSolver, Method, Mode, Numerical, NumericalOptions, Solutions, Target,
};
use kinecal_kinematics::testing::robot_and_joints;
use kinecal_kinematics::{builtin, Robot};
use proptest::prelude::*;

/// The nominal KR6 with the identified values of Table 5.1 (same parameter layout).
fn calibrated_kr6() -> Robot {
    let nominal = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let truth = builtin::load("kuka_kr6_r700_sixx_icli2020").unwrap();
    nominal.with_values(&truth.values()).unwrap()
}

/// Every solution FK-exact (≤ 1e-9), q among them unless q is within `near` (σ_min of the joint Jacobian) of a
/// singularity, where branches merge. Returns (mean solutions, misses near singularities).
fn seeded_round_trip(robot: &Robot, n: usize, seed: u64) -> (f64, usize) {
    let solver = IkSolver::new(robot).unwrap();
    assert_eq!(solver.method(), Method::SeededNumerical, "{}", robot.name());
    let prog = program(robot);
    let per = periods(robot);
    let mut rng = Rng(seed);
    let mut ws = solver.workspace();
    let mut sols = Solutions::new(6);
    let (mut total, mut near_singular) = (0, 0);
    for _ in 0..n {
        let q = rng.joints(robot);
        let t = fk(&prog, &q);
        let k = solver
            .solve(&t, &IkOptions::default(), &mut ws, &mut sols)
            .unwrap_or_else(|e| panic!("q = {q:?}: {e}"));
        total += k;
        let mut found = false;
        for (s, info) in sols.iter() {
            let (dp, dr) = fk(&prog, s).distance_to(&t);
            assert!(
                dp <= 1e-9 && dr <= 1e-9,
                "q = {q:?} → {s:?}: {dp:e} m {dr:e} rad"
            );
            robot.check_limits(s).unwrap();
            let r = info.residual.unwrap();
            assert!(r.position <= 1e-10 && r.orientation <= 1e-10);
            assert!(info.configuration.is_some());
            found |= same_up_to_turns(s, &q, &per, 1e-6);
        }
        if !found {
            let smin = sigma_min(robot, &q);
            assert!(
                smin < 0.02,
                "q = {q:?} (σ_min {smin:.3e}) not among {:?}",
                sols.joints()
            );
            near_singular += 1;
        }
    }
    (total as f64 / n as f64, near_singular)
}

#[test]
fn calibrated_kr6_round_trips() {
    let (mean, near) = seeded_round_trip(&calibrated_kr6(), ROUND_TRIP_POSES, 21);
    eprintln!("calibrated KR6: {mean:.2} solutions per pose; {near} of {ROUND_TRIP_POSES} poses near a singularity missed q");
    assert!(mean > 4.0 && near * 200 < ROUND_TRIP_POSES);
}

#[test]
fn perturbed_kr6_round_trips() {
    // every geometric parameter (a, α, d, θ, β, base) perturbed: σ = 0.5 mm / 0.5 mrad
    let nominal = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let mut rng = Rng(77);
    let models = if cfg!(debug_assertions) { 3 } else { 10 };
    for m in 0..models {
        let mut v = nominal.values();
        for (k, p) in nominal.parameters().iter().enumerate() {
            // geometry only: the compliances `jN.c` (joint errors) are tests/ik_joint_errors.rs's
            if p.name.ends_with(".gain") || p.name.ends_with(".c") {
                continue;
            }
            // 0.5 mm for lengths, 0.5 mrad for angles
            v[k] += 5e-4 * rng.normal();
        }
        let robot = nominal.with_values(&v).unwrap();
        let (mean, _) = seeded_round_trip(&robot, ROUND_TRIP_POSES / 10, 300 + m);
        assert!(mean > 4.0);
    }
}

#[test]
fn seeds_from_a_given_nominal_model() {
    // A calibrated model stored with its identified values as nominal ones: seeded by the given nominal robot.
    let stored = calibrated_kr6().values_as_nominal();
    let solver =
        IkSolver::with_seed_model(&stored, &builtin::load("kuka_kr6_r700_sixx").unwrap()).unwrap();
    assert_eq!(solver.method(), Method::SeededNumerical);
    let prog = program(&stored);
    let t = fk(&prog, &[0.2, -1.0, 0.6, 0.4, 0.9, -0.3]);
    let mut ws = solver.workspace();
    let mut sols = Solutions::new(6);
    let mut one = Solutions::new(6);
    assert!(
        solver
            .solve(&t, &IkOptions::default(), &mut ws, &mut sols)
            .unwrap()
            >= 4
    );
    solver
        .solve_near(
            &t,
            &[0.2, -1.0, 0.6, 0.4, 0.9, -0.3],
            &IkOptions::default(),
            &mut ws,
            &mut one,
        )
        .unwrap();
    assert_eq!(one.len(), 1);
    assert!(one
        .q(0)
        .iter()
        .zip([0.2, -1.0, 0.6, 0.4, 0.9, -0.3])
        .all(|(a, b)| (a - b).abs() < 1e-9));
}

#[test]
fn seven_axis_arm_from_seeds() {
    let robot = builtin::load("kuka_iiwa14").unwrap();
    let solver = IkSolver::new(&robot).unwrap();
    assert_eq!(solver.method(), Method::Numerical);
    let prog = program(&robot);
    let mut rng = Rng(5);
    let mut ws = solver.workspace();
    let mut sols = Solutions::new(7);
    let n = ROUND_TRIP_POSES / 10;
    let mut ok = 0;
    for _ in 0..n {
        let q = rng.joints(&robot);
        let seed: Vec<f64> = q.iter().map(|v| v + 0.05 * rng.normal()).collect();
        let t = fk(&prog, &q);
        if solver
            .solve_from(&t, &seed, &IkOptions::default(), &mut ws, &mut sols)
            .is_ok()
        {
            ok += 1;
            let (dp, dr) = fk(&prog, sols.q(0)).distance_to(&t);
            assert!(dp < 1e-9 && dr < 1e-9);
            robot.check_limits(sols.q(0)).unwrap();
        }
    }
    // a few seeds fail when the solution's self-motion runs into a limit
    assert!(ok as f64 > 0.98 * n as f64, "{ok}/{n}");
}

#[test]
fn position_only() {
    let robot = calibrated_kr6();
    let num = Numerical::new(&robot).unwrap();
    let prog = program(&robot);
    let mut ws = num.workspace();
    let mut rng = Rng(8);
    let opts = NumericalOptions {
        mode: Mode::Position,
        ..Default::default()
    };
    let mut out = [0.0; 6];
    for _ in 0..200 {
        let q = rng.joints(&robot);
        let mut t = fk(&prog, &q);
        // any orientation: only the position counts
        t.rotation = nalgebra::Matrix3::identity();
        let seed: Vec<f64> = q.iter().map(|v| v + 0.1 * rng.normal()).collect();
        let (_, r) = num.solve(&t, &seed, &opts, &mut ws, &mut out).unwrap();
        assert_eq!(r.orientation, 0.0);
        assert!((fk(&prog, &out).position - t.position).norm() < 1e-10);
    }
}

#[test]
fn unreachable_target_reports_the_remaining_error() {
    let robot = calibrated_kr6();
    let solver = IkSolver::new(&robot).unwrap();
    let mut ws = solver.workspace();
    let mut sols = Solutions::new(6);
    let far = Target {
        rotation: nalgebra::Matrix3::identity(),
        position: nalgebra::Vector3::new(1.2, 0.0, 0.3),
    };
    match solver.solve(&far, &IkOptions::default(), &mut ws, &mut sols) {
        Err(IkError::NotConverged { position_error, .. }) => {
            assert!(position_error > 0.5, "{position_error}")
        }
        other => panic!("{other:?}"),
    }
    // the numerical solver alone: the same, never a best effort
    let num = Numerical::new(&robot).unwrap();
    let mut nws = num.workspace();
    let mut out = [0.0; 6];
    assert!(matches!(
        num.solve(
            &far,
            &[0.0, -1.0, 1.0, 0.0, 0.5, 0.0],
            &NumericalOptions::default(),
            &mut nws,
            &mut out
        ),
        Err(IkError::NotConverged { .. })
    ));
    // bad arguments are typed errors
    assert!(num
        .solve(
            &far,
            &[0.0; 5],
            &NumericalOptions::default(),
            &mut nws,
            &mut out
        )
        .is_err());
    assert!(num
        .solve(
            &far,
            &[f64::NAN; 6],
            &NumericalOptions::default(),
            &mut nws,
            &mut out
        )
        .is_err());
    let bad = NumericalOptions {
        position_tolerance: -1.0,
        ..Default::default()
    };
    assert!(matches!(
        num.solve(&far, &[0.0; 6], &bad, &mut nws, &mut out),
        Err(IkError::InvalidOption { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: if cfg!(debug_assertions) { 64 } else { 400 }, ..ProptestConfig::default() })]

    /// Random chains (DH, MDH, Hayati β, prismatic and fixed links, gains, frames; 1–7 links), pose and position
    /// modes: from a seed 1e-3 off, the numerical solver converges to an FK-exact solution wherever the joint
    /// Jacobian is well conditioned.
    #[test]
    fn random_chains_converge(rq in robot_and_joints(1), position in any::<bool>()) {
        let (robot, q) = rq;
        let num = Numerical::new(&robot).unwrap();
        let prog = program(&robot);
        let t = fk(&prog, &q);
        let seed: Vec<f64> = q.iter().enumerate().map(|(i, v)| v + 1e-3 * (1.0 + i as f64).sin()).collect();
        let opts = NumericalOptions {
            mode: if position { Mode::Position } else { Mode::Pose },
            ..Default::default()
        };
        let mut ws = num.workspace();
        let mut out = vec![0.0; robot.n_joints()];
        match num.solve(&t, &seed, &opts, &mut ws, &mut out) {
            Ok(_) => {
                let (dp, dr) = fk(&prog, &out).distance_to(&t);
                prop_assert!(dp <= 1e-10 && (position || dr <= 1e-10));
            }
            Err(IkError::NotConverged { .. }) => {
                // only near a singularity (or for a chain that cannot move in some direction it needs)
                prop_assert!(sigma_min(&robot, &q) < 1e-2, "σ_min {}", sigma_min(&robot, &q));
            }
            Err(e) => prop_assert!(false, "{}", e),
        }
    }
}

/// A 10-joint chain (beyond the fixed-size kernels): the general kernel, both modes.
#[test]
fn long_chain_general_kernel() {
    let mut rng = Rng(10);
    let links = (0..10)
        .map(|_| kinecal_kinematics::LinkSpec {
            gain: rng.range(0.9, 1.1),
            ..kinecal_kinematics::LinkSpec::revolute(
                rng.range(-0.2, 0.2),
                rng.range(-1.5, 1.5),
                rng.range(-0.2, 0.2),
                rng.range(-1.0, 1.0),
            )
        })
        .collect();
    let robot = Robot::new(&kinecal_kinematics::RobotSpec {
        name: "snake".into(),
        convention: kinecal_kinematics::Convention::Dh,
        links,
        base: None,
        tool: None,
    })
    .unwrap();
    let num = Numerical::new(&robot).unwrap();
    let prog = program(&robot);
    let mut ws = num.workspace();
    let mut out = vec![0.0; 10];
    for mode in [Mode::Pose, Mode::Position] {
        for _ in 0..50 {
            let q = rng.joints(&robot);
            let t = fk(&prog, &q);
            let seed: Vec<f64> = q.iter().map(|v| v + 0.05 * rng.normal()).collect();
            let opts = NumericalOptions {
                mode,
                ..Default::default()
            };
            num.solve(&t, &seed, &opts, &mut ws, &mut out).unwrap();
            let (dp, dr) = fk(&prog, &out).distance_to(&t);
            assert!(dp < 1e-10 && (mode == Mode::Position || dr < 1e-10));
        }
    }
}
