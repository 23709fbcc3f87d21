//! What the sweep's figures share ([`super::figures`] and [`super::distributions`]): the
//! outcomes drawn, with their labels and why a value can be missing, the axis range and
//! the tick and number formats, and the drawing error. One module, so the two figure
//! modules depend on it and not on each other.

use super::exec::VariantResult;
use super::table::{group_names, outcome_columns};
use crate::error::HoopError;
use std::path::Path;

/// The outcomes drawn (column name prefix), why one can be missing, and whether it
/// belongs to antennas only (a net-only run has no cells, locks or motor).
pub(super) const SHOWN: [(&str, &str, bool); 5] = [
    ("deployment_time_s", "not all cells locked", true),
    ("cells_locked", "", true),
    ("theta_spread_at_first_lock_rad", "no cell locked", true),
    ("peak_tension", "no net", false),
    ("motor_peak_force_n", "motor never started", true),
];

pub(super) fn err(path: &Path) -> impl Fn(String) -> HoopError + '_ {
    move |e| HoopError::Io {
        context: format!("cannot draw {}", path.display()),
        source: std::io::Error::other(e),
    }
}

/// One drawn outcome: its axis label (from its column name), why a value can be missing,
/// the value per result.
pub(super) struct Shown {
    pub label: String,
    pub missing_why: &'static str,
    pub values: Vec<Option<f64>>,
}

/// The shown outcomes of `results`: the antenna-only ones left out when every variant
/// that ran is a net-only run (no cells: their panels said "not all cells locked" and
/// "motor never started" of a taut string).
pub(super) fn outcomes(results: &[VariantResult]) -> Vec<Shown> {
    let cols = outcome_columns(&group_names(results));
    let net_only = net_only(results);
    SHOWN
        .iter()
        .filter(|(_, _, antenna_only)| !(net_only && *antenna_only))
        .filter_map(|(want, why, _)| {
            cols.iter()
                .find(|c| c.name.starts_with(want))
                .zip(Some(why))
        })
        .map(|(c, why)| Shown {
            label: label(&c.name),
            missing_why: why,
            values: results
                .iter()
                .map(|r| r.outcomes.as_ref().and_then(|o| (c.get)(o)))
                .collect(),
        })
        .collect()
}

/// Whether every variant that ran (at least one) is a net-only run (no cells).
pub(super) fn net_only(results: &[VariantResult]) -> bool {
    let mut ran = results
        .iter()
        .filter_map(|r| r.outcomes.as_ref())
        .peekable();
    ran.peek().is_some() && ran.all(|o| o.lock_times_s.is_empty())
}

/// The axis label of an outcome column: words and its unit in brackets (the column name
/// stays in the table; the figures are read by people).
pub(super) fn label(column: &str) -> String {
    match column {
        "deployment_time_s" => "deployment time (last lock) [s]".into(),
        "cells_locked" => "cells locked".into(),
        "theta_spread_at_first_lock_rad" => "theta spread at the first lock [rad]".into(),
        "motor_peak_force_n" => "motor peak force [N]".into(),
        c => match c
            .strip_prefix("peak_tension_")
            .and_then(|g| g.strip_suffix("_n"))
        {
            Some(g) => format!("peak tension, group {g} [N]"),
            None => c.into(),
        },
    }
}

/// Axis range of the values, padded 5 % (a single value gets +-5 % of itself, a single
/// zero +-0.5: a count of nothing still gets a readable axis).
pub(super) fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else if lo == 0.0 {
        0.5
    } else {
        0.05 * lo.abs()
    };
    (lo - pad, hi + pad)
}

/// A tick label on the axis `(lo, hi)`: as many decimals as the span needs to tell ticks
/// apart (plotters' default prints every tick of a 1e-4 wide axis as "0.0" and a 1e5 one
/// with a decimal that crowds the labels together), the whole axis in exponent form when
/// its largest magnitude is below 1e-3 or from 1e5 up, and a tick within 1e-9 of the span
/// from zero as 0 (the tick arithmetic leaves 5.55e-17 there).
pub(super) fn tick(x: f64, (lo, hi): (f64, f64)) -> String {
    let span = (hi - lo).abs().max(1e-300);
    let m = lo.abs().max(hi.abs());
    if x.abs() < 1e-9 * span {
        "0".into()
    } else if !(1e-3..1e5).contains(&m) {
        format!("{x:.2e}")
    } else {
        let digits = (1 - span.log10().floor() as i32).clamp(0, 6) as usize;
        format!("{x:.digits$}")
    }
}

