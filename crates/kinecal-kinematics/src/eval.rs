//! Forward kinematics and analytic Jacobians, evaluated on a [`Program`] compiled from a [`Robot`].
//!
//! One formula serves every parameter of every convention (DESIGN.md §1): a rotation element about the unit axis `w`
//! through the point `o` moves the reference point `p` by `w × (p − o)` per radian and turns the frame by `w`; a
//! translation element along `w` moves `p` by `w` per metre and does not turn it. `w` and `o` are read off the running
//! frame at the element, so the Jacobian costs one forward pass plus one cross product per column.
//!
//! All results are in the world frame (the frame the base parameters are expressed in; the robot base frame when the
//! model has no base parameters or the base is left out). Pose Jacobian rows are `[dp; dω]` per configuration.

#![allow(non_snake_case)]

use crate::error::{shape, KinematicsError, Result};
use crate::robot::{Motion, Robot, Source};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::ops::{Add, Mul, Sub};
use wide::{f64x4, f64x8};

/// SIMD group of the forward-kinematics path: [`LANES`] configurations at once. Eight lanes are two AVX2 registers
/// per value, which gives the out-of-order core two independent dependency chains to overlap.
type V = f64x8;
/// SIMD group of the Jacobian path ([`JAC_LANES`] configurations): its outputs are large, and eight lanes measured
/// slower there (more output streams in flight).
type V4 = f64x4;

/// Which part of the chain to evaluate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Span {
    /// Include the base frame (world ← robot base). Without it, results are in the robot base frame.
    pub base: bool,
    /// Include the tool frame (flange ← TCP). Without it, the reference point is the flange.
    pub tool: bool,
}

impl Default for Span {
    /// World frame to TCP.
    fn default() -> Self {
        Span {
            base: true,
            tool: true,
        }
    }
}

/// What an identification Jacobian differentiates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianKind {
    /// TCP position: 3 rows per configuration.
    Position,
    /// TCP position then small rotation (world frame): 6 rows per configuration.
    Pose,
}

impl JacobianKind {
    /// Rows per configuration.
    pub fn rows(self) -> usize {
        match self {
            JacobianKind::Position => 3,
            JacobianKind::Pose => 6,
        }
    }
}

/// Arithmetic the kernels run on: one configuration (`f64`) or a SIMD group of [`LANES`] (`wide::f64x8`).
pub trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    /// Broadcast a constant.
    fn splat(v: f64) -> Self;
    /// `(sin, cos)`.
    fn sin_cos(self) -> (Self, Self);
    /// `self · a + b`, fused where the target has FMA.
    fn fma(self, a: Self, b: Self) -> Self;
}

impl Lane for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn fma(self, a: Self, b: Self) -> Self {
        // Without hardware FMA, `f64::mul_add` is a slow library call: use a plain multiply-add then.
        if cfg!(target_feature = "fma") {
            self.mul_add(a, b)
        } else {
            self * a + b
        }
    }
}

/// Vector `(sin x, cos x)`: `wide`'s algorithm (Agner Fog's vector class library: Cody–Waite reduction by π/2 in
/// three parts, Cephes minimax polynomials on [−π/4, π/4]) with the quadrant kept in floating point. `wide` converts
/// the quadrant to integers, which AVX2 cannot do in vector registers (one scalar conversion per lane); here its
/// residues mod 2 and mod 4 come from `floor`, so the whole evaluation stays in vector registers (3× faster).
/// Arguments beyond ±10⁶ rad (never joint angles) take the scalar library path, lane by lane.
macro_rules! simd_sin_cos {
    ($v:ty, $x:expr) => {{
        type T = $v;
        let x: T = $x;
        let xa = x.abs();
        if xa.simd_gt(T::splat(1e6)).any() {
            let (mut s, mut c) = (x.to_array(), x.to_array());
            for (sv, cv) in s.iter_mut().zip(c.iter_mut()) {
                let (a, b) = sv.sin_cos();
                *sv = a;
                *cv = b;
            }
            (T::from(s), T::from(c))
        } else {
            let y = (xa * T::splat(std::f64::consts::FRAC_2_PI)).round_ties_even();
            let r = y.mul_neg_add(
                T::splat(3.061_616_997_868_383e-17 * 2.0),
                y.mul_neg_add(
                    T::splat(7.946_627_356_147_928e-9 * 2.0),
                    y.mul_neg_add(T::splat(7.853_981_554_508_209e-1 * 2.0), xa),
                ),
            );
            let r2 = r * r;
            let ps = T::splat(1.589_623_015_765_465_7e-10)
                .mul_add(r2, T::splat(-2.505_074_776_285_780_7e-8))
                .mul_add(r2, T::splat(2.755_731_362_138_572_5e-6))
                .mul_add(r2, T::splat(-0.0001984126982958954))
                .mul_add(r2, T::splat(8.333_333_333_322_118e-3))
                .mul_add(r2, T::splat(-1.666_666_666_666_663e-1));
            let pc = T::splat(-1.135_853_652_138_768_2e-11)
                .mul_add(r2, T::splat(2.087_570_084_197_473e-9))
                .mul_add(r2, T::splat(-2.755_731_417_929_674e-7))
                .mul_add(r2, T::splat(2.480_158_728_885_170_5e-5))
                .mul_add(r2, T::splat(-1.388_888_888_887_305_6e-3))
                .mul_add(r2, T::splat(4.166_666_666_666_659e-2));
            let s = (r * r2).mul_add(ps, r);
            let c = (r2 * r2).mul_add(pc, r2.mul_neg_add(T::splat(0.5), T::splat(1.0)));
            // Quadrant y mod 4 in {0, 1, 2, 3}, exact in floating point.
            let q = y - T::splat(4.0) * (y * T::splat(0.25)).floor();
            let odd = (q - T::splat(2.0) * (q * T::splat(0.5)).floor()).simd_eq(T::splat(1.0));
            let sin_r = odd.select(c, s);
            let cos_r = odd.select(s, c);
            // sin is negative in quadrants 2, 3 (and odd in x); cos in quadrants 1, 2.
            let sin_neg = q.simd_ge(T::splat(2.0)) ^ x.simd_lt(T::splat(0.0));
            let cos_neg = (q - T::splat(1.5)).abs().simd_lt(T::splat(1.0));
            (sin_neg.select(-sin_r, sin_r), cos_neg.select(-cos_r, cos_r))
        }
    }};
}

