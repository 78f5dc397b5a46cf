//! Reading a robot description file: TOML, units, and the file's field names and lines in every error.

use super::RobotFile;
use crate::error::{KinematicsError, Result};
use crate::names;
use crate::robot::{Convention, FramePose, JointType, LinkSpec, Robot, RobotSpec};
use serde::Deserialize;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDoc {
    name: Option<String>,
    description: Option<String>,
    source: Option<String>,
    convention: Spanned<String>,
    /// The number of `[[joints]]` tables the file declares (a file cut short is detected).
    links: Option<Spanned<i64>>,
    units: Spanned<Units>,
    base: Option<Spanned<FrameDoc>>,
    tool: Option<Spanned<FrameDoc>>,
    joints: Spanned<Vec<Spanned<JointDoc>>>,
    /// Gravity vector of the world frame (default −z, 9.80665 m/s²).
    gravity: Option<Spanned<super::gravity::GravityDoc>>,
    /// The default payload, flange frame.
    payload: Option<Spanned<super::gravity::MassDoc>>,
    /// Required (an empty table means the default set): a file cut short before it is detected.
    identify: Option<IdentifyDoc>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Units {
    length: Spanned<String>,
    angle: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameDoc {
    x: Spanned<f64>,
    y: Spanned<f64>,
    z: Spanned<f64>,
    rz: Spanned<f64>,
    ry: Spanned<f64>,
    rx: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct JointDoc {
    #[serde(rename = "type")]
    kind: Option<Spanned<String>>,
    a: Spanned<f64>,
    alpha: Spanned<f64>,
    d: Spanned<f64>,
    theta: Spanned<f64>,
    beta: Option<Spanned<f64>>,
    gain: Option<Spanned<f64>>,
    limits: Option<Spanned<Vec<f64>>>,
    /// Link mass (kg).
    pub(super) mass: Option<Spanned<f64>>,
    /// Centre of mass in the link frame (file length unit).
    pub(super) com: Option<Spanned<Vec<f64>>>,
    /// Nominal joint compliance (file angle unit per N·m).
    pub(super) compliance: Option<Spanned<f64>>,
    /// Nominal backlash `jN.b` (file angle unit, length unit for a prismatic joint); present: the joint has the term.
    pub(super) backlash: Option<Spanned<f64>>,
    /// Harmonic numbers of the joint's periodic error (`jN.h{h}s`, `jN.h{h}c`).
    pub(super) harmonics: Option<Spanned<Vec<i64>>>,
    /// Nominal sine coefficients, one per harmonic (file angle unit; default 0).
    pub(super) harmonic_sin: Option<Spanned<Vec<f64>>>,
    /// Nominal cosine coefficients, one per harmonic (file angle unit; default 0).
    pub(super) harmonic_cos: Option<Spanned<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct IdentifyDoc {
    include: Option<Spanned<Vec<String>>>,
    exclude: Option<Spanned<Vec<String>>>,
}

pub(super) struct Ctx<'a> {
    path: &'a str,
    text: &'a str,
}

impl Ctx<'_> {
    fn line_of(&self, offset: usize) -> usize {
        self.text.as_bytes()[..offset.min(self.text.len())]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    }
    /// The option named by the string field `field` (see [`names::parse`]).
    fn pick<T: Copy>(&self, v: &Spanned<String>, field: &str, options: &[(&str, T)]) -> Result<T> {
        names::parse(v.get_ref(), options)
            .or_else(|why| self.err(v.span(), format!("field `{field}` {why}")))
    }
    pub(super) fn err<T>(&self, span: std::ops::Range<usize>, message: String) -> Result<T> {
        Err(KinematicsError::RobotFile {
            path: self.path.to_string(),
            line: Some(self.line_of(span.start)),
            message,
        })
    }
}

/// Read a robot description file.
///
/// # Errors
/// [`KinematicsError::RobotFile`] naming the file, line and field for unreadable files, TOML syntax errors, unknown or
/// missing keys (including a missing `[units]` table), unknown units or conventions and limits that are not
/// `[min, max]`; every refusal of [`Robot::new`] (non-finite numbers, a β on a DH link, limits or a gain on a fixed
/// link, inverted limits, no moving joint) is reported the same way, naming the file's field and its line.
pub fn load(path: &std::path::Path) -> Result<RobotFile> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| KinematicsError::RobotFile {
        path: shown.clone(),
        line: None,
        message: format!("cannot read the file: {e}"),
    })?;
    parse(&text, &shown)
}

