//! Building a [`Robot`] from its [`RobotSpec`]: the one place a robot description is validated (every error names the
//! field, in the parameter vocabulary: `j3.beta`, `j2.limits`, `base.x`, `links`), and its compilation into the
//! elementary-transform sequence with one named parameter per geometric quantity.

use super::{Axis, Element, LinkParams, Motion, Parameter, Robot, Source};
use super::{Convention, FramePose, JointType, LinkSpec, RobotSpec, Unit};
use crate::error::{invalid_field, KinematicsError, Result};

/// `v` is finite, or the error naming the field `what` and where it is (`link 3`, `the base frame`).
fn check_finite(what: &str, v: f64, location: &str) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(KinematicsError::NonFinite {
            what: what.to_string(),
            location: location.to_string(),
            value: v,
        })
    }
}

/// `|v|` within the plausible range of `unit`, or the error naming `what`.
pub(crate) fn check_plausible(
    what: &str,
    v: f64,
    unit: Unit,
    location: impl FnOnce() -> String,
) -> Result<()> {
    let limit = unit.plausible_limit();
    if v.abs() <= limit {
        Ok(())
    } else {
        Err(KinematicsError::Implausible {
            what: what.to_string(),
            location: location(),
            value: v,
            limit,
            unit: unit.symbol(),
        })
    }
}

/// The checks of link `n` (1-based) that are not about one value: β only on modified-DH links, no gain or limits on
/// a fixed link, limits finite and ordered.
fn check_link(n: usize, l: &LinkSpec, convention: Convention) -> Result<()> {
    let field = |k: &str| format!("j{n}.{k}");
    if l.beta.is_some() && convention == Convention::Dh {
        return Err(invalid_field(
            field("beta"),
            "a Hayati beta is only defined for modified DH (convention \"mdh\") links",
        ));
    }
    let fixed = l.joint_type == JointType::Fixed;
    if fixed && l.gain != 1.0 {
        return Err(invalid_field(
            field("gain"),
            format!("a fixed link has no joint gain (got {}, must be 1)", l.gain),
        ));
    }
    if let Some((lo, hi)) = l.limits {
        if fixed {
            return Err(invalid_field(
                field("limits"),
                "a fixed link has no joint limits",
            ));
        }
        for v in [lo, hi] {
            check_finite(&field("limits"), v, &format!("link {n}"))?;
        }
        if lo > hi {
            let unit = if l.joint_type == JointType::Prismatic {
                "m"
            } else {
                "rad"
            };
            return Err(invalid_field(
                field("limits"),
                format!("the lower limit {lo} {unit} is above the upper limit {hi} {unit}"),
            ));
        }
    }
    Ok(())
}

struct Builder {
    params: Vec<Parameter>,
    elements: Vec<Element>,
}

impl Builder {
    fn param(
        &mut self,
        name: String,
        location: &str,
        unit: Unit,
        value: f64,
        identify: bool,
    ) -> Result<usize> {
        check_finite(&name, value, location)?;
        check_plausible(&name, value, unit, || location.to_string())?;
        self.params.push(Parameter {
            name,
            unit,
            nominal: value,
            value,
            identify,
        });
        Ok(self.params.len() - 1)
    }
    fn elem(&mut self, motion: Motion, axis: Axis, source: Source) {
        self.elements.push(Element {
            motion,
            axis,
            source,
        });
    }
    fn frame(&mut self, prefix: &str, location: &str, f: FramePose) -> Result<()> {
        use Axis::*;
        use Motion::*;
        let v = f.to_array();
        let spec = [
            ("x", Translation, X, Unit::Metre),
            ("y", Translation, Y, Unit::Metre),
            ("z", Translation, Z, Unit::Metre),
            ("rz", Rotation, Z, Unit::Radian),
            ("ry", Rotation, Y, Unit::Radian),
            ("rx", Rotation, X, Unit::Radian),
        ];
        for (i, (n, m, a, u)) in spec.into_iter().enumerate() {
            let p = self.param(format!("{prefix}.{n}"), location, u, v[i], false)?;
            self.elem(m, a, Source::Param(p));
        }
        Ok(())
    }
}

