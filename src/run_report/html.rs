//! HTML pieces of the run report: escaping, and tables of JSON values that show whatever
//! fields a struct has (so fields added to [`crate::outcome::Outcomes`] appear without
//! this code changing). Every number cell carries the exact value in `data-value` (the
//! JSON text, shortest round-trip form) and its path in `data-key`, so a test can compare
//! the page with the run's summary number for number.

use std::fmt::Write as _;

use serde_json::Value;

/// Escapes text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// The unit a key's suffix names (`_s`, `_n`, `_j`, `_rad`, `_nm`, `_m`, `_bytes`, ...),
/// in the project's convention of unit-suffixed keys; empty when the key names none.
pub fn unit_of_key(key: &str) -> &'static str {
    let last = key.rsplit(['.', ']']).next().unwrap_or(key);
    let lower = last.to_ascii_lowercase();
    const UNITS: [(&str, &str); 10] = [
        ("_nm", "N m"),
        ("_rad", "rad"),
        ("_bytes", "bytes"),
        ("_per_s", "1/s"),
        ("_s", "s"),
        ("_n", "N"),
        ("_j", "J"),
        ("_m", "m"),
        ("_relative", "-"),
        ("_fraction", "-"),
    ];
    UNITS
        .iter()
        .find(|(suffix, _)| lower.ends_with(suffix))
        .map_or("", |(_, u)| u)
}

/// A value for reading: numbers to six significant digits, lists joined, null as "-".
pub fn readable(v: &Value) -> String {
    match v {
        Value::Null => "-".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.to_string(),
            (None, Some(x)) => six(x),
            _ => n.to_string(),
        },
        Value::String(s) => s.clone(),
        Value::Array(a) => a.iter().map(readable).collect::<Vec<_>>().join(", "),
        Value::Object(_) => v.to_string(),
    }
}

/// `x` to six significant digits.
fn six(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e7).contains(&a) {
        let digits = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.5e}")
    }
}

/// One table cell with its exact value.
pub fn value_cell(key: &str, v: &Value) -> String {
    let exact = match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    text_cell(key, &exact, &readable(v))
}

/// A cell of a text value that may hold JSON (the summary record stores numbers and lists
/// as text): shown readable, kept exact in `data-value`.
pub fn json_text_cell(key: &str, text: &str) -> String {
    let shown = match serde_json::from_str::<Value>(text) {
        Ok(v @ (Value::Number(_) | Value::Array(_))) => readable(&v),
        Ok(Value::Object(map)) => map
            .iter()
            .map(|(k, v)| format!("{k} {}", readable(v)))
            .collect::<Vec<_>>()
            .join(", "),
        _ => text.to_string(),
    };
    text_cell(key, text, &shown)
}

fn text_cell(key: &str, exact: &str, shown: &str) -> String {
    format!(
        "<td class=\"value\" data-key=\"{}\" data-value=\"{}\">{}</td>",
        escape(key),
        escape(exact),
        escape(shown)
    )
}

fn is_table_of_objects(a: &[Value]) -> bool {
    !a.is_empty() && a.iter().all(Value::is_object)
}

/// Rows `path | value | unit` of every leaf of `v` (objects flattened with dots, lists of
/// scalars as one row); lists of objects become their own tables, appended to `tables`.
fn rows(path: &str, v: &Value, out: &mut String, tables: &mut Vec<String>) {
    match v {
        Value::Object(map) => {
            for (k, x) in map {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                rows(&p, x, out, tables);
            }
        }
        Value::Array(a) if is_table_of_objects(a) => tables.push(object_list_table(path, a)),
        _ => {
            let _ = writeln!(
                out,
                "<tr><th>{}</th>{}<td class=\"unit\">{}</td></tr>",
                escape(path),
                value_cell(path, v),
                unit_of_key(path)
            );
        }
    }
}

