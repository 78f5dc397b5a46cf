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

//!
//! # Evaluation
//! One gravity pass per configuration gives the torques and all their derivatives ([`GravityPass`], SIMD over
//! configurations); the geometric kernel then runs at the effective joints, and in the same sweep each
//! configuration's rows get the joint-error part as one small product `col(rows × J') · D(J' × m)`: `colⱼ` the
//! motion per unit value of joint j's element, read off the kernel's own record of that element, and `D` the
//! derivatives of the joint deflections, `cⱼ ∂τⱼ/∂p` and `τⱼ` for `cⱼ` (the backlash and periodic factors of
//! `joint_terms.rs` in the same matrix), over the J' joints with an active term.

use super::batch::{check_jacobian_outputs, group_rows, identification_jacobian_batch};
use super::gravity_pass::{GravityPass, Lanes, PassScratch};
use super::joint_terms::{TermCol, Terms};
use super::joints::check_joints;
use super::lane::{JAC_LANES, V4};
use super::program::{Program, NONE};
use super::workspace::Workspace;
use super::JacobianKind;
use crate::error::{check_len, invalid, Result};
use crate::robot::{Robot, Source};

/// The compliant joints a call needs (`c ≠ 0`, or `c` among `columns`), with their compliance value.
fn compliant_joints(robot: &Robot, values: &[f64], columns: &[usize]) -> Vec<(usize, f64)> {
    let Some(g) = robot.gravity() else {
        return Vec::new();
    };
    g.compliance
        .iter()
        .enumerate()
        .filter_map(|(j, c)| c.map(|p| (j, p)))
        .filter(|&(_, p)| values[p] != 0.0 || columns.contains(&p))
        .map(|(j, p)| (j, values[p]))
        .collect()
}

/// Gain value of joint j (1 for a joint whose element has none).
fn gain_of(robot: &Robot, values: &[f64], j: usize) -> f64 {
    robot
        .elements()
        .iter()
        .find_map(|el| match el.source {
            Source::Joint { joint, gain, .. } if joint == j => Some(values[gain]),
            _ => None,
        })
        .unwrap_or(1.0)
}

/// The effective joint readings of a robot with joint-error terms: `q_eff` such that `gain·q_eff + offset` is
/// `gain·q + offset + δθ(q, d)` for every joint, so that the geometric kernels evaluate the model with its joint
/// errors (compliance, backlash, periodic terms). `q`, `directions` (the approach directions d, −1/0/+1, see
/// [`approach_directions`](super::approach_directions)) and `q_eff` are row-major `n × J`; a robot whose terms are
/// all zero copies `q`. `directions` may be `None` unless some backlash `jN.b` is non-zero. To evaluate the same
/// robot again and again (an iteration), build an [`EffectiveJoints`] once.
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
    let n = check_joints(q, robot.n_joints())?;
    EffectiveJoints::new(robot, values, n, directions)?.eval(q, q_eff)
}

/// The joint-error layer of one robot at fixed parameter values, for `n` configurations with fixed approach
/// directions, set up once (the terms, the gravity pass and its per-element constants) and evaluated as often as
/// needed: [`effective_joints`] for a solver that iterates on the joints (the inverse kinematics through the layer).
pub struct EffectiveJoints<'a> {
    robot: &'a Robot,
    nj: usize,
    n: usize,
    active: bool,
    terms: Option<Terms<'a>>,
    /// The compliant joints, their cⱼ / gainⱼ, and the pass that gives their torques.
    compliance: Option<(Vec<usize>, Vec<f64>, GravityPass)>,
}