/// Three significant digits, plain or exponent form.
pub(super) fn short(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if (1e-3..1e5).contains(&x.abs()) {
        let digits = (2 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::{range, short, tick};

    /// Tick labels carry the decimals their axis's span needs, and no more: an axis below
    /// 1e5 in whole numbers when it spans thousands, a unit axis in tenths, a whole axis
    /// of tiny or huge values in exponent form, the tick arithmetic's 5.55e-17 as 0; a
    /// single zero gets a +-0.5 axis, another single value +-5 %.
    #[test]
    fn tick_labels_follow_the_axis_span() {
        assert_eq!(tick(92000.0, (91000.0, 99000.0)), "92000");
        assert_eq!(tick(95000.0, (91000.0, 107000.0)), "9.50e4");
        assert_eq!(tick(105.0, (99.0, 125.0)), "105");
        assert_eq!(tick(0.5, (-0.5, 0.5)), "0.5");
        assert_eq!(tick(5.55e-17, (-0.5, 0.5)), "0");
        assert_eq!(tick(-8e-5, (-9e-5, 1e-5)), "-8.00e-5");
        assert_eq!(tick(0.0, (-9e-5, 1e-5)), "0");
        assert_eq!(range([0.0, 0.0].into_iter()), (-0.5, 0.5));
        let (lo, hi) = range([2.0].into_iter());
        assert!((lo - 1.9).abs() < 1e-15 && (hi - 2.1).abs() < 1e-15);
    }

    /// A ran variant whose cells locked at `lock_times` (JSON; `[]`: a net-only run).
    fn result(lock_times: &str) -> super::VariantResult {
        let json = format!(
            r#"{{"run": "completed", "completion": "finished", "unlocked_cells": [],
            "divergence": null, "sim_time_s": 0.01, "deployment_time_s": null,
            "lock_times_s": {lock_times}, "lock_order": [],
            "theta_spread_at_first_lock_rad": null, "groups": [{{"name": "string",
            "peak_tension_n": 126.0, "final_mean_tension_n": 100.0, "slack_fraction": 0.0,
            "breaking_load_n": null, "breaking_margin": null}}], "motor_peak_force_n": null,
            "motor_work_j": null, "peak_lock_torque_nm": null, "energy_residual_j": 0.0,
            "energy_scale_j": 0.1, "energy_residual_relative": 0.0, "surface": null,
            "probes": []}}"#
        );
        super::VariantResult {
            id: 0,
            swept: vec![],
            status: "ok".into(),
            error: None,
            outcomes: Some(serde_json::from_str(&json).unwrap()),
            wall_s: 0.0,
        }
    }

    /// A sweep of net-only runs draws only what a net has (its groups' peak tensions),
    /// not panels of deployment time, cells locked, theta spread and motor force that
    /// no variant can have; one antenna variant among them brings them all back.
    #[test]
    fn net_only_sweeps_show_no_antenna_outcomes() {
        let labels = |rs: &[super::VariantResult]| -> Vec<String> {
            super::outcomes(rs).into_iter().map(|s| s.label).collect()
        };
        assert_eq!(
            labels(&[result("[]"), result("[]")]),
            ["peak tension, group string [N]"]
        );
        let mixed = labels(&[result("[]"), result("[1.0, null]")]);
        assert_eq!(mixed.len(), 5, "{mixed:?}");
        assert_eq!(mixed[0], "deployment time (last lock) [s]");
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short(24.0), "24.0");
        assert_eq!(short(-0.1234), "-0.123");
        assert_eq!(short(1.5e-5), "1.50e-5");
        assert_eq!(short(0.0), "0");
    }
}
