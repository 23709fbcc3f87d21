//! The Newton matrix of a wide net: a general sparse factorization (faer 0.24, fill-reducing
//! ordering, symbolic analysis done once and reused by every numeric factorization).
//!
//! Why a second factorization beside the envelope (profile.rs): the envelope after a
//! reverse Cuthill-McKee ordering is the right structure for a cable or a thin strip
//! (its band stays a few dozen DOFs), but a two-dimensional net's band grows with its
//! width: jiang2020 (1609 elements, 11 172 DOFs) has an envelope of ~1e7 entries and one
//! LU on it took seconds, which is what made the fold on the implicit net "not finish".
//! faer's sparse Cholesky / LU with an AMD-type ordering keeps the fill near n log n on a
//! net. The symmetric case (no Kelvin-Voigt damping) is factored L L^T and falls back to
//! L U when the matrix is not positive definite (compressed bending elements can make
//! the stiffness indefinite); the unsymmetric case is L U with partial pivoting. Both are
//! deterministic (sequential faer), so a resumed run rebuilds the same factor.

use super::profile::SingularPivot;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{SparseColMat, Triplet};
use faer::{MatMut, Side};

enum Factor {
    None,
    Llt(Llt<usize, f64>),
    Lu(Box<Lu<usize, f64>>),
}

/// A square sparse matrix with a fixed pattern (both triangles stored) and its factor.
pub struct SparseMatrix {
    mat: SparseColMat<usize, f64>,
    symmetric: bool,
    sym_llt: Option<SymbolicLlt<usize>>,
    sym_lu: Option<SymbolicLu<usize>>,
    factor: Factor,
}

impl SparseMatrix {
    /// The pattern of the n x n matrix whose nonzeros (i, j) are listed (either triangle;
    /// mirrored, the diagonal always stored); `symmetric`: the values will be symmetric.
    pub fn new(
        n: usize,
        nonzeros: impl IntoIterator<Item = (usize, usize)>,
        symmetric: bool,
    ) -> SparseMatrix {
        let mut t: Vec<Triplet<usize, usize, f64>> =
            (0..n).map(|i| Triplet::new(i, i, 0.0)).collect();
        for (i, j) in nonzeros {
            t.push(Triplet::new(i, j, 0.0));
            t.push(Triplet::new(j, i, 0.0));
        }
        // A pattern built from valid indices cannot fail to assemble except for memory.
        let mat = SparseColMat::try_new_from_triplets(n, n, &t)
            .unwrap_or_else(|e| panic!("sparse Newton pattern ({n} DOFs): {e:?}"));
        SparseMatrix {
            mat,
            symmetric,
            sym_llt: None,
            sym_lu: None,
            factor: Factor::None,
        }
    }

    /// Order n.
    pub fn n(&self) -> usize {
        self.mat.nrows()
    }

    /// Stored entries of the matrix (both triangles).
    pub fn nonzeros(&self) -> usize {
        self.mat.val().len()
    }

    /// Whether the values are symmetric (L L^T tried first).
    pub fn is_symmetric(&self) -> bool {
        self.symmetric
    }

    /// Clears the values (keeps the pattern) and drops the factor.
    pub fn zero(&mut self) {
        self.mat.val_mut().iter_mut().for_each(|x| *x = 0.0);
        self.factor = Factor::None;
    }

    /// Adds v to entry (i, j), which must be in the pattern (a pattern built from the
    /// system's element blocks contains every entry the assembly adds).
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let start = self.mat.symbolic().col_ptr()[j];
        let rows = self.mat.symbolic().row_idx_of_col_raw(j);
        let k = rows
            .binary_search(&i)
            .unwrap_or_else(|_| panic!("({i}, {j}) outside the sparse Newton pattern"));
        self.mat.val_mut()[start + k] += v;
    }

    /// Factors the current values: L L^T (symmetric, positive definite), else L U.
    pub fn factor(&mut self) -> Result<(), SingularPivot> {
        self.factor = Factor::None;
        let fail = || SingularPivot {
            row: 0,
            value: f64::NAN,
        };
        if self.symmetric {
            if self.sym_llt.is_none() {
                self.sym_llt = SymbolicLlt::try_new(self.mat.symbolic(), Side::Lower).ok();
            }
            if let Some(s) = &self.sym_llt
                && let Ok(f) = Llt::try_new_with_symbolic(s.clone(), self.mat.as_ref(), Side::Lower)
            {
                self.factor = Factor::Llt(f);
                return Ok(());
            }
        }
        if self.sym_lu.is_none() {
            self.sym_lu = Some(SymbolicLu::try_new(self.mat.symbolic()).map_err(|_| fail())?);
        }
        let s = self.sym_lu.clone().ok_or_else(fail)?;
        let f = Lu::try_new_with_symbolic(s, self.mat.as_ref()).map_err(|_| fail())?;
        self.factor = Factor::Lu(Box::new(f));
        Ok(())
    }

    /// Solves A x = b in place with the factor (b unchanged if there is none).
    pub fn solve(&self, b: &mut [f64]) {
        let n = b.len();
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        match &self.factor {
            Factor::Llt(f) => f.solve_in_place(rhs),
            Factor::Lu(f) => f.solve_in_place(rhs),
            Factor::None => debug_assert!(false, "solve before factor"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A x = b for a small sparse matrix, symmetric positive definite, symmetric
    /// indefinite (the L U fallback) and unsymmetric, against a dense product: the solve
    /// returns x to rounding (well-conditioned matrices).
    #[test]
    fn solves_sparse_systems_exactly() {
        let n = 9;
        let entry = |i: usize, j: usize, case: usize| -> f64 {
            let d = i.abs_diff(j);
            if i == j {
                if case == 1 && i == 4 {
                    -6.0
                } else {
                    6.0 + i as f64 * 0.1
                }
            } else if d <= 3 && !(i + j).is_multiple_of(3) {
                let base = 1.0 / (1.0 + d as f64);
                if case < 2 || i > j {
                    base
                } else {
                    0.5 * base + 0.1
                }
            } else {
                0.0
            }
        };
        for case in 0..3 {
            let nz: Vec<(usize, usize)> = (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .filter(|&(i, j)| i >= j && entry(i, j, case) != 0.0)
                .collect();
            let mut m = SparseMatrix::new(n, nz.iter().copied(), case < 2);
            for i in 0..n {
                for j in 0..n {
                    if entry(i, j, case) != 0.0 {
                        m.add(i, j, entry(i, j, case));
                    }
                }
            }
            m.factor().unwrap();
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.2).collect();
            let mut b: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| entry(i, j, case) * x[j]).sum())
                .collect();
            m.solve(&mut b);
            for i in 0..n {
                assert!(
                    (b[i] - x[i]).abs() < 1e-12,
                    "case {case} row {i}: {} vs {}",
                    b[i],
                    x[i]
                );
            }
        }
    }
}
