//! Value checks of the antenna sections; same error style as the cable checks.

use super::antenna::MotorSpec;
use super::schema::Scenario;
use super::validate::{MAX_ELEMENTS, ScenarioError};
use std::f64::consts::{FRAC_PI_2, PI};

/// Most cells of a truss: the reduced-coordinate model is dense in n (docs/model.md section 1:
/// "n is small (12 to ~100)"); far beyond that a check alone would take minutes.
pub const MAX_CELLS: usize = 1000;

/// Elements the net generator makes for n cells, subdivision m and `tie_elements` per tie
/// (the formulas of `NetCounts`), computed without overflow.
fn generated_elements(n: usize, m: usize, tie_elements: usize) -> u128 {
    let (n, m, k) = (n as u128, m as u128, tie_elements as u128);
    let per_net = n * (3 * m * (m + 1) / 2).saturating_sub(2 * m);
    let boundary = 2 * n * m;
    let nodes_per_net = 1 + n * m * (m + 1) / 2;
    per_net * 2 + boundary + (nodes_per_net - n.min(nodes_per_net)) * k
}

fn push(errors: &mut Vec<ScenarioError>, key: &str, msg: String) {
    errors.push(ScenarioError::new(key, msg));
}

fn positive(errors: &mut Vec<ScenarioError>, key: &str, v: f64) {
    if !v.is_finite() || v <= 0.0 {
        push(
            errors,
            key,
            format!(
                "value {}; must be a finite number > 0",
                crate::net::admit::num(v)
            ),
        );
    }
}

fn non_negative(errors: &mut Vec<ScenarioError>, key: &str, v: f64) {
    if !v.is_finite() || v < 0.0 {
        push(
            errors,
            key,
            format!(
                "value {}; must be a finite number >= 0",
                crate::net::admit::num(v)
            ),
        );
    }
}

