//! A sparse profile (envelope) factorization with the pattern analysed once.
//!
//! The Newton matrix of the net has one 3x3 block per pair of slots that share an element,
//! the mass matrix's pattern times the three components. After a reverse Cuthill-McKee
//! ordering of the slots (the mass solver's, `net::mass::rcm_order`) the envelope of a
//! cable or a net is narrow, fill stays inside it, and factoring costs n b^2 for a
//! bandwidth b of a few dozen DOFs; no pivoting is needed because the matrix is the mass
//! matrix (SPD) plus h^2-scaled stiffness. The symmetric case (no Kelvin-Voigt damping)
//! is factored L D L^T and stores the lower envelope only; Kelvin-Voigt damping makes the
//! tangent unsymmetric (the damping force depends on q through the strain direction), and
//! then L U runs on the same symmetric envelope.
//!
//! Why not faer: the envelope is the natural structure here (it is what the mass solver
//! already uses), the factor is ~150 lines, and it adds no crate to a from-scratch CI
//! build on two cores.

/// A square matrix stored on a symmetric envelope: row i of the lower triangle and column
/// i of the upper triangle both span columns / rows `first[i]..i`.
#[derive(Clone, Debug)]
pub struct ProfileMatrix {
    first: Vec<usize>,
    start: Vec<usize>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    diag: Vec<f64>,
    symmetric: bool,
    factored: bool,
}

/// A pivot that vanished or stopped being finite while factoring.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularPivot {
    /// Row of the pivot.
    pub row: usize,
    /// Its value.
    pub value: f64,
}

impl ProfileMatrix {
    /// The envelope of an n x n matrix whose nonzeros (i, j) are listed (either triangle;
    /// the diagonal is always stored).
    pub fn new(
        n: usize,
        nonzeros: impl IntoIterator<Item = (usize, usize)>,
        symmetric: bool,
    ) -> Self {
        let mut first: Vec<usize> = (0..n).collect();
        for (i, j) in nonzeros {
            let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
            first[hi] = first[hi].min(lo);
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut len = 0;
        for i in 0..n {
            start.push(len);
            len += i - first[i];
        }
        start.push(len);
        ProfileMatrix {
            first,
            start,
            lower: vec![0.0; len],
            upper: if symmetric {
                Vec::new()
            } else {
                vec![0.0; len]
            },
            diag: vec![0.0; n],
            symmetric,
            factored: false,
        }
    }

    /// Order n.
    pub fn n(&self) -> usize {
        self.diag.len()
    }

    /// Stored off-diagonal entries per triangle (the factor's size, fill included).
    pub fn envelope_len(&self) -> usize {
        self.lower.len()
    }

    /// Whether it stores (and factors) the symmetric case.
    pub fn is_symmetric(&self) -> bool {
        self.symmetric
    }

    /// Clears the values (keeps the pattern).
    pub fn zero(&mut self) {
        self.lower.iter_mut().for_each(|x| *x = 0.0);
        self.upper.iter_mut().for_each(|x| *x = 0.0);
        self.diag.iter_mut().for_each(|x| *x = 0.0);
        self.factored = false;
    }

    /// Adds v to entry (i, j), which must lie in the envelope. In the symmetric case the
    /// upper triangle is implied by the lower one and upper entries are ignored, so a
    /// caller adds the full symmetric matrix unchanged.
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        use std::cmp::Ordering::*;
        match i.cmp(&j) {
            Equal => self.diag[i] += v,
            Greater => {
                debug_assert!(j >= self.first[i], "({i}, {j}) outside the envelope");
                self.lower[self.start[i] + j - self.first[i]] += v;
            }
            Less => {
                if !self.symmetric {
                    debug_assert!(i >= self.first[j], "({i}, {j}) outside the envelope");
                    self.upper[self.start[j] + i - self.first[j]] += v;
                }
            }
        }
    }

