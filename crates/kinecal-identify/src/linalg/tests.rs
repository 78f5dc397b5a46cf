//! Tests of the two factorisation paths against direct decompositions.

use super::eigen::tridiagonal_eigenvalues;
use super::qr::par_for;
use super::*;
use faer::{Accum, Mat};

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
}

/// `aᵀa`.
fn gram(a: faer::MatRef<'_, f64>) -> Mat<f64> {
    let mut g = Mat::<f64>::zeros(a.ncols(), a.ncols());
    faer::linalg::matmul::matmul(
        g.as_mut(),
        Accum::Replace,
        a.transpose(),
        a,
        1.0,
        par_for(a.nrows(), a.ncols()),
    );
    g
}

/// The Gram path from the tall matrix `a = [J_w | r_w]`.
fn factor_gram(a: Mat<f64>) -> Factor {
    factor_from_gram(gram(a.as_ref()).as_ref(), a.nrows(), true).unwrap()
}

/// Singular values and `g` agree with a direct thin SVD of the scaled matrix, also for a rank-deficient matrix
/// with a duplicated column (where faer's QR skips a column) and a zero column.
#[test]
fn factor_matches_direct_svd() {
    let mut seed = 7;
    for (m, n) in [(40usize, 6usize), (5, 8), (300, 25)] {
        let mut a = Mat::from_fn(m, n + 1, |_, _| lcg(&mut seed));
        if n > 3 {
            for i in 0..m {
                a[(i, 2)] = 2.0 * a[(i, 1)];
                a[(i, 3)] = 0.0;
            }
        }
        let mut f = factor(a.clone()).unwrap();
        let mut fg = factor_gram(a.clone());
        let js = Mat::from_fn(m, n, |i, j| a[(i, j)] / f.scale[j]);
        let svd = js.as_ref().thin_svd().unwrap();
        let sd = svd.S().column_vector();
        let (s, fv) = {
            let (s, v) = f.spectral().unwrap();
            (s.to_vec(), v.g.clone())
        };
        for i in 0..m.min(n) {
            assert!((s[i] - sd[i]).abs() <= 1e-12 * s[0], "{m}x{n} σ{i}");
        }
        // residual-projection invariant: Σ g_i² over nonzero σ equals ‖U_thinᵀ r‖².
        let u = svd.U();
        let mut p1 = 0.0;
        for i in 0..m.min(n) {
            if sd[i] > 1e-10 * sd[0] {
                let d: f64 = (0..m).map(|j| u[(j, i)] * a[(j, n)]).sum();
                p1 += d * d;
            }
        }
        let p2: f64 = (0..n)
            .filter(|&i| s[i] > 1e-10 * s[0])
            .map(|i| fv[i] * fv[i])
            .sum();
        assert!((p1 - p2).abs() <= 1e-10 * (1.0 + p1), "{p1} vs {p2}");
        assert!((f.rss - a.col(n).squared_norm_l2()).abs() <= 1e-12 * f.rss);
        // The Gram path agrees where it can (σ above √ε·σ₁), and its step formulas use the same quantities.
        let sg = fg.spectral().unwrap().0.to_vec();
        for i in 0..m.min(n) {
            if s[i] > 1e-6 * s[0] {
                assert!((sg[i] - s[i]).abs() <= 1e-9 * s[0], "gram σ{i}");
            }
        }
        let ds: Vec<f64> = (0..n).map(|k| 0.1 * (k as f64 - 2.0)).collect();
        let (p1, p2) = (f.predicted_reduction(&ds), fg.predicted_reduction(&ds));
        assert!((p1 - p2).abs() <= 1e-9 * (1.0 + p1.abs()), "{p1} vs {p2}");
        let (g1, g2) = (f.gradient(), fg.gradient());
        for k in 0..n {
            assert!((g1[k] - g2[k]).abs() <= 1e-9 * (1.0 + g1[k].abs()));
        }
        let r = f.rank(1e-8 * f.s_max());
        let (s1, s2) = (f.lm_step(r, 1e-3).unwrap(), fg.lm_step(r, 1e-3).unwrap());
        for k in 0..n {
            assert!(
                (s1[k] - s2[k]).abs() <= 1e-8 * (1.0 + s1[k].abs()),
                "lm step {k}"
            );
        }
    }
}

