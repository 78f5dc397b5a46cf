//! Joint compliance under gravity identified like any other parameter: the KUKA KR6 R700 sixx of the TriCal thesis
//! (Icli 2020, "New Method and Portable Measurement Device for the Calibration of Industrial Robots", M.A.Sc. thesis,
//! ÉTS, §3.5–3.6), in simulation.
//!
//! * Model: `kuka_kr6_r700_sixx_trical31` — the 31 parameters of Icli's Tables 3.4/3.5 (26 geometric, c2–c6), link
//!   masses of Table 3.3, the 6 kg tool as payload, the TriCal probe as the fixed TCP.
//! * Truth: nominal + Icli's Table 5.1 identified values, geometric and compliance (c2…c6 = 2.987, −3.238, −8.723,
//!   −25.489, −28.161 × 10⁻³ °/(N·m)).
//! * Data: 80 identification and 500 validation configurations uniform in the joint limits; TCP positions measured in
//!   the world frame with per-pose noise σ ∈ [10, 30] µm (a laser tracker), σ given to the fit.
//! * Checks: every compliance recovered within 3 of its standard errors (the z-scores are printed); the validation
//!   error with compliance is below the one of the geometric-only model fitted to the same data, and near the noise;
//!   the engine's own base-parameter analysis of the full parameter set on these data, compared with the hand
//!   selection.
#![allow(clippy::unwrap_used, clippy::panic, missing_docs)]

mod common;

use kinecal_identify::measure::PositionModel;
use kinecal_identify::{analyse, identify, Options, RankThreshold};
use kinecal_kinematics::eval::{effective_joints, positions_batch, Program, Span};
use kinecal_kinematics::{builtin, Robot, Unit};
use std::f64::consts::{PI, TAU};

struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
    }
}

/// Icli 2020, Table 5.1: identified compliances, 10⁻³ °/(N·m).
const TABLE51_C: [(&str, f64); 5] = common::TABLE51_COMPLIANCE;

fn truth(nominal: &Robot) -> Robot {
    let table51 = builtin::load("kuka_kr6_r700_sixx_icli2020").unwrap();
    let mut v = nominal.values();
    for p in table51.parameters() {
        if let Ok(k) = nominal.param_index(&p.name) {
            v[k] = p.value;
        }
    }
    for (n, c) in TABLE51_C {
        v[nominal.param_index(n).unwrap()] = c * 1e-3 * PI / 180.0;
    }
    nominal.with_values(&v).unwrap()
}

fn configurations(r: &Robot, n: usize, rng: &mut Rng) -> Vec<f64> {
    let mut q = Vec::with_capacity(6 * n);
    for _ in 0..n {
        for lim in r.joint_limits() {
            let (lo, hi) = lim.unwrap();
            q.push(lo + (hi - lo) * rng.uniform());
        }
    }
    q
}

/// TCP positions of the exact model (compliance included).
fn positions(r: &Robot, v: &[f64], q: &[f64]) -> Vec<f64> {
    let mut qe = vec![0.0; q.len()];
    effective_joints(r, v, q, None, &mut qe).unwrap();
    let prog = Program::with_values(r, v, Span::default(), &[]).unwrap();
    let mut p = vec![0.0; q.len() / 2];
    positions_batch(&prog, &qe, &mut p).unwrap();
    p
}

/// (mean, max) of the distances between two `n × 3` arrays, µm.
fn errors(a: &[f64], b: &[f64]) -> (f64, f64) {
    let d: Vec<f64> = a
        .chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(x, y)| {
            ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt()
        })
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (1e6 * mean, 1e6 * d.iter().copied().fold(0.0, f64::max))
}

