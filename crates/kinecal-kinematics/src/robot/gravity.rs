//! The gravity model of a robot — link masses and centres of mass, the gravity vector in the world frame, the payload
//! — and the joint-compliance parameters `jN.c` it brings: the first terms of the joint-error layer (effective joint
//! value = gain · reading + offset + c · τ, τ the static gravity torque of the joint).
//!
//! Compliance follows the TriCal thesis (Icli 2020, §3.5, eq. 3.37–3.56): δθᵢ = cᵢ τᵢ with τᵢ from a static
//! Newton–Euler pass (Craig 2005): no velocity, no acceleration, the base accelerated upwards by g, so τᵢ is the torque
//! joint i must hold against gravity. A joint that yields to gravity like a spring of stiffness k therefore has
//! c = −1/k in this convention (docs/conventions.md).

use super::{Parameter, Robot, Source, Unit};
use crate::error::{invalid_field, KinematicsError, Result};

/// Standard gravity (m/s²).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// A rigid body's mass and centre of mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mass {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass (m) in the body's frame: a link's own frame (the frame its parameters end in: Craig's frame
    /// {i} for modified DH, the distal DH frame i for standard DH), or the flange frame for a payload.
    pub com: [f64; 3],
}

/// The gravity description of a robot (SI units).
#[derive(Clone, Debug, PartialEq)]
pub struct GravitySpec {
    /// Per link (the order of [`RobotSpec::links`](super::RobotSpec::links)), its mass, if it has one.
    pub links: Vec<Option<Mass>>,
    /// Gravity acceleration in the world frame (m/s²): default `[0, 0, −9.80665]`.
    pub gravity: [f64; 3],
    /// The payload in the flange frame (a tool, a reflector holder) when a measurement set gives none.
    pub payload: Option<Mass>,
    /// Per link, the nominal joint compliance (rad/(N·m)); revolute joints only, 0 when not given.
    pub compliance: Vec<Option<f64>>,
}

impl GravitySpec {
    /// No masses, standard gravity along −z of the world frame, no payload, no compliance values.
    pub fn new(n_links: usize) -> Self {
        GravitySpec {
            links: vec![None; n_links],
            gravity: [0.0, 0.0, -STANDARD_GRAVITY],
            payload: None,
            compliance: vec![None; n_links],
        }
    }
}

/// The gravity model a [`Robot`] carries (see [`Robot::with_gravity`]).
#[derive(Clone, Debug, PartialEq)]
pub struct GravityModel {
    /// Per link, its mass.
    pub(crate) links: Vec<Option<Mass>>,
    /// Per link, the end (exclusive) of its elements.
    pub(crate) link_end: Vec<usize>,
    /// Gravity acceleration, world frame (m/s²).
    pub(crate) gravity: [f64; 3],
    pub(crate) payload: Option<Mass>,
    /// Per moving joint, the parameter index of its `jN.c`, if it has one (revolute joints).
    pub(crate) compliance: Vec<Option<usize>>,
    /// Per moving joint, its element index.
    pub(crate) joint_elem: Vec<usize>,
}

impl GravityModel {
    /// Per link, its mass and centre of mass.
    pub fn link_masses(&self) -> &[Option<Mass>] {
        &self.links
    }
    /// Gravity acceleration in the world frame (m/s²).
    pub fn gravity(&self) -> [f64; 3] {
        self.gravity
    }
    /// The payload (flange frame), if any.
    pub fn payload(&self) -> Option<Mass> {
        self.payload
    }
    /// Per moving joint, the parameter index of its compliance `jN.c` (revolute joints have one).
    pub fn compliance_params(&self) -> &[Option<usize>] {
        &self.compliance
    }
}

