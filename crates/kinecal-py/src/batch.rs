//! The binding's batch scheduler: runs a core batch kernel over `n` configurations into fresh output buffers, in
//! parallel chunks on rayon's global pool for large batches, and in cache-sized pieces that are zero-filled just
//! before the kernel overwrites them. It needs no interpreter (the binding converts its buffers to numpy arrays and
//! its errors to exceptions), so `cargo test -p kinecal-py` tests it directly; how a batch is cut is in [`split`].
//!
//! This module holds the binding's two `unsafe` blocks, each with the argument that makes it sound.

mod split;

pub(crate) use split::chunk_len;
use split::{piece_len, Part};

use kinecal_kinematics::KinematicsError;
use rayon::prelude::*;
use std::fmt;
use std::mem::MaybeUninit;

/// An output buffer: `width` values per configuration, reserved (empty) until [`run_batch`] fills it.
pub(crate) struct Output {
    data: Vec<f64>,
    width: usize,
}

/// An output too large to allocate.
#[derive(Debug)]
pub(crate) struct TooLarge {
    width: usize,
    n: usize,
}

impl fmt::Display for TooLarge {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "cannot allocate the output: {} × {} float64 values",
            self.width, self.n
        )
    }
}

impl Output {
    /// Reserve `width × n` values, or refuse (never abort or panic on a huge batch).
    pub(crate) fn reserve(width: usize, n: usize) -> Result<Output, TooLarge> {
        let mut data = Vec::new();
        width
            .checked_mul(n)
            .ok_or(())
            .and_then(|len| data.try_reserve_exact(len).map_err(|_| ()))
            .map_err(|()| TooLarge { width, n })?;
        Ok(Output { data, width })
    }

    /// The filled values, configuration by configuration.
    pub(crate) fn into_vec(self) -> Vec<f64> {
        self.data
    }
}

/// Fill the reserved outputs with `kernel(joints, out, extra)` for `n` configurations of `nj` joints, in pieces of
/// about [`split::PIECE_VALUES`] output values (and at least [`CHUNK_ALIGN`](split::CHUNK_ALIGN) configurations) that are zero-filled
/// just before the kernel overwrites them (still in cache: one pass over memory, not a zero-fill pass and then a
/// compute pass). Large batches (at least two chunks of `min_chunk` configurations) run as parallel chunks on rayon's
/// global pool (its size is `RAYON_NUM_THREADS`, or else the CPUs available to the process), smaller ones on the
/// calling thread. Chunks and pieces start at multiples of [`CHUNK_ALIGN`](split::CHUNK_ALIGN), so the outputs are bit-identical either
/// way. If a piece fails, the whole batch is re-run at once and that result is returned, so an error names the same
/// (first, global) row as a serial call; a `q` that is not `n × nj` values goes to the kernel whole, which reports it.
///
/// Outputs are Rust `Vec`s rather than numpy arrays: `numpy.zeros` zero-fills on one thread (≈ 25 ns per
/// configuration for a 3 × 31 Jacobian, a quarter of the kernel's time), and numpy's transparent-hugepage advice for
/// arrays ≥ 4 MiB made fresh outputs 2–5× slower on the benchmark machine (benches/bench_fk.py).
pub(crate) fn run_batch<K>(
    q: &[f64],
    n: usize,
    nj: usize,
    min_chunk: usize,
    out: &mut Output,
    mut extra: Option<&mut Output>,
    kernel: K,
) -> Result<(), KinematicsError>
where
    K: Fn(&[f64], &mut [f64], Option<&mut [f64]>) -> Result<(), KinematicsError> + Sync,
{
    let whole = |out: &mut Output, mut extra: Option<&mut Output>| {
        for o in std::iter::once(&mut *out).chain(extra.as_deref_mut()) {
            o.data.clear();
            o.data.resize(o.width * n, 0.0);
        }
        kernel(q, &mut out.data, extra.map(|e| &mut e.data[..]))
    };
    if nj == 0 || q.len() != n * nj {
        return whole(out, extra);
    }
    let (ow, ew) = (out.width, extra.as_deref().map_or(0, |e| e.width));
    let piece = piece_len(ow + ew);
    let chunk = chunk_len(n, rayon::current_num_threads(), min_chunk);
    let done = {
        for o in std::iter::once(&mut *out).chain(extra.as_deref_mut()) {
            o.data.clear();
        }
        // Every output has a capacity of at least n × width (`Output::reserve`); the part covers exactly that.
        let all = Part::new(
            q,
            nj,
            (out.data.spare_capacity_mut(), ow),
            extra
                .as_deref_mut()
                .map(|e| (e.data.spare_capacity_mut(), ew)),
        );
        let run = |p: Part<'_, MaybeUninit<f64>>| {
            p.pieces(piece)
                .try_for_each(|h| kernel(h.q, zeroed(h.out), h.extra.map(zeroed)))
        };
        let mut parts = all.pieces(chunk.unwrap_or(n));
        if chunk.is_some() {
            parts.collect::<Vec<_>>().into_par_iter().try_for_each(run)
        } else {
            parts.try_for_each(run)
        }
    };
    match done {
        Ok(()) => {
            // SAFETY: the parts tile the first `width × n` values of each output's capacity (`Part::pieces`), and
            // every part ran to the end, zero-filling (`zeroed`) each of its pieces before the kernel wrote it: all
            // are initialised.
            #[allow(unsafe_code)]
            unsafe {
                out.data.set_len(ow * n);
                if let Some(e) = extra {
                    e.data.set_len(ew * n);
                }
            }
            Ok(())
        }
        Err(_) => whole(out, extra),
    }
}

