//! URDF in and out: the serial chain between two named links of a URDF file as a [`Robot`] in the URDF link form
//! (`robot/urdf.rs`), and a calibrated chain written back into a copy of the original file.
//!
//! The XML is parsed by `roxmltree` (which keeps every node's and attribute's byte range, so that export can replace
//! exactly the numbers that changed and leave every other byte as it was).
//!
//! Import: the joints from `base_link` to `tip_link` are followed through their `parent`/`child` links; fixed joints
//! are folded into the next moving joint's placement (or, after the last moving joint, into the tool frame
//! `tool.*`); `revolute`, `continuous` and `prismatic` joints become moving joints with their `limit`s (continuous:
//! none). `floating` and `planar` joints, `mimic` joints in the chain, a link that is the child of two joints (a
//! closed loop), unknown links and malformed XML are refused with [`KinematicsError::RobotFile`] naming the file,
//! line and element.
//!
//! Export: per moving joint whose parameters changed, the joint's `origin` is rewritten (its offset folded in:
//! URDF has no joint offset); a changed tool is written into the last fixed joint of the chain. The base frame
//! (world ← base link, an instrument frame) is not part of the file and is not written.
//!
//! The link form itself (every parameter, base and tool included) is also written as a small TOML document
//! (`form.rs`, [`to_link_form`]): what a calibration result stores to rebuild a URDF robot exactly.

use crate::error::{KinematicsError, Result};
use crate::robot::{FramePose, JointType, Robot, UrdfChainSpec, UrdfJointSpec};

mod form;
mod new;
mod write;

pub use form::{parse_link_form, to_link_form, LINK_FORM};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
pub use new::to_urdf;
pub use write::write;

/// One URDF `<joint>` as read.
struct Joint<'a, 'i> {
    node: roxmltree::Node<'a, 'i>,
    name: String,
    kind: String,
    parent: String,
    child: String,
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: [f64; 3],
    limits: Option<(f64, f64)>,
    mimic: bool,
}

/// The chain between two links: its joints, base to tip.
struct Chain<'a, 'i> {
    name: String,
    joints: Vec<Joint<'a, 'i>>,
}

fn fail(
    doc: Option<&roxmltree::Document<'_>>,
    path: &str,
    pos: usize,
    msg: String,
) -> KinematicsError {
    KinematicsError::RobotFile {
        path: path.to_string(),
        line: doc.map(|d| d.text_pos_at(pos).row as usize),
        message: msg,
    }
}

fn numbers<const N: usize>(
    doc: &roxmltree::Document<'_>,
    path: &str,
    node: roxmltree::Node<'_, '_>,
    attr: &str,
    what: &str,
    default: [f64; N],
) -> Result<[f64; N]> {
    let Some(s) = node.attribute(attr) else {
        return Ok(default);
    };
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|t| t.parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| {
            fail(
                Some(doc),
                path,
                node.range().start,
                format!("{what}: `{attr}` must be {N} numbers, got {s:?}"),
            )
        })?;
    if v.len() != N || v.iter().any(|x| !x.is_finite()) {
        return Err(fail(
            Some(doc),
            path,
            node.range().start,
            format!("{what}: `{attr}` must be {N} finite numbers, got {s:?}"),
        ));
    }
    let mut out = [0.0; N];
    out.copy_from_slice(&v);
    Ok(out)
}

fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