/// A list of objects as a table: one row per item, one column per key (the union of the
/// items' keys, in first-seen order); nested values flattened into the column names.
pub fn object_list_table(path: &str, items: &[Value]) -> String {
    let mut columns: Vec<String> = Vec::new();
    let flat: Vec<Vec<(String, Value)>> = items.iter().map(flatten).collect();
    for item in &flat {
        for (k, _) in item {
            if !columns.contains(k) {
                columns.push(k.clone());
            }
        }
    }
    let mut s = format!(
        "<table class=\"list\" data-list=\"{}\"><caption>{}</caption><tr>",
        escape(path),
        escape(path)
    );
    for c in &columns {
        let unit = unit_of_key(c);
        let unit = if unit.is_empty() || unit == "-" {
            String::new()
        } else {
            format!(" [{unit}]")
        };
        let _ = write!(s, "<th>{}{}</th>", escape(c), escape(&unit));
    }
    s.push_str("</tr>\n");
    for (i, item) in flat.iter().enumerate() {
        s.push_str("<tr>");
        for c in &columns {
            match item.iter().find(|(k, _)| k == c) {
                Some((_, v)) => s.push_str(&value_cell(&format!("{path}[{i}].{c}"), v)),
                None => s.push_str("<td></td>"),
            }
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table>\n");
    s
}

/// The leaves of an object as (dotted path, value); lists are leaves.
fn flatten(v: &Value) -> Vec<(String, Value)> {
    fn go(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
        match v {
            Value::Object(map) => {
                for (k, x) in map {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    go(&p, x, out);
                }
            }
            other => out.push((prefix.to_string(), other.clone())),
        }
    }
    let mut out = Vec::new();
    go("", v, &mut out);
    out
}

/// A key/value table of a JSON object (every leaf), followed by the tables of its lists
/// of objects. `path` prefixes the keys (empty for the top level).
pub fn object_tables(id: &str, path: &str, v: &Value) -> String {
    let mut body = String::new();
    let mut tables = Vec::new();
    rows(path, v, &mut body, &mut tables);
    let mut s = String::new();
    if !body.is_empty() {
        let _ = write!(
            s,
            "<table class=\"kv\" id=\"{}\"><tr><th>field</th><th>value</th><th>unit</th></tr>\n{body}</table>\n",
            escape(id)
        );
    }
    for t in tables {
        s.push_str(&t);
    }
    s
}

/// Every string under a key named `warnings`, anywhere in `v`.
pub fn nested_warnings(v: &Value, out: &mut Vec<String>) {
    match v {
        Value::Object(map) => {
            for (k, x) in map {
                if k == "warnings"
                    && let Value::Array(a) = x
                {
                    out.extend(a.iter().filter_map(|w| w.as_str().map(String::from)));
                } else {
                    nested_warnings(x, out);
                }
            }
        }
        Value::Array(a) => a.iter().for_each(|x| nested_warnings(x, out)),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn escaping_covers_markup_and_quotes() {
        assert_eq!(
            escape("<a href=\"x\">&'</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;"
        );
    }

    #[test]
    fn units_come_from_key_suffixes() {
        assert_eq!(unit_of_key("sim_time_s"), "s");
        assert_eq!(unit_of_key("groups[0].peak_tension_n"), "N");
        assert_eq!(unit_of_key("peak_lock_torque_nm"), "N m");
        assert_eq!(unit_of_key("energy_residual_relative"), "-");
        assert_eq!(unit_of_key("surface.rms_design_m"), "m");
        assert_eq!(unit_of_key("completion"), "");
        assert_eq!(unit_of_key("lock_order"), "");
    }

    #[test]
    fn every_leaf_gets_an_exact_cell_and_new_fields_appear() {
        let v = json!({
            "a_s": 0.1, "b": {"c_j": 1e-300}, "list": [1, null],
            "groups": [{"name": "x\"y", "peak_n": 2.5}], "future_field_m": 3.0
        });
        let html = object_tables("t", "", &v);
        for needle in [
            "data-key=\"a_s\" data-value=\"0.1\"",
            "data-key=\"b.c_j\" data-value=\"1e-300\"",
            "data-key=\"list\" data-value=\"[1,null]\"",
            "data-key=\"groups[0].name\" data-value=\"x&quot;y\"",
            "data-key=\"groups[0].peak_n\" data-value=\"2.5\"",
            "data-key=\"future_field_m\" data-value=\"3.0\"",
        ] {
            assert!(html.contains(needle), "{needle} not in {html}");
        }
        assert_eq!(readable(&json!(5.007257085217237)), "5.00726");
        assert_eq!(readable(&json!([1.0, null])), "1, -");
    }

    #[test]
    fn warnings_are_found_at_any_depth() {
        let v = json!({"stowage": {"warnings": ["too tight"]}, "x": [{"warnings": ["w2"]}]});
        let mut w = Vec::new();
        nested_warnings(&v, &mut w);
        assert_eq!(w, vec!["too tight".to_string(), "w2".to_string()]);
    }
}
