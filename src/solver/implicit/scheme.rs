//! The generalized-alpha time scheme (Chung & Hulbert 1993) and its closed-form spectral
//! properties.
//!
//! Balance at the shifted instants: M a_{n+1-am} = F(q_{n+1-af}, v_{n+1-af}, t_{n+1-af}),
//! x_{n+1-a} = (1 - a) x_{n+1} + a x_n, with Newmark's update
//! q_{n+1} = q_n + h v_n + h^2 ((1/2 - beta) a_n + beta a_{n+1}),
//! v_{n+1} = v_n + h ((1 - gamma) a_n + gamma a_{n+1}).
//! The parameters follow from the spectral radius at infinity rho_inf in [0, 1]: second
//! order, unconditionally stable for linear problems, high-frequency damping maximal for
//! the low-frequency damping it costs. rho_inf = 1 is the trapezoidal rule (no damping).

/// The scheme's four parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeneralizedAlpha {
    /// Spectral radius at infinite omega h.
    pub rho_inf: f64,
    /// alpha_m = (2 rho - 1) / (rho + 1).
    pub alpha_m: f64,
    /// alpha_f = rho / (rho + 1).
    pub alpha_f: f64,
    /// gamma = 1/2 - alpha_m + alpha_f.
    pub gamma: f64,
    /// beta = 1/4 (1 - alpha_m + alpha_f)^2.
    pub beta: f64,
    /// The energy-momentum scheme: the rho_inf = 1 member (alpha_m = alpha_f = 1/2,
    /// beta = 1/4, gamma = 1/2, i.e. M (v_{n+1} - v_n) / h = F at the midpoint) with the
    /// elements' force replaced by their discrete gradient over the step
    /// (net::element_dg), which conserves the axial strain plus kinetic energy exactly.
    pub energy_momentum: bool,
}

impl GeneralizedAlpha {
    /// Parameters for spectral radius `rho_inf` (validated in [0, 1] by the scenario).
    pub fn new(rho_inf: f64) -> GeneralizedAlpha {
        let alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let alpha_f = rho_inf / (rho_inf + 1.0);
        let g = 1.0 - alpha_m + alpha_f;
        GeneralizedAlpha {
            rho_inf,
            alpha_m,
            alpha_f,
            gamma: 0.5 - alpha_m + alpha_f,
            beta: 0.25 * g * g,
            energy_momentum: false,
        }
    }

    /// The energy-momentum scheme (see [`GeneralizedAlpha::energy_momentum`]).
    pub fn energy_momentum() -> GeneralizedAlpha {
        GeneralizedAlpha {
            energy_momentum: true,
            ..GeneralizedAlpha::new(1.0)
        }
    }

    /// The element-force mode of [`super::system::System::forces`] for a step of `h`.
    pub fn element_step(&self, h: f64) -> Option<f64> {
        self.energy_momentum.then_some(h)
    }

    /// Amplification matrix of the undamped oscillator a = -omega^2 q at Omega = omega h,
    /// acting on x = [q, h v, h^2 a] (x_{n+1} = A x_n).
    pub fn amplification(&self, big_omega: f64) -> [[f64; 3]; 3] {
        let (am, af, b, g) = (self.alpha_m, self.alpha_f, self.beta, self.gamma);
        let w2 = big_omega * big_omega;
        // Balance: (1-am) A2 + am A2_n + w2 ((1-af) Q + af Q_n) = 0 with
        // Q = q + hv + (1/2-b) A2_n + b A2 (A2 = h^2 a): solve for A2 per unit start vector.
        let denom = (1.0 - am) + w2 * (1.0 - af) * b;
        let mut m = [[0.0; 3]; 3];
        for (j, e) in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
            .iter()
            .enumerate()
        {
            let (q, hv, a2) = (e[0], e[1], e[2]);
            let qhat = q + hv + (0.5 - b) * a2;
            let a2_new = -(am * a2 + w2 * ((1.0 - af) * qhat + af * q)) / denom;
            let q_new = qhat + b * a2_new;
            let hv_new = hv + (1.0 - g) * a2 + g * a2_new;
            m[0][j] = q_new;
            m[1][j] = hv_new;
            m[2][j] = a2_new;
        }
        m
    }

