//! The time-history charts a recording supports (the table in the module doc of
//! `plot`), built from its topics: curves named by the schema's descriptions (plain words
//! with units), the deployment events as markers.

use super::series::{Events, cell_pen, minus_ring_mean, moving_average, moving_average_width};
use super::{Band, Chart, Curve, Panel, Pen, short};
use crate::record::read::{Recording, unit_of};

/// Description of a field in a topic's schema (the field name if it has none).
fn description(rec: &Recording, topic: &str, field: &str) -> String {
    rec.description(topic, field)
        .filter(|d| !d.is_empty())
        .unwrap_or_else(|| field.to_string())
}

/// "quantity [unit]" axis label from the unit of a field's description.
fn axis_label(rec: &Recording, topic: &str, field: &str, quantity: &str) -> String {
    match unit_of(&description(rec, topic, field)) {
        Some(u) => format!("{quantity} [{u}]"),
        None => quantity.to_string(),
    }
}

fn series(rec: &Recording, topic: &str, field: &str) -> Vec<(f64, f64)> {
    rec.series(topic, field).unwrap_or_default()
}

fn curve(label: impl Into<String>, points: Vec<(f64, f64)>, pen: Pen) -> Curve {
    Curve {
        label: label.into(),
        points,
        pen,
        dots: Vec::new(),
    }
}

/// The chart skeleton with the antenna's markers.
fn chart(name: &str, title: &str, panels: Vec<Panel>, ev: &Events) -> Chart {
    Chart {
        name: name.into(),
        title: title.into(),
        x_label: "time [s]".into(),
        panels,
        x_window: None,
        motor_start: ev.motor_start,
        lock_window: ev.lock_window(),
    }
}

fn panel(y_label: String, curves: Vec<Curve>) -> Panel {
    Panel {
        y_label,
        curves,
        bands: Vec::new(),
    }
}

/// One curve per cell of a `/truss/...` topic (fields `cell_1`...), each with a dot where
/// that cell locked.
fn cell_curves(rec: &Recording, topic: &str, ev: &Events) -> Vec<Curve> {
    rec.fields(topic)
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut c = curve(
                format!("cell {}", i + 1),
                series(rec, topic, f),
                cell_pen(i),
            );
            c.dots.extend(ev.lock_of(i + 1));
            c
        })
        .collect()
}

/// The per-cell charts: diagonal, theta, theta minus the ring mean, the lock-window zoom.
fn per_cell_charts(rec: &Recording, ev: &Events, out: &mut Vec<Chart>) {
    if let Some(first) = rec.fields("/truss/diagonal").first() {
        let label = axis_label(rec, "/truss/diagonal", first, "diagonal length");
        let curves = cell_curves(rec, "/truss/diagonal", ev);
        out.push(chart(
            "fig07_diagonal",
            "Diagonal length of each cell (cf. Fig. 7)",
            vec![panel(label, curves)],
            ev,
        ));
    }
    let Some(first) = rec.fields("/truss/theta").first().cloned() else {
        return;
    };
    let theta_label = axis_label(rec, "/truss/theta", &first, "theta");
    let theta = cell_curves(rec, "/truss/theta", ev);
    let cells: Vec<Vec<(f64, f64)>> = theta.iter().map(|c| c.points.clone()).collect();
    let mut deviation = theta.clone();
    for (c, d) in deviation.iter_mut().zip(minus_ring_mean(&cells, 1e3)) {
        c.points = d;
    }
    let dev_label = "theta minus the ring mean [mrad]".to_string();
    out.push(chart(
        "fig08_theta",
        "Cell angle theta of each cell (cf. Fig. 8)",
        vec![panel(theta_label.clone(), theta.clone())],
        ev,
    ));
    out.push(chart(
        "fig08a_theta_asynchrony",
        "Asynchrony: each cell's theta minus the mean over the ring",
        vec![panel(dev_label.clone(), deviation.clone())],
        ev,
    ));
    if let Some((a, b)) = ev.lock_window() {
        // Half the lock window (at least 0.1 s) either side: the approach and the settling.
        let pad = (0.5 * (b - a)).max(0.1);
        let mut zoom = chart(
            "fig08b_lock_window",
            &format!(
                "The locks: theta and its deviation from the ring mean, {} to {} s",
                short(a - pad),
                short(b + pad)
            ),
            vec![panel(theta_label, theta), panel(dev_label, deviation)],
            ev,
        );
        zoom.x_window = Some((a - pad, b + pad));
        out.push(zoom);
    }
}

