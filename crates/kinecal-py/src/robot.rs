//! `kinecal._core.Robot`: the serial-robot model and its batch kinematics.

use crate::arrays::{into_array, joints_slice, reserve};
use crate::batch::{run_batch, Output};
use crate::errors::{attached, detached, raise, Kind};
use crate::joint_errors;
use crate::parse;
use kinecal_kinematics::eval::{
    fk_batch, identification_jacobian_batch, joint_error_jacobian_batch, joint_jacobian_batch,
    positions_batch, Program, Span,
};
use kinecal_kinematics::robot::{Harmonic, JointTermsSpec};
use kinecal_kinematics::robot_file::{self, FileUnits, RobotFile};
use kinecal_kinematics::{builtin, FramePose, KinematicsError, LinkSpec, Robot, RobotSpec};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use std::path::PathBuf;
use std::sync::Arc;

/// `(jacobian, poses or None)` returned by `identification_jacobian`.
type JacAndPoses<'py> = (Bound<'py, PyArray2<f64>>, Option<Bound<'py, PyArray3<f64>>>);

/// A serial robot: links, base and tool frames, named parameters (SI units). Immutable.
#[pyclass(name = "Robot", module = "kinecal._core", frozen)]
pub struct PyRobot {
    pub(crate) inner: Arc<Robot>,
    description: Option<String>,
    source: Option<String>,
    /// Where the identify flags come from, in words.
    identify_source: String,
    /// The parameter table, made on first use (the robot is immutable).
    table: PyOnceLock<Py<crate::results::PyParameterTable>>,
}

impl From<RobotFile> for PyRobot {
    fn from(f: RobotFile) -> PyRobot {
        PyRobot {
            inner: Arc::new(f.robot),
            description: f.description,
            source: f.source,
            identify_source: f.identify_source,
            table: PyOnceLock::new(),
        }
    }
}

impl PyRobot {
    fn wrap(&self, r: Robot) -> PyRobot {
        PyRobot {
            inner: Arc::new(r),
            description: self.description.clone(),
            source: self.source.clone(),
            identify_source: self.identify_source.clone(),
            table: PyOnceLock::new(),
        }
    }
}

fn span(base: bool, tool: bool) -> Span {
    Span { base, tool }
}

/// Fewest configurations per parallel chunk for the Jacobian kernels (≈ 0.1 ms of work per chunk: small enough that
/// a 10 000-configuration batch makes 4 chunks per thread, which work stealing balances when one vCPU is slowed).
const MIN_CHUNK: usize = 1024;
/// Fewest configurations per parallel chunk for FK and positions (≈ 30–40 ns each: ≈ 0.3 ms per chunk). A chunk
/// must outweigh rayon's fork/join, which costs 10–90 µs when the workers have gone to sleep on a virtual machine.
const MIN_CHUNK_FK: usize = 8192;
/// A core batch function: (program, joints n × J, output).
type BatchKernel = fn(&Program, &[f64], &mut [f64]) -> Result<(), KinematicsError>;

/// A batch FK-type call: borrow `joints`, compile the robot for the span (no Jacobian columns), and fill a fresh
/// output of `width` values per configuration with `kernel` via [`run_batch`] (parallel chunks of at least
/// `min_chunk` configurations), detached from the interpreter. Returns (output, n).
fn fk_type_batch(
    py: Python<'_>,
    robot: &Robot,
    joints: &PyReadonlyArray2<'_, f64>,
    directions: &Option<PyReadonlyArray2<'_, f64>>,
    span: Span,
    (width, min_chunk): (usize, usize),
    kernel: BatchKernel,
) -> PyResult<(Output, usize)> {
    let nj = robot.n_joints();
    let (q, n) = joints_slice(py, joints, nj)?;
    let d = joint_errors::directions_slice(py, directions, n, nj)?;
    let mut out = reserve(width, n)?;
    detached(py, || {
        let prog = Program::new(robot, span, &[])?;
        // Joint errors (compliance, backlash, periodic terms): the kernels see the effective joint values, made per
        // chunk in parallel (a chunk then costs ≈ 10× more: Jacobian-sized chunks).
        let values = robot.values();
        let layer = joint_errors::layer(robot, &values, q, d)?;
        if !layer.active() {
            return run_batch(q, n, nj, min_chunk, &mut out, None, |qp, o, _| {
                kernel(&prog, qp, o)
            });
        }
        let q0 = q.as_ptr() as usize;
        run_batch(q, n, nj, MIN_CHUNK, &mut out, None, |qp, o, _| {
            let first = (qp.as_ptr() as usize - q0) / std::mem::size_of::<f64>() / nj;
            let mut qe = Vec::new();
            qe.try_reserve_exact(qp.len())
                .map_err(|_| KinematicsError::InvalidModel {
                    reason: format!("cannot allocate {} effective joint values", qp.len()),
                })?;
            qe.resize(qp.len(), 0.0);
            layer.eval_rows(first, qp, &mut qe)?;
            kernel(&prog, &qe, o)
        })
    })?;
    Ok((out, n))
}

