//! Closed-form inverse kinematics of six-axis arms ([`Structure::SphericalWrist`], [`Structure::ThreeParallel`]).
//!
//! Spherical wrist (Pieper 1968; the KR6 derivation of Icli 2020, the TriCal thesis §3.4, generalised): the
//! wrist centre W is fixed in link 3, so joint 1 follows from the height of W along the parallel axes 2 ∥ 3 (two
//! roots: shoulder front/back), joints 2 and 3 from a planar two-link problem (two roots: elbow up/down), and joints
//! 4–6 from the remaining rotation (two roots: wrist flip).
//!
//! Three parallel axes (Hawkins 2013 for the UR5/UR10, generalised): the point where axes 5 and 6 meet is fixed in
//! link 4 and gives joint 1; the angle between axis 6 and the parallel axes gives joint 5, its direction joint 6;
//! the origin of the joint-4 frame then gives joints 2 and 3 by the same planar problem, and joint 4 closes the
//! rotation.
//!
//! Every equation is of the form `P cos θ + Q sin θ = R`, solved without inverse trigonometric functions until the
//! final `atan2` of each joint.

use super::chain::{JointChain, JointMap};
use super::error::{IkError, IkResult};
use super::structure::{Geometry, Structure, StructureTolerance};
use super::{Configuration, Elbow, Shoulder, SolutionInfo, Solutions, Target, Wrist};
use crate::robot::Robot;
use nalgebra::{Matrix3, Point3, Vector3};
use wide::f64x4;

/// Which turns of a joint (q + k·2π/gain) are returned.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Turns {
    /// One per joint: the turn inside the limits nearest to the reference configuration (or to 0).
    #[default]
    Nearest,
    /// Every turn inside the limits, each combination a separate solution (a joint without limits: the nearest).
    All,
}

/// Options of [`ClosedForm::solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedFormOptions {
    /// Which turns to return. Default [`Turns::Nearest`].
    pub turns: Turns,
    /// Reference joint readings (rad): turns are chosen nearest to them, and a free joint at a singularity
    /// (joint 1 with the wrist point on axis 1, joint 4 or 6 with axes 4 and 6 aligned) takes its value. Default 0.
    pub reference: Option<[f64; 6]>,
    /// Drop solutions outside the joint limits. Default true.
    pub limits: bool,
    /// A solution is flagged singular when the sine measuring its nearness to the shoulder, elbow or wrist
    /// singularity is below this. Default 1e-6.
    pub singular_tolerance: f64,
    /// Drop singular solutions; if none is left, fail with [`IkError::Singular`]. Default false.
    pub reject_singular: bool,
}

impl ClosedFormOptions {
    /// Check the options (every solve does; callers that validate before any work call it first).
    ///
    /// # Errors
    /// [`IkError::InvalidOption`] for a negative or non-finite `singular_tolerance`.
    pub fn check(&self) -> IkResult<()> {
        if !(self.singular_tolerance.is_finite() && self.singular_tolerance >= 0.0) {
            return Err(super::error::invalid_option(
                "singular_tolerance",
                format!("must be finite and ≥ 0, got {}", self.singular_tolerance),
            ));
        }
        Ok(())
    }
}

impl Default for ClosedFormOptions {
    fn default() -> Self {
        ClosedFormOptions {
            turns: Turns::Nearest,
            reference: None,
            limits: true,
            singular_tolerance: 1e-6,
            reject_singular: false,
        }
    }
}

/// A closed-form inverse kinematics solver, built from a robot's current parameter values.
#[derive(Clone, Debug)]
pub struct ClosedForm {
    g: Geometry,
}

/// `(cos θ, sin θ)`.
#[derive(Clone, Copy, Debug)]
struct Cs {
    c: f64,
    s: f64,
}

impl Cs {
    /// The angle sum `a + b`.
    #[inline]
    fn add(self, b: Cs) -> Cs {
        Cs {
            c: self.c * b.c - self.s * b.s,
            s: self.s * b.c + self.c * b.s,
        }
    }
    fn of(t: f64) -> Cs {
        let (s, c) = t.sin_cos();
        Cs { c, s }
    }
    /// The angle of the (unnormalised) direction (c, s); `None` for a zero vector.
    #[inline]
    fn from_xy(c: f64, s: f64) -> Option<Cs> {
        let h2 = c * c + s * s;
        (h2 > 0.0).then(|| {
            let k = 1.0 / h2.sqrt();
            Cs { c: c * k, s: s * k }
        })
    }
}

