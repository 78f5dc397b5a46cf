//! Constraint measurements without a tracker: the tool point held in unknown sockets with known distances between
//! them, and the tool point touching planes. Analytic Jacobians against central differences on random robots; a
//! noise-free simulated fixture (configurations found by position IK on a perturbed robot) identified exactly; what
//! the analysis says such data cannot determine.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::Rng;
use faer::Mat;
use kinecal_identify::measure::{constraint_notes, FixedPointModel, PlaneModel, SocketDistance};
use kinecal_identify::{analyse, identify, numerical_jacobian, Model, Options, RankThreshold};
use kinecal_kinematics::eval::{Program, Span, Workspace};
use kinecal_kinematics::testing::robot_and_joints;
use kinecal_kinematics::{builtin, FramePose, Robot};
use proptest::prelude::*;

/// Largest column-wise difference relative to max(1, ‖column‖∞), every parameter free.
fn compare<M: Model>(model: &M) -> f64 {
    let x: Vec<f64> = model.parameters().iter().map(|p| p.value).collect();
    let free: Vec<usize> = (0..x.len()).collect();
    let m = model.n_residuals();
    let mut jac = Mat::<f64>::zeros(m, free.len());
    let mut r = vec![0.0; m];
    model.jacobian(&x, &free, &mut r, jac.as_mut()).unwrap();
    let mut r2 = vec![0.0; m];
    model.residuals(&x, &mut r2).unwrap();
    for (a, b) in r.iter().zip(&r2) {
        assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()));
    }
    let fd = numerical_jacobian(model, &x, &free, 1e-6).unwrap();
    let mut worst = 0.0f64;
    for c in 0..free.len() {
        let (mut diff, mut scale) = (0.0f64, 1.0f64);
        for i in 0..m {
            diff = diff.max((jac[(i, c)] - fd[(i, c)]).abs());
            scale = scale.max(fd[(i, c)].abs());
        }
        worst = worst.max(diff / scale);
    }
    worst
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn fixed_point_jacobian((robot, q) in robot_and_joints(6)) {
        let n = q.len() / robot.n_joints();
        let sockets: Vec<usize> = (0..n).map(|i| i % 2).collect();
        let d = [SocketDistance { a: 0, b: 1, distance: 0.05 }];
        let m = FixedPointModel::new(&robot, &q, &sockets, &["a", "b"], &d).unwrap();
        // The distance row D − |c_a − c_b| has a kink where the two socket centres meet (they start at the centroids
        // of their rows' predictions: e.g. a tool point on the only joint's axis predicts one point for every row);
        // no derivative exists there to compare.
        let x: Vec<f64> = m.parameters().iter().map(|p| p.value).collect();
        let k = x.len() - 6;
        let gap = ((x[k] - x[k + 3]).powi(2) + (x[k + 1] - x[k + 4]).powi(2) + (x[k + 2] - x[k + 5]).powi(2)).sqrt();
        prop_assume!(gap > 1e-6, "socket centres meet");
        let e = compare(&m);
        prop_assert!(e < 1e-7, "relative error {e}");
    }

    #[test]
    fn plane_jacobian((robot, q) in robot_and_joints(5), az in -3.0..3.0f64, el in -1.5..1.5f64) {
        let n = q.len() / robot.n_joints();
        let planes: Vec<usize> = (0..n).map(|i| i % 2).collect();
        let nrm = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
        let p = [nrm[0], nrm[1], nrm[2], 0.3, 0.0, 0.0, 1.0, -0.1];
        let m = PlaneModel::new(&robot, &q, &planes, &["top", "side"], &p).unwrap().with_unknown_planes();
        let e = compare(&m);
        prop_assert!(e < 1e-7, "relative error {e}");
    }
}

/// Position-only IK on `robot` by damped Gauss–Newton from `q`: the TCP at `target`.
fn reach(robot: &Robot, target: [f64; 3], q: &mut [f64]) -> bool {
    let prog = Program::new(robot, Span::default(), &[]).unwrap();
    let mut ws = Workspace::new(&prog);
    let nj = q.len();
    let mut jac = vec![0.0; 6 * nj];
    for _ in 0..100 {
        let f = prog.joint_jacobian(q, &mut jac, &mut ws).unwrap();
        let e = [target[0] - f.t[0], target[1] - f.t[1], target[2] - f.t[2]];
        if e.iter().map(|v| v * v).sum::<f64>().sqrt() < 1e-13 {
            return true;
        }
        // dq = Jᵀ (J Jᵀ + λ I)⁻¹ e on the position rows
        let j = |r: usize, c: usize| jac[r * nj + c];
        let mut a = nalgebra::Matrix3::<f64>::identity() * 1e-9;
        for r in 0..3 {
            for s in 0..3 {
                a[(r, s)] += (0..nj).map(|c| j(r, c) * j(s, c)).sum::<f64>();
            }
        }
        let y = a.try_inverse().unwrap() * nalgebra::Vector3::from(e);
        for c in 0..nj {
            q[c] += (0..3).map(|r| j(r, c) * y[r]).sum::<f64>();
        }
    }
    false
}

