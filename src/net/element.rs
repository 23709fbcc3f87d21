//! The 3D gradient-deficient ANCF cable element (docs/model.md section 3).
//!
//! Coordinates e = [r_a, r_a,x, r_b, r_b,x] (four 3-vectors), stress-free length L0,
//! Hermite shape functions in xi = x / L0. The elastic force is the exact gradient of
//! U = 1/2 int (EA eps^2 + EI kappa^2) dx evaluated by 5-point Gauss-Legendre quadrature;
//! Kelvin-Voigt damping adds forces derived from a Rayleigh dissipation function, so the
//! damping power is never negative and rigid motion is never damped.
//!
//! The kernel is generic over [`Real`] so the very same operation sequence runs in f64,
//! f32 and SIMD lanes (four or eight elements per call).

use super::real::Real;

/// 5-point Gauss-Legendre abscissae on [0, 1].
pub const GAUSS_XI: [f64; 5] = [
    0.5 - 0.453_089_922_969_332,
    0.5 - 0.269_234_655_052_841_6,
    0.5,
    0.5 + 0.269_234_655_052_841_6,
    0.5 + 0.453_089_922_969_332,
];
/// 5-point Gauss-Legendre weights on [0, 1] (they sum to 1).
pub const GAUSS_W: [f64; 5] = [
    0.118_463_442_528_094_5,
    0.239_314_335_249_683_2,
    0.284_444_444_444_444_4,
    0.239_314_335_249_683_2,
    0.118_463_442_528_094_5,
];

/// Which axial strain measure an element uses (the paper's formula lost a symbol).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StrainMeasure {
    /// eps = 1/2 (r_x . r_x - 1): Gerstmayr & Shabana, Chrono.
    Green,
    /// eps = |r_x| - 1: Hooke's law on the engineering strain, as in Irvine's catenary.
    Engineering,
}

/// Per-element material parameters, in the kernel's number type.
#[derive(Clone, Copy, Debug)]
pub struct ElementParams<T> {
    /// Stress-free length L0 [m].
    pub l0: T,
    /// Axial stiffness EA [N].
    pub ea: T,
    /// Bending stiffness EI [N m^2] (ignored when the kernel runs without bending).
    pub ei: T,
    /// Kelvin-Voigt retardation time of the axial strain [s].
    pub beta_axial: T,
    /// Kelvin-Voigt retardation time of the curvature [s].
    pub beta_bending: T,
    /// 1 for a tension-only (slack-capable) cable, 0 for the paper's bilateral element.
    pub tension_only: T,
    /// 1 for the material curvature |r_x x r_xx| / |r_x|^2, 0 for the Frenet curvature
    /// |r_x x r_xx| / |r_x|^3 ([`CurvatureMeasure`]); a number, not a switch, so SIMD
    /// lanes of different groups share one code path.
    pub material_curvature: T,
}

/// Which curvature the bending energy 1/2 EI kappa^2 uses (per group).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CurvatureMeasure {
    /// kappa = |r_x x r_xx| / |r_x|^3: the geometric (Frenet) curvature of the current
    /// curve, per unit current length (hoopsim's original measure).
    #[default]
    Frenet,
    /// kappa = |r_x x r_xx| / |r_x|^2: the rate of turn of the tangent per unit of
    /// material (stress-free) length, as in Exudyn's ANCF cable; differs from Frenet by
    /// the stretch |r_x|.
    Material,
}

impl CurvatureMeasure {
    /// The kernel's `material_curvature` number.
    pub fn flag(self) -> f64 {
        match self {
            CurvatureMeasure::Frenet => 0.0,
            CurvatureMeasure::Material => 1.0,
        }
    }
}

/// What one element evaluation produces.
#[derive(Clone, Copy, Debug)]
pub struct ElementOutput<T> {
    /// Generalized internal force (elastic + damping) on [r_a, r_a,x, r_b, r_b,x]: -dU/de - dR/de-dot.
    pub force: [[T; 3]; 4],
    /// Mean over the Gauss points of the axial force transmitted by the section [N]
    /// (for Green strain N |r_x|, for engineering strain N; N includes damping).
    pub tension: T,
    /// Elastic strain energy of the element [J].
    pub energy: T,
    /// Power dissipated by Kelvin-Voigt damping [W] (never negative).
    pub dissipation: T,
}