/// Check a mass: finite, ≥ 0, finite centre of mass; errors name `field` (`j2.mass`, `payload.mass`).
pub(crate) fn check_mass(field: &str, m: &Mass) -> Result<()> {
    if !(m.mass.is_finite() && m.mass >= 0.0) {
        return Err(invalid_field(
            format!("{field}.mass"),
            format!("a mass must be finite and ≥ 0 kg, got {}", m.mass),
        ));
    }
    if m.mass > 1e6 {
        return Err(invalid_field(
            format!("{field}.mass"),
            format!("{} kg is beyond any robot (limit 1e6 kg)", m.mass),
        ));
    }
    if let Some(v) = m.com.iter().find(|v| !(v.is_finite() && v.abs() <= 1e4)) {
        return Err(invalid_field(
            format!("{field}.com"),
            format!("a centre of mass must be finite and within ±1e4 m, got {v}"),
        ));
    }
    Ok(())
}

impl Robot {
    /// The gravity model, if the robot has one.
    pub fn gravity(&self) -> Option<&GravityModel> {
        self.gravity.as_deref()
    }

    /// Whether the model has joint-error terms beyond gain and offset (joint compliance, backlash, periodic
    /// errors). Robots without them are evaluated by the geometric kernels alone.
    pub fn has_joint_errors(&self) -> bool {
        self.gravity.is_some() || self.terms.is_some()
    }

    /// Whether the compliance terms change anything at `values` for Jacobian columns `columns`: some `jN.c` is
    /// non-zero or differentiated.
    pub fn compliance_active(&self, values: &[f64], columns: &[usize]) -> bool {
        match &self.gravity {
            None => false,
            Some(g) => g
                .compliance
                .iter()
                .flatten()
                .any(|&p| values.get(p).is_some_and(|v| *v != 0.0) || columns.contains(&p)),
        }
    }

    /// Whether the joint-error layer changes anything at parameter values `values` for Jacobian columns `columns`:
    /// some compliance, backlash or periodic term is non-zero or is differentiated. When none is, the geometric
    /// kernels alone are exact (and as fast as for a robot without these terms).
    pub fn joint_errors_active(&self, values: &[f64], columns: &[usize]) -> bool {
        self.compliance_active(values, columns)
            || self.terms.as_deref().is_some_and(|t| {
                t.indices()
                    .any(|p| values.get(p).is_some_and(|v| *v != 0.0) || columns.contains(&p))
            })
    }

