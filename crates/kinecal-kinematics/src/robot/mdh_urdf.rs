//! Back from modified DH to a URDF chain of a given structure: the URDF-form robot with the kinematics of a
//! (calibrated) MDH robot, keeping the URDF chain's joints, names, offsets and parameter list — so that an MDH
//! calibration can be written back into the original URDF file ([`crate::robot_file::urdf::write`]).
//!
//! [`Robot::to_mdh`] puts MDH frame N on joint N's axis line with z along the motion, as the URDF chain's joint frame
//! N is: the two differ by a constant `C_N` (a turn about and a shift along that axis), which commutes with the
//! joint's motion. For a changed MDH robot, URDF joint frame N is put at `H'_N · C_N⁻¹` (`H'_N` its MDH frame N at
//! the zero reading); each joint's placement is then the relative transform of consecutive frames (its offset kept),
//! the base and the tool take up the rest. The result has the MDH robot's forward kinematics for every reading.

use super::mdh::{elem, frame_pose};
use super::{Axis, Robot, Source, UrdfChainSpec};
use crate::error::{invalid, Result};
use nalgebra::{Isometry3, Vector3};

/// Per moving joint, the world pose at the zero reading of the frame right after the joint's element and the
/// elements along or about its axis that follow it (an MDH link's `Tz(d)`: they commute with the joint's motion),
/// turned so that its z axis is the joint's axis; and the tip's pose.
fn joint_frames(robot: &Robot) -> (Vec<Isometry3<f64>>, Isometry3<f64>) {
    let v = robot.values();
    let mut t = Isometry3::identity();
    let mut out: Vec<Isometry3<f64>> = Vec::with_capacity(robot.n_joints());
    let mut along: Option<Axis> = None;
    for e in robot.elements() {
        match e.source {
            Source::Param(p) => {
                t *= elem(e.motion, e.axis, v[p]);
                match (along, out.last_mut()) {
                    // about/along the joint's own axis: about/along z of the turned frame
                    (Some(a), Some(last)) if a == e.axis => *last *= elem(e.motion, Axis::Z, v[p]),
                    _ => along = None,
                }
            }
            Source::Joint { offset, .. } => {
                along = Some(e.axis);
                t *= elem(e.motion, e.axis, v[offset]);
                let a = match e.axis {
                    Axis::X => Isometry3::rotation(Vector3::y() * std::f64::consts::FRAC_PI_2),
                    Axis::Y => Isometry3::rotation(Vector3::x() * -std::f64::consts::FRAC_PI_2),
                    Axis::Z => Isometry3::identity(),
                };
                out.push(t * a);
            }
        }
    }
    (out, t)
}

/// `[x, y, z, roll, pitch, yaw]` of `t`, the angles as close as possible to `old`'s: near pitch = ±π/2 many
/// triples give the same rotation (and URDFs have `rpy="0 1.5708 0"`), so the old yaw is kept when it still fits
/// (the rest then read with it, exact to rounding), else the one of the two general triples nearer the old angles.
fn placement_near(t: &Isometry3<f64>, old: [f64; 6]) -> [f64; 6] {
    use std::f64::consts::PI;
    let r = t.rotation.to_rotation_matrix();
    let v = t.translation.vector;
    let with_yaw = |rz: f64| {
        let m = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), -rz) * r;
        let ry = (-m[(2, 0)]).atan2(m[(0, 0)]);
        let rx = (-m[(1, 2)]).atan2(m[(1, 1)]);
        let back = nalgebra::Rotation3::from_euler_angles(rx, ry, rz);
        (
            [v.x, v.y, v.z, rx, ry, rz],
            (back.matrix() - r.matrix()).abs().max(),
        )
    };
    let (kept, err) = with_yaw(old[5]);
    if err <= 1e-15 {
        return kept;
    }
    let f = frame_pose(t);
    let wrap = |a: f64| (a + PI).rem_euclid(2.0 * PI) - PI;
    let a = [f.x, f.y, f.z, f.rx, f.ry, f.rz];
    let b = [
        f.x,
        f.y,
        f.z,
        wrap(f.rx + PI),
        wrap(PI - f.ry),
        wrap(f.rz + PI),
    ];
    let dist = |p: &[f64; 6]| (3..6).map(|k| wrap(p[k] - old[k]).abs()).sum::<f64>();
    if dist(&b) < dist(&a) {
        b
    } else {
        a
    }
}

fn base_pose(robot: &Robot) -> Isometry3<f64> {
    let v = robot.values();
    let mut b = Isometry3::identity();
    for e in &robot.elements()[..robot.base_end()] {
        if let Source::Param(p) = e.source {
            b *= elem(e.motion, e.axis, v[p]);
        }
    }
    b
}

