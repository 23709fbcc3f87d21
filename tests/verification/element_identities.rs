//! Identities of the ANCF cable element (model.md section 3 and 8).

use crate::support::rel;
use hoopsim::net::element::*;
use hoopsim::net::real::Real;
use wide::f64x4;

/// Deterministic pseudo-random numbers in [-1, 1) (xorshift), so failures reproduce.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn params(l0: f64, tension_only: bool) -> ElementParams<f64> {
    ElementParams {
        l0,
        ea: 1.0e4,
        ei: 2.0,
        beta_axial: 0.0,
        beta_bending: 0.0,
        tension_only: if tension_only { 1.0 } else { 0.0 },
        material_curvature: 0.0,
    }
}

/// A deformed (stretched, curved, twisted) element state near a straight one along x.
fn deformed(rng: &mut Rng, l0: f64) -> [[f64; 3]; 4] {
    let mut e = [
        [0.0, 0.0, 0.0],
        [1.02, 0.0, 0.0],
        [l0 * 1.02, 0.0, 0.0],
        [1.02, 0.0, 0.0],
    ];
    for v in e.iter_mut() {
        for x in v.iter_mut() {
            *x += 0.05 * rng.next();
        }
    }
    e
}

fn rotation(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = axis.map(|a| a / n);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

fn rotate(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

const KINDS: [(StrainMeasure, bool); 4] = [
    (StrainMeasure::Green, false),
    (StrainMeasure::Green, true),
    (StrainMeasure::Engineering, false),
    (StrainMeasure::Engineering, true),
];

fn max_abs(f: &[[f64; 3]; 4]) -> f64 {
    f.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// A stress-free straight element, rigidly placed anywhere, has zero elastic force.
/// Tolerance: the force is a sum of O(100) products of O(EA) terms on inputs rounded at
/// 1e-16, so 1e-10 EA is a bound with orders of margin, not a tuned number.
#[test]
fn rigid_placement_gives_zero_force() {
    let l0 = 0.7;
    let r = rotation([0.3, -1.0, 0.5], 1.1);
    let t = rotate(&r, [1.0, 0.0, 0.0]);
    let c = [3.0, -2.0, 5.0];
    let e = [
        c,
        t,
        [c[0] + l0 * t[0], c[1] + l0 * t[1], c[2] + l0 * t[2]],
        t,
    ];
    for (strain, bending) in KINDS {
        let out = element_forces_dyn(&e, &[[0.0; 3]; 4], &params(l0, false), strain, bending);
        assert!(
            max_abs(&out.force) < 1e-10 * 1e4,
            "{strain:?} bending {bending}: {:?}",
            out.force
        );
        assert!(out.energy.abs() < 1e-20 * 1e4);
    }
}

/// Frame invariance of a deformed element: translating leaves the force unchanged;
/// rotating rotates it (f(R e) = R f(e)), energy unchanged.
#[test]
fn rigid_motion_of_deformed_element_is_objective() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let l0 = 0.5;
    let r = rotation([1.0, 2.0, -0.5], 0.8);
    for (strain, bending) in KINDS {
        let e = deformed(&mut rng, l0);
        let p = params(l0, false);
        let base = element_forces_dyn(&e, &[[0.0; 3]; 4], &p, strain, bending);
        let mut moved = e;
        for k in [0, 2] {
            for c in 0..3 {
                moved[k][c] += [10.0, -3.0, 7.0][c];
            }
        }
        let shifted = element_forces_dyn(&moved, &[[0.0; 3]; 4], &p, strain, bending);
        let rotated_e = e.map(|v| rotate(&r, v));
        let rotated = element_forces_dyn(&rotated_e, &[[0.0; 3]; 4], &p, strain, bending);
        let scale = max_abs(&base.force);
        for k in 0..4 {
            let rf = rotate(&r, base.force[k]);
            for c in 0..3 {
                assert!((shifted.force[k][c] - base.force[k][c]).abs() < 1e-9 * scale);
                assert!((rotated.force[k][c] - rf[c]).abs() < 1e-9 * scale);
            }
        }
        assert!((rotated.energy - base.energy).abs() < 1e-10 * base.energy.abs());
    }
}

/// Rigid-body velocities (v = w x r, r_x-dot = w x r_x) are not damped: damping forces
/// and dissipation vanish for the objective Kelvin-Voigt rates.
#[test]
fn rigid_velocity_is_not_damped() {
    let mut rng = Rng(42);
    let l0 = 0.5;
    let w = [0.3, -1.2, 0.7];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    for (strain, bending) in KINDS {
        let e = deformed(&mut rng, l0);
        let ed = [
            cross(w, e[0]),
            cross(w, e[1]),
            cross(w, e[2]),
            cross(w, e[3]),
        ];
        let mut p = params(l0, false);
        p.beta_axial = 0.01;
        p.beta_bending = 0.02;
        let still = element_forces_dyn(&e, &[[0.0; 3]; 4], &p, strain, bending);
        let moving = element_forces_dyn(&e, &ed, &p, strain, bending);
        let scale = max_abs(&still.force);
        for k in 0..4 {
            for c in 0..3 {
                assert!((moving.force[k][c] - still.force[k][c]).abs() < 1e-9 * scale);
            }
        }
        assert!(moving.dissipation.abs() < 1e-9 * scale);
    }
}

/// Damping is dissipative and its power identity holds: with f_d = f(e, e-dot) - f(e, 0),
/// -e-dot . f_d equals the reported dissipation and is never negative.
#[test]
fn damping_power_matches_dissipation() {
    let mut rng = Rng(7);
    let l0 = 0.4;
    for (strain, bending) in KINDS {
        for _ in 0..20 {
            let e = deformed(&mut rng, l0);
            let ed = [[0.0; 3]; 4].map(|_| [rng.next(), rng.next(), rng.next()]);
            let mut p = params(l0, false);
            p.beta_axial = 0.01;
            p.beta_bending = 0.03;
            let a = element_forces_dyn(&e, &ed, &p, strain, bending);
            let b = element_forces_dyn(&e, &[[0.0; 3]; 4], &p, strain, bending);
            let mut power = 0.0;
            for k in 0..4 {
                for c in 0..3 {
                    power -= ed[k][c] * (a.force[k][c] - b.force[k][c]);
                }
            }
            assert!(a.dissipation >= 0.0);
            assert!((power - a.dissipation).abs() <= 1e-9 * a.dissipation.abs().max(1e-12));
        }
    }
}

/// A uniform stretch gives N = EA eps at every Gauss point; the end forces are the
/// tension along the axis and the gradient forces vanish.
#[test]
fn uniform_stretch_gives_ea_eps() {
    let l0 = 0.8;
    let s: f64 = 1.003;
    let t = [0.6, 0.0, 0.8];
    let e = [
        [0.0; 3],
        t.map(|x| x * s),
        t.map(|x| x * s * l0),
        t.map(|x| x * s),
    ];
    for strain in [StrainMeasure::Green, StrainMeasure::Engineering] {
        let eps_exact = match strain {
            StrainMeasure::Green => 0.5 * (s * s - 1.0),
            StrainMeasure::Engineering => s - 1.0,
        };
        for (eps, kappa) in gauss_point_strains(&e, l0, strain) {
            assert!(
                (eps - eps_exact).abs() < 1e-14,
                "{strain:?}: eps {eps} vs {eps_exact}"
            );
            assert!(kappa.abs() < 1e-12);
        }
        let out = element_forces_dyn(&e, &[[0.0; 3]; 4], &params(l0, false), strain, false);
        // Transmitted force: Green N |r_x|, engineering N.
        let n = 1.0e4 * eps_exact;
        let tension = match strain {
            StrainMeasure::Green => n * s,
            StrainMeasure::Engineering => n,
        };
        assert!(
            rel(out.tension, tension) < 1e-12,
            "{strain:?}: {} vs {tension}",
            out.tension
        );
        for c in 0..3 {
            assert!((out.force[0][c] - tension * t[c]).abs() < 1e-10 * tension);
            assert!((out.force[2][c] + tension * t[c]).abs() < 1e-10 * tension);
            assert!(out.force[1][c].abs() < 1e-10 * tension * l0);
            assert!(out.force[3][c].abs() < 1e-10 * tension * l0);
        }
        let energy = 0.5 * 1.0e4 * eps_exact * eps_exact * l0;
        assert!(rel(out.energy, energy) < 1e-12);
    }
}

/// A circular arc of radius R gives kappa = 1/R at every Gauss point, to the Hermite
/// interpolation error. Cubic Hermite interpolation of the arc has position error O(phi^4)
/// and second-derivative error O(phi^2), so the curvature error falls as phi^2 (about
/// 0.06 phi^2 here): checked at 0.2 rad (< 5e-3) and by the ratio 4 when the angle halves
/// (accepted 3.5 to 4.5, i.e. an observed order between 1.8 and 2.2).
#[test]
fn circular_arc_gives_inverse_radius() {
    let r = 2.5;
    let arc_error = |phi: f64| {
        let l0 = r * phi;
        // Arc-length parametrised: positions on the circle, unit tangents as gradients.
        let e = [
            [r, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [r * phi.cos(), r * phi.sin(), 0.0],
            [-phi.sin(), phi.cos(), 0.0],
        ];
        gauss_point_strains(&e, l0, StrainMeasure::Green)
            .iter()
            .map(|&(_, k)| (k * r - 1.0).abs())
            .fold(0.0f64, f64::max)
    };
    let e1 = arc_error(0.2);
    let e2 = arc_error(0.1);
    assert!(e1 < 5e-3, "kappa error {e1}");
    assert!(
        (3.5..=4.5).contains(&(e1 / e2)),
        "ratio {} (errors {e1}, {e2})",
        e1 / e2
    );
}

/// Both curvature measures on a stretched circular arc (radius R, |r_x| = s = 1.05): the
/// Frenet curvature is 1/R, the material one s/R, at every Gauss point
/// (`gauss_point_strains_with`) and in the kernel's bending energy 1/2 EI kappa^2 L0 (EA
/// = 0, so that is the whole energy). Tolerance: the Hermite interpolation error of the
/// arc, about 0.06 phi^2 in kappa (test above), is 6e-4 at phi = 0.1 rad, so 2e-3 on
/// kappa^2 bounds it; the two measures differ by s^2 - 1 = 10%, so neither passes for
/// the other.
#[test]
fn both_curvature_measures_on_a_stretched_arc() {
    let (r, s, phi) = (2.5f64, 1.05f64, 0.1f64);
    let l0 = r * phi / s;
    let e = [
        [r, 0.0, 0.0],
        [0.0, s, 0.0],
        [r * phi.cos(), r * phi.sin(), 0.0],
        [-s * phi.sin(), s * phi.cos(), 0.0],
    ];
    let ei = 3.0;
    for (measure, kappa) in [
        (CurvatureMeasure::Frenet, 1.0 / r),
        (CurvatureMeasure::Material, s / r),
    ] {
        for (g, (_, k)) in gauss_point_strains_with(&e, l0, StrainMeasure::Green, measure)
            .iter()
            .enumerate()
        {
            assert!(
                rel(*k, kappa) < 1e-3,
                "{measure:?} Gauss point {g}: kappa {k} vs {kappa}"
            );
        }
        let p = ElementParams {
            ea: 0.0,
            ei,
            material_curvature: measure.flag(),
            ..params(l0, false)
        };
        for strain in [StrainMeasure::Green, StrainMeasure::Engineering] {
            let u = element_forces_dyn(&e, &[[0.0; 3]; 4], &p, strain, true).energy;
            let exact = 0.5 * ei * kappa * kappa * l0;
            eprintln!("{measure:?} arc energy {u:.6e} J, closed form {exact:.6e} J");
            assert!(
                rel(u, exact) < 2e-3,
                "{measure:?} {strain:?}: U {u} vs {exact}"
            );
        }
    }
}

/// The mass matrix equals the paper's Eq. 12 (m_e times the printed fractions), and the
/// same matrix integrated from the shape functions by 5-point Gauss (exact for degree 6).
#[test]
fn mass_matrix_is_paper_eq12() {
    let (rho_a, l) = (1.7, 0.9);
    let me = rho_a * l;
    let paper = [
        [13.0 / 35.0, 11.0 / 210.0 * l, 9.0 / 70.0, -13.0 / 420.0 * l],
        [
            11.0 / 210.0 * l,
            l * l / 105.0,
            13.0 / 420.0 * l,
            -l * l / 140.0,
        ],
        [9.0 / 70.0, 13.0 / 420.0 * l, 13.0 / 35.0, -11.0 / 210.0 * l],
        [
            -13.0 / 420.0 * l,
            -l * l / 140.0,
            -11.0 / 210.0 * l,
            l * l / 105.0,
        ],
    ];
    let m = consistent_mass(rho_a, l);
    for i in 0..4 {
        for j in 0..4 {
            let mut q = 0.0;
            for (&xi, &w) in GAUSS_XI.iter().zip(GAUSS_W.iter()) {
                let s = shape_functions(xi, l);
                q += w * l * rho_a * s[i] * s[j];
            }
            assert!((m[i][j] - me * paper[i][j]).abs() < 1e-14, "({i},{j})");
            assert!((m[i][j] - q).abs() < 1e-14, "({i},{j}) quadrature");
        }
    }
}

/// The elastic force is minus the gradient of the strain energy (central differences),
/// for both strain measures, with and without bending, and for a tension-only element in
/// tension. Central differences with h = 1e-6 have truncation error ~ h^2 U''' ~ 1e-12 and
/// rounding ~ 1e-16 U / h ~ 1e-10 relative: 1e-6 of the largest force is a safe bound.
#[test]
fn force_is_minus_energy_gradient() {
    let mut rng = Rng(2024);
    let l0 = 0.6;
    for (tension_only, material) in [(false, 0.0), (true, 0.0), (false, 1.0), (true, 1.0)] {
        for (strain, bending) in KINDS {
            let e = deformed(&mut rng, l0);
            let p = ElementParams {
                material_curvature: material,
                ..params(l0, tension_only)
            };
            let f = element_forces_dyn(&e, &[[0.0; 3]; 4], &p, strain, bending).force;
            let h = 1e-6;
            let scale = max_abs(&f);
            for k in 0..4 {
                for c in 0..3 {
                    let (mut ep, mut em) = (e, e);
                    ep[k][c] += h;
                    em[k][c] -= h;
                    let up = element_forces_dyn(&ep, &[[0.0; 3]; 4], &p, strain, bending).energy;
                    let um = element_forces_dyn(&em, &[[0.0; 3]; 4], &p, strain, bending).energy;
                    let fd = -(up - um) / (2.0 * h);
                    assert!(
                        (fd - f[k][c]).abs() <= 1e-6 * scale, // <=: a slack tension-only state has f = fd = 0
                        "{strain:?} bending {bending} tension_only {tension_only} material curvature {material} dof ({k},{c}): fd {fd} vs {}",
                        f[k][c]
                    );
                }
            }
        }
    }
}

/// A slack tension-only element carries nothing; the bilateral one pushes back.
#[test]
fn tension_only_is_slack_in_compression() {
    let l0 = 1.0;
    let s = 0.99;
    let e = [[0.0; 3], [s, 0.0, 0.0], [s * l0, 0.0, 0.0], [s, 0.0, 0.0]];
    let slack = element_forces_dyn(
        &e,
        &[[0.0; 3]; 4],
        &params(l0, true),
        StrainMeasure::Engineering,
        false,
    );
    let stiff = element_forces_dyn(
        &e,
        &[[0.0; 3]; 4],
        &params(l0, false),
        StrainMeasure::Engineering,
        false,
    );
    assert_eq!(max_abs(&slack.force), 0.0);
    assert_eq!(slack.tension, 0.0);
    assert!(rel(stiff.tension, 1.0e4 * (s - 1.0)) < 1e-12);
}

/// SIMD lanes compute bit-identical results to the scalar kernel (same operation order,
/// no fused multiply-add), which is what makes the CPU backend thread-count independent.
#[test]
fn simd_lanes_match_scalar_bitwise() {
    let mut rng = Rng(99);
    let l0 = 0.3;
    let states: Vec<[[f64; 3]; 4]> = (0..4).map(|_| deformed(&mut rng, l0)).collect();
    let rates: Vec<[[f64; 3]; 4]> = (0..4)
        .map(|_| [[0.0; 3]; 4].map(|_| [rng.next(), rng.next(), rng.next()]))
        .collect();
    let mut p = params(l0, false);
    p.beta_axial = 0.01;
    p.beta_bending = 0.01;
    let lane = |x: &dyn Fn(usize) -> f64| f64x4::new([x(0), x(1), x(2), x(3)]);
    let mut e4 = [[f64x4::splat(0.0); 3]; 4];
    let mut ed4 = e4;
    for k in 0..4 {
        for c in 0..3 {
            e4[k][c] = lane(&|j| states[j][k][c]);
            ed4[k][c] = lane(&|j| rates[j][k][c]);
        }
    }
    let p4 = ElementParams {
        l0: <f64x4 as Real>::splat(p.l0),
        ea: <f64x4 as Real>::splat(p.ea),
        ei: <f64x4 as Real>::splat(p.ei),
        beta_axial: <f64x4 as Real>::splat(p.beta_axial),
        beta_bending: <f64x4 as Real>::splat(p.beta_bending),
        tension_only: <f64x4 as Real>::splat(0.0),
        material_curvature: <f64x4 as Real>::splat(0.0),
    };
    let out4 = element_forces::<f64x4, true, true>(&e4, &ed4, &p4);
    for j in 0..4 {
        let out = element_forces::<f64, true, true>(&states[j], &rates[j], &p);
        for k in 0..4 {
            for c in 0..3 {
                assert_eq!(
                    out4.force[k][c].to_array()[j].to_bits(),
                    out.force[k][c].to_bits()
                );
            }
        }
        assert_eq!(out4.energy.to_array()[j].to_bits(), out.energy.to_bits());
    }
}

/// f32 evaluation agrees with f64 to single-precision rounding: the force is a short sum
/// of products (about 10 roundings per term, error ~ 10 * 6e-8 relative to the largest
/// term); the largest term is the force scale, so 1e-5 of it bounds the difference.
#[test]
fn f32_agrees_with_f64() {
    let mut rng = Rng(5);
    let l0 = 0.5;
    for (strain, bending) in KINDS {
        let e = deformed(&mut rng, l0);
        let p = params(l0, false);
        let f64out = element_forces_dyn(&e, &[[0.0; 3]; 4], &p, strain, bending);
        let e32 = e.map(|v| v.map(|x| x as f32));
        let p32 = ElementParams {
            l0: l0 as f32,
            ea: 1.0e4f32,
            ei: 2.0,
            beta_axial: 0.0,
            beta_bending: 0.0,
            tension_only: 0.0,
            material_curvature: 0.0,
        };
        let f32out = element_forces_dyn(&e32, &[[0.0f32; 3]; 4], &p32, strain, bending);
        let scale = max_abs(&f64out.force);
        for k in 0..4 {
            for c in 0..3 {
                // Inputs rounded to f32 perturb the strain by ~6e-8 / eps: with eps ~ 0.05
                // and EA / force-scale ~ 1e4 / 5e2 the input rounding alone gives ~2e-5.
                assert!((f32out.force[k][c] as f64 - f64out.force[k][c]).abs() < 1e-4 * scale);
            }
        }
    }
}
