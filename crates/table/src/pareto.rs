//! Pareto dominance, the non-dominated set and the hypervolume (all objectives minimized).
//!
//! ## References
//! - K. Deb, A. Pratap, S. Agarwal, T. Meyarivan, "A fast and elitist
//!   multiobjective genetic algorithm: NSGA-II", IEEE Trans. Evol. Comput. 6
//!   (2002) 182–197 (dominance).
//! - L. While, P. Hingston, L. Barone, S. Huband, "A faster algorithm for
//!   calculating hypervolume", IEEE Trans. Evol. Comput. 10 (2006) 29–38
//!   (hypervolume by slicing objectives, HSO).

/// `a` Pareto-dominates `b`: no worse in every objective and better in one (minimization).
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        if x < y {
            better = true;
        }
    }
    better
}

/// Whether every objective value of a point is finite.
pub fn finite(point: &[f64]) -> bool {
    point.iter().all(|v| v.is_finite())
}

/// Flags the points that no other candidate dominates; candidates are the points with
/// `candidate[i]` and finite objectives, the others are never flagged. Equal points are all
/// flagged. One pass in lexicographic order against the current front, O(n log n + n·front).
pub fn non_dominated(points: &[Vec<f64>], candidate: &[bool]) -> Vec<bool> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| candidate[i] && finite(&points[i]))
        .collect();
    // `partial_cmp`, not `total_cmp`: the one pass needs the order `dominates` compares
    // by, in which −0.0 and +0.0 are equal (the candidates are finite).
    order.sort_by(|&a, &b| {
        for (x, y) in points[a].iter().zip(&points[b]) {
            match x.partial_cmp(y).expect("finite objectives") {
                std::cmp::Ordering::Equal => continue,
                o => return o,
            }
        }
        a.cmp(&b)
    });
    // A later point in lexicographic order cannot dominate an earlier one, and a point dominated
    // by a dominated point is dominated by a front member: comparing with the front suffices.
    let mut front: Vec<usize> = Vec::new();
    for i in order {
        if !front.iter().any(|&f| dominates(&points[f], &points[i])) {
            front.push(i);
        }
    }
    let mut out = vec![false; points.len()];
    for f in front {
        out[f] = true;
    }
    out
}

/// The hypervolume (Lebesgue measure) of the region dominated by `points` and bounded by
/// `reference`, exactly: in 2-D by a sweep, in more dimensions by slicing along the last
/// objective (HSO), O(n^(d−1) log n). Points not strictly better than the reference in
/// every objective, or with non-finite values, contribute nothing.
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> f64 {
    let pts: Vec<&[f64]> = points
        .iter()
        .map(|p| p.as_slice())
        .filter(|p| finite(p) && p.iter().zip(reference).all(|(x, r)| x < r))
        .collect();
    hv(pts, reference)
}