/// The chain from `base_link` to `tip_link` of a parsed URDF document.
fn chain<'a, 'i>(
    doc: &'a roxmltree::Document<'i>,
    path: &str,
    base_link: &str,
    tip_link: &str,
) -> Result<Chain<'a, 'i>> {
    let root = doc.root_element();
    if !root.has_tag_name("robot") {
        return Err(fail(
            Some(doc),
            path,
            root.range().start,
            format!(
                "the root element must be <robot>, got <{}>",
                root.tag_name().name()
            ),
        ));
    }
    let links: Vec<&str> = root
        .children()
        .filter(|c| c.has_tag_name("link"))
        .filter_map(|c| c.attribute("name"))
        .collect();
    for (arg, l) in [("base_link", base_link), ("tip_link", tip_link)] {
        if !links.contains(&l) {
            return Err(fail(
                None,
                path,
                0,
                format!(
                    "`{arg}`: no <link name={l:?}> in the file; its links are {}",
                    links.join(", ")
                ),
            ));
        }
    }
    let mut joints: Vec<Joint<'a, 'i>> = Vec::new();
    for n in root.children().filter(|c| c.has_tag_name("joint")) {
        let name = n.attribute("name").unwrap_or("").to_string();
        let what = format!("<joint name={name:?}>");
        let at = n.range().start;
        let link_of = |tag: &str| -> Result<String> {
            child(n, tag)
                .and_then(|c| c.attribute("link"))
                .map(str::to_string)
                .ok_or_else(|| {
                    fail(
                        Some(doc),
                        path,
                        at,
                        format!("{what}: needs <{tag} link=\"…\"/>"),
                    )
                })
        };
        let (parent, childl) = (link_of("parent")?, link_of("child")?);
        let (xyz, rpy) = match child(n, "origin") {
            Some(o) => (
                numbers(doc, path, o, "xyz", &what, [0.0; 3])?,
                numbers(doc, path, o, "rpy", &what, [0.0; 3])?,
            ),
            None => ([0.0; 3], [0.0; 3]),
        };
        let axis = match child(n, "axis") {
            Some(a) => numbers(doc, path, a, "xyz", &what, [1.0, 0.0, 0.0])?,
            None => [1.0, 0.0, 0.0],
        };
        let limits = match child(n, "limit") {
            Some(l) if l.attribute("lower").is_some() || l.attribute("upper").is_some() => {
                let [lo] = numbers(doc, path, l, "lower", &what, [0.0])?;
                let [hi] = numbers(doc, path, l, "upper", &what, [0.0])?;
                Some((lo, hi))
            }
            _ => None,
        };
        joints.push(Joint {
            node: n,
            kind: n.attribute("type").unwrap_or("").to_string(),
            mimic: child(n, "mimic").is_some(),
            name,
            parent,
            child: childl,
            xyz,
            rpy,
            axis,
            limits,
        });
    }
    // Each link is the child of at most one joint, or the kinematic graph has a closed loop.
    for (i, j) in joints.iter().enumerate() {
        if let Some(k) = joints[..i].iter().find(|k| k.child == j.child) {
            return Err(fail(
                Some(doc),
                path,
                j.node.range().start,
                format!(
                    "closed loop: link {:?} is the child of <joint name={:?}> and <joint name={:?}>; only serial \
                     chains (trees) are supported",
                    j.child, k.name, j.name
                ),
            ));
        }
    }
    // Walk up from the tip.
    let mut up = Vec::new();
    let mut link = tip_link.to_string();
    while link != base_link {
        let Some(k) = joints.iter().position(|j| j.child == link) else {
            return Err(fail(
                None,
                path,
                0,
                format!("`tip_link` {tip_link:?} is not below `base_link` {base_link:?} (link {link:?} has no parent joint)"),
            ));
        };
        if up.contains(&k) {
            return Err(fail(
                Some(doc),
                path,
                joints[k].node.range().start,
                format!("closed loop through <joint name={:?}>", joints[k].name),
            ));
        }
        up.push(k);
        link = joints[k].parent.clone();
    }
    up.reverse();
    let mut taken: Vec<Option<Joint<'a, 'i>>> = joints.into_iter().map(Some).collect();
    let chain: Vec<Joint<'a, 'i>> = up.iter().filter_map(|&k| taken[k].take()).collect();
    for j in &chain {
        let what = format!("<joint name={:?}>", j.name);
        let at = j.node.range().start;
        match j.kind.as_str() {
            "fixed" | "revolute" | "continuous" | "prismatic" => {}
            "floating" | "planar" => {
                return Err(fail(
                    Some(doc),
                    path,
                    at,
                    format!("{what}: {} joints are not supported in a calibrated serial chain", j.kind),
                ))
            }
            other => {
                return Err(fail(
                    Some(doc),
                    path,
                    at,
                    format!(
                        "{what}: type must be \"revolute\", \"continuous\", \"prismatic\" or \"fixed\", got {other:?}"
                    ),
                ))
            }
        }
        if j.mimic {
            return Err(fail(
                Some(doc),
                path,
                at,
                format!("{what}: mimic joints are not supported (the joint follows another one)"),
            ));
        }
        if j.kind != "fixed" {
            let a = j.axis;
            if (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt() < 1e-9 {
                return Err(fail(Some(doc), path, at, format!("{what}: `axis` is zero")));
            }
        }
    }
    if chain.iter().all(|j| j.kind == "fixed") {
        return Err(fail(
            None,
            path,
            0,
            format!("no moving joint between {base_link:?} and {tip_link:?}"),
        ));
    }
    Ok(Chain {
        name: root.attribute("name").unwrap_or("urdf").to_string(),
        joints: chain,
    })
}

fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// A rotation taking z onto the unit `axis`: exact for the six signed coordinate axes (chosen so that the placement
/// angles stay away from pitch = ±π/2), the shortest rotation otherwise.
fn axis_frame(axis: [f64; 3]) -> Isometry3<f64> {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let a = [axis[0] / n, axis[1] / n, axis[2] / n];
    let m = |r: [f64; 9]| {
        Some(Rotation3::from_matrix_unchecked(Matrix3::new(
            r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8],
        )))
    };
    let rot = match a {
        [0.0, 0.0, 1.0] => m([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
        [0.0, 0.0, -1.0] => m([1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]),
        [0.0, 1.0, 0.0] => m([1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0]),
        [0.0, -1.0, 0.0] => m([1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0]),
        [1.0, 0.0, 0.0] => m([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
        [-1.0, 0.0, 0.0] => m([0.0, 0.0, -1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
        _ => None,
    }
    .unwrap_or_else(|| {
        let v = Vector3::from(a);
        Rotation3::rotation_between(&Vector3::z(), &v)
            .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI))
    });
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// `[x, y, z, roll, pitch, yaw]` of an isometry (URDF rpy).
/// `[x, y, z, roll, pitch, yaw]` of an isometry (yaw first, then pitch and roll from the rest: accurate for every
/// rotation, also at pitch = ±π/2 where a direct read of the three angles from the matrix loses them).
fn placement(t: &Isometry3<f64>) -> [f64; 6] {
    let f = crate::robot::frame_pose(t);
    [f.x, f.y, f.z, f.rx, f.ry, f.rz]
}

fn from_placement(p: [f64; 6]) -> Isometry3<f64> {
    origin([p[0], p[1], p[2]], [p[3], p[4], p[5]])
}

/// Per moving joint: (index into the chain's joints, axis frame `A`, fixed prefix `F` before its origin, whether
/// the placement is the origin itself: no prefix, and `A` of this and the previous joint the identity); and the fixed
/// tail after the last moving joint (indices).
///
/// Plain placements are copied, not composed and decomposed: near pitch = ±π/2 (URDFs have `rpy="0 1.5708 0"`)
/// the roll and yaw read back from a rotation matrix lose digits (2·10⁻¹¹ m at the tip of a Gen3 lite).
struct Layout {
    moving: Vec<(usize, Isometry3<f64>, Isometry3<f64>, bool)>,
    tail: Vec<usize>,
}

fn is_z(axis: [f64; 3]) -> bool {
    axis[0] == 0.0 && axis[1] == 0.0 && axis[2] > 0.0
}

fn layout(c: &Chain<'_, '_>) -> Layout {
    let mut moving = Vec::new();
    let mut prefix = Isometry3::identity();
    let mut tail = Vec::new();
    let mut prev_z = true;
    for (k, j) in c.joints.iter().enumerate() {
        if j.kind == "fixed" {
            prefix *= origin(j.xyz, j.rpy);
            tail.push(k);
        } else {
            let plain = prev_z && tail.is_empty() && is_z(j.axis);
            moving.push((k, axis_frame(j.axis), prefix, plain));
            prefix = Isometry3::identity();
            tail.clear();
            prev_z = is_z(j.axis);
        }
    }
    Layout { moving, tail }
}

/// The URDF-form description of a chain.
fn spec_of(c: &Chain<'_, '_>, lay: &Layout) -> UrdfChainSpec {
    let mut prev_a = Isometry3::identity();
    let mut joints = Vec::new();
    for (k, a, f, plain) in &lay.moving {
        let j = &c.joints[*k];
        let o = f * origin(j.xyz, j.rpy);
        let p = prev_a.inverse() * o * a;
        let placement = if *plain {
            [j.xyz[0], j.xyz[1], j.xyz[2], j.rpy[0], j.rpy[1], j.rpy[2]]
        } else {
            placement(&p)
        };
        joints.push(UrdfJointSpec {
            name: j.name.clone(),
            joint_type: if j.kind == "prismatic" {
                JointType::Prismatic
            } else {
                JointType::Revolute
            },
            placement,
            offset: 0.0,
            gain: 1.0,
            limits: if j.kind == "continuous" {
                None
            } else {
                j.limits
            },
        });
        prev_a = *a;
    }
    let tool = (!lay.tail.is_empty()).then(|| {
        let mut t = Isometry3::identity();
        for &k in &lay.tail {
            t *= origin(c.joints[k].xyz, c.joints[k].rpy);
        }
        let p = match lay.tail.as_slice() {
            [k] if lay.moving.last().is_some_and(|m| is_z(c.joints[m.0].axis)) => {
                let j = &c.joints[*k];
                [j.xyz[0], j.xyz[1], j.xyz[2], j.rpy[0], j.rpy[1], j.rpy[2]]
            }
            _ => placement(&(prev_a.inverse() * t)),
        };
        // tool frame: Tx Ty Tz Rz(rz) Ry(ry) Rx(rx) = xyz + URDF rpy with rz = yaw, ry = pitch, rx = roll
        FramePose {
            x: p[0],
            y: p[1],
            z: p[2],
            rz: p[5],
            ry: p[4],
            rx: p[3],
        }
    });
    UrdfChainSpec {
        name: c.name.clone(),
        joints,
        base: None,
        tool,
    }
}

fn parse_doc<'i>(text: &'i str, path: &str) -> Result<roxmltree::Document<'i>> {
    roxmltree::Document::parse(text).map_err(|e| KinematicsError::RobotFile {
        path: path.to_string(),
        line: Some(e.pos().row as usize),
        message: format!("malformed XML: {e}"),
    })
}

/// The serial chain from `base_link` to `tip_link` of the URDF text `text` (`path` names it in messages).
///
/// # Errors
/// [`KinematicsError::RobotFile`] naming the file, line and element: malformed XML, an unknown link, a tip not
/// below the base, a closed loop, a `floating`/`planar`/`mimic` joint in the chain, a bad number.
///
/// # Example
/// ```
/// let urdf = r#"<robot name="r"><link name="a"/><link name="b"/>
///   <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
///     <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
/// </robot>"#;
/// let robot = kinecal_kinematics::robot_file::urdf::parse(urdf, "r.urdf", "a", "b").unwrap();
/// assert_eq!(robot.n_joints(), 1);
/// assert_eq!(robot.parameters()[robot.param_index("j1.z").unwrap()].value, 0.3);
/// ```
pub fn parse(text: &str, path: &str, base_link: &str, tip_link: &str) -> Result<Robot> {
    let doc = parse_doc(text, path)?;
    let c = chain(&doc, path, base_link, tip_link)?;
    let spec = spec_of(&c, &layout(&c));
    Robot::from_urdf_spec(&spec).map_err(|e| KinematicsError::RobotFile {
        path: path.to_string(),
        line: None,
        message: e.to_string(),
    })
}

/// [`parse`] of the file at `path`.
///
/// # Errors
/// As [`parse`], and [`KinematicsError::RobotFile`] if the file cannot be read.
pub fn load(path: &std::path::Path, base_link: &str, tip_link: &str) -> Result<Robot> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| KinematicsError::RobotFile {
        path: p.clone(),
        line: None,
        message: format!("cannot read the file: {e}"),
    })?;
    parse(&text, &p, base_link, tip_link)
}
