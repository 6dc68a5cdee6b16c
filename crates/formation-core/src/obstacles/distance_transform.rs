//! The exact Euclidean distance transform (Felzenszwalb and Huttenlocher) of the occupancy
//! dilated by one cell: squared square-to-square distances, in cells.

use crate::grid::OccupancyGrid;

/// Squared square-to-square distance, in cells, from every cell to the nearest occupied cell or the
/// outside of the map.
///
/// The distance between squares `A` and `B` is `sqrt(max(|dx|-1, 0)^2 + max(|dy|-1, 0)^2)`, which
/// is the centre-to-centre distance from `A` to the occupancy dilated by one cell (3 x 3): so one
/// exact squared Euclidean distance transform of the dilated, border-framed grid gives it.
pub(super) fn square_distance_transform(grid: &OccupancyGrid) -> Vec<u32> {
    let (w, h) = (grid.width(), grid.height());
    // Padded by one cell of "outside" on every side, then dilated by one cell.
    let (pw, ph) = (w + 2, h + 2);
    let occupied_padded = |x: usize, y: usize| grid.is_occupied(x as i64 - 1, y as i64 - 1);
    const INF: i64 = i64::MAX / 4;
    let mut f = vec![INF; pw * ph];
    for y in 0..ph {
        for x in 0..pw {
            let dilated = (y.saturating_sub(1)..=(y + 1).min(ph - 1)).any(|yy| {
                (x.saturating_sub(1)..=(x + 1).min(pw - 1)).any(|xx| occupied_padded(xx, yy))
            });
            if dilated {
                f[y * pw + x] = 0;
            }
        }
    }
    let n = pw.max(ph);
    let mut line = vec![0i64; n];
    let mut out = vec![0i64; n];
    let mut hull_v = vec![0usize; n];
    let mut hull_z = vec![0f64; n + 1];
    // Columns, then rows.
    for x in 0..pw {
        for y in 0..ph {
            line[y] = f[y * pw + x];
        }
        edt_1d(&line[..ph], &mut out[..ph], &mut hull_v, &mut hull_z);
        for y in 0..ph {
            f[y * pw + x] = out[y];
        }
    }
    for y in 0..ph {
        line[..pw].copy_from_slice(&f[y * pw..(y + 1) * pw]);
        edt_1d(&line[..pw], &mut out[..pw], &mut hull_v, &mut hull_z);
        f[y * pw..(y + 1) * pw].copy_from_slice(&out[..pw]);
    }
    let mut d2 = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let v = f[(y + 1) * pw + (x + 1)];
            d2.push(u32::try_from(v).unwrap_or(u32::MAX));
        }
    }
    d2
}

/// One-dimensional squared distance transform: `out[p] = min_q f[q] + (p - q)^2` (lower envelope of
/// parabolas). Values are exact integers; only the envelope breakpoints use floating point.
pub(super) fn edt_1d(f: &[i64], out: &mut [i64], v: &mut [usize], z: &mut [f64]) {
    const INF: i64 = i64::MAX / 4;
    let n = f.len();
    // Start the envelope at the first finite sample; with none, everything stays infinite.
    let Some(first) = (0..n).find(|&q| f[q] < INF) else {
        out.copy_from_slice(f);
        return;
    };
    let mut k = 0usize;
    v[0] = first;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in first + 1..n {
        if f[q] >= INF {
            continue;
        }
        loop {
            let p = v[k];
            let s = ((f[q] + (q * q) as i64) - (f[p] + (p * p) as i64)) as f64
                / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
            } else if s <= z[k] {
                // k == 0 and z[0] is -inf: cannot happen, but keep the envelope valid.
                v[0] = q;
                z[1] = f64::INFINITY;
                break;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
                break;
            }
        }
    }
    let mut k = 0usize;
    for (p, o) in out.iter_mut().enumerate() {
        while z[k + 1] < p as f64 {
            k += 1;
        }
        let q = v[k];
        let d = p as i64 - q as i64;
        *o = f[q] + d * d;
    }
}

/// The free radius (cells) each one-byte code of [`radius_codes`] stands for: quarter cells up
/// to 31.75, then steps of two cells up to 286. 256 entries (2 KiB), so a lookup stays in L1.
pub(super) static RADIUS_OF_CODE: [f64; 256] = radius_table();

const fn radius_table() -> [f64; 256] {
    let mut t = [0.0; 256];
    let mut v = 0;
    while v < 256 {
        t[v] = if v < 128 {
            v as f64 * 0.25
        } else {
            32.0 + (v - 128) as f64 * 2.0
        };
        v += 1;
    }
    t
}

/// Per cell the largest code whose radius is at most the exact distance `sqrt(d2)`: the segment
/// walk's free radius in one byte (a quarter of the `u32` table's cache footprint, no square
/// root), never larger than the truth. The radii are multiples of 1/4, so `r * r <= d2` is exact.
pub(super) fn radius_codes(square_dist2: &[u32]) -> Vec<u8> {
    square_dist2
        .iter()
        .map(|&d2| {
            let d2 = f64::from(d2);
            let d = d2.sqrt();
            // A guess from the table's two steps, then the exact `r * r <= d2` decides (the
            // square root's rounding moves the guess by one code at most).
            let guess = if d < 32.0 {
                (d * 4.0) as usize
            } else {
                (128 + ((d - 32.0) / 2.0) as usize).min(255)
            };
            let mut code = guess.min(255);
            while code > 0 && RADIUS_OF_CODE[code] * RADIUS_OF_CODE[code] > d2 {
                code -= 1;
            }
            while code < 255 && RADIUS_OF_CODE[code + 1] * RADIUS_OF_CODE[code + 1] <= d2 {
                code += 1;
            }
            code as u8
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each code is the largest radius not above the exact distance (checked by `sqrt`, which
    /// the codes do not use), and the table rises.
    #[test]
    fn codes_round_the_distance_down() {
        assert!(RADIUS_OF_CODE.windows(2).all(|w| w[0] < w[1]));
        let d2s: Vec<u32> = (0..5000u32)
            .chain([65_535, 81_796, 81_797, 100_000, u32::MAX])
            .collect();
        for (&d2, &code) in d2s.iter().zip(&radius_codes(&d2s)) {
            let d = f64::from(d2).sqrt();
            let r = RADIUS_OF_CODE[code as usize];
            assert!(r <= d, "d2 {d2}: code radius {r} above {d}");
            if code < 255 {
                assert!(
                    RADIUS_OF_CODE[code as usize + 1] > d,
                    "d2 {d2}: code {code} too low"
                );
            }
        }
    }
}
