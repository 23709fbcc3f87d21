//! Dynamics identities: M symmetric positive definite and equal to sum m_j J_j^T J_j, the
//! quadratic-velocity term equal to the Christoffel form of M, virtual work of the spring's
//! equivalent diagonal force, and the pulley attenuation.

use super::common::*;
use hoopsim::truss::dynamics::TrussState;
use nalgebra::DMatrix;

/// M from its closed form equals sum_j m_j J_j^T J_j assembled joint by joint, is
/// symmetric, and positive definite across the range of theta, for both roots.
#[test]
fn mass_matrix_is_spd_and_matches_definition() {
    for root in ["floating", "fixed"] {
        let text = truss_alone(&[("root = \"floating\"", &format!("root = \"{root}\""))]);
        let (truss, _) = models(&text);
        let n = truss.geom.n;
        let dofs = truss.dofs();
        for i in 0..=10 {
            let th: Vec<f64> = (0..n)
                .map(|k| 0.03 + 1.5 * i as f64 / 10.0 + 0.01 * (k % 3) as f64)
                .collect();
            let c = truss.geom.configure(&th);
            let m = truss.mass_matrix(&c);
            let mut direct = DMatrix::<f64>::zeros(dofs, dofs);
            for j in 0..=n {
                // J_j: 3 x dofs, columns a_k for k < j, identity for the root translation.
                let jac = DMatrix::from_fn(3, dofs, |r, k| {
                    if k < n {
                        if k < j { c.a[k][r] } else { 0.0 }
                    } else if k - n == r {
                        1.0
                    } else {
                        0.0
                    }
                });
                direct += jac.transpose() * &jac * truss.mass[j];
            }
            let scale = m.amax();
            assert!(
                (&m - &direct).amax() < 1e-12 * scale,
                "{root}: closed form differs from the definition"
            );
            assert_eq!(m, m.transpose(), "{root}: not symmetric");
            let eig = nalgebra::SymmetricEigen::new(m.clone()).eigenvalues;
            assert!(
                eig.min() > 1e-9 * eig.max(),
                "{root}: not positive definite at theta {}: {}",
                th[0],
                eig.min()
            );
        }
    }
}

/// h_k = sum_lm (dM_kl/dtheta_m - 1/2 dM_lm/dtheta_k) w_l w_m (Lagrange's equations for
/// T = 1/2 w^T M w), with dM by central differences (h = 1e-6: error ~1e-10 of |M|).
#[test]
fn velocity_term_is_christoffel_form() {
    let (truss, _) = models(&truss_alone(&[]));
    let n = truss.geom.n;
    let dofs = truss.dofs();
    let th: Vec<f64> = (0..n).map(|k| 0.4 + 0.07 * k as f64).collect();
    let w: Vec<f64> = (0..dofs).map(|k| 0.3 - 0.05 * k as f64).collect();
    let c = truss.geom.configure(&th);
    let h = truss.velocity_term(&c, &w);
    let eps = 1e-6;
    let dm: Vec<DMatrix<f64>> = (0..dofs)
        .map(|m| {
            if m >= n {
                return DMatrix::zeros(dofs, dofs); // M does not depend on the root translation
            }
            let (mut tp, mut tm) = (th.clone(), th.clone());
            tp[m] += eps;
            tm[m] -= eps;
            (truss.mass_matrix(&truss.geom.configure(&tp))
                - truss.mass_matrix(&truss.geom.configure(&tm)))
                / (2.0 * eps)
        })
        .collect();
    let scale = h.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    for k in 0..dofs {
        let mut expect = 0.0;
        for l in 0..dofs {
            for m in 0..dofs {
                expect += (dm[m][(k, l)] - 0.5 * dm[k][(l, m)]) * w[l] * w[m];
            }
        }
        assert!(
            (expect - h[k]).abs() < 1e-6 * scale,
            "h[{k}] = {} vs {expect}",
            h[k]
        );
    }
}

