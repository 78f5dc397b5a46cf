//! Joint-error terms that need no masses: backlash (a direction-dependent error) and periodic joint errors, the
//! second and third terms of the joint-error layer after compliance (`gravity.rs`):
//!
//! * backlash, `δθⱼ = bⱼ·dⱼ`, parameter `jN.b` (rad for a revolute joint, m for a prismatic one), `dⱼ ∈ {−1, 0, +1}`
//!   the direction in which joint j approached the measured configuration (`eval::approach_directions`): a joint
//!   that stops short when it arrives moving positively has `bⱼ < 0`;
//! * periodic errors, `δθⱼ = Σₕ sⱼₕ·sin(h·qⱼ) + cⱼₕ·cos(h·qⱼ)`, parameters `jN.h{h}s` and `jN.h{h}c` (rad), `qⱼ` the
//!   joint reading (rad) and `h` the harmonics chosen per joint (eccentric gears and encoders repeat once or twice
//!   per joint turn); revolute joints only.
//!
//! Both add to the effective joint value: `gain·q + offset + δθ` (docs/conventions.md). The parameters come after
//! every geometric and compliance parameter, joint by joint: `jN.b`, then `jN.h{h}s`, `jN.h{h}c` by increasing `h`.

use super::{JointType, Parameter, Robot, Unit};
use crate::error::{invalid_field, KinematicsError, Result};

/// The highest harmonic a periodic joint-error term may have.
pub const MAX_HARMONIC: u32 = 64;

/// One harmonic of a periodic joint error: `sin·sin(order·q) + cos·cos(order·q)` (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Harmonic {
    /// The harmonic number h (1 = once per joint turn).
    pub order: u32,
    /// Nominal sine coefficient `jN.h{h}s` (rad).
    pub sin: f64,
    /// Nominal cosine coefficient `jN.h{h}c` (rad).
    pub cos: f64,
}

/// The description of the mass-free joint-error terms of a robot, per link (the order of
/// [`RobotSpec::links`](super::RobotSpec::links)); SI units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointTermsSpec {
    /// Per link: the nominal backlash `jN.b` (rad or m) of a joint with a backlash term, `None` for none.
    pub backlash: Vec<Option<f64>>,
    /// Per link: the harmonics of its periodic error (empty: none).
    pub harmonics: Vec<Vec<Harmonic>>,
}

impl JointTermsSpec {
    /// No terms on any of `n_links` links.
    pub fn new(n_links: usize) -> Self {
        JointTermsSpec {
            backlash: vec![None; n_links],
            harmonics: vec![Vec::new(); n_links],
        }
    }

    /// Whether no link has a term.
    pub fn is_empty(&self) -> bool {
        self.backlash.iter().all(Option::is_none) && self.harmonics.iter().all(Vec::is_empty)
    }
}

/// The mass-free joint-error terms a [`Robot`] carries (see [`Robot::with_joint_terms`]): parameter indices per moving
/// joint.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTerms {
    /// Per moving joint, the index of its `jN.b`.
    pub(crate) backlash: Vec<Option<usize>>,
    /// Per moving joint, its harmonics: `(h, index of jN.h{h}s, index of jN.h{h}c)`.
    pub(crate) harmonics: Vec<Vec<(u32, usize, usize)>>,
    /// Index of the first term parameter (they are the last parameters of the robot).
    pub(crate) first: usize,
}

impl JointTerms {
    /// Per moving joint, the parameter index of its backlash `jN.b`, if it has one.
    pub fn backlash_params(&self) -> &[Option<usize>] {
        &self.backlash
    }
    /// Per moving joint, its harmonics `(h, index of jN.h{h}s, index of jN.h{h}c)`.
    pub fn harmonic_params(&self) -> &[Vec<(u32, usize, usize)>] {
        &self.harmonics
    }
    /// Every parameter index of these terms.
    pub(crate) fn indices(&self) -> impl Iterator<Item = usize> + '_ {
        self.backlash.iter().flatten().copied().chain(
            self.harmonics
                .iter()
                .flatten()
                .flat_map(|&(_, s, c)| [s, c]),
        )
    }
}

impl Robot {
    /// The backlash and periodic joint-error terms, if the robot has any.
    pub fn joint_terms(&self) -> Option<&JointTerms> {
        self.terms.as_deref()
    }

    /// Whether evaluating the robot at `values` with Jacobian columns `columns` needs the approach directions: some
    /// backlash `jN.b` is non-zero or differentiated.
    pub fn needs_directions(&self, values: &[f64], columns: &[usize]) -> bool {
        self.terms.as_deref().is_some_and(|t| {
            t.backlash
                .iter()
                .flatten()
                .any(|&p| values.get(p).is_some_and(|v| *v != 0.0) || columns.contains(&p))
        })
    }

    /// A copy without the backlash and periodic terms (their parameters are the last ones).
    pub(crate) fn without_terms(&self) -> Robot {
        let mut r = self.clone();
        if let Some(t) = r.terms.take() {
            r.params.truncate(t.first);
        }
        r
    }

