//! The Newton matrix behind one interface: the envelope factorization (profile.rs) for a
//! cable or a thin strip, the general sparse one (sparse.rs) for a wide net, chosen once
//! from the envelope the pattern would have.

use super::profile::{ProfileMatrix, SingularPivot};
use super::sparse::SparseMatrix;

/// Average stored entries per row of the envelope above which the general sparse
/// factorization is used: an envelope factorization costs ~n b^2 for an average band b,
/// the sparse one ~fill^1.5 with an ordering that keeps the fill of a net near n log n.
/// At b = 64 DOFs (~21 slots) an envelope LU of a 10 000-DOF matrix is ~4e7 flops, a few
/// tens of milliseconds; a cable's band is ~12-24 (pendulum: envelope chosen), a 2D net's
/// grows with its width (jiang2020: ~1000, sparse chosen).
pub const PROFILE_MAX_BAND: usize = 64;

/// What the assembly writes into: a matrix with a fixed pattern.
pub trait MatrixTarget {
    /// Clears the values, keeps the pattern.
    fn zero(&mut self);
    /// Adds v to entry (i, j) of the pattern.
    fn add(&mut self, i: usize, j: usize, v: f64);
}

impl MatrixTarget for ProfileMatrix {
    fn zero(&mut self) {
        ProfileMatrix::zero(self)
    }
    #[inline]
    fn add(&mut self, i: usize, j: usize, v: f64) {
        ProfileMatrix::add(self, i, j, v)
    }
}

impl MatrixTarget for SparseMatrix {
    fn zero(&mut self) {
        SparseMatrix::zero(self)
    }
    #[inline]
    fn add(&mut self, i: usize, j: usize, v: f64) {
        SparseMatrix::add(self, i, j, v)
    }
}

/// The Newton matrix: envelope or general sparse. Its pattern comes from
/// `System::pattern`: one entry per DOF row and 3x3 slot block.
pub enum NewtonMatrix {
    /// Envelope L D L^T / L U after reverse Cuthill-McKee.
    Profile(ProfileMatrix),
    /// faer sparse L L^T / L U.
    Sparse(Box<SparseMatrix>),
}

impl NewtonMatrix {
    /// The pattern's envelope when its average band is at most [`PROFILE_MAX_BAND`],
    /// else the general sparse matrix.
    pub fn new(n: usize, nonzeros: Vec<(usize, usize)>, symmetric: bool) -> NewtonMatrix {
        let profile = ProfileMatrix::new(n, nonzeros.iter().copied(), symmetric);
        if profile.envelope_len() <= PROFILE_MAX_BAND * n.max(1) {
            NewtonMatrix::Profile(profile)
        } else {
            drop(profile);
            // The system lists one entry per row and 3x3 block (the envelope needs only
            // the first column of each): the sparse pattern takes the whole block.
            let blocks = nonzeros
                .into_iter()
                .flat_map(|(i, j)| (0..3).map(move |c| (i, 3 * (j / 3) + c)))
                .filter(|&(_, j)| j < n);
            NewtonMatrix::Sparse(Box::new(SparseMatrix::new(n, blocks, symmetric)))
        }
    }
    /// Order n.
    pub fn n(&self) -> usize {
        match self {
            NewtonMatrix::Profile(m) => m.n(),
            NewtonMatrix::Sparse(m) => m.n(),
        }
    }
    /// Stored entries: the envelope per triangle, or the sparse pattern's nonzeros.
    pub fn stored(&self) -> usize {
        match self {
            NewtonMatrix::Profile(m) => m.envelope_len(),
            NewtonMatrix::Sparse(m) => m.nonzeros(),
        }
    }
    /// Whether the symmetric factorization is used (tried first, for sparse).
    pub fn is_symmetric(&self) -> bool {
        match self {
            NewtonMatrix::Profile(m) => m.is_symmetric(),
            NewtonMatrix::Sparse(m) => m.is_symmetric(),
        }
    }
    /// "envelope LDL^T" etc., for the backend description.
    pub fn kind(&self) -> &'static str {
        match (self, self.is_symmetric()) {
            (NewtonMatrix::Profile(_), true) => "envelope LDL^T",
            (NewtonMatrix::Profile(_), false) => "envelope LU",
            (NewtonMatrix::Sparse(_), true) => "sparse LL^T (faer)",
            (NewtonMatrix::Sparse(_), false) => "sparse LU (faer)",
        }
    }
    /// Factors in place.
    pub fn factor(&mut self) -> Result<(), SingularPivot> {
        match self {
            NewtonMatrix::Profile(m) => m.factor(),
            NewtonMatrix::Sparse(m) => m.factor(),
        }
    }
    /// Solves A x = b in place.
    pub fn solve(&self, b: &mut [f64]) {
        match self {
            NewtonMatrix::Profile(m) => m.solve(b),
            NewtonMatrix::Sparse(m) => m.solve(b),
        }
    }
}

impl MatrixTarget for NewtonMatrix {
    fn zero(&mut self) {
        match self {
            NewtonMatrix::Profile(m) => m.zero(),
            NewtonMatrix::Sparse(m) => m.zero(),
        }
    }
    #[inline]
    fn add(&mut self, i: usize, j: usize, v: f64) {
        match self {
            NewtonMatrix::Profile(m) => m.add(i, j, v),
            NewtonMatrix::Sparse(m) => m.add(i, j, v),
        }
    }
}
