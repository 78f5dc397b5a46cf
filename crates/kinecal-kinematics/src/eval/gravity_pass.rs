//! The static gravity pass of the joint-error layer (`joint_errors.rs` gives the formulas): per configuration, the
//! holding torques τⱼ of selected joints and, for selected Jacobian columns, their derivatives ∂τⱼ/∂p, in one forward
//! pass over the elements before the tool, generic over [`Lane`] so that [`JAC_LANES`] configurations run at once.
//!
//! Everything that does not change between configurations is decided once per call ([`GravityPass::new`]): each
//! element's form, its constant sine and cosine, which elements keep a record, the masses attached after each
//! element (a constant: which masses an element moves does not depend on the joints), and for every (column, joint)
//! pair whether the column's element is upstream of the joint. The pass itself only accumulates the first mass moment
//! `S` (world frame) in element order; the moment of everything after element e is `S − S_before(e)`.

use super::frame::{Frame, FrameT};
use super::lane::{Lane, JAC_LANES, V4};
use crate::error::{invalid, invalid_field, shape, Result};
use crate::robot::{GravityModel, Motion, Robot, Source};

type V3<T> = [T; 3];

#[inline(always)]
fn cross<T: Lane>(a: V3<T>, b: V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline(always)]
fn dot<T: Lane>(a: V3<T>, b: V3<T>) -> T {
    a[0].fma(b[0], a[1].fma(b[1], a[2] * b[2]))
}

/// A lane type of the pass: `f64` (one configuration) or [`V4`] (a group of [`JAC_LANES`]).
pub(super) trait Lanes: Lane {
    /// The value whose configuration `l` is `f(l)`.
    fn gather(f: impl Fn(usize) -> f64) -> Self;
}

impl Lanes for f64 {
    #[inline(always)]
    fn gather(f: impl Fn(usize) -> f64) -> Self {
        f(0)
    }
}

impl Lanes for V4 {
    #[inline(always)]
    fn gather(f: impl Fn(usize) -> f64) -> Self {
        V4::from(std::array::from_fn::<f64, JAC_LANES, _>(f))
    }
}

/// "No record".
const NO: u32 = u32::MAX;

/// What one element does.
#[derive(Clone, Copy)]
enum Step {
    /// A constant rotation (cos, sin).
    Rot(f64, f64),
    /// A constant translation.
    Trans(f64),
    /// A joint rotation: value `gain · q[joint] + offset`.
    JointRot {
        joint: usize,
        gain: f64,
        offset: f64,
    },
    /// A joint translation.
    JointTrans {
        joint: usize,
        gain: f64,
        offset: f64,
    },
    /// A constant zero (kept for its record or its masses).
    Identity,
}

/// One element of the pass.
#[derive(Clone, Copy)]
struct El {
    step: Step,
    axis: u8,
    /// Record slot (axis, origin and the first moment before the element), or [`NO`].
    rec: u32,
    /// The masses attached after this element: `masses[attach.0..attach.1]`.
    attach: (u32, u32),
}

/// A recorded element's constants.
#[derive(Clone, Copy)]
struct Rec {
    /// The mass attached after the element (inclusive), kg.
    mass_after: f64,
}

/// A joint whose torque the pass computes.
#[derive(Clone, Copy)]
pub(super) struct TorqueJoint {
    /// Joint index.
    pub joint: usize,
    /// Its element index (upstream/downstream tests).
    elem: usize,
    rec: u32,
}

/// A Jacobian column whose torque derivatives the pass computes: the value of element `elem`.
#[derive(Clone, Copy)]
pub(super) struct DerivCol {
    /// Jacobian column index.
    pub k: usize,
    elem: usize,
    rec: u32,
    rot: bool,
    /// For a gain parameter, its joint: the derivative is `q[joint]` times the element's.
    gain_of: Option<usize>,
}

/// The gravity pass of one robot at fixed parameter values, for selected joints and columns.
pub(super) struct GravityPass {
    els: Vec<El>,
    masses: Vec<(f64, [f64; 3])>,
    recs: Vec<Rec>,
    /// Upward acceleration `a = −g` (world frame).
    acc: [f64; 3],
    /// The joints whose torques are computed, in output order.
    pub joints: Vec<TorqueJoint>,
    /// The columns whose torque derivatives are computed, in output order.
    pub cols: Vec<DerivCol>,
    /// Per (column, joint): the column's element is upstream of the joint, `upstream[c · joints + t]`.
    upstream: Vec<bool>,
}

