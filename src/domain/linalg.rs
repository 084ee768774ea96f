//! Small dense linear algebra for the fills and the IK: a symmetric
//! eigen-decomposition (PCA, Horn's quaternion alignment) and a linear solve.

// index loops mirror the matrix algebra they implement
#![allow(clippy::needless_range_loop)]

/// The rotation that best turns the `a` side of the correlation matrix
/// s = Σ a bᵀ onto its `b` side (Horn 1987: the top eigenvector of his 4 × 4
/// matrix, as a quaternion w, x, y, z).
pub fn horn_rotation(s: &[[f64; 3]; 3]) -> glam::DQuat {
    let (sxx, sxy, sxz) = (s[0][0], s[0][1], s[0][2]);
    let (syx, syy, syz) = (s[1][0], s[1][1], s[1][2]);
    let (szx, szy, szz) = (s[2][0], s[2][1], s[2][2]);
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let (_, v) = symmetric_eigen(n.iter().map(|r| r.to_vec()).collect());
    let q = glam::DQuat::from_xyzw(v[1][0], v[2][0], v[3][0], v[0][0]);
    if q.length() < 1e-12 { glam::DQuat::IDENTITY } else { q.normalize() }
}

/// Eigen-decomposition of a symmetric matrix: (eigenvalues, eigenvectors
/// as columns), sorted descending. Householder reduction to tridiagonal
/// form, then the implicit QL algorithm (tred2 / tql2, as in EISPACK and
/// the public-domain JAMA): about 20 times fewer operations than Jacobi
/// sweeps on the 93 × 93 covariances of a 31-marker PCA fill, where the
/// eigen-decomposition was most of seeded PCA's time. Falls back to
/// [`symmetric_eigen_jacobi`] should QL not converge (non-finite input).
pub fn symmetric_eigen(a: Vec<Vec<f64>>) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = a.len();
    if n == 0 {
        return (Vec::new(), Vec::new());
    }
    let Some((d, v)) = householder_ql(&a, true) else { return symmetric_eigen_jacobi(a) };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &k| d[k].total_cmp(&d[i]));
    let vals = order.iter().map(|&i| d[i].max(0.0)).collect();
    let vecs = (0..n).map(|r| order.iter().map(|&i| v[i * n + r]).collect()).collect();
    (vals, vecs)
}

/// The eigenvalues of a symmetric matrix alone, sorted descending: to the
/// last bit those of [`symmetric_eigen`], whose reduction and QL steps it
/// takes without accumulating the eigenvectors (about a quarter of the work).
pub fn symmetric_eigenvalues(a: &[Vec<f64>]) -> Vec<f64> {
    if a.is_empty() {
        return Vec::new();
    }
    let Some((mut d, _)) = householder_ql(a, false) else { return symmetric_eigen_jacobi(a.to_vec()).0 };
    d.sort_by(|x, y| y.total_cmp(x));
    d.into_iter().map(|x| x.max(0.0)).collect()
}

/// The reduction and QL steps on a non-empty `a`: its eigenvalues, unsorted,
/// and (with `vectors`) the eigenvectors as the rows of the row-major n × n
/// matrix beside them. None for non-finite input or where QL does not
/// converge (the callers then fall back to Jacobi).
fn householder_ql(a: &[Vec<f64>], vectors: bool) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = a.len();
    // v: row-major n × n, d: diagonal, e: off-diagonal
    let mut v: Vec<f64> = a.iter().flat_map(|r| r.iter().copied()).collect();
    if v.len() != n * n || v.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let (mut d, mut e) = (vec![0.0; n], vec![0.0; n]);
    tridiagonalise(&mut v, &mut d, &mut e, n, vectors);
    tridiagonal_ql(&mut v, &mut d, &mut e, n, vectors).then_some((d, v))
}

