//! The element's discrete-gradient force over one time step, for the energy-momentum
//! implicit scheme (Simo & Tarnow 1992; Gonzalez 1996; docs/model.md section 4).
//!
//! Why: generalized-alpha evaluates the element force at an intermediate configuration.
//! Its unconditional stability is a linear result; on the stiff tension-only nets (Kevlar,
//! steel) it gains energy at steps that do not resolve the axial wave, and the implicit
//! fold and deployment diverge (README "Implicit integrator"). The energy-momentum scheme
//! replaces the force at the midpoint by a discrete gradient: a force F_alg(e0, e1) with
//! F_alg . (e1 - e0) = -(U(e1) - U(e0)) exactly, so the axial strain energy plus the
//! kinetic energy of a step change only by the work of the other forces and the damping
//! (which this force makes non-negative), whatever the step.
//!
//! Construction (per Gauss point). The Green strain g = 1/2 (r_x . r_x - 1) is quadratic
//! in the coordinates, so g1 - g0 = r_x,m . (r_x1 - r_x0) exactly with r_x,m the midpoint
//! (r_x0 + r_x1) / 2. The element's strain measure e(g) (Green: e = g; engineering: e =
//! |r_x| - 1, with (e1 - e0) / (g1 - g0) = 2 / (|r_x0| + |r_x1|), no cancellation) and the
//! energy density W = EA/2 p e with p = active e (active = 1 for a bilateral element; for a
//! tension-only one, 1 where e > 0) give the algorithmic axial force
//!
//!   N_alg = (W(e1) - W(e0)) / (e1 - e0) = EA/2 Q,  Q = e0 + e1 when both ends share an
//!   active set, else (p1^2 - p0^2) / (e1 - e0), where |e1 - e0| >= max(|e0|, |e1|),
//!
//! so no quotient of nearly equal numbers is ever formed and N_alg is continuous in e1
//! (a tension-only element's algorithmic force has no jump at e = 0, unlike the damping
//! force of the continuous kernel). Kelvin-Voigt damping: N_d = EA beta (p1 - p0) / h,
//! whose work N_d (e1 - e0) is never negative (p is monotone in e). The generalized force
//! is -(N_alg + N_d) de/dg r_x,m through the same shape-function weights as the kernel.
//!
//! Bending (when on) is evaluated by the continuous kernel at the midpoint configuration
//! and velocity (the implicit midpoint rule: exact for the quadratic part of the bending
//! energy, not for all of it); the nets of the antennas carry no bending.

use super::element::{
    ElementOutput, ElementParams, GAUSS_W, GAUSS_XI, StrainMeasure, comb, dot, element_forces_dyn,
    generalized_force,
};
use super::real::Real;

/// The discrete-gradient force of one element over a step from coordinates `e0` to `e1`
/// (velocity `ed_mid` at the midpoint for the bending damping), with `inv_h` = 1 / h.
///
/// Output: `force` the algorithmic generalized force; `tension` the mean algorithmic
/// section force; `energy` the strain energy at `e1` (axial) plus the bending energy at
/// the midpoint (for the divergence limit; the continuous kernel gives the energies of
/// a state); `dissipation` the damping work of the step divided by h [W].
pub fn element_forces_dg<T: Real>(
    e0: &[[T; 3]; 4],
    e1: &[[T; 3]; 4],
    ed_mid: &[[T; 3]; 4],
    p: &ElementParams<T>,
    strain: StrainMeasure,
    bending: bool,
    inv_h: T,
) -> ElementOutput<T> {
    let zero = T::splat(0.0);
    let one = T::splat(1.0);
    let half = T::splat(0.5);
    let inv_l0 = one / p.l0;
    let delta = |e: &[[T; 3]; 4]| std::array::from_fn(|i| (e[0][i] - e[2][i]) * inv_l0);
    let (d0, d1) = (delta(e0), delta(e1));
    let mut g_delta = [zero; 3];
    let mut g_a = [zero; 3];
    let mut g_b = [zero; 3];
    let (mut tension, mut energy, mut dissipation) = (zero, zero, zero);
    let green = strain == StrainMeasure::Green;
    for (&xi, &w) in GAUSS_XI.iter().zip(GAUSS_W.iter()) {
        let k = super::element::coefficients(xi);
        let (ka, kb, kc) = (T::splat(k.a), T::splat(k.b), T::splat(k.c));
        let wt = T::splat(w);
        let rx0 = comb(ka, d0, kb, e0[1], kc, e0[3]);
        let rx1 = comb(ka, d1, kb, e1[1], kc, e1[3]);
        let rxm: [T; 3] = std::array::from_fn(|i| half * (rx0[i] + rx1[i]));
        let (q0, q1) = (dot(rx0, rx0), dot(rx1, rx1));
        // Strain at both ends and the discrete de/dg (exactly 1 for Green strain).
        let (s0, s1) = (q0.sqrt(), q1.sqrt());
        let (x0, x1, dedg) = if green {
            (half * (q0 - one), half * (q1 - one), one)
        } else {
            (s0 - one, s1 - one, T::splat(2.0) / (s0 + s1))
        };
        let act = |x: T| one - p.tension_only + p.tension_only * x.step();
        let (a0, a1) = (act(x0), act(x1));
        let (p0, p1) = (a0 * x0, a1 * x1);
        // 1 when both ends share an active set; the quotient's denominator then gets +1
        // so that the discarded branch stays finite (its weight is exactly 0).
        let same = a0 * a1 + (one - a0) * (one - a1);
        let quotient =
            same * a0 * (x0 + x1) + (one - same) * (p1 * p1 - p0 * p0) / (x1 - x0 + same);
        let n_el = half * p.ea * quotient;
        let n_damp = p.ea * p.beta_axial * (p1 - p0) * inv_h;
        let n = n_el + n_damp;
        tension += wt * if green { n * dot(rxm, rxm).sqrt() } else { n };
        energy += wt * half * p.ea * p1 * x1;
        dissipation += wt * n_damp * (x1 - x0) * inv_h;
        let coef = n * dedg;
        for i in 0..3 {
            let pv = coef * rxm[i];
            g_delta[i] += wt * ka * pv;
            g_a[i] += wt * kb * pv;
            g_b[i] += wt * kc * pv;
        }
    }
    let l0 = p.l0;
    let mut out = ElementOutput {
        force: generalized_force(g_delta, g_a, g_b, l0),
        tension,
        energy: energy * l0,
        dissipation: dissipation * l0,
    };
    if bending {
        let em: [[T; 3]; 4] =
            std::array::from_fn(|k| std::array::from_fn(|i| half * (e0[k][i] + e1[k][i])));
        let bend_only = ElementParams {
            ea: zero,
            beta_axial: zero,
            tension_only: zero,
            ..*p
        };
        let b = element_forces_dyn(&em, ed_mid, &bend_only, strain, true);
        for (f, fb) in out.force.iter_mut().zip(b.force.iter()) {
            for i in 0..3 {
                f[i] += fb[i];
            }
        }
        out.energy += b.energy;
        out.dissipation += b.dissipation;
    }
    out
}