fn hv(mut pts: Vec<&[f64]>, r: &[f64]) -> f64 {
    let d = r.len();
    if pts.is_empty() || d == 0 {
        return 0.0;
    }
    if d == 1 {
        let m = pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
        return r[0] - m;
    }
    if d == 2 {
        pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        let (mut area, mut y_min) = (0.0, r[1]);
        for p in pts {
            if p[1] < y_min {
                area += (r[0] - p[0]) * (y_min - p[1]);
                y_min = p[1];
            }
        }
        return area;
    }
    pts.sort_by(|a, b| a[d - 1].total_cmp(&b[d - 1]));
    let mut vol = 0.0;
    for i in 0..pts.len() {
        let z = pts[i][d - 1];
        let next = pts.get(i + 1).map_or(r[d - 1], |p| p[d - 1]);
        if next > z {
            let slice: Vec<&[f64]> = pts[..=i].iter().map(|p| &p[..d - 1]).collect();
            vol += hv(slice, &r[..d - 1]) * (next - z);
        }
    }
    vol
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_flags(points: &[Vec<f64>], cand: &[bool]) -> Vec<bool> {
        (0..points.len())
            .map(|i| {
                cand[i]
                    && finite(&points[i])
                    && !(0..points.len())
                        .any(|j| cand[j] && finite(&points[j]) && dominates(&points[j], &points[i]))
            })
            .collect()
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn non_dominated_equals_brute_force() {
        let mut s = 9u64;
        for d in 2..=4 {
            for n in [1usize, 5, 40, 200] {
                let pts: Vec<Vec<f64>> = (0..n)
                    .map(|_| {
                        (0..d)
                            .map(|_| (lcg(&mut s) * 10.0).round() / 10.0)
                            .collect()
                    })
                    .collect();
                let mut cand: Vec<bool> = (0..n).map(|_| lcg(&mut s) < 0.8).collect();
                if n > 3 {
                    cand[0] = true;
                }
                let mut pts = pts;
                if n > 3 {
                    pts[1][0] = f64::NAN;
                    pts[2] = pts[0].clone();
                    cand[2] = true;
                }
                assert_eq!(
                    non_dominated(&pts, &cand),
                    brute_flags(&pts, &cand),
                    "d {d} n {n}"
                );
            }
        }
    }

    /// −0.0 and +0.0 are equal objective values: (0, 1) dominates (−0, 2) although
    /// `total_cmp` orders −0.0 first.
    #[test]
    fn signed_zeros_are_equal_values() {
        let pts = vec![
            vec![-0.0, 2.0],
            vec![0.0, 1.0],
            vec![0.0, 3.0],
            vec![-0.0, 1.0],
        ];
        let cand = [true; 4];
        assert_eq!(non_dominated(&pts, &cand), vec![false, true, false, true]);
        assert_eq!(non_dominated(&pts, &cand), brute_flags(&pts, &cand));
    }

    #[test]
    fn hypervolume_of_known_sets() {
        let r = [1.0, 1.0];
        assert_eq!(hypervolume(&[vec![0.5, 0.5]], &r), 0.25);
        assert_eq!(
            hypervolume(&[vec![0.0, 0.5], vec![0.5, 0.0], vec![0.6, 0.6]], &r),
            0.75
        );
        assert_eq!(hypervolume(&[vec![1.0, 0.0], vec![2.0, -1.0]], &r), 0.0);
        // 3-D: two unit-ish boxes overlapping, by inclusion–exclusion.
        let r3 = [1.0, 1.0, 1.0];
        let a = vec![0.0, 0.5, 0.5];
        let b = vec![0.5, 0.0, 0.0];
        let want = 0.25 + 0.5 - 0.5 * 0.5 * 0.5;
        assert!((hypervolume(&[a.clone(), b.clone()], &r3) - want).abs() < 1e-15);
        // 4-D: one point is the product of its sides; a dominated point adds nothing.
        let r4 = [2.0; 4];
        let p = vec![1.0, 0.5, 1.5, 0.0];
        let q = vec![1.5, 1.0, 1.9, 1.0];
        assert!((hypervolume(&[p.clone(), q], &r4) - 1.0 * 1.5 * 0.5 * 2.0).abs() < 1e-15);
        // Monte-Carlo cross-check in 3-D.
        let mut s = 3u64;
        let pts: Vec<Vec<f64>> = (0..12)
            .map(|_| (0..3).map(|_| lcg(&mut s)).collect())
            .collect();
        let exact = hypervolume(&pts, &r3);
        let n = 200_000;
        let mut hit = 0;
        for _ in 0..n {
            let z: Vec<f64> = (0..3).map(|_| lcg(&mut s)).collect();
            if pts.iter().any(|p| p.iter().zip(&z).all(|(a, b)| a <= b)) {
                hit += 1;
            }
        }
        assert!((exact - hit as f64 / n as f64).abs() < 0.005, "{exact}");
    }
}