    /// A copy with a gravity model: link masses, the gravity vector, a default payload, and one compliance parameter
    /// `jN.c` (rad/(N·m), fixed by default, nominal from `spec.compliance` or 0) per revolute joint, appended after
    /// every geometric parameter. A robot that already has one gets the new one (its `jN.c` values are replaced).
    ///
    /// # Errors
    /// [`KinematicsError::InvalidField`] naming the field: `gravity` for a wrong-length list or a non-finite or zero
    /// gravity vector, `jN.mass`/`jN.com`/`payload.mass`/`payload.com` for a negative or non-finite mass or centre of
    /// mass, `jN.c` for a compliance on a prismatic or fixed joint or a non-finite one, `masses` when no link and no
    /// payload has a mass (compliance without masses is meaningless: every torque would be zero).
    pub fn with_gravity(&self, spec: &GravitySpec) -> Result<Robot> {
        let nl = self.links.len();
        if spec.links.len() != nl || spec.compliance.len() != nl {
            return Err(invalid_field(
                "gravity",
                format!(
                    "one mass and one compliance entry per link ({nl}), got {} and {}",
                    spec.links.len(),
                    spec.compliance.len()
                ),
            ));
        }
        let g = spec.gravity;
        let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        if !(gn.is_finite() && gn > 0.0 && gn < 1e3) {
            return Err(invalid_field(
                "gravity",
                format!(
                    "the gravity vector must be finite, non-zero and below 1e3 m/s², got {g:?}"
                ),
            ));
        }
        for (i, m) in spec.links.iter().enumerate() {
            if let Some(m) = m {
                check_mass(&format!("j{}", i + 1), m)?;
            }
        }
        if let Some(p) = &spec.payload {
            check_mass("payload", p)?;
        }
        let any_mass = spec.links.iter().flatten().any(|m| m.mass > 0.0)
            || spec.payload.is_some_and(|p| p.mass > 0.0);
        if !any_mass {
            return Err(invalid_field(
                "masses",
                "joint compliance needs link masses or a payload (`mass`, `com`): with none every gravity torque is \
                 zero",
            ));
        }
        // Drop the backlash and periodic terms (re-applied at the end) and an earlier gravity model's parameters
        // (they are the last ones).
        let mut r = self.without_terms();
        if let Some(old) = &self.gravity {
            let first = old.compliance.iter().flatten().min().copied();
            if let Some(first) = first {
                r.params.truncate(first);
            }
        }
        let mut link_end = vec![0usize; nl];
        let mut joint_elem = vec![0usize; self.n_joints];
        let link_of_param = |p: usize| {
            self.links.iter().position(|l| {
                [l.a, l.alpha, l.d, l.theta].contains(&p) || l.beta == Some(p) || l.gain == Some(p)
            })
        };
        for (e, el) in self.elements.iter().enumerate() {
            let p = match el.source {
                Source::Param(p) => p,
                Source::Joint { joint, offset, .. } => {
                    joint_elem[joint] = e;
                    offset
                }
            };
            if let Some(l) = (e >= self.base_end && e < self.tool_start)
                .then(|| link_of_param(p))
                .flatten()
            {
                link_end[l] = e + 1;
            }
        }
        let mut compliance = vec![None; self.n_joints];
        for (i, (l, c)) in self.links.iter().zip(&spec.compliance).enumerate() {
            let name = format!("j{}.c", i + 1);
            let revolute = l.joint_type == super::JointType::Revolute;
            if let Some(c) = c {
                if !revolute {
                    return Err(invalid_field(
                        name,
                        format!(
                            "joint compliance is modelled on revolute joints only; link {} is {}",
                            i + 1,
                            l.joint_type.as_str()
                        ),
                    ));
                }
                if !c.is_finite() {
                    return Err(KinematicsError::NonFinite {
                        what: name,
                        location: format!("link {}", i + 1),
                        value: *c,
                    });
                }
            }
            if let (true, Some(j)) = (revolute, l.joint) {
                let v = c.unwrap_or(0.0);
                super::build::check_plausible(&name, v, Unit::Compliance, || {
                    format!("link {}", i + 1)
                })?;
                r.params.push(Parameter {
                    name,
                    unit: Unit::Compliance,
                    nominal: v,
                    value: v,
                    identify: false,
                });
                compliance[j] = Some(r.params.len() - 1);
            }
        }
        r.gravity = Some(Box::new(GravityModel {
            links: spec.links.clone(),
            link_end,
            gravity: g,
            payload: spec.payload,
            compliance,
            joint_elem,
        }));
        r.reapply_terms(self)
    }

    /// A copy with another payload (flange frame; `None`: none): the load a measurement set was taken with.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidField`] naming `payload` when the robot has no gravity model (no masses), or
    /// `payload.mass`/`payload.com` for a negative or non-finite value.
    pub fn with_payload(&self, payload: Option<Mass>) -> Result<Robot> {
        let Some(g) = &self.gravity else {
            return Err(invalid_field(
                "payload",
                format!(
                    "robot `{}` has no gravity model: give link masses (`mass`, `com`) in its robot file to model \
                     joint compliance under a payload",
                    self.name
                ),
            ));
        };
        if let Some(p) = &payload {
            check_mass("payload", p)?;
        }
        let mut r = self.clone();
        r.gravity = Some(Box::new(GravityModel {
            payload,
            ..(**g).clone()
        }));
        Ok(r)
    }

    /// The gravity description of this robot (current compliance values), for writing it back out.
    pub fn gravity_spec(&self) -> Option<GravitySpec> {
        let g = self.gravity.as_deref()?;
        let mut compliance = vec![None; self.links.len()];
        for (i, l) in self.links.iter().enumerate() {
            if let Some(p) = l.joint.and_then(|j| g.compliance[j]) {
                compliance[i] = Some(self.params[p].value);
            }
        }
        Some(GravitySpec {
            links: g.links.clone(),
            gravity: g.gravity,
            payload: g.payload,
            compliance,
        })
    }
}