impl Robot {
    /// This URDF chain with the kinematics of `mdh`, a changed (e.g. calibrated) copy of [`Robot::to_mdh`] of it:
    /// the same joints, names, offsets and parameter names as this robot (identify flags and nominal values kept),
    /// placements, base and tool set so that the forward kinematics are those of `mdh` for every joint reading (to
    /// rounding); joint gains are `mdh`'s. A base or tool frame is added when `mdh` needs one this chain lacks.
    /// [`crate::robot_file::urdf::write`] then writes it into a copy of the original URDF file.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidModel`](crate::KinematicsError::InvalidModel) when this robot is not in the URDF
    /// link form or `mdh` does not have the parameters of this robot's MDH form (naming the first difference); the
    /// errors of [`Robot::from_urdf_spec`] for implausible values.
    pub fn with_mdh_kinematics(&self, mdh: &Robot) -> Result<Robot> {
        let spec = self.to_urdf_spec().ok_or_else(|| {
            invalid(format!(
                "with_mdh_kinematics: robot {:?} is not a URDF chain",
                self.name
            ))
        })?;
        let reference = self.to_mdh()?;
        let names = |r: &Robot| r.params.iter().map(|p| p.name.clone()).collect::<Vec<_>>();
        let (want, got) = (names(&reference), names(mdh));
        if want != got {
            let k = want.iter().zip(&got).position(|(a, b)| a != b);
            let what = match k {
                Some(k) => format!(
                    "parameter {} is `{}`, expected `{}`",
                    k + 1,
                    got[k],
                    want[k]
                ),
                None => format!("{} parameters, expected {}", got.len(), want.len()),
            };
            return Err(invalid(format!(
                "with_mdh_kinematics: the robot is not this chain's MDH form ({what})"
            )));
        }
        let (g, _) = joint_frames(self);
        let (h, _) = joint_frames(&reference);
        let (h2, tip2) = joint_frames(mdh);
        let n = g.len();
        // C_N = G_N⁻¹ H_N: URDF joint frame → MDH frame, constant along the motion
        let c: Vec<Isometry3<f64>> = (0..n).map(|i| g[i].inverse() * h[i]).collect();
        let g2: Vec<Isometry3<f64>> = (0..n).map(|i| h2[i] * c[i].inverse()).collect();
        // the base: URDF base ↔ MDH base by the same rule (both are rigid with the world)
        let c0 = base_pose(self).inverse() * base_pose(&reference);
        let base2 = base_pose(mdh) * c0.inverse();
        let mut joints = spec.joints.clone();
        let mut prev = base2;
        for (i, j) in joints.iter_mut().enumerate() {
            let rel = prev.inverse()
                * g2[i]
                * elem(
                    if self.joint_types[i] == super::JointType::Prismatic {
                        super::Motion::Translation
                    } else {
                        super::Motion::Rotation
                    },
                    Axis::Z,
                    -j.offset,
                );
            j.placement = placement_near(&rel, j.placement);
            j.gain = mdh
                .param_index(&format!("j{}.gain", i + 1))
                .map(|k| mdh.params[k].value)
                .unwrap_or(j.gain);
            prev = g2[i];
        }
        let tool = prev.inverse() * tip2;
        // a frame this chain lacks is added only when it is not the identity to rounding (1e-13 m and rad: far below
        // the 1e-12 the conversion keeps; the rotation angle read from the quaternion's vector part, which is exact
        // near the identity)
        let identity = |t: &Isometry3<f64>| {
            t.translation.vector.norm() <= 1e-13 && 2.0 * t.rotation.imag().norm() <= 1e-13
        };
        let base = if spec.base.is_some() || !identity(&base2) {
            Some(frame_pose(&base2))
        } else {
            None
        };
        let tool = if spec.tool.is_some() || !identity(&tool) {
            Some(frame_pose(&tool))
        } else {
            None
        };
        let mut r = Robot::from_urdf_spec(&UrdfChainSpec {
            joints,
            base,
            tool,
            ..spec
        })?;
        if let Some(gs) = mdh.gravity_spec() {
            // masses: this chain's own (its link frames are unchanged in kind), compliances from `mdh`
            if let Some(mut own) = self.gravity_spec() {
                own.compliance = gs.compliance;
                r = r.with_gravity(&own)?;
            }
        }
        for p in r.params.iter_mut() {
            if let Some(q) = self.params.iter().find(|q| q.name == p.name) {
                p.nominal = q.nominal;
                p.identify = q.identify;
            }
        }
        Ok(r)
    }
}