/// `Lane` for a `wide` SIMD type: its own splat, vector sin/cos and fused multiply-add.
macro_rules! impl_lane {
    ($v:ty) => {
        impl Lane for $v {
            #[inline(always)]
            fn splat(v: f64) -> Self {
                <$v>::splat(v)
            }
            #[inline(always)]
            fn sin_cos(self) -> (Self, Self) {
                simd_sin_cos!($v, self)
            }
            #[inline(always)]
            fn fma(self, a: Self, b: Self) -> Self {
                <$v>::mul_add(self, a, b)
            }
        }
    };
}
impl_lane!(V4);
impl_lane!(V);

/// Configurations evaluated together by the SIMD path of the batch functions.
pub const LANES: usize = 8;

/// Configurations evaluated together by the SIMD path of [`identification_jacobian_batch`].
pub const JAC_LANES: usize = 4;

/// A rigid frame: rotation columns `r[c][row]` and origin `t`, for one configuration (`T = f64`) or a SIMD group.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameT<T> {
    /// Rotation matrix, stored by columns.
    pub r: [[T; 3]; 3],
    /// Origin.
    pub t: [T; 3],
}

/// A rigid frame of one configuration.
pub type Frame = FrameT<f64>;

impl<T: Lane> FrameT<T> {
    #[inline(always)]
    fn splat(f: &Frame) -> Self {
        let s = T::splat;
        FrameT {
            r: [
                [s(f.r[0][0]), s(f.r[0][1]), s(f.r[0][2])],
                [s(f.r[1][0]), s(f.r[1][1]), s(f.r[1][2])],
                [s(f.r[2][0]), s(f.r[2][1]), s(f.r[2][2])],
            ],
            t: [s(f.t[0]), s(f.t[1]), s(f.t[2])],
        }
    }

    /// Rotate about local axis `A` (0, 1, 2), statically indexed so that the frame can stay in registers.
    #[inline(always)]
    fn rotate_about<const A: usize>(&mut self, c: T, s: T) {
        match A {
            0 => self.rotate_mix::<1, 2>(c, s),
            1 => self.rotate_mix::<2, 0>(c, s),
            _ => self.rotate_mix::<0, 1>(c, s),
        }
    }

    /// Columns U, W ← (c·U + s·W, c·W − s·U): post-multiplication by the rotation about the third axis.
    #[inline(always)]
    fn rotate_mix<const U: usize, const W: usize>(&mut self, c: T, s: T) {
        let a = self.r[U];
        let b = self.r[W];
        let ns = T::splat(0.0) - s;
        self.r[U] = [
            c.fma(a[0], s * b[0]),
            c.fma(a[1], s * b[1]),
            c.fma(a[2], s * b[2]),
        ];
        self.r[W] = [
            c.fma(b[0], ns * a[0]),
            c.fma(b[1], ns * a[1]),
            c.fma(b[2], ns * a[2]),
        ];
    }

    #[inline(always)]
    fn translate_along<const A: usize>(&mut self, v: T) {
        let col = self.r[A];
        self.t = [
            v.fma(col[0], self.t[0]),
            v.fma(col[1], self.t[1]),
            v.fma(col[2], self.t[2]),
        ];
    }
}

impl Frame {
    /// The identity frame.
    pub const IDENTITY: Frame = Frame {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: [0.0; 3],
    };

    /// Row-major 4 × 4 homogeneous matrix.
    pub fn to_matrix_row_major(&self) -> [f64; 16] {
        let r = &self.r;
        [
            r[0][0], r[1][0], r[2][0], self.t[0], r[0][1], r[1][1], r[2][1], self.t[1], r[0][2],
            r[1][2], r[2][2], self.t[2], 0.0, 0.0, 0.0, 1.0,
        ]
    }

    /// As a nalgebra isometry.
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            self.rotation(),
        ));
        Isometry3::from_parts(Translation3::new(self.t[0], self.t[1], self.t[2]), rot)
    }

    /// Rotation as a nalgebra matrix.
    pub fn rotation(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| self.r[j][i])
    }

    /// Origin as a nalgebra vector.
    pub fn origin(&self) -> Vector3<f64> {
        Vector3::new(self.t[0], self.t[1], self.t[2])
    }
}

/// `lanes()`: split a SIMD group of frames into its configurations.
macro_rules! impl_lanes {
    ($v:ty, $n:expr) => {
        impl FrameT<$v> {
            fn lanes(&self) -> [Frame; $n] {
                let r: [[[f64; $n]; 3]; 3] = self.r.map(|c| c.map(|v| v.to_array()));
                let t: [[f64; $n]; 3] = self.t.map(|v| v.to_array());
                std::array::from_fn(|l| Frame {
                    r: [
                        [r[0][0][l], r[0][1][l], r[0][2][l]],
                        [r[1][0][l], r[1][1][l], r[1][2][l]],
                        [r[2][0][l], r[2][1][l], r[2][2][l]],
                    ],
                    t: [t[0][l], t[1][l], t[2][l]],
                })
            }
        }
    };
}
impl_lanes!(V, LANES);
impl_lanes!(V4, JAC_LANES);

const NONE: u32 = u32::MAX;

/// [`Op::exec`] flag: the element's record is kept.
const EXEC_REC: u8 = 15;

#[derive(Clone, Copy, Debug)]
struct Op {
    /// 0..3 rotation about x/y/z; 3..6 translation along x/y/z.
    kind: u8,
    /// What the element loop does, decided at compile time so that the loop does not test it: `3 · form + axis`
    /// with form 0 constant rotation, 1 constant translation, 2 joint rotation, 3 joint translation, 4 identity
    /// (an identified element whose value is zero: only its record is kept); plus [`EXEC_REC`] if it is recorded.
    exec: u8,
    /// Joint index, or NONE for a constant.
    joint: u32,
    gain: f64,
    /// Constant value, or the offset of a joint element.
    value: f64,
    c: f64,
    s: f64,
    /// Jacobian column of the value/offset parameter, or NONE.
    col: u32,
    /// Jacobian column of the gain parameter, or NONE.
    col_gain: u32,
    /// Record slot (frame data kept for Jacobians), or NONE.
    rec: u32,
}

/// How to form one Jacobian column from a recorded pass.
#[derive(Clone, Copy, Debug)]
struct ColPlan {
    /// Record slot of the owning element, or NONE for a column no element owns (zero).
    rec: u32,
    /// Rotation (`w × (p − o)`) or translation (`w`) element.
    rot: bool,
    /// Joint whose value multiplies the column (a gain parameter), or NONE.
    joint: u32,
}