#[cfg(test)]
/// A stretched, bent configuration (strains of order 1e-2 at every Gauss point) and a
/// second one displaced by `k` times a fixed pattern (k = 0.3 takes two of the five Gauss
/// points from taut to slack): the test configuration here and in the tangent's test.
pub(crate) fn ends(k: f64) -> ([[f64; 3]; 4], [[f64; 3]; 4]) {
    let e0 = [
        [0.0, 0.0, 0.0],
        [1.01, 0.05, -0.02],
        [0.81, 0.03, 0.01],
        [1.0, -0.04, 0.03],
    ];
    let d = [
        [0.01, -0.02, 0.005],
        [0.03, 0.01, -0.02],
        [-0.012, 0.02, 0.01],
        [-0.02, 0.015, -0.01],
    ];
    let e1 = std::array::from_fn(|n| std::array::from_fn(|i| e0[n][i] + k * d[n][i]));
    (e0, e1)
}

#[cfg(test)]
mod tests {
    use super::ends;
    use super::*;
    use crate::net::element::element_forces_dyn;

    fn params(tension_only: f64, beta: f64) -> ElementParams<f64> {
        ElementParams {
            l0: 0.8,
            ea: 2.0e4,
            ei: 0.0,
            beta_axial: beta,
            beta_bending: 0.0,
            tension_only,
            material_curvature: 0.0,
        }
    }

    fn energy(e: &[[f64; 3]; 4], p: &ElementParams<f64>, s: StrainMeasure) -> f64 {
        element_forces_dyn(
            e,
            &[[0.0; 3]; 4],
            &ElementParams {
                beta_axial: 0.0,
                ..*p
            },
            s,
            false,
        )
        .energy
    }

    fn work(f: &[[f64; 3]; 4], e0: &[[f64; 3]; 4], e1: &[[f64; 3]; 4]) -> f64 {
        (0..4)
            .flat_map(|n| (0..3).map(move |i| (n, i)))
            .map(|(n, i)| f[n][i] * (e1[n][i] - e0[n][i]))
            .sum()
    }