/// The eigenvalue-only path (tridiagonalisation + QL) agrees with the full decomposition, also for a singular
/// matrix, a diagonal one and a 1 × 1 one.
#[test]
fn eigenvalues_match_full_decomposition() {
    let mut seed = 5;
    for (m, n) in [
        (300usize, 26usize),
        (200, 31),
        (40, 12),
        (8, 12),
        (50, 1),
        (30, 2),
        (60, 3),
    ] {
        let mut a = Mat::from_fn(m, n + 1, |_, _| lcg(&mut seed));
        if n > 4 {
            for i in 0..m {
                a[(i, 4)] = a[(i, 1)] - 0.5 * a[(i, 2)];
            }
        }
        let g = gram(a.as_ref());
        let mut full = factor_from_gram(g.as_ref(), m, true).unwrap();
        let mut vals = factor_from_gram(g.as_ref(), m, false).unwrap();
        let sv = vals.values().unwrap().to_vec();
        assert!(!vals.has_vectors());
        let sf = full.spectral().unwrap().0.to_vec();
        for i in 0..n {
            assert!(
                (sv[i] - sf[i]).abs() <= 1e-7 * sf[0],
                "{m}x{n} σ{i}: {} vs {}",
                sv[i],
                sf[i]
            );
            assert!((sv[i] * sv[i] - sf[i] * sf[i]).abs() <= 1e-13 * sf[0] * sf[0]);
        }
    }
    let mut d = vec![3.0, 1.0, 2.0];
    let mut e = vec![0.0; 3];
    tridiagonal_eigenvalues(&mut d, &mut e).unwrap();
    d.sort_by(f64::total_cmp);
    assert_eq!(d, vec![1.0, 2.0, 3.0]);
    assert!(tridiagonal_eigenvalues(&mut [1.0, 2.0], &mut [0.0]).is_err());
}

/// The Cholesky covariance of a full-rank factor without vectors equals the spectral one.
#[test]
fn cholesky_covariance_matches_spectral() {
    let mut seed = 9;
    let a = Mat::from_fn(200, 11, |_, _| lcg(&mut seed));
    let g = gram(a.as_ref());
    let mut full = factor_from_gram(g.as_ref(), 200, true).unwrap();
    let mut chol = factor_from_gram(g.as_ref(), 200, false).unwrap();
    let (c1, c2) = (full.covariance(10).unwrap(), chol.covariance(10).unwrap());
    assert!(!chol.has_vectors());
    for i in 0..10 {
        for j in 0..10 {
            assert!(
                (c1[(i, j)] - c2[(i, j)]).abs() <= 1e-12 * c1[(i, i)].abs().max(c1[(j, j)].abs())
            );
        }
    }
}

/// faer's pivot permutation: column i of the pivoted R is original column `fwd[i]` (norms are preserved).
#[test]
fn col_piv_convention() {
    let mut seed = 3;
    let a = Mat::from_fn(12, 5, |i, j| {
        lcg(&mut seed) * (1.0 + j as f64 * (i % 3) as f64)
    });
    let qr = a.as_ref().col_piv_qr();
    let (fwd, _) = qr.P().arrays();
    let r = qr.R();
    for i in 0..5 {
        let nr = (0..r.nrows())
            .filter(|&k| k <= i)
            .map(|k| r[(k, i)] * r[(k, i)])
            .sum::<f64>()
            .sqrt();
        assert!((nr - a.col(fwd[i]).norm_l2()).abs() < 1e-12);
    }
}