#[test]
fn trical_compliance_recovered_and_base_set() {
    let nominal = builtin::load("kuka_kr6_r700_sixx_trical31").unwrap();
    assert_eq!(nominal.identified_indices().len(), 31);
    assert_eq!(nominal.gravity().unwrap().payload().unwrap().mass, 6.0);
    let truth = truth(&nominal);
    let tv = truth.values();
    let mut rng = Rng(2020);
    let q = configurations(&nominal, 80, &mut rng);
    let exact = positions(&truth, &tv, &q);
    let mut sig = Vec::new();
    let mut meas = exact.clone();
    for (i, m) in meas.iter_mut().enumerate() {
        if i % 3 == 0 {
            sig.push(10e-6 + 20e-6 * rng.uniform());
        }
        *m += sig[i / 3] * rng.normal();
    }
    let rows: Vec<f64> = sig.iter().flat_map(|&s| [s; 3]).collect();
    let model = PositionModel::new(&nominal, &q, &meas)
        .unwrap()
        .with_row_sigmas(rows)
        .unwrap();
    let full = identify(&model, &Options::default()).unwrap();
    assert!(full.fully_identified, "{}", full.message);

    // Compliances within their standard errors.
    let mut worst_z = 0.0f64;
    for (n, c) in TABLE51_C {
        let k = nominal.param_index(n).unwrap();
        let e = full
            .parameters
            .iter()
            .find(|e| e.parameter.name == n)
            .unwrap();
        let s = e.std_error.unwrap();
        let z = (full.x[k] - tv[k]) / s;
        eprintln!(
            "{n}: true {c:8.3}, identified {:8.3} ± {:.3} (10⁻³ °/(N·m)), z = {z:+.2}",
            full.x[k] * 180.0 / PI * 1e3,
            s * 180.0 / PI * 1e3
        );
        worst_z = worst_z.max(z.abs());
        assert!(
            s < 0.2 * c.abs() * 1e-3 * PI / 180.0,
            "{n}: standard error {s:e} too large to be a check"
        );
    }
    assert!(
        worst_z <= 3.0,
        "a compliance is {worst_z:.2} standard errors off"
    );

    // The geometric-only model on the same data (c fixed at 0).
    let geo: Vec<usize> = nominal
        .identified_indices()
        .into_iter()
        .filter(|&k| nominal.parameters()[k].unit != Unit::Compliance)
        .collect();
    let geo_fit = identify(
        &model,
        &Options {
            free: Some(geo.clone()),
            ..Default::default()
        },
    )
    .unwrap();

    // Validation: 500 configurations, the true TCP (noise-free) against each model's prediction.
    let qv = configurations(&nominal, 500, &mut rng);
    let pv = positions(&truth, &tv, &qv);
    let nominal_err = errors(&positions(&nominal, &nominal.values(), &qv), &pv);
    let with_c = errors(&positions(&nominal, &full.x, &qv), &pv);
    let without_c = errors(&positions(&nominal, &geo_fit.x, &qv), &pv);
    eprintln!(
        "validation, 500 poses, mean / max µm: nominal {:.0} / {:.0}; geometric only (26) {:.1} / {:.1}; with compliance (31) {:.1} / {:.1}",
        nominal_err.0, nominal_err.1, without_c.0, without_c.1, with_c.0, with_c.1
    );
    assert!(with_c.0 < 0.5 * without_c.0, "{with_c:?} vs {without_c:?}");
    assert!(
        with_c.0 < 40.0,
        "with compliance the error is at the noise level: {with_c:?}"
    );

    // The engine's own analysis of every link and world-frame parameter plus c1..c6 (gains and tool excluded), at
    // the nominal model (before calibration, gravity exactly along axis 1) and at the truth (world frame tilted by
    // Table 5.1's 0.014° and 0.172°).
    let all: Vec<usize> = nominal
        .parameters()
        .iter()
        .enumerate()
        .filter(|(_, p)| !p.name.ends_with(".gain") && !p.name.starts_with("tool."))
        .map(|(k, _)| k)
        .collect();
    let excluded = ["j1.alpha", "j1.a", "j1.d", "j1.theta", "j2.d", "j1.c"];
    let ia = analyse(&model, None, Some(&all), RankThreshold::default()).unwrap();
    eprintln!(
        "engine at the nominal model: {} candidate parameters, rank {}; not identifiable on these data:",
        ia.n_params, ia.rank
    );
    for d in &ia.dropped {
        eprintln!("  {}", d.description);
        let names: Vec<&str> = std::iter::once(d.name.as_str())
            .chain(d.combination.iter().map(|(n, _)| n.as_str()))
            .collect();
        assert!(
            names.iter().any(|n| excluded.contains(n)),
            "{}: not one of the thesis' exclusions",
            d.description
        );
    }
    assert_eq!(
        ia.rank, 31,
        "the hand selection has the size of the base set"
    );
    let c1 = ia.dropped.iter().find(|d| d.name == "j1.c").unwrap();
    assert!(
        c1.zero_column,
        "axis 1 is parallel to gravity: its torque is zero"
    );
    let hand = analyse(&model, None, None, RankThreshold::default()).unwrap();
    assert!(
        hand.full_rank(),
        "the 31 of Icli's Tables 3.4/3.5 are a base set here"
    );
    let tilted = analyse(&model, Some(&tv), Some(&all), RankThreshold::default()).unwrap();
    let k1 = tilted
        .parameter_names
        .iter()
        .position(|n| n == "j1.c")
        .unwrap();
    eprintln!(
        "engine at the truth (tilted world frame): rank {}; j1.c column norm {:.2e} (scaled: identifiable {}), \
         j2.c {:.2e}; weak directions: {}",
        tilted.rank,
        tilted.column_scale[k1],
        tilted.is_identifiable(k1),
        tilted.column_scale[tilted.parameter_names.iter().position(|n| n == "j2.c").unwrap()],
        tilted.weak_directions.len()
    );
    assert_eq!(
        tilted.rank, 32,
        "a tilted world frame loads axis 1 (weakly)"
    );
}
