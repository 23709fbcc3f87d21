//! Envelope (skyline) Cholesky factor of one symmetric positive definite block, and its
//! forward and backward substitutions on 4-wide right-hand sides.
//!
//! Row r of L is stored from its first structurally nonzero column `first[r]` up to the
//! diagonal; Cholesky fill stays inside that envelope, so a profile-reducing order (reverse
//! Cuthill-McKee) keeps the factor narrow for cables and nets. Right-hand sides are padded
//! to four components (x, y, z, unused) so the row updates vectorise.

use super::real::Scalar;

/// A block that is not positive definite: the first row (in solve order) whose pivot
/// came out zero, negative or not finite, and that pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotPositiveDefinite {
    /// Row of the block (local, solve order).
    pub row: usize,
    /// The pivot L_rr^2 found there.
    pub pivot: f64,
}

/// Factor L of one block, rows in solve order.
#[derive(Clone, Debug)]
pub struct Envelope<T> {
    /// First column of each row's envelope.
    first: Vec<u32>,
    /// Start of each row's envelope in `values` (n + 1 entries).
    row_start: Vec<usize>,
    /// Envelope values of L, row by row, diagonal last.
    values: Vec<T>,
    /// 1 / L_rr (multiplying is cheaper than dividing in the per-step solve).
    inv_pivot: Vec<T>,
}

impl<T: Scalar> Envelope<T> {
    /// Factors the n x n block given by its lower-triangle entries `(row, col, value)`
    /// (row >= col, local indices, duplicates summed). Factored in f64 whatever T is.
    /// Returns the factor and the f64 values of L (for building coupled blocks), or the
    /// first row whose pivot is not positive (the block is not positive definite).
    pub fn factor(
        n: usize,
        entries: &[(u32, u32, f64)],
    ) -> Result<(Envelope<T>, EnvelopeF64), NotPositiveDefinite> {
        let mut first: Vec<u32> = (0..n as u32).collect();
        for &(r, c, _) in entries {
            first[r as usize] = first[r as usize].min(c);
        }
        let mut row_start = Vec::with_capacity(n + 1);
        let mut total = 0;
        for (r, &f) in first.iter().enumerate() {
            row_start.push(total);
            total += r - f as usize + 1;
        }
        row_start.push(total);
        let mut l = vec![0.0f64; total];
        for &(r, c, v) in entries {
            l[row_start[r as usize] + (c - first[r as usize]) as usize] += v;
        }
        for r in 0..n {
            let fr = first[r] as usize;
            for c in fr..=r {
                let fc = first[c] as usize;
                let k0 = fr.max(fc);
                let mut s = l[row_start[r] + c - fr];
                for k in k0..c {
                    s -= l[row_start[r] + k - fr] * l[row_start[c] + k - fc];
                }
                if c == r {
                    // `!(s > 0)` also catches a NaN from an overflowing entry.
                    if !(s > 0.0 && s.is_finite()) {
                        return Err(NotPositiveDefinite { row: r, pivot: s });
                    }
                    l[row_start[r] + c - fr] = s.sqrt();
                } else {
                    l[row_start[r] + c - fr] = s / l[row_start[c + 1] - 1];
                }
            }
        }
        let env = Envelope {
            inv_pivot: (0..n)
                .map(|r| T::splat(1.0 / l[row_start[r + 1] - 1]))
                .collect(),
            values: l.iter().map(|&x| T::splat(x)).collect(),
            first: first.clone(),
            row_start: row_start.clone(),
        };
        Ok((
            env,
            EnvelopeF64 {
                first,
                row_start,
                values: l,
            },
        ))
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.first.len()
    }

    /// True for an empty block.
    pub fn is_empty(&self) -> bool {
        self.first.is_empty()
    }

    /// Stored entries.
    pub fn stored(&self) -> usize {
        self.values.len()
    }

    /// Checks the invariants the unchecked substitutions rely on, for a vector `y`.
    fn check(&self, y: &[[T; 4]]) {
        let n = self.first.len();
        assert!(y.len() == n && self.row_start.len() == n + 1);
        assert!(self.values.len() == self.row_start[n] && self.inv_pivot.len() == n);
    }

    /// Row r of the forward substitution L y = b (y[r] holds b_r on entry and y_r on
    /// return); `prev` is y_{r-1} as just computed. The last term of the row, column
    /// r - 1, is taken from `prev` rather than reloaded from memory: the same operation
    /// in the same order, without a store-to-load round trip on the latency chain.
    ///
    /// # Safety
    /// `yp` points at a vector of `len()` rows that passed [`Envelope::check`]; r < len().
    #[inline(always)]
    unsafe fn forward_row(&self, yp: *mut [T; 4], r: usize, prev: [T; 4]) -> [T; 4] {
        // SAFETY: row r's envelope spans columns first[r] ..= r (first[r] <= r < n) and
        // its entries are values[row_start[r] .. row_start[r+1]] with the diagonal last
        // (established in `factor`, re-checked by `check`), so every index is in bounds.
        // Unchecked indexing removes the per-entry bounds checks of this innermost loop,
        // which runs for every slot every substep.
        unsafe {
            let vp = self.values.as_ptr();
            let fr = *self.first.get_unchecked(r) as usize;
            let start = *self.row_start.get_unchecked(r);
            let mut acc = *yp.add(r);
            let m = r - fr;
            if m > 0 {
                for k in 0..m - 1 {
                    let lv = *vp.add(start + k);
                    let yk = &*yp.add(fr + k);
                    for c in 0..4 {
                        acc[c] -= lv * yk[c];
                    }
                }
                let lv = *vp.add(start + m - 1);
                for c in 0..4 {
                    acc[c] -= lv * prev[c];
                }
            }
            let d = *self.inv_pivot.get_unchecked(r);
            let y = acc.map(|x| x * d);
            *yp.add(r) = y;
            y
        }
    }

