//! The URDF link form: a serial chain whose every moving joint is placed by six numbers (`xyz` and URDF `rpy`) in
//! the previous joint's frame and turns (or slides) about its own z axis.
//!
//! A URDF joint turns about an arbitrary unit `axis` of its child link. The importer
//! ([`crate::robot_file::urdf`]) chooses, per joint, a constant rotation `A` taking z onto that axis and places the
//! *joint frame* `J = origin · A` (z along the axis); the joint is then the elementary `Rz(q)` (revolute) or `Tz(q)`
//! (prismatic), and `Aᵀ` is folded into the next joint's placement (or the tool). So the compiled chain is, per joint,
//! `Tx Ty Tz Rz(yaw) Ry(pitch) Rx(roll)` then the joint element — the same elementary-transform sequence as every
//! other robot, no extra operations, and DH/MDH robots are untouched. For a joint about `+z` with no fixed joints
//! before it, the six placement numbers are the URDF `origin` itself.
//!
//! Parameters of joint N (1-based moving joint): `jN.x, jN.y, jN.z` (m), `jN.roll, jN.pitch, jN.yaw` (rad, URDF
//! order: `R = Rz(yaw) Ry(pitch) Rx(roll)`), `jN.offset` (rad or m, added to the joint reading), `jN.gain`
//! (dimensionless, fixed by default). Placements and offsets are marked for identification; the engine's analysis
//! reduces them to an identifiable base set.

use super::build::check_plausible;
use super::{Axis, Convention, Element, FramePose, JointType, LinkParams, Motion, Parameter};
use super::{Robot, Source, Unit};
use crate::error::{invalid_field, KinematicsError, Result};

/// One moving joint of a URDF chain, in the joint-frame form (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfJointSpec {
    /// The URDF joint's name (for messages and export).
    pub name: String,
    /// Revolute (also URDF `continuous`) or prismatic.
    pub joint_type: JointType,
    /// Placement of the joint frame in the previous joint frame: `[x, y, z, roll, pitch, yaw]` (m, rad).
    pub placement: [f64; 6],
    /// Constant added to the joint reading (rad or m).
    pub offset: f64,
    /// Joint gain.
    pub gain: f64,
    /// Limits of the joint reading (rad or m), if known.
    pub limits: Option<(f64, f64)>,
}

/// A serial chain in the URDF link form.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfChainSpec {
    /// Model name (the URDF robot's name).
    pub name: String,
    /// The moving joints, base to tip.
    pub joints: Vec<UrdfJointSpec>,
    /// World ← base link; `None` means identity and no base parameters.
    pub base: Option<FramePose>,
    /// Last joint frame ← tip link (the fixed joints after the last moving joint); `None`: none.
    pub tool: Option<FramePose>,
}

/// Parameter names of a placement, in element order after the translations: yaw, pitch, roll.
const PLACEMENT: [(&str, Motion, Axis, Unit); 6] = [
    ("x", Motion::Translation, Axis::X, Unit::Metre),
    ("y", Motion::Translation, Axis::Y, Unit::Metre),
    ("z", Motion::Translation, Axis::Z, Unit::Metre),
    ("yaw", Motion::Rotation, Axis::Z, Unit::Radian),
    ("pitch", Motion::Rotation, Axis::Y, Unit::Radian),
    ("roll", Motion::Rotation, Axis::X, Unit::Radian),
];

/// Index into `[x, y, z, roll, pitch, yaw]` of each [`PLACEMENT`] entry.
const PLACEMENT_AT: [usize; 6] = [0, 1, 2, 5, 4, 3];

/// Append a parameter after checking its value; its index.
fn param(params: &mut Vec<Parameter>, name: String, unit: Unit, v: f64, id: bool) -> Result<usize> {
    if !v.is_finite() {
        return Err(KinematicsError::NonFinite {
            location: format!("parameter `{name}`"),
            what: name,
            value: v,
        });
    }
    check_plausible(&name, v, unit, || format!("parameter `{name}`"))?;
    params.push(Parameter {
        name,
        unit,
        nominal: v,
        value: v,
        identify: id,
    });
    Ok(params.len() - 1)
}

/// A base or tool frame `Tx Ty Tz Rz Ry Rx` (parameters `<prefix>.x … <prefix>.rx`, fixed by default).
fn frame(
    params: &mut Vec<Parameter>,
    elements: &mut Vec<Element>,
    prefix: &str,
    f: FramePose,
) -> Result<()> {
    let v = f.to_array();
    let spec = [
        ("x", Motion::Translation, Axis::X, Unit::Metre),
        ("y", Motion::Translation, Axis::Y, Unit::Metre),
        ("z", Motion::Translation, Axis::Z, Unit::Metre),
        ("rz", Motion::Rotation, Axis::Z, Unit::Radian),
        ("ry", Motion::Rotation, Axis::Y, Unit::Radian),
        ("rx", Motion::Rotation, Axis::X, Unit::Radian),
    ];
    for (i, (n, motion, axis, unit)) in spec.into_iter().enumerate() {
        let p = param(params, format!("{prefix}.{n}"), unit, v[i], false)?;
        elements.push(Element {
            motion,
            axis,
            source: Source::Param(p),
        });
    }
    Ok(())
}

