//! A new URDF text for any robot (DH, MDH, Hayati, URDF form).

use super::placement;
use crate::error::Result;
use crate::robot::{JointType, Robot};
use nalgebra::{Isometry3, Vector3};

/// A new URDF text for any robot (DH, MDH, Hayati, URDF form): links `base_link`, `link1` … and `tip_link`, one
/// joint per moving joint (named `joint1` …, about the axis of its element), the constant elements between joints
/// composed into the next joint's `origin` (a joint offset is folded into it, as URDF has none), the base frame as
/// a fixed joint `base_joint` from `world` and the tool (and the elements after the last joint) as a fixed joint
/// `tool_joint`. Loading it back (`world` → `tip_link`, or `base_link` → `tip_link` without a base frame) gives the
/// same kinematics (to rounding).
///
/// # Errors
/// [`KinematicsError::InvalidModel`](crate::KinematicsError::InvalidModel) for a joint gain other than 1 (URDF has
/// none).
pub fn to_urdf(robot: &Robot) -> Result<String> {
    use crate::robot::{Axis, Motion, Source};
    let v = robot.values();
    let elem = |motion: Motion, axis: Axis, x: f64| -> Isometry3<f64> {
        let mut d = Vector3::zeros();
        d[axis as usize] = 1.0;
        match motion {
            Motion::Translation => Isometry3::translation(d.x * x, d.y * x, d.z * x),
            Motion::Rotation => Isometry3::rotation(d * x),
        }
    };
    let f = |x: f64| format!("{}", x + 0.0);
    // The elements since the last joint: written as they are when they are exactly `Tx Ty Tz Rz Ry Rx` (a URDF
    // placement, a base or tool frame) — composing and decomposing would lose digits near pitch = ±π/2.
    let direct = |seg: &[(Motion, Axis, f64)]| -> Option<[f64; 6]> {
        use Axis::*;
        use Motion::*;
        let want = [
            (Translation, X),
            (Translation, Y),
            (Translation, Z),
            (Rotation, Z),
            (Rotation, Y),
            (Rotation, X),
        ];
        (seg.len() == 6 && seg.iter().zip(want).all(|(e, w)| (e.0, e.1) == w))
            .then(|| [seg[0].2, seg[1].2, seg[2].2, seg[5].2, seg[4].2, seg[3].2])
    };
    let origin_tag = |t: &Isometry3<f64>, seg: &[(Motion, Axis, f64)]| {
        let p = direct(seg).unwrap_or_else(|| placement(t));
        format!(
            "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
            f(p[0]),
            f(p[1]),
            f(p[2]),
            f(p[3]),
            f(p[4]),
            f(p[5])
        )
    };
    let mut out = format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"{}\">\n",
        robot.name()
    );
    let base_link = if robot.has_base() {
        "world"
    } else {
        "base_link"
    };
    out.push_str(&format!("  <link name=\"{base_link}\"/>\n"));
    let mut acc = Isometry3::identity();
    let mut seg: Vec<(Motion, Axis, f64)> = Vec::new();
    let mut parent = base_link.to_string();
    let mut j = 0usize;
    let elements = robot.elements();
    for (k, e) in elements.iter().enumerate() {
        if robot.has_base() && k == robot.base_end() {
            out.push_str(&format!(
                "  <link name=\"base_link\"/>\n  <joint name=\"base_joint\" type=\"fixed\">\n    <parent link=\"world\"/>\n    <child link=\"base_link\"/>\n    {}\n  </joint>\n",
                origin_tag(&acc, &seg)
            ));
            acc = Isometry3::identity();
            seg.clear();
            parent = "base_link".into();
        }
        match e.source {
            Source::Param(p) => {
                acc *= elem(e.motion, e.axis, v[p]);
                seg.push((e.motion, e.axis, v[p]));
            }
            Source::Joint { offset, gain, .. } => {
                if v[gain] != 1.0 {
                    return Err(crate::error::invalid(format!(
                        "joint {}: gain {} — a URDF joint has no gain",
                        j + 1,
                        v[gain]
                    )));
                }
                j += 1;
                let (ty, lim) = match (robot.joint_types()[j - 1], robot.joint_limits()[j - 1]) {
                    (JointType::Prismatic, l) => ("prismatic", l),
                    (_, Some(l)) => ("revolute", Some(l)),
                    (_, None) => ("continuous", None),
                };
                let limit = match lim {
                    Some((lo, hi)) => format!(
                        "\n    <limit lower=\"{}\" upper=\"{}\" effort=\"0\" velocity=\"0\"/>",
                        f(lo),
                        f(hi)
                    ),
                    None if ty == "prismatic" => {
                        "\n    <limit lower=\"-1\" upper=\"1\" effort=\"0\" velocity=\"0\"/>"
                            .to_string()
                    }
                    None => String::new(),
                };
                let axis = ["1 0 0", "0 1 0", "0 0 1"][e.axis as usize];
                out.push_str(&format!(
                    "  <link name=\"link{j}\"/>\n  <joint name=\"joint{j}\" type=\"{ty}\">\n    <parent link=\"{parent}\"/>\n    <child link=\"link{j}\"/>\n    {}\n    <axis xyz=\"{axis}\"/>{limit}\n  </joint>\n",
                    origin_tag(&acc, &seg)
                ));
                // motion(q + offset) = motion(q) · motion(offset): the offset starts the next origin
                acc = elem(e.motion, e.axis, v[offset]);
                seg.clear();
                if v[offset] != 0.0 {
                    seg.push((e.motion, e.axis, v[offset]));
                }
                parent = format!("link{j}");
            }
        }
    }
    out.push_str(&format!(
        "  <link name=\"tip_link\"/>\n  <joint name=\"tool_joint\" type=\"fixed\">\n    <parent link=\"{parent}\"/>\n    <child link=\"tip_link\"/>\n    {}\n  </joint>\n</robot>\n",
        origin_tag(&acc, &seg)
    ));
    Ok(out)
}
