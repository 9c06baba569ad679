//! LU factorisation with partial pivoting of the small dense matrices of one cell's system
//! (a handful to a few dozen states): no allocation per solve, the same operations in the
//! same order for every cell.

#[derive(Debug, Clone, Default)]
pub struct Lu {
    n: usize,
    /// Row-major, L below the diagonal (unit diagonal implied) and U on and above it.
    a: Vec<f64>,
    pivot: Vec<usize>,
}

/// The matrix has no LU factorisation with pivoting (a zero or non-finite pivot).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Singular;

impl Lu {
    /// Factors the n x n matrix whose entry (i, j) is `entry(i, j)`.
    pub fn factor(
        &mut self,
        n: usize,
        entry: impl Fn(usize, usize) -> f64,
    ) -> Result<(), Singular> {
        self.n = n;
        self.a.clear();
        for i in 0..n {
            for j in 0..n {
                self.a.push(entry(i, j));
            }
        }
        self.pivot.clear();
        let a = &mut self.a;
        for col in 0..n {
            let (mut best, mut big) = (col, a[col * n + col].abs());
            for r in col + 1..n {
                let v = a[r * n + col].abs();
                if v > big {
                    (best, big) = (r, v);
                }
            }
            if !(big > 0.0 && big.is_finite()) {
                return Err(Singular);
            }
            self.pivot.push(best);
            if best != col {
                for j in 0..n {
                    a.swap(col * n + j, best * n + j);
                }
            }
            let d = a[col * n + col];
            for r in col + 1..n {
                let l = a[r * n + col] / d;
                a[r * n + col] = l;
                if l != 0.0 {
                    for j in col + 1..n {
                        a[r * n + j] -= l * a[col * n + j];
                    }
                }
            }
        }
        Ok(())
    }

    /// Solves A x = b in place.
    pub fn solve(&self, b: &mut [f64]) {
        let (n, a) = (self.n, &self.a);
        for (col, &p) in self.pivot.iter().enumerate() {
            b.swap(col, p);
        }
        for i in 0..n {
            let mut s = b[i];
            for j in 0..i {
                s -= a[i * n + j] * b[j];
            }
            b[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for j in i + 1..n {
                s -= a[i * n + j] * b[j];
            }
            b[i] = s / a[i * n + i];
        }
    }
}