/// A robot compiled for fast repeated evaluation: constants folded, sines and cosines of constant angles
/// precomputed, zero elements dropped, the elements before the first joint (usually the base frame) fused into the
/// start frame — the identified ones among them leave constant records for their Jacobian columns — and each
/// element's form, axis and recording decided once, so the evaluation loop tests nothing but one jump.
///
/// Build one per (robot, span, parameter selection) and reuse it for a whole batch.
#[derive(Clone, Debug)]
pub struct Program {
    init: Frame,
    ops: Vec<Op>,
    /// The elements that own Jacobian columns (also those folded into `init`).
    col_ops: Vec<Op>,
    /// Records of the identified elements folded into `init` (before the first joint): constant, written once.
    const_rec: Vec<(u32, [f64; 6])>,
    /// Indices into `ops` of the joint elements.
    joint_ops: Vec<usize>,
    /// Jacobian columns no op owns (parameters outside the span): always zero.
    zero_cols: Vec<usize>,
    /// Per Jacobian column, how to form it.
    col_plan: Vec<ColPlan>,
    n_joints: usize,
    n_cols: usize,
    n_rec: usize,
    /// Record slot of each joint element.
    joint_rec: Vec<u32>,
    joint_prismatic: Vec<bool>,
    joint_gain: Vec<f64>,
}

/// Caller-owned scratch space for [`Program`] evaluations: reuse one per thread to avoid allocation in hot loops.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    /// Per record slot: axis w (3) and point o (3).
    rec: Vec<[f64; 6]>,
    rec4: Vec<[V4; 6]>,
    q4j: Vec<V4>,
    jv4: Vec<[V4; 2]>,
    q4: Vec<V>,
}

impl Workspace {
    /// Scratch space sized for `program`.
    pub fn new(program: &Program) -> Workspace {
        let mut ws = Workspace::default();
        ws.fit(program);
        ws
    }
    fn fit(&mut self, program: &Program) {
        if self.rec.len() < program.n_rec {
            self.rec.resize(program.n_rec, [0.0; 6]);
            self.rec4.resize(program.n_rec, [V4::ZERO; 6]);
        }
        if self.q4.len() < program.n_joints {
            self.q4.resize(program.n_joints, V::ZERO);
            self.q4j.resize(program.n_joints, V4::ZERO);
            self.jv4.resize(program.n_joints, [V4::ZERO; 2]);
        }
    }
}

impl Program {
    /// Compile `robot` for the given span, with Jacobian columns for the parameter indices in `columns` (column k of
    /// an identification Jacobian is parameter `columns[k]`). Pass an empty slice for forward kinematics only.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidModel`] for a parameter index out of range or listed twice.
    pub fn new(robot: &Robot, span: Span, columns: &[usize]) -> Result<Program> {
        Program::build(robot, &robot.values(), span, columns)
    }

