//! The Pareto front of a speed/accuracy trade: fast is good, small error is good.

/// Indices of the points not dominated by any other: no other point is at least
/// as fast and at most as wrong, and strictly better in one of the two.
pub fn front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut out: Vec<usize> = (0..points.len())
        .filter(|&i| {
            let (si, ei) = points[i];
            si.is_finite()
                && ei.is_finite()
                && !points
                    .iter()
                    .enumerate()
                    .any(|(j, &(sj, ej))| j != i && sj >= si && ej <= ei && (sj > si || ej < ei))
        })
        .collect();
    out.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    out
}