    /// Row r of the backward substitution L^T x = y (a column sweep): x_r from y_r (or
    /// from `carry`, y_r as the previous row's sweep left it, kept in registers), then
    /// y_k -= L_rk x_r over the row. Returns y_{r-1} after its update when the row reaches
    /// column r - 1 (that update is its last: rows above r were swept earlier).
    ///
    /// # Safety
    /// As [`Envelope::forward_row`].
    #[inline(always)]
    unsafe fn backward_row(
        &self,
        yp: *mut [T; 4],
        r: usize,
        carry: Option<[T; 4]>,
    ) -> Option<[T; 4]> {
        // SAFETY: as in `forward_row`.
        unsafe {
            let vp = self.values.as_ptr();
            let fr = *self.first.get_unchecked(r) as usize;
            let start = *self.row_start.get_unchecked(r);
            let d = *self.inv_pivot.get_unchecked(r);
            let xr = carry.unwrap_or(*yp.add(r)).map(|x| x * d);
            *yp.add(r) = xr;
            let m = r - fr;
            if m == 0 {
                return None;
            }
            for k in 0..m - 1 {
                let lv = *vp.add(start + k);
                let yk = &mut *yp.add(fr + k);
                for c in 0..4 {
                    yk[c] -= lv * xr[c];
                }
            }
            let lv = *vp.add(start + m - 1);
            let mut last = *yp.add(r - 1);
            for c in 0..4 {
                last[c] -= lv * xr[c];
            }
            Some(last)
        }
    }

    /// Forward substitution L y = b, in place.
    pub fn forward(&self, y: &mut [[T; 4]]) {
        self.check(y);
        let yp = y.as_mut_ptr();
        let mut prev = [T::splat(0.0); 4];
        for r in 0..self.first.len() {
            // SAFETY: checked above; r < len.
            prev = unsafe { self.forward_row(yp, r, prev) };
        }
    }

    /// Backward substitution L^T x = y (column sweeps over the rows of L), in place.
    pub fn backward(&self, y: &mut [[T; 4]]) {
        self.check(y);
        let yp = y.as_mut_ptr();
        let mut carry = None;
        for r in (0..self.first.len()).rev() {
            // SAFETY: checked above; r < len.
            carry = unsafe { self.backward_row(yp, r, carry) };
        }
    }

    /// [`Envelope::forward`] of two independent factors, their rows interleaved so that
    /// one thread runs both latency chains at once (each factor's operations and order
    /// unchanged, so the same bits as two separate calls).
    pub fn forward_pair(f: [&Self; 2], y: [&mut [[T; 4]]; 2]) {
        f[0].check(y[0]);
        f[1].check(y[1]);
        let (y0, y1) = (y[0].as_mut_ptr(), y[1].as_mut_ptr());
        let (n0, n1) = (f[0].len(), f[1].len());
        let (mut p0, mut p1) = ([T::splat(0.0); 4], [T::splat(0.0); 4]);
        for r in 0..n0.max(n1) {
            // SAFETY: checked above; each row index is below its factor's length.
            unsafe {
                if r < n0 {
                    p0 = f[0].forward_row(y0, r, p0);
                }
                if r < n1 {
                    p1 = f[1].forward_row(y1, r, p1);
                }
            }
        }
    }

    /// [`Envelope::backward`] of two independent factors, interleaved (same bits).
    pub fn backward_pair(f: [&Self; 2], y: [&mut [[T; 4]]; 2]) {
        f[0].check(y[0]);
        f[1].check(y[1]);
        let (y0, y1) = (y[0].as_mut_ptr(), y[1].as_mut_ptr());
        let (n0, n1) = (f[0].len(), f[1].len());
        let (mut c0, mut c1) = (None, None);
        for k in 0..n0.max(n1) {
            // SAFETY: checked above; each row index is below its factor's length.
            unsafe {
                if k < n0 {
                    c0 = f[0].backward_row(y0, n0 - 1 - k, c0);
                }
                if k < n1 {
                    c1 = f[1].backward_row(y1, n1 - 1 - k, c1);
                }
            }
        }
    }
}

/// The f64 factor as computed (setup only: coupling rows are solved against it).
#[derive(Clone, Debug)]
pub struct EnvelopeF64 {
    first: Vec<u32>,
    row_start: Vec<usize>,
    values: Vec<f64>,
}

impl EnvelopeF64 {
    /// Solves L z = m for a sparse right-hand side given as (row, value) pairs; returns
    /// the first nonzero row and z from there to the end (fill of a forward solve runs to
    /// the last row of a connected envelope).
    pub fn forward_sparse(&self, m: &[(u32, f64)]) -> (usize, Vec<f64>) {
        let n = self.first.len();
        let Some(c0) = m.iter().map(|&(r, _)| r as usize).min() else {
            return (n, Vec::new());
        };
        let mut z = vec![0.0f64; n - c0];
        for &(r, v) in m {
            z[r as usize - c0] += v;
        }
        for r in c0..n {
            let fr = self.first[r] as usize;
            let mut s = z[r - c0];
            for k in fr.max(c0)..r {
                s -= self.values[self.row_start[r] + k - fr] * z[k - c0];
            }
            z[r - c0] = s / self.values[self.row_start[r + 1] - 1];
        }
        (c0, z)
    }
}
