//! The outcomes table of a sweep: one CSV row per variant, in variant order; the swept
//! values as given, then the outcome metrics. Columns and formatting depend only on the
//! results, so the same results give the same bytes.
//!
//! CSV only: the Arrow/Parquet crates (arrow-rs, parquet) pull in well over a hundred
//! crates and minutes of build on the 2-core CI machine for a table of a few thousand rows
//! that pandas and polars read from CSV directly (`pd.read_csv`, `pl.read_csv`).

use super::exec::VariantResult;
use super::spec::Sweep;
use crate::outcome::Outcomes;

/// How a column reads its value from a variant's outcome (None: empty cell).
pub type Getter = Box<dyn Fn(&Outcomes) -> Option<f64>>;

/// One scalar column of the table.
pub struct Column {
    /// Header.
    pub name: String,
    /// Value of a variant's outcome (None: empty cell).
    pub get: Getter,
}

/// The numeric outcome columns, for the CSV and the figures; `groups` names the cable
/// groups (from the first variant that ran).
pub fn outcome_columns(groups: &[String]) -> Vec<Column> {
    let col = |name: &str, get: Getter| Column {
        name: name.to_string(),
        get,
    };
    let mut c = vec![
        col("deployment_time_s", Box::new(|o| o.deployment_time_s)),
        col("sim_time_s", Box::new(|o| Some(o.sim_time_s))),
        col(
            "cells_locked",
            Box::new(|o| Some(o.lock_times_s.iter().flatten().count() as f64)),
        ),
        col(
            "theta_spread_at_first_lock_rad",
            Box::new(|o| o.theta_spread_at_first_lock_rad),
        ),
        col("motor_peak_force_n", Box::new(|o| o.motor_peak_force_n)),
        col("motor_work_j", Box::new(|o| o.motor_work_j)),
        col("peak_lock_torque_nm", Box::new(|o| o.peak_lock_torque_nm)),
        col(
            "energy_residual_relative",
            Box::new(|o| Some(o.energy_residual_relative)),
        ),
        col(
            "surface_rms_design_m",
            Box::new(|o| o.surface.as_ref().map(|s| s.rms_design_m)),
        ),
        col(
            "surface_rms_best_fit_m",
            Box::new(|o| o.surface.as_ref().map(|s| s.rms_best_fit_m)),
        ),
    ];
    for (g, name) in groups.iter().enumerate() {
        let at = move |o: &Outcomes| o.groups.get(g).cloned();
        c.push(col(
            &format!("peak_tension_{name}_n"),
            Box::new(move |o| at(o).map(|x| x.peak_tension_n)),
        ));
        c.push(col(
            &format!("final_mean_tension_{name}_n"),
            Box::new(move |o| at(o).map(|x| x.final_mean_tension_n)),
        ));
        c.push(col(
            &format!("slack_fraction_{name}"),
            Box::new(move |o| at(o).map(|x| x.slack_fraction)),
        ));
        c.push(col(
            &format!("breaking_margin_{name}"),
            Box::new(move |o| at(o).and_then(|x| x.breaking_margin)),
        ));
    }
    c
}

/// Group names of the first variant that ran.
pub fn group_names(results: &[VariantResult]) -> Vec<String> {
    results
        .iter()
        .find_map(|r| r.outcomes.as_ref())
        .map(|o| o.groups.iter().map(|g| g.name.clone()).collect())
        .unwrap_or_default()
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The outcomes table as CSV text.
pub fn csv(sweep: &Sweep, results: &[VariantResult]) -> String {
    let cols = outcome_columns(&group_names(results));
    let mut head = vec!["variant".to_string(), "status".into()];
    head.extend(sweep.keys.iter().cloned());
    head.extend(["run".into(), "completion".into(), "unlocked_cells".into()]);
    head.extend(cols.iter().map(|c| c.name.clone()));
    head.push("error".into());
    let mut out = head.iter().map(|h| field(h)).collect::<Vec<_>>().join(",");
    out.push('\n');
    for r in results {
        let mut row = vec![r.id.to_string(), r.status.clone()];
        row.extend(r.swept.iter().map(|s| s.value.clone()));
        match &r.outcomes {
            Some(o) => {
                row.push(o.run.clone());
                row.push(o.completion.name().to_string());
                let cells: Vec<String> = o
                    .unlocked_cells
                    .iter()
                    .map(|c| c.cell.to_string())
                    .collect();
                row.push(cells.join(" "));
                row.extend(
                    cols.iter()
                        .map(|c| (c.get)(o).map_or(String::new(), |x| format!("{x:?}"))),
                );
            }
            None => {
                row.extend(["".into(), "invalid".into(), "".into()]);
                row.extend(cols.iter().map(|_| String::new()));
            }
        }
        row.push(r.error.clone().unwrap_or_default());
        out.push_str(&row.iter().map(|f| field(f)).collect::<Vec<_>>().join(","));
        out.push('\n');
    }
    out
}

/// The scalar value of a swept value for the figures: a number, or the mean of a list.
pub fn scalar(value: &str) -> Option<f64> {
    let t: toml::Table = toml::from_str(&format!("x = {value}")).ok()?;
    let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    match &t["x"] {
        toml::Value::Array(a) if !a.is_empty() => {
            let v: Option<Vec<f64>> = a.iter().map(num).collect();
            v.map(|v| v.iter().sum::<f64>() / v.len() as f64)
        }
        v => num(v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_and_scalars() {
        assert_eq!(field("a"), "a");
        assert_eq!(field("[1.0, 2.0]"), "\"[1.0, 2.0]\"");
        assert_eq!(field("say \"x\", y"), "\"say \"\"x\"\", y\"");
        assert_eq!(scalar("2"), Some(2.0));
        assert_eq!(scalar("[1.0, 2.0, 6.0]"), Some(3.0));
        assert_eq!(scalar("\"f32\""), None);
    }
}
