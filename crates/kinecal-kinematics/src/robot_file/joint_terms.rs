//! The backlash and periodic joint-error keys of a robot file: per joint `backlash`, `harmonics`, `harmonic_sin`,
//! `harmonic_cos` (docs/formats.md).

use super::read::{Ctx, JointDoc};
use crate::error::Result;
use crate::robot::{Harmonic, JointTermsSpec, JointType, LinkSpec};

/// The backlash and periodic terms of a file, if any joint declares one. `(ls, as_)` convert the file's length and
/// angle units to SI (backlash of a prismatic joint is a length).
pub(super) fn spec(
    ctx: &Ctx<'_>,
    joints: &[&JointDoc],
    links: &[LinkSpec],
    (ls, as_): (f64, f64),
) -> Result<Option<JointTermsSpec>> {
    let mut t = JointTermsSpec::new(joints.len());
    for (i, (j, l)) in joints.iter().zip(links).enumerate() {
        let f = |k: &str| format!("joints[{}].{k}", i + 1);
        if let Some(b) = &j.backlash {
            let k = if l.joint_type == JointType::Prismatic {
                ls
            } else {
                as_
            };
            t.backlash[i] = Some(b.get_ref() * k);
        }
        let Some(hs) = &j.harmonics else {
            for (key, v) in [
                ("harmonic_sin", &j.harmonic_sin),
                ("harmonic_cos", &j.harmonic_cos),
            ] {
                if let Some(v) = v {
                    return ctx.err(
                        v.span(),
                        format!("field `{}` is given without `{}`", f(key), f("harmonics")),
                    );
                }
            }
            continue;
        };
        let n = hs.get_ref().len();
        let coef = |v: &Option<toml::Spanned<Vec<f64>>>, key: &str| -> Result<Vec<f64>> {
            match v {
                None => Ok(vec![0.0; n]),
                Some(v) if v.get_ref().len() == n => {
                    Ok(v.get_ref().iter().map(|x| x * as_).collect())
                }
                Some(v) => ctx.err(
                    v.span(),
                    format!(
                        "field `{}` must have one value per harmonic ({n}), got {}",
                        f(key),
                        v.get_ref().len()
                    ),
                ),
            }
        };
        let (s, c) = (
            coef(&j.harmonic_sin, "harmonic_sin")?,
            coef(&j.harmonic_cos, "harmonic_cos")?,
        );
        for (k, &h) in hs.get_ref().iter().enumerate() {
            let Ok(order) = u32::try_from(h) else {
                return ctx.err(
                    hs.span(),
                    format!(
                        "field `{}`: a harmonic number must be in 1..=64, got {h}",
                        f("harmonics")
                    ),
                );
            };
            t.harmonics[i].push(Harmonic {
                order,
                sin: s[k],
                cos: c[k],
            });
        }
    }
    Ok((!t.is_empty()).then_some(t))
}
