//! Inverse kinematics and compensation through the joint-error layer (joint compliance under gravity, with a
//! payload): the full forward kinematics (deflections included) of every returned solution reaches the target;
//! the inversion of the layer is checked by round trips; limits apply to the readings; compensation is checked by
//! round trip and against a brute-force dense Newton solve on the full forward kinematics with finite differences.
//!
//! The KUKA KR6 R700 sixx carries the masses and 6 kg payload of Icli 2020 (Table 3.3); the compliances are the
//! identified c2…c6 of Icli 2020, Table 5.1 (10⁻³ °/(N·m)), which deflect the joints by up to a few millirad.
#![allow(clippy::unwrap_used, clippy::panic, missing_docs)]

mod ik_common;

use ik_common::{fk, periods, program, same_up_to_turns, Rng};
use kinecal_kinematics::eval::effective_joints;
use kinecal_kinematics::ik::{
    compensate, ik_batch, invert_joint_errors, CompensationOptions, IkError, IkOptions, IkSolver,
    Inversion, Method, Selection, Solutions, Target, FLAG_JOINT_ERRORS, MAX_INVERSION_ITERATIONS,
};
use kinecal_kinematics::{builtin, Robot};
use nalgebra::{Matrix6, Vector6};
use std::f64::consts::PI;

/// Icli 2020, Table 5.1: identified compliances, 10⁻³ °/(N·m).
const COMPLIANCE: [(&str, f64); 5] = kinecal_kinematics::testing::ICLI2020_COMPLIANCE;

const POSES: usize = if cfg!(debug_assertions) { 200 } else { 2000 };

fn param(robot: &Robot, name: &str) -> usize {
    robot
        .parameters()
        .iter()
        .position(|p| p.name == name)
        .unwrap()
}

/// `robot` with the compliances of Icli 2020 times `scale` (rad/(N·m)).
fn compliant(robot: &Robot, scale: f64) -> Robot {
    let mut v = robot.values();
    for (name, c) in COMPLIANCE {
        v[param(robot, name)] = scale * c * 1e-3 * PI / 180.0;
    }
    robot.with_values(&v).unwrap()
}

fn nominal() -> Robot {
    builtin::load("kuka_kr6_r700_sixx").unwrap()
}

/// Nominal parameters with Icli's identified geometric values (its axes no longer meet: no closed form).
fn calibrated_geometry() -> Robot {
    let n = nominal();
    let t = builtin::load("kuka_kr6_r700_sixx_icli2020").unwrap();
    n.with_values(&t.values()).unwrap()
}

fn effective(robot: &Robot, q: &[f64]) -> Vec<f64> {
    let mut e = vec![0.0; q.len()];
    effective_joints(robot, &robot.values(), q, None, &mut e).unwrap();
    e
}

/// Forward kinematics of the exact model: the geometry at the effective joint values.
fn full_fk(robot: &Robot, q: &[f64]) -> Target {
    fk(&program(robot), &effective(robot, q))
}

fn assert_reaches(robot: &Robot, q: &[f64], t: &Target, what: &str) {
    let (dp, dr) = full_fk(robot, q).distance_to(t);
    assert!(
        dp <= 1e-9 && dr <= 1e-9,
        "{what}: full FK of the solution misses the target by {dp:.3e} m / {dr:.3e} rad"
    );
}