    /// The principal (complex) root pair of the amplification matrix at Omega = omega h:
    /// (modulus, argument) per step. Returns `None` when the principal roots are real
    /// (Omega beyond the bifurcation, i.e. not a resolved oscillation).
    pub fn principal_root(&self, big_omega: f64) -> Option<(f64, f64)> {
        let a = self.amplification(big_omega);
        // Characteristic polynomial lambda^3 - c2 lambda^2 + c1 lambda - c0.
        let c2 = a[0][0] + a[1][1] + a[2][2];
        let c1 = a[0][0] * a[1][1] - a[0][1] * a[1][0] + a[0][0] * a[2][2] - a[0][2] * a[2][0]
            + a[1][1] * a[2][2]
            - a[1][2] * a[2][1];
        let c0 = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
        let p = |l: f64| ((l - c2) * l + c1) * l - c0;
        // The spurious root is real with |lambda| <= 1: find it by bisection on [-1, 1]
        // (p(-1) < 0 < p(1) holds whenever the principal pair is complex: p(+-1) =
        // (+-1 - r)|1 -+ z|^2 up to the sign of (+-1 - r)).
        let (mut lo, mut hi) = (-1.0 - 1e-12, 1.0 + 1e-12);
        if p(lo) > 0.0 || p(hi) < 0.0 {
            return None;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if p(mid) < 0.0 { lo = mid } else { hi = mid }
        }
        let r = 0.5 * (lo + hi);
        // Deflate: lambda^2 - s lambda + pr with s = c2 - r, pr = c0 / r (or c1 - r s).
        let s = c2 - r;
        let pr = c1 - r * s;
        let disc = s * s - 4.0 * pr;
        if disc >= 0.0 {
            return None;
        }
        let modulus = pr.sqrt();
        let arg = (0.5 * s / modulus).clamp(-1.0, 1.0).acos();
        Some((modulus, arg))
    }

    /// Algorithmic damping ratio xi = -ln|lambda| / arg(lambda) and the frequency ratio
    /// omega_numerical / omega = arg(lambda) / Omega of a resolved mode.
    pub fn damping_and_frequency(&self, big_omega: f64) -> Option<(f64, f64)> {
        let (m, arg) = self.principal_root(big_omega)?;
        Some((-m.ln() / arg, arg / big_omega))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// rho_inf is what the parameters give at Omega -> infinity (largest root modulus),
    /// and rho_inf = 1 is the trapezoidal rule (no damping, |lambda| = 1).
    #[test]
    fn spectral_radius_at_infinity_and_trapezoidal_limit() {
        for rho in [0.0, 0.3, 0.6, 0.9] {
            let s = GeneralizedAlpha::new(rho);
            let a = s.amplification(1e6);
            // At Omega -> inf the matrix has the triple root -rho_inf (Chung-Hulbert's
            // choice): the trace is -3 rho_inf.
            let tr = a[0][0] + a[1][1] + a[2][2];
            assert!((tr + 3.0 * rho).abs() < 1e-4, "rho {rho}: trace {tr}");
        }
        let t = GeneralizedAlpha::new(1.0);
        assert_eq!(
            (t.alpha_m, t.alpha_f, t.gamma, t.beta),
            (0.5, 0.5, 0.5, 0.25)
        );
        let (m, _) = t.principal_root(0.3).unwrap();
        assert!((m - 1.0).abs() < 1e-12, "trapezoidal modulus {m}");
    }

    /// Second order: the damping ratio of a resolved mode falls like Omega^3 (xi ~ c Omega^3
    /// for generalized-alpha), so halving Omega divides it by ~8.
    #[test]
    fn resolved_mode_damping_is_third_order_in_omega_h() {
        let s = GeneralizedAlpha::new(0.8);
        let (x1, _) = s.damping_and_frequency(0.1).unwrap();
        let (x2, _) = s.damping_and_frequency(0.05).unwrap();
        let ratio = x1 / x2;
        assert!(x1 > 0.0 && (ratio - 8.0).abs() < 0.2, "ratio {ratio}");
    }
}
