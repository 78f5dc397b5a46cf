//! Repeated configurations: rows whose joint readings are identical measure the same pose again. Fitting every row
//! counts their scatter (the instrument's and robot's repeatability) as degrees of freedom of the model, which makes
//! σ̂ and the standard errors too small whenever the model, not the noise, limits the fit. Averaging each group into
//! one point with σ/√k gives the same least-squares solution with honest degrees of freedom.

use super::set::{MeasurementKind, MeasurementSet};
use crate::alloc;
use crate::error::Result;

/// How repeated configurations were combined.
#[derive(Clone, Debug, PartialEq)]
pub struct Repeats {
    /// Rows of the original data.
    pub rows: usize,
    /// Distinct configurations (points of the fit).
    pub configurations: usize,
    /// Largest number of rows of one configuration.
    pub max_repeats: usize,
    /// Pooled standard deviation of the repeats about their means, per coordinate (m): the repeatability.
    pub repeatability: f64,
}

/// A measurement set with repeated configurations averaged (owned arrays; see [`average_repeats`]).
#[derive(Clone, Debug)]
pub struct Averaged {
    /// Joint readings of the distinct configurations, `g × J`.
    pub joints: Vec<f64>,
    /// Mean measured point of each, `g × 3`.
    pub points: Vec<f64>,
    /// σ of each mean (m): `√(Σσᵢ²)/k`, with the rows' σ (or `sigma`, or 1 for unit weights).
    pub sigma: Vec<f64>,
    /// Target index of each (target data).
    pub targets: Vec<usize>,
    /// Point index of each (several points per pose).
    pub point_of_row: Vec<usize>,
    /// The first original row of each configuration (0-based).
    pub first_rows: Vec<usize>,
    /// What was combined.
    pub summary: Repeats,
}

/// Rows equal after rounding to this many radians or metres are the same configuration (a controller's resolution
/// is ≥ 1e-6).
pub const REPEAT_RESOLUTION: f64 = 1e-9;

fn mix(mut h: u64, v: u64) -> u64 {
    h ^= v
        .wrapping_add(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(h << 6)
        .wrapping_add(h >> 2);
    h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB)
}

/// Whether every hash differs: an open-addressing table of twice the size, linear probing. A false "no" (two hashes
/// equal but for their lowest bit) only sends the caller to the exact grouping.
fn distinct(hashes: &[u64]) -> Result<bool> {
    let cap = (2 * hashes.len()).next_power_of_two().max(16);
    let mask = cap - 1;
    let mut table = alloc::filled("repeat detection", 0u64, cap)?;
    for &h in hashes {
        let key = h | 1; // 0 marks an empty slot
        let mut slot = (h >> 7) as usize & mask;
        loop {
            match table[slot] {
                0 => {
                    table[slot] = key;
                    break;
                }
                k if k == key => return Ok(false),
                _ => slot = (slot + 1) & mask,
            }
        }
    }
    Ok(true)
}

/// For each row of `keys` (`n × width`), the index of its group of equal rows, groups numbered by first appearance;
/// and the number of groups. Rows are hashed and sorted by hash, and rows sharing a hash are compared in full.
pub fn group_rows(keys: &[i64], width: usize) -> Result<(Vec<usize>, usize)> {
    let n = keys.len().checked_div(width).unwrap_or(0);
    let row = |i: usize| &keys[i * width..(i + 1) * width];
    let hashes = alloc::collect(
        "repeat detection",
        n,
        (0..n).map(|i| row(i).iter().fold(0u64, |h, &v| mix(h, v as u64))),
    )?;
    if distinct(&hashes)? {
        // The common case (no configuration repeated): every row is its own group, found in O(n) without a sort.
        return Ok((alloc::collect("repeat detection", n, 0..n)?, n));
    }
    // Sort (hash, index) pairs — plain integer keys, no indirection — then order the rare runs of equal hashes by
    // their rows, so that equal rows are contiguous with ties by index (as one sort by (hash, row, index) would).
    let mut keyed = alloc::collect("repeat detection", n, (0..n).map(|i| (hashes[i], i)))?;
    keyed.sort_unstable();
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n && keyed[end].0 == keyed[start].0 {
            end += 1;
        }
        if end - start > 1 {
            keyed[start..end].sort_unstable_by(|a, b| row(a.1).cmp(row(b.1)).then(a.1.cmp(&b.1)));
        }
        start = end;
    }
    let order = alloc::collect("repeat detection", n, keyed.iter().map(|k| k.1))?;
    // `leader[i]`: the first (lowest) row equal to row i.
    let mut leader = alloc::filled("repeat detection", usize::MAX, n)?;
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n
            && hashes[order[end]] == hashes[order[start]]
            && row(order[end]) == row(order[start])
        {
            end += 1;
        }
        let first = order[start]; // lowest index: ties are sorted by index
        for &i in &order[start..end] {
            leader[i] = first;
        }
        start = end;
    }
    let mut label = alloc::filled("repeat detection", usize::MAX, n)?;
    let mut next = 0;
    for i in 0..n {
        let l = leader[i];
        if label[l] == usize::MAX {
            label[l] = next;
            next += 1;
        }
        label[i] = label[l];
    }
    Ok((label, next))
}

