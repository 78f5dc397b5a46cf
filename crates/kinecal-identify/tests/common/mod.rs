//! Shared test support: a small seeded RNG, the Hayes 2002 simulation set-up and Icli's identified compliances.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use kinecal_kinematics::eval::{positions_batch, Program, Span};
use kinecal_kinematics::{builtin, Robot};

/// Icli 2020, Table 5.1: the identified joint compliances of the KR6 R700 sixx, 10⁻³ °/(N·m).
pub const TABLE51_COMPLIANCE: [(&str, f64); 5] = kinecal_kinematics::testing::ICLI2020_COMPLIANCE;

/// splitmix64 with Box–Muller normals: reproducible without extra dependencies.
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng {
            state: seed ^ 0x9E37_79B9_7F4A_7C15,
            spare: None,
        }
    }
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let t = 2.0 * std::f64::consts::PI * u2;
        self.spare = Some(r * t.sin());
        r * t.cos()
    }
}

/// TCP positions (n × 3) of `robot` at the joints `q` (n × J).
pub fn positions(robot: &Robot, q: &[f64]) -> Vec<f64> {
    let prog = Program::new(robot, Span::default(), &[]).unwrap();
    let mut p = vec![0.0; q.len() / robot.n_joints() * 3];
    positions_batch(&prog, q, &mut p).unwrap();
    p
}

/// Hayes' synthetic errors (Hayes 2002 results table), per joint: (Δθ rad, Δα rad, Δa m, Δd m).
pub const HAYES_ERRORS: [(f64, f64, f64, f64); 6] = [
    (0.000870, 0.000157, 31e-6, -75e-6),
    (0.000940, 0.000130, 51e-6, 31e-6),
    (-0.001000, -0.000160, 12e-6, 22e-6),
    (0.000620, -0.000253, -45e-6, 48e-6),
    (-0.000810, 0.000462, 64e-6, -20e-6),
    (0.000260, -0.000320, 58e-6, 78e-6),
];

/// The Hayes 2002 simulation: nominal KR-15/2 (24 DH parameters free), the true robot (nominal + Hayes' errors),
/// and the 100 joint vectors q_k = (0, −90, 0, 0, 0, 0)° + k·(−3, 3, −2, −3.5, 3.2, −2.5)°.
pub fn hayes() -> (Robot, Robot, Vec<f64>) {
    let nominal = builtin::load("kuka_kr15_2").unwrap();
    let mut v = nominal.values();
    for (j, (dt, dal, da, dd)) in HAYES_ERRORS.iter().enumerate() {
        let n = j + 1;
        v[nominal.param_index(&format!("j{n}.theta")).unwrap()] += dt;
        v[nominal.param_index(&format!("j{n}.alpha")).unwrap()] += dal;
        v[nominal.param_index(&format!("j{n}.a")).unwrap()] += da;
        v[nominal.param_index(&format!("j{n}.d")).unwrap()] += dd;
    }
    let truth = nominal.with_values(&v).unwrap();
    let q0 = [0.0, -90.0, 0.0, 0.0, 0.0, 0.0];
    let dq = [-3.0, 3.0, -2.0, -3.5, 3.2, -2.5];
    let q: Vec<f64> = (0..100)
        .flat_map(|k| (0..6).map(move |j| (q0[j] + k as f64 * dq[j]).to_radians()))
        .collect();
    (nominal, truth, q)
}