impl<'a> EffectiveJoints<'a> {
    /// The layer of `robot` at `values` for `n` configurations with `directions` (`n × J`, −1/0/+1; needed when a
    /// backlash is non-zero).
    ///
    /// # Errors
    /// As [`effective_joints`] (except the joint checks, done by [`EffectiveJoints::eval`]).
    pub fn new(
        robot: &'a Robot,
        values: &'a [f64],
        n: usize,
        directions: Option<&'a [f64]>,
    ) -> Result<EffectiveJoints<'a>> {
        let terms = Terms::new(robot, values, &[], n, directions)?;
        Self::with_terms(robot, values, n, terms)
    }

    /// The layer of `robot` at `values` for batches that bring their own approach directions
    /// ([`EffectiveJoints::eval_with_directions`]; [`EffectiveJoints::eval`] and [`EffectiveJoints::eval_rows`]
    /// refuse every row of it).
    ///
    /// # Errors
    /// As [`effective_joints`], except the direction checks (done per batch).
    pub fn for_batches(robot: &'a Robot, values: &'a [f64]) -> Result<EffectiveJoints<'a>> {
        let terms = Terms::of(robot, values)?;
        Self::with_terms(robot, values, 0, terms)
    }

    fn with_terms(
        robot: &'a Robot,
        values: &'a [f64],
        n: usize,
        terms: Option<Terms<'a>>,
    ) -> Result<EffectiveJoints<'a>> {
        let active = robot.joint_errors_active(values, &[]);
        let compliance = if active && robot.compliance_active(values, &[]) {
            GravityPass::model(robot, values)?;
            let comp = compliant_joints(robot, values, &[]);
            let joints: Vec<usize> = comp.iter().map(|c| c.0).collect();
            let coef: Vec<f64> = comp
                .iter()
                .map(|&(j, c)| c / gain_of(robot, values, j))
                .collect();
            let pass = GravityPass::new(robot, values, &joints, &[])?;
            Some((joints, coef, pass))
        } else {
            None
        };
        Ok(EffectiveJoints {
            robot,
            nj: robot.n_joints(),
            n,
            active,
            terms,
            compliance,
        })
    }

    /// Whether the layer changes any joint (otherwise [`EffectiveJoints::eval`] copies).
    pub fn active(&self) -> bool {
        self.active
    }

    /// The effective joints of `q` (`n × J`, the `n` of [`EffectiveJoints::new`]) into `q_eff`.
    ///
    /// # Errors
    /// Shape and finiteness errors naming `joints` or `q_eff`.
    pub fn eval(&self, q: &[f64], q_eff: &mut [f64]) -> Result<()> {
        let n = check_joints(q, self.nj)?;
        if n != self.n {
            return Err(crate::error::shape(
                "joints",
                format!("{} configurations (as the layer was set up for)", self.n),
                n.to_string(),
            ));
        }
        self.eval_rows(0, q, q_eff)
    }

    /// The effective joints of rows `first …` of the `n` configurations the layer was set up for (`q`: those rows'
    /// readings, `rows × J`) into `q_eff`: a parallel caller's chunk, with the approach directions of its own rows.
    ///
    /// # Errors
    /// Shape and finiteness errors naming `joints` (also for rows beyond the layer's `n`) or `q_eff`.
    pub fn eval_rows(&self, first: usize, q: &[f64], q_eff: &mut [f64]) -> Result<()> {
        let nj = self.nj;
        let n = check_joints(q, nj)?;
        if first + n > self.n {
            return Err(crate::error::shape(
                "joints",
                format!(
                    "rows within the {} configurations the layer was set up for",
                    self.n
                ),
                format!("rows {} to {}", first + 1, first + n),
            ));
        }
        self.eval_terms(self.terms.as_ref(), first, q, q_eff)
    }

    /// The effective joints of a batch `q` (`rows × J`) with its own approach `directions` (`rows × J`, −1/0/+1;
    /// needed when a backlash is non-zero) into `q_eff`: the chunks of a caller that gathers its configurations.
    ///
    /// # Errors
    /// Shape and finiteness errors naming `joints`, `directions` or `q_eff`; missing or bad `directions` as
    /// [`effective_joints`].
    pub fn eval_with_directions(
        &self,
        q: &[f64],
        directions: Option<&[f64]>,
        q_eff: &mut [f64],
    ) -> Result<()> {
        let n = check_joints(q, self.nj)?;
        let terms = Terms::for_call(self.terms.as_ref(), self.robot, &[], n, directions)?;
        self.eval_terms(terms.as_ref(), 0, q, q_eff)
    }

    /// The effective joints of `q` (rows `first …`, checked) with the terms `terms` into `q_eff`.
    fn eval_terms(
        &self,
        terms: Option<&Terms<'_>>,
        first: usize,
        q: &[f64],
        q_eff: &mut [f64],
    ) -> Result<()> {
        let nj = self.nj;
        let n = q.len() / nj.max(1);
        check_len("q_eff", q_eff.len(), q.len(), || {
            format!("length {n} × {nj}")
        })?;
        q_eff.copy_from_slice(q);
        if !self.active {
            return Ok(());
        }
        if let Some(t) = terms {
            let mut delta = [0.0; 16];
            let mut heap = Vec::new();
            let delta: &mut [f64] = if nj <= delta.len() {
                &mut delta[..nj]
            } else {
                heap.resize(nj, 0.0);
                &mut heap
            };
            for (i, (qi, qo)) in q
                .chunks_exact(nj)
                .zip(q_eff.chunks_exact_mut(nj))
                .enumerate()
            {
                t.deflections(first + i, qi, delta);
                for (j, v) in qo.iter_mut().enumerate() {
                    *v += delta[j] / t.gains[j];
                }
            }
        }
        if let Some((joints, coef, pass)) = &self.compliance {
            pass.for_each(q, nj, false, |i, tau, _| {
                let qo = &mut q_eff[i * nj..(i + 1) * nj];
                for ((&j, c), t) in joints.iter().zip(coef).zip(tau) {
                    qo[j] += c * t;
                }
            });
        }
        Ok(())
    }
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
    GravityPass::model(robot, values)?;
    let joints: Vec<usize> = (0..nj)
        .filter(|&j| robot.joint_types()[j] == crate::JointType::Revolute)
        .collect();
    let pass = GravityPass::new(robot, values, &joints, &[])?;
    let mut out = vec![0.0; n * nj];
    pass.for_each(q, nj, false, |i, tau, _| {
        for (&j, t) in joints.iter().zip(tau) {
            out[i * nj + j] = *t;
        }
    });
    Ok(out)
}

