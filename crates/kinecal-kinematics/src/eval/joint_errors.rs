//! The joint-error layer: effective joint value = gain · reading + offset + Σ terms, evaluated ahead of the geometric
//! kernels and fed to them through the chain rule. The terms: joint compliance under gravity, δθⱼ = cⱼ τⱼ
//! (Icli 2020, eq. 3.37), with τ from a static Newton–Euler pass (Craig 2005; Icli 2020 eq. 3.51–3.56), here; and
//! backlash δθⱼ = bⱼ dⱼ and periodic errors δθⱼ = Σₕ sⱼₕ sin(h qⱼ) + cⱼₕ cos(h qⱼ), which need no masses
//! (`joint_terms.rs`; the approach directions dⱼ in `directions.rs`).
//!
//! # The static Newton–Euler pass, in the world frame
//! With every velocity and acceleration zero and the base accelerated by `a = −g` (g the gravity vector, world
//! frame), the backward recursion reduces to `τⱼ = zⱼ · (Dⱼ × a)`, `Dⱼ = Σₖ mₖ (cₖ − oⱼ)` over the masses moved by
//! joint j (its own link's, every later link's, the payload's), `zⱼ` the joint axis and `oⱼ` a point on it, world
//! frame: the torque the joint holds. τ is evaluated at the configuration without the compliance deflections: the
//! model is linear in c, as in the thesis. The torque at the deflected configuration would differ by a relative
//! c·∂τ/∂θ, of second order (≈ 3e-3 at the KR6 wrist with Icli's values, i.e. a deflection change of ~1e-5 rad).
//!
//! # Jacobian (exact, including the coupling of c with the geometry)
//! For a parameter p of element e, `∂P/∂p = K_p + Σⱼ colⱼ cⱼ ∂τⱼ/∂p`, `K_p` the geometric kernel's column at the
//! effective joints and `colⱼ` the motion per radian of joint j's element; `∂P/∂cⱼ = colⱼ τⱼ`. The torque
//! derivatives are closed form: an element upstream of joint j turns the joint's whole subtree rigidly, which equals
//! turning gravity the other way, `∂τⱼ = −zⱼ·(Dⱼ × (w × a))` for a rotation about w (0 for a translation); an element
//! downstream moves only the masses after it, `∂τⱼ = zⱼ·((w × Cₑ) × a)` with `Cₑ = Σ mₖ (cₖ − oₑ)` (rotation) or
//! `zⱼ·((Mₑ w) × a)` (translation, Mₑ the mass after it). Tool-frame parameters do not move the payload (it is given
//! in the flange frame).

use super::batch::{identification_jacobian_batch, joint_jacobian_batch};
use super::joint_terms::Terms;
use super::joints::check_joints;
use super::program::Program;
use super::JacobianKind;
use crate::error::{check_len, invalid, invalid_field, Result};
use crate::robot::{GravityModel, Motion, Robot, Source};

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
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline(always)]
fn axpy(s: f64, x: V3, y: V3) -> V3 {
    [y[0] + s * x[0], y[1] + s * x[1], y[2] + s * x[2]]
}

/// What a Jacobian column differentiates, for the joint-error layer.
#[derive(Clone, Copy)]
enum Col {
    /// A parameter the chain does not depend on (outside the span of the gravity pass).
    Other,
    /// The value of element `elem`; `gain_of`: the element's gain parameter (factor: the joint reading).
    Elem { elem: usize, gain_of: Option<usize> },
    /// The compliance of joint `j`.
    Compliance(usize),
}

/// The gravity pass of one robot at fixed parameter values: scratch space and the column plan.
struct Pass<'a> {
    robot: &'a Robot,
    g: &'a GravityModel,
    values: &'a [f64],
    /// Upward acceleration `a = −g` (world frame).
    acc: V3,
    /// Per element before the tool: rotation (world ← element frame, columns are the axes) and origin.
    rot: Vec<[V3; 3]>,
    org: Vec<V3>,
    /// Per element: mass attached after it (kg) and its first moment (kg·m, world frame), then suffix sums.
    m: Vec<f64>,
    s: Vec<V3>,
    cols: Vec<Col>,
    /// Per element: `Some((sin, cos))` of a constant rotation, `Some((value, 0))` of a constant translation (they do
    /// not change between configurations); `None` for a joint element.
    consts: Vec<Option<(f64, f64)>>,
}

