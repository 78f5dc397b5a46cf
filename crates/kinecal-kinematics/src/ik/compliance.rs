//! The joint-compliance layer of a robot compiled once for the inverse kinematics: the effective joint values
//! `q_eff = q + cⱼ/gainⱼ · τⱼ(q)` of one configuration with their joint Jacobian `∂q_eff/∂q`, and the readings of
//! a given `q_eff` by Newton's method.
//!
//! The formulas are those of the layer's static gravity pass ([`crate::eval::effective_joints`]; Icli 2020,
//! eq. 3.37 and 3.51–3.56): `τⱼ = zⱼ · (Dⱼ × a)` with `a = −g`, `Dⱼ = Σₖ mₖ (cₖ − oⱼ)` over the masses joint j moves,
//! world frame, the same operations in the same order, so the effective values agree with it to rounding. The
//! joint derivatives are the closed forms of that pass for a joint's own element (Craig 2005's static
//! Newton–Euler recursion, differentiated): turning joint k upstream of joint j turns j's whole subtree rigidly,
//! which equals turning gravity the other way, `∂τⱼ/∂θₖ = −(wₖ × a) · (zⱼ × Dⱼ)`; joint k at or after joint j moves
//! the masses after k only, `∂τⱼ/∂θₖ = zⱼ · ((wₖ × Dₖ) × a)` (a prismatic k: `zⱼ · ((Mₖ wₖ) × a)`, Mₖ the mass it
//! moves), wₖ its axis; `∂θₖ/∂qₖ = gainₖ`.
//!
//! Why a second evaluator next to the general one: the inverse kinematics inverts the layer one configuration at
//! a time. Set up once per solver (no allocation per pose) and scalar, an evaluation is a fraction of the general
//! layer's per-call cost, and Newton's step with the analytic `∂q_eff/∂q` needs three evaluations where the
//! fixed-point iteration of [`invert_joint_errors`](super::invert_joint_errors) needs five or six. It applies to
//! the compliance terms alone (no backlash or periodic terms active) and up to [`MAX_JOINTS`] joints; the solver
//! uses the general layer otherwise.

use super::joint_errors::{Inversion, INVERSION_TOLERANCE, MAX_INVERSION_ITERATIONS};
use crate::eval::Lane;
use crate::robot::{Motion, Robot, Source};
use nalgebra::{Const, DimMin, SMatrix, SVector};
use wide::f64x4;

/// Most joints of the compiled layer (its scratch lives on the stack).
pub(crate) const MAX_JOINTS: usize = 8;

type V3 = [f64; 3];

#[inline(always)]
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn dot(a: V3, b: V3) -> f64 {
    a[0].fma(b[0], a[1].fma(b[1], a[2] * b[2]))
}

/// A rigid transform: rotation columns and origin.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Xf {
    r: [V3; 3],
    t: V3,
}

const IDENTITY: Xf = Xf {
    r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    t: [0.0; 3],
};

/// A joint's element (value `gain · q[joint] + offset`, see [`JointEl`]): a rotation about or a translation along
/// local axis `axis`.
#[derive(Clone, Copy, Debug)]
struct JointStep {
    joint: usize,
    rot: bool,
    axis: usize,
}

/// One segment of the pass: the constant elements before it fused into one transform (`None`: none), then a joint's
/// element or nothing, then the masses attached after it (`masses[attach.0..attach.1]`).
#[derive(Clone, Copy, Debug)]
struct Seg {
    pre: Option<Xf>,
    joint: Option<JointStep>,
    attach: (u32, u32),
}

/// Per joint: the mass moved by its element (inclusive), kg, its gain and offset, whether it rotates, and its position in
/// the element order (upstream test).
#[derive(Clone, Copy, Debug)]
struct JointEl {
    order: usize,
    mass_after: f64,
    gain: f64,
    offset: f64,
    rot: bool,
}

