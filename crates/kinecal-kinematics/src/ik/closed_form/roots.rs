//! The root equations of the closed forms: `P cos θ + Q sin θ = R` without inverse trigonometric functions, for
//! joint 1 (the shoulder point), joints 2–3 (the planar arm) and joint 5 (the wrist), and the rotations about z they
//! are written with.

use crate::ik::structure::Geometry;
use nalgebra::{Matrix3, Vector3};

/// `(cos θ, sin θ)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Cs {
    pub(super) c: f64,
    pub(super) s: f64,
}

impl Cs {
    /// The angle sum `a + b`.
    #[inline]
    pub(super) fn add(self, b: Cs) -> Cs {
        Cs {
            c: self.c * b.c - self.s * b.s,
            s: self.s * b.c + self.c * b.s,
        }
    }
    pub(super) fn of(t: f64) -> Cs {
        let (s, c) = t.sin_cos();
        Cs { c, s }
    }
    /// The angle of the (unnormalised) direction (c, s); `None` for a zero vector.
    #[inline]
    pub(super) fn from_xy(c: f64, s: f64) -> Option<Cs> {
        let h2 = c * c + s * s;
        (h2 > 0.0).then(|| {
            let k = 1.0 / h2.sqrt();
            Cs { c: c * k, s: s * k }
        })
    }
}

/// `Rz(θ)·v`.
#[inline]
pub(super) fn rz(a: Cs, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.c * v.x - a.s * v.y, a.s * v.x + a.c * v.y, v.z)
}

/// `Rz(−θ)·v`.
#[inline]
pub(super) fn rz_t(a: Cs, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.c * v.x + a.s * v.y, a.c * v.y - a.s * v.x, v.z)
}

/// `M·Rz(θ)`.
#[inline]
pub(super) fn mul_rz(m: &Matrix3<f64>, a: Cs) -> Matrix3<f64> {
    let c0 = m.column(0) * a.c + m.column(1) * a.s;
    let c1 = m.column(1) * a.c - m.column(0) * a.s;
    Matrix3::from_columns(&[c0, c1, m.column(2).into_owned()])
}

#[inline]
pub(super) fn cross2(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

#[inline]
pub(super) fn dot2(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.x * b.x + a.y * b.y
}

/// The rotation about z taking the xy part of `from` to that of `to`; `None` if `from` has none.
#[inline]
pub(super) fn planar_angle(from: &Vector3<f64>, to: &Vector3<f64>) -> Option<Cs> {
    if from.xy().norm_squared() < 1e-24 * from.norm_squared().max(1e-300) {
        None
    } else {
        Cs::from_xy(dot2(from, to), cross2(from, to))
    }
}

/// Roots of `P cos θ + Q sin θ = R`.
pub(super) struct Roots {
    pub(super) n: usize,
    pub(super) cs: [Cs; 2],
    /// sin α (α: half the angle between the roots): 0 at a double root.
    pub(super) sine: f64,
    /// By how much |R| exceeds the amplitude when there is no root (0 otherwise), in the equation's units.
    pub(super) short: f64,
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
pub(super) fn harmonic(p: f64, q: f64, r: f64, clamp: bool, clamp_abs: f64) -> Roots {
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
    let inv = 1.0 / rho;
    let mut x = r * inv;
    if x.abs() > 1.0 {
        let beyond = x.abs() > 1.0 + if clamp { CLAMP } else { SLACK };
        if beyond && !(clamp && r.abs() - rho <= clamp_abs) {
            return none();
        }
        x = x.signum();
    }
    let (cp, sp) = (p * inv, q * inv);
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

/// Joint-1 roots for the shoulder point `x_f1` (joint-1 frame), or a free joint 1 at the reference.
pub(super) fn shoulder_roots(g: &Geometry, x: &Vector3<f64>, ref1: f64, clamp: bool) -> Roots {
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
pub(super) fn arm_roots(g: &Geometry, u: &Vector3<f64>, clamp: bool) -> (Roots, [Cs; 2], f64) {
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
pub(super) fn wrist_roots(g: &Geometry, mz: f64, clamp: bool) -> Roots {
    let (b, a) = (&g.b, &g.a6);
    harmonic(
        b.x * a.x + b.y * a.y,
        b.y * a.x - b.x * a.y,
        mz - b.z * a.z,
        clamp,
        0.0,
    )
}