/// The largest joint deflection (rad) over the configurations, to show the layer matters.
fn max_deflection(robot: &Robot, q: &[f64]) -> f64 {
    effective(robot, q)
        .iter()
        .zip(q)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn closed_form_of_a_compliant_robot_reaches_the_target() {
    let robot = compliant(&nominal(), 1.0);
    let solver = IkSolver::new(&robot).unwrap();
    assert_eq!(solver.method(), Method::ClosedForm);
    assert!(solver.joint_errors());
    let per = periods(&robot);
    let mut rng = Rng(7);
    let mut ws = solver.workspace();
    let mut sols = Solutions::new(6);
    let (mut found, mut deflection, mut geometric_miss) = (0, 0.0f64, 0.0f64);
    let geometry = program(&robot);
    for i in 0..POSES {
        let q = rng.joints(&robot);
        deflection = deflection.max(max_deflection(&robot, &q));
        let t = full_fk(&robot, &q);
        // what ignoring the layer would give: the geometry's FK at the readings
        geometric_miss = geometric_miss.max(fk(&geometry, &q).distance_to(&t).0);
        let n = solver
            .solve(&t, &IkOptions::default(), &mut ws, &mut sols)
            .unwrap_or_else(|e| panic!("pose {i}: {e}"));
        assert!(n >= 1);
        for (s, info) in sols.iter() {
            assert_reaches(&robot, s, &t, &format!("pose {i}"));
            let inv = info.joint_errors.unwrap();
            assert!(inv.converged && inv.iterations <= 8, "{inv:?}");
            robot.check_limits(s).unwrap();
        }
        if sols
            .iter()
            .any(|(s, _)| same_up_to_turns(s, &q, &per, 1e-9))
        {
            found += 1;
        }
    }
    assert_eq!(
        found, POSES,
        "the configuration itself is among the solutions"
    );
    assert!(
        deflection > 1e-3 && geometric_miss > 1e-3,
        "the test needs deflections that matter: {deflection:e} rad, {geometric_miss:e} m"
    );
    // nearest: the configuration itself
    let q = rng.joints(&robot);
    let t = full_fk(&robot, &q);
    solver
        .solve_near(&t, &q, &IkOptions::default(), &mut ws, &mut sols)
        .unwrap();
    assert!(same_up_to_turns(sols.q(0), &q, &per, 1e-9));
}

/// With limits, the closed form through the layer inverts only the branches whose effective values are within the
/// limits widened by the largest deflection assumed: the solutions are exactly those of the solve without limits
/// whose readings are inside them (compliances 1× and 20× Icli's, deflections up to ~0.05 rad).
#[test]
fn closed_form_through_the_layer_with_limits_loses_no_solution() {
    for scale in [1.0, 20.0] {
        let robot = compliant(&nominal(), scale);
        let solver = IkSolver::new(&robot).unwrap();
        let per = periods(&robot);
        let mut rng = Rng(11);
        let mut ws = solver.workspace();
        let (mut with, mut without) = (Solutions::new(6), Solutions::new(6));
        let free = IkOptions {
            closed_form: kinecal_kinematics::ik::ClosedFormOptions {
                limits: false,
                ..Default::default()
            },
            ..Default::default()
        };
        let (mut total, mut deflection) = (0, 0.0f64);
        for i in 0..POSES / 4 {
            let q = rng.joints(&robot);
            deflection = deflection.max(max_deflection(&robot, &q));
            let t = full_fk(&robot, &q);
            let n = solver
                .solve(&t, &IkOptions::default(), &mut ws, &mut with)
                .unwrap_or_else(|e| panic!("pose {i}: {e}"));
            solver.solve(&t, &free, &mut ws, &mut without).unwrap();
            // Some turn of every joint inside its limits.
            let inside: Vec<&[f64]> = without
                .iter()
                .map(|(s, _)| s)
                .filter(|s| {
                    s.iter()
                        .zip(robot.joint_limits())
                        .zip(&per)
                        .all(|((&v, l), p)| {
                            l.is_none_or(|(lo, hi)| {
                                let k = ((lo - 1e-10 - v) / p).ceil();
                                v + k * p <= hi + 1e-10
                            })
                        })
                })
                .collect();
            assert_eq!(
                n,
                inside.len(),
                "scale {scale}, pose {i}: {:?}",
                with.joints()
            );
            for s in inside {
                assert!(
                    with.iter()
                        .any(|(w, _)| same_up_to_turns(w, s, &per, 1e-12)),
                    "scale {scale}, pose {i}: {s:?} missing from {:?}",
                    with.joints()
                );
            }
            total += n;
        }
        assert!(total > POSES / 4, "scale {scale}: {total} solutions");
        assert!(
            deflection > 1e-3 * scale,
            "scale {scale}: {deflection:e} rad"
        );
    }
}

#[test]
fn calibrated_compliant_robot_numerical_solutions_reach_the_target() {
    let robot = compliant(&calibrated_geometry(), 1.0);
    let solver = IkSolver::new(&robot).unwrap();
    assert_eq!(solver.method(), Method::SeededNumerical);
    let per = periods(&robot);
    let mut rng = Rng(11);
    let mut ws = solver.workspace();
    let mut sols = Solutions::new(6);
    let n = POSES / 4;
    let mut compared = 0;
    for i in 0..n {
        let q = rng.joints(&robot);
        let t = full_fk(&robot, &q);
        // near a singularity another solution lies close by: compare joints only away from one
        let regular = ik_common::sigma_min(&robot, &q) > 1e-2;
        compared += regular as usize;
        solver
            .solve_near(&t, &q, &IkOptions::default(), &mut ws, &mut sols)
            .unwrap_or_else(|e| panic!("pose {i}: {e}"));
        assert_reaches(&robot, sols.q(0), &t, &format!("near, pose {i}"));
        // the joints agree as well as the pose tolerance (1e-10) allows near a wrist singularity
        assert!(
            !regular || same_up_to_turns(sols.q(0), &q, &per, 1e-6),
            "pose {i}: {:?} vs {q:?}",
            sols.q(0)
        );
        assert!(sols.info(0).joint_errors.unwrap().converged);
        let seed: Vec<f64> = q.iter().map(|v| v + 0.01).collect();
        solver
            .solve_from(&t, &seed, &IkOptions::default(), &mut ws, &mut sols)
            .unwrap();
        assert_reaches(&robot, sols.q(0), &t, &format!("from a seed, pose {i}"));
        assert!(
            !regular || same_up_to_turns(sols.q(0), &q, &per, 1e-6),
            "pose {i} from a seed: {:?} vs {q:?}, {:?}, sigma {}",
            sols.q(0),
            sols.info(0),
            ik_common::sigma_min(&robot, &q)
        );
        if i % 10 == 0 {
            solver
                .solve(&t, &IkOptions::default(), &mut ws, &mut sols)
                .unwrap();
            for (s, _) in sols.iter() {
                assert_reaches(&robot, s, &t, &format!("all, pose {i}"));
                robot.check_limits(s).unwrap();
            }
            assert!(
                !regular
                    || sols
                        .iter()
                        .any(|(s, _)| same_up_to_turns(s, &q, &per, 1e-6))
            );
        }
    }
    assert!(compared >= n * 3 / 4, "{compared} of {n} regular");
}

#[test]
fn inversion_round_trips_and_reports_failure() {
    let robot = compliant(&calibrated_geometry(), 1.0);
    let values = robot.values();
    let mut rng = Rng(3);
    let n = 500;
    let q: Vec<f64> = (0..n).flat_map(|_| rng.joints(&robot)).collect();
    let e = effective(&robot, &q);
    let mut back = vec![0.0; q.len()];
    let mut rep = vec![
        Inversion {
            iterations: 0,
            residual: 0.0,
            joint: 0,
            converged: false
        };
        n
    ];
    invert_joint_errors(&robot, &values, &e, None, &mut back, &mut rep).unwrap();
    let worst = q
        .iter()
        .zip(&back)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "invert(effective(q)) − q = {worst:e}");
    assert!(rep.iter().all(|r| r.converged && r.residual <= 1e-13));
    let most = rep.iter().map(|r| r.iterations).max().unwrap();
    assert!(most <= 6, "{most} evaluations");
    // effective(invert(t)) = t for targets that are not effective values of given readings
    let again = effective(&robot, &back);
    assert!(again.iter().zip(&e).all(|(a, b)| (a - b).abs() <= 1e-13));
    // directions are checked (and passed through to direction-dependent terms)
    let dirs: Vec<f64> = (0..q.len()).map(|k| [-1.0, 0.0, 1.0][k % 3]).collect();
    invert_joint_errors(&robot, &values, &e, Some(&dirs), &mut back, &mut rep).unwrap();
    let mut bad = dirs.clone();
    bad[7] = 0.5;
    assert!(matches!(
        invert_joint_errors(&robot, &values, &e, Some(&bad), &mut back, &mut rep),
        Err(IkError::InvalidOption { ref name, .. }) if name == "directions"
    ));
    assert!(
        invert_joint_errors(&robot, &values, &e, Some(&dirs[1..]), &mut back, &mut rep).is_err()
    );
    assert!(invert_joint_errors(&robot, &values, &e[1..], None, &mut back, &mut rep).is_err());
    assert!(invert_joint_errors(&robot, &values, &e, None, &mut back[1..], &mut rep).is_err());
    let mut nan = e.clone();
    nan[4] = f64::NAN;
    assert!(invert_joint_errors(&robot, &values, &nan, None, &mut back, &mut rep).is_err());
    // A layer too compliant to invert (|∂δθ/∂q| > 1): reported per configuration, bounded, never a hang.
    let soft = compliant(&calibrated_geometry(), 1500.0);
    let es = effective(&soft, &q[..60]);
    let mut qs = vec![0.0; 60];
    let mut rs = rep[..10].to_vec();
    invert_joint_errors(&soft, &soft.values(), &es, None, &mut qs, &mut rs).unwrap();
    assert!(rs.iter().any(|r| !r.converged), "{rs:?}");
    assert!(rs.iter().all(|r| r.iterations <= MAX_INVERSION_ITERATIONS));
    for r in rs.iter().filter(|r| !r.converged) {
        assert!(matches!(
            r.error(),
            Some(IkError::JointErrorsNotInverted { .. })
        ));
    }
}