impl<'a> Pass<'a> {
    fn new(robot: &'a Robot, values: &'a [f64], columns: &[usize]) -> Result<Pass<'a>> {
        let g = robot
            .gravity()
            .ok_or_else(|| invalid("the robot has no gravity model"))?;
        if values.len() != robot.parameters().len() {
            return Err(crate::error::shape(
                "values",
                format!("length {} (one per parameter)", robot.parameters().len()),
                values.len().to_string(),
            ));
        }
        for (j, c) in g.compliance.iter().enumerate() {
            if c.is_some() {
                let e = robot.elements()[g.joint_elem[j]];
                if let Source::Joint { gain, .. } = e.source {
                    if values[gain] == 0.0 {
                        return Err(invalid_field(
                            robot.parameters()[gain].name.clone(),
                            "a joint with a compliance term needs a non-zero gain",
                        ));
                    }
                }
            }
        }
        let ne = robot.tool_start();
        let mut cols = vec![Col::Other; columns.len()];
        for (k, &p) in columns.iter().enumerate() {
            if let Some(j) = g.compliance.iter().position(|c| *c == Some(p)) {
                cols[k] = Col::Compliance(j);
                continue;
            }
            for (e, el) in robot.elements()[..ne].iter().enumerate() {
                match el.source {
                    Source::Param(q) if q == p => {
                        cols[k] = Col::Elem {
                            elem: e,
                            gain_of: None,
                        }
                    }
                    Source::Joint { joint, offset, .. } if offset == p => {
                        let _ = joint;
                        cols[k] = Col::Elem {
                            elem: e,
                            gain_of: None,
                        }
                    }
                    Source::Joint { joint, gain, .. } if gain == p => {
                        cols[k] = Col::Elem {
                            elem: e,
                            gain_of: Some(joint),
                        }
                    }
                    _ => {}
                }
            }
        }
        let gv = g.gravity;
        let consts = robot.elements()[..ne]
            .iter()
            .map(|el| match (el.source, el.motion) {
                (Source::Param(p), Motion::Rotation) => Some(values[p].sin_cos()),
                (Source::Param(p), Motion::Translation) => Some((values[p], 0.0)),
                _ => None,
            })
            .collect();
        Ok(Pass {
            consts,
            robot,
            g,
            values,
            acc: [-gv[0], -gv[1], -gv[2]],
            rot: vec![[[0.0; 3]; 3]; ne],
            org: vec![[0.0; 3]; ne],
            m: vec![0.0; ne + 1],
            s: vec![[0.0; 3]; ne + 1],
            cols,
        })
    }

    /// Value of element `e` at joints `q`.
    #[inline]
    fn value(&self, e: usize, q: &[f64]) -> f64 {
        match self.robot.elements()[e].source {
            Source::Param(p) => self.values[p],
            Source::Joint {
                joint,
                offset,
                gain,
            } => self.values[gain] * q[joint] + self.values[offset],
        }
    }

    /// The forward pass and the mass suffix sums at joints `q`.
    fn forward(&mut self, q: &[f64]) {
        let ne = self.rot.len();
        let mut r: [V3; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut t: V3 = [0.0; 3];
        for e in 0..ne {
            let el = self.robot.elements()[e];
            let a = el.axis as usize;
            let (v, sc) = match self.consts[e] {
                Some(k) => (k.0, k),
                None => {
                    let v = self.value(e, q);
                    (
                        v,
                        if el.motion == Motion::Rotation {
                            v.sin_cos()
                        } else {
                            (v, 0.0)
                        },
                    )
                }
            };
            match el.motion {
                Motion::Rotation => {
                    let (s, c) = sc;
                    let (b, d) = ((a + 1) % 3, (a + 2) % 3);
                    let (rb, rd) = (r[b], r[d]);
                    for k in 0..3 {
                        r[b][k] = c * rb[k] + s * rd[k];
                        r[d][k] = c * rd[k] - s * rb[k];
                    }
                }
                Motion::Translation => t = axpy(v, r[a], t),
            }
            self.rot[e] = r;
            self.org[e] = t;
        }
        self.m.iter_mut().for_each(|v| *v = 0.0);
        self.s.iter_mut().for_each(|v| *v = [0.0; 3]);
        let mut attach = |e: usize, mass: f64, com: V3, rot: &[V3; 3], org: &[V3]| {
            if mass == 0.0 {
                return;
            }
            let mut c = org[e];
            for k in 0..3 {
                c = axpy(com[k], rot[k], c);
            }
            self.m[e] += mass;
            self.s[e] = axpy(mass, c, self.s[e]);
        };
        for (l, m) in self.g.links.iter().enumerate() {
            if let (Some(m), end) = (m, self.g.link_end[l]) {
                if end > 0 {
                    attach(end - 1, m.mass, m.com, &self.rot[end - 1], &self.org);
                }
            }
        }
        if let (Some(p), true) = (self.g.payload, ne > 0) {
            attach(ne - 1, p.mass, p.com, &self.rot[ne - 1], &self.org);
        }
        for e in (0..ne).rev() {
            self.m[e] += self.m[e + 1];
            self.s[e] = axpy(1.0, self.s[e + 1], self.s[e]);
        }
    }

    /// Axis (world) of element `e`.
    #[inline]
    fn axis(&self, e: usize) -> V3 {
        self.rot[e][self.robot.elements()[e].axis as usize]
    }

    /// First mass moment about the point `o` of everything after element `e` (inclusive).
    #[inline]
    fn moment(&self, e: usize, o: V3) -> V3 {
        axpy(-self.m[e], o, self.s[e])
    }

    /// Holding torque of joint j (after [`Pass::forward`]).
    fn torque(&self, j: usize) -> f64 {
        let e = self.g.joint_elem[j];
        let z = self.axis(e);
        dot(z, cross(self.moment(e, self.org[e]), self.acc))
    }

    /// Compliance deflection δθⱼ of joint j (0 without a compliance term), after [`Pass::forward`].
    fn deflection(&self, j: usize) -> f64 {
        match self.g.compliance[j] {
            Some(p) => self.values[p] * self.torque(j),
            None => 0.0,
        }
    }

    fn gain(&self, j: usize) -> f64 {
        match self.robot.elements()[self.g.joint_elem[j]].source {
            Source::Joint { gain, .. } => self.values[gain],
            Source::Param(_) => 1.0,
        }
    }
}