/// A simulated two-socket fixture (50 mm apart) in `placements` places, 12 configurations per socket, measured with
/// `truth`: the joint readings and socket of each row.
fn fixture(truth: &Robot, placements: usize, rng: &mut Rng) -> (Vec<f64>, Vec<usize>, Vec<String>) {
    let nj = truth.n_joints();
    let (mut joints, mut sockets, mut names) = (Vec::new(), Vec::new(), Vec::new());
    let home = [0.3, -1.2, 1.0, 0.2, 0.9, 0.1];
    for p in 0..placements {
        let c0 = [0.45 + 0.05 * p as f64, -0.15 + 0.12 * p as f64, 0.25];
        let dir = rng.range(0.0, std::f64::consts::PI);
        let c1 = [c0[0] + 0.05 * dir.cos(), c0[1] + 0.05 * dir.sin(), c0[2]];
        for (h, c) in [c0, c1].into_iter().enumerate() {
            names.push(format!("p{p}h{h}"));
            let mut done = 0;
            while done < 12 {
                let mut q: Vec<f64> = home.iter().map(|v| v + rng.range(-0.5, 0.5)).collect();
                if reach(truth, c, &mut q) && q.iter().all(|v| v.abs() < 3.0) {
                    joints.extend_from_slice(&q[..nj]);
                    sockets.push(2 * p + h);
                    done += 1;
                }
            }
        }
    }
    (joints, sockets, names)
}

fn distances(placements: usize) -> Vec<SocketDistance> {
    (0..placements)
        .map(|p| SocketDistance {
            a: 2 * p,
            b: 2 * p + 1,
            distance: 0.05,
        })
        .collect()
}

fn perturbed(rng: &mut Rng) -> (Robot, Robot) {
    let nominal = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let tool = FramePose {
        x: 0.01,
        y: -0.02,
        z: 0.12,
        ..FramePose::default()
    };
    let nominal = nominal.with_frames(None, Some(tool)).unwrap();
    let mut v = nominal.values();
    for (k, p) in nominal.parameters().iter().enumerate() {
        if p.identify || p.name.starts_with("tool.") {
            v[k] += match p.unit {
                kinecal_kinematics::Unit::Metre => 1e-3 * rng.normal(),
                _ => 1e-3 * rng.normal(),
            };
        }
    }
    let truth = nominal.with_values(&v).unwrap();
    (nominal, truth)
}

/// Noise-free sockets and distances: the consistency error falls from millimetres to nothing on the identifiable
/// subspace, and the predicted distances come out at 50 mm on held-out placements.
#[test]
fn fixed_points_identify_exactly() {
    let mut rng = Rng::new(7);
    let (nominal, truth) = perturbed(&mut rng);
    let nominal = {
        let mut free = nominal.identified_indices();
        free.extend(["tool.x", "tool.y", "tool.z"].map(|n| nominal.param_index(n).unwrap()));
        nominal.with_identify(&free).unwrap()
    };
    let (q, s, names) = fixture(&truth, 4, &mut rng);
    let model = FixedPointModel::new(&nominal, &q, &s, &names, &distances(4)).unwrap();
    let opts = Options {
        subspace: true,
        ..Options::default()
    };
    let res = identify(&model, &opts).unwrap();
    assert!(
        res.residuals_before.position.unwrap().rms > 1e-4,
        "{}",
        res.residuals_before.position.unwrap().rms
    );
    assert!(
        res.residuals_after.position.unwrap().rms < 1e-9,
        "{}",
        res.residuals_after.position.unwrap().rms
    );
    // Held-out placements: the calibrated robot puts every configuration of a socket on one point, 50 mm apart.
    let (qt, st, nt) = fixture(&truth, 2, &mut Rng::new(99));
    let calibrated = model.robot_at(&res.x).unwrap();
    for (robot, tol) in [(&calibrated, 1e-8), (&nominal, f64::INFINITY)] {
        let test = FixedPointModel::new(robot, &qt, &st, &nt, &distances(2)).unwrap();
        // refit only the sockets
        let np = robot.parameters().len();
        let sockets: Vec<usize> = (np..test.parameters().len()).collect();
        let fit = identify(
            &test,
            &Options {
                free: Some(sockets),
                ..Options::default()
            },
        )
        .unwrap();
        assert!(
            fit.residuals_after.position.unwrap().rms < tol,
            "{}",
            fit.residuals_after.position.unwrap().rms
        );
        if tol.is_finite() {
            let mut r = vec![0.0; test.n_residuals()];
            test.residuals(&fit.x, &mut r).unwrap();
            let n3 = 3 * st.len();
            assert!(r[n3..].iter().all(|d| d.abs() < 1e-8), "{:?}", &r[n3..]);
        } else {
            assert!(fit.residuals_after.position.unwrap().rms > 1e-4);
        }
    }
}