    /// Factors in place: L D L^T (symmetric) or L U (L unit lower, U with the diagonal).
    pub fn factor(&mut self) -> Result<(), SingularPivot> {
        let n = self.n();
        for i in 0..n {
            let fi = self.first[i];
            let si = self.start[i];
            for j in fi..i {
                let fj = self.first[j];
                let sj = self.start[j];
                let k0 = fi.max(fj);
                // Row i of L (as L_ik D_k while row i is built, symmetric case) against
                // row j of L (symmetric) or column j of U.
                let (row_i, col_j) = (&self.lower[si + k0 - fi..si + j - fi], k0 - fj);
                if self.symmetric {
                    let row_j = &self.lower[sj + col_j..sj + j - fj];
                    let s: f64 = row_i.iter().zip(row_j).map(|(a, b)| a * b).sum();
                    self.lower[si + j - fi] -= s;
                } else {
                    let col_uj = &self.upper[sj + col_j..sj + j - fj];
                    let s: f64 = row_i.iter().zip(col_uj).map(|(a, b)| a * b).sum();
                    let l = (self.lower[si + j - fi] - s) / self.diag[j];
                    self.lower[si + j - fi] = l;
                    let row_lj = &self.lower[sj + col_j..sj + j - fj];
                    let col_ui = &self.upper[si + k0 - fi..si + j - fi];
                    let s: f64 = row_lj.iter().zip(col_ui).map(|(a, b)| a * b).sum();
                    self.upper[si + j - fi] -= s;
                }
            }
            if self.symmetric {
                // Row i holds w_j = L_ij D_j: divide by D_j and reduce the pivot.
                let mut d = self.diag[i];
                for j in fi..i {
                    let w = self.lower[si + j - fi];
                    let l = w / self.diag[j];
                    d -= w * l;
                    self.lower[si + j - fi] = l;
                }
                self.diag[i] = d;
            } else {
                let row = &self.lower[si..si + i - fi];
                let col = &self.upper[si..si + i - fi];
                let s: f64 = row.iter().zip(col).map(|(a, b)| a * b).sum();
                self.diag[i] -= s;
            }
            let d = self.diag[i];
            if !(d.is_finite() && d != 0.0) {
                return Err(SingularPivot { row: i, value: d });
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solves A x = b in place with the factors.
    pub fn solve(&self, b: &mut [f64]) {
        debug_assert!(self.factored, "solve before factor");
        let n = self.n();
        // L y = b.
        for i in 0..n {
            let (fi, si) = (self.first[i], self.start[i]);
            let row = &self.lower[si..si + i - fi];
            let s: f64 = row.iter().zip(&b[fi..i]).map(|(a, x)| a * x).sum();
            b[i] -= s;
        }
        if self.symmetric {
            for i in 0..n {
                b[i] /= self.diag[i];
            }
        }
        // L^T x = y (symmetric) or U x = y: column-oriented back substitution.
        let col_vals = if self.symmetric {
            &self.lower
        } else {
            &self.upper
        };
        for i in (0..n).rev() {
            if !self.symmetric {
                b[i] /= self.diag[i];
            }
            let (fi, si) = (self.first[i], self.start[i]);
            let xi = b[i];
            for (k, u) in col_vals[si..si + i - fi].iter().enumerate() {
                b[fi + k] -= u * xi;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A x = b for a small banded matrix, symmetric and unsymmetric, against a dense
    /// product: the solve must return x to rounding (the matrices are well conditioned).
    #[test]
    fn solves_banded_systems_exactly() {
        let n = 9;
        let entry = |i: usize, j: usize, sym: bool| -> f64 {
            let d = i.abs_diff(j);
            if i == j {
                6.0 + i as f64 * 0.1
            } else if d <= 2 && !(i + j).is_multiple_of(3) {
                let base = 1.0 / (1.0 + d as f64);
                if sym || i > j { base } else { 0.5 * base + 0.1 }
            } else {
                0.0
            }
        };
        for sym in [true, false] {
            let nz: Vec<(usize, usize)> = (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .filter(|&(i, j)| entry(i, j, sym) != 0.0)
                .collect();
            let mut m = ProfileMatrix::new(n, nz.iter().copied(), sym);
            for &(i, j) in &nz {
                m.add(i, j, entry(i, j, sym));
            }
            m.factor().unwrap();
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.2).collect();
            let mut b: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| entry(i, j, sym) * x[j]).sum())
                .collect();
            m.solve(&mut b);
            for i in 0..n {
                assert!(
                    (b[i] - x[i]).abs() < 1e-13,
                    "sym {sym} row {i}: {} vs {}",
                    b[i],
                    x[i]
                );
            }
        }
    }
}