/// A configuration whose joint `j` reading sits just inside (`inside`) or just outside one of its limits while its
/// effective value lies on the other side of that limit (a bounded search over random configurations).
fn across_limit(robot: &Robot, j: usize, inside: bool) -> Vec<f64> {
    let (lo, hi) = robot.joint_limits()[j].unwrap();
    let mut rng = Rng(99);
    for _ in 0..100_000 {
        let mut q = rng.joints(robot);
        for (limit, below) in [(lo, true), (hi, false)] {
            q[j] = limit;
            let d = effective(robot, &q)[j] - q[j];
            // the deflection must carry the effective value across the limit, away from the reading
            let outward = if below { d < 0.0 } else { d > 0.0 };
            if d.abs() > 1e-4 && outward == inside {
                let into = if below { 1.0 } else { -1.0 };
                q[j] = limit + 0.3 * d.abs() * if inside { into } else { -into };
                let e = effective(robot, &q)[j];
                let e_inside = e >= lo && e <= hi;
                let r_inside = q[j] >= lo && q[j] <= hi;
                assert!(r_inside == inside && e_inside != inside);
                return q;
            }
        }
    }
    panic!("no configuration with joint {} across a limit", j + 1)
}

#[test]
fn limits_apply_to_the_readings() {
    let robot = compliant(&nominal(), 1.0);
    let per = periods(&robot);
    let solver = IkSolver::new(&robot).unwrap();
    let mut ws = solver.workspace();
    let mut sols = Solutions::new(6);
    let j = 1; // joint 2 (limits −190°..45°, less than a turn apart), the largest torque
    let q = across_limit(&robot, j, true);
    let t = full_fk(&robot, &q);
    solver
        .solve(&t, &IkOptions::default(), &mut ws, &mut sols)
        .unwrap();
    assert!(
        sols.iter()
            .any(|(s, _)| same_up_to_turns(s, &q, &per, 1e-9)),
        "a reading inside the limits whose effective value is outside is a solution"
    );
    let q = across_limit(&robot, j, false);
    let t = full_fk(&robot, &q);
    match solver.solve(&t, &IkOptions::default(), &mut ws, &mut sols) {
        Ok(_) => assert!(!sols
            .iter()
            .any(|(s, _)| same_up_to_turns(s, &q, &per, 1e-6))),
        Err(e) => assert!(matches!(e, IkError::OutsideLimits { joint: 2, .. }), "{e}"),
    }
    for (s, _) in sols.iter() {
        robot.check_limits(s).unwrap();
    }
}

