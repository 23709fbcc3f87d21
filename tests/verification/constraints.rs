//! Pins: eliminated pins with prescribed motion (the M_fp coupling), and penalty pins.

use super::common::*;

/// The eliminated-pin solve honours the coupling block: for random forces and random
/// prescribed accelerations, the accelerations returned satisfy the free rows of the full
/// system, (M a)_f = f_f, checked against the assembled M. Solving with the full M and then
/// overwriting the pinned accelerations (the pitfall of model.md section 4) fails this.
/// Tolerance: a Cholesky solve is backward stable, residual ~ 1e-15 cond(M) |f| with
/// cond(M) ~ 1e3 for these elements: 1e-10 relative.
#[test]
fn eliminated_pins_solve_the_free_rows_exactly() {
    for mass in ["consistent", "lumped"] {
        let text = scenario_text("cantilever.toml")
            .replace("[simulation]", &format!("[simulation]\nmass = \"{mass}\""));
        let prep = prepare(&text);
        let fixed = prep.model.fixed_mask();
        assert!(
            fixed.iter().filter(|f| **f).count() == 2,
            "clamp fixes a position and a gradient"
        );
        check_free_rows(&prep.model, mass, 1);
    }
}

/// The same residual check on nets large enough that the consistent factor is split into
/// two domains and a separator (net::mass): the arrow-form solve is exact too, with the
/// pinned ends' coupling, on a straight cable and on the crossed net.
#[test]
fn split_mass_factor_solves_the_free_rows_exactly() {
    let cable = hoopsim::bench::straight_cable_scenario(2048, true, "f64", "consistent", 1);
    check_free_rows(&prepare(&cable).model, "cable 2048", 2);
    let net = scenario_text("crossed_net.toml").replace("elements = 4", "elements = 16");
    check_free_rows(&prepare(&net).model, "crossed net", 2);
}

/// Random forces and prescribed accelerations; (M a)_f = f_f on the free rows.
fn check_free_rows(model: &hoopsim::net::model::NetModel, what: &str, domains: usize) {
    use hoopsim::net::mass::{MassSolver, assemble};
    let fixed = model.fixed_mask();
    let solver = MassSolver::<f64>::new(model, model.mass_kind, &fixed).unwrap();
    let found = solver.split().map_or(0, |s| s.domains.len());
    if model.mass_kind == hoopsim::scenario::MassKind::Consistent {
        assert_eq!(found, domains, "{what}: mass domains");
        if domains == 2 {
            assert!(!solver.split().unwrap().sep_slots.is_empty());
        }
    }
    let n = model.n_slots;
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let f: Vec<[f64; 3]> = (0..n).map(|_| [rnd(), rnd(), rnd()]).collect();
    let mut a = vec![[0.0; 3]; n];
    for s in 0..n {
        if fixed[s] {
            a[s] = [rnd() * 10.0, rnd() * 10.0, rnd() * 10.0];
        }
    }
    let mut rhs = f.clone();
    solver.subtract_coupling(&a, &mut rhs);
    solver.solve(&rhs, &mut a);
    let m = assemble(model, model.mass_kind);
    let mut ma = vec![[0.0; 3]; n];
    for (&(i, j), &v) in &m {
        for c in 0..3 {
            ma[i as usize][c] += v * a[j as usize][c];
            if i != j {
                ma[j as usize][c] += v * a[i as usize][c];
            }
        }
    }
    let mut worst: f64 = 0.0;
    for s in (0..n).filter(|&s| !fixed[s]) {
        for c in 0..3 {
            worst = worst.max((ma[s][c] - f[s][c]).abs());
        }
    }
    eprintln!("{what}: worst free-row residual {worst:.2e}");
    assert!(worst < 1e-10, "{what}: residual {worst}");
}

