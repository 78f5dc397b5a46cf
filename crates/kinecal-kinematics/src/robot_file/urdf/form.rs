//! The URDF link form as a small TOML document (`format = "kinecal-urdf-link-form"`): what a calibration result
//! stores for a URDF robot so that it can be rebuilt exactly, with the same parameters (docs/formats.md).
//!
//! ```toml
//! format = "kinecal-urdf-link-form"
//! name = "ur10e"
//! identify = ["j1.x", "j1.y"]          # parameters marked for identification
//! base = [x, y, z, rz, ry, rx]          # optional: world ← base link (m, rad)
//! tool = [x, y, z, rz, ry, rx]          # optional: last joint frame ← tip link
//! [[joints]]
//! name = "shoulder_pan_joint"           # the URDF joint's name
//! type = "revolute"                     # or "prismatic"
//! placement = [x, y, z, roll, pitch, yaw]
//! offset = 0.0
//! gain = 1.0
//! limits = [-6.28, 6.28]                # optional
//! ```
//!
//! SI units; numbers are written with Rust's shortest round-trip formatting, so a robot read back has bit-identical
//! parameter values.

use crate::error::{KinematicsError, Result};
use crate::robot::{FramePose, JointType, Robot, UrdfChainSpec, UrdfJointSpec};
use serde::Deserialize;
use std::fmt::Write as _;

/// The `format` value of a link-form document.
pub const LINK_FORM: &str = "kinecal-urdf-link-form";

fn num(x: f64) -> String {
    format!("{:?}", x + 0.0)
}

fn list(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", parts.join(", "))
}

fn quoted(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The link-form document of a robot in the URDF link form (current values and identify flags).
///
/// # Errors
/// [`KinematicsError::InvalidModel`] for a robot that is not in the URDF link form (a DH/MDH robot has a robot
/// file, [`crate::robot_file::to_toml`]) or that has a gravity model or backlash/periodic terms (not part of the
/// link form).
pub fn to_link_form(robot: &Robot) -> Result<String> {
    let spec = robot.to_urdf_spec().ok_or_else(|| {
        crate::error::invalid(format!(
            "robot {:?} is not a URDF chain: write it as a robot file",
            robot.name()
        ))
    })?;
    if robot.gravity().is_some() {
        return Err(crate::error::invalid(format!(
            "robot {:?}: the URDF link form does not hold a gravity model (masses, payload)",
            robot.name()
        )));
    }
    if robot.joint_terms().is_some() {
        return Err(crate::error::invalid(format!(
            "robot {:?}: the URDF link form does not hold backlash or periodic joint-error terms (jN.b, jN.h…); \
             convert the robot with to_mdh and write its robot file",
            robot.name()
        )));
    }
    let mut s = format!("format = \"{LINK_FORM}\"\nname = {}\n", quoted(&spec.name));
    let ident: Vec<String> = robot
        .parameters()
        .iter()
        .filter(|p| p.identify)
        .map(|p| quoted(&p.name))
        .collect();
    let _ = writeln!(s, "identify = [{}]", ident.join(", "));
    if let Some(b) = spec.base {
        let _ = writeln!(s, "base = {}", list(&b.to_array()));
    }
    if let Some(t) = spec.tool {
        let _ = writeln!(s, "tool = {}", list(&t.to_array()));
    }
    for j in &spec.joints {
        let _ = write!(
            s,
            "\n[[joints]]\nname = {}\ntype = \"{}\"\nplacement = {}\noffset = {}\ngain = {}\n",
            quoted(&j.name),
            j.joint_type.as_str(),
            list(&j.placement),
            num(j.offset),
            num(j.gain)
        );
        if let Some((lo, hi)) = j.limits {
            let _ = writeln!(s, "limits = {}", list(&[lo, hi]));
        }
    }
    Ok(s)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    format: String,
    name: String,
    #[serde(default)]
    identify: Vec<String>,
    base: Option<[f64; 6]>,
    tool: Option<[f64; 6]>,
    joints: Vec<JointDoc>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointDoc {
    name: String,
    #[serde(rename = "type")]
    kind: String,
    placement: [f64; 6],
    offset: f64,
    gain: f64,
    limits: Option<[f64; 2]>,
}

/// Read a link-form document back into the robot it describes; `path` names it in messages.
///
/// # Errors
/// [`KinematicsError::RobotFile`] naming `path`, the line and the field for a document that does not parse, has
/// another `format`, an unknown joint `type` or an unknown parameter in `identify`; the errors of
/// [`Robot::from_urdf_spec`] (bad values, naming the parameter).
pub fn parse_link_form(text: &str, path: &str) -> Result<Robot> {
    let fail = |line: Option<usize>, message: String| KinematicsError::RobotFile {
        path: path.to_string(),
        line,
        message,
    };
    let doc: Doc = toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        fail(line, e.message().trim().to_string())
    })?;
    if doc.format != LINK_FORM {
        return Err(fail(
            None,
            format!("`format` must be {LINK_FORM:?}, got {:?}", doc.format),
        ));
    }
    let mut joints = Vec::with_capacity(doc.joints.len());
    for (k, j) in doc.joints.into_iter().enumerate() {
        let joint_type = match j.kind.as_str() {
            "revolute" => JointType::Revolute,
            "prismatic" => JointType::Prismatic,
            other => {
                return Err(fail(
                    None,
                    format!(
                        "joints[{k}] ({:?}): `type` must be \"revolute\" or \"prismatic\", got {other:?}",
                        j.name
                    ),
                ))
            }
        };
        joints.push(UrdfJointSpec {
            name: j.name,
            joint_type,
            placement: j.placement,
            offset: j.offset,
            gain: j.gain,
            limits: j.limits.map(|[lo, hi]| (lo, hi)),
        });
    }
    let robot = Robot::from_urdf_spec(&UrdfChainSpec {
        name: doc.name,
        joints,
        base: doc.base.map(FramePose::from_array),
        tool: doc.tool.map(FramePose::from_array),
    })?;
    let mut marked = Vec::with_capacity(doc.identify.len());
    for n in &doc.identify {
        let i = robot
            .param_index(n)
            .map_err(|_| fail(None, format!("`identify`: no parameter named {n:?}")))?;
        marked.push(i);
    }
    robot.with_identify(&marked)
}
