//! Writing a calibrated chain back into a copy of its URDF file: only the changed `origin` numbers.

use super::{
    chain, child, from_placement, is_z, layout, origin, parse_doc, placement, spec_of, Joint,
};
use crate::error::Result;
use crate::robot::{JointType, Robot, UrdfChainSpec};
use nalgebra::{Isometry3, Vector3};
use std::ops::Range;

fn fmt3(v: [f64; 3]) -> String {
    let f = |x: f64| format!("{}", x + 0.0);
    format!("{} {} {}", f(v[0]), f(v[1]), f(v[2]))
}

/// A copy of the URDF text `original` with the chain from `base_link` to `tip_link` set to `robot`'s current values:
/// only the `origin` numbers of the joints whose parameters differ from the file's are rewritten (a joint offset is
/// folded into its origin), every other byte is kept. Loading the result gives the same kinematics as `robot` (to
/// rounding, ≤ 1e-12).
///
/// # Errors
/// As [`parse`](super::parse) for `original`;
/// [`KinematicsError::InvalidModel`](crate::KinematicsError::InvalidModel) if `robot` is not this chain (other joint
/// count or names), has a joint gain other than 1 (URDF has none), or a changed tool with no fixed joint after the
/// last moving joint to hold it.
pub fn write(
    original: &str,
    path: &str,
    base_link: &str,
    tip_link: &str,
    robot: &Robot,
) -> Result<String> {
    let doc = parse_doc(original, path)?;
    let c = chain(&doc, path, base_link, tip_link)?;
    let lay = layout(&c);
    let nominal = spec_of(&c, &lay);
    let Some(now) = robot.to_urdf_spec() else {
        return Err(crate::error::invalid(
            "only a robot read from a URDF file (the URDF link form) can be written back into one",
        ));
    };
    let names = |s: &UrdfChainSpec| s.joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>();
    if names(&now) != names(&nominal) {
        return Err(crate::error::invalid(format!(
            "the robot's joints {:?} are not the file's chain {:?}",
            names(&now),
            names(&nominal)
        )));
    }
    // (byte range to replace, new text), applied from the end.
    let mut edits: Vec<(Range<usize>, String)> = Vec::new();
    let mut set_origin = |j: &Joint<'_, '_>, p: [f64; 6]| -> Result<()> {
        let (xyz, rpy) = ([p[0], p[1], p[2]], [p[3], p[4], p[5]]);
        match child(j.node, "origin") {
            Some(on) => {
                for (attr, v, old) in [("xyz", xyz, j.xyz), ("rpy", rpy, j.rpy)] {
                    if v == old {
                        continue;
                    }
                    match on.attributes().find(|a| a.name() == attr) {
                        Some(a) => edits.push((a.range_value(), fmt3(v))),
                        None => {
                            // insert after the tag name
                            let at = on.range().start + "<origin".len();
                            edits.push((at..at, format!(" {attr}=\"{}\"", fmt3(v))));
                        }
                    }
                }
            }
            None => {
                let start = j.node.range().start;
                let gt = original[start..]
                    .find('>')
                    .map(|i| start + i + 1)
                    .ok_or_else(|| {
                        crate::error::invalid(format!(
                            "<joint name={:?}>: cannot find the end of its tag",
                            j.name
                        ))
                    })?;
                edits.push((
                    gt..gt,
                    format!("<origin xyz=\"{}\" rpy=\"{}\"/>", fmt3(xyz), fmt3(rpy)),
                ));
            }
        }
        Ok(())
    };
    let mut prev_a = Isometry3::identity();
    for (i, (k, a, f, plain)) in lay.moving.iter().enumerate() {
        let (n, j) = (&now.joints[i], &c.joints[*k]);
        if n.gain != 1.0 {
            return Err(crate::error::invalid(format!(
                "j{}.gain = {}: a URDF joint has no gain; fix the gain at 1 to export",
                i + 1,
                n.gain
            )));
        }
        if n.placement != nominal.joints[i].placement || n.offset != 0.0 {
            let off = if n.joint_type == JointType::Prismatic {
                Isometry3::translation(0.0, 0.0, n.offset)
            } else {
                Isometry3::rotation(Vector3::z() * n.offset)
            };
            if *plain && n.offset == 0.0 {
                set_origin(j, n.placement)?;
            } else {
                let o = prev_a * from_placement(n.placement) * off * a.inverse();
                set_origin(j, placement(&(f.inverse() * o)))?;
            }
        }
        prev_a = *a;
    }
    if now.tool != nominal.tool {
        let (Some(t), Some((&last, rest))) = (now.tool, lay.tail.split_last()) else {
            return Err(crate::error::invalid(
                "the tool frame changed but the chain has no fixed joint after its last moving joint to hold it",
            ));
        };
        let mut before = Isometry3::identity();
        for &k in rest {
            before *= origin(c.joints[k].xyz, c.joints[k].rpy);
        }
        let p = [t.x, t.y, t.z, t.rx, t.ry, t.rz];
        if rest.is_empty() && lay.moving.last().is_some_and(|m| is_z(c.joints[m.0].axis)) {
            set_origin(&c.joints[last], p)?;
        } else {
            let o = prev_a * from_placement(p);
            set_origin(&c.joints[last], placement(&(before.inverse() * o)))?;
        }
    }
    edits.sort_by_key(|e| std::cmp::Reverse(e.0.start));
    let mut out = original.to_string();
    for (r, s) in edits {
        out.replace_range(r, &s);
    }
    Ok(out)
}