/// A group's tension chart: the mean as recorded (faint) with its moving average (bold)
/// above; the band from the least to the most loaded element, with the mean, below.
fn tension_chart(rec: &Recording, groups: &[&str], name: &str, title: &str, ev: &Events) -> Chart {
    let mut upper = panel("mean tension [N]".into(), Vec::new());
    let mut lower = panel("tension [N]".into(), Vec::new());
    for (i, g) in groups.iter().enumerate() {
        let topic = format!("/tension/{g}");
        upper.y_label = axis_label(rec, &topic, "mean", "mean tension");
        lower.y_label = axis_label(rec, &topic, "max", "tension");
        let mean = series(rec, &topic, "mean");
        let colour = cell_pen(i).colour;
        let width = moving_average_width(&mean);
        let smooth = moving_average(&mean, width);
        let faint = Pen {
            alpha: 0.35,
            width: 1,
            ..Pen::solid(colour)
        };
        let avg_label = format!("{g}: mean, moving average over {} s", short(width));
        upper
            .curves
            .push(curve(format!("{g}: mean, as recorded"), mean, faint));
        upper
            .curves
            .push(curve(avg_label.clone(), smooth.clone(), Pen::solid(colour)));
        lower.bands.push(Band {
            label: format!("{g}: least to most loaded element"),
            lower: series(rec, &topic, "min"),
            upper: series(rec, &topic, "max"),
            colour,
        });
        lower
            .curves
            .push(curve(avg_label, smooth, Pen::solid(colour)));
    }
    chart(name, title, vec![upper, lower], ev)
}

fn tension_charts(rec: &Recording, ev: &Events, out: &mut Vec<Chart>) {
    let has = |g: &str| rec.topics.contains_key(&format!("/tension/{g}"));
    let antenna = rec.topics.contains_key("/truss/theta");
    let roles = antenna.then(|| configured_roles(rec)).flatten();
    let mut done: Vec<String> = Vec::new();
    if let Some((front, rear, tie)) = &roles {
        if has(tie) {
            out.push(tension_chart(
                rec,
                &[tie],
                "fig09_tie_tension",
                &format!("Tension of the ties, group {tie} (cf. Fig. 9)"),
                ev,
            ));
            done.push(tie.clone());
        }
        let nets: Vec<&str> = [front.as_str(), rear.as_str()]
            .into_iter()
            .filter(|g| has(g))
            .collect();
        if !nets.is_empty() {
            out.push(tension_chart(
                rec,
                &nets,
                "fig10_net_tension",
                "Tension of the front and rear nets (cf. Fig. 10)",
                ev,
            ));
            done.extend(nets.iter().map(|g| g.to_string()));
        }
    }
    for topic in rec.topics.keys() {
        let Some(g) = topic.strip_prefix("/tension/") else {
            continue;
        };
        if !done.iter().any(|d| d == g) {
            out.push(tension_chart(
                rec,
                &[g],
                &format!("tension_{g}"),
                &format!("Tension of group {g}"),
                ev,
            ));
        }
    }
}

/// Roles of the net groups of an antenna scenario, from the scenario text stored in the
/// recording: (front, rear, tie). Defaults when the keys are absent.
fn configured_roles(rec: &Recording) -> Option<(String, String, String)> {
    let text = rec
        .metadata
        .get(crate::record::METADATA_NAME)?
        .get("scenario_text")?;
    let doc: toml::Table = toml::from_str(text).ok()?;
    let net = doc.get("net")?.as_table()?;
    let get = |k: &str, d: &str| net.get(k).and_then(|v| v.as_str()).unwrap_or(d).to_string();
    Some((
        get("group_front", "front"),
        get("group_rear", "rear"),
        get("group_tie", "tie"),
    ))
}

/// A probe's velocity: the components thin, the speed as recorded (faint) and its
/// moving average (bold).
fn velocity(rec: &Recording, topic: &str, name: &str, title: &str, ev: &Events) -> Chart {
    let mut curves: Vec<Curve> = ["vx", "vy", "vz"]
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut pen = cell_pen(i);
            pen.width = 1;
            curve(description(rec, topic, f), series(rec, topic, f), pen)
        })
        .collect();
    let speed = series(rec, topic, "speed");
    let width = moving_average_width(&speed);
    let mut faint = Pen::solid(plotters::style::BLACK);
    faint.alpha = 0.3;
    faint.width = 1;
    curves.push(curve("speed, as recorded", speed.clone(), faint));
    curves.push(curve(
        format!("speed, moving average over {} s", short(width)),
        moving_average(&speed, width),
        Pen::solid(plotters::style::BLACK),
    ));
    let label = axis_label(rec, topic, "speed", "velocity");
    chart(name, title, vec![panel(label, curves)], ev)
}

