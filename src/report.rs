//! The `hoopsim check` report: what a scenario will cost before it runs.

use crate::solver::run::Prepared;
use std::fmt::Write;

/// Counts, mass, step bound, chosen step, steps and memory of a prepared scenario.
pub fn check_report(p: &Prepared) -> String {
    let m = &p.model;
    let mut s = String::new();
    let _ = writeln!(s, "scenario            {}", p.path);
    let _ = writeln!(s, "nodes               {}", m.n_nodes);
    let _ = writeln!(s, "slots (3 DOF each)  {}", m.n_slots);
    let _ = writeln!(s, "cables              {}", m.cables.len());
    let _ = writeln!(s, "elements            {}", m.elements.len());
    for (gi, g) in m.groups.iter().enumerate() {
        let n = m.elements.iter().filter(|e| e.group as usize == gi).count();
        let _ = writeln!(
            s,
            "  group {:<12} {n} elements, EA {:.4e} N, EI {:.4e} N m^2, rhoA {:.4e} kg/m, {:?} strain, bending {}, tension-only {}",
            g.name, g.ea, g.ei, g.rho_a, g.strain, g.bending, g.tension_only
        );
    }
    let _ = writeln!(s, "pinned slots        {}", m.pins.len());
    if !m.held.is_empty() {
        let _ = writeln!(
            s,
            "held components     {} (partial pins: cpu backend and implicit integrator only)",
            m.held.len()
        );
    }
    let _ = writeln!(s, "loads               {}", m.loads.len());
    let _ = writeln!(s, "probes              {}", m.probes.len());
    match &p.antenna {
        Some(a) => {
            let _ = writeln!(
                s,
                "total mass          {:.6e} kg (net {:.6e} kg, truss rods and joints {:.6e} kg)",
                m.total_mass() + a.truss.total_mass,
                m.total_mass(),
                a.truss.total_mass
            );
        }
        None => {
            let _ = writeln!(s, "total mass          {:.6e} kg", m.total_mass());
        }
    }
    if let Some(a) = &p.antenna {
        let g = &a.truss.geom;
        let _ = writeln!(
            s,
            "truss               {} cells, L1 {} m, L2 {} m, deployed diameter {:.6} m, {} root",
            g.n,
            g.l1,
            g.l2,
            2.0 * g.synchronous_radius(a.truss.lock_angle),
            if a.truss.floating {
                "floating"
            } else {
                "fixed"
            }
        );
    }
    if let (Some(a), Some(c), Some(net)) = (&p.antenna, &a_counts(p), &p.scenario.net) {
        let want = crate::net::generator::expected_counts(
            a.truss.geom.n,
            net.subdivision,
            net.tie_elements,
        );
        let agree = if *c == want {
            format!(
                "as the closed formulas give for n = {}, m = {}",
                a.truss.geom.n, net.subdivision
            )
        } else {
            format!("the closed formulas give {want:?}")
        };
        let _ = writeln!(
            s,
            "generated net       {} nodes per net; elements: front {}, rear {}, boundary {}, ties {} = {} ({agree})",
            c.nodes_per_net,
            c.front_elements,
            c.rear_elements,
            c.boundary_elements,
            c.tie_elements,
            c.total_elements,
        );
        let drop = a.anchor_drops.iter().cloned().fold(0.0f64, f64::max);
        let _ = writeln!(
            s,
            "net surfaces        F_front {} m, F_rear {} m, offset {} m (largest front standoff {:.6} m), form-finding {}",
            net.focal_length_front, net.focal_length_rear, net.offset, drop, net.form_finding
        );
        if let Some(acc) = crate::antenna::surface::design_state_accuracy(&p.scenario, a, &p.model)
        {
            let _ = writeln!(
                s,
                "front surface       {} deployed net, {} nodes: RMS {:.4e} m to the design paraboloid, {:.4e} m to the best fit (F = {:.4} m); half-path {:.4e} / {:.4e} m",
                if net.form_finding {
                    "form-found"
                } else {
                    "generated"
                },
                acc.nodes,
                acc.rms_design_m,
                acc.rms_best_fit_m,
                acc.best_fit_focal_length_m,
                acc.rms_design_half_path_m,
                acc.rms_best_fit_half_path_m
            );
        }
    }
    // Prepared factored this mass already, so the error arm is not expected here.
    let factor = crate::net::mass::MassSolver::<f64>::new(m, m.mass_kind, &m.fixed_mask())
        .map_or(0, |mass| mass.factor_len());
    let _ = writeln!(
        s,
        "mass matrix         {:?} ({} factor entries, {:.2} per free slot)",
        m.mass_kind,
        factor,
        factor as f64 / m.fixed_mask().iter().filter(|f| !**f).count().max(1) as f64
    );
    let _ = writeln!(
        s,
        "stable dt bound     {:.6e} s (omega_max {:.4e} rad/s, set by {})",
        p.stable.dt_max, p.stable.omega_max, p.stable.limited_by
    );
    s.push_str(&p.plan.report(p.scenario.simulation.integrator));
    for g in &p.mass_scaling {
        let _ = writeln!(
            s,
            "mass scaling        group {}: rhoA x {:.4e} (own bound {:.4e} s), added {:.4e} kg to its {:.4e} kg (+{:.2}% of the net)",
            g.group,
            g.factor,
            g.dt_before,
            g.added,
            g.mass,
            100.0 * g.added
                / (m.total_mass() - p.mass_scaling.iter().map(|x| x.added).sum::<f64>())
                    .max(f64::MIN_POSITIVE)
        );
    }
    let _ = writeln!(s, "chosen dt           {:.6e} s", p.dt);
    let _ = writeln!(s, "duration            {} s", p.duration);
    let o = &p.scenario.output;
    let raised = crate::record::cadence::raised_note(o.positions_interval, p.model.n_nodes).map_or(
        String::new(),
        |_| {
            format!(
                " (default raised for {} nodes: README \"Recording budget\")",
                p.model.n_nodes
            )
        },
    );
    let _ = writeln!(
        s,
        "recording cadence   scalars every {} s, /net/positions every {} s{raised}, /scene every {} s",
        o.interval, o.positions_interval, o.scene_interval
    );
    let _ = writeln!(s, "steps               {}", p.steps);
    if let Some(a) = &p.antenna {
        let _ = writeln!(
            s,
            "macro steps         {} (H = {:.6e} s, {} net substeps each)",
            p.steps / a.substeps.max(1) as u64,
            p.dt * a.substeps as f64,
            a.substeps
        );
    }
    let _ = writeln!(
        s,
        "element-steps       {:.4e}",
        p.steps as f64 * m.elements.len() as f64
    );
    let _ = writeln!(
        s,
        "memory estimate     {:.3} MiB",
        p.memory_estimate() as f64 / 1048576.0
    );
    let machine = crate::scenario::budget::machine_memory().map_or("unknown".to_string(), |b| {
        format!("{:.0} MiB", b as f64 / 1048576.0)
    });
    let _ = writeln!(
        s,
        "peak memory budget  {:.3} MiB for {} elements, {} slots (from the counts, before building; machine {machine})",
        p.budget.bytes as f64 / 1048576.0,
        p.budget.elements,
        p.budget.slots
    );
    s
}

/// The generated net's counts, when the scenario has an antenna with a net.
fn a_counts(p: &Prepared) -> Option<crate::net::generator::NetCounts> {
    p.antenna.as_ref().and_then(|a| a.net_counts)
}
