//! Truss kinematics (docs/model.md section 1).
//!
//! Cell k (0-based here; the paper's k+1) spans verticals k and k+1, has direction
//! t_k = (cos psi_k, sin psi_k, 0), psi_k = psi_1 + k 2pi/n, and shear sense
//! sigma_k = (-1)^(k+1). Upper joints: U_0 = base, U_{k+1} = U_k + a-term
//! L2 (sin theta_k t_k + sigma_k cos theta_k e_z); lower joints D_j = U_j - L1 e_z. Joint j
//! depends on theta_0..theta_{j-1} only, each term on one angle, so the Jacobian column of
//! theta_k for every joint beyond k is the same vector a_k and the second derivative is b_k.

/// Static truss geometry.
#[derive(Clone, Debug)]
pub struct TrussGeometry {
    /// Number of cells n.
    pub n: usize,
    /// Vertical rod length L1 [m].
    pub l1: f64,
    /// Horizontal rod length L2 [m].
    pub l2: f64,
    /// Direction angle of cell 1 [rad].
    pub psi1: f64,
    /// Root joint U_1 [m].
    pub base: [f64; 3],
}

/// Joint positions and derivative vectors at one configuration.
#[derive(Clone, Debug)]
pub struct Configuration {
    /// Upper joints U_0..U_n (U_n is the open end that must close on U_0).
    pub upper: Vec<[f64; 3]>,
    /// Lower joints D_0..D_n.
    pub lower: Vec<[f64; 3]>,
    /// a_k = dU_j/dtheta_k for j > k.
    pub a: Vec<[f64; 3]>,
    /// b_k = d a_k / d theta_k.
    pub b: Vec<[f64; 3]>,
}

impl TrussGeometry {
    /// Shear sense of cell k (0-based).
    pub fn sigma(&self, k: usize) -> f64 {
        if k.is_multiple_of(2) { -1.0 } else { 1.0 }
    }

    /// Unit direction of cell k in the x-y plane.
    pub fn direction(&self, k: usize) -> [f64; 3] {
        let psi = self.psi1 + k as f64 * 2.0 * std::f64::consts::PI / self.n as f64;
        [psi.cos(), psi.sin(), 0.0]
    }

    /// Joint positions and derivative vectors at theta.
    pub fn configure(&self, theta: &[f64]) -> Configuration {
        let n = self.n;
        let mut upper = Vec::with_capacity(n + 1);
        let mut a = Vec::with_capacity(n);
        let mut b = Vec::with_capacity(n);
        upper.push(self.base);
        for (k, &th) in theta.iter().enumerate().take(n) {
            let t = self.direction(k);
            let s = self.sigma(k);
            let (sn, cs) = th.sin_cos();
            let step = [self.l2 * sn * t[0], self.l2 * sn * t[1], self.l2 * s * cs];
            let u = upper[k];
            upper.push([u[0] + step[0], u[1] + step[1], u[2] + step[2]]);
            a.push([self.l2 * cs * t[0], self.l2 * cs * t[1], -self.l2 * s * sn]);
            b.push([
                -self.l2 * sn * t[0],
                -self.l2 * sn * t[1],
                -self.l2 * s * cs,
            ]);
        }
        let lower = upper.iter().map(|u| [u[0], u[1], u[2] - self.l1]).collect();
        Configuration { upper, lower, a, b }
    }

    /// Closure gap g = U_n - U_0 [m].
    pub fn closure_gap(&self, c: &Configuration) -> [f64; 3] {
        let (e, s) = (c.upper[self.n], c.upper[0]);
        [e[0] - s[0], e[1] - s[1], e[2] - s[2]]
    }

    /// Diagonal (sleeve) length of a cell at angle theta: sqrt(L1^2 + L2^2 + 2 L1 L2 cos theta).
    pub fn diagonal_length(&self, theta: f64) -> f64 {
        (self.l1 * self.l1 + self.l2 * self.l2 + 2.0 * self.l1 * self.l2 * theta.cos()).sqrt()
    }

    /// d(diagonal)/d theta = -L1 L2 sin theta / d.
    pub fn diagonal_rate(&self, theta: f64) -> f64 {
        -self.l1 * self.l2 * theta.sin() / self.diagonal_length(theta)
    }

    /// End points of diagonal k: D_k -> U_{k+1} when sigma_k = +1, U_k -> D_{k+1} otherwise.
    pub fn diagonal_ends(&self, c: &Configuration, k: usize) -> ([f64; 3], [f64; 3]) {
        if self.sigma(k) > 0.0 {
            (c.lower[k], c.upper[k + 1])
        } else {
            (c.upper[k], c.lower[k + 1])
        }
    }

    /// Ring circumradius of a synchronous state: L2 sin theta / (2 sin(pi/n)).
    pub fn synchronous_radius(&self, theta: f64) -> f64 {
        self.l2 * theta.sin() / (2.0 * (std::f64::consts::PI / self.n as f64).sin())
    }

    /// Ring diameter of any state: twice the mean distance of the upper joints from their
    /// centroid (equals 2 R for a synchronous state).
    pub fn ring_diameter(&self, c: &Configuration) -> f64 {
        let n = self.n as f64;
        let mut centre = [0.0; 3];
        for u in &c.upper[..self.n] {
            for i in 0..2 {
                centre[i] += u[i] / n;
            }
        }
        let mean: f64 = c.upper[..self.n]
            .iter()
            .map(|u| ((u[0] - centre[0]).powi(2) + (u[1] - centre[1]).powi(2)).sqrt())
            .sum::<f64>()
            / n;
        2.0 * mean
    }
}