impl Robot {
    /// Build a robot in the URDF link form (see the module documentation for the parameters).
    ///
    /// # Errors
    /// [`KinematicsError::InvalidField`] naming the field (`joints` for no moving joint, `jN.limits` for bad
    /// limits, `jN.joint_type` for a fixed joint); [`KinematicsError::NonFinite`] or
    /// [`KinematicsError::Implausible`] naming the parameter.
    pub fn from_urdf_spec(spec: &UrdfChainSpec) -> Result<Robot> {
        if spec.joints.is_empty() {
            return Err(invalid_field(
                "joints",
                "a URDF chain needs at least one moving (revolute, continuous or prismatic) joint",
            ));
        }
        let mut params: Vec<Parameter> = Vec::new();
        let mut elements: Vec<Element> = Vec::new();
        if let Some(b) = spec.base {
            frame(&mut params, &mut elements, "base", b)?;
        }
        let base_end = elements.len();
        let mut links = Vec::with_capacity(spec.joints.len());
        let mut limits = Vec::with_capacity(spec.joints.len());
        let mut joint_types = Vec::with_capacity(spec.joints.len());
        for (j, js) in spec.joints.iter().enumerate() {
            let n = j + 1;
            let field = |k: &str| format!("j{n}.{k}");
            if js.joint_type == JointType::Fixed {
                return Err(invalid_field(
                    field("joint_type"),
                    format!(
                        "joint {:?}: fixed joints are folded into the placements, not listed",
                        js.name
                    ),
                ));
            }
            if let Some((lo, hi)) = js.limits {
                if !(lo.is_finite() && hi.is_finite()) || lo > hi {
                    return Err(invalid_field(
                        field("limits"),
                        format!(
                            "joint {:?}: limits must be finite and ordered, got [{lo}, {hi}]",
                            js.name
                        ),
                    ));
                }
            }
            let gain = param(
                &mut params,
                field("gain"),
                Unit::Dimensionless,
                js.gain,
                false,
            )?;
            let mut at = [0usize; 6];
            for (k, (nm, motion, axis, unit)) in PLACEMENT.into_iter().enumerate() {
                let v = js.placement[PLACEMENT_AT[k]];
                let p = param(&mut params, field(nm), unit, v, true)?;
                at[PLACEMENT_AT[k]] = p;
                elements.push(Element {
                    motion,
                    axis,
                    source: Source::Param(p),
                });
            }
            let rev = js.joint_type == JointType::Revolute;
            let unit = if rev { Unit::Radian } else { Unit::Metre };
            let offset = param(&mut params, field("offset"), unit, js.offset, true)?;
            elements.push(Element {
                motion: if rev {
                    Motion::Rotation
                } else {
                    Motion::Translation
                },
                axis: Axis::Z,
                source: Source::Joint {
                    joint: j,
                    offset,
                    gain,
                },
            });
            // The DH-named slots are filled with the placement indices (a: x, alpha: roll, d: z, theta: offset)
            // so that code walking the links finds valid indices; the URDF form is read back through
            // `Robot::to_urdf_spec`.
            links.push(LinkParams {
                joint_type: js.joint_type,
                a: at[0],
                alpha: at[3],
                d: at[2],
                theta: offset,
                beta: None,
                gain: Some(gain),
                joint: Some(j),
            });
            limits.push(js.limits);
            joint_types.push(js.joint_type);
        }
        let tool_start = elements.len();
        let tool_param = params.len();
        if let Some(t) = spec.tool {
            frame(&mut params, &mut elements, "tool", t)?;
        }
        Ok(Robot {
            name: spec.name.clone(),
            convention: Convention::Urdf,
            params,
            elements,
            links,
            n_joints: spec.joints.len(),
            limits,
            joint_types,
            base_end,
            tool_start,
            has_base: spec.base.is_some(),
            has_tool: spec.tool.is_some(),
            urdf_joint_names: Some(spec.joints.iter().map(|j| j.name.clone()).collect()),
            tool_param,
            gravity: None,
            terms: None,
        })
    }

    /// The URDF-form description of this robot (current values), or `None` for a DH/MDH robot.
    pub fn to_urdf_spec(&self) -> Option<UrdfChainSpec> {
        let names = self.urdf_joint_names.as_ref()?;
        let v = |name: &str| {
            self.params
                .iter()
                .find(|p| p.name == name)
                .map(|p| p.value)
                .unwrap_or(0.0)
        };
        let frame = |prefix: &str| {
            FramePose::from_array(
                ["x", "y", "z", "rz", "ry", "rx"].map(|k| v(&format!("{prefix}.{k}"))),
            )
        };
        let joints = names
            .iter()
            .enumerate()
            .map(|(j, name)| {
                let n = j + 1;
                let f = |k: &str| v(&format!("j{n}.{k}"));
                UrdfJointSpec {
                    name: name.clone(),
                    joint_type: self.joint_types[j],
                    placement: ["x", "y", "z", "roll", "pitch", "yaw"].map(f),
                    offset: f("offset"),
                    gain: f("gain"),
                    limits: self.limits[j],
                }
            })
            .collect();
        Some(UrdfChainSpec {
            name: self.name.clone(),
            joints,
            base: self.has_base.then(|| frame("base")),
            tool: self.has_tool.then(|| frame("tool")),
        })
    }
}