impl Robot {
    /// Build a robot from its description.
    ///
    /// Every link gets the parameters `jN.a`, `jN.alpha`, `jN.d`, `jN.theta` (N is the 1-based link number), plus
    /// `jN.beta` when given and `jN.gain` for moving joints. By default the link geometry (a, α, d, θ, β) is marked
    /// for identification; gains, base and tool are fixed. Use [`Robot::with_identify`] to change that.
    ///
    /// This is the one place a robot description is validated; the robot file reader adds the file and line.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidField`] naming the field (`links` for no links or no moving joint; `jN.beta` for a
    /// β on a standard-DH link; `jN.gain` for a gain other than 1 on a fixed link; `jN.limits` for limits on a fixed
    /// link or a lower limit above the upper one); [`KinematicsError::NonFinite`] naming the parameter (or
    /// `jN.limits`) for a NaN or infinite value.
    pub fn new(spec: &RobotSpec) -> Result<Robot> {
        use Axis::*;
        use Motion::*;
        if spec.links.is_empty() {
            return Err(invalid_field("links", "a robot needs at least one link"));
        }
        if spec.links.iter().all(|l| l.joint_type == JointType::Fixed) {
            return Err(invalid_field(
                "links",
                "a robot needs at least one moving (revolute or prismatic) joint",
            ));
        }
        let mut b = Builder {
            params: Vec::new(),
            elements: Vec::new(),
        };
        if let Some(base) = spec.base {
            b.frame("base", "the base frame", base)?;
        }
        let base_end = b.elements.len();
        let mut links = Vec::with_capacity(spec.links.len());
        let mut limits = Vec::new();
        let mut joint_types = Vec::new();
        let mut n_joints = 0usize;
        for (i, l) in spec.links.iter().enumerate() {
            let n = i + 1;
            check_link(n, l, spec.convention)?;
            let location = format!("link {n}");
            let moving = l.joint_type != JointType::Fixed;
            let joint = if moving { Some(n_joints) } else { None };
            let gain = if moving {
                Some(b.param(
                    format!("j{n}.gain"),
                    &location,
                    Unit::Dimensionless,
                    l.gain,
                    false,
                )?)
            } else {
                None
            };
            // Parameters in the order their elements are applied.
            let idx = |b: &mut Builder, what: &str, unit, v| {
                b.param(format!("j{n}.{what}"), &location, unit, v, true)
            };
            let (ia, ial, id, ith, ibeta);
            let src = |p: usize, is_joint: bool| match (is_joint, joint, gain) {
                (true, Some(j), Some(g)) => Source::Joint {
                    joint: j,
                    offset: p,
                    gain: g,
                },
                _ => Source::Param(p),
            };
            let rev = l.joint_type == JointType::Revolute;
            let pri = l.joint_type == JointType::Prismatic;
            match spec.convention {
                Convention::Dh => {
                    ith = idx(&mut b, "theta", Unit::Radian, l.theta)?;
                    b.elem(Rotation, Z, src(ith, rev));
                    id = idx(&mut b, "d", Unit::Metre, l.d)?;
                    b.elem(Translation, Z, src(id, pri));
                    ia = idx(&mut b, "a", Unit::Metre, l.a)?;
                    b.elem(Translation, X, Source::Param(ia));
                    ial = idx(&mut b, "alpha", Unit::Radian, l.alpha)?;
                    b.elem(Rotation, X, Source::Param(ial));
                    ibeta = None;
                }
                Convention::Mdh => {
                    ial = idx(&mut b, "alpha", Unit::Radian, l.alpha)?;
                    b.elem(Rotation, X, Source::Param(ial));
                    ia = idx(&mut b, "a", Unit::Metre, l.a)?;
                    b.elem(Translation, X, Source::Param(ia));
                    ibeta = match l.beta {
                        Some(beta) => {
                            let p = idx(&mut b, "beta", Unit::Radian, beta)?;
                            b.elem(Rotation, Y, Source::Param(p));
                            Some(p)
                        }
                        None => None,
                    };
                    ith = idx(&mut b, "theta", Unit::Radian, l.theta)?;
                    b.elem(Rotation, Z, src(ith, rev));
                    id = idx(&mut b, "d", Unit::Metre, l.d)?;
                    b.elem(Translation, Z, src(id, pri));
                }
                Convention::Urdf => return Err(invalid_field(
                    "convention",
                    "a URDF chain is built by Robot::from_urdf_spec (robot_file::urdf reads one)",
                )),
            }
            if moving {
                limits.push(l.limits);
                joint_types.push(l.joint_type);
                n_joints += 1;
            }
            links.push(LinkParams {
                joint_type: l.joint_type,
                a: ia,
                alpha: ial,
                d: id,
                theta: ith,
                beta: ibeta,
                gain,
                joint,
            });
        }
        let tool_start = b.elements.len();
        let tool_param = b.params.len();
        if let Some(tool) = spec.tool {
            b.frame("tool", "the tool frame", tool)?;
        }
        Ok(Robot {
            name: spec.name.clone(),
            convention: spec.convention,
            params: b.params,
            elements: b.elements,
            links,
            n_joints,
            limits,
            joint_types,
            base_end,
            tool_start,
            has_base: spec.base.is_some(),
            has_tool: spec.tool.is_some(),
            urdf_joint_names: None,
            tool_param,
            gravity: None,
            terms: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::FramePose;

    #[test]
    fn parameter_names_follow_chain_order() {
        let spec = RobotSpec {
            name: "t".into(),
            convention: Convention::Mdh,
            links: vec![
                LinkSpec::revolute(0.0, 0.0, 0.1, 0.0),
                LinkSpec {
                    beta: Some(0.0),
                    ..LinkSpec::revolute(0.3, 0.0, 0.0, 0.0)
                },
            ],
            base: Some(FramePose::default()),
            tool: None,
        };
        let r = Robot::new(&spec).unwrap();
        let names: Vec<_> = r.parameters().iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "base.x", "base.y", "base.z", "base.rz", "base.ry", "base.rx", "j1.gain",
                "j1.alpha", "j1.a", "j1.theta", "j1.d", "j2.gain", "j2.alpha", "j2.a", "j2.beta",
                "j2.theta", "j2.d"
            ]
        );
        assert_eq!(r.to_spec(), spec);
    }

    fn one_link(convention: Convention, link: LinkSpec) -> RobotSpec {
        RobotSpec {
            name: "t".into(),
            convention,
            links: vec![link, LinkSpec::revolute(0.1, 0.0, 0.0, 0.0)],
            base: None,
            tool: None,
        }
    }

    fn field_of(spec: &RobotSpec) -> (String, String) {
        match Robot::new(spec) {
            Err(KinematicsError::InvalidField { field, reason }) => (field, reason),
            Err(KinematicsError::NonFinite { what, location, .. }) => (what, location),
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    /// Every refusal names its field in the parameter vocabulary (the file reader maps it to a line).
    #[test]
    fn refusals_name_the_field() {
        let fixed = LinkSpec {
            joint_type: JointType::Fixed,
            ..LinkSpec::revolute(0.0, 0.0, 0.0, 0.0)
        };
        let rev = LinkSpec::revolute(0.0, 0.0, 0.0, 0.0);
        let cases = [
            (
                one_link(
                    Convention::Dh,
                    LinkSpec {
                        beta: Some(0.0),
                        ..rev.clone()
                    },
                ),
                "j1.beta",
                "modified DH",
            ),
            (
                one_link(
                    Convention::Mdh,
                    LinkSpec {
                        limits: Some((0.0, 1.0)),
                        ..fixed.clone()
                    },
                ),
                "j1.limits",
                "fixed link",
            ),
            (
                one_link(
                    Convention::Mdh,
                    LinkSpec {
                        gain: 1.01,
                        ..fixed.clone()
                    },
                ),
                "j1.gain",
                "fixed link",
            ),
            (
                one_link(
                    Convention::Dh,
                    LinkSpec {
                        limits: Some((1.0, -1.0)),
                        ..rev.clone()
                    },
                ),
                "j1.limits",
                "lower limit 1 rad is above the upper limit -1 rad",
            ),
            (
                one_link(
                    Convention::Dh,
                    LinkSpec {
                        limits: Some((f64::NEG_INFINITY, 1.0)),
                        ..rev.clone()
                    },
                ),
                "j1.limits",
                "link 1",
            ),
            (
                one_link(
                    Convention::Dh,
                    LinkSpec {
                        d: f64::NAN,
                        ..rev.clone()
                    },
                ),
                "j1.d",
                "link 1",
            ),
            (
                RobotSpec {
                    base: Some(FramePose {
                        ry: f64::INFINITY,
                        ..FramePose::default()
                    }),
                    ..one_link(Convention::Dh, rev.clone())
                },
                "base.ry",
                "the base frame",
            ),
            (
                RobotSpec {
                    links: vec![],
                    ..one_link(Convention::Dh, rev.clone())
                },
                "links",
                "at least one link",
            ),
            (
                RobotSpec {
                    links: vec![fixed.clone()],
                    ..one_link(Convention::Dh, rev.clone())
                },
                "links",
                "moving",
            ),
        ];
        for (spec, field, words) in cases {
            let (f, why) = field_of(&spec);
            assert_eq!(f, field, "{why}");
            assert!(why.contains(words), "{field}: {why}");
        }
        // a fixed link with gain 1 (the default) and no limits is fine
        assert!(Robot::new(&one_link(Convention::Dh, fixed)).is_ok());
    }
}