    /// [`Program::new`] for the robot with the parameter values `values` (one per parameter, SI units) instead of
    /// its own: what an identification loop evaluates at every trial point, without copying the robot.
    ///
    /// # Errors
    /// As [`Program::new`]; [`KinematicsError::ShapeMismatch`] or [`KinematicsError::NonFinite`] for `values`.
    pub fn with_values(
        robot: &Robot,
        values: &[f64],
        span: Span,
        columns: &[usize],
    ) -> Result<Program> {
        let np = robot.parameters().len();
        if values.len() != np {
            return Err(shape(
                "values",
                format!("length {np} (one per parameter)"),
                values.len().to_string(),
            ));
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFinite {
                what: "values".into(),
                location: format!("parameter `{}`", robot.parameters()[k].name),
                value: values[k],
            });
        }
        Program::build(robot, values, span, columns)
    }

    fn build(robot: &Robot, values: &[f64], span: Span, columns: &[usize]) -> Result<Program> {
        let np = robot.parameters().len();
        let mut col_of = vec![NONE; np];
        for (k, &p) in columns.iter().enumerate() {
            if p >= np {
                return Err(crate::error::invalid(format!(
                    "parameter index {p} out of range (model has {np})"
                )));
            }
            if col_of[p] != NONE {
                return Err(crate::error::invalid(format!(
                    "parameter `{}` selected twice",
                    robot.parameters()[p].name
                )));
            }
            col_of[p] = k as u32;
        }
        let elems = robot.elements();
        let start = if span.base { 0 } else { robot.base_end() };
        let end = if span.tool {
            elems.len()
        } else {
            robot.tool_start()
        };
        let nj = robot.n_joints();
        let mut joint_rec = vec![NONE; nj];
        let mut joint_prismatic = vec![false; nj];
        let mut joint_gain = vec![1.0; nj];
        let mut ops: Vec<Op> = Vec::with_capacity(end - start);
        let mut init = Frame::IDENTITY;
        let mut n_rec = 0u32;
        let mut in_prefix = true;
        let mut col_ops: Vec<Op> = Vec::new();
        let mut const_rec: Vec<(u32, [f64; 6])> = Vec::new();
        // Per local axis, a record slot that holds the current frame's axis, or NONE.
        let mut axis_rec = [NONE; 3];
        for e in &elems[start..end] {
            let kind = e.axis as u8
                + if e.motion == Motion::Translation {
                    3
                } else {
                    0
                };
            let mut op = Op {
                kind,
                exec: kind,
                joint: NONE,
                gain: 0.0,
                value: 0.0,
                c: 1.0,
                s: 0.0,
                col: NONE,
                col_gain: NONE,
                rec: NONE,
            };
            match e.source {
                Source::Param(p) => {
                    op.value = values[p];
                    op.col = col_of[p];
                }
                Source::Joint {
                    joint,
                    offset,
                    gain,
                } => {
                    op.joint = joint as u32;
                    op.value = values[offset];
                    op.gain = values[gain];
                    op.col = col_of[offset];
                    op.col_gain = col_of[gain];
                    joint_prismatic[joint] = e.motion == Motion::Translation;
                    joint_gain[joint] = values[gain];
                }
            }
            if op.kind < 3 && op.joint == NONE {
                let (s, c) = op.value.sin_cos();
                op.s = s;
                op.c = c;
            }
            let needs_rec = op.col != NONE || op.col_gain != NONE || op.joint != NONE;
            let constant = op.joint == NONE;
            let folded = constant && in_prefix;
            let axis = op.kind % 3;
            let rot = op.kind < 3;
            // A translation's columns need only its axis (its origin is never read). If a record after the last
            // rotation about another axis already holds that axis, share its slot: nothing to store.
            let shared = if needs_rec && !rot && !folded {
                axis_rec[axis as usize]
            } else {
                NONE
            };
            if needs_rec {
                if shared != NONE {
                    op.rec = shared;
                } else {
                    op.rec = n_rec;
                    n_rec += 1;
                }
                if op.joint != NONE {
                    joint_rec[op.joint as usize] = op.rec;
                }
            }
            if op.col != NONE || op.col_gain != NONE {
                col_ops.push(op);
            }
            if folded {
                // Before the first joint every frame is the same for all configurations: fold the element into the
                // start frame, and its record (if any) into the constant records.
                if op.value != 0.0 {
                    apply_const(&mut init, &op);
                }
                if needs_rec {
                    let w = init.r[axis as usize];
                    const_rec.push((op.rec, [w[0], w[1], w[2], init.t[0], init.t[1], init.t[2]]));
                }
                continue;
            }
            let keep = needs_rec && shared == NONE;
            if rot && !(constant && op.value == 0.0) {
                // A rotation about `axis` turns the other two axes.
                for (b, slot) in axis_rec.iter_mut().enumerate() {
                    if b != axis as usize {
                        *slot = NONE;
                    }
                }
            }
            if keep {
                axis_rec[axis as usize] = op.rec;
            }
            let form = if constant && op.value == 0.0 {
                if !keep {
                    continue; // the identity, nothing to record
                }
                4 // the identity, recorded
            } else {
                match (constant, rot) {
                    (true, true) => 0,
                    (true, false) => 1,
                    (false, true) => 2,
                    (false, false) => 3,
                }
            };
            op.exec = 3 * form + axis + if keep { EXEC_REC } else { 0 };
            if !constant {
                in_prefix = false;
            }
            ops.push(op);
        }
        let joint_ops = (0..ops.len()).filter(|&i| ops[i].joint != NONE).collect();
        let mut owned = vec![false; columns.len()];
        for op in &col_ops {
            for c in [op.col, op.col_gain] {
                if c != NONE {
                    owned[c as usize] = true;
                }
            }
        }
        let zero_cols = (0..columns.len()).filter(|&c| !owned[c]).collect();
        let mut col_plan = vec![
            ColPlan {
                rec: NONE,
                rot: false,
                joint: NONE,
            };
            columns.len()
        ];
        for op in &col_ops {
            let rot = op.kind < 3;
            if op.col != NONE {
                col_plan[op.col as usize] = ColPlan {
                    rec: op.rec,
                    rot,
                    joint: NONE,
                };
            }
            if op.col_gain != NONE {
                col_plan[op.col_gain as usize] = ColPlan {
                    rec: op.rec,
                    rot,
                    joint: op.joint,
                };
            }
        }
        Ok(Program {
            init,
            ops,
            col_ops,
            const_rec,
            joint_ops,
            zero_cols,
            col_plan,
            n_joints: nj,
            n_cols: columns.len(),
            n_rec: n_rec as usize,
            joint_rec,
            joint_prismatic,
            joint_gain,
        })
    }

    /// Width of a joint vector.
    pub fn n_joints(&self) -> usize {
        self.n_joints
    }

    /// Number of Jacobian columns (selected parameters).
    pub fn n_columns(&self) -> usize {
        self.n_cols
    }

    #[inline(always)]
    fn run<T: Lane, const REC: bool>(&self, q: &[T], rec: &mut [[T; 6]]) -> FrameT<T> {
        self.run_with::<T, REC, false>(q, &[], rec)
    }

    /// The joint elements' values `[cos, sin]` (revolute) or `[d, 0]` (prismatic), per joint: computed ahead of
    /// the element loop so that it holds no sine evaluation (fewer live registers: the frame stays in them).
    #[inline(always)]
    fn joint_values<T: Lane>(&self, q: &[T], out: &mut [[T; 2]]) {
        for &i in &self.joint_ops {
            let op = &self.ops[i];
            let j = op.joint as usize;
            let v = T::splat(op.gain) * q[j] + T::splat(op.value);
            out[j] = if op.kind < 3 {
                let (s, c) = v.sin_cos();
                [c, s]
            } else {
                [v, T::splat(0.0)]
            };
        }
    }

    /// The element loop. With `PRE`, `jv` holds [`Program::joint_values`] and `q` is not read.
    #[inline(always)]
    fn run_with<T: Lane, const REC: bool, const PRE: bool>(
        &self,
        q: &[T],
        jv: &[[T; 2]],
        rec: &mut [[T; 6]],
    ) -> FrameT<T> {
        let mut f = FrameT::<T>::splat(&self.init);
        for op in &self.ops {
            // One body per element form, axis and recording, each statically indexed (the frame's columns are
            // never indexed at run time, which would force the frame out of registers into memory).
            macro_rules! dispatch {
                ($($code:literal => $a:literal, $form:literal, $keep:literal;)*) => {
                    match op.exec {
                        $($code => self.step::<T, REC, PRE, $a, $form, $keep>(op, &mut f, q, jv, rec),)*
                        _ => {}
                    }
                };
            }
            dispatch! {
                0 => 0, 0, false; 1 => 1, 0, false; 2 => 2, 0, false;
                3 => 0, 1, false; 4 => 1, 1, false; 5 => 2, 1, false;
                6 => 0, 2, false; 7 => 1, 2, false; 8 => 2, 2, false;
                9 => 0, 3, false; 10 => 1, 3, false; 11 => 2, 3, false;
                15 => 0, 0, true; 16 => 1, 0, true; 17 => 2, 0, true;
                18 => 0, 1, true; 19 => 1, 1, true; 20 => 2, 1, true;
                21 => 0, 2, true; 22 => 1, 2, true; 23 => 2, 2, true;
                24 => 0, 3, true; 25 => 1, 3, true; 26 => 2, 3, true;
                27 => 0, 4, true; 28 => 1, 4, true; 29 => 2, 4, true;
            }
        }
        if REC {
            // An optimisation barrier: the Jacobian kernels read the frame lane by lane afterwards, and without it
            // LLVM keeps the loop-carried frame as scalars, re-packing vectors at every element (measured: 25 %
            // more instructions).
            std::hint::black_box(f)
        } else {
            f
        }
    }

    /// One elementary transform of form `FORM` (see [`Op::exec`]) about or along local axis `A`, and with `KEEP` its
    /// record (axis `A` and the origin after it).
    #[inline(always)]
    fn step<
        T: Lane,
        const REC: bool,
        const PRE: bool,
        const A: usize,
        const FORM: u8,
        const KEEP: bool,
    >(
        &self,
        op: &Op,
        f: &mut FrameT<T>,
        q: &[T],
        jv: &[[T; 2]],
        rec: &mut [[T; 6]],
    ) {
        match FORM {
            0 => f.rotate_about::<A>(T::splat(op.c), T::splat(op.s)),
            1 => f.translate_along::<A>(T::splat(op.value)),
            2 | 3 if PRE => {
                let [a, b] = jv[op.joint as usize];
                if FORM == 2 {
                    f.rotate_about::<A>(a, b);
                } else {
                    f.translate_along::<A>(a);
                }
            }
            2 | 3 => {
                let v = T::splat(op.gain) * q[op.joint as usize] + T::splat(op.value);
                if FORM == 2 {
                    let (s, c) = v.sin_cos();
                    f.rotate_about::<A>(c, s);
                } else {
                    f.translate_along::<A>(v);
                }
            }
            _ => {} // the identity
        }
        if REC && KEEP {
            let w = f.r[A];
            rec[op.rec as usize] = [w[0], w[1], w[2], f.t[0], f.t[1], f.t[2]];
        }
    }

    /// Write the constant records (elements before the first joint) into `rec`; the element loop never overwrites
    /// them, so once per workspace and program suffices.
    fn prime<T: Lane>(&self, rec: &mut [[T; 6]]) {
        for (slot, v) in &self.const_rec {
            rec[*slot as usize] = v.map(T::splat);
        }
    }

    /// Forward kinematics of one configuration: the end frame in the world frame.
    ///
    /// `q` must hold [`Program::n_joints`] finite values (not checked here: the batch functions check).
    #[inline]
    pub fn fk(&self, q: &[f64]) -> Frame {
        self.run::<f64, false>(q, &mut [])
    }

    /// Forward kinematics of [`LANES`] configurations at once (SIMD); `q` holds them row-major.
    #[inline]
    fn fk4(&self, q: &[f64], ws: &mut Workspace) -> FrameT<V> {
        let nj = self.n_joints;
        for j in 0..nj {
            ws.q4[j] = V::from(std::array::from_fn::<f64, LANES, _>(|l| q[l * nj + j]));
        }
        self.run::<V, false>(&ws.q4[..nj], &mut [])
    }

    /// Forward kinematics and identification Jacobian of one configuration.
    ///
    /// Writes `kind.rows() × n_columns` values, row-major, into `jac` (which must be that long) and returns the end
    /// frame. Rows are `[dp; dω]` in the world frame; columns follow the `columns` given to [`Program::new`].
    ///
    /// # Errors
    /// [`KinematicsError::ShapeMismatch`] if `q` or `jac` have the wrong length.
    pub fn identification_jacobian(
        &self,
        q: &[f64],
        kind: JacobianKind,
        jac: &mut [f64],
        ws: &mut Workspace,
    ) -> Result<Frame> {
        let m = self.n_cols;
        let rows = kind.rows();
        if q.len() != self.n_joints {
            return Err(shape(
                "q",
                format!("length {}", self.n_joints),
                q.len().to_string(),
            ));
        }
        if jac.len() != rows * m {
            return Err(shape(
                "jac",
                format!("length {rows} × {m}"),
                jac.len().to_string(),
            ));
        }
        ws.fit(self);
        self.prime(&mut ws.rec);
        let f = self.run::<f64, true>(q, &mut ws.rec);
        let qv = q;
        self.columns(&f, &ws.rec, |j| qv[j], kind, |r, c, v| jac[r * m + c] = v);
        Ok(f)
    }

    /// Jacobian columns from a recorded pass; `qj(j)` gives joint j, `store(row, col, value)` writes.
    #[inline(always)]
    fn columns<T: Lane>(
        &self,
        f: &FrameT<T>,
        rec: &[[T; 6]],
        qj: impl Fn(usize) -> T,
        kind: JacobianKind,
        mut store: impl FnMut(usize, usize, T),
    ) {
        let p = f.t;
        let rows = kind.rows();
        let zero = T::splat(0.0);
        for &c in &self.zero_cols {
            for k in 0..rows {
                store(k, c, zero);
            }
        }
        for op in &self.col_ops {
            let r = rec[op.rec as usize];
            let col: [T; 6] = if op.kind < 3 {
                let d = [p[0] - r[3], p[1] - r[4], p[2] - r[5]];
                [
                    r[1] * d[2] - r[2] * d[1],
                    r[2] * d[0] - r[0] * d[2],
                    r[0] * d[1] - r[1] * d[0],
                    r[0],
                    r[1],
                    r[2],
                ]
            } else {
                [r[0], r[1], r[2], zero, zero, zero]
            };
            if op.col != NONE {
                for (k, &v) in col.iter().enumerate().take(rows) {
                    store(k, op.col as usize, v);
                }
            }
            if op.col_gain != NONE {
                let qv = qj(op.joint as usize);
                for (k, &v) in col.iter().enumerate().take(rows) {
                    store(k, op.col_gain as usize, v * qv);
                }
            }
        }
    }

    /// Column `cp` of the identification Jacobian (`R` = 3 position rows, or 6 with the rotation rows) from a
    /// recorded pass whose end point is `p`; `qj(j)` gives joint j.
    #[inline(always)]
    fn column<T: Lane, const R: usize>(
        cp: ColPlan,
        p: &[T; 3],
        rec: &[[T; 6]],
        qj: impl Fn(usize) -> T,
    ) -> [T; R] {
        let zero = T::splat(0.0);
        let mut col = [zero; R];
        if cp.rec == NONE {
            return col;
        }
        let r = rec[cp.rec as usize];
        if cp.rot {
            let d = [p[0] - r[3], p[1] - r[4], p[2] - r[5]];
            col[0] = r[1] * d[2] - r[2] * d[1];
            col[1] = r[2] * d[0] - r[0] * d[2];
            col[2] = r[0] * d[1] - r[1] * d[0];
            if R == 6 {
                col[3] = r[0];
                col[4] = r[1];
                col[5] = r[2];
            }
        } else {
            col[0] = r[0];
            col[1] = r[1];
            col[2] = r[2];
        }
        if cp.joint != NONE {
            let qv = qj(cp.joint as usize);
            for v in &mut col {
                *v = *v * qv;
            }
        }
        col
    }

    /// Forward kinematics and the geometric joint Jacobian of one configuration.
    ///
    /// Writes the 6 × J Jacobian, row-major, into `jac`: rows `[dp; dω]` of the end frame in the world frame per unit
    /// joint variable (gains included). Returns the end frame.
    ///
    /// # Errors
    /// [`KinematicsError::ShapeMismatch`] if `q` or `jac` have the wrong length.
    pub fn joint_jacobian(&self, q: &[f64], jac: &mut [f64], ws: &mut Workspace) -> Result<Frame> {
        let nj = self.n_joints;
        if q.len() != nj {
            return Err(shape("q", format!("length {nj}"), q.len().to_string()));
        }
        if jac.len() != 6 * nj {
            return Err(shape(
                "jac",
                format!("length 6 × {nj}"),
                jac.len().to_string(),
            ));
        }
        ws.fit(self);
        let f = self.run::<f64, true>(q, &mut ws.rec);
        let p = f.t;
        for j in 0..nj {
            let slot = self.joint_rec[j];
            let g = self.joint_gain[j];
            if slot == NONE {
                for k in 0..6 {
                    jac[k * nj + j] = 0.0;
                }
                continue;
            }
            let r = ws.rec[slot as usize];
            let col = if self.joint_prismatic[j] {
                [r[0], r[1], r[2], 0.0, 0.0, 0.0]
            } else {
                let d = [p[0] - r[3], p[1] - r[4], p[2] - r[5]];
                [
                    r[1] * d[2] - r[2] * d[1],
                    r[2] * d[0] - r[0] * d[2],
                    r[0] * d[1] - r[1] * d[0],
                    r[0],
                    r[1],
                    r[2],
                ]
            };
            for k in 0..6 {
                jac[k * nj + j] = g * col[k];
            }
        }
        Ok(f)
    }
}