#[test]
fn batch_flags_and_inactive_layer() {
    let robot = compliant(&nominal(), 1.0);
    let solver = IkSolver::new(&robot).unwrap();
    let mut rng = Rng(5);
    let mut poses = Vec::new();
    let mut qs = Vec::new();
    for _ in 0..20 {
        let q = rng.joints(&robot);
        poses.extend_from_slice(&full_fk(&robot, &q).to_row_major());
        qs.push(q);
    }
    let out = ik_batch(&solver, &poses, &IkOptions::default(), 8).unwrap();
    for i in 0..20 {
        assert!(out.counts[i] >= 1);
        for k in 0..out.counts[i] {
            assert_ne!(out.flags[i * 8 + k] & FLAG_JOINT_ERRORS, 0);
            let s = &out.q[(i * 8 + k) * 6..(i * 8 + k + 1) * 6];
            let t = Target::from_row_major(&poses[16 * i..16 * i + 16], "p", 1).unwrap();
            assert_reaches(&robot, s, &t, "batch");
        }
    }
    // compliance parameters at zero: the geometric path, unchanged
    let plain = compliant(&nominal(), 0.0);
    assert!(plain.has_joint_errors());
    let s0 = IkSolver::new(&plain).unwrap();
    assert!(!s0.joint_errors());
    let out = ik_batch(&s0, &poses, &IkOptions::default(), 8).unwrap();
    assert!(out.flags.iter().all(|f| f & FLAG_JOINT_ERRORS == 0));
    let mut ws = s0.workspace();
    let mut sols = Solutions::new(6);
    let t = fk(&program(&plain), &qs[0]);
    s0.solve(&t, &IkOptions::default(), &mut ws, &mut sols)
        .unwrap();
    assert!(sols.iter().all(|(_, i)| i.joint_errors.is_none()));
}