/// The effective joint readings of a robot with joint-error terms: `q_eff` such that `gain·q_eff + offset` is
/// `gain·q + offset + δθ(q, d)` for every joint, so that the geometric kernels evaluate the model with its joint
/// errors (compliance, backlash, periodic terms). `q`, `directions` (the approach directions d, −1/0/+1, see
/// [`approach_directions`](super::approach_directions)) and `q_eff` are row-major `n × J`; a robot whose terms are
/// all zero copies `q`. `directions` may be `None` unless some backlash `jN.b` is non-zero.
///
/// # Errors
/// Shape and finiteness errors naming `joints`, `directions` or `q_eff`;
/// [`KinematicsError::InvalidField`](crate::KinematicsError) naming `directions` when a non-zero backlash has none or
/// a direction is not −1, 0 or +1, or `jN.gain` for a zero gain on a joint with joint-error terms.
pub fn effective_joints(
    robot: &Robot,
    values: &[f64],
    q: &[f64],
    directions: Option<&[f64]>,
    q_eff: &mut [f64],
) -> Result<()> {
    let nj = robot.n_joints();
    let n = check_joints(q, nj)?;
    check_len("q_eff", q_eff.len(), q.len(), || {
        format!("length {n} × {nj}")
    })?;
    let terms = Terms::new(robot, values, &[], n, directions)?;
    q_eff.copy_from_slice(q);
    if !robot.joint_errors_active(values, &[]) {
        return Ok(());
    }
    let mut pass = if robot.compliance_active(values, &[]) {
        Some(Pass::new(robot, values, &[])?)
    } else {
        None
    };
    let mut delta = vec![0.0; nj];
    for (i, (qi, qo)) in q
        .chunks_exact(nj)
        .zip(q_eff.chunks_exact_mut(nj))
        .enumerate()
    {
        if let Some(t) = &terms {
            t.deflections(i, qi, &mut delta);
            for (j, v) in qo.iter_mut().enumerate() {
                *v += delta[j] / t.gains[j];
            }
        }
        if let Some(pass) = &mut pass {
            pass.forward(qi);
            for (j, v) in qo.iter_mut().enumerate() {
                *v += pass.deflection(j) / pass.gain(j);
            }
        }
    }
    Ok(())
}