/// The compliance layer of one robot at fixed parameter values (see the module docs).
#[derive(Clone, Debug)]
pub(crate) struct ComplianceLayer {
    nj: usize,
    segs: Vec<Seg>,
    masses: Vec<(f64, V3)>,
    /// Upward acceleration `a = −g` (world frame).
    acc: V3,
    joints: Vec<JointEl>,
    /// The compliant joints and their `cⱼ / gainⱼ`.
    comp: Vec<(usize, f64)>,
}

/// One configuration's pass: per joint its axis w and the first moment D of the masses after its element about its
/// origin (world frame).
struct Record {
    w: [V3; MAX_JOINTS],
    d: [V3; MAX_JOINTS],
}

impl Record {
    fn new() -> Record {
        Record {
            w: [[0.0; 3]; MAX_JOINTS],
            d: [[0.0; 3]; MAX_JOINTS],
        }
    }
}

impl ComplianceLayer {
    /// The layer of `robot` at `values`, or `None` when this evaluator does not apply (no active compliance, active
    /// backlash or periodic terms, more than [`MAX_JOINTS`] joints, a joint without exactly one element before the
    /// tool, a zero gain on a compliant joint): the general layer handles those, and reports their errors.
    pub(crate) fn new(robot: &Robot, values: &[f64]) -> Option<ComplianceLayer> {
        let nj = robot.n_joints();
        let g = robot.gravity()?;
        let terms_active = robot
            .joint_terms()
            .is_some_and(|t| t.indices().any(|p| values.get(p).is_none_or(|v| *v != 0.0)));
        if nj == 0
            || nj > MAX_JOINTS
            || terms_active
            || values.len() != robot.parameters().len()
            || !robot.compliance_active(values, &[])
            || g.compliance.len() != nj
        {
            return None;
        }
        let elems = robot.elements();
        let ne = robot.tool_start().min(elems.len());
        // The masses, attached to the element after which they move: a link's to its last element, the payload to
        // the last element before the tool (as the general pass).
        let mut at: Vec<Vec<(f64, V3)>> = vec![Vec::new(); ne];
        for (l, m) in g.links.iter().enumerate() {
            if let (Some(m), Some(&end)) = (m, g.link_end.get(l)) {
                if end > 0 && end <= ne && m.mass != 0.0 {
                    at[end - 1].push((m.mass, m.com));
                }
            }
        }
        if let (Some(p), true) = (g.payload, ne > 0) {
            if p.mass != 0.0 {
                at[ne - 1].push((p.mass, p.com));
            }
        }
        let total: f64 = at.iter().flatten().map(|m| m.0).sum();
        let mut segs = Vec::with_capacity(nj + 2);
        let mut masses = Vec::new();
        let mut joints: Vec<Option<JointEl>> = vec![None; nj];
        let mut before = 0.0;
        // The constant elements since the last segment, fused.
        let mut pending: Option<Xf> = None;
        for (e, el) in elems[..ne].iter().enumerate() {
            let rot = el.motion == Motion::Rotation;
            let axis = el.axis as usize;
            let mut joint = None;
            match el.source {
                Source::Param(p) if values[p] == 0.0 => {}
                Source::Param(p) => {
                    let x = pending.get_or_insert(IDENTITY);
                    if rot {
                        let (s, c) = values[p].sin_cos();
                        rotate(&mut x.r, axis, c, s);
                    } else {
                        translate(&x.r, &mut x.t, axis, values[p]);
                    }
                }
                Source::Joint {
                    joint: j,
                    offset,
                    gain,
                } => {
                    if j >= nj || joints[j].is_some() {
                        return None;
                    }
                    joints[j] = Some(JointEl {
                        order: e,
                        mass_after: total - before,
                        gain: values[gain],
                        offset: values[offset],
                        rot,
                    });
                    joint = Some(JointStep {
                        joint: j,
                        rot,
                        axis,
                    });
                }
            }
            let a0 = masses.len() as u32;
            for &m in &at[e] {
                before += m.0;
                masses.push(m);
            }
            let attach = (a0, masses.len() as u32);
            if joint.is_some() || attach.0 != attach.1 {
                segs.push(Seg {
                    pre: pending.take(),
                    joint,
                    attach,
                });
            }
        }
        let joints: Vec<JointEl> = joints.into_iter().collect::<Option<_>>()?;
        let mut comp = Vec::new();
        for (j, c) in g.compliance.iter().enumerate() {
            if let Some(&p) = c.as_ref() {
                let c = *values.get(p)?;
                if c != 0.0 {
                    if joints[j].gain == 0.0 || !joints[j].rot {
                        return None;
                    }
                    comp.push((j, c / joints[j].gain));
                }
            }
        }
        let gv = g.gravity;
        Some(ComplianceLayer {
            nj,
            segs,
            masses,
            acc: [-gv[0], -gv[1], -gv[2]],
            joints,
            comp,
        })
    }

