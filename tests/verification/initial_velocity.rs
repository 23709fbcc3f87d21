//! `[[initial_velocity]]`: a free cable launched with a linear velocity field flies as the
//! closed form says (rigid translation and rotation), and its initial kinetic energy is
//! the rigid body's.

use super::common::*;

/// A free straight cable of length 1 on the x axis, centred at the origin, 8 elements,
/// launched with the field `field` (TOML keys of one `[[initial_velocity]]`).
fn free_cable(field: &str, mass: &str, duration: f64) -> String {
    format!(
        r#"[simulation]
duration = {duration}
mass = "{mass}"

[output]
positions_interval = 0

[[material]]
name = "m"
EA = 1.0e6
EI = 1.0e-2
rhoA = 0.1

[[group]]
name = "g"
material = "m"
bending = true

[[cable]]
name = "c"
group = "g"
points = [[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]]
elements = 8

[[initial_velocity]]
cable = "c"
{field}
"#
    )
}

/// Largest distance of the nodes from the rigid motion `rigid(x0, t)` while the backend
/// runs to the end, sampled every 500 substeps.
fn deviation_from(
    prep: &hoopsim::solver::run::Prepared,
    rigid: impl Fn([f64; 3], f64) -> [f64; 3],
) -> f64 {
    let mut backend = prep.cpu_backend().expect("backend");
    let x0: Vec<[f64; 3]> = prep.model.q0[..prep.model.n_nodes].to_vec();
    let mut worst = 0.0f64;
    while backend.steps_taken() < prep.steps {
        let n = 500.min(prep.steps - backend.steps_taken());
        backend.advance(n).expect("stable run");
        let t = backend.time();
        for (x, p) in backend.positions().iter().zip(&x0) {
            let r = rigid(*p, t);
            let d = ((x[0] - r[0]).powi(2) + (x[1] - r[1]).powi(2) + (x[2] - r[2]).powi(2)).sqrt();
            worst = worst.max(d);
        }
    }
    worst
}

/// Constant velocity: every node moves as x0 + v t. The strain-free cable carries no force
/// at all (its gradients stay exactly unit), so the only error is the round-off of
/// q += dt v over ~1e4 steps (~1e-12 m); 1e-9 m is far above it and far below any force
/// effect. The kinetic energy is 1/2 m |v|^2 for either mass matrix (both are exact on a
/// constant field) to round-off.
#[test]
fn constant_velocity_is_rigid_translation() {
    let v = [1.0, -2.0, 0.5];
    for mass in ["consistent", "lumped"] {
        let prep = prepare(&free_cable("velocity = [1.0, -2.0, 0.5]", mass, 0.1));
        let mut backend = prep.cpu_backend().expect("backend");
        let ke = backend.energies().kinetic;
        let exact_ke = 0.5 * 0.1 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        assert!(rel(ke, exact_ke) < 1e-12, "{mass}: KE {ke} vs {exact_ke}");
        let d = deviation_from(&prep, |x, t| [0, 1, 2].map(|c| x[c] + v[c] * t));
        eprintln!("translation ({mass} mass): largest node deviation {d:.2e} m");
        assert!(
            d < 1e-9,
            "{mass}: nodes left the rigid translation by {d} m"
        );
    }
}

/// Translation plus rotation at omega = 2 rad/s about z through the origin
/// (W = omega [e_z]x): r(x0, t) = v0 t + R(omega t) x0. A real cable must stretch to
/// supply the centripetal force: the steady tension peaks at rhoA omega^2 L^2 / 8 =
/// 0.05 N, a strain of 5e-8, and starting unstrained it overshoots to at most twice that.
/// The tip (0.5 m out) so moves at most 2 * 5e-8 * 0.5 = 5e-8 m radially, and the
/// moment of inertia changes by at most 2e-7 relative, which shifts the angle by at
/// most 2e-7 * omega t = 4e-7 rad at t = 1 s (2e-7 m at the tip). Symplectic Euler
/// conserves the angular momentum exactly and its phase error on the slow rotation is
/// ~ (omega dt)^2, negligible. So the deviation is bounded by ~3e-7 m; the test allows
/// 1e-6 m (a fraction 2e-6 of the half-length), while a wrong gradient rate (W r_x
/// missing) bends the cable by order omega t * L, 1e6 times more.
/// The consistent kinetic energy at t = 0 is exactly the rigid body's, 1/2 m |v0|^2 +
/// 1/2 (m L^2 / 12) omega^2 (the Hermite interpolation reproduces a linear field).
#[test]
fn linear_field_is_rigid_translation_and_rotation() {
    let (omega, v0, m, l) = (2.0f64, [0.3, 0.0, 0.1], 0.1f64, 1.0f64);
    let field = format!(
        "velocity = [{}, {}, {}]\nvelocity_gradient = [[0.0, {}, 0.0], [{omega}, 0.0, 0.0], [0.0, 0.0, 0.0]]",
        v0[0], v0[1], v0[2], -omega
    );
    let prep = prepare(&free_cable(&field, "consistent", 1.0));
    let mut backend = prep.cpu_backend().expect("backend");
    let ke = backend.energies().kinetic;
    let exact_ke =
        0.5 * m * (v0[0] * v0[0] + v0[2] * v0[2]) + 0.5 * m * l * l / 12.0 * omega * omega;
    assert!(rel(ke, exact_ke) < 1e-12, "KE {ke} vs rigid {exact_ke}");
    let d = deviation_from(&prep, |x, t| {
        let (s, c) = (omega * t).sin_cos();
        [
            v0[0] * t + c * x[0] - s * x[1],
            v0[1] * t + s * x[0] + c * x[1],
            v0[2] * t + x[2],
        ]
    });
    eprintln!("translation + rotation: largest node deviation {d:.2e} m over 1 s (0.32 turns)");
    assert!(d < 1e-6, "nodes left the rigid motion by {d} m");
}