/// Scratch space of [`GravityPass::eval`] for one lane type.
pub(super) struct PassScratch<T> {
    rec: Vec<[T; 9]>,
    /// Per torque joint: its axis z and `u = z × D` (D the moment after it about its origin).
    zu: Vec<[T; 6]>,
    /// Torques, one per torque joint.
    pub tau: Vec<T>,
    /// Torque derivatives, `dtau[c · joints + t]`.
    pub dtau: Vec<T>,
}

impl GravityPass {
    /// The gravity model of `robot`, checked: the robot has one, `values` has one value per parameter, and every
    /// joint with a compliance term has a non-zero gain.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidModel`](crate::KinematicsError) without a gravity model; a shape error naming
    /// `values`; [`KinematicsError::InvalidField`](crate::KinematicsError) naming `jN.gain`.
    pub fn model<'a>(robot: &'a Robot, values: &[f64]) -> Result<&'a GravityModel> {
        let g = robot
            .gravity()
            .ok_or_else(|| invalid("the robot has no gravity model"))?;
        if values.len() != robot.parameters().len() {
            return Err(shape(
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
        Ok(g)
    }

    /// The pass of `robot` at `values` computing the torques of `joints` and, when `columns` is non-empty, their
    /// derivatives for every column of `columns` (parameter indices) that a geometric element before the tool owns.
    ///
    /// # Errors
    /// As [`GravityPass::model`].
    pub fn new(
        robot: &Robot,
        values: &[f64],
        joints: &[usize],
        columns: &[usize],
    ) -> Result<GravityPass> {
        let g = Self::model(robot, values)?;
        let elems = robot.elements();
        let ne = robot.tool_start().min(elems.len());
        // The element (and, for a gain, the joint) of each parameter before the tool; the last one, as in the
        // element order (a parameter drives one element).
        let np = robot.parameters().len();
        let mut elem_of_param: Vec<Option<(usize, Option<usize>)>> = vec![None; np];
        for (e, el) in elems[..ne].iter().enumerate() {
            match el.source {
                Source::Param(p) => elem_of_param[p] = Some((e, None)),
                Source::Joint {
                    joint,
                    offset,
                    gain,
                } => {
                    elem_of_param[offset] = Some((e, None));
                    elem_of_param[gain] = Some((e, Some(joint)));
                }
            }
        }
        let mut cols = Vec::new();
        let elem_of_col: Vec<Option<(usize, Option<usize>)>> = columns
            .iter()
            .map(|&p| elem_of_param.get(p).copied().flatten())
            .collect();
        let mut rec_of = vec![NO; ne];
        let mut recs = Vec::new();
        let mut slot = |e: usize, recs: &mut Vec<Rec>| -> u32 {
            if rec_of[e] == NO {
                rec_of[e] = recs.len() as u32;
                recs.push(Rec { mass_after: 0.0 });
            }
            rec_of[e]
        };
        let mut tj = Vec::with_capacity(joints.len());
        for &j in joints {
            let e = g.joint_elem[j];
            tj.push(TorqueJoint {
                joint: j,
                elem: e,
                rec: slot(e, &mut recs),
            });
        }
        for (k, ec) in elem_of_col.iter().enumerate() {
            if let Some((e, gain_of)) = *ec {
                cols.push(DerivCol {
                    k,
                    elem: e,
                    rec: slot(e, &mut recs),
                    rot: elems[e].motion == Motion::Rotation,
                    gain_of,
                });
            }
        }
        // The masses, attached to the element after which they move: a link's to its last element, the payload
        // to the last element before the tool.
        let mut at: Vec<Vec<(f64, [f64; 3])>> = vec![Vec::new(); ne];
        for (l, m) in g.links.iter().enumerate() {
            if let (Some(m), end) = (m, g.link_end[l]) {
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
        let mut els = Vec::with_capacity(ne);
        let mut masses = Vec::new();
        let mut before = 0.0;
        let total: f64 = at.iter().flatten().map(|m| m.0).sum();
        for (e, el) in elems[..ne].iter().enumerate() {
            let rot = el.motion == Motion::Rotation;
            let step = match el.source {
                Source::Param(p) if values[p] == 0.0 => Step::Identity,
                Source::Param(p) if rot => {
                    let (s, c) = values[p].sin_cos();
                    Step::Rot(c, s)
                }
                Source::Param(p) => Step::Trans(values[p]),
                Source::Joint {
                    joint,
                    offset,
                    gain,
                } => {
                    let (gain, offset) = (values[gain], values[offset]);
                    if rot {
                        Step::JointRot {
                            joint,
                            gain,
                            offset,
                        }
                    } else {
                        Step::JointTrans {
                            joint,
                            gain,
                            offset,
                        }
                    }
                }
            };
            if rec_of[e] != NO {
                recs[rec_of[e] as usize].mass_after = total - before;
            }
            let a0 = masses.len() as u32;
            for &m in &at[e] {
                before += m.0;
                masses.push(m);
            }
            let attach = (a0, masses.len() as u32);
            if matches!(step, Step::Identity) && rec_of[e] == NO && attach.0 == attach.1 {
                continue;
            }
            els.push(El {
                step,
                axis: el.axis as u8,
                rec: rec_of[e],
                attach,
            });
        }
        let upstream = cols
            .iter()
            .flat_map(|c| tj.iter().map(move |t| c.elem < t.elem))
            .collect();
        let gv = g.gravity;
        Ok(GravityPass {
            els,
            masses,
            recs,
            acc: [-gv[0], -gv[1], -gv[2]],
            joints: tj,
            cols,
            upstream,
        })
    }

    /// Scratch space for [`GravityPass::eval`].
    pub fn scratch<T: Lanes>(&self) -> PassScratch<T> {
        let z = T::splat(0.0);
        PassScratch {
            rec: vec![[z; 9]; self.recs.len()],
            zu: vec![[z; 6]; self.joints.len()],
            tau: vec![z; self.joints.len()],
            dtau: vec![z; self.joints.len() * self.cols.len()],
        }
    }

    /// The torques (into `s.tau`) and, with `derivatives`, their derivatives (into `s.dtau`) at joint readings `q`
    /// (one value per joint).
    #[inline(always)]
    pub fn eval<T: Lanes>(&self, q: &[T], s: &mut PassScratch<T>, derivatives: bool) {
        let mut f = FrameT::<T>::splat(&Frame::IDENTITY);
        let z = T::splat(0.0);
        let mut m1 = [z; 3];
        for el in &self.els {
            macro_rules! by_axis {
                ($f:ident, $v:expr) => {
                    match el.axis {
                        0 => f.$f::<0>($v),
                        1 => f.$f::<1>($v),
                        _ => f.$f::<2>($v),
                    }
                };
                ($f:ident, $c:expr, $s:expr) => {
                    match el.axis {
                        0 => f.$f::<0>($c, $s),
                        1 => f.$f::<1>($c, $s),
                        _ => f.$f::<2>($c, $s),
                    }
                };
            }
            match el.step {
                Step::Rot(c, sn) => by_axis!(rotate_about, T::splat(c), T::splat(sn)),
                Step::Trans(v) => by_axis!(translate_along, T::splat(v)),
                Step::JointRot {
                    joint,
                    gain,
                    offset,
                } => {
                    let (sn, c) = T::splat(gain).fma(q[joint], T::splat(offset)).sin_cos();
                    by_axis!(rotate_about, c, sn)
                }
                Step::JointTrans {
                    joint,
                    gain,
                    offset,
                } => by_axis!(
                    translate_along,
                    T::splat(gain).fma(q[joint], T::splat(offset))
                ),
                Step::Identity => {}
            }
            if el.rec != NO {
                let w = f.r[el.axis as usize];
                s.rec[el.rec as usize] = [
                    w[0], w[1], w[2], f.t[0], f.t[1], f.t[2], m1[0], m1[1], m1[2],
                ];
            }
            for &(mass, com) in &self.masses[el.attach.0 as usize..el.attach.1 as usize] {
                let mut c = f.t;
                for (k, col) in f.r.iter().enumerate() {
                    let ck = T::splat(com[k]);
                    c = [
                        ck.fma(col[0], c[0]),
                        ck.fma(col[1], c[1]),
                        ck.fma(col[2], c[2]),
                    ];
                }
                let mv = T::splat(mass);
                m1 = [
                    mv.fma(c[0], m1[0]),
                    mv.fma(c[1], m1[1]),
                    mv.fma(c[2], m1[2]),
                ];
            }
        }
        let acc = self.acc.map(T::splat);
        // The first moment after a recorded element about its origin, `S − S_before − M_after · o`, and its axis.
        let moment = |r: &[T; 9], rc: &Rec| -> (V3<T>, V3<T>) {
            let ma = T::splat(rc.mass_after);
            let w = [r[0], r[1], r[2]];
            let c = [
                m1[0] - r[6] - ma * r[3],
                m1[1] - r[7] - ma * r[4],
                m1[2] - r[8] - ma * r[5],
            ];
            (w, c)
        };
        for (t, tj) in self.joints.iter().enumerate() {
            let (zt, d) = moment(&s.rec[tj.rec as usize], &self.recs[tj.rec as usize]);
            s.tau[t] = dot(zt, cross(d, acc));
            let u = cross(zt, d);
            s.zu[t] = [zt[0], zt[1], zt[2], u[0], u[1], u[2]];
        }
        if !derivatives {
            return;
        }
        let nt = self.joints.len();
        for (c, dc) in self.cols.iter().enumerate() {
            let rc = &self.recs[dc.rec as usize];
            let (w, cm) = moment(&s.rec[dc.rec as usize], rc);
            // Upstream of a joint: turning gravity the other way; downstream: moving the masses after it.
            let (up, down) = if dc.rot {
                (cross(w, acc), cross(cross(w, cm), acc))
            } else {
                let ma = T::splat(rc.mass_after);
                ([z; 3], cross([ma * w[0], ma * w[1], ma * w[2]], acc))
            };
            let fct = dc.gain_of.map_or(T::splat(1.0), |j| q[j]);
            let ups = &self.upstream[c * nt..(c + 1) * nt];
            for (t, (o, zu)) in s.dtau[c * nt..(c + 1) * nt]
                .iter_mut()
                .zip(&s.zu)
                .enumerate()
            {
                let v = if ups[t] {
                    z - dot(up, [zu[3], zu[4], zu[5]])
                } else {
                    dot(down, [zu[0], zu[1], zu[2]])
                };
                *o = fct * v;
            }
        }
    }

    /// Evaluate every configuration of `q` (row-major `n × J`, `nj` joints): groups of [`JAC_LANES`] with SIMD, then
    /// the rest one by one; `sink(i, tau, dtau)` receives configuration i's torques and (with `derivatives`)
    /// derivatives `dtau[c · joints + t]`.
    pub fn for_each(
        &self,
        q: &[f64],
        nj: usize,
        derivatives: bool,
        mut sink: impl FnMut(usize, &[f64], &[f64]),
    ) {
        if nj == 0 {
            return;
        }
        let groups = q.chunks_exact(JAC_LANES * nj);
        let rest = groups.remainder();
        let mut i = 0;
        if q.len() >= JAC_LANES * nj {
            self.for_each_group(groups, nj, derivatives, &mut i, &mut sink);
        }
        if !rest.is_empty() {
            // one configuration at a time (a solver's single pose: no group scratch allocated)
            let mut s1 = self.scratch::<f64>();
            for qi in rest.chunks_exact(nj) {
                self.eval(qi, &mut s1, derivatives);
                sink(i, &s1.tau, &s1.dtau);
                i += 1;
            }
        }
    }

    /// The SIMD groups of [`GravityPass::for_each`].
    fn for_each_group<'q>(
        &self,
        groups: std::slice::ChunksExact<'q, f64>,
        nj: usize,
        derivatives: bool,
        i: &mut usize,
        sink: &mut impl FnMut(usize, &[f64], &[f64]),
    ) {
        let mut s4 = self.scratch::<V4>();
        let (nt, nd) = (s4.tau.len(), s4.dtau.len());
        // The group's values by configuration: `tl[l · nt + t]`, `dl[l · nd + c]`.
        let mut tl = vec![0.0; JAC_LANES * nt];
        let mut dl = vec![0.0; JAC_LANES * nd];
        let mut q4 = vec![V4::ZERO; nj];
        for g in groups {
            for (j, v) in q4.iter_mut().enumerate() {
                *v = V4::gather(|l| g[l * nj + j]);
            }
            self.eval(&q4, &mut s4, derivatives);
            for (t, v) in s4.tau.iter().enumerate() {
                for (l, x) in v.to_array().into_iter().enumerate() {
                    tl[l * nt + t] = x;
                }
            }
            if derivatives {
                for (c, v) in s4.dtau.iter().enumerate() {
                    for (l, x) in v.to_array().into_iter().enumerate() {
                        dl[l * nd + c] = x;
                    }
                }
            }
            for l in 0..JAC_LANES {
                sink(*i, &tl[l * nt..(l + 1) * nt], &dl[l * nd..(l + 1) * nd]);
                *i += 1;
            }
        }
    }
}