/// Brute force: Newton on the full forward kinematics, 6 × 6 Jacobian by central differences, from `seed`, steps
/// clipped to 0.1 rad; `None` unless the residual falls below 1e-13.
fn brute_force(robot: &Robot, t: &Target, seed: &[f64]) -> Option<Vec<f64>> {
    let err = |q: &[f64]| {
        let f = full_fk(robot, q);
        let dp = f.position - t.position;
        let r = f.rotation * t.rotation.transpose();
        // the skew part: accurate for the small rotations Newton ends on (an angle from acos is not)
        let w = 0.5
            * nalgebra::Vector3::new(
                r[(2, 1)] - r[(1, 2)],
                r[(0, 2)] - r[(2, 0)],
                r[(1, 0)] - r[(0, 1)],
            );
        Vector6::new(dp.x, dp.y, dp.z, w.x, w.y, w.z)
    };
    let mut q = seed.to_vec();
    for _ in 0..60 {
        let e = err(&q);
        if e.norm() < 1e-13 {
            return Some(q);
        }
        let mut jac = Matrix6::zeros();
        let h = 1e-6;
        for k in 0..6 {
            let (mut a, mut b) = (q.clone(), q.clone());
            a[k] += h;
            b[k] -= h;
            jac.set_column(k, &((err(&a) - err(&b)) / (2.0 * h)));
        }
        let step = jac.lu().solve(&e)?;
        let scale = (0.1 / step.amax()).min(1.0);
        for k in 0..6 {
            q[k] -= scale * step[k];
        }
    }
    None
}