/// Zero-fill `s` and view it as initialised values.
fn zeroed(s: &mut [MaybeUninit<f64>]) -> &mut [f64] {
    s.fill(MaybeUninit::new(0.0));
    // SAFETY: every element was initialised just above; `MaybeUninit<f64>` has the size, alignment and layout of
    // `f64`.
    #[allow(unsafe_code)]
    unsafe {
        &mut *(std::ptr::from_mut(s) as *mut [f64])
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;
    use kinecal_kinematics::eval::{
        fk_batch, identification_jacobian_batch, joint_jacobian_batch, positions_batch,
        JacobianKind, Program, Span,
    };
    use kinecal_kinematics::{builtin, LinkSpec, Robot, RobotSpec};
    use std::sync::mpsc;
    use std::time::Duration;

    fn joints(n: usize, nj: usize) -> Vec<f64> {
        let mut s = 0x9E37_79B9_7F4A_7C15_u64;
        (0..n * nj)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 6.0
            })
            .collect()
    }

    fn on_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(f)
    }

    /// `run_batch` of a kernel with an optional second output, and the kernel called once on the whole batch.
    fn scheduled_and_direct<K>(
        q: &[f64],
        nj: usize,
        widths: (usize, usize),
        min_chunk: usize,
        kernel: K,
    ) -> [(Vec<f64>, Vec<f64>); 2]
    where
        K: Fn(&[f64], &mut [f64], Option<&mut [f64]>) -> Result<(), KinematicsError> + Sync,
    {
        let n = q.len() / nj;
        let (ow, ew) = widths;
        let mut out = Output::reserve(ow, n).unwrap();
        let mut extra = (ew > 0).then(|| Output::reserve(ew, n).unwrap());
        run_batch(q, n, nj, min_chunk, &mut out, extra.as_mut(), &kernel).unwrap();
        let (mut o, mut e) = (vec![0.0; ow * n], vec![0.0; ew * n]);
        kernel(q, &mut o, (ew > 0).then_some(&mut e[..])).unwrap();
        [
            (out.into_vec(), extra.map_or(Vec::new(), Output::into_vec)),
            (o, e),
        ]
    }

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// Serial, parallel and direct results agree bit for bit, for every kernel of the binding, around the SIMD
    /// group, alignment and chunk boundaries, on 1, 2 and 3 threads.
    #[test]
    fn scheduled_batches_are_bit_identical_to_one_call() {
        let robot = builtin::load("kuka_kr6_r700_sixx").unwrap();
        let cols: Vec<usize> = robot.identified_indices();
        let m = cols.len();
        let fk = Program::new(&robot, Span::default(), &[]).unwrap();
        let jp = Program::new(&robot, Span::default(), &cols).unwrap();
        for threads in [1, 2, 3] {
            for n in [0, 1, 3, 4, 5, 31, 32, 33, 100, 2047, 2048, 2049, 5000] {
                let q = joints(n, 6);
                on_threads(threads, || {
                    let [a, b] =
                        scheduled_and_direct(&q, 6, (16, 0), 64, |q, o, _| fk_batch(&fk, q, o));
                    assert!(same_bits(&a.0, &b.0), "fk n {n} threads {threads}");
                    let [a, b] = scheduled_and_direct(&q, 6, (3, 0), 64, |q, o, _| {
                        positions_batch(&fk, q, o)
                    });
                    assert!(same_bits(&a.0, &b.0), "positions n {n}");
                    let [a, b] = scheduled_and_direct(&q, 6, (6 * m, 16), 64, |q, j, p| {
                        identification_jacobian_batch(&jp, q, JacobianKind::Pose, j, p)
                    });
                    assert!(
                        same_bits(&a.0, &b.0) && same_bits(&a.1, &b.1),
                        "pose jacobian n {n}"
                    );
                    let [a, b] = scheduled_and_direct(&q, 6, (36, 0), 64, |q, o, _| {
                        joint_jacobian_batch(&fk, q, o)
                    });
                    assert!(same_bits(&a.0, &b.0), "joint jacobian n {n}");
                });
            }
        }
    }

    /// The regression of the piece size: one configuration's output wider than a piece (the joint Jacobian of a
    /// 3 000-joint chain, 18 000 values) made the piece 0 configurations long and the call loop forever.
    #[test]
    fn outputs_wider_than_a_piece_finish() {
        let nj = 3000;
        let spec = RobotSpec {
            name: "long".into(),
            convention: kinecal_kinematics::Convention::Dh,
            links: (0..nj)
                .map(|i| LinkSpec::revolute(0.01, 0.1 * (i % 7) as f64, 0.002, 0.0))
                .collect(),
            base: None,
            tool: None,
        };
        let robot = Robot::new(&spec).unwrap();
        let prog = Program::new(&robot, Span::default(), &[]).unwrap();
        let q = joints(40, nj);
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let r = on_threads(2, || {
                scheduled_and_direct(&q, nj, (6 * nj, 0), 8, |q, o, _| {
                    joint_jacobian_batch(&prog, q, o)
                })
            });
            let _ = tx.send(r);
        });
        let [a, b] = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("run_batch did not return");
        assert_eq!(a.0.len(), 40 * 6 * nj);
        assert!(same_bits(&a.0, &b.0));
    }

    /// An error found in a parallel chunk names the row of the whole batch, as a serial call would.
    #[test]
    fn errors_name_the_global_row() {
        let robot = builtin::load("kuka_kr6_r700_sixx").unwrap();
        let fk = Program::new(&robot, Span::default(), &[]).unwrap();
        let n = 5000;
        let mut q = joints(n, 6);
        q[6 * 3210 + 4] = f64::NAN;
        for threads in [1, 2, 3] {
            let e = on_threads(threads, || {
                let mut out = Output::reserve(3, n).unwrap();
                run_batch(&q, n, 6, 64, &mut out, None, |q, o, _| {
                    positions_batch(&fk, q, o)
                })
                .unwrap_err()
                .to_string()
            });
            assert!(e.contains("row 3211, column 5"), "{e}");
        }
        // a q that is not n × nj values reaches the kernel whole, which refuses it
        let mut out = Output::reserve(3, 2).unwrap();
        let e = run_batch(&q[..11], 2, 6, 64, &mut out, None, |q, o, _| {
            positions_batch(&fk, q, o)
        });
        assert!(
            matches!(e, Err(KinematicsError::ShapeMismatch { .. })),
            "{e:?}"
        );
    }

    #[test]
    fn huge_outputs_are_refused_not_aborted() {
        let e = Output::reserve(usize::MAX / 2, 3).err().expect("refused");
        assert!(e.to_string().contains("cannot allocate"));
        assert!(Output::reserve(1 << 40, 1 << 20).is_err());
    }
}
