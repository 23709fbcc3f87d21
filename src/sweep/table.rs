//! The outcomes table of a sweep: one row per variant, in variant order; the swept values
//! as given, then the outcome metrics. Columns and formatting depend only on the results,
//! so the same results give the same bytes. [`columns`] builds the typed table once;
//! [`csv`] renders it as CSV and `sweep::parquet` (feature `parquet`) as Parquet, so the
//! two files hold the same values.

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

/// A column's values, one per variant (in variant order).
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// Whole numbers (the variant number).
    Int(Vec<i64>),
    /// Numbers; None is an empty cell (an outcome a variant does not have).
    Float(Vec<Option<f64>>),
    /// Text; "" is an empty cell.
    Text(Vec<String>),
    /// Swept values as given in the sweep file (TOML: a number, a list, a quoted string).
    Given(Vec<String>),
}

/// One column of the outcomes table.
#[derive(Clone, Debug, PartialEq)]
pub struct TableColumn {
    /// Header.
    pub name: String,
    /// Values, one per variant.
    pub values: Values,
}

/// The outcomes table: `variant`, `status`, the swept keys, `run`, `completion`,
/// `unlocked_cells`, the numeric outcomes ([`outcome_columns`]), `error`.
pub fn columns(sweep: &Sweep, results: &[VariantResult]) -> Vec<TableColumn> {
    let text =
        |f: &dyn Fn(&VariantResult) -> String| -> Vec<String> { results.iter().map(f).collect() };
    let named = |name: &str, values: Values| TableColumn {
        name: name.to_string(),
        values,
    };
    let mut t = vec![
        named(
            "variant",
            Values::Int(results.iter().map(|r| r.id as i64).collect()),
        ),
        named("status", Values::Text(text(&|r| r.status.clone()))),
    ];
    for (k, key) in sweep.keys.iter().enumerate() {
        let given = text(&|r| r.swept.get(k).map_or(String::new(), |s| s.value.clone()));
        t.push(named(key, Values::Given(given)));
    }
    t.push(named(
        "run",
        Values::Text(text(&|r| {
            r.outcomes.as_ref().map_or(String::new(), |o| o.run.clone())
        })),
    ));
    t.push(named(
        "completion",
        Values::Text(text(&|r| {
            r.outcomes
                .as_ref()
                .map_or("invalid".into(), |o| o.completion.name().to_string())
        })),
    ));
    t.push(named(
        "unlocked_cells",
        Values::Text(text(&|r| {
            r.outcomes.as_ref().map_or(String::new(), |o| {
                let cells: Vec<String> = o
                    .unlocked_cells
                    .iter()
                    .map(|c| c.cell.to_string())
                    .collect();
                cells.join(" ")
            })
        })),
    ));
    for c in outcome_columns(&group_names(results)) {
        let v = results
            .iter()
            .map(|r| r.outcomes.as_ref().and_then(|o| (c.get)(o)))
            .collect();
        t.push(TableColumn {
            name: c.name,
            values: Values::Float(v),
        });
    }
    t.push(named(
        "error",
        Values::Text(text(&|r| r.error.clone().unwrap_or_default())),
    ));
    t
}

impl Values {
    /// Row `i` as a CSV cell (before quoting): numbers in Rust's shortest round-trip form.
    fn cell(&self, i: usize) -> String {
        match self {
            Values::Int(v) => v[i].to_string(),
            Values::Float(v) => v[i].map_or(String::new(), |x| format!("{x:?}")),
            Values::Text(v) | Values::Given(v) => v[i].clone(),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        match self {
            Values::Int(v) => v.len(),
            Values::Float(v) => v.len(),
            Values::Text(v) | Values::Given(v) => v.len(),
        }
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The outcomes table as CSV text.
pub fn csv(sweep: &Sweep, results: &[VariantResult]) -> String {
    let table = columns(sweep, results);
    let mut out = table
        .iter()
        .map(|c| field(&c.name))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for i in 0..results.len() {
        let row: Vec<String> = table.iter().map(|c| field(&c.values.cell(i))).collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// A swept value as given, as a number when it is one (TOML integer or float); None for a
/// list, a string or an empty cell.
pub fn given_number(value: &str) -> Option<f64> {
    let t: toml::Table = toml::from_str(&format!("x = {value}")).ok()?;
    match &t["x"] {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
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
        assert_eq!(given_number("2"), Some(2.0));
        assert_eq!(given_number("0.0075"), Some(0.0075));
        assert_eq!(given_number("[1.0, 2.0]"), None);
        assert_eq!(given_number("\"f32\""), None);
        assert_eq!(given_number(""), None);
    }
}