/// What fixed points cannot determine, said plainly: the base frame never, the scale without a known distance.
#[test]
fn notes_name_base_and_scale() {
    let mut rng = Rng::new(3);
    let (nominal, truth) = perturbed(&mut rng);
    let (q, s, names) = fixture(&truth, 2, &mut rng);
    let with_base = nominal
        .with_frames(Some(FramePose::default()), nominal.to_spec().tool)
        .unwrap();
    let mut free = with_base.identified_indices();
    for n in [
        "base.x", "base.y", "base.z", "base.rz", "base.ry", "base.rx",
    ] {
        free.push(with_base.param_index(n).unwrap());
    }
    let with_base = with_base.with_identify(&free).unwrap();
    let th = RankThreshold::Relative(1e-8);
    let m = FixedPointModel::new(&with_base, &q, &s, &names, &distances(2)).unwrap();
    let ident = analyse(&m, None, None, th).unwrap();
    let notes = constraint_notes(&ident, m.has_distance());
    assert!(
        notes[0].contains("base frame is not determined"),
        "{notes:?}"
    );
    assert!(
        notes[0].contains("base.x") && notes[0].contains("base.rz"),
        "{notes:?}"
    );
    assert!(!notes.iter().any(|n| n.contains("scale")), "{notes:?}");
    let mut free = nominal.identified_indices();
    free.extend(["tool.x", "tool.y", "tool.z"].map(|n| nominal.param_index(n).unwrap()));
    let nominal = nominal.with_identify(&free).unwrap();
    let m = FixedPointModel::new(&nominal, &q, &s, &names, &[]).unwrap();
    let notes = constraint_notes(&analyse(&m, None, None, th).unwrap(), m.has_distance());
    assert!(
        notes.iter().any(|n| n.contains("scale is not determined")),
        "{notes:?}"
    );
    // The engine's analysis confirms it at the consistent solution: a null direction made of lengths only.
    let res = identify(
        &m,
        &Options {
            subspace: true,
            ..Options::default()
        },
    )
    .unwrap();
    let at_solution = analyse(&m, Some(&res.x), None, RankThreshold::default()).unwrap();
    // (a link length moving the measurements like the other lengths and the sockets together)
    let d = at_solution
        .summary_lines()
        .into_iter()
        .find(|l| l.starts_with('j') && l.contains("socket.") && !l.contains("theta"));
    assert!(d.is_some(), "{:?}", at_solution.summary_lines());
}

#[test]
fn bad_input_is_named() {
    let robot = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let q = vec![0.1; 12];
    let err = |r: kinecal_identify::Result<FixedPointModel>| r.unwrap_err().to_string();
    assert!(err(FixedPointModel::new(&robot, &q, &[0, 2], &["a", "b"], &[])).contains("sockets"));
    assert!(err(FixedPointModel::new(&robot, &q, &[0, 0], &["a", "b"], &[])).contains("\"b\""));
    let d = [SocketDistance {
        a: 0,
        b: 0,
        distance: 0.05,
    }];
    assert!(err(FixedPointModel::new(&robot, &q, &[0, 1], &["a", "b"], &d)).contains("distances"));
    let e = PlaneModel::new(&robot, &q, &[0, 0], &["t"], &[0.0, 0.0, 2.0, 0.0]).unwrap_err();
    assert!(e.to_string().contains("unit length"), "{e}");
}
