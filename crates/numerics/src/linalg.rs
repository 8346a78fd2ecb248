//! Dense linear solves of small systems on the stack (at most `CAP` unknowns, a compile-time
//! capacity chosen by the caller).
//!
//! Written by hand rather than taken from nalgebra: the size of the system changes with the mode
//! (2 to 6 unknowns) at run time, the solve sits in the right-hand side that the integrator calls
//! millions of times per simulated second, and it must not touch the heap. nalgebra's
//! stack-allocated matrices have a compile-time size (padding every system to 6×6 costs several
//! times the work of the 2×2 of the basic model), and its dynamic ones allocate.

/// A square system `a x = b` of size `n` ≤ `CAP` on the stack.
#[derive(Clone, Copy, Debug)]
pub struct System<const CAP: usize> {
    /// Size in use
    pub n: usize,
    /// Matrix, row-major; only the leading `n × n` block is used
    pub a: [[f64; CAP]; CAP],
    /// Right-hand side; the solution after `solve`
    pub b: [f64; CAP],
}

impl<const CAP: usize> System<CAP> {
    /// A zero system of size `n`.
    pub fn new(n: usize) -> System<CAP> {
        System {
            n,
            a: [[0.0; CAP]; CAP],
            b: [0.0; CAP],
        }
    }

    /// Solves in place by Gaussian elimination with partial pivoting; `b` becomes the solution.
    /// Returns the determinant (0.0 when the matrix is singular, in which case `b` is unusable).
    pub fn solve(&mut self) -> f64 {
        let n = self.n;
        let mut det = 1.0;
        for col in 0..n {
            let mut piv = col;
            let mut best = self.a[col][col].abs();
            for r in col + 1..n {
                let v = self.a[r][col].abs();
                if v > best {
                    best = v;
                    piv = r;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return 0.0;
            }
            if piv != col {
                self.a.swap(piv, col);
                self.b.swap(piv, col);
                det = -det;
            }
            let p = self.a[col][col];
            det *= p;
            for r in col + 1..n {
                let f = self.a[r][col] / p;
                if f != 0.0 {
                    for c in col + 1..n {
                        self.a[r][c] -= f * self.a[col][c];
                    }
                    self.b[r] -= f * self.b[col];
                }
            }
        }
        for r in (0..n).rev() {
            let mut s = self.b[r];
            for c in r + 1..n {
                s -= self.a[r][c] * self.b[c];
            }
            self.b[r] = s / self.a[r][r];
        }
        det
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_permuted_system_and_its_determinant() {
        // [[0, 2, 1], [1, 1, 0], [3, 0, 1]] x = [5, 3, 6] needs a row swap (a zero pivot) and
        // has, by hand (x1 = 3 − x0, x2 = 6 − 3 x0, so 12 − 5 x0 = 5), x = (1.4, 1.6, 1.8) and
        // determinant −5; checked by substitution as well.
        let m = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]];
        let rhs = [5.0, 3.0, 6.0];
        let mut s = System::<6>::new(3);
        for i in 0..3 {
            s.a[i][..3].copy_from_slice(&m[i]);
            s.b[i] = rhs[i];
        }
        let det = s.solve();
        // det by cofactor expansion along the first row
        let cof = 0.0 * (1.0 * 1.0 - 0.0 * 0.0) - 2.0 * (1.0 * 1.0 - 0.0 * 3.0) + 1.0 * (0.0 - 3.0);
        assert!((det - cof).abs() < 1e-14);
        assert!((det + 5.0).abs() < 1e-14);
        for (x, want) in s.b[..3].iter().zip([1.4, 1.6, 1.8]) {
            assert!((x - want).abs() < 1e-14, "{x} against {want}");
        }
        for i in 0..3 {
            let lhs: f64 = (0..3).map(|j| m[i][j] * s.b[j]).sum();
            assert!((lhs - rhs[i]).abs() < 1e-13);
        }
    }

    #[test]
    fn singular_matrix_gives_zero_determinant() {
        let mut s = System::<6>::new(2);
        s.a[0][0] = 1.0;
        s.a[0][1] = 2.0;
        s.a[1][0] = 2.0;
        s.a[1][1] = 4.0;
        assert_eq!(s.solve(), 0.0);
    }
}