/// Checks `[truss]`, `[drive]`, `[net]`, `[coupling]` and `[fold]`.
pub fn validate_antenna(s: &Scenario, errors: &mut Vec<ScenarioError>) {
    if let Some(t) = &s.truss {
        if t.cells < 4 || t.cells % 2 == 1 {
            push(
                errors,
                "truss.cells",
                format!(
                    "value {}; must be even and >= 4 (adjacent cells shear in opposite senses, an odd ring cannot close)",
                    t.cells
                ),
            );
        } else if t.cells > MAX_CELLS {
            push(
                errors,
                "truss.cells",
                format!(
                    "value {}; must be at most {MAX_CELLS} (the truss model is dense in the number of cells)",
                    t.cells
                ),
            );
        }
        positive(errors, "truss.vertical_length", t.vertical_length);
        positive(errors, "truss.horizontal_length", t.horizontal_length);
        positive(errors, "truss.rod_density", t.rod_density);
        positive(errors, "truss.rod_diameter", t.rod_diameter);
        non_negative(errors, "truss.rod_inner_diameter", t.rod_inner_diameter);
        if t.rod_inner_diameter >= t.rod_diameter && t.rod_diameter > 0.0 {
            push(
                errors,
                "truss.rod_inner_diameter",
                format!(
                    "value {}; must be below rod_diameter = {}",
                    t.rod_inner_diameter, t.rod_diameter
                ),
            );
        }
        non_negative(errors, "truss.joint_mass", t.joint_mass);
        if !(t.theta0.is_finite() && t.theta0 > 0.0 && t.theta0 < FRAC_PI_2) {
            push(
                errors,
                "truss.theta0",
                format!("value {}; must lie in (0, pi/2) rad", t.theta0),
            );
        }
        if !(t.lock_angle.is_finite() && t.lock_angle > t.theta0 && t.lock_angle < PI) {
            push(
                errors,
                "truss.lock_angle",
                format!("value {}; must lie in (theta0, pi) rad", t.lock_angle),
            );
        }
        if s.net.is_some() && t.lock_angle.is_finite() && (t.lock_angle - FRAC_PI_2).abs() > 1e-9 {
            push(
                errors,
                "truss.lock_angle",
                format!(
                    "value {}; with a [net] it must be pi/2 (leave it out): the net is generated on the deployed state, which needs flat rims (all cells at the lock angle)",
                    t.lock_angle
                ),
            );
        }
        if !t.psi1.is_finite() {
            push(
                errors,
                "truss.psi1",
                format!("value {}; must be finite", t.psi1),
            );
        }
        for (i, b) in t.base.iter().enumerate() {
            if !b.is_finite() {
                push(
                    errors,
                    &format!("truss.base[{i}]"),
                    format!("value {b}; must be finite"),
                );
            }
        }
        positive(errors, "truss.closure_stiffness", t.closure_stiffness);
        non_negative(errors, "truss.closure_damping", t.closure_damping);
        non_negative(errors, "truss.joint_damping", t.joint_damping);
        positive(errors, "truss.lock_stiffness", t.lock_stiffness);
        non_negative(errors, "truss.lock_damping", t.lock_damping);
        if s.drive.is_none() {
            push(
                errors,
                "drive",
                "missing; a [truss] needs a [drive] table".into(),
            );
        }
    } else {
        for (present, key) in [(s.drive.is_some(), "drive"), (s.net.is_some(), "net")] {
            if present {
                push(errors, key, format!("[{key}] needs a [truss] table"));
            }
        }
    }
    if let Some(d) = &s.drive {
        non_negative(errors, "drive.spring_stiffness", d.spring_stiffness);
        if !d.spring_free_angle.is_finite() {
            push(
                errors,
                "drive.spring_free_angle",
                format!("value {}; must be finite", d.spring_free_angle),
            );
        }
        non_negative(errors, "drive.spring_damping", d.spring_damping);
        if !(d.spring_end.is_finite() && d.spring_end > 0.0 && d.spring_end <= PI) {
            push(
                errors,
                "drive.spring_end",
                format!("value {}; must lie in (0, pi] rad", d.spring_end),
            );
        }
        match &d.motor {
            MotorSpec::Constant { force } => non_negative(errors, "drive.motor.force", *force),
            MotorSpec::Ramp { force, ramp_time } => {
                non_negative(errors, "drive.motor.force", *force);
                positive(errors, "drive.motor.ramp_time", *ramp_time);
            }
            MotorSpec::Speed {
                speed,
                force_limit,
                gain,
            } => {
                positive(errors, "drive.motor.speed", *speed);
                non_negative(errors, "drive.motor.force_limit", *force_limit);
                positive(errors, "drive.motor.gain", *gain);
            }
        }
        if let Some(t0) = d.motor_start_time {
            non_negative(errors, "drive.motor_start_time", t0);
        }
        positive(errors, "drive.stall_speed", d.stall_speed);
        non_negative(errors, "drive.stall_after", d.stall_after);
        non_negative(errors, "drive.stall_hold", d.stall_hold);
        positive(errors, "drive.pulley_radius", d.pulley_radius);
        non_negative(errors, "drive.friction_factor", d.friction_factor);
        non_negative(errors, "drive.bearing_diameter", d.bearing_diameter);
        let f = d.friction_factor * d.bearing_diameter;
        if let Some(sc) = &d.friction_scatter {
            let pulleys = s.truss.as_ref().map(|t| t.cells.saturating_sub(1));
            if let Some(p) = pulleys.filter(|p| *p != sc.len()) {
                push(
                    errors,
                    "drive.friction_scatter",
                    format!(
                        "{} values; give one per pulley: truss.cells - 1 = {p}",
                        sc.len()
                    ),
                );
            }
            for (k, x) in sc.iter().enumerate() {
                let key = format!("drive.friction_scatter[{k}]");
                non_negative(errors, &key, *x);
                if x.is_finite() && *x >= 0.0 && f * x >= d.pulley_radius {
                    push(
                        errors,
                        &key,
                        format!(
                            "value {x}: f * factor = {} m is not below pulley_radius = {} m",
                            f * x,
                            d.pulley_radius
                        ),
                    );
                }
            }
        }
        if f.is_finite()
            && d.pulley_radius.is_finite()
            && d.pulley_radius > 0.0
            && f >= d.pulley_radius
        {
            push(
                errors,
                "drive.friction_factor",
                format!(
                    "f = friction_factor * bearing_diameter = {f} m is not below pulley_radius = {} m: the pulley attenuation (R - f cos(beta/2)) / (R + f cos(beta/2)) would leave (0, 1]",
                    d.pulley_radius
                ),
            );
        }
    }
    if let Some(n) = &s.net {
        positive(errors, "net.focal_length_front", n.focal_length_front);
        positive(errors, "net.focal_length_rear", n.focal_length_rear);
        if n.subdivision == 0 {
            push(
                errors,
                "net.subdivision",
                "value 0; must be an integer >= 1".into(),
            );
        }
        if n.tie_elements == 0 {
            push(
                errors,
                "net.tie_elements",
                "value 0; must be an integer >= 1".into(),
            );
        }
        if let Some(t) = &s.truss
            && n.subdivision > 0
            && n.tie_elements > 0
        {
            let total = generated_elements(t.cells, n.subdivision, n.tie_elements);
            if total > MAX_ELEMENTS as u128 {
                let ties_alone = generated_elements(t.cells, n.subdivision, 1);
                let key = if n.tie_elements > 1 && ties_alone <= MAX_ELEMENTS as u128 {
                    "net.tie_elements"
                } else {
                    "net.subdivision"
                };
                let value = if key == "net.tie_elements" {
                    n.tie_elements
                } else {
                    n.subdivision
                };
                push(
                    errors,
                    key,
                    format!(
                        "value {value} gives {total} net elements (cells = {}, subdivision = {}, tie_elements = {}); the scenario must mesh at most {MAX_ELEMENTS} elements",
                        t.cells, n.subdivision, n.tie_elements
                    ),
                );
            }
        }
        // The nets bulge towards each other: the front apex must stay above the rear apex
        // in the deployed state (the generator refuses it otherwise; here the key is named).
        if let Some(t) = &s.truss {
            let (ff, fr, l1, l2) = (
                n.focal_length_front,
                n.focal_length_rear,
                t.vertical_length,
                t.horizontal_length,
            );
            let valid = [ff, fr, l1, l2].iter().all(|x| x.is_finite() && *x > 0.0)
                && t.cells >= 4
                && t.cells <= MAX_CELLS;
            if valid {
                let r = l2 / (2.0 * (PI / t.cells as f64).sin());
                let (sag_f, sag_r) = (r * r / (4.0 * ff), r * r / (4.0 * fr));
                let d = n.offset;
                // Offset front net: the least front - rear height over the aperture.
                let (least, dx) = crate::net::generator::least_gap_of(ff, fr, d, l1, r);
                if d.is_finite() && d > 0.0 && least <= 0.0 {
                    push(
                        errors,
                        "net.offset",
                        format!(
                            "value {d} m brings the offset front net down to the rear net (least front - rear height {least:.6} m at {dx:.6} m from the centre along x; rim radius {r:.6} m, truss height truss.vertical_length = {l1} m, focal lengths {ff} and {fr} m); lower the offset or lengthen the focal lengths"
                        ),
                    );
                }
                if sag_f + sag_r >= l1 {
                    push(
                        errors,
                        "net.focal_length_front",
                        format!(
                            "value {ff} m with net.focal_length_rear = {fr} m: the sags R^2/(4 F_f) = {sag_f:.6} m and R^2/(4 F_r) = {sag_r:.6} m (rim radius R = {r:.6} m) reach the truss height truss.vertical_length = {l1} m, so the front apex would lie at or below the rear apex; lengthen the focal lengths or the verticals"
                        ),
                    );
                }
            }
        }
        if !(n.offset.is_finite() && n.offset >= 0.0) {
            push(
                errors,
                "net.offset",
                format!(
                    "value {}; must be a finite distance >= 0 m (0: a centred reflector)",
                    n.offset
                ),
            );
        }
        for (key, v) in [
            ("net.tension_front", n.tension_front),
            ("net.tension_rear", n.tension_rear),
            ("net.tension_tie", n.tension_tie),
            ("net.tension_boundary", n.tension_boundary),
            ("net.anchor_damping", n.anchor_damping),
        ] {
            non_negative(errors, key, v);
        }
        if n.form_finding {
            // Force density q = T / l: a net without it is held by its ties alone, and
            // form-finding pulls its free nodes onto the ties' other ends (zero-length ties).
            for (key, v) in [
                ("net.tension_front", n.tension_front),
                ("net.tension_rear", n.tension_rear),
            ] {
                if v == 0.0 {
                    push(
                        errors,
                        key,
                        "value 0; must be > 0 with net.form_finding = true (without force density the net's free nodes are pulled onto the ties' other ends); set form_finding = false for a net stress-free as generated".into(),
                    );
                }
            }
        }
        positive(errors, "net.anchor_stiffness", n.anchor_stiffness);
        for (key, g) in [
            ("net.group_front", &n.group_front),
            ("net.group_rear", &n.group_rear),
            ("net.group_tie", &n.group_tie),
            ("net.group_boundary", &n.group_boundary),
        ] {
            if !s.groups.iter().any(|x| &x.name == g) {
                push(errors, key, format!("no [[group]] named \"{g}\""));
            }
        }
    }
    if s.coupling.substeps == 0 {
        push(
            errors,
            "coupling.substeps",
            "value 0; must be an integer >= 1".into(),
        );
    }
    positive(errors, "fold.rate", s.fold.rate);
    non_negative(errors, "fold.net_damping", s.fold.net_damping);
    non_negative(errors, "fold.settle", s.fold.settle);
}
