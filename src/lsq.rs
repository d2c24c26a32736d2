//! Small least-squares problems, solved through their normal equations: the circle and
//! ellipse fits of the detector and the dual-fisheye alignment's Gauss-Newton steps.

/// Least squares through the normal equations for `N` unknowns; the solution and the inverse
/// of the normal matrix (the covariance up to the residual variance), `None` when singular.
pub fn least_squares<const N: usize>(rows: &[[f64; N]], rhs: &[f64]) -> Option<([f64; N], [[f64; N]; N])> {
    let mut a = [[0f64; N]; N];
    let mut b = [0f64; N];
    for (r, &y) in rows.iter().zip(rhs) {
        for i in 0..N {
            for j in 0..N {
                a[i][j] += r[i] * r[j];
            }
            b[i] += r[i] * y;
        }
    }
    solve(a, b)
}

/// Solves `a x = b` for `N` unknowns by Gauss-Jordan elimination with partial pivoting; the
/// solution and the inverse of `a`, `None` when `a` is singular.
pub fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<([f64; N], [[f64; N]; N])> {
    // Gauss-Jordan with partial pivoting on [a | I].
    let mut inv = [[0f64; N]; N];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let scale = a.iter().flatten().fold(0f64, |m, v| m.max(v.abs()));
    for col in 0..N {
        let p = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(col, p);
        inv.swap(col, p);
        b.swap(col, p);
        let d = a[col][col];
        for j in 0..N {
            a[col][j] /= d;
            inv[col][j] /= d;
        }
        b[col] /= d;
        for i in 0..N {
            if i != col {
                let k = a[i][col];
                for j in 0..N {
                    a[i][j] -= k * a[col][j];
                    inv[i][j] -= k * inv[col][j];
                }
                b[i] -= k * b[col];
            }
        }
    }
    Some((b, inv))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::needless_range_loop)] // a matrix product, written as one
    fn solves() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let (x, inv) = solve(a, [1.0, 2.0, 3.0]).unwrap();
        for (row, b) in a.iter().zip([1.0, 2.0, 3.0]) {
            assert!((row[0] * x[0] + row[1] * x[1] + row[2] * x[2] - b).abs() < 1e-12);
        }
        for i in 0..3 {
            for j in 0..3 {
                let v: f64 = (0..3).map(|k| a[i][k] * inv[k][j]).sum();
                assert!((v - f64::from(u8::from(i == j))).abs() < 1e-12);
            }
        }
        assert!(solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 2.0]).is_none());
    }
}