fn frame6(py: Python<'_>, v: Option<Vec<f64>>, what: &str) -> PyResult<Option<FramePose>> {
    match v {
        None => Ok(None),
        Some(v) if v.len() == 6 => Ok(Some(FramePose::from_array([
            v[0], v[1], v[2], v[3], v[4], v[5],
        ]))),
        Some(v) => Err(raise(
            py,
            Kind::Data,
            format!(
                "`{what}` must have 6 values (x, y, z, rz, ry, rx), got {}",
                v.len()
            ),
        )),
    }
}

#[pymethods]
impl PyRobot {
    /// Read a TOML robot description file.
    #[staticmethod]
    fn from_toml(py: Python<'_>, path: PathBuf) -> PyResult<PyRobot> {
        let f = detached(py, || robot_file::load(&path))?;
        Ok(f.into())
    }

    /// Parse the text of a TOML robot description; `name` is used in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml_str(py: Python<'_>, text: &str, name: &str) -> PyResult<PyRobot> {
        let f = attached(py, robot_file::parse(text, name))?;
        Ok(f.into())
    }

    /// A built-in robot by name (see `builtin_robots()`).
    #[staticmethod]
    fn builtin(py: Python<'_>, name: &str) -> PyResult<PyRobot> {
        let f = attached(py, builtin::load_file(name))?;
        Ok(f.into())
    }

    /// Build a robot from per-link arrays (SI units: metres, radians).
    #[staticmethod]
    #[pyo3(signature = (name, convention, a, alpha, d, theta, beta, joint_types, gain, lower, upper, base, tool))]
    #[allow(clippy::too_many_arguments)]
    fn from_links(
        py: Python<'_>,
        name: String,
        convention: &str,
        a: Vec<f64>,
        alpha: Vec<f64>,
        d: Vec<f64>,
        theta: Vec<f64>,
        beta: Vec<Option<f64>>,
        joint_types: Vec<String>,
        gain: Vec<f64>,
        lower: Vec<Option<f64>>,
        upper: Vec<Option<f64>>,
        base: Option<Vec<f64>>,
        tool: Option<Vec<f64>>,
    ) -> PyResult<PyRobot> {
        let conv = parse::convention(py, convention)?;
        let n = a.len();
        for (what, len) in [
            ("alpha", alpha.len()),
            ("d", d.len()),
            ("theta", theta.len()),
            ("beta", beta.len()),
            ("joint_types", joint_types.len()),
            ("gain", gain.len()),
            ("lower", lower.len()),
            ("upper", upper.len()),
        ] {
            if len != n {
                return Err(raise(
                    py,
                    Kind::Data,
                    format!("`{what}` must have {n} entries (one per link, as `a`), got {len}"),
                ));
            }
        }
        let mut links = Vec::with_capacity(n);
        for i in 0..n {
            let limits = match (lower[i], upper[i]) {
                (Some(lo), Some(hi)) => Some((lo, hi)),
                (None, None) => None,
                _ => {
                    return Err(raise(
                        py,
                        Kind::Data,
                        format!("link {}: give both joint limits or neither", i + 1),
                    ))
                }
            };
            links.push(LinkSpec {
                joint_type: parse::joint_type(py, &joint_types[i], i)?,
                a: a[i],
                alpha: alpha[i],
                d: d[i],
                theta: theta[i],
                beta: beta[i],
                gain: gain[i],
                limits,
            });
        }
        let spec = RobotSpec {
            name,
            convention: conv,
            links,
            base: frame6(py, base, "base")?,
            tool: frame6(py, tool, "tool")?,
        };
        let r = attached(py, Robot::new(&spec))?;
        Ok(PyRobot {
            inner: Arc::new(r),
            description: None,
            source: None,
            identify_source: "the default set of a robot built from link arrays (every link's a, alpha, d, theta, \
                              beta)"
                .into(),
            table: PyOnceLock::new(),
        })
    }

    /// Model name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }
    /// `"dh"` or `"mdh"`.
    #[getter]
    fn convention(&self) -> &'static str {
        self.inner.convention().as_str()
    }
    /// The file's `description`, if any.
    #[getter]
    fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }
    /// The file's `source`, if any.
    #[getter]
    fn source(&self) -> Option<&str> {
        self.source.as_deref()
    }
    /// Number of moving joints.
    #[getter]
    fn n_joints(&self) -> usize {
        self.inner.n_joints()
    }
    /// Number of links (moving and fixed).
    #[getter]
    fn n_links(&self) -> usize {
        self.inner.n_links()
    }
    /// Type of each moving joint.
    #[getter]
    fn joint_types(&self) -> Vec<&'static str> {
        self.inner
            .joint_types()
            .iter()
            .map(|t| t.as_str())
            .collect()
    }
    /// Joint type of each link (moving and fixed), link order.
    #[getter]
    fn link_joint_types(&self) -> Vec<&'static str> {
        self.inner
            .links()
            .iter()
            .map(|l| l.joint_type.as_str())
            .collect()
    }
    /// Joint limits (J, 2), SI; NaN where unknown.
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let v: Vec<f64> = self
            .inner
            .joint_limits()
            .iter()
            .flat_map(|l| l.map_or([f64::NAN; 2], |(a, b)| [a, b]))
            .collect();
        PyArray1::from_vec(py, v).reshape([self.inner.n_joints(), 2])
    }
    /// Whether the model has base / tool parameters.
    #[getter]
    fn has_base(&self) -> bool {
        self.inner.has_base()
    }
    #[getter]
    fn has_tool(&self) -> bool {
        self.inner.has_tool()
    }

    /// Indices of parameters matching `*`-patterns, chain order.
    fn select(&self, py: Python<'_>, patterns: Vec<String>) -> PyResult<Vec<usize>> {
        attached(py, self.inner.select(&patterns))
    }

    /// A copy with new current values (SI, one per parameter).
    fn with_values(&self, py: Python<'_>, values: PyReadonlyArray1<'_, f64>) -> PyResult<PyRobot> {
        let v = values
            .as_slice()
            .map_err(|_| raise(py, Kind::Data, "`values` must be contiguous".into()))?;
        Ok(self.wrap(attached(py, self.inner.with_values(v))?))
    }

    /// A copy whose identify flags are exactly the parameters at `indices`; `source` says where that choice comes
    /// from (results report it).
    #[pyo3(signature = (indices, source = None))]
    fn with_identify(
        &self,
        py: Python<'_>,
        indices: Vec<usize>,
        source: Option<String>,
    ) -> PyResult<PyRobot> {
        let mut r = self.wrap(attached(py, self.inner.with_identify(&indices))?);
        r.identify_source = source.unwrap_or_else(|| "a set given to Robot.with_identify".into());
        Ok(r)
    }

    /// Where the identify flags come from, in words (a robot file's [identify] table, the default set, …).
    #[getter]
    fn identify_source(&self) -> &str {
        &self.identify_source
    }

    /// The parameters: names, units, nominal and current values, identify flags.
    #[getter]
    fn parameters(&self, py: Python<'_>) -> PyResult<Py<crate::results::PyParameterTable>> {
        let t = self.table.get_or_try_init(py, || {
            Py::new(
                py,
                crate::results::PyParameterTable::new(self.inner.parameters().to_vec()),
            )
        })?;
        Ok(t.clone_ref(py))
    }

    /// A copy with new base/tool frames ((x, y, z, rz, ry, rx), SI; None removes a frame).
    #[pyo3(signature = (base, tool))]
    fn with_frames(
        &self,
        py: Python<'_>,
        base: Option<Vec<f64>>,
        tool: Option<Vec<f64>>,
    ) -> PyResult<PyRobot> {
        let (b, t) = (frame6(py, base, "base")?, frame6(py, tool, "tool")?);
        Ok(self.wrap(attached(py, self.inner.with_frames(b, t))?))
    }

    /// A copy with another payload (`mass` kg, `com` (x, y, z) m in the flange frame; both None: no payload): the
    /// load a data set was measured with, for a robot with masses (joint compliance under gravity).
    #[pyo3(signature = (mass, com))]
    fn with_payload(
        &self,
        py: Python<'_>,
        mass: Option<f64>,
        com: Option<Vec<f64>>,
    ) -> PyResult<PyRobot> {
        let p = joint_errors::payload(py, mass, com)?;
        Ok(self.wrap(attached(py, self.inner.with_payload(p))?))
    }

    /// A copy with backlash and periodic joint-error terms, per link: `backlash` the nominal `jN.b` (rad, m for a
    /// prismatic joint) or None for no term; `harmonics` a list of (h, sin, cos) nominal coefficients (rad). The
    /// new parameters are fixed; an existing set of such terms is replaced (kept terms keep their identify flag).
    fn with_joint_terms(
        &self,
        py: Python<'_>,
        backlash: Vec<Option<f64>>,
        harmonics: Vec<Vec<(u32, f64, f64)>>,
    ) -> PyResult<PyRobot> {
        let spec = JointTermsSpec {
            backlash,
            harmonics: harmonics
                .into_iter()
                .map(|h| {
                    h.into_iter()
                        .map(|(order, sin, cos)| Harmonic { order, sin, cos })
                        .collect()
                })
                .collect(),
        };
        Ok(self.wrap(attached(py, self.inner.with_joint_terms(&spec))?))
    }

    /// The backlash and periodic terms per link: (backlash values or None, [(h, sin, cos), …]); both lists empty
    /// for a robot without such terms.
    #[allow(clippy::type_complexity)]
    fn joint_terms(&self) -> (Vec<Option<f64>>, Vec<Vec<(u32, f64, f64)>>) {
        match self.inner.joint_terms_spec() {
            None => (Vec::new(), Vec::new()),
            Some(t) => (
                t.backlash,
                t.harmonics
                    .into_iter()
                    .map(|h| h.into_iter().map(|x| (x.order, x.sin, x.cos)).collect())
                    .collect(),
            ),
        }
    }

    /// Whether evaluating this robot needs the approach directions of the joints (a non-zero backlash).
    #[getter]
    fn needs_directions(&self) -> bool {
        self.inner.needs_directions(&self.inner.values(), &[])
    }

    /// The payload (mass kg, centre of mass m in the flange frame), or None.
    #[getter]
    fn payload(&self) -> Option<(f64, [f64; 3])> {
        self.inner.gravity()?.payload().map(|m| (m.mass, m.com))
    }

    /// Static holding torques against gravity (N·m), joints (n, J) → (n, J); 0 for prismatic joints.
    fn gravity_torques<'py>(
        &self,
        py: Python<'py>,
        joints: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let nj = self.inner.n_joints();
        let (q, n) = joints_slice(py, &joints, nj)?;
        let r = &self.inner;
        let values = r.values();
        let mut out = reserve(nj, n)?;
        detached(py, || {
            run_batch(q, n, nj, MIN_CHUNK, &mut out, None, |q, o, _| {
                let t = kinecal_kinematics::eval::joint_torques(r, &values, q)?;
                o.copy_from_slice(&t);
                Ok(())
            })
        })?;
        into_array(py, out, [n, nj])
    }

    /// A copy whose current values become its nominal values.
    fn values_as_nominal(&self) -> PyRobot {
        self.wrap(self.inner.values_as_nominal())
    }

    /// The robot as a TOML robot description (current values).
    #[pyo3(signature = (length = "mm", angle = "deg"))]
    fn to_toml(&self, py: Python<'_>, length: &str, angle: &str) -> PyResult<String> {
        let (mm, deg) = (
            parse::length_in_mm(py, length)?,
            parse::angle_in_deg(py, angle)?,
        );
        Ok(robot_file::to_toml(
            &self.inner,
            FileUnits { mm, deg },
            self.description.as_deref(),
            self.source.as_deref(),
        ))
    }

    /// Batch forward kinematics: joints (n, J) → poses (n, 4, 4). Batches of ≥ 16384 configurations run in parallel
    /// on rayon's global pool (`RAYON_NUM_THREADS`), bit-identical to a serial run.
    #[pyo3(signature = (joints, base = true, tool = true, directions = None))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        joints: PyReadonlyArray2<'py, f64>,
        base: bool,
        tool: bool,
        directions: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (out, n) = fk_type_batch(
            py,
            &self.inner,
            &joints,
            &directions,
            span(base, tool),
            (16, MIN_CHUNK_FK),
            fk_batch,
        )?;
        into_array(py, out, [n, 4, 4])
    }

    /// Batch TCP positions: joints (n, J) → (n, 3). Batches of ≥ 16384 configurations run in parallel on rayon's
    /// global pool (`RAYON_NUM_THREADS`), bit-identical to a serial run.
    #[pyo3(signature = (joints, base = true, tool = true, directions = None))]
    fn positions<'py>(
        &self,
        py: Python<'py>,
        joints: PyReadonlyArray2<'py, f64>,
        base: bool,
        tool: bool,
        directions: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (out, n) = fk_type_batch(
            py,
            &self.inner,
            &joints,
            &directions,
            span(base, tool),
            (3, MIN_CHUNK_FK),
            positions_batch,
        )?;
        into_array(py, out, [n, 3])
    }

    /// Identification Jacobian w.r.t. the parameters at `columns`: returns (jac (r·n, m), poses (n, 4, 4) or None)
    /// with r = 3 (kind "position") or 6 ("pose", rows [dp; dω] in the world frame). The poses are computed only
    /// when `poses` is true. Batches of ≥ 2048 configurations run in parallel on rayon's global thread pool
    /// (`RAYON_NUM_THREADS`), with results bit-identical to a serial run.
    #[pyo3(signature = (joints, columns, kind = "position", base = true, tool = true, poses = true,
        directions = None))]
    #[allow(clippy::too_many_arguments)]
    fn identification_jacobian<'py>(
        &self,
        py: Python<'py>,
        joints: PyReadonlyArray2<'py, f64>,
        columns: Vec<usize>,
        kind: &str,
        base: bool,
        tool: bool,
        poses: bool,
        directions: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<JacAndPoses<'py>> {
        let kind = parse::jacobian_kind(py, kind)?;
        let nj = self.inner.n_joints();
        let (q, n) = joints_slice(py, &joints, nj)?;
        let dirs = joint_errors::directions_slice(py, &directions, n, nj)?;
        let robot = &self.inner;
        let (rows, m) = (kind.rows(), columns.len());
        // Compile first: bad `columns` are refused before any output is allocated.
        let prog = attached(py, Program::new(robot, span(base, tool), &columns))?;
        let mut jac = reserve(rows * m, n)?;
        let mut pose_out = if poses { Some(reserve(16, n)?) } else { None };
        let values = robot.values();
        // Joint errors (compliance, backlash, periodic terms) active: the joint-error layer's exact Jacobian, per
        // piece, with the directions of the piece's rows (found from where the piece starts in `q`).
        let active = robot.joint_errors_active(&values, &columns) || dirs.is_some();
        let q0 = q.as_ptr() as usize;
        detached(py, || {
            run_batch(
                q,
                n,
                nj,
                MIN_CHUNK,
                &mut jac,
                pose_out.as_mut(),
                |qp, j, p| match active {
                    true => {
                        let d = match dirs {
                            Some(d) if qp.len() <= d.len() => {
                                let start =
                                    (qp.as_ptr() as usize - q0) / std::mem::size_of::<f64>();
                                d.get(start..start + qp.len())
                            }
                            _ => dirs,
                        };
                        joint_error_jacobian_batch(
                            &prog, robot, &values, &columns, qp, d, kind, j, p,
                        )
                    }
                    false => identification_jacobian_batch(&prog, qp, kind, j, p),
                },
            )
        })?;
        Ok((
            into_array(py, jac, [rows * n, m])?,
            pose_out.map(|p| into_array(py, p, [n, 4, 4])).transpose()?,
        ))
    }

    /// Geometric joint Jacobian: joints (n, J) → (n, 6, J), rows [dp; dω] in the world frame. Batches of ≥ 2048
    /// configurations run in parallel on rayon's global pool (`RAYON_NUM_THREADS`), bit-identical to a serial run.
    #[pyo3(signature = (joints, base = true, tool = true, directions = None))]
    fn joint_jacobian<'py>(
        &self,
        py: Python<'py>,
        joints: PyReadonlyArray2<'py, f64>,
        base: bool,
        tool: bool,
        directions: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let nj = self.inner.n_joints();
        let (out, n) = fk_type_batch(
            py,
            &self.inner,
            &joints,
            &directions,
            span(base, tool),
            (6 * nj, MIN_CHUNK),
            joint_jacobian_batch,
        )?;
        into_array(py, out, [n, 6, nj])
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "Robot(name={:?}, convention={:?}, n_joints={}, n_parameters={}, identified={})",
            r.name(),
            r.convention().as_str(),
            r.n_joints(),
            r.parameters().len(),
            r.identified_indices().len()
        )
    }
}

/// (name, description) of every built-in robot.
#[pyfunction]
pub fn builtin_robots(py: Python<'_>) -> PyResult<Vec<(String, String)>> {
    let mut out = Vec::new();
    for n in builtin::names() {
        let f = attached(py, builtin::load_file(n))?;
        out.push((n.to_string(), f.description.unwrap_or_default()));
    }
    Ok(out)
}