    /// The forward pass at readings `q` (one configuration) into `p`.
    #[inline]
    fn pass(&self, q: &[f64], p: &mut Record) {
        // Every joint's sine and cosine at once, four lanes at a time (the kernels' vector sin/cos, within a few
        // ulps of the library's): six scalar calls were more than half of the pass.
        let mut th = [0.0; MAX_JOINTS];
        for (j, je) in self.joints.iter().enumerate() {
            th[j] = je.gain.fma(q[j], je.offset);
        }
        let mut trig = [(0.0, 0.0); MAX_JOINTS];
        for (lanes, out) in th
            .chunks_exact(4)
            .zip(trig.chunks_exact_mut(4))
            .take(self.nj.div_ceil(4))
        {
            let (s, c) = Lane::sin_cos(f64x4::from([lanes[0], lanes[1], lanes[2], lanes[3]]));
            for ((o, s), c) in out.iter_mut().zip(s.to_array()).zip(c.to_array()) {
                *o = (s, c);
            }
        }
        let mut r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut t = [0.0; 3];
        let mut m1 = [0.0; 3];
        let mut rec = [[0.0; 9]; MAX_JOINTS];
        for seg in &self.segs {
            if let Some(x) = &seg.pre {
                compose(&mut r, &mut t, x);
            }
            if let Some(js) = seg.joint {
                let j = js.joint;
                if js.rot {
                    let (s, c) = trig[j];
                    rotate(&mut r, js.axis, c, s);
                } else {
                    translate(&r, &mut t, js.axis, th[j]);
                }
                let w = r[js.axis];
                rec[j] = [w[0], w[1], w[2], t[0], t[1], t[2], m1[0], m1[1], m1[2]];
            }
            for &(mass, com) in &self.masses[seg.attach.0 as usize..seg.attach.1 as usize] {
                let mut c = t;
                for (k, col) in r.iter().enumerate() {
                    let ck = com[k];
                    c = [
                        ck.fma(col[0], c[0]),
                        ck.fma(col[1], c[1]),
                        ck.fma(col[2], c[2]),
                    ];
                }
                m1 = [
                    mass.fma(c[0], m1[0]),
                    mass.fma(c[1], m1[1]),
                    mass.fma(c[2], m1[2]),
                ];
            }
        }
        // The first moment after each joint's element about its origin, `S − S_before − M_after · o`.
        for (j, je) in self.joints.iter().enumerate() {
            let (r, ma) = (&rec[j], je.mass_after);
            p.w[j] = [r[0], r[1], r[2]];
            p.d[j] = [
                m1[0] - r[6] - ma * r[3],
                m1[1] - r[7] - ma * r[4],
                m1[2] - r[8] - ma * r[5],
            ];
        }
    }

    /// The effective joint values at the pass `p` of readings `q` into `eff`.
    #[inline]
    fn effective_of(&self, p: &Record, q: &[f64], eff: &mut [f64]) {
        eff.copy_from_slice(q);
        for &(j, coef) in &self.comp {
            eff[j] += coef * dot(p.w[j], cross(p.d[j], self.acc));
        }
    }

    /// The effective joint values of one configuration of readings `q` (length J) into `eff` (length J).
    pub(crate) fn effective(&self, q: &[f64], eff: &mut [f64]) {
        let mut p = Record::new();
        self.pass(q, &mut p);
        self.effective_of(&p, q, eff);
    }

