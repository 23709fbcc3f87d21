//! Refinement study: the first bending frequency of a cantilever from the linearised
//! model (stiffness by central differences of the real internal force, the real consistent
//! mass), for 2, 4, 8 and 16 elements. Cubic Hermite elements on a fourth-order (beam)
//! operator give eigenvalue errors O(h^{2(p+1-m)}) = O(h^4) (p = 3, m = 2): halving h must
//! divide the error by about 16. One element is pre-asymptotic (observed order 3.3 from 1
//! to 2), so the study starts at 2 and requires an observed order of at least 3.7.

use super::common::*;
use hoopsim::net::assembly::internal_forces;
use hoopsim::net::mass::assemble;
use nalgebra::{DMatrix, SymmetricEigen};

fn first_frequency(elements: usize) -> f64 {
    let text =
        scenario_text("cantilever.toml").replace("elements = 8", &format!("elements = {elements}"));
    let prep = prepare(&text);
    let model = &prep.model;
    let fixed = model.fixed_mask();
    let dofs: Vec<(usize, usize)> = (0..model.n_slots)
        .filter(|&s| !fixed[s])
        .flat_map(|s| (0..3).map(move |c| (s, c)))
        .collect();
    let n = dofs.len();
    let zero_v = vec![[0.0; 3]; model.n_slots];
    let h = 1e-6;
    let mut k = DMatrix::<f64>::zeros(n, n);
    for (j, &(s, c)) in dofs.iter().enumerate() {
        let (mut qp, mut qm) = (model.q0.clone(), model.q0.clone());
        qp[s][c] += h;
        qm[s][c] -= h;
        let (fp, _) = internal_forces(model, &qp, &zero_v);
        let (fm, _) = internal_forces(model, &qm, &zero_v);
        for (i, &(si, ci)) in dofs.iter().enumerate() {
            k[(i, j)] = -(fp[si][ci] - fm[si][ci]) / (2.0 * h);
        }
    }
    let k = (&k + k.transpose()) * 0.5;
    let mut m = DMatrix::<f64>::zeros(n, n);
    for (&(a, b), &val) in &assemble(model, model.mass_kind) {
        for (i, &(si, ci)) in dofs.iter().enumerate() {
            for (j, &(sj, cj)) in dofs.iter().enumerate() {
                if ci == cj
                    && ((si, sj) == (a as usize, b as usize)
                        || (si, sj) == (b as usize, a as usize))
                {
                    m[(i, j)] = val;
                }
            }
        }
    }
    let l = m.cholesky().expect("M_ff is SPD").l();
    let linv = l.try_inverse().expect("invertible");
    let a = &linv * k * linv.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let w2 = SymmetricEigen::new(a)
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    w2.sqrt() / (2.0 * std::f64::consts::PI)
}

#[test]
fn cantilever_frequency_converges_at_fourth_order() {
    let exact = 1.875_104_068_7f64.powi(2) / (2.0 * std::f64::consts::PI);
    let errors: Vec<f64> = [2, 4, 8, 16]
        .iter()
        .map(|&n| rel(first_frequency(n), exact))
        .collect();
    eprintln!("cantilever f1 relative errors for 2, 4, 8, 16 elements: {errors:?}");
    for w in errors.windows(2).take(2) {
        let order = (w[0] / w[1]).log2();
        eprintln!("observed order {order:.2}");
        assert!(order >= 3.7, "observed order {order} (errors {errors:?})");
    }
    assert!(errors[3] < 1e-6);
}
