//! The serial-robot model: links in DH, modified DH (Craig) or Hayati form, base and tool frames, joint offsets and
//! gains, compiled to one elementary-transform sequence whose every geometric quantity is a named parameter.
//!
//! Where things are: the description ([`RobotSpec`], `spec.rs`), its validation and compilation into the
//! elementary-transform sequence ([`Robot::new`], `build.rs`; the sequence's types in `chain.rs`), and parameter
//! look-up by name and pattern (`select.rs`), the exact conversion of any chain to modified DH/Hayati form
//! ([`Robot::to_mdh`], `mdh.rs`) and back into a URDF chain's form ([`Robot::with_mdh_kinematics`], `mdh_urdf.rs`),
//! and the joint-error layer's description: the gravity model with its joint-compliance parameters (`gravity.rs`),
//! backlash and periodic joint errors (`joint_terms.rs`).

mod build;
mod chain;
mod gravity;
mod joint_terms;
mod mdh;
mod mdh_urdf;
mod select;
mod spec;
mod urdf;

pub use chain::{Axis, Element, Motion, Source};
pub use gravity::{GravityModel, GravitySpec, Mass, STANDARD_GRAVITY};
pub use joint_terms::{Harmonic, JointTerms, JointTermsSpec, MAX_HARMONIC};
pub(crate) use mdh::frame_pose;
pub use select::glob_match;
pub use spec::{Convention, FramePose, JointType, LinkSpec, RobotSpec, Unit};
pub use urdf::{UrdfChainSpec, UrdfJointSpec};

use crate::error::{invalid, KinematicsError, Result};

/// One named model parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// Stable name, e.g. `j3.alpha`, `base.x`, `tool.rz`, `j2.gain`.
    pub name: String,
    /// Unit of `nominal` and `value` (SI).
    pub unit: Unit,
    /// Nominal value (from the robot description).
    pub nominal: f64,
    /// Current value (nominal, or identified).
    pub value: f64,
    /// Whether identification should estimate it.
    pub identify: bool,
}

/// Parameter indices of one link, for writing a model back out.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkParams {
    /// Joint type.
    pub joint_type: JointType,
    /// Index of `jN.a`.
    pub a: usize,
    /// Index of `jN.alpha`.
    pub alpha: usize,
    /// Index of `jN.d`.
    pub d: usize,
    /// Index of `jN.theta`.
    pub theta: usize,
    /// Index of `jN.beta`, if the link has one.
    pub beta: Option<usize>,
    /// Index of `jN.gain` (moving joints only).
    pub gain: Option<usize>,
    /// Joint index of a moving joint.
    pub joint: Option<usize>,
}

/// An immutable serial-robot model: structure (the elementary-transform sequence) plus nominal and current parameter
/// values. Algorithms are free functions over `&Robot` (see [`crate::eval`]); a calibrated robot is a new value made
/// by [`Robot::with_values`].
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    name: String,
    convention: Convention,
    params: Vec<Parameter>,
    elements: Vec<Element>,
    links: Vec<LinkParams>,
    n_joints: usize,
    limits: Vec<Option<(f64, f64)>>,
    joint_types: Vec<JointType>,
    /// Elements `[0, base_end)` are the base frame.
    base_end: usize,
    /// Elements `[tool_start, len)` are the tool frame.
    tool_start: usize,
    has_base: bool,
    has_tool: bool,
    /// URDF link form (`robot/urdf.rs`): the URDF names of the moving joints; `None` for DH/MDH robots.
    urdf_joint_names: Option<Vec<String>>,
    /// Index of the first tool-frame parameter (the joint-error parameters come after the tool's).
    tool_param: usize,
    /// Link masses, gravity and payload, with the compliance parameters they bring (the joint-error layer).
    gravity: Option<Box<GravityModel>>,
    /// Backlash and periodic joint-error terms (`joint_terms.rs`), after the compliance parameters.
    terms: Option<Box<JointTerms>>,
}