/// What the deflection-derivative matrix `D` of one configuration is made of (fixed for a robot, its values and
/// the columns; the approach directions come with each evaluation).
struct Plan {
    m: usize,
    /// The joints with a row in `D` (an active term), in row order.
    rows: Vec<usize>,
    /// Per compliant joint of the pass (its order): its row, compliance value, `c / gain`, the column of its `jN.c`
    /// and of its gain (or [`NONE`]).
    comp: Vec<(usize, f64, f64, u32, u32)>,
    pass: Option<GravityPass>,
    /// The term columns (backlash, periodic, gains of joints with terms) with the row of their joint.
    term_cols: Vec<(usize, TermCol, usize)>,
}

/// Scratch space of one lane type: the pass's, the effective joints, `D` (`rows × m`), the joint columns
/// (`6 × rows`), the joint-error part of the Jacobian block (`6 × m`) and the term deflections (per joint).
struct Work<T> {
    ps: Option<PassScratch<T>>,
    qe: Vec<T>,
    d: Vec<T>,
    col: Vec<T>,
    corr: Vec<T>,
    delta: Vec<T>,
}

impl Plan {
    fn work<T: Lanes>(&self, nj: usize) -> Work<T> {
        let (nr, z) = (self.rows.len(), T::splat(0.0));
        Work {
            ps: self.pass.as_ref().map(|p| p.scratch::<T>()),
            qe: vec![z; nj],
            d: vec![z; nr * self.m],
            col: vec![z; 6 * nr],
            corr: vec![z; 6 * self.m],
            delta: vec![z; nj],
        }
    }

