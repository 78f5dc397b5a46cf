//! Writing a robot back as a description file (for calibrated robots).

use crate::robot::{FramePose, JointType, Robot};
use std::fmt::Write as _;

/// Units for writing a robot file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FileUnits {
    /// Write lengths in millimetres (else metres).
    pub mm: bool,
    /// Write angles in degrees (else radians).
    pub deg: bool,
}

/// Write a robot (its current values) as a robot description file that [`parse`](super::parse) reads back to the same model.
///
/// Values are written with Rust's shortest round-trip formatting; a unit conversion (mm, deg) costs at most an ulp or
/// two. The identify flags are written as an explicit `[identify] include` list.
pub fn to_toml(
    robot: &Robot,
    units: FileUnits,
    description: Option<&str>,
    source: Option<&str>,
) -> String {
    let ls = if units.mm { 1e3 } else { 1.0 };
    let as_ = if units.deg {
        180.0 / std::f64::consts::PI
    } else {
        1.0
    };
    let spec = robot.to_spec();
    let mut s = String::new();
    let _ = writeln!(s, "name = {}", toml_str(robot.name()));
    if let Some(d) = description {
        let _ = writeln!(s, "description = {}", toml_str(d));
    }
    if let Some(d) = source {
        let _ = writeln!(s, "source = {}", toml_str(d));
    }
    let _ = writeln!(s, "convention = \"{}\"", robot.convention().as_str());
    let _ = writeln!(s, "links = {}", robot.n_links());
    let _ = writeln!(
        s,
        "\n[units]\nlength = \"{}\"\nangle = \"{}\"",
        if units.mm { "mm" } else { "m" },
        if units.deg { "deg" } else { "rad" }
    );
    let frame = |s: &mut String, name: &str, f: FramePose| {
        let _ = writeln!(s, "\n[{name}]");
        let _ = writeln!(
            s,
            "x = {:?}\ny = {:?}\nz = {:?}",
            f.x * ls,
            f.y * ls,
            f.z * ls
        );
        let _ = writeln!(
            s,
            "rz = {:?}\nry = {:?}\nrx = {:?}",
            f.rz * as_,
            f.ry * as_,
            f.rx * as_
        );
    };
    if let Some(b) = spec.base {
        frame(&mut s, "base", b);
    }
    if let Some(t) = spec.tool {
        frame(&mut s, "tool", t);
    }
    let gravity = robot.gravity_spec();
    if let Some(g) = &gravity {
        let n = (g.gravity.iter().map(|v| v * v).sum::<f64>()).sqrt();
        let d = g.gravity.map(|v| v / n);
        let _ = writeln!(
            s,
            "\n[gravity]\ndirection = [{:?}, {:?}, {:?}]\ng = {n:?}",
            d[0], d[1], d[2]
        );
        if let Some(p) = g.payload {
            let c = p.com.map(|v| v * ls);
            let _ = writeln!(
                s,
                "\n[payload]\nmass = {:?}\ncom = [{:?}, {:?}, {:?}]",
                p.mass, c[0], c[1], c[2]
            );
        }
    }
    let terms = robot.joint_terms_spec();
    for (i, l) in spec.links.iter().enumerate() {
        let _ = writeln!(s, "\n[[joints]]\ntype = \"{}\"", l.joint_type.as_str());
        let _ = writeln!(
            s,
            "a = {:?}\nalpha = {:?}\nd = {:?}\ntheta = {:?}",
            l.a * ls,
            l.alpha * as_,
            l.d * ls,
            l.theta * as_
        );
        if let Some(b) = l.beta {
            let _ = writeln!(s, "beta = {:?}", b * as_);
        }
        if l.joint_type != JointType::Fixed {
            let _ = writeln!(s, "gain = {:?}", l.gain);
        }
        if let Some((lo, hi)) = l.limits {
            let k = if l.joint_type == JointType::Prismatic {
                ls
            } else {
                as_
            };
            let _ = writeln!(s, "limits = [{:?}, {:?}]", lo * k, hi * k);
        }
        if let Some(g) = &gravity {
            if let Some(m) = g.links[i] {
                let c = m.com.map(|v| v * ls);
                let _ = writeln!(
                    s,
                    "mass = {:?}\ncom = [{:?}, {:?}, {:?}]",
                    m.mass, c[0], c[1], c[2]
                );
            }
            if let Some(c) = g.compliance[i] {
                let _ = writeln!(s, "compliance = {:?}", c * as_);
            }
        }
        if let Some(t) = &terms {
            if let Some(b) = t.backlash[i] {
                let k = if l.joint_type == JointType::Prismatic {
                    ls
                } else {
                    as_
                };
                let _ = writeln!(s, "backlash = {:?}", b * k);
            }
            let hs = &t.harmonics[i];
            if !hs.is_empty() {
                let list = |f: &dyn Fn(&crate::robot::Harmonic) -> String| {
                    hs.iter().map(f).collect::<Vec<_>>().join(", ")
                };
                let _ = writeln!(
                    s,
                    "harmonics = [{}]\nharmonic_sin = [{}]\nharmonic_cos = [{}]",
                    list(&|h| h.order.to_string()),
                    list(&|h| format!("{:?}", h.sin * as_)),
                    list(&|h| format!("{:?}", h.cos * as_)),
                );
            }
        }
    }
    let ids: Vec<String> = robot
        .parameters()
        .iter()
        .filter(|p| p.identify)
        .map(|p| toml_str(&p.name))
        .collect();
    let _ = writeln!(s, "\n[identify]\ninclude = [{}]", ids.join(", "));
    s
}

fn toml_str(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot_file::{parse, read::tests::GOOD};

    #[test]
    fn round_trip() {
        let r = parse(GOOD, "t.toml").unwrap().robot;
        for (mm, deg) in [(true, true), (false, false)] {
            let text = to_toml(&r, FileUnits { mm, deg }, Some("d \"q\""), None);
            let r2 = parse(&text, "w.toml").unwrap().robot;
            assert_eq!(r2.identified_indices(), r.identified_indices());
            for (a, b) in r.values().iter().zip(r2.values()) {
                assert!((a - b).abs() <= 1e-15 * a.abs().max(1.0), "{a} vs {b}");
            }
        }
    }
}