#[test]
fn compensation_through_compliance_round_trip_and_brute_force() {
    // the controller knows the nominal geometry only; the robot bends under the payload
    let nom = nominal();
    let cal = compliant(&calibrated_geometry(), 1.0);
    let geometric_only = calibrated_geometry();
    let mut rng = Rng(23);
    let n = if cfg!(debug_assertions) { 40 } else { 200 };
    let mut desired = Vec::new();
    let mut refs = Vec::new();
    for _ in 0..n {
        let q = rng.joints(&nom);
        desired.extend_from_slice(&fk(&program(&nom), &q).to_row_major());
        refs.extend_from_slice(&q);
    }
    let mut opts = CompensationOptions {
        selection: Selection::NearestEach(refs.clone()),
        ..CompensationOptions::new(6)
    };
    // tight, so that the joints can be compared with the brute force's
    opts.ik.numerical.position_tolerance = 1e-13;
    opts.ik.numerical.orientation_tolerance = 1e-13;
    let c = compensate(&nom, &cal, &desired, None, &opts).unwrap();
    let g = compensate(&nom, &geometric_only, &desired, None, &opts).unwrap();
    let nominal_fk = program(&nom);
    let (mut ok, mut brute, mut compliance_shift) = (0, 0, 0.0f64);
    for i in 0..n {
        if c.status[i].is_err() {
            continue;
        }
        ok += 1;
        let t = Target::from_row_major(&desired[16 * i..16 * i + 16], "d", i + 1).unwrap();
        let q = &c.joints[6 * i..6 * i + 6];
        // round trip: the calibrated model with its deflections lands on the desired pose
        let (dp, dr) = full_fk(&cal, q).distance_to(&t);
        assert!(dp <= 1e-9 && dr <= 1e-9, "target {i}: {dp:e} m {dr:e} rad");
        cal.check_limits(q).unwrap();
        // the fake target is the nominal FK of those joints
        let fake = Target::from_row_major(&c.fake_targets[16 * i..16 * i + 16], "f", 1).unwrap();
        let (fp, fr) = fk(&nominal_fk, q).distance_to(&fake);
        assert!(fp < 1e-12 && fr < 1e-12);
        if g.status[i].is_ok() {
            let dq = q
                .iter()
                .zip(&g.joints[6 * i..6 * i + 6])
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            compliance_shift = compliance_shift.max(dq);
        }
        // brute force on the full model from the nominal joints (away from singularities, where it is well posed)
        if ik_common::sigma_min(&cal, q) < 1e-2 {
            continue;
        }
        let Some(b) = brute_force(&cal, &t, &c.nominal_joints[6 * i..6 * i + 6]) else {
            continue;
        };
        brute += 1;
        let d = q
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            d < 1e-8,
            "target {i}: compensated joints differ from the brute force by {d:e} rad: {q:?} vs {b:?}; residuals {:?} {:?}; sigma {}",
            full_fk(&cal, q).distance_to(&t),
            full_fk(&cal, &b).distance_to(&t),
            ik_common::sigma_min(&cal, q)
        );
    }
    assert!(ok >= n * 9 / 10, "{ok} of {n} compensated");
    assert!(
        brute >= n * 3 / 4,
        "{brute} of {n} compared with the brute force"
    );
    assert!(
        compliance_shift > 1e-3,
        "compliance changes the compensated joints: {compliance_shift:e} rad"
    );
    // A controller whose model has compliance too: the fake targets are its full FK, and its own inverse
    // kinematics of them returns the compensated joints.
    let nom_c = compliant(&nom, 0.5);
    let c2 = compensate(&nom_c, &cal, &desired, None, &opts).unwrap();
    let ctrl = IkSolver::new(&nom_c).unwrap();
    let (mut ws, mut sols) = (ctrl.workspace(), Solutions::new(6));
    for i in (0..n).filter(|&i| c2.status[i].is_ok()).take(30) {
        let q = &c2.joints[6 * i..6 * i + 6];
        let fake = Target::from_row_major(&c2.fake_targets[16 * i..16 * i + 16], "f", 1).unwrap();
        let (fp, _) = full_fk(&nom_c, q).distance_to(&fake);
        assert!(fp < 1e-12);
        ctrl.solve_near(&fake, q, &IkOptions::default(), &mut ws, &mut sols)
            .unwrap();
        assert!(same_up_to_turns(sols.q(0), q, &periods(&nom_c), 1e-9));
        let t = Target::from_row_major(&desired[16 * i..16 * i + 16], "d", 1).unwrap();
        assert_reaches(&cal, q, &t, "compliant controller");
    }
}
