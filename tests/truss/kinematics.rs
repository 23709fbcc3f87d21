//! Kinematics of model.md section 1: closure of synchronous states, diameter and diagonal
//! formulas, Jacobians against finite differences.

use super::common::*;
use hoopsim::truss::kinematics::TrussGeometry;

fn geometry(n: usize) -> TrussGeometry {
    TrussGeometry {
        n,
        l1: 1.2,
        l2: 1.0,
        psi1: 0.3,
        base: [0.5, -0.2, 1.0],
    }
}

/// Synchronous states close exactly: the gap is a sum of n unit-circle terms that cancel,
/// so only rounding remains (n L2 eps ~ 3e-15 m); the bound is 1e-12 m.
#[test]
fn synchronous_states_close() {
    for n in [4, 8, 12, 24] {
        let g = geometry(n);
        for i in 0..=20 {
            let th = 0.01 + (std::f64::consts::FRAC_PI_2 - 0.01) * i as f64 / 20.0;
            let c = g.configure(&vec![th; n]);
            let gap = g.closure_gap(&c);
            let norm = (gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2]).sqrt();
            assert!(norm < 1e-12, "n {n} theta {th}: gap {norm}");
        }
    }
}

/// Diameter 2 L2 sin(theta) / (2 sin(pi/n)) and diagonal length
/// sqrt(L1^2 + L2^2 + 2 L1 L2 cos theta) from the joint positions; the diagonal runs from
/// L1 + L2 folded to sqrt(L1^2 + L2^2) deployed.
#[test]
fn diameter_and_diagonal_formulas() {
    let g = geometry(12);
    for i in 0..=10 {
        let th = 0.05 + 1.5 * i as f64 / 10.0;
        let c = g.configure(&[th; 12]);
        assert!(rel(g.ring_diameter(&c), 2.0 * g.synchronous_radius(th)) < 1e-12);
        for k in 0..12 {
            let (a, b) = g.diagonal_ends(&c, k);
            let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
            assert!(rel(d, g.diagonal_length(th)) < 1e-12, "cell {k}");
        }
    }
    assert!(rel(g.diagonal_length(0.0), 2.2) < 1e-15);
    assert!(
        rel(
            g.diagonal_length(std::f64::consts::FRAC_PI_2),
            (1.44f64 + 1.0).sqrt()
        ) < 1e-15
    );
}

/// Every Jacobian against central differences: dU_j/dtheta_k = a_k for k < j and 0 for
/// k >= j, d a_k / d theta_k = b_k, and d(diagonal)/d theta. Step 1e-6: truncation
/// ~ h^2 |U'''| ~ 1e-12, rounding ~ 1e-16 / 1e-6 = 1e-10; bound 1e-8 m per rad.
#[test]
fn jacobians_match_finite_differences() {
    let g = geometry(12);
    let theta: Vec<f64> = (0..12).map(|k| 0.2 + 0.11 * k as f64).collect();
    let c = g.configure(&theta);
    let h = 1e-6;
    for k in 0..12 {
        let (mut tp, mut tm) = (theta.clone(), theta.clone());
        tp[k] += h;
        tm[k] -= h;
        let (cp, cm) = (g.configure(&tp), g.configure(&tm));
        for j in 0..=12 {
            for (pos_p, pos_m) in [(cp.upper[j], cm.upper[j]), (cp.lower[j], cm.lower[j])] {
                for i in 0..3 {
                    let fd = (pos_p[i] - pos_m[i]) / (2.0 * h);
                    let exact = if k < j { c.a[k][i] } else { 0.0 };
                    assert!(
                        (fd - exact).abs() < 1e-8,
                        "dU_{j}/dtheta_{k}[{i}]: {fd} vs {exact}"
                    );
                }
            }
        }
        for i in 0..3 {
            let fd = (cp.a[k][i] - cm.a[k][i]) / (2.0 * h);
            assert!((fd - c.b[k][i]).abs() < 1e-8, "b_{k}[{i}]");
        }
        let fd = (g.diagonal_length(tp[k]) - g.diagonal_length(tm[k])) / (2.0 * h);
        assert!((fd - g.diagonal_rate(theta[k])).abs() < 1e-8);
    }
}