/// Average the repeated configurations of position and target data (`None` for other kinds, or when every
/// configuration is distinct). `sigma` is the σ of every coordinate when the data carry none (`None`: unit weights,
/// σ = 1).
///
/// # Errors
/// [`crate::IdentifyError::OutOfMemory`] when the copies do not fit.
pub fn average_repeats(
    set: &MeasurementSet<'_>,
    n_joints: usize,
    sigma: Option<f64>,
) -> Result<Option<Averaged>> {
    if !matches!(
        set.kind,
        MeasurementKind::Position | MeasurementKind::Target
    ) || n_joints == 0
    {
        return Ok(None);
    }
    let n = set.joints.len() / n_joints;
    let targets_ok = set.kind != MeasurementKind::Target || set.targets.len() == n;
    let sigma_ok = set.sigma.is_none_or(|s| s.len() == n);
    if n < 2
        || set.joints.len() != n * n_joints
        || set.points.len() != 3 * n
        || !targets_ok
        || !sigma_ok
        || set.joints.iter().any(|v| !v.is_finite())
    {
        return Ok(None); // nothing to average, or the model builder names what is wrong
    }
    let tagged = set.kind == MeasurementKind::Target || !set.point_of_row.is_empty();
    if !set.point_of_row.is_empty() && set.point_of_row.len() != n {
        return Ok(None); // the model builder names the length
    }
    let width = n_joints + usize::from(tagged);
    let mut keys = alloc::with_capacity("repeat detection", n * width)?;
    for i in 0..n {
        keys.extend(
            set.joints[i * n_joints..(i + 1) * n_joints]
                .iter()
                .map(|v| (v / REPEAT_RESOLUTION).round() as i64),
        );
        if set.kind == MeasurementKind::Target {
            keys.push(set.targets[i] as i64);
        } else if tagged {
            keys.push(set.point_of_row[i] as i64);
        }
    }
    let (label, g) = group_rows(&keys, width)?;
    if g == n {
        return Ok(None);
    }
    let mut count = alloc::filled("repeat detection", 0usize, g)?;
    let mut first_rows = alloc::filled("repeat detection", usize::MAX, g)?;
    let mut points = alloc::zeros("averaged points", 3 * g)?;
    let mut var = alloc::zeros("averaged points", g)?;
    for i in 0..n {
        let k = label[i];
        count[k] += 1;
        if first_rows[k] == usize::MAX {
            first_rows[k] = i;
        }
        for c in 0..3 {
            points[3 * k + c] += set.points[3 * i + c];
        }
        let s = set.sigma.map_or(sigma.unwrap_or(1.0), |s| s[i]);
        var[k] += s * s;
    }
    for k in 0..g {
        for c in 0..3 {
            points[3 * k + c] /= count[k] as f64;
        }
    }
    let mut ss = 0.0;
    for i in 0..n {
        let k = label[i];
        for c in 0..3 {
            let d = set.points[3 * i + c] - points[3 * k + c];
            ss += d * d;
        }
    }
    let dof = 3 * (n - g);
    let mut joints = alloc::with_capacity("averaged points", g * n_joints)?;
    for &r in &first_rows {
        joints.extend_from_slice(&set.joints[r * n_joints..(r + 1) * n_joints]);
    }
    let sigma = alloc::collect(
        "averaged points",
        g,
        (0..g).map(|k| var[k].sqrt() / count[k] as f64),
    )?;
    let targets = if set.kind == MeasurementKind::Target {
        alloc::collect(
            "averaged points",
            g,
            first_rows.iter().map(|&r| set.targets[r]),
        )?
    } else {
        Vec::new()
    };
    let point_of_row = if set.point_of_row.is_empty() {
        Vec::new()
    } else {
        alloc::collect(
            "averaged points",
            g,
            first_rows.iter().map(|&r| set.point_of_row[r]),
        )?
    };
    Ok(Some(Averaged {
        joints,
        points,
        sigma,
        targets,
        point_of_row,
        summary: Repeats {
            rows: n,
            configurations: g,
            max_repeats: count.iter().copied().max().unwrap_or(1),
            repeatability: if dof > 0 {
                (ss / dof as f64).sqrt()
            } else {
                0.0
            },
        },
        first_rows,
    }))
}

#[cfg(test)]
mod tests {
    use super::group_rows;

    /// Brute force: a row's group is numbered by the first appearance of an equal row.
    fn brute(keys: &[i64], width: usize) -> (Vec<usize>, usize) {
        let n = keys.len() / width;
        let row = |i: usize| &keys[i * width..(i + 1) * width];
        let mut firsts: Vec<usize> = Vec::new();
        let mut label = vec![0; n];
        for i in 0..n {
            match firsts.iter().position(|&f| row(f) == row(i)) {
                Some(g) => label[i] = g,
                None => {
                    label[i] = firsts.len();
                    firsts.push(i);
                }
            }
        }
        (label, firsts.len())
    }

    #[test]
    fn groups_equal_rows_by_first_appearance() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = |m: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % m) as i64
        };
        for case in 0..200 {
            let width = 1 + case % 4;
            let n = case % 37;
            // few distinct values (many repeats), or many (mostly distinct rows: the fast path, and the exact
            // grouping when a single repeat is planted)
            let values = if case % 2 == 0 {
                1 + (case as u64 % 3)
            } else {
                1 << 40
            };
            let mut keys: Vec<i64> = (0..n * width).map(|_| next(values)).collect();
            if case % 4 == 1 && n > 3 {
                let (a, b) = (n / 3, n - 1);
                let src: Vec<i64> = keys[a * width..(a + 1) * width].to_vec();
                keys[b * width..(b + 1) * width].copy_from_slice(&src);
            }
            assert_eq!(
                group_rows(&keys, width).unwrap(),
                brute(&keys, width),
                "case {case}"
            );
        }
    }
}