/// Householder reduction of the symmetric v (n × n, row-major) to
/// tridiagonal form: d the diagonal, e the sub-diagonal (e[0] = 0), v the
/// transpose of the accumulated orthogonal transformation (tred2, its
/// columns as v's rows); without `accumulate`, v is left as the reduction
/// leaves it.
fn tridiagonalise(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize, accumulate: bool) {
    // The whole reduction works on v's transpose w (w[b·n + a] = v[a·n + b]), each element
    // computed as EISPACK's tred2 computes it on v: its inner loops walk a column of v's
    // lower triangle, which is a row of w's upper one, so they run along memory.
    for a in 0..n {
        for b in a + 1..n {
            v.swap(a * n + b, b * n + a);
        }
    }
    let w = v;
    for j in 0..n {
        d[j] = w[j * n + n - 1];
    }
    for i in (1..n).rev() {
        let scale: f64 = d[..i].iter().map(|x| x.abs()).sum();
        let mut h = 0.0;
        if scale == 0.0 {
            e[i] = d[i - 1];
            for j in 0..i {
                d[j] = w[j * n + i - 1];
                w[j * n + i] = 0.0;
                w[i * n + j] = 0.0;
            }
        } else {
            for k in 0..i {
                d[k] /= scale;
                h += d[k] * d[k];
            }
            let mut f = d[i - 1];
            let g = if f > 0.0 { -h.sqrt() } else { h.sqrt() };
            e[i] = scale * g;
            h -= f * g;
            d[i - 1] = f - g;
            for x in e[..i].iter_mut() {
                *x = 0.0;
            }
            for j in 0..i {
                f = d[j];
                w[i * n + j] = f;
                let row = &w[j * n + j + 1..j * n + i];
                let mut g = e[j] + w[j * n + j] * f;
                for (x, dk) in row.iter().zip(&d[j + 1..i]) {
                    g += x * dk;
                }
                for (ek, x) in e[j + 1..i].iter_mut().zip(row) {
                    *ek += x * f;
                }
                e[j] = g;
            }
            f = 0.0;
            for j in 0..i {
                e[j] /= h;
                f += e[j] * d[j];
            }
            let hh = f / (h + h);
            for j in 0..i {
                e[j] -= hh * d[j];
            }
            for j in 0..i {
                let (f, g) = (d[j], e[j]);
                for ((x, ek), dk) in w[j * n + j..j * n + i].iter_mut().zip(&e[j..i]).zip(&d[j..i]) {
                    *x -= f * ek + g * dk;
                }
                d[j] = w[j * n + i - 1];
                w[j * n + i] = 0.0;
            }
        }
        d[i] = h;
    }
    if !accumulate {
        // the diagonal, which the accumulation below moves into d by way of its last column
        for j in 0..n {
            d[j] = w[j * n + j];
        }
        e[0] = 0.0;
        return;
    }
    // accumulate the transformations, still in w: its loops run along rows too
    for i in 0..n - 1 {
        w[i * n + n - 1] = w[i * n + i];
        w[i * n + i] = 1.0;
        let h = d[i + 1];
        if h != 0.0 {
            for k in 0..=i {
                d[k] = w[(i + 1) * n + k] / h;
            }
            let (head, tail) = w.split_at_mut((i + 1) * n);
            let u = &tail[..=i];
            for j in 0..=i {
                let row = &mut head[j * n..j * n + i + 1];
                let g: f64 = u.iter().zip(row.iter()).map(|(a, b)| a * b).sum();
                for (x, dk) in row.iter_mut().zip(&d[..=i]) {
                    *x -= g * dk;
                }
            }
        }
        for k in 0..=i {
            w[(i + 1) * n + k] = 0.0;
        }
    }
    for j in 0..n {
        d[j] = w[j * n + n - 1];
        w[j * n + n - 1] = 0.0;
    }
    w[(n - 1) * n + n - 1] = 1.0;
    e[0] = 0.0;
}

/// Eigenvalues (into d) and, with `vectors`, eigenvectors (v's rows) of
/// the tridiagonal matrix from [`tridiagonalise`] by the implicit QL
/// algorithm (tql2; the values do not depend on the vectors).
/// false if an eigenvalue has not converged in 60 iterations.
fn tridiagonal_ql(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize, vectors: bool) -> bool {
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    let (mut f, mut tst1) = (0.0f64, 0.0f64);
    let eps = f64::EPSILON;
    for l in 0..n {
        tst1 = tst1.max(d[l].abs() + e[l].abs());
        let mut m = l;
        while m < n - 1 && e[m].abs() > eps * tst1 {
            m += 1;
        }
        if m > l {
            let mut iterations = 0;
            loop {
                iterations += 1;
                if iterations > 60 {
                    return false;
                }
                let mut g = d[l];
                let mut p = (d[l + 1] - g) / (2.0 * e[l]);
                let mut r = p.hypot(1.0);
                if p < 0.0 {
                    r = -r;
                }
                d[l] = e[l] / (p + r);
                d[l + 1] = e[l] * (p + r);
                let dl1 = d[l + 1];
                let mut h = g - d[l];
                for x in d[l + 2..].iter_mut() {
                    *x -= h;
                }
                f += h;
                p = d[m];
                let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
                let el1 = e[l + 1];
                let (mut s, mut s2) = (0.0, 0.0);
                for i in (l..m).rev() {
                    c3 = c2;
                    c2 = c;
                    s2 = s;
                    g = c * e[i];
                    h = c * p;
                    r = p.hypot(e[i]);
                    e[i + 1] = s * r;
                    s = e[i] / r;
                    c = p / r;
                    p = c * d[i] - s * g;
                    d[i + 1] = h + s * (c * g + s * d[i]);
                    if vectors {
                        // rows i and i + 1 of the transposed eigenvectors
                        let (head, tail) = v.split_at_mut((i + 1) * n);
                        for (vi, vi1) in head[i * n..].iter_mut().zip(&mut tail[..n]) {
                            let h = *vi1;
                            *vi1 = s * *vi + c * h;
                            *vi = c * *vi - s * h;
                        }
                    }
                }
                p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                d[l] = c * p;
                if e[l].abs() <= eps * tst1 {
                    break;
                }
            }
        }
        d[l] += f;
        e[l] = 0.0;
    }
    true
}

/// Eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations:
/// (eigenvalues, eigenvectors as columns), sorted descending. Slow (about
/// 10 sweeps of n³ work each) but simple; kept as the reference the
/// tests compare [`symmetric_eigen`] with, and its fallback.
pub fn symmetric_eigen_jacobi(mut a: Vec<Vec<f64>>) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = a.len();
    let mut v = vec![vec![0.0; n]; n];
    for i in 0..n {
        v[i][i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..n).flat_map(|i| (i + 1..n).map(move |k| (i, k))).map(|(i, k)| a[i][k] * a[i][k]).sum();
        let diag: f64 = (0..n).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-22 * diag.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = if theta == 0.0 { 1.0 } else { theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt()) };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &k| a[k][k].total_cmp(&a[i][i]));
    let vals = order.iter().map(|&i| a[i][i].max(0.0)).collect();
    let vecs = (0..n).map(|r| order.iter().map(|&i| v[r][i]).collect()).collect();
    (vals, vecs)
}

/// Gaussian elimination with partial pivoting (small dense systems).
pub fn solve_dense(mut m: Vec<Vec<f64>>, mut g: Vec<f64>) -> Vec<f64> {
    let n = g.len();
    for c in 0..n {
        let p = (c..n).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs())).unwrap_or(c);
        m.swap(c, p);
        g.swap(c, p);
        let d = m[c][c];
        if d.abs() < 1e-300 {
            continue;
        }
        let (upper, lower) = m.split_at_mut(c + 1);
        let pivot = &upper[c];
        for (r, row) in (c + 1..n).zip(lower.iter_mut()) {
            let f = row[c] / d;
            if f != 0.0 {
                // the pivot row and this one as slices: the same operations, without the indexing
                for (x, p) in row[c..n].iter_mut().zip(&pivot[c..n]) {
                    *x -= f * p;
                }
                g[r] -= f * g[c];
            }
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| m[i][k] * x[k]).sum();
        x[i] = if m[i][i].abs() > 1e-300 { (g[i] - s) / m[i][i] } else { 0.0 };
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random symmetric positive semi-definite matrix, n × n, of rank r (a
    /// covariance of r-dimensional data, as PCA builds).
    fn covariance(n: usize, r: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((x >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let b: Vec<Vec<f64>> = (0..n).map(|_| (0..r).map(|_| next()).collect()).collect();
        (0..n).map(|i| (0..n).map(|j| (0..r).map(|k| b[i][k] * b[j][k]).sum()).collect()).collect()
    }

    #[test]
    fn householder_ql_matches_jacobi_and_diagonalises() {
        for (n, r, seed) in [(1, 1, 1), (2, 2, 2), (7, 7, 3), (20, 5, 4), (93, 93, 5), (93, 40, 6)] {
            let a = covariance(n, r, seed);
            let (vals, vecs) = symmetric_eigen(a.clone());
            let (ref_vals, _) = symmetric_eigen_jacobi(a.clone());
            let scale = ref_vals[0].max(1e-12);
            for (x, y) in vals.iter().zip(&ref_vals) {
                assert!((x - y).abs() < 1e-9 * scale, "n={n}: eigenvalue {x} vs Jacobi's {y}");
            }
            for j in 0..n {
                // A v_j = λ_j v_j and |v_j| = 1
                let norm: f64 = (0..n).map(|i| vecs[i][j] * vecs[i][j]).sum();
                assert!((norm - 1.0).abs() < 1e-9, "n={n}: eigenvector {j} has norm² {norm}");
                for i in 0..n {
                    let av: f64 = (0..n).map(|k| a[i][k] * vecs[k][j]).sum();
                    assert!((av - vals[j] * vecs[i][j]).abs() < 1e-9 * scale, "n={n}: A v ≠ λ v at ({i}, {j})");
                }
            }
        }
    }

    #[test]
    fn the_eigenvalues_alone_are_those_of_the_whole_decomposition_to_the_last_bit() {
        for (n, r, seed) in [(1, 1, 1), (2, 2, 2), (7, 7, 3), (20, 5, 4), (93, 93, 5), (93, 40, 6), (60, 60, 7)] {
            let a = covariance(n, r, seed);
            let whole = symmetric_eigen(a.clone()).0;
            let alone = symmetric_eigenvalues(&a);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&alone), bits(&whole), "n={n}, rank {r}");
        }
        let mut a = covariance(4, 4, 8);
        a[1][1] = f64::INFINITY;
        assert_eq!(symmetric_eigenvalues(&a).len(), 4, "non-finite input falls back as the whole one does");
    }

    #[test]
    fn non_finite_input_falls_back_without_a_panic() {
        let mut a = covariance(5, 5, 9);
        a[2][3] = f64::NAN;
        a[3][2] = f64::NAN;
        let (vals, vecs) = symmetric_eigen(a);
        assert_eq!((vals.len(), vecs.len()), (5, 5));
    }
}
