//! The exact conversion of any serial chain (URDF link form, DH, MDH) to an equivalent modified-DH chain (Craig
//! 2005) with Hayati β links (Hayati & Mirmirani 1985) where consecutive joint axes are nearly parallel, and base and
//! tool frames.
//!
//! Every robot's joint N turns about (or slides along) a line in space; the forward kinematics depend only on these
//! lines, the joint zero and the tip. The conversion walks the chain at the zero reading (q = 0, offsets included),
//! takes each joint's axis line (point, direction with the sign of the joint's motion) in the world frame, and
//! places MDH frame N on it: z along the axis (same sense, so joint readings and gains carry over unchanged; an axis
//! along −z of its URDF link gives a frame turned by π, i.e. the sign goes into α or β, never into the gain), x along
//! the common normal to axis N+1. For a pair of axes at an angle φ:
//!
//! - `|sin φ| ≥ |cos φ|` (φ between 45° and 135°): the common normal, `x = zN × zN+1` (not `±`: the sign stays the
//!   same when nominally intersecting axes miss each other by a little, so α and θ stay continuous and `a` carries
//!   the sign);
//! - otherwise (nearly parallel): Hayati's form `Rx(α) Tx(a) Ry(β) Rz(θ) Tz(d)`: the origin of frame N stays where
//!   the previous x line meets axis N (`d = 0`), and x points at the intersection of axis N+1 with the plane through
//!   that origin normal to axis N.
//!
//! Threshold: both forms are exact for every angle they can represent (the common normal for any non-parallel pair,
//! Hayati's plane for any non-perpendicular pair). Under a small change δ of the geometry the common normal's foot
//! moves by about δ/|sin φ| and the plane intersection by δ/|cos φ|, so switching at 45° keeps both amplifications
//! below √2, and a nominally parallel or perpendicular pair never changes form under calibration-size changes: the
//! parameters of calibrated robots stay continuous in the geometry. (Consecutive *collinear* axes — `a = 0` in
//! Hayati's form — leave x undefined; it is then taken from the previous frame, a limit of every four-parameter
//! model.)
//!
//! Frame 0 (the base frame's end) lies on axis 1 so that link 1 has `α = a = 0`; link 1 keeps joint 1's zero offset
//! and the last link joint N's; the base frame (world ← frame 0) and the tool frame (frame N ← tip) take up the rest.
//! So a chain can always be written in this form (base and tool frames and β make every chain representable): there
//! is no refusal for geometric reasons.

use super::{Axis, Convention, FramePose, JointType, LinkSpec, Motion, Robot, RobotSpec, Source};
use crate::error::{invalid, Result};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// The MDH/Hayati decomposition of a relative transform: `(α, a, β, θ, d)` with `T = Rx(α) Tx(a) Ry(β) Rz(θ) Tz(d)`.
fn link_params(t: &Isometry3<f64>, hayati: bool) -> (f64, f64, f64, f64, f64) {
    let r = t.rotation.to_rotation_matrix();
    let z = r.matrix().column(2).into_owned();
    let alpha = (-z.y).atan2(z.z);
    let beta = if hayati {
        z.x.atan2((z.y * z.y + z.z * z.z).sqrt())
    } else {
        0.0
    };
    let rest = Rotation3::from_axis_angle(&Vector3::y_axis(), -beta)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), -alpha)
        * r;
    let theta = rest[(1, 0)].atan2(rest[(0, 0)]);
    let p = t.translation.vector;
    // p = a·x + d·z (z the new axis in frame N−1): d from the y, z rows, a from the x row
    let d = (p.y * z.y + p.z * z.z) / (z.y * z.y + z.z * z.z);
    let a = p.x - d * z.x;
    (alpha, a, beta, theta, d)
}

/// `Tx Ty Tz Rz(rz) Ry(ry) Rx(rx)` of an isometry, accurate for every rotation (yaw first, then pitch and roll from
/// the rest: no loss of digits near pitch = ±π/2).
pub(crate) fn frame_pose(t: &Isometry3<f64>) -> FramePose {
    let r = t.rotation.to_rotation_matrix();
    let rz = r[(1, 0)].atan2(r[(0, 0)]);
    let m = Rotation3::from_axis_angle(&Vector3::z_axis(), -rz) * r;
    let ry = (-m[(2, 0)]).atan2(m[(0, 0)]);
    let rx = (-m[(1, 2)]).atan2(m[(1, 1)]);
    let v = t.translation.vector;
    FramePose {
        x: v.x,
        y: v.y,
        z: v.z,
        rz,
        ry,
        rx,
    }
}