    /// `∂q_eff/∂q` (J × J, `out[j][k] = ∂q_eff,j/∂q_k`) at the pass `p`.
    fn jacobian_of(&self, p: &Record, out: &mut [[f64; MAX_JOINTS]; MAX_JOINTS]) {
        let nj = self.nj;
        for (j, row) in out.iter_mut().enumerate().take(nj) {
            row[..nj].fill(0.0);
            row[j] = 1.0;
        }
        // Per joint k: (w × a) for the joints downstream of k, the derivative vector for the others.
        let mut up = [[0.0; 3]; MAX_JOINTS];
        let mut down = [[0.0; 3]; MAX_JOINTS];
        for (k, je) in self.joints.iter().enumerate() {
            let w = p.w[k];
            up[k] = cross(w, self.acc);
            down[k] = if je.rot {
                cross(cross(w, p.d[k]), self.acc)
            } else {
                let ma = je.mass_after;
                [ma * up[k][0], ma * up[k][1], ma * up[k][2]]
            };
        }
        for &(j, coef) in &self.comp {
            let z = p.w[j];
            let u = cross(z, p.d[j]);
            let oj = self.joints[j].order;
            let row = &mut out[j];
            for (k, je) in self.joints.iter().enumerate() {
                let dtau = if je.order >= oj {
                    dot(down[k], z)
                } else if je.rot {
                    // upstream (a translation upstream moves nothing relative to gravity)
                    -dot(up[k], u)
                } else {
                    0.0
                };
                row[k] = (coef * je.gain).fma(dtau, row[k]);
            }
        }
    }

    /// The effective values of `q` (into `eff`) and their Jacobian `∂q_eff/∂q` (into `jac`, row-major J × J).
    #[cfg(test)]
    pub(crate) fn effective_with_jacobian(&self, q: &[f64], eff: &mut [f64], jac: &mut [f64]) {
        let mut p = Record::new();
        self.pass(q, &mut p);
        self.effective_of(&p, q, eff);
        let mut m = [[0.0; MAX_JOINTS]; MAX_JOINTS];
        self.jacobian_of(&p, &mut m);
        let nj = self.nj;
        for j in 0..nj {
            jac[j * nj..(j + 1) * nj].copy_from_slice(&m[j][..nj]);
        }
    }

    /// The readings `q` of one configuration whose effective values are `q_eff` (lengths J), by Newton's method
    /// from `q = q_eff`; on return `eff` holds the effective values at `q`. The stopping rule and the report are
    /// those of [`invert_joint_errors`](super::invert_joint_errors): converged when every joint is within
    /// [`INVERSION_TOLERANCE`] (or 8 ulps of the value), stopped when the error stops decreasing (NaN included) or
    /// after [`MAX_INVERSION_ITERATIONS`] evaluations, `q` then holding the last iterate. A singular `∂q_eff/∂q`
    /// takes the fixed-point step instead.
    pub(crate) fn invert(&self, q_eff: &[f64], q: &mut [f64], eff: &mut [f64]) -> Inversion {
        let nj = self.nj;
        q.copy_from_slice(q_eff);
        let mut report = Inversion {
            iterations: 0,
            residual: f64::INFINITY,
            joint: 1,
            converged: false,
        };
        let mut jac = [[0.0; MAX_JOINTS]; MAX_JOINTS];
        let mut r = [0.0; MAX_JOINTS];
        let mut p = Record::new();
        for it in 1..=MAX_INVERSION_ITERATIONS {
            self.pass(q, &mut p);
            self.effective_of(&p, q, eff);
            let (mut worst, mut at, mut met) = (0.0f64, 0, true);
            for j in 0..nj {
                let d = (eff[j] - q_eff[j]).abs();
                met &= d <= INVERSION_TOLERANCE.max(8.0 * f64::EPSILON * q_eff[j].abs());
                // NaN counts as the worst
                if d > worst || d.is_nan() {
                    worst = d;
                    at = j;
                }
            }
            let previous = report.residual;
            report = Inversion {
                iterations: it,
                residual: worst,
                joint: at + 1,
                converged: met,
            };
            if met || worst >= previous || worst.is_nan() || it == MAX_INVERSION_ITERATIONS {
                break;
            }
            for j in 0..nj {
                r[j] = eff[j] - q_eff[j];
            }
            self.jacobian_of(&p, &mut jac);
            if !newton_step(nj, &jac, &mut r) {
                for j in 0..nj {
                    r[j] = eff[j] - q_eff[j];
                }
            }
            for j in 0..nj {
                q[j] -= r[j];
            }
        }
        report
    }
}