    /// The effective joints (`w.qe`) and the matrix `D` (`w.d`) of the configurations `i0..i0 + T::N` (readings `q`,
    /// one value per joint; `terms` with the call's directions).
    #[inline(always)]
    fn deflections<T: Lanes>(
        &self,
        terms: Option<&Terms<'_>>,
        i0: usize,
        q: &[T],
        w: &mut Work<T>,
    ) {
        let m = self.m;
        let z = T::splat(0.0);
        w.d.fill(z);
        w.qe.copy_from_slice(q);
        if let Some(t) = terms {
            t.deflections_lanes(i0, q, &mut w.delta);
            for (j, v) in w.qe.iter_mut().enumerate() {
                *v = w.delta[j].fma(T::splat(1.0 / t.gains[j]), *v);
            }
            for &(k, c, row) in &self.term_cols {
                let (_, f) = t.factor_lanes(c, i0, q, &w.delta);
                w.d[row * m + k] = w.d[row * m + k] + f;
            }
        }
        if let (Some(pass), Some(ps)) = (&self.pass, &mut w.ps) {
            pass.eval(q, ps, true);
            let nt = pass.joints.len();
            for (t, (tj, &(row, c, cg, kc, kg))) in pass.joints.iter().zip(&self.comp).enumerate() {
                let tau = ps.tau[t];
                let cg = T::splat(cg);
                w.qe[tj.joint] = cg.fma(tau, w.qe[tj.joint]);
                let dr = &mut w.d[row * m..(row + 1) * m];
                if kc != NONE {
                    dr[kc as usize] = dr[kc as usize] + tau;
                }
                if kg != NONE {
                    // The kernel's gain column is colⱼ·q_eff; the reading is q.
                    dr[kg as usize] = dr[kg as usize] - cg * tau;
                }
                let c = T::splat(c);
                for (ci, dc) in pass.cols.iter().enumerate() {
                    dr[dc.k] = c.fma(ps.dtau[ci * nt + t], dr[dc.k]);
                }
            }
        }
    }

    /// The joint columns of the rows' joints from a recorded pass (end point `p`) into `w.col`, and the joint-error
    /// part of the Jacobian block, `corr = col · D` (`rows × m`), into `w.corr`.
    #[inline(always)]
    fn correction<T: Lanes>(
        &self,
        program: &Program,
        p: &[T; 3],
        rec: &[[T; 6]],
        rows: usize,
        w: &mut Work<T>,
    ) {
        let (m, nr) = (self.m, self.rows.len());
        if m == 0 {
            return;
        }
        for (t, &j) in self.rows.iter().enumerate() {
            let c = Program::column::<T, 6>(program.joint_plan[j], p, rec, |_| T::splat(1.0));
            for r in 0..rows {
                w.col[r * nr + t] = c[r];
            }
        }
        for r in 0..rows {
            let o = &mut w.corr[r * m..(r + 1) * m];
            o.fill(T::splat(0.0));
            for (&c, dr) in w.col[r * nr..(r + 1) * nr].iter().zip(w.d.chunks_exact(m)) {
                for (ov, dv) in o.iter_mut().zip(dr) {
                    *ov = c.fma(*dv, *ov);
                }
            }
        }
    }
}

/// Add the group's joint-error part `corr` (`rows × m`, one value per configuration) into its [`JAC_LANES`] blocks
/// of `out` (`rows × m` each, row-major): four columns at a time, transposed in registers.
#[inline(always)]
fn add_group(out: &mut [f64], corr: &[V4], rows: usize, m: usize) {
    let block = rows * m;
    for r in 0..rows {
        let cr = &corr[r * m..(r + 1) * m];
        let quads = cr.chunks_exact(4);
        let tail = quads.remainder();
        for (q, c) in quads.enumerate() {
            let t = V4::transpose([c[0], c[1], c[2], c[3]]);
            for (l, tl) in t.iter().enumerate() {
                let o = l * block + r * m + 4 * q;
                let a = tl.to_array();
                for (ov, av) in out[o..o + 4].iter_mut().zip(a) {
                    *ov += av;
                }
            }
        }
        let k0 = m - tail.len();
        for (u, c) in tail.iter().enumerate() {
            for (l, v) in c.to_array().into_iter().enumerate() {
                out[l * block + r * m + k0 + u] += v;
            }
        }
    }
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
    check_joints(q, robot.n_joints())?;
    JointErrorJacobian::new(robot, values, columns)?.eval(program, q, directions, kind, jac, poses)
}