    /// The defining identity: the force's work over the step is minus the change of the
    /// strain energy of the continuous kernel, for both strain measures, bilateral and
    /// tension-only, at steps that keep every Gauss point taut, take it from taut to
    /// slack, and stay slack. Tolerance 1e-12 relative to the energy: the identity is
    /// exact up to rounding of sums of O(10) terms of that size.
    #[test]
    fn work_is_minus_the_energy_change() {
        // The cases include Gauss points that go from taut to slack (k = 0.3: two of
        // five, -1.5: one).
        let crossing = |k: f64| {
            let (e0, e1) = ends(k);
            let (g0, g1) = (
                crate::net::element::gauss_point_strains(&e0, 0.8, StrainMeasure::Green),
                crate::net::element::gauss_point_strains(&e1, 0.8, StrainMeasure::Green),
            );
            g0.iter()
                .zip(&g1)
                .filter(|(a, b)| a.0 > 0.0 && b.0 <= 0.0)
                .count()
        };
        let taut = |k: f64| {
            crate::net::element::gauss_point_strains(&ends(k).1, 0.8, StrainMeasure::Green)
                .iter()
                .all(|g| g.0 > 0.0)
        };
        assert!(taut(0.0) && taut(-0.2) && crossing(0.3) == 2 && crossing(-1.5) == 1);
        for strain in [StrainMeasure::Green, StrainMeasure::Engineering] {
            for tension_only in [0.0, 1.0] {
                // k = -1.5 compresses the element well past slack at some Gauss points.
                for k in [0.3, -0.2, -1.5, -3.0, 1e-7] {
                    let p = params(tension_only, 0.0);
                    let (e0, e1) = ends(k);
                    let o = element_forces_dg(&e0, &e1, &[[0.0; 3]; 4], &p, strain, false, 1e3);
                    let (u0, u1) = (energy(&e0, &p, strain), energy(&e1, &p, strain));
                    let w = work(&o.force, &e0, &e1);
                    let scale = u0.abs().max(u1.abs()).max(1e-300);
                    assert!(
                        (w + (u1 - u0)).abs() <= 1e-12 * scale,
                        "{strain:?} tension_only {tension_only} k {k}: work {w:e} vs -dU {:e}",
                        -(u1 - u0)
                    );
                    assert!((o.energy - u1).abs() <= 1e-12 * scale);
                }
            }
        }
    }

    /// Consistency: as the step shrinks the algorithmic force tends to the continuous
    /// force at the midpoint (second order: the difference falls 100x per 10x).
    #[test]
    fn tends_to_the_continuous_force() {
        for strain in [StrainMeasure::Green, StrainMeasure::Engineering] {
            let p = params(1.0, 0.0);
            let diff = |k: f64| {
                let (e0, e1) = ends(k);
                let em =
                    std::array::from_fn(|n| std::array::from_fn(|i| 0.5 * (e0[n][i] + e1[n][i])));
                let c = element_forces_dyn(&em, &[[0.0; 3]; 4], &p, strain, false).force;
                let o = element_forces_dg(&e0, &e1, &[[0.0; 3]; 4], &p, strain, false, 1.0);
                let mut m = 0.0f64;
                for n in 0..4 {
                    for i in 0..3 {
                        m = m.max((o.force[n][i] - c[n][i]).abs());
                    }
                }
                m
            };
            let (a, b) = (diff(1e-2), diff(1e-3));
            assert!(
                b < 2e-2 * a.max(1e-300) || b < 1e-9,
                "{strain:?}: {a:e} -> {b:e}"
            );
        }
    }

    /// Kelvin-Voigt damping: the work of the full force is -dU minus h times the reported
    /// dissipation power, which is never negative (taut, slack and crossing steps).
    #[test]
    fn damping_work_is_the_reported_dissipation_and_never_negative() {
        let h = 1e-3;
        for strain in [StrainMeasure::Green, StrainMeasure::Engineering] {
            for k in [0.3, -0.2, -1.5, -3.0] {
                let p = params(1.0, 2e-4);
                let (e0, e1) = ends(k);
                let o = element_forces_dg(&e0, &e1, &[[0.0; 3]; 4], &p, strain, false, 1.0 / h);
                let (u0, u1) = (energy(&e0, &p, strain), energy(&e1, &p, strain));
                let w = work(&o.force, &e0, &e1);
                assert!(o.dissipation >= 0.0, "{strain:?} k {k}: {}", o.dissipation);
                let scale = u0.abs().max(u1.abs()) + h * o.dissipation;
                assert!(
                    (w + (u1 - u0) + h * o.dissipation).abs() <= 1e-12 * scale,
                    "{strain:?} k {k}"
                );
            }
        }
    }

    /// Rigid motion: a step that translates the element and rotates it by 0.3 rad about
    /// an axis leaves its strains unchanged, so the force does no work and the section
    /// force is the same as for a step of zero length.
    #[test]
    fn rigid_step_does_no_work() {
        let p = params(1.0, 1e-4);
        let (e0, _) = ends(0.0);
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let rot = |x: [f64; 3]| [c * x[0] - s * x[1], s * x[0] + c * x[1], x[2]];
        let shift = [0.4, -0.2, 0.7];
        let e1: [[f64; 3]; 4] = std::array::from_fn(|n| {
            let r = rot(e0[n]);
            if n % 2 == 0 {
                std::array::from_fn(|i| r[i] + shift[i])
            } else {
                r
            }
        });
        for strain in [StrainMeasure::Green, StrainMeasure::Engineering] {
            let o = element_forces_dg(&e0, &e1, &[[0.0; 3]; 4], &p, strain, false, 1e3);
            let w = work(&o.force, &e0, &e1);
            assert!(
                w.abs() < 1e-10 * energy(&e0, &p, strain),
                "{strain:?}: {w:e}"
            );
            assert!(o.dissipation.abs() < 1e-9, "{strain:?}: {}", o.dissipation);
        }
    }
}