pub(super) fn elem(motion: Motion, axis: Axis, x: f64) -> Isometry3<f64> {
    let mut d = Vector3::zeros();
    d[axis as usize] = 1.0;
    match motion {
        Motion::Translation => Isometry3::translation(d.x * x, d.y * x, d.z * x),
        Motion::Rotation => Isometry3::rotation(d * x),
    }
}

/// A frame with origin `o`, z axis `z` and x axis `x` (unit, orthogonal).
fn frame_at(o: Vector3<f64>, x: Vector3<f64>, z: Vector3<f64>) -> Isometry3<f64> {
    let y = z.cross(&x);
    let m = nalgebra::Matrix3::from_columns(&[x, y, z]);
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    Isometry3::from_parts(Translation3::from(o), rot)
}

/// `v` without its component along the unit `z`, normalised; `None` when nothing is left.
fn orthonormal(v: Vector3<f64>, z: Vector3<f64>) -> Option<Vector3<f64>> {
    let w = v - z * z.dot(&v);
    let n = w.norm();
    (n > 1e-9 * v.norm().max(1e-300)).then(|| w / n)
}

/// Whether a pair of joint axes with unit directions `a`, `b` is written in Hayati's form (nearly parallel:
/// |cos φ| > |sin φ|, see the module documentation).
fn nearly_parallel(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
    a.dot(b).abs() > a.cross(b).norm()
}