/// Static gravity torques (N·m): for `n` configurations (`q`, row-major `n × J`), the torque each revolute joint
/// holds against gravity (link masses and the robot's payload), row-major `n × J` (0 for prismatic joints).
///
/// # Errors
/// As [`effective_joints`]; [`KinematicsError::InvalidModel`](crate::KinematicsError) for a robot without gravity
/// model.
pub fn joint_torques(robot: &Robot, values: &[f64], q: &[f64]) -> Result<Vec<f64>> {
    let nj = robot.n_joints();
    let n = check_joints(q, nj)?;
    let mut pass = Pass::new(robot, values, &[])?;
    let mut out = vec![0.0; n * nj];
    for (qi, o) in q.chunks_exact(nj).zip(out.chunks_exact_mut(nj)) {
        pass.forward(qi);
        for (j, v) in o.iter_mut().enumerate() {
            if robot.joint_types()[j] == crate::JointType::Revolute {
                *v = pass.torque(j);
            }
        }
    }
    Ok(out)
}

/// The batch identification Jacobian of a robot with joint-error terms, in the layout of
/// [`identification_jacobian_batch`] (row-major `(rows·n) × m`, rows `[dp; dω]` in the world frame, columns the
/// parameter indices `columns`), and the end frames into `poses`.
///
/// `program` must be compiled from `robot` at `values` for `Span::default()` with the same `columns`; `q` are the
/// joint readings (not the effective ones), `directions` their approach directions (`n × J`, −1/0/+1; needed when a
/// backlash is non-zero or among `columns`). Exact: the compliance, backlash and periodic columns, the gain columns
/// of joints with terms and the coupling of the compliance terms with every geometric parameter that moves the
/// masses or turns gravity relative to the joint axes (the module documentation gives the formulas).
///
/// # Errors
/// As [`identification_jacobian_batch`] and [`effective_joints`].
#[allow(clippy::too_many_arguments)]
pub fn joint_error_jacobian_batch(
    program: &Program,
    robot: &Robot,
    values: &[f64],
    columns: &[usize],
    q: &[f64],
    directions: Option<&[f64]>,
    kind: JacobianKind,
    jac: &mut [f64],
    poses: Option<&mut [f64]>,
) -> Result<()> {
    let nj = robot.n_joints();
    let n = check_joints(q, nj)?;
    let terms = Terms::new(robot, values, columns, n, directions)?;
    if !robot.joint_errors_active(values, columns) {
        return identification_jacobian_batch(program, q, kind, jac, poses);
    }
    if program.n_cols != columns.len() || program.n_joints != nj {
        return Err(invalid(
            "joint_error_jacobian_batch: the program was not compiled for these columns",
        ));
    }
    let m = columns.len();
    let rows = kind.rows();
    // Backlash and periodic terms: their deflections per configuration (`n × J`), added to the effective joints.
    let mut q_eff = q.to_vec();
    let mut delta = Vec::new();
    if let Some(t) = &terms {
        delta = vec![0.0; n * nj];
        for i in 0..n {
            let d = &mut delta[i * nj..(i + 1) * nj];
            t.deflections(i, &q[i * nj..(i + 1) * nj], d);
            for j in 0..nj {
                q_eff[i * nj + j] += d[j] / t.gains[j];
            }
        }
    }
    if !robot.compliance_active(values, columns) {
        identification_jacobian_batch(program, &q_eff, kind, jac, poses)?;
        let mut jq = vec![0.0; 6 * nj * n];
        joint_jacobian_batch(program, &q_eff, &mut jq)?;
        if let Some(t) = &terms {
            term_columns(robot, t, columns, q, &delta, &jq, rows, jac);
        }
        return Ok(());
    }
    let mut pass = Pass::new(robot, values, columns)?;
    // The compliant joints, by their index t among them.
    let comp: Vec<usize> = (0..nj)
        .filter(|&j| pass.g.compliance[j].is_some())
        .collect();
    let nc = comp.len();
    let mut tix = vec![usize::MAX; nj];
    for (t, &j) in comp.iter().enumerate() {
        tix[j] = t;
    }
    let gains: Vec<f64> = comp.iter().map(|&j| pass.gain(j)).collect();
    let cvals: Vec<f64> = comp
        .iter()
        .map(|&j| pass.g.compliance[j].map_or(0.0, |p| values[p]))
        .collect();
    let ejs: Vec<usize> = comp.iter().map(|&j| pass.g.joint_elem[j]).collect();
    // Pass 1: torques and effective joints.
    let mut tau = vec![0.0; n * nc];
    for i in 0..n {
        pass.forward(&q[i * nj..(i + 1) * nj]);
        for (t, &j) in comp.iter().enumerate() {
            let tj = pass.torque(j);
            tau[i * nc + t] = tj;
            q_eff[i * nj + j] += cvals[t] * tj / gains[t];
        }
    }
    identification_jacobian_batch(program, &q_eff, kind, jac, poses)?;
    let mut jq = vec![0.0; 6 * nj * n];
    joint_jacobian_batch(program, &q_eff, &mut jq)?;
    // Pass 2, per configuration: the torque derivatives and the chain rule. colₜ is the motion per unit value of the
    // compliant joint's element (the joint Jacobian divided by the gain); bₜ = cₜ colₜ.
    let mut colv = vec![0.0; rows * nc];
    let mut bv = vec![0.0; rows * nc];
    let mut z = vec![[0.0; 3]; nc];
    let mut u = vec![[0.0; 3]; nc];
    let mut dt = vec![0.0; nc];
    for i in 0..n {
        let qi = &q[i * nj..(i + 1) * nj];
        pass.forward(qi);
        for (t, &j) in comp.iter().enumerate() {
            let e = ejs[t];
            z[t] = pass.axis(e);
            u[t] = cross(z[t], pass.moment(e, pass.org[e]));
            for r in 0..rows {
                let c = jq[6 * nj * i + r * nj + j] / gains[t];
                colv[r * nc + t] = c;
                bv[r * nc + t] = cvals[t] * c;
            }
        }
        let out = &mut jac[rows * i * m..rows * (i + 1) * m];
        for (k, c) in pass.cols.iter().enumerate() {
            match *c {
                Col::Compliance(j) => {
                    let t = tix[j];
                    for r in 0..rows {
                        out[r * m + k] = colv[r * nc + t] * tau[i * nc + t];
                    }
                }
                Col::Elem { elem, gain_of } => {
                    let f = gain_of.map_or(1.0, |jg| qi[jg]);
                    let w = pass.axis(elem);
                    // Upstream of a joint: turning gravity the other way; downstream: moving the masses after it.
                    let (up, down) = if robot.elements()[elem].motion == Motion::Rotation {
                        let c = pass.moment(elem, pass.org[elem]);
                        (cross(w, pass.acc), cross(cross(w, c), pass.acc))
                    } else {
                        let mw = [
                            pass.m[elem] * w[0],
                            pass.m[elem] * w[1],
                            pass.m[elem] * w[2],
                        ];
                        ([0.0; 3], cross(mw, pass.acc))
                    };
                    for t in 0..nc {
                        dt[t] = f * if elem < ejs[t] {
                            -dot(up, u[t])
                        } else {
                            dot(down, z[t])
                        };
                    }
                    let tg = gain_of.map_or(usize::MAX, |jg| tix[jg]);
                    for r in 0..rows {
                        let mut v = 0.0;
                        for t in 0..nc {
                            v += bv[r * nc + t] * dt[t];
                        }
                        if tg != usize::MAX {
                            // The kernel's gain column is colₜ·q_eff; the reading is q.
                            v -= bv[r * nc + tg] * tau[i * nc + tg] / gains[tg];
                        }
                        out[r * m + k] += v;
                    }
                }
                Col::Other => {}
            }
        }
    }
    if let Some(t) = &terms {
        term_columns(robot, t, columns, q, &delta, &jq, rows, jac);
    }
    Ok(())
}

/// The backlash and periodic columns and the gain corrections of joints with such terms (`joint_terms.rs`), added
/// into `jac` (`(rows·n) × m`), from the joint Jacobians `jq` at the effective joints.
#[allow(clippy::too_many_arguments)]
fn term_columns(
    robot: &Robot,
    t: &Terms<'_>,
    columns: &[usize],
    q: &[f64],
    delta: &[f64],
    jq: &[f64],
    rows: usize,
    jac: &mut [f64],
) {
    let nj = robot.n_joints();
    let m = columns.len();
    let cols = t.columns(robot, columns);
    if cols.is_empty() {
        return;
    }
    for (i, (qi, di)) in q.chunks_exact(nj).zip(delta.chunks_exact(nj)).enumerate() {
        let out = &mut jac[rows * i * m..rows * (i + 1) * m];
        let jqi = &jq[6 * nj * i..6 * nj * (i + 1)];
        for &(k, c) in &cols {
            let (j, f) = t.factor(c, i, qi, di);
            let f = f / t.gains[j];
            for r in 0..rows {
                out[r * m + k] += jqi[r * nj + j] * f;
            }
        }
    }
}