/// Rotate the frame columns `r` about local axis `a` (post-multiplication), as the kernels do.
#[inline(always)]
fn rotate(r: &mut [[f64; 3]; 3], a: usize, c: f64, s: f64) {
    let (u, w) = match a {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let (x, y) = (r[u], r[w]);
    let ns = -s;
    r[u] = [
        c.fma(x[0], s * y[0]),
        c.fma(x[1], s * y[1]),
        c.fma(x[2], s * y[2]),
    ];
    r[w] = [
        c.fma(y[0], ns * x[0]),
        c.fma(y[1], ns * x[1]),
        c.fma(y[2], ns * x[2]),
    ];
}

/// Post-multiply the frame (columns `r`, origin `t`) by the transform `x`.
#[inline(always)]
fn compose(r: &mut [V3; 3], t: &mut V3, x: &Xf) {
    let f = *r;
    let mul = |v: V3| -> V3 {
        let mut o = [0.0; 3];
        for (i, oi) in o.iter_mut().enumerate() {
            *oi = v[0].fma(f[0][i], v[1].fma(f[1][i], v[2] * f[2][i]));
        }
        o
    };
    let d = mul(x.t);
    *t = [t[0] + d[0], t[1] + d[1], t[2] + d[2]];
    *r = [mul(x.r[0]), mul(x.r[1]), mul(x.r[2])];
}

/// Translate the origin `t` along local axis `a` of the frame columns `r`.
#[inline(always)]
fn translate(r: &[[f64; 3]; 3], t: &mut V3, a: usize, v: f64) {
    let col = r[a];
    *t = [
        v.fma(col[0], t[0]),
        v.fma(col[1], t[1]),
        v.fma(col[2], t[2]),
    ];
}

/// Solve `jac · x = r` in place (J × J); false if singular or not finite. `jac = I + E` with E the layer's part,
/// small for industrial compliances (‖E‖∞ ≈ 6e-3 on the KR6 with Icli's values): then by the Neumann iteration
/// `x ← r − E x`, stopped at a relative change of 1e-10 (an inexact Newton step whose error is far below the
/// quadratic term; 3 to 5 products of ~30 multiply-adds, where a 6 × 6 LU took 150–200 ns here); otherwise
/// (‖E‖∞ ≥ ½) by nalgebra's LU.
fn newton_step(
    nj: usize,
    jac: &[[f64; MAX_JOINTS]; MAX_JOINTS],
    r: &mut [f64; MAX_JOINTS],
) -> bool {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match nj {
                $($n => solve_fixed::<$n>(jac, r),)*
                _ => false,
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8)
}

/// [`newton_step`] for N joints.
fn solve_fixed<const N: usize>(
    jac: &[[f64; MAX_JOINTS]; MAX_JOINTS],
    r: &mut [f64; MAX_JOINTS],
) -> bool
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let e = SMatrix::<f64, N, N>::from_fn(|i, k| if i == k { jac[i][k] - 1.0 } else { jac[i][k] });
    let b = SVector::<f64, N>::from_fn(|i, _| r[i]);
    let norm = (0..N).map(|i| e.row(i).abs().sum()).fold(0.0, f64::max);
    let x = if norm < 0.5 {
        let mut x = b;
        for _ in 0..60 {
            let y = b - e * x;
            let change = (y - x).amax();
            x = y;
            if change <= 1e-10 * x.amax() {
                break;
            }
        }
        x
    } else if norm.is_finite() {
        match (e + SMatrix::<f64, N, N>::identity()).lu().solve(&b) {
            Some(x) => x,
            None => return false,
        }
    } else {
        return false;
    };
    r[..N].copy_from_slice(x.as_slice());
    x.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests;