impl Robot {
    /// The exact equivalent modified-DH robot (Craig 2005), with Hayati β links where consecutive axes are nearly
    /// parallel (Hayati & Mirmirani 1985) and base and tool frames: the same forward kinematics for every joint
    /// reading (to rounding), the same joint readings, gains and limits. See the module documentation for the
    /// frames and the 45° threshold.
    ///
    /// Parameter flags: the link geometry is marked for identification (as every MDH robot); the base and tool
    /// frames are marked when every base (tool) parameter of this robot was; joint compliances `jN.c` keep their
    /// values and flags. Nominal values are the converted current values. A gravity model comes along: each mass
    /// moved into its MDH link's frame (masses of fixed links joined with their moving link's), the payload into
    /// the last MDH frame, so the holding torques are the same.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidModel`](crate::KinematicsError::InvalidModel) for a robot without moving joints;
    /// the errors of [`Robot::new`] and [`Robot::with_gravity`] for values beyond their plausible range.
    pub fn to_mdh(&self) -> Result<Robot> {
        let v = self.values();
        // world pose of each joint's axis frame (z along the motion) at the zero reading, and of the tip; `after[k]`
        // the pose after the first k elements (the link frames, for the masses)
        let mut t = Isometry3::identity();
        let mut axes: Vec<Isometry3<f64>> = Vec::with_capacity(self.n_joints);
        let mut zero = Vec::with_capacity(self.n_joints);
        let mut gains = Vec::with_capacity(self.n_joints);
        let mut after = Vec::with_capacity(self.elements.len() + 1);
        after.push(t);
        for e in &self.elements {
            match e.source {
                Source::Param(p) => t *= elem(e.motion, e.axis, v[p]),
                Source::Joint { offset, gain, .. } => {
                    // A takes z onto the element's axis: the axis frame is `before · A`
                    let a = match e.axis {
                        Axis::X => Isometry3::rotation(Vector3::y() * std::f64::consts::FRAC_PI_2),
                        Axis::Y => Isometry3::rotation(Vector3::x() * -std::f64::consts::FRAC_PI_2),
                        Axis::Z => Isometry3::identity(),
                    };
                    axes.push(t * a);
                    t *= elem(e.motion, e.axis, v[offset]);
                    zero.push(v[offset]);
                    gains.push(v[gain]);
                }
            }
            after.push(t);
        }
        let tip = t;
        let n = axes.len();
        if n == 0 {
            return Err(invalid("to_mdh: the robot has no moving joint"));
        }
        let point = |i: usize| axes[i].translation.vector;
        let dir = |i: usize| axes[i] * Vector3::z();
        let prismatic = |i: usize| self.joint_types[i] == JointType::Prismatic;
        let base_origin = if self.has_base {
            let mut b = Isometry3::identity();
            for e in &self.elements[..self.base_end] {
                if let Source::Param(p) = e.source {
                    b *= elem(e.motion, e.axis, v[p]);
                }
            }
            b.translation.vector
        } else {
            Vector3::zeros()
        };
        let hayati: Vec<bool> = (0..n)
            .map(|i| i + 1 < n && nearly_parallel(&dir(i), &dir(i + 1)))
            .collect();
        // frames 1..n (index i = joint i+1), at the zero reading
        let mut frames: Vec<Isometry3<f64>> = Vec::with_capacity(n + 1);
        // where the previous frame's x line meets axis i (d = 0): for axis 1, the point nearest the base origin
        let z0 = dir(0);
        let mut meet = point(0) + z0 * z0.dot(&(base_origin - point(0)));
        let mut prev_x = orthonormal(axes[0] * Vector3::x(), z0).unwrap_or_else(|| {
            orthonormal(Vector3::x(), z0)
                .unwrap_or_else(|| orthonormal(Vector3::y(), z0).unwrap_or(Vector3::x()))
        });
        for i in 0..n {
            let (p, z) = (point(i), dir(i));
            let (o, x) = if i + 1 == n {
                // the last frame: d = 0 (revolute) and the joint's zero offset kept
                let base_x = orthonormal(prev_x, z).unwrap_or(prev_x);
                if prismatic(i) {
                    (meet + z * zero[i], base_x)
                } else {
                    let rot =
                        Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(z), zero[i]);
                    (meet, rot * base_x)
                }
            } else if hayati[i] {
                let (p2, z2) = (point(i + 1), dir(i + 1));
                let s = (meet - p2).dot(&z) / z2.dot(&z);
                let h = p2 + z2 * s;
                let w = h - meet;
                let w = w - z * z.dot(&w);
                let x = if w.norm() > 0.0 {
                    w / w.norm()
                } else {
                    orthonormal(prev_x, z).unwrap_or(prev_x)
                };
                (meet, x)
            } else {
                let (p2, z2) = (point(i + 1), dir(i + 1));
                let c = z.cross(&z2);
                let x = c / c.norm();
                // foot of the common normal on axis i: (p + s z − p2) ⟂ z2 and the normal ⟂ z
                let b = z.dot(&z2);
                let w = p - p2;
                let s = (b * z2.dot(&w) - z.dot(&w)) / (1.0 - b * b);
                (p + z * s, x)
            };
            frames.push(frame_at(o, x, z));
            prev_x = x;
            if i + 1 < n {
                // where this x line meets axis i+1 (exactly, up to rounding, by construction)
                let (p2, z2) = (point(i + 1), dir(i + 1));
                meet = if hayati[i] {
                    let s = (o - p2).dot(&z) / z2.dot(&z);
                    p2 + z2 * s
                } else {
                    // the common normal's other foot: o + a x on axis i+1, a = x·(p2 − o) (x ⟂ z2)
                    o + x * x.dot(&(p2 - o))
                };
            }
        }
        // frame 0 on axis 1: link 1 = Rz(θ1) Tz(d1) with joint 1's zero offset
        let f1 = frames[0];
        let frame0 = if prismatic(0) {
            f1 * Isometry3::translation(0.0, 0.0, -zero[0])
        } else {
            f1 * Isometry3::rotation(Vector3::z() * -zero[0])
        };
        let mut links = Vec::with_capacity(n);
        let mut prev = frame0;
        for (i, f) in frames.iter().enumerate() {
            let rel = prev.inverse() * f;
            let h = i > 0 && hayati[i - 1];
            let (alpha, a, beta, theta, d) = link_params(&rel, h);
            links.push(LinkSpec {
                joint_type: self.joint_types[i],
                a,
                alpha,
                d,
                theta,
                beta: h.then_some(beta),
                gain: gains[i],
                limits: self.limits[i],
            });
            prev = *f;
        }
        let base = frame_pose(&frame0);
        let tool = frame_pose(&(frames[n - 1].inverse() * tip));
        let mut r = Robot::new(&RobotSpec {
            name: self.name.clone(),
            convention: Convention::Mdh,
            links,
            base: Some(base),
            tool: Some(tool),
        })?;
        if let Some(g) = self.gravity.as_deref() {
            r = r.with_gravity(&self.mdh_gravity(g, &frames, &after)?)?;
        }
        if let Some(old) = self.joint_terms_spec() {
            // Backlash and periodic errors are functions of the joint readings: the same terms on the same joints.
            let mut by_joint = vec![(None, Vec::new()); self.n_joints()];
            for (l, link) in self.links.iter().enumerate() {
                if let Some(j) = link.joint {
                    by_joint[j] = (old.backlash[l], old.harmonics[l].clone());
                }
            }
            let mut spec = super::JointTermsSpec::new(r.links.len());
            for (l, link) in r.links.iter().enumerate() {
                if let Some(j) = link.joint {
                    (spec.backlash[l], spec.harmonics[l]) = by_joint[j].clone();
                }
            }
            r = r.with_joint_terms(&spec)?;
        }
        let all_marked = |prefix: &str| {
            let mut it = self
                .params
                .iter()
                .filter(|p| p.name.starts_with(prefix))
                .peekable();
            it.peek().is_some() && it.all(|p| p.identify)
        };
        let (mark_base, mark_tool) = (all_marked("base."), all_marked("tool."));
        for p in r.params.iter_mut() {
            let joint_error = |n: &str| {
                n.ends_with(".c")
                    || n.ends_with(".b")
                    || n.split_once(".h").is_some_and(|(j, h)| {
                        j.starts_with('j') && (h.ends_with('s') || h.ends_with('c'))
                    })
            };
            let was = |q: &&super::Parameter| q.name == p.name && joint_error(&q.name);
            if (mark_base && p.name.starts_with("base."))
                || (mark_tool && p.name.starts_with("tool."))
            {
                p.identify = true;
            } else if let Some(q) = self.params.iter().find(was) {
                // joint-error terms (compliance, backlash, periodic): same joints, same values and flags
                p.value = q.value;
                p.nominal = q.nominal;
                p.identify = q.identify;
            }
        }
        Ok(r)
    }

    /// The gravity model of the MDH form: each link's mass moved into the MDH frame of the last moving joint at or
    /// before it (several links of one MDH link combined: total mass, mass-weighted centre — the static torques
    /// depend on nothing else), masses before the first joint dropped (no joint carries them), the payload moved
    /// from this robot's flange frame to the last MDH frame; compliance values per joint.
    fn mdh_gravity(
        &self,
        g: &super::GravityModel,
        frames: &[Isometry3<f64>],
        after: &[Isometry3<f64>],
    ) -> Result<super::GravitySpec> {
        let n = frames.len();
        let mut spec = super::GravitySpec::new(n);
        spec.gravity = g.gravity;
        // world-frame mass and first moment per MDH link
        let mut acc: Vec<(f64, Vector3<f64>)> = vec![(0.0, Vector3::zeros()); n];
        let mut joint: Option<usize> = None;
        let last = after.len() - 1;
        for (i, l) in self.links.iter().enumerate() {
            if l.joint.is_some() {
                joint = l.joint;
            }
            let (Some(j), Some(m)) = (joint, g.links.get(i).copied().flatten()) else {
                continue;
            };
            let end = g.link_end.get(i).copied().unwrap_or(0).min(last);
            let c = after[end] * nalgebra::Point3::from(m.com);
            acc[j].0 += m.mass;
            acc[j].1 += c.coords * m.mass;
        }
        for (j, (mass, moment)) in acc.into_iter().enumerate() {
            if mass > 0.0 {
                let c = frames[j].inverse() * nalgebra::Point3::from(moment / mass);
                spec.links[j] = Some(super::Mass {
                    mass,
                    com: [c.x, c.y, c.z],
                });
            }
        }
        if let Some(p) = g.payload {
            let flange = after[self.tool_start.min(last)];
            let c = frames[n - 1].inverse() * (flange * nalgebra::Point3::from(p.com));
            spec.payload = Some(super::Mass {
                mass: p.mass,
                com: [c.x, c.y, c.z],
            });
        }
        for j in 0..n {
            if let Some(p) = g.compliance.get(j).copied().flatten() {
                spec.compliance[j] = self.params.get(p).map(|p| p.value);
            }
        }
        Ok(spec)
    }
}