#[inline(always)]
fn apply_const(f: &mut Frame, op: &Op) {
    match op.kind {
        0 => f.rotate_about::<0>(op.c, op.s),
        1 => f.rotate_about::<1>(op.c, op.s),
        2 => f.rotate_about::<2>(op.c, op.s),
        3 => f.translate_along::<0>(op.value),
        4 => f.translate_along::<1>(op.value),
        _ => f.translate_along::<2>(op.value),
    }
}

/// Check a row-major `n × J` joint array: returns `n`.
///
/// # Errors
/// [`KinematicsError::ShapeMismatch`] if the length is not a multiple of J; [`KinematicsError::NonFinite`] naming the
/// row and column (1-based) of the first NaN or infinity.
pub fn check_joints(q: &[f64], n_joints: usize) -> Result<usize> {
    if n_joints == 0 || !q.len().is_multiple_of(n_joints) {
        return Err(shape(
            "joints",
            format!("a multiple of {n_joints} values (n configurations × {n_joints} joints)"),
            format!("{} values", q.len()),
        ));
    }
    if let Some(i) = q.iter().position(|x| !x.is_finite()) {
        return Err(KinematicsError::NonFinite {
            what: "joints".into(),
            location: format!("row {}, column {}", i / n_joints + 1, i % n_joints + 1),
            value: q[i],
        });
    }
    Ok(q.len() / n_joints)
}

