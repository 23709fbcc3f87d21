//! Energy of an undamped swinging cable over 10^5 steps of the real integrator.
//!
//! Symplectic Euler conserves a modified energy; with the synchronised velocity the
//! reported energy differs from it by O(dt^2), so |E - E0| stays bounded and shrinks about
//! fourfold when dt halves, and it does not grow. Bounds (stated, with measured values at
//! the time of writing in brackets): at the default step, 10^5 steps, |E - E0| < 1% of the
//! largest kinetic energy [0.78%]; its largest rise above E0 stays under the same bound
//! [0.39%]; halving dt over the same simulated time divides the largest deviation by at
//! least 3 [5.3, second order], which shows the deviation is discretisation error that
//! vanishes with dt, not a drift or an instability (either would not shrink that way).

use super::common::*;

/// (largest |E - E0|, largest E - E0, largest kinetic energy, steps) over a run.
fn deviation(safety: f64, span_steps_at_default: u64) -> (f64, f64, f64, u64) {
    let text = scenario_text("swinging_cable.toml").replace(
        "[simulation]",
        &format!("[simulation]\ndt_safety = {safety}"),
    );
    let prep = prepare(&text);
    let steps = (span_steps_at_default as f64 * 0.8 / safety).round() as u64;
    let mut b = prep.cpu_backend().unwrap();
    let e0 = b.energies();
    assert!(
        e0.kinetic < 1e-6,
        "starts at rest (synchronised KE {})",
        e0.kinetic
    );
    let (mut dev, mut up, mut ke_max) = (0.0f64, f64::NEG_INFINITY, 0.0f64);
    while b.steps_taken() < steps {
        b.advance(100).unwrap();
        let e = b.energies();
        ke_max = ke_max.max(e.kinetic);
        let d = e.mechanical() - e0.mechanical();
        dev = dev.max(d.abs());
        up = up.max(d);
    }
    (dev, up, ke_max, steps)
}

#[test]
fn undamped_swinging_cable_conserves_energy() {
    let (dev, up, ke_max, steps) = deviation(0.8, 100_000);
    let (dev_half, _, _, _) = deviation(0.4, 100_000);
    eprintln!(
        "swinging cable, {steps} steps: max KE {ke_max:.4e} J, max |E - E0| {dev:.3e} J ({:.2e} of KE), max rise {up:.2e} J; at dt/2 {dev_half:.3e} J (ratio {:.2})",
        dev / ke_max,
        dev / dev_half
    );
    assert!(steps >= 100_000);
    assert!(ke_max > 0.1, "the cable must actually swing (KE {ke_max})");
    assert!(dev < 1e-2 * ke_max);
    assert!(up < 1e-2 * ke_max, "energy grew by {up} J");
    assert!(
        dev / dev_half >= 3.0,
        "deviation does not shrink with dt: {dev} vs {dev_half}"
    );
}