/// `Rz(θ)·v`.
#[inline]
fn rz(a: Cs, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.c * v.x - a.s * v.y, a.s * v.x + a.c * v.y, v.z)
}

/// `Rz(−θ)·v`.
#[inline]
fn rz_t(a: Cs, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.c * v.x + a.s * v.y, a.c * v.y - a.s * v.x, v.z)
}

/// `M·Rz(θ)`.
#[inline]
fn mul_rz(m: &Matrix3<f64>, a: Cs) -> Matrix3<f64> {
    let c0 = m.column(0) * a.c + m.column(1) * a.s;
    let c1 = m.column(1) * a.c - m.column(0) * a.s;
    Matrix3::from_columns(&[c0, c1, m.column(2).into_owned()])
}

#[inline]
fn cross2(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

#[inline]
fn dot2(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.x * b.x + a.y * b.y
}

/// The rotation about z taking the xy part of `from` to that of `to`; `None` if `from` has none.
#[inline]
fn planar_angle(from: &Vector3<f64>, to: &Vector3<f64>) -> Option<Cs> {
    if from.xy().norm_squared() < 1e-24 * from.norm_squared().max(1e-300) {
        None
    } else {
        Cs::from_xy(dot2(from, to), cross2(from, to))
    }
}

/// Roots of `P cos θ + Q sin θ = R`.
struct Roots {
    n: usize,
    cs: [Cs; 2],
    /// sin α (α: half the angle between the roots): 0 at a double root.
    sine: f64,
    /// By how much |R| exceeds the amplitude when there is no root (0 otherwise), in the equation's units.
    short: f64,
}

/// Relative slack: `|R| / amplitude` up to 1 + this counts as a double root (a target exactly on a boundary).
const SLACK: f64 = 1e-12;
/// Relative range clamped when seeding (see [`harmonic`]).
const CLAMP: f64 = 0.05;
/// Absolute range (m) of the joint-1 equation clamped when seeding: the wrist point this close to the cylinder the
/// lateral offset excludes.
const SHOULDER_CLAMP: f64 = 5e-3;

/// With `clamp`, an equation slightly out of range (|R| up to 1 + [`CLAMP`] × amplitude, or up to `clamp_abs` above
/// it) gets the double root at the boundary instead of none: seeds for a neighbouring model (a calibrated arm
/// reaching a little further, or with its wrist centre on the other side of axis 1 near the shoulder singularity).
fn harmonic(p: f64, q: f64, r: f64, clamp: bool, clamp_abs: f64) -> Roots {
    let rho = (p * p + q * q).sqrt();
    let none = || Roots {
        n: 0,
        cs: [Cs { c: 1.0, s: 0.0 }; 2],
        sine: 0.0,
        short: r.abs() - rho,
    };
    if rho == 0.0 {
        return none();
    }
    let mut x = r / rho;
    if x.abs() > 1.0 {
        let beyond = x.abs() > 1.0 + if clamp { CLAMP } else { SLACK };
        if beyond && !(clamp && r.abs() - rho <= clamp_abs) {
            return none();
        }
        x = x.signum();
    }
    let (cp, sp) = (p / rho, q / rho);
    let sa = (1.0 - x * x).max(0.0).sqrt();
    let a = Cs {
        c: cp * x - sp * sa,
        s: sp * x + cp * sa,
    };
    let b = Cs {
        c: cp * x + sp * sa,
        s: sp * x - cp * sa,
    };
    Roots {
        n: if sa == 0.0 { 1 } else { 2 },
        cs: [a, b],
        sine: sa,
        short: 0.0,
    }
}

/// One closed-form solution in joint rotations θ, before the reading map: per joint, the index of its (cos, sin)
/// pair in [`RawSet`]'s lanes (a pair shared by several solutions — joint 1 by up to four, joints 2 and 3 by two —
/// is stored once).
#[derive(Clone, Copy, Debug)]
struct Raw {
    lane: [u8; 6],
    config: Configuration,
    singular: bool,
}

/// Lanes of [`RawSet`]: at most 2 + 2·4 + 3·8 = 34 distinct angles for either structure (joint 1: 2 roots; per
/// shoulder root and elbow or wrist root, 2 angles; per solution, 3), rounded up to whole `f64x4` vectors.
const LANES: usize = 36;

/// Up to 8 raw solutions, the (cos, sin) pairs of their angles (the last one of each branch only up to a positive
/// factor, as only its atan2 is taken) and, if there is no solution, why.
struct RawSet {
    n: usize,
    sol: [Raw; 8],
    /// Cosines and sines of the distinct angles, `nl` of them.
    lc: [f64; LANES],
    ls: [f64; LANES],
    nl: usize,
    short: f64,
    why: &'static str,
}

impl RawSet {
    /// Store the angle `a`, returning its lane.
    #[inline]
    fn lane(&mut self, a: Cs) -> u8 {
        // Never more than `LANES` (see there); a saturated lane would only alias the last angle.
        let k = self.nl.min(LANES - 1);
        debug_assert!(self.nl < LANES);
        self.lc[k] = a.c;
        self.ls[k] = a.s;
        self.nl = k + 1;
        k as u8
    }
    fn push(&mut self, r: Raw) {
        if self.n < 8 {
            self.sol[self.n] = r;
            self.n += 1;
        }
    }
    fn miss(&mut self, short: f64, why: &'static str) {
        if self.n == 0 && (self.why.is_empty() || short < self.short) {
            self.short = short;
            self.why = why;
        }
    }
}

/// Joint-1 roots for the shoulder point `x_f1` (joint-1 frame), or a free joint 1 at the reference.
fn shoulder_roots(g: &Geometry, x: &Vector3<f64>, ref1: f64, clamp: bool) -> Roots {
    let a = &g.a2;
    let p = a.x * x.x + a.y * x.y;
    let q = a.x * x.y - a.y * x.x;
    let r = g.c1 - a.z * x.z;
    let rho = (p * p + q * q).sqrt();
    let scale = x.norm().max(1.0);
    if rho <= 1e-12 * scale && r.abs() <= 1e-12 * scale {
        // The shoulder point is on axis 1 (no lateral offset): every θ₁ is a solution.
        return Roots {
            n: 1,
            cs: [Cs::of(ref1); 2],
            sine: 0.0,
            short: 0.0,
        };
    }
    harmonic(p, q, r, clamp, SHOULDER_CLAMP)
}

/// Joints 2 and 3 for the arm point `u` (joint-2 frame): the roots φ = s₂·θ₃, θ₂ for each, and the shortfall
/// (m) when there is none.
fn arm_roots(g: &Geometry, u: &Vector3<f64>, clamp: bool) -> (Roots, [Cs; 2], f64) {
    let (t, v) = (&g.t2, &g.v);
    let k = t.x * v.x + t.y * v.y;
    let l = t.y * v.x - t.x * v.y;
    let m = 0.5 * (u.xy().norm_squared() - t.xy().norm_squared() - v.xy().norm_squared());
    let roots = harmonic(k, l, m, clamp, 0.0);
    let mut th2 = [Cs { c: 1.0, s: 0.0 }; 2];
    for i in 0..roots.n {
        let w = rz(roots.cs[i], v);
        let gv = Vector3::new(t.x + w.x, t.y + w.y, 0.0);
        th2[i] = planar_angle(&gv, u).unwrap_or(th2[i]);
    }
    // Shortfall in metres: outside the annulus |t| − |v| ≤ |u| ≤ |t| + |v| (only needed when there is no root).
    let short = if roots.n == 0 {
        let (ul, tl, vl) = (u.xy().norm(), t.xy().norm(), v.xy().norm());
        (ul - tl - vl).max((tl - vl).abs() - ul).max(0.0)
    } else {
        0.0
    };
    (roots, th2, short)
}

/// Joint-5 roots for `b · Rz(θ₅)·a6 = mz`.
fn wrist_roots(g: &Geometry, mz: f64, clamp: bool) -> Roots {
    let (b, a) = (&g.b, &g.a6);
    harmonic(
        b.x * a.x + b.y * a.y,
        b.y * a.x - b.x * a.y,
        mz - b.z * a.z,
        clamp,
        0.0,
    )
}

impl ClosedForm {
    /// The closed form of `robot` at its current parameter values, with the default [`StructureTolerance`].
    ///
    /// # Errors
    /// [`IkError::NotApplicable`] naming the failing structural condition (number or type of joints, axes 2 and 3
    /// not parallel, axes 4–6 not meeting, …).
    pub fn new(robot: &Robot) -> IkResult<ClosedForm> {
        ClosedForm::with_tolerance(robot, StructureTolerance::default())
    }

    /// [`ClosedForm::new`] with a given structure tolerance.
    ///
    /// # Errors
    /// As [`ClosedForm::new`]; [`IkError::InvalidOption`] for a negative or non-finite tolerance.
    pub fn with_tolerance(robot: &Robot, tol: StructureTolerance) -> IkResult<ClosedForm> {
        for (name, v) in [("length", tol.length), ("angle", tol.angle)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(super::error::invalid_option(
                    name,
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        let chain = JointChain::new(robot)?;
        Ok(ClosedForm {
            g: Geometry::detect(&chain, tol)?,
        })
    }

    /// The structure found.
    pub fn structure(&self) -> Structure {
        self.g.structure
    }

    /// Every solution for `target` (world frame), with its configuration flags, written into `out` (cleared
    /// first) in order of [`Configuration::index`]; returns how many.
    ///
    /// # Errors
    /// [`IkError::Unreachable`] if no branch reaches the target (with the shortfall); [`IkError::OutsideLimits`] if
    /// every solution violates a joint limit; [`IkError::Singular`] with `reject_singular` when only singular
    /// solutions exist; [`IkError::InvalidOption`] for a bad option.
    pub fn solve(
        &self,
        target: &Target,
        opts: &ClosedFormOptions,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        self.solve_impl(target, opts, out, false, None)
    }

    /// [`ClosedForm::solve`] for seeding a neighbouring model: targets slightly out of reach get the boundary
    /// configuration.
    pub(crate) fn solve_seeds(
        &self,
        target: &Target,
        opts: &ClosedFormOptions,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        self.solve_impl(target, opts, out, true, None)
    }

    /// [`ClosedForm::solve_seeds`] with joint 1 held at rotation `theta1` (seeds near the shoulder singularity,
    /// where joint 1 of a neighbouring model can be anywhere).
    pub(crate) fn solve_seeds_at_joint1(
        &self,
        target: &Target,
        theta1: f64,
        opts: &ClosedFormOptions,
        out: &mut Solutions,
    ) -> IkResult<usize> {
        self.solve_impl(target, opts, out, true, Some(Cs::of(theta1)))
    }

    fn solve_impl(
        &self,
        target: &Target,
        opts: &ClosedFormOptions,
        out: &mut Solutions,
        clamp: bool,
        joint1: Option<Cs>,
    ) -> IkResult<usize> {
        out.reset(6);
        opts.check()?;
        let reference = opts.reference.unwrap_or([0.0; 6]);
        if let Some(k) = reference
            .iter()
            .position(|v| !(v.is_finite() && v.abs() <= crate::eval::MAX_JOINT_VALUE))
        {
            return Err(super::error::invalid_option(
                "reference",
                format!(
                    "joint {} is {} (must be finite, within ±{:e})",
                    k + 1,
                    reference[k],
                    crate::eval::MAX_JOINT_VALUE
                ),
            ));
        }
        let raw = self.raw(target, &reference, opts.singular_tolerance, clamp, joint1);
        if raw.n == 0 {
            return Err(IkError::Unreachable {
                reason: raw.why.to_string(),
                distance: raw.short.max(0.0),
            });
        }
        let lanes = angles(&raw);
        // In order of configuration index (a counting sort; a merged pair with equal flags keeps both).
        let mut count = [0usize; 9];
        let mut index = [0u8; 8];
        for i in 0..raw.n {
            index[i] = raw.sol[i].config.index();
            count[index[i] as usize + 1] += 1;
        }
        for b in 0..8 {
            count[b + 1] += count[b];
        }
        let mut order = [0usize; 8];
        for i in 0..raw.n {
            let b = index[i] as usize;
            order[count[b]] = i;
            count[b] += 1;
        }
        let mut first_violation: Option<(usize, f64, f64, f64)> = None;
        let mut singular_dropped: Option<f64> = None;
        let mut turns: [Vec<f64>; 6] = Default::default();
        for &i in &order[..raw.n] {
            let r = &raw.sol[i];
            if opts.reject_singular && r.singular {
                singular_dropped = Some(0.0);
                continue;
            }
            let info = SolutionInfo {
                configuration: Some(r.config),
                singular: r.singular,
                iterations: 0,
                residual: None,
                joint_errors: None,
            };
            let mut q = [0.0; 6];
            let mut ok = true;
            for (j, jm) in self.g.joints.iter().enumerate() {
                let q0 = jm.reading(lanes[r.lane[j] as usize]);
                let limits = if opts.limits { jm.limits } else { None };
                match jm.nearest_within(q0, reference[j], limits) {
                    Some(v) => q[j] = v,
                    None => {
                        if first_violation.is_none() {
                            let (v, _) = jm.violation(q0);
                            let (lo, hi) = jm.limits.unwrap_or((v, v));
                            first_violation = Some((j + 1, v, lo, hi));
                        }
                        ok = false;
                        break;
                    }
                }
                if opts.turns == Turns::All {
                    let m = JointMap::new(jm.offset, jm.gain, jm.period, limits);
                    m.all_turns(q0, reference[j], &mut turns[j]);
                }
            }
            if !ok {
                continue;
            }
            match opts.turns {
                Turns::Nearest => out.push(&q, info),
                Turns::All => push_combinations(&turns, info, out),
            }
        }
        if out.is_empty() {
            if let Some((joint, value, min, max)) = first_violation {
                return Err(IkError::OutsideLimits {
                    solutions: raw.n,
                    joint,
                    value,
                    min,
                    max,
                });
            }
            if singular_dropped.is_some() {
                return Err(IkError::Singular {
                    reason: "every solution is at a shoulder, elbow or wrist singularity".into(),
                    measure: opts.singular_tolerance,
                });
            }
        }
        Ok(out.len())
    }

    /// The raw solutions (rotations θ, flags) of `target`.
    fn raw(
        &self,
        target: &Target,
        reference: &[f64; 6],
        sing_tol: f64,
        clamp: bool,
        joint1: Option<Cs>,
    ) -> RawSet {
        let g = &self.g;
        let theta_ref: [f64; 6] =
            std::array::from_fn(|j| g.joints[j].gain * reference[j] + g.joints[j].offset);
        let mut set = RawSet {
            n: 0,
            sol: [Raw {
                lane: [0; 6],
                config: Configuration::from_index(0),
                singular: false,
            }; 8],
            lc: [1.0; LANES],
            ls: [0.0; LANES],
            nl: 0,
            short: 0.0,
            why: "",
        };
        let rt = &target.rotation;
        let x_world = rt * g.x_tcp + target.position;
        let x_f1 = g.c0_inv.transform_point(&Point3::from(x_world)).coords;
        let r1 = match joint1 {
            Some(c) => Roots {
                n: 1,
                cs: [c, c],
                sine: 1.0,
                short: 0.0,
            },
            None => shoulder_roots(g, &x_f1, theta_ref[0], clamp),
        };
        if r1.n == 0 {
            set.miss(
                r1.short,
                "the wrist point is closer to axis 1 than the arm's lateral offset allows",
            );
            return set;
        }
        let r0 = g.c0.rotation.matrix();
        let rt_r6t = rt * g.r6.transpose();
        // Spherical wrist: columns 2 and 0 of R₀ᵀ·Rt·R₆ᵀ, turned into the joint-4 frame of each branch below (only
        // those two columns of the wrist rotation are used).
        let (w2, w0) = if g.structure == Structure::SphericalWrist {
            (r0.tr_mul(&rt_r6t.column(2)), r0.tr_mul(&rt_r6t.column(0)))
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        for &c1 in &r1.cs[..r1.n] {
            let l1 = set.lane(c1);
            let x_l1 = rz_t(c1, &x_f1);
            let side = g.m.dot(&x_l1);
            let shoulder = if side * g.front_sign >= 0.0 {
                Shoulder::Front
            } else {
                Shoulder::Back
            };
            let sing1 = r1.sine < sing_tol;
            match g.structure {
                Structure::SphericalWrist => {
                    let u = g.ra.tr_mul(&(x_l1 - g.ta));
                    let (r23, th2, short) = arm_roots(g, &u, clamp);
                    if r23.n == 0 {
                        set.miss(short, "the wrist centre is outside the reach of the arm");
                        continue;
                    }
                    // Columns 2 and 0 of (R₀·Rz(θ₁)·R_a)ᵀ·Rt·R₆ᵀ.
                    let (y2, y0) = (g.ra.tr_mul(&rz_t(c1, &w2)), g.ra.tr_mul(&rz_t(c1, &w0)));
                    for k in 0..r23.n {
                        let phi = r23.cs[k];
                        let elbow = self.elbow(phi, side);
                        let c2 = th2[k];
                        let c3 = Cs {
                            c: phi.c,
                            s: g.s2 * phi.s,
                        };
                        let (l2, l3) = (set.lane(c2), set.lane(c3));
                        // The wrist rotation Mw = R_F4ᵀ·Rt·R₆ᵀ with R_F4 = R₀·Rz(θ₁)·R_a·Rz(θ₂ + φ)·R₂₃ (axes
                        // 2 ∥ 3: R(C₂)·Rz(θ₃) = Rz(φ)·R(C₂)); its columns 2 (m) and 0 (m0).
                        let c23 = c2.add(phi);
                        let m = g.r23.tr_mul(&rz_t(c23, &y2));
                        let m0 = g.r23.tr_mul(&rz_t(c23, &y0));
                        let r5 = wrist_roots(g, m.z, clamp);
                        if r5.n == 0 {
                            set.miss(r5.short, "the orientation is outside the wrist's range");
                            continue;
                        }
                        for &c5 in &r5.cs[..r5.n] {
                            let v5 = g.r4 * rz(c5, &g.a6);
                            let c4 = planar_angle(&v5, &m).unwrap_or_else(|| Cs::of(theta_ref[3]));
                            // Rz(θ₆) = (Rz(θ₄)·R₄·Rz(θ₅)·R₅)ᵀ·Mw: its first column from Mw's (only x and y).
                            let p = rz_t(c5, &g.r4.tr_mul(&rz_t(c4, &m0)));
                            // Only its atan2 is used: no need to normalise.
                            let c6 = Cs {
                                c: g.r5.column(0).dot(&p),
                                s: g.r5.column(1).dot(&p),
                            };
                            // |v5| = 1: the sine of the angle between axes 4 and 6.
                            let wsin2 = v5.xy().norm_squared();
                            let lane = [l1, l2, l3, set.lane(c4), set.lane(c5), set.lane(c6)];
                            set.push(Raw {
                                lane,
                                config: Configuration {
                                    shoulder,
                                    elbow,
                                    wrist: self.wrist(&v5),
                                },
                                singular: sing1
                                    || r23.sine < sing_tol
                                    || wsin2 < sing_tol * sing_tol,
                            });
                        }
                    }
                }
                Structure::ThreeParallel => {
                    let r_l1 = mul_rz(r0, c1);
                    let e4 = r_l1 * g.a2 * g.s23;
                    let z6 = rt_r6t.column(2).into_owned();
                    let r5 = wrist_roots(g, e4.dot(&z6), clamp);
                    if r5.n == 0 {
                        set.miss(r5.short, "the orientation is outside the wrist's range");
                        continue;
                    }
                    let k6 = rt_r6t.transpose() * e4;
                    for &c5 in &r5.cs[..r5.n] {
                        let gv = g.r5.transpose() * rz_t(c5, &g.b);
                        let c6 = planar_angle(&k6, &gv).unwrap_or_else(|| Cs::of(theta_ref[5]));
                        let (l5, l6) = (set.lane(c5), set.lane(c6));
                        let rot = |c: Cs| {
                            super::chain::Iso::from_parts(
                                nalgebra::Translation3::identity(),
                                nalgebra::Rotation3::from_matrix_unchecked(mul_rz(
                                    &Matrix3::identity(),
                                    c,
                                )),
                            )
                        };
                        let t_target = super::chain::Iso::from_parts(
                            nalgebra::Translation3::from(target.position),
                            nalgebra::Rotation3::from_matrix_unchecked(*rt),
                        );
                        let l4 = t_target
                            * g.c6_inv
                            * rot(Cs { c: c6.c, s: -c6.s })
                            * g.c5_inv
                            * rot(Cs { c: c5.c, s: -c5.s })
                            * g.c4_inv;
                        let w_f1 = g
                            .c0_inv
                            .transform_point(&Point3::from(l4.translation.vector));
                        let u = g.ra.transpose() * (rz_t(c1, &w_f1.coords) - g.ta);
                        let (r23, th2, short) = arm_roots(g, &u, clamp);
                        if r23.n == 0 {
                            set.miss(short, "the wrist is outside the reach of the arm");
                            continue;
                        }
                        let v5 = g.r4 * rz(c5, &g.a6);
                        let wsin2 = v5.xy().norm_squared();
                        for k in 0..r23.n {
                            let phi = r23.cs[k];
                            let c2 = th2[k];
                            let c3 = Cs {
                                c: phi.c,
                                s: g.s2 * phi.s,
                            };
                            let r_f4 = mul_rz(&(r_l1 * g.ra), c2.add(phi)) * g.r23;
                            let m4 = r_f4.transpose() * l4.rotation.matrix();
                            let c4 = Cs {
                                c: m4[(0, 0)],
                                s: m4[(1, 0)],
                            };
                            let lane = [l1, set.lane(c2), set.lane(c3), set.lane(c4), l5, l6];
                            set.push(Raw {
                                lane,
                                config: Configuration {
                                    shoulder,
                                    elbow: self.elbow(phi, side),
                                    wrist: self.wrist(&v5),
                                },
                                singular: sing1
                                    || r23.sine < sing_tol
                                    || wsin2 < sing_tol * sing_tol,
                            });
                        }
                    }
                }
            }
        }
        set
    }

    /// Elbow flag of the planar root `φ` on the shoulder side `side` (see [`Elbow`]).
    fn elbow(&self, phi: Cs, side: f64) -> Elbow {
        let g = &self.g;
        let cr = cross2(&g.t2, &rz(phi, &g.v));
        let side_sign = if side >= 0.0 { 1.0 } else { -1.0 };
        if -cr * side_sign * g.up_sign >= 0.0 {
            Elbow::Up
        } else {
            Elbow::Down
        }
    }

    /// Wrist flag from axis 6 in the link-4 frame (see [`Wrist`]).
    fn wrist(&self, v5: &Vector3<f64>) -> Wrist {
        let z5 = self.g.r4.column(2);
        let triple = -v5.y * z5.x + v5.x * z5.y;
        if triple * self.g.wrist_sign >= 0.0 {
            Wrist::NoFlip
        } else {
            Wrist::Flip
        }
    }
}

/// The distinct joint rotations of the raw solutions, per lane: the atan2 of each (cos, sin), four at a time
/// (`wide`'s vector atan2, Agner Fog's vector class library algorithm: a few ulp, and several times faster than the
/// scalar library call).
fn angles(raw: &RawSet) -> [f64; LANES] {
    let mut out = [0.0; LANES];
    let k = raw.nl.div_ceil(4).min(LANES / 4);
    for c in 0..k {
        let r = 4 * c..4 * c + 4;
        let y = f64x4::from([
            raw.ls[r.start],
            raw.ls[r.start + 1],
            raw.ls[r.start + 2],
            raw.ls[r.start + 3],
        ]);
        let x = f64x4::from([
            raw.lc[r.start],
            raw.lc[r.start + 1],
            raw.lc[r.start + 2],
            raw.lc[r.start + 3],
        ]);
        out[r].copy_from_slice(&y.atan2(x).to_array());
    }
    out
}

/// Every combination of the per-joint turns.
pub(crate) fn push_combinations(turns: &[Vec<f64>; 6], info: SolutionInfo, out: &mut Solutions) {
    let mut idx = [0usize; 6];
    loop {
        let q: [f64; 6] = std::array::from_fn(|j| turns[j][idx[j]]);
        out.push(&q, info);
        let mut j = 0;
        loop {
            idx[j] += 1;
            if idx[j] < turns[j].len() {
                break;
            }
            idx[j] = 0;
            j += 1;
            if j == 6 {
                return;
            }
        }
    }
}