fn probe_charts(rec: &Recording, ev: &Events, out: &mut Vec<Chart>) {
    let antenna = rec.topics.contains_key("/truss/theta");
    for topic in rec.topics.keys() {
        let Some(p) = topic.strip_prefix("/probe/") else {
            continue;
        };
        let (name, title) = match (antenna, p) {
            (true, "outer") => (
                "fig12_probe_outer".to_string(),
                "Velocity of the outer net node (cf. Fig. 12)".to_string(),
            ),
            (true, "inner") => (
                "fig13_probe_inner".to_string(),
                "Velocity of the inner net node (cf. Fig. 13)".to_string(),
            ),
            _ => (format!("probe_{p}"), format!("Velocity of probe {p}")),
        };
        out.push(velocity(rec, topic, &name, &title, ev));
    }
}

/// Ring diameter; theta spread; drive: motor force and cable tensions, attenuations.
fn ring_and_drive(rec: &Recording, ev: &Events, out: &mut Vec<Chart>) {
    let ring = "/truss/ring";
    if rec.topics.contains_key(ring) {
        let d = curve(
            description(rec, ring, "diameter"),
            series(rec, ring, "diameter"),
            cell_pen(0),
        );
        let spread: Vec<(f64, f64)> = series(rec, ring, "theta_spread")
            .into_iter()
            .map(|(t, v)| (t, v * 1e3))
            .collect();
        let spread = curve("max - min cell angle [mrad]", spread, cell_pen(3));
        out.push(chart(
            "ring",
            "Ring diameter and the spread of the cell angles",
            vec![
                panel(axis_label(rec, ring, "diameter", "diameter"), vec![d]),
                panel("theta spread (max - min) [mrad]".into(), vec![spread]),
            ],
            ev,
        ));
    }
    let cable = "/drive/cable_tension";
    if rec.topics.contains_key(cable) {
        let mut tensions = vec![curve(
            description(rec, ring, "motor_force"),
            series(rec, ring, "motor_force"),
            Pen {
                width: 3,
                ..Pen::solid(plotters::style::BLACK)
            },
        )];
        tensions.extend(rec.fields(cable).iter().enumerate().map(|(i, f)| {
            let mut pen = cell_pen(i);
            pen.width = 1;
            curve(format!("diagonal {}", i + 1), series(rec, cable, f), pen)
        }));
        let att = "/drive/attenuation";
        let attenuation: Vec<Curve> = rec
            .fields(att)
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let label = format!("pulley {}: F{}/F{}", i + 1, i + 2, i + 1);
                curve(label, series(rec, att, f), cell_pen(i))
            })
            .collect();
        let mut panels = vec![panel(
            axis_label(rec, cable, "cell_1", "drive-cable tension"),
            tensions,
        )];
        if !attenuation.is_empty() {
            panels.push(panel("attenuation at each pulley [-]".into(), attenuation));
        }
        out.push(chart(
            "drive",
            "Drive cable: motor force and tension in each diagonal; attenuation per pulley",
            panels,
            ev,
        ));
    }
}

/// Stored energies and works above; the balance residual alone below (it is a few
/// tenths of a joule against a scale of 100 J: on a shared axis it is a flat line).
fn energy(rec: &Recording, ev: &Events, out: &mut Vec<Chart>) {
    if !rec.topics.contains_key("/energy") {
        return;
    }
    let fields = rec.fields("/energy");
    let terms: Vec<Curve> = fields
        .iter()
        .filter(|f| f.as_str() != "residual")
        .enumerate()
        .map(|(i, f)| {
            curve(
                description(rec, "/energy", f),
                series(rec, "/energy", f),
                cell_pen(i),
            )
        })
        .collect();
    let mut panels = vec![panel("energy [J]".into(), terms)];
    if fields.iter().any(|f| f == "residual") {
        let r = curve(
            description(rec, "/energy", "residual"),
            series(rec, "/energy", "residual"),
            cell_pen(3),
        );
        panels.push(panel(
            axis_label(rec, "/energy", "residual", "balance residual"),
            vec![r],
        ));
    }
    out.push(chart(
        "energy",
        "Energies, works and the energy balance residual",
        panels,
        ev,
    ));
}

/// Every time-history chart the recording supports.
pub(crate) fn charts(rec: &Recording) -> Vec<Chart> {
    let ev = Events::of(rec);
    let mut out = Vec::new();
    per_cell_charts(rec, &ev, &mut out);
    tension_charts(rec, &ev, &mut out);
    probe_charts(rec, &ev, &mut out);
    ring_and_drive(rec, &ev, &mut out);
    energy(rec, &ev, &mut out);
    out
}
