//! Backlash and periodic joint errors identified by the engine like any other parameter: noise-free positions of a
//! KR6 R700 sixx with backlash on every joint and a once-per-turn error on joint 2, measured in a recorded order,
//! give back the true values; the approach directions travel with the measurement set; without them a free backlash
//! is refused naming `directions`.
#![allow(clippy::unwrap_used, missing_docs)]

use kinecal_identify::measure::{build_model, MeasurementKind, MeasurementSet, Sigmas};
use kinecal_identify::{identify, Options};
use kinecal_kinematics::eval::{
    approach_directions, direction_thresholds, effective_joints, positions_batch, Program, Span,
};
use kinecal_kinematics::robot::{Harmonic, JointTermsSpec};
use kinecal_kinematics::{builtin, FramePose, Robot};

fn configurations(n: usize, nj: usize) -> Vec<f64> {
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    (0..n * nj)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.4 - 1.2
        })
        .collect()
}

fn with_terms(r: &Robot) -> Robot {
    let mut t = JointTermsSpec::new(r.n_links());
    t.backlash = vec![Some(0.0); r.n_links()];
    t.harmonics[1] = vec![Harmonic {
        order: 1,
        sin: 0.0,
        cos: 0.0,
    }];
    r.with_joint_terms(&t).unwrap()
}

#[test]
fn backlash_and_periodic_terms_are_recovered_exactly() {
    // a tracker target off the flange axis, so that joint 6 moves the measured point
    let tool = FramePose {
        x: 0.05,
        y: 0.02,
        z: 0.1,
        ..FramePose::default()
    };
    let kr6 = builtin::load("kuka_kr6_r700_sixx").unwrap();
    let nominal = with_terms(&kr6.with_frames(None, Some(tool)).unwrap());
    let nj = nominal.n_joints();
    let mut v = nominal.values();
    let truth: Vec<(&str, f64)> = vec![
        ("j1.b", 2e-4),
        ("j2.b", -3e-4),
        ("j3.b", 1.5e-4),
        ("j4.b", 4e-4),
        ("j5.b", -2e-4),
        ("j6.b", 3e-4),
        ("j2.h1s", 2.5e-4),
        ("j2.h1c", -1e-4),
    ];
    for (name, x) in &truth {
        v[nominal.param_index(name).unwrap()] = *x;
    }
    let n = 60;
    let q = configurations(n, nj);
    // two sets, interleaved: each row comes from the previous row of its own set
    let sets: Vec<usize> = (0..n).map(|i| i % 2).collect();
    let d = approach_directions(&q, nj, &sets, None, &direction_thresholds(&nominal)).unwrap();
    let mut qe = vec![0.0; q.len()];
    effective_joints(&nominal, &v, &q, Some(&d), &mut qe).unwrap();
    let prog = Program::with_values(&nominal, &v, Span::default(), &[]).unwrap();
    let mut p = vec![0.0; 3 * n];
    positions_batch(&prog, &qe, &mut p).unwrap();
    let mut free = nominal.identified_indices();
    free.extend(nominal.select(&["j*.b", "j2.h1*"]).unwrap());
    let set = MeasurementSet {
        directions: Some(&d),
        ..MeasurementSet::new(MeasurementKind::Position, &q, &p)
    };
    let model = build_model(&nominal, &set, Sigmas::default()).unwrap();
    let options = Options {
        free: Some(free.clone()),
        ..Options::default()
    };
    let res = identify(&*model, &options).unwrap();
    for (name, x) in &truth {
        let k = nominal.param_index(name).unwrap();
        assert!((res.x[k] - x).abs() < 1e-10, "{name}: {} vs {x}", res.x[k]);
    }
    // without the directions: refused, naming them
    let bare = MeasurementSet::new(MeasurementKind::Position, &q, &p);
    let model = build_model(&nominal, &bare, Sigmas::default()).unwrap();
    let e = identify(&*model, &options).unwrap_err().to_string();
    assert!(e.contains("directions"), "{e}");
    // directions of the wrong shape: refused, naming them
    let short = MeasurementSet {
        directions: Some(&d[..d.len() - 1]),
        ..bare
    };
    let e = build_model(&nominal, &short, Sigmas::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("directions"), "{e}");
}
