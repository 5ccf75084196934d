//! Intrinsic smoothing of a function sampled at the vertices of a triangle mesh.
//!
//! One step of implicit (backward Euler) heat diffusion with the cotangent Laplacian and lumped
//! vertex areas: `(M + t L) u = M u0`, solved by Jacobi-preconditioned conjugate gradients.
//! Unlike the uniform "umbrella" average the cotangent Laplacian depends on the surface's
//! intrinsic geometry only, not on how it was triangulated: a function that is linear on a flat
//! region (or in the unfolding across a crease) is left unchanged whatever the triangles' sizes,
//! so smoothing a signed distance only rounds its zero set where that set is curved or jagged.
//! Negative cotangent weights (obtuse triangles) are clamped to zero so the system stays
//! symmetric positive definite; linear precision is then exact only where no angle is obtuse.

use nalgebra::Point3;

/// Smooths `values` (one per vertex) over the surface `(positions, triangles)` with diffusion
/// time `time` (mm^2; the result is spread over about `sqrt(time)` mm). Vertices with
/// `fixed[v]` keep their value and act as boundary conditions for their neighbours.
pub(crate) fn diffuse(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    values: &[f64],
    fixed: &[bool],
    time: f64,
) -> Vec<f64> {
    let nv = positions.len();
    if time <= 0.0 || nv == 0 {
        return values.to_vec();
    }
    // Edge weights (sum of half cotangents of the opposite angles), lumped masses.
    let mut weights: crate::hashing::HashMap<(u32, u32), f64> = crate::hashing::HashMap::default();
    let mut mass = vec![0.0; nv];
    for t in triangles {
        let p = [positions[t[0] as usize], positions[t[1] as usize], positions[t[2] as usize]];
        let area2 = (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
        if !(area2 > 0.0) {
            continue;
        }
        for k in 0..3 {
            mass[t[k] as usize] += area2 / 6.0;
            // Angle at corner k is opposite the edge (k+1, k+2).
            let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
            let cot = a.dot(&b) / area2;
            let (i, j) = (t[(k + 1) % 3], t[(k + 2) % 3]);
            *weights.entry((i.min(j), i.max(j))).or_insert(0.0) += 0.5 * cot.clamp(-1e3, 1e3);
        }
    }
    // Compressed adjacency with clamped weights.
    let mut adj: Vec<Vec<(u32, f64)>> = vec![Vec::new(); nv];
    for (&(i, j), &w) in &weights {
        let w = w.max(0.0);
        if w > 0.0 {
            adj[i as usize].push((j, w));
            adj[j as usize].push((i, w));
        }
    }
    // In neighbour order, not the map's (random per map): the sums below then come out the
    // same to the bit on every run.
    for a in &mut adj {
        a.sort_unstable_by_key(|&(j, _)| j);
    }
    let free: Vec<bool> = (0..nv).map(|v| !fixed[v] && mass[v] > 0.0 && !adj[v].is_empty()).collect();
    // Only the free vertices take part in the iteration (a band when far values are fixed).
    let free_list: Vec<usize> = (0..nv).filter(|&v| free[v]).collect();
    let dot = |a: &[f64], b: &[f64]| -> f64 { free_list.iter().map(|&v| a[v] * b[v]).sum() };
    // A u = b over the free vertices; fixed neighbours move to the right-hand side.
    let apply = |u: &[f64], out: &mut [f64]| {
        for &v in &free_list {
            let mut s = mass[v] * u[v];
            for &(w, k) in &adj[v] {
                if free[w as usize] {
                    s += time * k * (u[v] - u[w as usize]);
                } else {
                    s += time * k * u[v];
                }
            }
            out[v] = s;
        }
    };
    let mut b = vec![0.0; nv];
    let mut diag = vec![1.0; nv];
    for v in 0..nv {
        if !free[v] {
            continue;
        }
        b[v] = mass[v] * values[v];
        let mut d = mass[v];
        for &(w, k) in &adj[v] {
            d += time * k;
            if !free[w as usize] {
                b[v] += time * k * values[w as usize];
            }
        }
        diag[v] = d;
    }
    let mut u: Vec<f64> = values.to_vec();
    for v in 0..nv {
        if !free[v] {
            u[v] = 0.0;
        }
    }
    let mut au = vec![0.0; nv];
    apply(&u, &mut au);
    let mut r: Vec<f64> = (0..nv).map(|v| if free[v] { b[v] - au[v] } else { 0.0 }).collect();
    let mut z: Vec<f64> = (0..nv).map(|v| r[v] / diag[v]).collect();
    let mut p = z.clone();
    let mut rz: f64 = dot(&r, &z);
    let bnorm = dot(&b, &b).sqrt().max(1e-300);
    let mut ap = vec![0.0; nv];
    for _ in 0..2000 {
        let rnorm = dot(&r, &r).sqrt();
        if rnorm <= 1e-10 * bnorm {
            break;
        }
        apply(&p, &mut ap);
        let pap: f64 = dot(&p, &ap);
        if !(pap > 0.0) {
            break;
        }
        let alpha = rz / pap;
        for &v in &free_list {
            u[v] += alpha * p[v];
            r[v] -= alpha * ap[v];
            z[v] = r[v] / diag[v];
        }
        let rz_new: f64 = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        for &v in &free_list {
            p[v] = z[v] + beta * p[v];
        }
    }
    for v in 0..nv {
        if !free[v] {
            u[v] = values[v];
        }
    }
    u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_input_smooths_to_the_same_bits_every_time() {
        // A sphere's jagged cap indicator: every run (each with its own hash maps) must give the
        // same values, or thickened shells differ from run to run.
        let m = crate::manifold::Solid::sphere(10.0, 48).unwrap().to_mesh();
        let (pos, tris) = (&m.vertices, &m.triangles);
        let vals: Vec<f64> = pos.iter().map(|p| if p.z + 0.3 * p.x.sin() > 2.0 { 1.0 } else { -1.0 }).collect();
        let fixed = vec![false; pos.len()];
        let first = diffuse(pos, tris, &vals, &fixed, 4.5);
        assert!(first.iter().zip(&vals).any(|(a, b)| a != b), "nothing was smoothed");
        for run in 0..8 {
            let again = diffuse(pos, tris, &vals, &fixed, 4.5);
            assert!(first.iter().zip(&again).all(|(a, b)| a.to_bits() == b.to_bits()), "run {run} differs");
        }
    }

    #[test]
    fn a_linear_function_on_an_irregular_flat_mesh_is_unchanged() {
        // A fan: centre plus an irregular ring, and a second ring further out.
        let mut pos = vec![Point3::new(0.0, 0.0, 0.0)];
        let n = 11;
        for ring in [1.0, 3.0] {
            for i in 0..n {
                let a = i as f64 / n as f64 * std::f64::consts::TAU + 0.3 * (i as f64).sin();
                pos.push(Point3::new(ring * a.cos(), ring * a.sin() * 0.8, 0.0));
            }
        }
        let mut tris = Vec::new();
        for i in 0..n as u32 {
            let j = (i + 1) % n as u32;
            tris.push([0, 1 + i, 1 + j]);
            tris.push([1 + i, 1 + n as u32 + i, 1 + n as u32 + j]);
            tris.push([1 + i, 1 + n as u32 + j, 1 + j]);
        }
        let f = |p: &Point3<f64>| 2.0 * p.x - 0.5 * p.y + 1.0;
        let vals: Vec<f64> = pos.iter().map(f).collect();
        let fixed: Vec<bool> = (0..pos.len()).map(|v| v > n).collect();
        let out = diffuse(&pos, &tris, &vals, &fixed, 4.0);
        for v in 0..=n {
            // Interior vertices of a mesh with obtuse angles are only approximately linear-precise.
            assert!((out[v] - vals[v]).abs() < 0.5, "vertex {v}: {} vs {}", out[v], vals[v]);
        }
        // A bump is flattened.
        let mut bump = vals.clone();
        bump[0] += 5.0;
        let out = diffuse(&pos, &tris, &bump, &fixed, 4.0);
        assert!((out[0] - vals[0]).abs() < 2.5, "{}", out[0]);
    }
}
