//! The batch drivers: `n` configurations (row-major `n × J` joints) in one call, checked once, evaluated in SIMD
//! groups ([`LANES`] for forward kinematics, [`JAC_LANES`] for Jacobians) and then one by one for the remainder,
//! each writing its documented output layout.

use super::frame::{Frame, FrameT};
use super::joints::check_joints;
use super::lane::{JAC_LANES, LANES, V4};
use super::program::Program;
use super::workspace::Workspace;
use super::JacobianKind;
use crate::error::{check_len, shape, Result};

/// Batch forward kinematics: `q` is row-major `n × J`; writes `n` row-major 4 × 4 matrices into `out` (`16 n`).
///
/// Configurations are evaluated [`LANES`] at a time with SIMD.
///
/// # Errors
/// Shape and finiteness errors from [`check_joints`]; [`KinematicsError::ShapeMismatch`](crate::KinematicsError::ShapeMismatch) for `out`.
pub fn fk_batch(program: &Program, q: &[f64], out: &mut [f64]) -> Result<()> {
    let n = check_joints(q, program.n_joints)?;
    check_len("out", out.len(), 16 * n, || format!("length 16 × {n}"))?;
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
    check_len("out", out.len(), 3 * n, || format!("length 3 × {n}"))?;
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
        sink(i, &program.fk_unchecked(qi));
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
        let f = program.record_group(&ws.q4j[..nj], &mut ws.jv4, &mut ws.rec4);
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
///
/// A function of its own, like [`Program::record_group`], so that its register allocation does not move with edits
/// to the driver around it (inlined: 1–3 % more instructions per configuration after unrelated changes).
#[inline(never)]
pub(super) fn group_rows<const R: usize>(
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

/// The output lengths of a batch Jacobian of `n` configurations: `jac` `(rows·n) × m`, `poses` `16 n`.
pub(super) fn check_jacobian_outputs(
    jac: &[f64],
    poses: Option<&[f64]>,
    rows: usize,
    m: usize,
    n: usize,
) -> Result<()> {
    check_len("jac", jac.len(), rows * m * n, || {
        format!("length {rows}·{n} × {m}")
    })?;
    if let Some(p) = poses {
        check_len("poses", p.len(), 16 * n, || format!("length 16 × {n}"))?;
    }
    Ok(())
}

/// Batch identification Jacobian: for `n` configurations writes the stacked `(rows·n) × m` Jacobian, row-major, into
/// `jac` (row `rows·i + k` is component k of configuration i), and, if given, the `n` end frames as row-major 4 × 4
/// matrices into `poses` (`16 n`).
///
/// # Errors
/// As [`fk_batch`], and [`KinematicsError::ShapeMismatch`](crate::KinematicsError::ShapeMismatch) for `jac` or `poses`.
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
    check_jacobian_outputs(jac, poses.as_deref(), rows, m, n)?;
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
/// As [`fk_batch`]; [`KinematicsError::ShapeMismatch`](crate::KinematicsError::ShapeMismatch) for `ld < rows·n`, a `jac` shorter than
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
        check_len("positions", p.len(), 3 * n, || format!("length 3 × {n}"))?;
    }
    for_each_recorded(
        program,
        q,
        &mut (jac, positions),
        |(jac, positions), i, f, rec, q4| {
            group_blocked(program, f, rec, q4, kind, jac, (ld, n, i));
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

/// The column-blocked Jacobian values of one SIMD group (configurations `i..i + JAC_LANES` of `n`, columns `ld`
/// apart) into `jac`: one contiguous vector store per value.
///
/// A function of its own for the reason given at [`group_rows`].
#[inline(never)]
fn group_blocked(
    program: &Program,
    f: &FrameT<V4>,
    rec: &[[V4; 6]],
    q4: &[V4],
    kind: JacobianKind,
    jac: &mut [f64],
    (ld, n, i): (usize, usize, usize),
) {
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
}

/// Batch geometric joint Jacobian: writes `n` row-major 6 × J blocks into `jac` (`6 J n`).
///
/// # Errors
/// As [`fk_batch`].
pub fn joint_jacobian_batch(program: &Program, q: &[f64], jac: &mut [f64]) -> Result<()> {
    let nj = program.n_joints;
    let n = check_joints(q, nj)?;
    check_len("jac", jac.len(), 6 * nj * n, || {
        format!("length 6 × {nj} × {n}")
    })?;
    let mut ws = Workspace::new(program);
    for (qi, block) in q.chunks_exact(nj).zip(jac.chunks_exact_mut(6 * nj)) {
        program.joint_jacobian_unchecked(qi, block, &mut ws);
    }
    Ok(())
}