impl Robot {
    /// Model name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Link convention.
    pub fn convention(&self) -> Convention {
        self.convention
    }
    /// Number of moving joints (the width of a joint vector).
    pub fn n_joints(&self) -> usize {
        self.n_joints
    }
    /// Number of links (moving and fixed).
    pub fn n_links(&self) -> usize {
        self.links.len()
    }
    /// All parameters, in chain order: base, links, tool, then the joint-error parameters (`jN.c`, see
    /// [`Robot::with_gravity`]; then `jN.b`, `jN.h{h}s`, `jN.h{h}c`, see [`Robot::with_joint_terms`]).
    pub fn parameters(&self) -> &[Parameter] {
        &self.params
    }
    /// The elementary-transform sequence.
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }
    /// Parameter indices per link.
    pub fn links(&self) -> &[LinkParams] {
        &self.links
    }
    /// Joint limits per moving joint (SI), where known.
    pub fn joint_limits(&self) -> &[Option<(f64, f64)>] {
        &self.limits
    }
    /// Type of each moving joint.
    pub fn joint_types(&self) -> &[JointType] {
        &self.joint_types
    }
    /// Elements `[0, base_end)` form the base frame.
    pub fn base_end(&self) -> usize {
        self.base_end
    }
    /// Elements `[tool_start, len)` form the tool frame.
    pub fn tool_start(&self) -> usize {
        self.tool_start
    }
    /// Whether the model has base-frame parameters.
    pub fn has_base(&self) -> bool {
        self.has_base
    }
    /// Whether the model has tool-frame parameters.
    pub fn has_tool(&self) -> bool {
        self.has_tool
    }
    /// Current parameter values (SI), chain order.
    pub fn values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.value).collect()
    }
    /// Nominal parameter values (SI), chain order.
    pub fn nominal(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.nominal).collect()
    }
    /// Indices of the parameters marked for identification.
    pub fn identified_indices(&self) -> Vec<usize> {
        self.params
            .iter()
            .enumerate()
            .filter(|(_, p)| p.identify)
            .map(|(i, _)| i)
            .collect()
    }

    /// A copy with new current values (SI, chain order, one per parameter); nominal values are kept.
    ///
    /// # Errors
    /// [`KinematicsError::ShapeMismatch`] for a wrong length; [`KinematicsError::NonFinite`] for NaN/inf.
    pub fn with_values(&self, values: &[f64]) -> Result<Robot> {
        self.check_values(values)?;
        let mut r = self.clone();
        for (p, &v) in r.params.iter_mut().zip(values) {
            p.value = v;
        }
        Ok(r)
    }

    /// Check a full parameter vector: one finite value per parameter (what [`Robot::with_values`] and
    /// [`Program::with_values`](crate::eval::Program::with_values) accept).
    ///
    /// # Errors
    /// [`KinematicsError::ShapeMismatch`] for a wrong length; [`KinematicsError::NonFinite`] naming the parameter.
    pub(crate) fn check_values(&self, values: &[f64]) -> Result<()> {
        if values.len() != self.params.len() {
            return Err(crate::error::shape(
                "values",
                format!("length {} (one per parameter)", self.params.len()),
                values.len().to_string(),
            ));
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFinite {
                what: "values".into(),
                location: format!("parameter `{}`", self.params[k].name),
                value: values[k],
            });
        }
        for (p, &v) in self.params.iter().zip(values) {
            build::check_plausible(&p.name, v, p.unit, || format!("parameter `{}`", p.name))?;
        }
        Ok(())
    }

    /// A copy whose identify flags are exactly the given parameter indices.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidModel`] for an index out of range.
    pub fn with_identify(&self, indices: &[usize]) -> Result<Robot> {
        let mut r = self.clone();
        for p in r.params.iter_mut() {
            p.identify = false;
        }
        for &i in indices {
            match r.params.get_mut(i) {
                Some(p) => p.identify = true,
                None => {
                    return Err(invalid(format!(
                        "parameter index {i} out of range (model has {})",
                        self.params.len()
                    )))
                }
            }
        }
        Ok(r)
    }

    /// A copy with a new base and tool frame (`None` removes one). Every parameter whose value is unchanged (all the
    /// links', and a frame passed back as it was) keeps its nominal value and identify flag; changed or new frame
    /// parameters take the given values as nominal and are fixed (a tool measured on a CMM, a base from a cell
    /// layout). Mark them with [`Robot::with_identify`] to estimate them.
    ///
    /// # Errors
    /// [`KinematicsError::NonFinite`] for a NaN or infinite frame value.
    pub fn with_frames(&self, base: Option<FramePose>, tool: Option<FramePose>) -> Result<Robot> {
        let mut r = match self.to_urdf_spec() {
            // URDF link form (robot/urdf.rs)
            Some(u) => Robot::from_urdf_spec(&UrdfChainSpec { base, tool, ..u })?,
            None => Robot::new(&RobotSpec {
                base,
                tool,
                ..self.to_spec()
            })?,
        };
        if let Some(g) = self.gravity_spec() {
            r = r.with_gravity(&g)?;
        }
        r = r.reapply_terms(self)?;
        for p in r.params.iter_mut() {
            if let Some(old) = self
                .params
                .iter()
                .find(|q| q.name == p.name && q.value == p.value)
            {
                p.nominal = old.nominal;
                p.identify = old.identify;
            }
        }
        Ok(r)
    }

    /// A copy whose current values become the nominal ones (for a calibrated model written back to a file).
    pub fn values_as_nominal(&self) -> Robot {
        let mut r = self.clone();
        for p in r.params.iter_mut() {
            p.nominal = p.value;
        }
        r
    }

    /// The description of this robot (current values) as a [`RobotSpec`]. A robot in the URDF link form has no such
    /// description (see [`Robot::to_urdf_spec`]): its links come out with the placement values in the DH slots.
    pub fn to_spec(&self) -> RobotSpec {
        let v = |i: usize| self.params[i].value;
        let frame = |start: usize| {
            let mut a = [0.0; 6];
            for (k, x) in a.iter_mut().enumerate() {
                *x = v(start + k);
            }
            FramePose::from_array(a)
        };
        let links = self
            .links
            .iter()
            .map(|l| LinkSpec {
                joint_type: l.joint_type,
                a: v(l.a),
                alpha: v(l.alpha),
                d: v(l.d),
                theta: v(l.theta),
                beta: l.beta.map(v),
                gain: l.gain.map(v).unwrap_or(1.0),
                limits: l.joint.and_then(|j| self.limits[j]),
            })
            .collect();
        RobotSpec {
            name: self.name.clone(),
            convention: self.convention,
            links,
            base: self.has_base.then(|| frame(0)),
            tool: self.has_tool.then(|| frame(self.tool_param)),
        }
    }

    /// Check a joint vector against the joint limits.
    ///
    /// # Errors
    /// [`KinematicsError::ShapeMismatch`] for a wrong length; [`KinematicsError::JointOutOfRange`] for the first
    /// joint outside its limits.
    pub fn check_limits(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.n_joints {
            return Err(crate::error::shape(
                "q",
                format!("length {}", self.n_joints),
                q.len().to_string(),
            ));
        }
        for (j, (&x, lim)) in q.iter().zip(&self.limits).enumerate() {
            if let Some((lo, hi)) = *lim {
                if !(lo..=hi).contains(&x) {
                    return Err(KinematicsError::JointOutOfRange {
                        joint: j + 1,
                        value: x,
                        min: lo,
                        max: hi,
                    });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_frames_keeps_other_parameters() {
        let spec = RobotSpec {
            name: "t".into(),
            convention: Convention::Mdh,
            links: vec![
                LinkSpec::revolute(0.0, 0.0, 0.1, 0.0),
                LinkSpec::revolute(0.3, 0.0, 0.0, 0.0),
            ],
            base: None,
            tool: None,
        };
        let r = Robot::new(&spec).unwrap();
        let mut v = r.values();
        v[r.param_index("j2.a").unwrap()] = 0.31;
        let r = r.with_values(&v).unwrap();
        let tool = FramePose {
            x: 0.05,
            y: 0.03,
            z: 0.1,
            ..FramePose::default()
        };
        let t = r.with_frames(None, Some(tool)).unwrap();
        let i = t.param_index("j2.a").unwrap();
        assert_eq!(
            (t.parameters()[i].nominal, t.parameters()[i].value),
            (0.3, 0.31)
        );
        assert_eq!(t.identified_indices().len(), r.identified_indices().len());
        assert!(t.has_tool() && !t.parameters()[t.param_index("tool.x").unwrap()].identify);
        assert_eq!(
            t.with_frames(None, None).unwrap().parameters().len(),
            r.parameters().len()
        );
    }
}