/// Batch forward kinematics: `q` is row-major `n × J`; writes `n` row-major 4 × 4 matrices into `out` (`16 n`).
///
/// Configurations are evaluated [`LANES`] at a time with SIMD.
///
/// # Errors
/// Shape and finiteness errors from [`check_joints`]; [`KinematicsError::ShapeMismatch`] for `out`.
pub fn fk_batch(program: &Program, q: &[f64], out: &mut [f64]) -> Result<()> {
    let n = check_joints(q, program.n_joints)?;
    if out.len() != 16 * n {
        return Err(shape(
            "out",
            format!("length 16 × {n}"),
            out.len().to_string(),
        ));
    }
    for_each_frame(program, q, |i, f| {
        out[16 * i..16 * i + 16].copy_from_slice(&f.to_matrix_row_major())
    });
    Ok(())
}

/// Batch TCP positions: writes `n × 3` values into `out`.
///
/// # Errors
/// As [`fk_batch`].
pub fn positions_batch(program: &Program, q: &[f64], out: &mut [f64]) -> Result<()> {
    let n = check_joints(q, program.n_joints)?;
    if out.len() != 3 * n {
        return Err(shape(
            "out",
            format!("length 3 × {n}"),
            out.len().to_string(),
        ));
    }
    for_each_frame(program, q, |i, f| {
        out[3 * i..3 * i + 3].copy_from_slice(&f.t)
    });
    Ok(())
}

/// FK of every configuration of a checked batch, SIMD groups first, then the remainder one by one.
fn for_each_frame(program: &Program, q: &[f64], mut sink: impl FnMut(usize, &Frame)) {
    let nj = program.n_joints;
    let mut ws = Workspace::new(program);
    let mut i = 0;
    let groups = q.chunks_exact(LANES * nj);
    let rest = groups.remainder();
    for g in groups {
        for f in program.fk4(g, &mut ws).lanes().iter() {
            sink(i, f);
            i += 1;
        }
    }
    for qi in rest.chunks_exact(nj) {
        sink(i, &program.fk(qi));
        i += 1;
    }
}