/// [`joint_error_jacobian_batch`] set up once for a robot, its parameter values and the columns (the terms, the
/// gravity pass and its per-element constants, which joints have a row in the deflection derivatives) and
/// evaluated on as many batches of configurations as needed, each with its own approach directions: the chunks of
/// a parallel caller share one.
pub struct JointErrorJacobian<'a> {
    robot: &'a Robot,
    columns: &'a [usize],
    terms: Option<Terms<'a>>,
    /// `None` when the layer is inactive at `values` for `columns` (the geometric Jacobian is the answer).
    plan: Option<Plan>,
}

impl<'a> JointErrorJacobian<'a> {
    /// The set-up layer of `robot` at `values` for the Jacobian columns `columns` (parameter indices).
    ///
    /// # Errors
    /// As [`effective_joints`] (a zero gain on a joint with terms, a compliant robot without its gravity model).
    pub fn new(
        robot: &'a Robot,
        values: &'a [f64],
        columns: &'a [usize],
    ) -> Result<JointErrorJacobian<'a>> {
        let terms = Terms::of(robot, values)?;
        let plan = if robot.joint_errors_active(values, columns) && robot.n_joints() > 0 {
            Some(plan(robot, values, columns, terms.as_ref())?)
        } else {
            None
        };
        Ok(JointErrorJacobian {
            robot,
            columns,
            terms,
            plan,
        })
    }

    /// The Jacobian and end frames of the configurations `q` (readings, row-major `n × J`) with their approach
    /// `directions` (`n × J`, −1/0/+1, or `None`), as [`joint_error_jacobian_batch`].
    ///
    /// # Errors
    /// As [`joint_error_jacobian_batch`].
    pub fn eval(
        &self,
        program: &Program,
        q: &[f64],
        directions: Option<&[f64]>,
        kind: JacobianKind,
        jac: &mut [f64],
        mut poses: Option<&mut [f64]>,
    ) -> Result<()> {
        let robot = self.robot;
        let nj = robot.n_joints();
        let n = check_joints(q, nj)?;
        let terms = Terms::for_call(self.terms.as_ref(), robot, self.columns, n, directions)?;
        let Some(plan) = &self.plan else {
            return identification_jacobian_batch(program, q, kind, jac, poses);
        };
        let columns = self.columns;
        if program.n_cols != columns.len() || program.n_joints != nj {
            return Err(invalid(
                "joint_error_jacobian_batch: the program was not compiled for these columns",
            ));
        }
        let m = columns.len();
        let rows = kind.rows();
        check_jacobian_outputs(jac, poses.as_deref(), rows, m, n)?;
        let terms = terms.as_ref();
        let block = rows * m;
        let mut ws = Workspace::new(program);
        program.prime(&mut ws.rec4);
        program.prime(&mut ws.rec);
        let mut w4 = plan.work::<V4>(nj);
        let mut w1 = plan.work::<f64>(nj);
        let groups = q.chunks_exact(JAC_LANES * nj);
        let rest = groups.remainder();
        let mut i = 0;
        for g in groups {
            for j in 0..nj {
                ws.q4j[j] = V4::gather(|l| g[l * nj + j]);
            }
            plan.deflections(terms, i, &ws.q4j[..nj], &mut w4);
            let f = program.record_group(&w4.qe, &mut ws.jv4, &mut ws.rec4);
            let out = &mut jac[i * block..(i + JAC_LANES) * block];
            match kind {
                JacobianKind::Position => group_rows::<3>(program, &f, &ws.rec4, &w4.qe, out),
                JacobianKind::Pose => group_rows::<6>(program, &f, &ws.rec4, &w4.qe, out),
            }
            plan.correction(program, &f.t, &ws.rec4, rows, &mut w4);
            add_group(out, &w4.corr, rows, m);
            if let Some(p) = poses.as_deref_mut() {
                for (l, fl) in f.lanes().iter().enumerate() {
                    p[16 * (i + l)..16 * (i + l) + 16].copy_from_slice(&fl.to_matrix_row_major());
                }
            }
            i += JAC_LANES;
        }
        for qi in rest.chunks_exact(nj) {
            plan.deflections(terms, i, qi, &mut w1);
            let f = program.run::<f64, true>(&w1.qe, &mut ws.rec);
            let out = &mut jac[i * block..(i + 1) * block];
            let qe = &w1.qe;
            program.columns(&f, &ws.rec, |j| qe[j], kind, |r, c, v| out[r * m + c] = v);
            plan.correction(program, &f.t, &ws.rec, rows, &mut w1);
            for (o, c) in out.iter_mut().zip(&w1.corr) {
                *o += c;
            }
            if let Some(p) = poses.as_deref_mut() {
                p[16 * i..16 * i + 16].copy_from_slice(&f.to_matrix_row_major());
            }
            i += 1;
        }
        Ok(())
    }
}