/// The spring torque applied directly (Q = 2 tau) and through the equivalent diagonal
/// force of Eq. 21 (Q = F L1 L2 sin theta / d, i.e. Q = -F dd/dtheta) agree to 1e-12.
#[test]
fn equivalent_diagonal_force_has_the_same_virtual_work() {
    let (truss, drive) = models(&truss_alone(&[]));
    let g = &truss.geom;
    let mut s = TrussState::synchronous(g.n, 0.3);
    for k in 0..g.n {
        s.theta[k] = 0.1 + 0.08 * k as f64;
        s.theta_dot[k] = 0.2 - 0.03 * k as f64;
    }
    let c = g.configure(&s.theta);
    let out = drive.evaluate(g, &c, &s, 0.0, None);
    for k in 0..g.n {
        let q_direct = 2.0 * out.spring_torque[k];
        let q_virtual = -out.equivalent_force[k] * g.diagonal_rate(s.theta[k]);
        if s.theta[k] < drive.spring_end {
            assert!(q_direct != 0.0);
            assert!(
                rel(q_virtual, q_direct) < 1e-12,
                "cell {k}: {q_virtual} vs {q_direct}"
            );
        } else {
            assert_eq!(
                out.spring_torque[k], 0.0,
                "cell {k} is past the spring range"
            );
        }
    }
}

/// Frozen geometry: the tension in diagonal k is F_1 prod eta, and the first pulley's
/// factor matches Eq. 31 with beta computed by hand for the deployed ring: the branches
/// from D_2 go to U_1 (-L2 t_1 + L1 e_z) and to U_3 (L2 t_2 + L1 e_z), so
/// cos beta = (L1^2 - L2^2 cos phi) / (L1^2 + L2^2).
#[test]
fn attenuation_follows_eq31() {
    let (truss, drive) = models(&truss_alone(&[]));
    let g = &truss.geom;
    let s = TrussState::synchronous(g.n, std::f64::consts::FRAC_PI_2);
    let c = g.configure(&s.theta);
    let out = drive.evaluate(g, &c, &s, 1.0, Some(0.0));
    let f1 = out.motor_force;
    assert!(f1 > 0.0);
    let mut prod = 1.0;
    for k in 0..g.n {
        assert!(rel(out.cable_tension[k], f1 * prod) < 1e-12, "diagonal {k}");
        if k + 1 < g.n {
            prod *= out.attenuation[k];
        }
    }
    let phi = 2.0 * std::f64::consts::PI / g.n as f64;
    let (l1, l2) = (g.l1, g.l2);
    let beta = ((l1 * l1 - l2 * l2 * phi.cos()) / (l1 * l1 + l2 * l2)).acos();
    let f = drive.friction;
    let r = drive.pulley_radius;
    let eta = (r - f * (beta / 2.0).cos()) / (r + f * (beta / 2.0).cos());
    assert!(
        rel(out.attenuation[0], eta) < 1e-12,
        "{} vs {eta}",
        out.attenuation[0]
    );
    assert!(eta > 0.0 && eta < 1.0);
    let total: f64 = out.attenuation.iter().product();
    eprintln!("pulley factor {eta:.5}, F_12 / F_1 = {total:.4}");
    assert!(
        (0.7..0.9).contains(&total),
        "jiang2020 aims at F_12/F_1 ~ 0.8, got {total}"
    );
}

/// A truss step whose matrix cannot be factored is an error the run reports as a
/// divergence (exit 3), not a panic (it was `expect("M + h C_l + h^2 K_l is SPD")`): a
/// non-finite angle stands for any state the factorization fails on.
#[test]
fn an_unfactorable_truss_step_is_an_error_not_a_panic() {
    let (truss, _) = models(&truss_alone(&[]));
    let n = truss.geom.n;
    let mut s = TrussState::synchronous(n, 0.5);
    s.theta[0] = f64::NAN;
    let c = truss.geom.configure(&s.theta);
    let q = vec![0.0; truss.dofs()];
    let e = truss
        .step(&c, &mut s, &q, &vec![0.0; n], 1e-4, 1e-4)
        .unwrap_err();
    assert!(
        e.contains("not positive definite") && e.contains("NaN"),
        "{e}"
    );
    // A finite state steps as before.
    let mut s = TrussState::synchronous(n, 0.5);
    let c = truss.geom.configure(&s.theta);
    assert!(
        truss
            .step(&c, &mut s, &q, &vec![0.0; n], 1e-4, 1e-4)
            .is_ok()
    );
}