#[inline(always)]
pub(crate) fn dot<T: Real>(a: [T; 3], b: [T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Linear combination ka a + kb b + kc c of three 3-vectors.
#[inline(always)]
pub(crate) fn comb<T: Real>(ka: T, a: [T; 3], kb: T, b: [T; 3], kc: T, c: [T; 3]) -> [T; 3] {
    [
        ka * a[0] + kb * b[0] + kc * c[0],
        ka * a[1] + kb * b[1] + kc * c[1],
        ka * a[2] + kb * b[2] + kc * c[2],
    ]
}

#[inline(always)]
fn axpy<T: Real>(acc: &mut [T; 3], k: T, v: [T; 3]) {
    acc[0] += k * v[0];
    acc[1] += k * v[1];
    acc[2] += k * v[2];
}

/// Shape-function derivative coefficients at a Gauss point. With delta = (r_a - r_b) / L0:
/// r_x = a delta + b r_a,x + c r_b,x and L0 r_xx = A delta + B r_a,x + C r_b,x.
pub(crate) struct PointCoefficients {
    pub(crate) a: f64,
    pub(crate) b: f64,
    pub(crate) c: f64,
    pub(crate) big_a: f64,
    pub(crate) big_b: f64,
    pub(crate) big_c: f64,
}

#[inline(always)]
pub(crate) fn coefficients(xi: f64) -> PointCoefficients {
    PointCoefficients {
        a: 6.0 * xi * xi - 6.0 * xi,
        b: 1.0 - 4.0 * xi + 3.0 * xi * xi,
        c: 3.0 * xi * xi - 2.0 * xi,
        big_a: 12.0 * xi - 6.0,
        big_b: 6.0 * xi - 4.0,
        big_c: 6.0 * xi - 2.0,
    }
}

/// The generalized force on [r_a, r_a,x, r_b, r_b,x] from the Gauss-weighted stresses
/// accumulated against delta = (r_a - r_b) / L0, r_a,x and r_b,x (per unit L0: the
/// slope coordinates carry the factor L0 of their shape functions, delta's 1/L0 cancels
/// the integration's L0).
#[inline(always)]
pub(crate) fn generalized_force<T: Real>(
    g_delta: [T; 3],
    g_a: [T; 3],
    g_b: [T; 3],
    l0: T,
) -> [[T; 3]; 4] {
    let mut force = [[T::splat(0.0); 3]; 4];
    for i in 0..3 {
        force[0][i] = -g_delta[i];
        force[1][i] = -l0 * g_a[i];
        force[2][i] = g_delta[i];
        force[3][i] = -l0 * g_b[i];
    }
    force
}

/// Evaluates one element (or one element per SIMD lane).
///
/// `GREEN` selects the strain measure, `BENDING` whether the curvature energy is included;
/// both are compile-time so every lane of a SIMD batch runs the same code path.
#[inline(always)]
pub fn element_forces<T: Real, const GREEN: bool, const BENDING: bool>(
    e: &[[T; 3]; 4],
    ed: &[[T; 3]; 4],
    p: &ElementParams<T>,
) -> ElementOutput<T> {
    element_forces_with::<T, GREEN, BENDING, true>(e, ed, p)
}

/// [`element_forces`] with the bending Kelvin-Voigt term as a compile-time switch.
/// `BEND_DAMPING = false` is for elements whose `beta_bending` is 0: the term is then
/// exactly zero (0 x finite / positive), so skipping it (a division per Gauss point)
/// gives the same bits for every finite state.
#[inline(always)]
pub fn element_forces_with<
    T: Real,
    const GREEN: bool,
    const BENDING: bool,
    const BEND_DAMPING: bool,
>(
    e: &[[T; 3]; 4],
    ed: &[[T; 3]; 4],
    p: &ElementParams<T>,
) -> ElementOutput<T> {
    let zero = T::splat(0.0);
    let one = T::splat(1.0);
    let inv_l0 = one / p.l0;
    let sub = |u: [T; 3], v: [T; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
    let scale = |k: T, u: [T; 3]| [k * u[0], k * u[1], k * u[2]];
    let delta = scale(inv_l0, sub(e[0], e[2]));
    let delta_d = scale(inv_l0, sub(ed[0], ed[2]));
    // Generalized stresses accumulated against delta, r_a,x and r_b,x.
    let mut g_delta = [zero; 3];
    let mut g_a = [zero; 3];
    let mut g_b = [zero; 3];
    let mut tension = zero;
    let mut energy = zero;
    let mut dissipation = zero;
    let half = T::splat(0.5);
    let bend_reg = T::splat(1e-12) * inv_l0 * inv_l0;
    for (&xi, &w) in GAUSS_XI.iter().zip(GAUSS_W.iter()) {
        let k = coefficients(xi);
        let (ka, kb, kc) = (T::splat(k.a), T::splat(k.b), T::splat(k.c));
        let wt = T::splat(w);
        let rx = comb(ka, delta, kb, e[1], kc, e[3]);
        let rxd = comb(ka, delta_d, kb, ed[1], kc, ed[3]);
        let rx2 = dot(rx, rx);
        // Axial part: eps, its rate, and d eps / d r_x = s_dir * r_x.
        let (eps, eps_rate, s_dir, stretch) = if GREEN {
            let eps = half * (rx2 - one);
            (eps, dot(rx, rxd), one, rx2.sqrt())
        } else {
            let s = rx2.sqrt();
            let inv_s = one / s;
            (s - one, dot(rx, rxd) * inv_s, inv_s, s)
        };
        let active = one - p.tension_only + p.tension_only * eps.step();
        let n_el = p.ea * eps * active;
        let n_damp = p.ea * p.beta_axial * eps_rate * active;
        let n = n_el + n_damp;
        tension += wt * if GREEN { n * stretch } else { n };
        energy += wt * half * n_el * eps;
        dissipation += wt * n_damp * eps_rate;
        // p = dW/dr_x, m = dW/dr_xx (m scaled by L0 below through the big coefficients).
        let mut pv = scale(n * s_dir, rx);
        let mut mv = [zero; 3];
        if BENDING {
            let (kba, kbb, kbc) = (T::splat(k.big_a), T::splat(k.big_b), T::splat(k.big_c));
            let rxx = scale(inv_l0, comb(kba, delta, kbb, e[1], kbc, e[3]));
            let rxxd = scale(inv_l0, comb(kba, delta_d, kbb, ed[1], kbc, ed[3]));
            let c = cross(rx, rxx);
            let cc = dot(c, c);
            let ginv = one / rx2;
            // kappa^2 = cc g^-p with g = |r_x|^2: p = 3 (Frenet) or 2 (material, m = 1);
            // g^-p = g^-3 (1 + m (g - 1)) is exactly g^-3 for m = 0.
            let m = p.material_curvature;
            let gpinv = ginv * ginv * ginv * (one + m * (rx2 - one));
            let k2 = cc * gpinv;
            // Gradients of kappa^2 (smooth at kappa = 0, unlike kappa itself):
            // d/dr_x = 2 g^-p (r_xx x c) - 2 p kappa^2 r_x / g, d/dr_xx = 2 g^-p (c x r_x).
            let two_gp = T::splat(2.0) * gpinv;
            let mut dk_drx = scale(two_gp, cross(rxx, c));
            let two_p = T::splat(6.0) - T::splat(2.0) * m;
            axpy(&mut dk_drx, -(two_p * k2 * ginv), rx);
            let dk_drxx = scale(two_gp, cross(c, rx));
            // Elastic: 1/2 EI dk2; damping: Rayleigh R = beta EI k2dot^2 / (8 (k2 + reg)).
            let coef = if BEND_DAMPING {
                let k2_rate = dot(dk_drx, rxd) + dot(dk_drxx, rxxd);
                let d = p.beta_bending * p.ei * k2_rate / (T::splat(4.0) * (k2 + bend_reg));
                dissipation += wt * d * k2_rate;
                half * p.ei + d
            } else {
                half * p.ei
            };
            axpy(&mut pv, coef, dk_drx);
            mv = scale(coef, dk_drxx);
            energy += wt * half * p.ei * k2;
        }
        let m_l = scale(inv_l0, mv);
        let (kba, kbb, kbc) = (T::splat(k.big_a), T::splat(k.big_b), T::splat(k.big_c));
        for i in 0..3 {
            g_delta[i] += wt * (ka * pv[i] + kba * m_l[i]);
            g_a[i] += wt * (kb * pv[i] + kbb * m_l[i]);
            g_b[i] += wt * (kc * pv[i] + kbc * m_l[i]);
        }
    }
    let l0 = p.l0;
    ElementOutput {
        force: generalized_force(g_delta, g_a, g_b, l0),
        tension,
        energy: energy * l0,
        dissipation: dissipation * l0,
    }
}

/// Runtime dispatch over the two compile-time switches, for scalar callers and tests.
pub fn element_forces_dyn<T: Real>(
    e: &[[T; 3]; 4],
    ed: &[[T; 3]; 4],
    p: &ElementParams<T>,
    strain: StrainMeasure,
    bending: bool,
) -> ElementOutput<T> {
    match (strain, bending) {
        (StrainMeasure::Green, true) => element_forces::<T, true, true>(e, ed, p),
        (StrainMeasure::Green, false) => element_forces::<T, true, false>(e, ed, p),
        (StrainMeasure::Engineering, true) => element_forces::<T, false, true>(e, ed, p),
        (StrainMeasure::Engineering, false) => element_forces::<T, false, false>(e, ed, p),
    }
}

/// Hermite shape functions S1..S4 at xi (docs/model.md section 3).
pub fn shape_functions(xi: f64, l0: f64) -> [f64; 4] {
    let (x2, x3) = (xi * xi, xi * xi * xi);
    [
        1.0 - 3.0 * x2 + 2.0 * x3,
        l0 * (xi - 2.0 * x2 + x3),
        3.0 * x2 - 2.0 * x3,
        l0 * (-x2 + x3),
    ]
}

/// Axial strain and curvature at every Gauss point (for identity tests and reports).
pub fn gauss_point_strains(e: &[[f64; 3]; 4], l0: f64, strain: StrainMeasure) -> [(f64, f64); 5] {
    gauss_point_strains_with(e, l0, strain, CurvatureMeasure::Frenet)
}

/// [`gauss_point_strains`] with the curvature measure given.
pub fn gauss_point_strains_with(
    e: &[[f64; 3]; 4],
    l0: f64,
    strain: StrainMeasure,
    curvature: CurvatureMeasure,
) -> [(f64, f64); 5] {
    let inv = 1.0 / l0;
    let delta = [
        (e[0][0] - e[2][0]) * inv,
        (e[0][1] - e[2][1]) * inv,
        (e[0][2] - e[2][2]) * inv,
    ];
    let mut out = [(0.0, 0.0); 5];
    for (g, &xi) in GAUSS_XI.iter().enumerate() {
        let k = coefficients(xi);
        let rx = comb(k.a, delta, k.b, e[1], k.c, e[3]);
        let rxx = comb(
            k.big_a * inv,
            delta,
            k.big_b * inv,
            e[1],
            k.big_c * inv,
            e[3],
        );
        let rx2 = dot(rx, rx);
        let eps = match strain {
            StrainMeasure::Green => 0.5 * (rx2 - 1.0),
            StrainMeasure::Engineering => rx2.sqrt() - 1.0,
        };
        let c = cross(rx, rxx);
        let denominator = match curvature {
            CurvatureMeasure::Frenet => rx2 * rx2.sqrt(),
            CurvatureMeasure::Material => rx2,
        };
        out[g] = (eps, dot(c, c).sqrt() / denominator);
    }
    out
}

/// The element's consistent mass matrix factor (paper Eq. 12 / docs/model.md): M_e = this (x) I3.
pub fn consistent_mass(rho_a: f64, l0: f64) -> [[f64; 4]; 4] {
    let m = rho_a * l0 / 420.0;
    let l = l0;
    [
        [156.0 * m, 22.0 * l * m, 54.0 * m, -13.0 * l * m],
        [
            22.0 * l * m,
            4.0 * l * l * m,
            13.0 * l * m,
            -3.0 * l * l * m,
        ],
        [54.0 * m, 13.0 * l * m, 156.0 * m, -22.0 * l * m],
        [
            -13.0 * l * m,
            -3.0 * l * l * m,
            -22.0 * l * m,
            4.0 * l * l * m,
        ],
    ]
}

/// HRZ lumped mass diagonal: translations m/2, gradients m L0^2 / 78.
pub fn lumped_mass(rho_a: f64, l0: f64) -> [f64; 4] {
    let m = rho_a * l0;
    [m / 2.0, m * l0 * l0 / 78.0, m / 2.0, m * l0 * l0 / 78.0]
}

/// Consistent nodal load of a uniform force per unit length q over the element:
/// int S_i dx = L0 [1/2, L0/12, 1/2, -L0/12].
pub fn consistent_line_load(l0: f64) -> [f64; 4] {
    [0.5 * l0, l0 * l0 / 12.0, 0.5 * l0, -l0 * l0 / 12.0]
}