/// Parse the text of a robot description; `path` is only used in error messages.
///
/// # Errors
/// As [`load`].
pub fn parse(text: &str, path: &str) -> Result<RobotFile> {
    let ctx = Ctx { path, text };
    let doc: FileDoc = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| ctx.line_of(s.start));
        KinematicsError::RobotFile {
            path: path.to_string(),
            line,
            message: e.message().trim().to_string(),
        }
    })?;
    let conv = ctx.pick(
        &doc.convention,
        "convention",
        &Convention::ALL.map(|c| (c.as_str(), c)),
    )?;
    let units = doc.units.get_ref();
    let ls = ctx.pick(&units.length, "units.length", &[("m", 1.0), ("mm", 1e-3)])?;
    let angle_deg = ctx.pick(
        &units.angle,
        "units.angle",
        &[("rad", false), ("deg", true)],
    )?;
    let as_ = if angle_deg {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    };
    let frame = |f: &Spanned<FrameDoc>| {
        let f = f.get_ref();
        FramePose {
            x: f.x.get_ref() * ls,
            y: f.y.get_ref() * ls,
            z: f.z.get_ref() * ls,
            rz: f.rz.get_ref() * as_,
            ry: f.ry.get_ref() * as_,
            rx: f.rx.get_ref() * as_,
        }
    };
    let mut links = Vec::new();
    for (i, j) in doc.joints.get_ref().iter().enumerate() {
        let j = j.get_ref();
        let f = |k: &str| format!("joints[{}].{k}", i + 1);
        let jt = match &j.kind {
            None => JointType::Revolute,
            Some(k) => ctx.pick(k, &f("type"), &JointType::ALL.map(|t| (t.as_str(), t)))?,
        };
        let limits = match &j.limits {
            None => None,
            Some(l) => match l.get_ref()[..] {
                [lo, hi] => {
                    let s = if jt == JointType::Prismatic { ls } else { as_ };
                    Some((lo * s, hi * s))
                }
                ref v => {
                    return ctx.err(
                        l.span(),
                        format!(
                            "field `{}` must be [min, max] (2 numbers), got {} numbers",
                            f("limits"),
                            v.len()
                        ),
                    )
                }
            },
        };
        links.push(LinkSpec {
            joint_type: jt,
            a: j.a.get_ref() * ls,
            alpha: j.alpha.get_ref() * as_,
            d: j.d.get_ref() * ls,
            theta: j.theta.get_ref() * as_,
            beta: j.beta.as_ref().map(|b| b.get_ref() * as_),
            gain: j.gain.as_ref().map_or(1.0, |g| *g.get_ref()),
            limits,
        });
    }
    let name = doc.name.clone().unwrap_or_else(|| {
        std::path::Path::new(path)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let spec = RobotSpec {
        name,
        convention: conv,
        links,
        base: doc.base.as_ref().map(frame),
        tool: doc.tool.as_ref().map(frame),
    };
    // `Robot::new` validates the description (the one place it is done); here its error gets the file and line.
    let mut robot = Robot::new(&spec).map_err(|e| in_file(&ctx, &doc, e))?;
    check_complete(&ctx, &doc)?;
    let joints: Vec<&JointDoc> = doc.joints.get_ref().iter().map(|j| j.get_ref()).collect();
    if let Some(g) = super::gravity::spec(
        &ctx,
        &joints,
        doc.gravity.as_ref(),
        doc.payload.as_ref(),
        (ls, as_),
    )? {
        robot = robot.with_gravity(&g).map_err(|e| in_file(&ctx, &doc, e))?;
    }
    if let Some(t) = super::joint_terms::spec(&ctx, &joints, &spec.links, (ls, as_))? {
        robot = robot
            .with_joint_terms(&t)
            .map_err(|e| in_file(&ctx, &doc, e))?;
    }
    let identify_source = match &doc.identify {
        Some(id) if id.include.is_none() && id.exclude.is_none() => format!(
            "the default set of {path} (an empty [identify] table: every link's a, alpha, d, theta, beta)"
        ),
        Some(id) => {
            let mut sel: Vec<usize> = match &id.include {
                Some(inc) => select(&ctx, &robot, inc, "identify.include")?,
                None => robot.identified_indices(),
            };
            if let Some(exc) = &id.exclude {
                let ex = select(&ctx, &robot, exc, "identify.exclude")?;
                sel.retain(|i| !ex.contains(i));
            }
            robot = robot.with_identify(&sel)?;
            format!("the [identify] table of {path}")
        }
        None => no_identify_table(&ctx)?,
    };
    Ok(RobotFile {
        robot,
        description: doc.description,
        source: doc.source,
        identify_source,
    })
}

/// A file cut short at a table boundary is valid TOML: the declared link count and the required identify declaration
/// make it detectable.
fn check_complete(ctx: &Ctx<'_>, doc: &FileDoc) -> Result<()> {
    let found = doc.joints.get_ref().len();
    match &doc.links {
        None => ctx.err(
            doc.joints.span(),
            format!(
                "field `links` is missing: declare the number of [[joints]] tables before the first table (here \
                 `links = {found}`), so that a file cut short is detected"
            ),
        ),
        Some(n) if *n.get_ref() != found as i64 => ctx.err(
            n.span(),
            format!(
                "the file declares `links = {}` but has {found} [[joints]] table(s): it is incomplete (cut short?) or \
                 the count is wrong",
                n.get_ref()
            ),
        ),
        Some(_) => Ok(()),
    }
}

/// The error for a file without its closing `[identify]` table.
fn no_identify_table<T>(ctx: &Ctx<'_>) -> Result<T> {
    Err(KinematicsError::RobotFile {
        path: ctx.path.to_string(),
        line: Some(ctx.text.lines().count().max(1)),
        message: "the file has no [identify] table: every robot file ends with one (an empty `[identify]` for the \
                  default set of identified parameters), so that a file cut short before it is detected"
            .into(),
    })
}

/// A [`Robot::new`] error about the field `jN.key`, `base.key`, `tool.key` or `links` as the file's field
/// (`joints[N].key`, …) at its line.
fn in_file(ctx: &Ctx<'_>, doc: &FileDoc, e: KinematicsError) -> KinematicsError {
    let (field, message) = match &e {
        KinematicsError::InvalidField { field, reason } => (field.as_str(), format!(": {reason}")),
        KinematicsError::NonFinite { what, value, .. } => (
            what.as_str(),
            format!(" must be a finite number, got {value}"),
        ),
        _ => {
            return KinematicsError::RobotFile {
                path: ctx.path.to_string(),
                line: None,
                message: e.to_string(),
            }
        }
    };
    let (name, span) = locate(doc, field);
    KinematicsError::RobotFile {
        path: ctx.path.to_string(),
        line: Some(ctx.line_of(span.start)),
        message: format!("field `{name}`{message}"),
    }
}

/// The file's name and the span of a model field: `jN.key` is `joints[N].key`, `base.key` and `tool.key` keep their
/// names, `links` is `joints`; a key the file does not give (a default) points at its table.
fn locate(doc: &FileDoc, field: &str) -> (String, std::ops::Range<usize>) {
    let (head, key) = field.split_once('.').unwrap_or((field, ""));
    let frame_key = |f: &FrameDoc| match key {
        "x" => Some(f.x.span()),
        "y" => Some(f.y.span()),
        "z" => Some(f.z.span()),
        "rz" => Some(f.rz.span()),
        "ry" => Some(f.ry.span()),
        "rx" => Some(f.rx.span()),
        _ => None,
    };
    let frame = match head {
        "base" => doc.base.as_ref(),
        "tool" => doc.tool.as_ref(),
        _ => None,
    };
    match (head, &doc.payload, &doc.gravity) {
        ("payload", Some(p), _) => return (field.to_string(), p.span()),
        ("gravity", _, Some(g)) => return (field.to_string(), g.span()),
        _ => {}
    }
    if let Some(f) = frame {
        return (
            field.to_string(),
            frame_key(f.get_ref()).unwrap_or(f.span()),
        );
    }
    let joint = head
        .strip_prefix('j')
        .and_then(|n| n.parse::<usize>().ok())
        .and_then(|n| Some((n, doc.joints.get_ref().get(n.checked_sub(1)?)?)));
    match joint {
        Some((n, j)) => {
            let jd = j.get_ref();
            let span = match key {
                "a" => Some(jd.a.span()),
                "alpha" => Some(jd.alpha.span()),
                "d" => Some(jd.d.span()),
                "theta" => Some(jd.theta.span()),
                "beta" => jd.beta.as_ref().map(|v| v.span()),
                "gain" => jd.gain.as_ref().map(|v| v.span()),
                "limits" => jd.limits.as_ref().map(|v| v.span()),
                "mass" => jd.mass.as_ref().map(|v| v.span()),
                "com" => jd.com.as_ref().map(|v| v.span()),
                "c" => jd.compliance.as_ref().map(|v| v.span()),
                "b" => jd.backlash.as_ref().map(|v| v.span()),
                "harmonics" => jd.harmonics.as_ref().map(|v| v.span()),
                _ => None,
            };
            let key = match key {
                "c" => "compliance",
                "b" => "backlash",
                k => k,
            };
            (format!("joints[{n}].{key}"), span.unwrap_or(j.span()))
        }
        None => ("joints".to_string(), doc.joints.span()),
    }
}

fn select(
    ctx: &Ctx<'_>,
    robot: &Robot,
    pats: &Spanned<Vec<String>>,
    field: &str,
) -> Result<Vec<usize>> {
    match robot.select(pats.get_ref()) {
        Ok(v) => Ok(v),
        Err(KinematicsError::UnknownParameter { name, .. })
            if name.ends_with(".c") && robot.gravity().is_none() =>
        {
            ctx.err(
                pats.span(),
                format!(
                    "field `{field}`: `{name}` asks for joint compliance, but the robot has no masses: give the \
                     links' `mass` and `com` (or a [payload]) to model compliance under gravity"
                ),
            )
        }
        Err(KinematicsError::UnknownParameter { name, known }) => ctx.err(
            pats.span(),
            format!("field `{field}`: `{name}` matches no parameter (the model has {known})"),
        ),
        Err(e) => Err(e),
    }
}

#[cfg(test)]
pub(in crate::robot_file) mod tests {
    use super::*;

    /// A description using every key.
    pub(in crate::robot_file) const GOOD: &str = r#"links = 2
name = "t"
convention = "mdh"
[units]
length = "mm"
angle = "deg"
[base]
x = 1
y = 2
z = 3
rz = 10
ry = 0
rx = 0
[[joints]]
a = 0
alpha = 90
d = 100
theta = 0
limits = [-90, 90]
[[joints]]
type = "prismatic"
a = 10
alpha = 0
d = 0
theta = 0
beta = 0.5
[identify]
include = ["j*.a", "base.*"]
exclude = ["base.rz"]
"#;

    /// A file cut at any table boundary is refused (it would otherwise load as a shorter robot, or lose its
    /// identify set), naming the cause.
    #[test]
    fn truncated_files_are_refused() {
        let lines: Vec<&str> = GOOD.lines().collect();
        let mut cuts = 0;
        for (i, l) in lines.iter().enumerate() {
            if i > 0 && l.starts_with('[') {
                let text = lines[..i].join("\n") + "\n";
                let e = parse(&text, "cut.toml").unwrap_err().to_string();
                assert!(
                    e.contains("cut short") || e.contains("missing") || e.contains("[identify]"),
                    "cut before line {}: {e}",
                    i + 1
                );
                cuts += 1;
            }
        }
        assert!(cuts >= 5);
        assert!(parse(GOOD, "t.toml").is_ok());
    }

    #[test]
    fn parse_good() {
        let f = parse(GOOD, "t.toml").unwrap();
        let r = f.robot;
        assert_eq!(r.n_joints(), 2);
        let ids: Vec<_> = r
            .identified_indices()
            .iter()
            .map(|&i| r.parameters()[i].name.clone())
            .collect();
        assert_eq!(
            ids,
            ["base.x", "base.y", "base.z", "base.ry", "base.rx", "j1.a", "j2.a"]
        );
        assert!((r.parameters()[r.param_index("j1.d").unwrap()].value - 0.1).abs() < 1e-15);
        assert!((r.joint_limits()[0].unwrap().1 - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }

    fn err_of(text: &str) -> String {
        parse(text, "bad.toml").unwrap_err().to_string()
    }

    #[test]
    fn errors_name_file_line_and_field() {
        let e = err_of(&GOOD.replace("theta = 0\nlimits", "theta = 0\nfoo = 1\nlimits"));
        assert!(
            e.starts_with("bad.toml:") && e.contains("unknown field `foo`"),
            "{e}"
        );
        let e = err_of(&GOOD.replace("[units]\nlength = \"mm\"\nangle = \"deg\"\n", ""));
        assert!(e.contains("missing field `units`"), "{e}");
        let e = err_of(&GOOD.replace("angle = \"deg\"", "angle = \"grad\""));
        assert!(e.contains("units.angle") && e.contains("bad.toml:6"), "{e}");
        let e = err_of(&GOOD.replace("d = 100", "d = nan"));
        assert!(e.contains("joints[1].d") && e.contains("finite"), "{e}");
        let e = err_of(&GOOD.replace("limits = [-90, 90]", "limits = [-90, 90, 3]"));
        assert!(
            e.contains("joints[1].limits") && e.contains("2 numbers"),
            "{e}"
        );
        let e = err_of(&GOOD.replace("\"j*.a\"", "\"j*.q\""));
        assert!(e.contains("identify.include") && e.contains("j*.q"), "{e}");
        let e = err_of(&GOOD.replace("a = 10\n", ""));
        assert!(e.contains("missing field `a`"), "{e}");
        let e = err_of(&GOOD.replace("convention = \"mdh\"", "convention = \"dh\""));
        assert!(e.contains("joints[2].beta"), "{e}");
    }

    /// The refusals of `Robot::new` (the one validation of a description) come back with the file's field name and
    /// the line of that field.
    #[test]
    fn model_refusals_name_the_line_of_the_field() {
        let line_of =
            |text: &str, needle: &str| text[..text.find(needle).unwrap()].matches('\n').count() + 1;
        let cases = [
            // (edit of GOOD, expected field, words of the reason, text on the expected line)
            (
                ("convention = \"mdh\"", "convention = \"dh\""),
                "joints[2].beta",
                "modified DH",
                "beta = 0.5",
            ),
            (("d = 100", "d = nan"), "joints[1].d", "finite", "d = nan"),
            (("ry = 0", "ry = inf"), "base.ry", "finite", "ry = inf"),
            (
                ("limits = [-90, 90]", "limits = [90, -90]"),
                "joints[1].limits",
                "above the upper limit",
                "limits = [90",
            ),
            (
                ("limits = [-90, 90]", "limits = [-inf, 90]"),
                "joints[1].limits",
                "finite",
                "limits = [-inf",
            ),
            (
                ("type = \"prismatic\"", "type = \"fixed\"\ngain = 2"),
                "joints[2].gain",
                "fixed link",
                "gain = 2",
            ),
            (
                ("theta = 0\nlimits", "type = \"fixed\"\ntheta = 0\nlimits"),
                "joints[1].limits",
                "fixed link",
                "limits = [-90",
            ),
        ];
        for ((from, to), field, words, at) in cases {
            let text = GOOD.replace(from, to);
            let e = err_of(&text);
            let want = format!("bad.toml:{}: field `{field}`", line_of(&text, at));
            assert!(
                e.starts_with(&want) && e.contains(words),
                "{e} (wanted {want} … {words})"
            );
        }
        let only_fixed = "convention = \"dh\"\n[units]\nlength = \"m\"\nangle = \"rad\"\n\n[[joints]]\ntype = \"fixed\"\na = 0\nalpha = 0\nd = 0\ntheta = 0\n";
        let e = err_of(only_fixed);
        assert!(
            e.starts_with("bad.toml:6: field `joints`") && e.contains("moving"),
            "{e}"
        );
        let e =
            err_of("convention = \"dh\"\njoints = []\n[units]\nlength = \"m\"\nangle = \"rad\"\n");
        assert!(
            e.starts_with("bad.toml:2: field `joints`") && e.contains("at least one link"),
            "{e}"
        );
        // a fixed link's gain of 1 is its only possible value, so it is accepted
        let ok = GOOD.replace("type = \"prismatic\"", "type = \"fixed\"\ngain = 1");
        assert!(parse(&ok, "ok.toml").is_ok());
    }
}