/// Hinge damping and the drive springs' damping are backward Euler in the truss step
/// (issue 15; they were explicit and bounded the macro step at 2 / (c max (M^-1)_kk)):
/// with only damping acting, the step gives backward Euler's v_new = (M + h C)^-1 (M v -
/// h h_v), C = c on the cell diagonal and h_v the quadratic velocity term, at a step
/// 1000 x that old bound. The comparison is to 1e-12 of the step's starting rates: the
/// closed form is the same Cholesky solve, so only rounding separates them. The rates are
/// kept ~1e-6 rad/s so that h_v (O(v^2)) is ~1e-9 of the damping torque and cannot mask
/// the contraction: (M + h C)^-1 M has real eigenvalues in (0, 1] (a generalised
/// eigenproblem of two SPD matrices), so the kinetic energy falls at every step with no
/// overshoot, for any h. The two inputs (the model's hinge damping and the per-cell
/// `spring_damping`) are one term: the same step bit for bit. The root is fixed: a
/// floating root's total momentum is untouched by the (internal) hinge damping, so its
/// kinetic energy would stop falling at the centre-of-mass share.
#[test]
fn truss_damping_is_backward_euler_and_contracts_at_any_step() {
    let (mut truss, _) = models(&truss_alone(&[("root = \"floating\"", "root = \"fixed\"")]));
    assert!(!truss.floating);
    truss.closure_stiffness = 0.0;
    truss.closure_damping = 0.0;
    let n = truss.geom.n;
    let dofs = truss.dofs();
    let c_damp = 1.0e4;
    let mut s = TrussState::synchronous(n, 0.5);
    assert!(0.5 < truss.lock_angle, "the lock stays out of the test");
    for k in 0..n {
        s.theta_dot[k] = 1e-6 * (1.0 + 0.3 * (k % 5) as f64);
    }
    let c = truss.geom.configure(&s.theta);
    let minv = truss
        .mass_matrix(&c)
        .try_inverse()
        .expect("M is invertible");
    let diag_max = (0..n).map(|k| minv[(k, k)]).fold(0.0f64, f64::max);
    let h = 1000.0 * 2.0 / (c_damp * diag_max);
    let mut hinge = truss.clone();
    hinge.joint_damping = c_damp;
    let mut spring = truss.clone();
    spring.joint_damping = 0.0;
    let mut s_spring = s.clone();
    let mut energy = hinge.kinetic_energy(&c, &s);
    for step in 0..20 {
        let c = hinge.geom.configure(&s.theta);
        let m = hinge.mass_matrix(&c);
        let v = nalgebra::DVector::from_vec(s.theta_dot.clone());
        let mut a = m.clone();
        for k in 0..n {
            a[(k, k)] += h * c_damp;
        }
        let hv = nalgebra::DVector::from_vec(hinge.velocity_term(&c, &s.theta_dot));
        let expected = a
            .cholesky()
            .expect("M + h C is SPD")
            .solve(&(&m * &v - hv * h));
        let mut q = vec![0.0; dofs];
        for k in 0..n {
            q[k] = -c_damp * s.theta_dot[k];
        }
        hinge
            .step(&c, &mut s, &q, &vec![0.0; n], h, h * (step + 1) as f64)
            .expect("the step solves");
        spring
            .step(
                &c,
                &mut s_spring,
                &q,
                &vec![c_damp; n],
                h,
                h * (step + 1) as f64,
            )
            .expect("the step solves");
        assert_eq!(s, s_spring, "step {step}: hinge and spring damping differ");
        let got = &s.theta_dot;
        let scale = v.amax();
        for (i, (g, e)) in got.iter().zip(expected.iter()).enumerate() {
            assert!(
                (g - e).abs() <= 1e-12 * scale,
                "step {step}, dof {i}: {g:e} against backward Euler's {e:e}"
            );
        }
        let c_new = hinge.geom.configure(&s.theta);
        let e_new = hinge.kinetic_energy(&c_new, &s);
        assert!(
            e_new < energy,
            "step {step}: kinetic energy {e_new:e} J did not fall from {energy:e} J"
        );
        energy = e_new;
    }
}
