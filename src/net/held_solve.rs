//! Held single components (partial clamps, net::pins::HeldComponent) in the explicit
//! mass solve, enforced exactly by a constraint force on their rows.
//!
//! The mass solver eliminates whole fixed slots only (its factor is one scalar matrix
//! shared by x, y and z). A slot held in some components stays free in the factor, and the
//! held components get the reaction lambda that makes the solve return their target
//! accelerations: with z_s = M_ff^-1 e_s (the column of the inverse at slot s, the same
//! for every component), the acceleration a = M_ff^-1 (f + G^T lambda) meets
//! G a = a* when, for each component c separately,
//!
//!   S_c lambda_c = a*_c - G_c M_ff^-1 f,   (S_c)_kl = z_{s_l}[s_k],   (G_c M_ff^-1 f)_k = z_{s_k} . f_c,
//!
//! the KKT system of the constrained problem. Its solution for the free components is
//! that of eliminating the held ones from M (the same linear system, solved through its
//! Schur complement), which is why the eliminated-pin solve stays as it is; the dot
//! products z . f are formed before the solve, so the solve runs once per step as before.
//! Cost per step: one pass over the slots per held slot (partial clamps are few); memory:
//! one column of n_slots values per held slot.

use super::mass::MassSolver;
use super::model::NetModel;
use super::real::Scalar;

/// The columns and Schur complements of a model's held components.
#[derive(Clone, Debug)]
pub struct HeldSolve<T> {
    /// (slot, component, column index) per held component, model order.
    held: Vec<(u32, usize, usize)>,
    /// z_s = M_ff^-1 e_s per distinct held slot.
    columns: Vec<Vec<T>>,
    /// Per component c: the indices into `held` with that component and S_c^-1 (dense,
    /// row-major).
    blocks: [(Vec<usize>, Vec<f64>); 3],
}

impl<T: Scalar> HeldSolve<T> {
    /// Forms the columns and inverts the Schur complements (setup, once).
    pub fn new(model: &NetModel, mass: &MassSolver<T>) -> HeldSolve<T> {
        let n = model.n_slots;
        let mut slots: Vec<u32> = Vec::new();
        let mut held = Vec::with_capacity(model.held.len());
        for h in &model.held {
            let col = match slots.iter().position(|&s| s == h.slot) {
                Some(k) => k,
                None => {
                    slots.push(h.slot);
                    slots.len() - 1
                }
            };
            held.push((h.slot, h.comp, col));
        }
        let columns: Vec<Vec<T>> = slots
            .iter()
            .map(|&s| {
                let mut rhs = vec![[T::splat(0.0); 3]; n];
                rhs[s as usize] = [T::splat(1.0); 3];
                let mut out = vec![[T::splat(0.0); 3]; n];
                mass.solve(&rhs, &mut out);
                out.iter().map(|x| x[0]).collect()
            })
            .collect();
        let blocks = std::array::from_fn(|c| {
            let ks: Vec<usize> = (0..held.len()).filter(|&k| held[k].1 == c).collect();
            let m = ks.len();
            let mut s = vec![0.0; m * m];
            for (i, &k) in ks.iter().enumerate() {
                for (j, &l) in ks.iter().enumerate() {
                    s[i * m + j] = columns[held[l].2][held[k].0 as usize].to_f64();
                }
            }
            (ks, invert(m, s))
        });
        HeldSolve {
            held,
            columns,
            blocks,
        }
    }

    /// Whether the model holds no single component (the correction is skipped).
    pub fn is_empty(&self) -> bool {
        self.held.is_empty()
    }

    /// Adds the constraint force to `f` (the right-hand side of the free rows, after the
    /// fixed pins' coupling) so that the mass solve returns `target(k)` as the
    /// acceleration of held component k (model order).
    pub fn apply(&self, f: &mut [[T; 3]], target: impl Fn(usize) -> f64) {
        for (ks, inv) in &self.blocks {
            let m = ks.len();
            if m == 0 {
                continue;
            }
            let gap: Vec<f64> = ks
                .iter()
                .map(|&k| {
                    let (_, c, col) = self.held[k];
                    let free = self.columns[col]
                        .iter()
                        .zip(f.iter())
                        .fold(0.0, |acc, (z, fs)| acc + z.to_f64() * fs[c].to_f64());
                    target(k) - free
                })
                .collect();
            for (i, &k) in ks.iter().enumerate() {
                let lambda: f64 = (0..m).map(|j| inv[i * m + j] * gap[j]).sum();
                let (slot, c, _) = self.held[k];
                f[slot as usize][c] += T::splat(lambda);
            }
        }
    }
}

/// Inverse of a small symmetric positive definite matrix (Gauss-Jordan, partial pivoting).
fn invert(m: usize, mut a: Vec<f64>) -> Vec<f64> {
    let mut inv: Vec<f64> = (0..m * m)
        .map(|k| if k / m == k % m { 1.0 } else { 0.0 })
        .collect();
    for col in 0..m {
        let piv = (col..m)
            .max_by(|&i, &j| a[i * m + col].abs().total_cmp(&a[j * m + col].abs()))
            .expect("non-empty");
        for k in 0..m {
            a.swap(col * m + k, piv * m + k);
            inv.swap(col * m + k, piv * m + k);
        }
        let d = a[col * m + col];
        for k in 0..m {
            a[col * m + k] /= d;
            inv[col * m + k] /= d;
        }
        for r in (0..m).filter(|&r| r != col) {
            let factor = a[r * m + col];
            for k in 0..m {
                a[r * m + k] -= factor * a[col * m + k];
                inv[r * m + k] -= factor * inv[col * m + k];
            }
        }
    }
    inv
}

#[cfg(test)]
mod tests {
    #[test]
    fn invert_gives_the_inverse() {
        let a = vec![4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let inv = super::invert(3, a.clone());
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| a[i * 3 + k] * inv[k * 3 + j]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((p - want).abs() < 1e-14, "({i},{j}) {p}");
            }
        }
    }
}