/// The recorded forward pass (frame and per-element axes and origins) of every configuration of a checked batch,
/// for the Jacobian kernels: SIMD groups of [`JAC_LANES`] first, `group(first, frame, record, joints)`, then the
/// remainder one by one, `one(index, frame, record, joints)`; both write through `out`.
fn for_each_recorded<S>(
    program: &Program,
    q: &[f64],
    out: &mut S,
    mut group: impl FnMut(&mut S, usize, &FrameT<V4>, &[[V4; 6]], &[V4]),
    mut one: impl FnMut(&mut S, usize, &Frame, &[[f64; 6]], &[f64]),
) {
    let nj = program.n_joints;
    let mut ws = Workspace::new(program);
    program.prime(&mut ws.rec4);
    program.prime(&mut ws.rec);
    let groups = q.chunks_exact(JAC_LANES * nj);
    let rest = groups.remainder();
    let mut i = 0;
    for g in groups {
        for j in 0..nj {
            ws.q4j[j] = V4::from(std::array::from_fn::<f64, JAC_LANES, _>(|l| g[l * nj + j]));
        }
        program.joint_values(&ws.q4j[..nj], &mut ws.jv4);
        let f = program.run_with::<V4, true, true>(&[], &ws.jv4, &mut ws.rec4);
        group(out, i, &f, &ws.rec4, &ws.q4j[..nj]);
        i += JAC_LANES;
    }
    for qi in rest.chunks_exact(nj) {
        let f = program.run::<f64, true>(qi, &mut ws.rec);
        one(out, i, &f, &ws.rec, qi);
        i += 1;
    }
}

/// The row-major Jacobian blocks (`R × m` each) of one SIMD group into `out` (`JAC_LANES` blocks): four columns at a
/// time, each row of them transposed in registers into the four configurations' rows (contiguous stores).
#[inline(always)]
fn group_rows<const R: usize>(
    program: &Program,
    f: &FrameT<V4>,
    rec: &[[V4; 6]],
    q4: &[V4],
    out: &mut [f64],
) {
    let m = program.n_cols;
    let block = R * m;
    let (l0, rest) = out.split_at_mut(block);
    let (l1, rest) = rest.split_at_mut(block);
    let (l2, l3) = rest.split_at_mut(block);
    let plan = &program.col_plan;
    let quads = plan.chunks_exact(4);
    let tail = quads.remainder();
    for (k, cp) in quads.enumerate() {
        let c0 = 4 * k;
        let cols: [[V4; R]; 4] =
            std::array::from_fn(|u| Program::column::<V4, R>(cp[u], &f.t, rec, |j| q4[j]));
        for r in 0..R {
            let t = V4::transpose([cols[0][r], cols[1][r], cols[2][r], cols[3][r]]);
            let o = r * m + c0;
            l0[o..o + 4].copy_from_slice(&t[0].to_array());
            l1[o..o + 4].copy_from_slice(&t[1].to_array());
            l2[o..o + 4].copy_from_slice(&t[2].to_array());
            l3[o..o + 4].copy_from_slice(&t[3].to_array());
        }
    }
    let c0 = m - tail.len();
    for (k, &cp) in tail.iter().enumerate() {
        let col = Program::column::<V4, R>(cp, &f.t, rec, |j| q4[j]);
        for (r, v) in col.iter().enumerate() {
            let a = v.to_array();
            let o = r * m + c0 + k;
            l0[o] = a[0];
            l1[o] = a[1];
            l2[o] = a[2];
            l3[o] = a[3];
        }
    }
}

/// Batch identification Jacobian: for `n` configurations writes the stacked `(rows·n) × m` Jacobian, row-major, into
/// `jac` (row `rows·i + k` is component k of configuration i), and, if given, the `n` end frames as row-major 4 × 4
/// matrices into `poses` (`16 n`).
///
/// # Errors
/// As [`fk_batch`], and [`KinematicsError::ShapeMismatch`] for `jac` or `poses`.
pub fn identification_jacobian_batch(
    program: &Program,
    q: &[f64],
    kind: JacobianKind,
    jac: &mut [f64],
    poses: Option<&mut [f64]>,
) -> Result<()> {
    let nj = program.n_joints;
    let n = check_joints(q, nj)?;
    let m = program.n_cols;
    let rows = kind.rows();
    if jac.len() != rows * m * n {
        return Err(shape(
            "jac",
            format!("length {rows}·{n} × {m}"),
            jac.len().to_string(),
        ));
    }
    if let Some(p) = poses.as_deref() {
        if p.len() != 16 * n {
            return Err(shape(
                "poses",
                format!("length 16 × {n}"),
                p.len().to_string(),
            ));
        }
    }
    let block = rows * m;
    for_each_recorded(
        program,
        q,
        &mut (jac, poses),
        |(jac, poses), i, f, rec, q4| {
            let out = &mut jac[i * block..(i + JAC_LANES) * block];
            match kind {
                JacobianKind::Position => group_rows::<3>(program, f, rec, q4, out),
                JacobianKind::Pose => group_rows::<6>(program, f, rec, q4, out),
            }
            if let Some(p) = poses.as_deref_mut() {
                for (l, fl) in f.lanes().iter().enumerate() {
                    p[16 * (i + l)..16 * (i + l) + 16].copy_from_slice(&fl.to_matrix_row_major());
                }
            }
        },
        |(jac, poses), i, f, rec, qi| {
            let out = &mut jac[i * block..(i + 1) * block];
            program.columns(f, rec, |j| qi[j], kind, |r, c, v| out[r * m + c] = v);
            if let Some(p) = poses.as_deref_mut() {
                p[16 * i..16 * i + 16].copy_from_slice(&f.to_matrix_row_major());
            }
        },
    );
    Ok(())
}

