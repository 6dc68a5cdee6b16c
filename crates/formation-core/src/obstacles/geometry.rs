//! Distances between segments, points and axis-aligned squares, in cell units.

/// A segment in cell units.
#[derive(Debug, Clone, Copy)]
pub(super) struct Seg {
    pub(super) u0: f64,
    pub(super) v0: f64,
    pub(super) u1: f64,
    pub(super) v1: f64,
}

/// Exact squared distance, in cells, from the segment to the closed unit square `[x, x+1] x [y, y+1]`.
pub(super) fn segment_square_dist2(seg: &Seg, x: f64, y: f64) -> f64 {
    let (x1, y1) = (x + 1.0, y + 1.0);
    if segment_meets_box(seg, x, y, x1, y1) {
        return 0.0;
    }
    // Disjoint convex sets: the closest pair has a vertex of one of them.
    let mut best = point_box_dist2(seg.u0, seg.v0, x, y, x1, y1)
        .min(point_box_dist2(seg.u1, seg.v1, x, y, x1, y1));
    for (cx, cy) in [(x, y), (x1, y), (x, y1), (x1, y1)] {
        best = best.min(point_segment_dist2(cx, cy, seg));
    }
    best
}

/// Liang-Barsky clip of the segment against a closed box.
pub(super) fn segment_meets_box(seg: &Seg, x0: f64, y0: f64, x1: f64, y1: f64) -> bool {
    let (du, dv) = (seg.u1 - seg.u0, seg.v1 - seg.v0);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-du, seg.u0 - x0),
        (du, x1 - seg.u0),
        (-dv, seg.v0 - y0),
        (dv, y1 - seg.v0),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

pub(super) fn point_box_dist2(px: f64, py: f64, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
    let dx = (x0 - px).max(0.0).max(px - x1);
    let dy = (y0 - py).max(0.0).max(py - y1);
    dx * dx + dy * dy
}

pub(super) fn point_segment_dist2(px: f64, py: f64, seg: &Seg) -> f64 {
    let (du, dv) = (seg.u1 - seg.u0, seg.v1 - seg.v0);
    let len2 = du * du + dv * dv;
    let t = if len2 > 0.0 {
        (((px - seg.u0) * du + (py - seg.v0) * dv) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (seg.u0 + t * du - px, seg.v0 + t * dv - py);
    ex * ex + ey * ey
}