/// Both ends pinned with the same prescribed linear motion and the cable started with that
/// velocity: a rigid translation, which needs no force anywhere, so every node must stay
/// exactly on x0 + v t (to rounding of the accumulated updates, 1e-12 m over the run).
#[test]
fn prescribed_linear_motion_carries_cable_rigidly() {
    use hoopsim::solver::NetBackend;
    use hoopsim::solver::cpu::CpuBackend;
    let v = [0.3, -0.2, 0.5];
    let text = format!(
        r#"
[simulation]
duration = 0.05
[[material]]
name = "m"
EA = 1.0e4
EI = 1.0e-2
rhoA = 0.1
[[group]]
name = "g"
material = "m"
bending = true
[[cable]]
name = "c"
group = "g"
points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
elements = 8
[[pin]]
cable = "c"
at = 0.0
motion = {{ type = "linear", velocity = [{}, {}, {}] }}
[[pin]]
cable = "c"
at = 1.0
motion = {{ type = "linear", velocity = [{}, {}, {}] }}
"#,
        v[0], v[1], v[2], v[0], v[1], v[2]
    );
    let prep = prepare(&text);
    let model = &prep.model;
    let mut b = CpuBackend::<f64>::new(model, prep.dt, 2).unwrap();
    let v0: Vec<[f64; 3]> = (0..model.n_slots)
        .map(|s| if s < model.n_nodes { v } else { [0.0; 3] })
        .collect();
    b.set_state(&model.q0, &v0, 0.0, 0);
    b.advance(prep.steps).unwrap();
    let t = b.time();
    let worst = b
        .positions()
        .iter()
        .zip(&model.q0)
        .flat_map(|(x, x0)| (0..3).map(move |c| (x[c] - x0[c] - v[c] * t).abs()))
        .fold(0.0f64, f64::max);
    eprintln!(
        "rigid prescribed translation: worst deviation {worst:.2e} m after {} steps",
        prep.steps
    );
    assert!(worst < 1e-12, "deviation {worst} m");
}

/// Penalty pins of stiffness k instead of fixed ones. Each end yields axially by T/k, so
/// the string shortens by 2T/k and its tension drops to T' = T / (1 + 2 EA / (k l))
/// (99.01 N here, a 1% drop, a 0.5% frequency drop); the transverse end compliance adds
/// only ~2T/(k l) = 1e-5. Against f1 computed with T', the bound is 0.1%.
#[test]
fn penalty_pins_reproduce_taut_string() {
    let text = scenario_text("taut_string.toml").replace(
        "[[pin]]\ncable = \"s\"\nat = 0.0\n",
        "[[pin]]\ncable = \"s\"\nat = 0.0\nkind = \"penalty\"\nstiffness = 1.0e7\n",
    );
    let text = text.replace(
        "[[pin]]\ncable = \"s\"\nat = 1.0\n",
        "[[pin]]\ncable = \"s\"\nat = 1.0\nkind = \"penalty\"\nstiffness = 1.0e7\n",
    );
    assert_eq!(text.matches("penalty").count(), 2, "both pins patched");
    let prep = prepare(&text);
    assert!(
        prep.model
            .pins
            .iter()
            .all(|p| matches!(p.mode, hoopsim::net::model::PinMode::Penalty { .. }))
    );
    let node = probe_node(&prep, "mid");
    let s = sample_node(&prep, node, 2);
    let tt: Vec<f64> = s.iter().map(|x| x.0).collect();
    let z: Vec<f64> = s.iter().map(|x| x.1[2]).collect();
    let (f, _) = frequency_from_crossings(&tt, &z);
    let (t, ea, k, l) = (100.0f64, 1.0e5f64, 1.0e7f64, 2.0f64);
    let t_eff = t / (1.0 + 2.0 * ea / (k * l));
    let exact = 1.0 / (2.0 * l) * (t_eff / (0.01 / 1.001)).sqrt();
    let err = rel(f, exact);
    eprintln!(
        "taut string on penalty pins: f1 {f:.5} Hz vs {exact:.5} Hz (T' = {t_eff:.4} N), rel. error {err:.2e}"
    );
    assert!(err < 1e-3);
}
