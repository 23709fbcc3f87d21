//! A plain, serial f64 assembly of the net's internal forces: the readable reference the
//! parallel SIMD backend and (later) the GPU kernels are checked against, and what the
//! linearised analyses in the tests differentiate.

use super::element::{ElementParams, element_forces_dyn};
use super::model::NetModel;

/// Internal force (elastic + Kelvin-Voigt) per slot and total strain energy at (q, v).
pub fn internal_forces(model: &NetModel, q: &[[f64; 3]], v: &[[f64; 3]]) -> (Vec<[f64; 3]>, f64) {
    let mut f = vec![[0.0; 3]; model.n_slots];
    let mut energy = 0.0;
    for e in &model.elements {
        let g = &model.groups[e.group as usize];
        let p = ElementParams {
            l0: e.l0,
            ea: g.ea,
            ei: if g.bending { g.ei } else { 0.0 },
            beta_axial: g.beta_axial,
            beta_bending: g.beta_bending,
            tension_only: if g.tension_only { 1.0 } else { 0.0 },
            material_curvature: g.curvature.flag(),
        };
        let ex = e.slots.map(|s| q[s as usize]);
        let ev = e.slots.map(|s| v[s as usize]);
        let out = element_forces_dyn(&ex, &ev, &p, g.strain, g.bending);
        for (k, &s) in e.slots.iter().enumerate() {
            for c in 0..3 {
                f[s as usize][c] += out.force[k][c];
            }
        }
        energy += out.energy;
    }
    (f, energy)
}
