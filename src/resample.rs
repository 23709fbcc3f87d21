//! Records on a requested time grid (`hoopsim export --grid STEP`).
//!
//! The run loop records on t = k `output.interval` already (`solver::grid`); this resamples
//! a recording onto another grid (a coarser one, or one shared with a recording made at a
//! different interval, or a recording made before records were on the grid, when they fell
//! on whole macro steps). The export interpolates each numeric column linearly onto t_k = k STEP,
//! for every t_k within the recorded span. A grid time that coincides with a record
//! (within 1e-9 STEP) takes that record's values bit for bit. Interpolation error:
//! |f''| h^2 / 8 for records h apart (h = 0.01 s on jiang2020: 1.25e-5 |f''|); a grid
//! finer than the records adds no information. A value next to a non-finite one is left
//! empty.

use serde_json::Value;

/// Largest number of grid rows one topic may get (a typo like `--grid 1e-12` on a 7 s
/// run would otherwise write terabytes).
pub const MAX_GRID_ROWS: f64 = 1e8;

/// The `t` of a JSON row.
fn time(row: &Value) -> f64 {
    row.get("t").and_then(Value::as_f64).unwrap_or(f64::NAN)
}

/// `rows` (JSON objects with `t` and the numeric `fields`, in time order) interpolated onto
/// t_k = k `step` over the recorded span. Rows with a non-finite time are dropped first.
pub fn onto_grid(rows: &[Value], fields: &[String], step: f64) -> Vec<Value> {
    let rows: Vec<&Value> = rows.iter().filter(|r| time(r).is_finite()).collect();
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
        return Vec::new();
    };
    let (t0, t1) = (time(first), time(last));
    let tol = 1e-9 * step;
    let k0 = ((t0 - tol) / step).ceil() as i64;
    let k1 = ((t1 + tol) / step).floor() as i64;
    let mut out = Vec::with_capacity((k1 - k0 + 1).max(0) as usize);
    let mut i = 0;
    for k in k0..=k1 {
        let tk = k as f64 * step;
        while i + 1 < rows.len() && time(rows[i + 1]) <= tk + tol {
            i += 1;
        }
        let a = rows[i];
        let ta = time(a);
        let exact = (tk - ta).abs() <= tol;
        let b = rows.get(i + 1).copied();
        let mut obj = serde_json::Map::new();
        obj.insert("t".into(), Value::from(tk));
        for f in fields.iter().filter(|f| f.as_str() != "t") {
            let va = a.get(f).and_then(Value::as_f64);
            let v = if exact {
                va
            } else {
                match (va, b) {
                    (Some(va), Some(b)) => {
                        let tb = time(b);
                        let vb = b.get(f).and_then(Value::as_f64);
                        vb.map(|vb| va + (vb - va) * (tk - ta) / (tb - ta))
                    }
                    _ => None,
                }
            };
            obj.insert(
                f.clone(),
                v.filter(|x| x.is_finite()).map_or(Value::Null, Value::from),
            );
        }
        out.push(Value::Object(obj));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn rows(ts: &[f64], f: impl Fn(f64) -> f64) -> Vec<Value> {
        ts.iter().map(|&t| json!({"t": t, "x": f(t)})).collect()
    }

    #[test]
    fn a_linear_series_is_reproduced_on_the_grid() {
        // Records every 0.0102 s (jiang2020's 2 H), grid 0.01 s: a line is interpolated
        // exactly (to rounding).
        let ts: Vec<f64> = (0..50).map(|i| i as f64 * 0.0102085).collect();
        let r = rows(&ts, |t| 3.0 - 2.0 * t);
        let g = onto_grid(&r, &["x".to_string()], 0.01);
        assert_eq!(g.len(), 51, "0 to 0.49 s inside the 0.5002 s span");
        for (k, row) in g.iter().enumerate() {
            let t = row["t"].as_f64().unwrap();
            assert_eq!(t, k as f64 * 0.01);
            assert!((row["x"].as_f64().unwrap() - (3.0 - 2.0 * t)).abs() < 1e-13);
        }
    }

    #[test]
    fn grid_hits_take_the_record_and_gaps_stay_empty() {
        let r = vec![
            json!({"t": 0.0, "x": 0.1}),
            json!({"t": 0.5, "x": null}),
            json!({"t": 1.0, "x": 0.7}),
        ];
        let g = onto_grid(&r, &["t".to_string(), "x".to_string()], 0.25);
        let xs: Vec<Option<f64>> = g.iter().map(|r| r["x"].as_f64()).collect();
        assert_eq!(xs, vec![Some(0.1), None, None, None, Some(0.7)]);
        // Outside the recorded span nothing is extrapolated.
        let r = vec![json!({"t": 0.03, "x": 1.0}), json!({"t": 0.07, "x": 2.0})];
        let g = onto_grid(&r, &["x".to_string()], 0.05);
        assert_eq!(g.len(), 1);
        assert_eq!(g[0]["t"], json!(0.05));
        assert!((g[0]["x"].as_f64().unwrap() - 1.5).abs() < 1e-12);
        assert!(onto_grid(&[], &["x".to_string()], 0.1).is_empty());
    }
}
