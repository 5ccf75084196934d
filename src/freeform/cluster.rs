//! Choosing diverse shells: spectral clustering on Hamming similarity.
//!
//! For shells `a`, `b` on the same target (`k` triangles) the similarity is
//! `S_ab = (k - Hamming(a, b)) / k` (the membership-vector similarity `k - Hamming`, divided by
//! `k` so targets of different size compare); shells on different targets have `S_ab = 0`.
//! With the normalised Laplacian `L = I - D^-1/2 S D^-1/2`, the `n` eigenvectors of smallest
//! eigenvalue form an embedding whose rows are normalised to unit length (Ng-Jordan-Weiss);
//! k-means++ (seeded, 8 restarts, best inertia) splits it into `n` clusters, and each cluster is
//! represented by the member nearest its centre.

use nalgebra::{DMatrix, SymmetricEigen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A shell as seen by the clustering.
#[derive(Clone, Copy, Debug)]
pub struct Member<'a> {
    /// Which target the shell lies on.
    pub target: usize,
    /// Number of triangles of that target.
    pub target_size: usize,
    /// Covered triangles, sorted ascending, no duplicates.
    pub triangles: &'a [usize],
}

/// Hamming distance between two sorted index sets.
pub fn hamming(a: &[usize], b: &[usize]) -> usize {
    let (mut i, mut j, mut common) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                common += 1;
                i += 1;
                j += 1;
            }
        }
    }
    a.len() + b.len() - 2 * common
}

/// The similarity matrix of the module doc.
pub fn similarity(members: &[Member]) -> DMatrix<f64> {
    let m = members.len();
    DMatrix::from_fn(m, m, |a, b| {
        let (x, y) = (&members[a], &members[b]);
        if x.target != y.target || x.target_size == 0 {
            0.0
        } else {
            (x.target_size as f64 - hamming(x.triangles, y.triangles) as f64) / x.target_size as f64
        }
    })
}

/// Indices of `n` representatives of diverse clusters (all indices when `members.len() <= n`),
/// in ascending order.
pub fn choose_diverse(members: &[Member], n: usize, seed: u64) -> Vec<usize> {
    let m = members.len();
    if m <= n {
        return (0..m).collect();
    }
    if n == 0 {
        return Vec::new();
    }
    let s = similarity(members);
    let d: Vec<f64> = (0..m).map(|a| s.row(a).sum().max(1e-300)).collect();
    let lap = DMatrix::from_fn(m, m, |a, b| (if a == b { 1.0 } else { 0.0 }) - s[(a, b)] / (d[a] * d[b]).sqrt());
    let eig = SymmetricEigen::new(lap);
    let mut idx: Vec<usize> = (0..m).collect();
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut emb: Vec<Vec<f64>> = (0..m).map(|r| idx[..n].iter().map(|&c| eig.eigenvectors[(r, c)]).collect()).collect();
    for row in &mut emb {
        let l = row.iter().map(|x| x * x).sum::<f64>().sqrt();
        if l > 0.0 {
            row.iter_mut().for_each(|x| *x /= l);
        }
    }
    let (labels, centres) = kmeans(&emb, n, seed);
    let mut out = Vec::new();
    for (c, centre) in centres.iter().enumerate() {
        let best = (0..m).filter(|&i| labels[i] == c).min_by(|&a, &b| dist2(&emb[a], centre).total_cmp(&dist2(&emb[b], centre)));
        if let Some(b) = best {
            out.push(b);
        }
    }
    // Empty clusters: fill with the points farthest from every chosen one.
    while out.len() < n {
        let far = (0..m)
            .filter(|i| !out.contains(i))
            .max_by(|&a, &b| {
                let da = out.iter().map(|&o| dist2(&emb[a], &emb[o])).fold(f64::INFINITY, f64::min);
                let db = out.iter().map(|&o| dist2(&emb[b], &emb[o])).fold(f64::INFINITY, f64::min);
                da.total_cmp(&db)
            })
            .unwrap();
        out.push(far);
    }
    out.sort_unstable();
    out
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Seeded k-means++ with restarts: (labels, centres) of the lowest inertia.
pub fn kmeans(points: &[Vec<f64>], k: usize, seed: u64) -> (Vec<usize>, Vec<Vec<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(f64, Vec<usize>, Vec<Vec<f64>>)> = None;
    for _ in 0..8 {
        let mut centres: Vec<Vec<f64>> = vec![points[rng.gen_range(0..points.len())].clone()];
        while centres.len() < k {
            let w: Vec<f64> = points.iter().map(|p| centres.iter().map(|c| dist2(p, c)).fold(f64::INFINITY, f64::min)).collect();
            let tot: f64 = w.iter().sum();
            let pick = if tot <= 0.0 {
                rng.gen_range(0..points.len())
            } else {
                let mut r = rng.gen::<f64>() * tot;
                let mut i = 0;
                while i + 1 < w.len() && r >= w[i] {
                    r -= w[i];
                    i += 1;
                }
                i
            };
            centres.push(points[pick].clone());
        }
        let mut labels = vec![0; points.len()];
        for _ in 0..100 {
            let mut changed = false;
            for (i, p) in points.iter().enumerate() {
                let l = (0..k).min_by(|&a, &b| dist2(p, &centres[a]).total_cmp(&dist2(p, &centres[b]))).unwrap();
                if l != labels[i] {
                    labels[i] = l;
                    changed = true;
                }
            }
            for (c, centre) in centres.iter_mut().enumerate() {
                let mem: Vec<&Vec<f64>> = points.iter().zip(&labels).filter(|(_, &l)| l == c).map(|(p, _)| p).collect();
                if !mem.is_empty() {
                    for (d, x) in centre.iter_mut().enumerate() {
                        *x = mem.iter().map(|p| p[d]).sum::<f64>() / mem.len() as f64;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let inertia: f64 = points.iter().zip(&labels).map(|(p, &l)| dist2(p, &centres[l])).sum();
        if best.as_ref().is_none_or(|b| inertia < b.0) {
            best = Some((inertia, labels, centres));
        }
    }
    let (_, l, c) = best.unwrap();
    (l, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_families_of_shells_yield_one_representative_each() {
        let k = 300;
        let mut sets: Vec<Vec<usize>> = Vec::new();
        for fam in 0..3 {
            for v in 0..5 {
                sets.push((fam * 100..fam * 100 + 60 + v * 3).collect());
            }
        }
        let members: Vec<Member> = sets.iter().map(|s| Member { target: 0, target_size: k, triangles: s }).collect();
        let chosen = choose_diverse(&members, 3, 1);
        let mut fams: Vec<usize> = chosen.iter().map(|&i| i / 5).collect();
        fams.sort_unstable();
        assert_eq!(fams, vec![0, 1, 2]);
    }

    #[test]
    fn hamming_counts_symmetric_difference() {
        assert_eq!(hamming(&[1, 2, 3], &[2, 3, 4, 5]), 3);
    }
}