/// The plan of a [`JointErrorJacobian`]: which joints have a row in `D`, and what fills it.
fn plan(
    robot: &Robot,
    values: &[f64],
    columns: &[usize],
    terms: Option<&Terms<'_>>,
) -> Result<Plan> {
    let nj = robot.n_joints();
    let col_of = |p: usize| {
        columns
            .iter()
            .position(|&c| c == p)
            .map_or(NONE, |k| k as u32)
    };
    let gain_col = |j: usize| {
        robot
            .elements()
            .iter()
            .find_map(|el| match el.source {
                Source::Joint { joint, gain, .. } if joint == j => Some(col_of(gain)),
                _ => None,
            })
            .unwrap_or(NONE)
    };
    let mut row_of = vec![usize::MAX; nj];
    let mut rows = Vec::new();
    let mut add = |j: usize, rows: &mut Vec<usize>| {
        if row_of[j] == usize::MAX {
            row_of[j] = rows.len();
            rows.push(j);
        }
        row_of[j]
    };
    let mut comp = Vec::new();
    let pass = if robot.compliance_active(values, columns) {
        GravityPass::model(robot, values)?;
        let cj = compliant_joints(robot, values, columns);
        let joints: Vec<usize> = cj.iter().map(|c| c.0).collect();
        let g = robot.gravity().map(|g| &g.compliance);
        for &(j, c) in &cj {
            let kc = g.and_then(|g| g[j]).map_or(NONE, col_of);
            comp.push((
                add(j, &mut rows),
                c,
                c / gain_of(robot, values, j),
                kc,
                gain_col(j),
            ));
        }
        Some(GravityPass::new(robot, values, &joints, columns)?)
    } else {
        None
    };
    let mut term_cols = Vec::new();
    if let Some(t) = terms {
        let active = |p: usize| values[p] != 0.0 || columns.contains(&p);
        for j in 0..nj {
            let on = t.t.backlash[j].is_some_and(active)
                || t.t.harmonics[j]
                    .iter()
                    .any(|&(_, s, c)| active(s) || active(c));
            if on {
                add(j, &mut rows);
            }
        }
        for (k, c) in t.columns(robot, columns) {
            let j = match c {
                TermCol::Backlash(j)
                | TermCol::Sin(j, _)
                | TermCol::Cos(j, _)
                | TermCol::Gain(j) => j,
            };
            term_cols.push((k, c, add(j, &mut rows)));
        }
    }
    Ok(Plan {
        m: columns.len(),
        rows,
        comp,
        pass,
        term_cols,
    })
}