/// Batch identification Jacobian in the *column-blocked* layout, for consumers that reduce over configurations
/// (normal equations, information matrices, observability indices): the value for configuration `i`, row component
/// `k` (`0..kind.rows()`, `[dp; dω]`) and column `c` is at `jac[c · ld + k · n + i]`. Each column is contiguous
/// (`ld ≥ rows·n` apart) and holds all x components, then all y components, and so on: the rows of
/// [`identification_jacobian_batch`] permuted, the same values bit for bit. With SIMD lanes running over
/// configurations, every output is one contiguous vector store, which makes this the fastest layout to write.
///
/// If given, `positions` receives the end-frame origins in the same layout (`positions[k · n + i]`, length `3n`).
///
/// # Errors
/// As [`fk_batch`]; [`KinematicsError::ShapeMismatch`] for `ld < rows·n`, a `jac` shorter than
/// `(m − 1)·ld + rows·n`, or `positions` not of length `3n`.
pub fn identification_jacobian_blocked(
    program: &Program,
    q: &[f64],
    kind: JacobianKind,
    jac: &mut [f64],
    ld: usize,
    positions: Option<&mut [f64]>,
) -> Result<()> {
    let nj = program.n_joints;
    let n = check_joints(q, nj)?;
    let m = program.n_cols;
    let rows = kind.rows();
    if ld < rows * n {
        return Err(shape(
            "ld",
            format!("≥ {rows}·{n} (rows × configurations)"),
            ld.to_string(),
        ));
    }
    let need = if m == 0 { 0 } else { (m - 1) * ld + rows * n };
    if jac.len() < need {
        return Err(shape(
            "jac",
            format!("length ≥ {need} ({m} columns, leading dimension {ld})"),
            jac.len().to_string(),
        ));
    }
    if let Some(p) = positions.as_deref() {
        if p.len() != 3 * n {
            return Err(shape(
                "positions",
                format!("length 3 × {n}"),
                p.len().to_string(),
            ));
        }
    }
    for_each_recorded(
        program,
        q,
        &mut (jac, positions),
        |(jac, positions), i, f, rec, q4| {
            program.columns(
                f,
                rec,
                |j| q4[j],
                kind,
                |r, c, v| {
                    let o = c * ld + r * n + i;
                    jac[o..o + JAC_LANES].copy_from_slice(&v.to_array());
                },
            );
            if let Some(p) = positions.as_deref_mut() {
                for (k, t) in f.t.iter().enumerate() {
                    p[k * n + i..k * n + i + JAC_LANES].copy_from_slice(&t.to_array());
                }
            }
        },
        |(jac, positions), i, f, rec, qi| {
            program.columns(
                f,
                rec,
                |j| qi[j],
                kind,
                |r, c, v| jac[c * ld + r * n + i] = v,
            );
            if let Some(p) = positions.as_deref_mut() {
                for (k, t) in f.t.iter().enumerate() {
                    p[k * n + i] = *t;
                }
            }
        },
    );
    Ok(())
}

/// Batch geometric joint Jacobian: writes `n` row-major 6 × J blocks into `jac` (`6 J n`).
///
/// # Errors
/// As [`fk_batch`].
pub fn joint_jacobian_batch(program: &Program, q: &[f64], jac: &mut [f64]) -> Result<()> {
    let nj = program.n_joints;
    let n = check_joints(q, nj)?;
    if jac.len() != 6 * nj * n {
        return Err(shape(
            "jac",
            format!("length 6 × {nj} × {n}"),
            jac.len().to_string(),
        ));
    }
    let mut ws = Workspace::new(program);
    for (qi, block) in q.chunks_exact(nj).zip(jac.chunks_exact_mut(6 * nj)) {
        program.joint_jacobian(qi, block, &mut ws)?;
    }
    Ok(())
}

/// Forward kinematics of one configuration of `robot` (world frame to TCP), as an isometry.
///
/// A convenience for single calls; compile a [`Program`] for batches.
///
/// # Errors
/// [`KinematicsError::ShapeMismatch`] or [`KinematicsError::NonFinite`] for a bad `q`.
///
/// # Example
/// ```
/// use kinecal_kinematics::{builtin, eval};
/// let robot = builtin::load("abb_irb120").unwrap();
/// let tcp = eval::fk(&robot, &[0.0; 6]).unwrap();
/// assert!((tcp.translation.vector.x - 0.374).abs() < 1e-12);
/// ```
pub fn fk(robot: &Robot, q: &[f64]) -> Result<Isometry3<f64>> {
    check_joints(q, robot.n_joints())?;
    if q.len() != robot.n_joints() {
        return Err(shape(
            "q",
            format!("length {}", robot.n_joints()),
            q.len().to_string(),
        ));
    }
    Ok(Program::new(robot, Span::default(), &[])?
        .fk(q)
        .to_isometry())
}

/// The rotation vector `ω` (axis × angle, world frame) that takes orientation `from` to `to`:
/// `R_to = exp([ω]×) R_from`.
///
/// Accurate to rounding for small angles (it uses `atan2(|v|, c)` with `v = vee(R − Rᵀ)/2`, not `acos`, which loses
/// half the digits near zero).
pub fn rotation_error(from: &Matrix3<f64>, to: &Matrix3<f64>) -> Vector3<f64> {
    let r = to * from.transpose();
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = v.norm();
    let c = (r.trace() - 1.0) * 0.5;
    if c > 0.0 {
        if s == 0.0 {
            return Vector3::zeros();
        }
        v * (s.atan2(c) / s)
    } else {
        Rotation3::from_matrix_unchecked(r).scaled_axis()
    }
}

#[cfg(test)]
mod sin_cos_tests {
    #![allow(clippy::unwrap_used)]
    use super::{Lane, V, V4};

    /// The vector sin/cos agree with the scalar library to a few ulps over joint-angle ranges, in every quadrant and
    /// at its boundaries, for both SIMD widths; the large-argument path is the library's.
    #[test]
    fn simd_sin_cos_matches_std() {
        let mut xs: Vec<f64> = Vec::new();
        let mut seed = 12345u64;
        for _ in 0..200_000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
            xs.push((u - 0.5) * 80.0);
        }
        for k in -64..=64 {
            let b = k as f64 * std::f64::consts::FRAC_PI_4;
            xs.extend([b, b.next_up(), b.next_down(), b + 1e-9, b - 1e-9]);
        }
        xs.extend([0.0, -0.0, 1e-300, -1e-300, 5e5, -7.3e5, 2e6, -3e7, 1e12]);
        while !xs.len().is_multiple_of(8) {
            xs.push(0.1);
        }
        let mut worst = 0.0f64;
        for g in xs.chunks_exact(8) {
            // Through the `Lane` trait: `wide`'s inherent `sin_cos` would shadow it.
            let (s8, c8) =
                <V as Lane>::sin_cos(V::from([g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7]]));
            let (s4, c4) = <V4 as Lane>::sin_cos(V4::from([g[0], g[1], g[2], g[3]]));
            let (s8, c8, s4, c4) = (s8.to_array(), c8.to_array(), s4.to_array(), c4.to_array());
            for (l, &x) in g.iter().enumerate() {
                let (s, c) = x.sin_cos();
                let tol = 4.0 * f64::EPSILON * x.abs().max(1.0);
                for (a, b) in [(s8[l], s), (c8[l], c)] {
                    worst = worst.max((a - b).abs() / x.abs().max(1.0));
                    assert!((a - b).abs() <= tol, "x = {x:e}: {a:e} vs {b:e}");
                }
                if l < 4 {
                    assert_eq!((s4[l], c4[l]), (s8[l], c8[l]));
                }
            }
        }
        eprintln!("worst relative error {worst:e} over {} arguments", xs.len());
        assert!(worst < 4.0 * f64::EPSILON);
    }
}