    /// A copy with backlash and periodic joint-error terms: per link a backlash parameter `jN.b` (rad or m) where
    /// `spec.backlash` has a value, and the parameters `jN.h{h}s`, `jN.h{h}c` (rad) of each harmonic in
    /// `spec.harmonics`, every one with the given nominal value and fixed (free them by name, e.g. `j*.b`). They are
    /// appended after every other parameter; a robot that already has such terms gets the new ones instead (a term
    /// that is kept keeps its identify flag).
    ///
    /// # Errors
    /// [`KinematicsError::InvalidField`] naming the field: `terms` for lists that do not have one entry per link,
    /// `jN.b` for backlash on a fixed link, `jN.harmonics` for harmonics on a prismatic or fixed joint, a harmonic
    /// number outside `1..=64` or given twice; [`KinematicsError::NonFinite`] / [`KinematicsError::Implausible`] for a
    /// bad nominal value.
    pub fn with_joint_terms(&self, spec: &JointTermsSpec) -> Result<Robot> {
        let nl = self.links.len();
        if spec.backlash.len() != nl || spec.harmonics.len() != nl {
            return Err(invalid_field(
                "terms",
                format!(
                    "one backlash and one harmonics entry per link ({nl}), got {} and {}",
                    spec.backlash.len(),
                    spec.harmonics.len()
                ),
            ));
        }
        let mut r = self.without_terms();
        let first = r.params.len();
        let mut backlash = vec![None; self.n_joints];
        let mut harmonics = vec![Vec::new(); self.n_joints];
        for (i, l) in self.links.iter().enumerate() {
            let n = i + 1;
            let kind = l.joint_type.as_str();
            let mut push = |name: String, unit: Unit, v: f64| -> Result<usize> {
                if !v.is_finite() {
                    return Err(KinematicsError::NonFinite {
                        what: name,
                        location: format!("link {n}"),
                        value: v,
                    });
                }
                super::build::check_plausible(&name, v, unit, || format!("link {n}"))?;
                let identify = self
                    .params
                    .iter()
                    .find(|p| p.name == name)
                    .is_some_and(|p| p.identify);
                r.params.push(Parameter {
                    name,
                    unit,
                    nominal: v,
                    value: v,
                    identify,
                });
                Ok(r.params.len() - 1)
            };
            if let Some(b) = spec.backlash[i] {
                let Some(j) = l.joint else {
                    return Err(invalid_field(
                        format!("j{n}.b"),
                        format!("backlash needs a moving joint; link {n} is {kind}"),
                    ));
                };
                let unit = match l.joint_type {
                    JointType::Prismatic => Unit::Metre,
                    _ => Unit::Radian,
                };
                backlash[j] = Some(push(format!("j{n}.b"), unit, b)?);
            }
            let hs = &spec.harmonics[i];
            if hs.is_empty() {
                continue;
            }
            let (Some(j), JointType::Revolute) = (l.joint, l.joint_type) else {
                return Err(invalid_field(
                    format!("j{n}.harmonics"),
                    format!(
                        "periodic joint errors (sin/cos of the joint angle) are modelled on revolute joints only; \
                         joint {n} is {kind}"
                    ),
                ));
            };
            let mut sorted = hs.clone();
            sorted.sort_by_key(|h| h.order);
            for (k, h) in sorted.iter().enumerate() {
                if !(1..=MAX_HARMONIC).contains(&h.order) {
                    return Err(invalid_field(
                        format!("j{n}.harmonics"),
                        format!(
                            "a harmonic number must be in 1..={MAX_HARMONIC}, got {}",
                            h.order
                        ),
                    ));
                }
                if k > 0 && sorted[k - 1].order == h.order {
                    return Err(invalid_field(
                        format!("j{n}.harmonics"),
                        format!("harmonic {} is given twice", h.order),
                    ));
                }
                let s = push(format!("j{n}.h{}s", h.order), Unit::Radian, h.sin)?;
                let c = push(format!("j{n}.h{}c", h.order), Unit::Radian, h.cos)?;
                harmonics[j].push((h.order, s, c));
            }
        }
        if r.params.len() > first {
            r.terms = Some(Box::new(JointTerms {
                backlash,
                harmonics,
                first,
            }));
        }
        Ok(r)
    }

    /// The backlash and periodic terms of this robot (current values), for writing them back out or re-applying
    /// them to a rebuilt robot.
    pub fn joint_terms_spec(&self) -> Option<JointTermsSpec> {
        let t = self.terms.as_deref()?;
        let mut spec = JointTermsSpec::new(self.links.len());
        for (i, l) in self.links.iter().enumerate() {
            let Some(j) = l.joint else { continue };
            spec.backlash[i] = t.backlash[j].map(|p| self.params[p].value);
            spec.harmonics[i] = t.harmonics[j]
                .iter()
                .map(|&(order, s, c)| Harmonic {
                    order,
                    sin: self.params[s].value,
                    cos: self.params[c].value,
                })
                .collect();
        }
        Some(spec)
    }

    /// Re-apply `terms` (from [`Robot::joint_terms_spec`] of `old`) to a rebuilt robot, keeping the identify flags
    /// and nominal values of `old`'s term parameters.
    pub(crate) fn reapply_terms(&self, old: &Robot) -> Result<Robot> {
        let Some(spec) = old.joint_terms_spec() else {
            return Ok(self.clone());
        };
        let mut r = self.with_joint_terms(&spec)?;
        if let Some(t) = old.terms.as_deref() {
            for i in t.indices() {
                let o = &old.params[i];
                if let Some(p) = r.params.iter_mut().find(|p| p.name == o.name) {
                    p.nominal = o.nominal;
                    p.identify = o.identify;
                }
            }
        }
        Ok(r)
    }
}
