//! `--set table.key=value` overrides: applied to the parsed TOML document before the
//! scenario is deserialised and validated, so an overridden value passes exactly the checks
//! (and gets exactly the messages, naming the key) that the same value in the file would.
//!
//! A key is a dotted path; a segment `name[i]` picks entry i of an array of tables
//! (`material[0].EA`, `cable[2].elements`). The value is TOML (`2.5`, `true`, `[1, 2]`,
//! `"f32"`); a value that is not TOML is taken as a bare string (`simulation.precision=f32`).
//! With overrides the effective scenario text (the document written back) is what the run
//! stores and hashes; [`overrides_metadata`] is the one place the list is rendered for
//! recordings (run metadata, MCAP provenance).

use super::validate::ScenarioError;
use serde::{Deserialize, Serialize};

/// One `--set` override.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SetOverride {
    /// Dotted key, as given.
    pub key: String,
    /// Value text, as given.
    pub value: String,
}

impl std::str::FromStr for SetOverride {
    type Err = String;
    /// Parses `table.key=value` (for clap).
    fn from_str(arg: &str) -> Result<SetOverride, String> {
        let (key, value) = arg
            .split_once('=')
            .ok_or_else(|| format!("`{arg}`: expected table.key=value"))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|s| s.trim().is_empty()) {
            return Err(format!(
                "`{arg}`: the key must be a dotted path such as drive.friction_factor"
            ));
        }
        Ok(SetOverride {
            key: key.to_string(),
            value: value.trim().to_string(),
        })
    }
}

/// The overrides as recorded in run metadata: a JSON list of "key=value" strings in the
/// order given.
pub fn overrides_metadata(sets: &[SetOverride]) -> String {
    let list: Vec<String> = sets
        .iter()
        .map(|s| format!("{}={}", s.key, s.value))
        .collect();
    serde_json::to_string(&list).unwrap_or_default()
}

/// The value of an override: TOML when it parses as a value, else the bare string.
fn value_of(raw: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

/// A segment `name` or `name[i]`.
fn segment(seg: &str) -> Result<(&str, Option<usize>), String> {
    match seg.split_once('[') {
        None => Ok((seg, None)),
        Some((name, rest)) => {
            let idx = rest
                .strip_suffix(']')
                .and_then(|i| i.parse::<usize>().ok())
                .ok_or_else(|| format!("segment `{seg}`: an index is written name[i]"))?;
            Ok((name, Some(idx)))
        }
    }
}

/// Sets `key` to `value` in `doc`, creating missing tables.
fn set_in(doc: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let segs: Vec<&str> = key.split('.').map(str::trim).collect();
    let mut table = doc;
    for (n, seg) in segs.iter().enumerate() {
        let (name, idx) = segment(seg)?;
        let last = n + 1 == segs.len();
        match (idx, last) {
            (None, true) => {
                table.insert(name.to_string(), value);
                return Ok(());
            }
            (None, false) => {
                let entry = table
                    .entry(name.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                table = entry
                    .as_table_mut()
                    .ok_or_else(|| format!("`{name}` is not a table"))?;
            }
            (Some(i), _) => {
                let arr = table
                    .get_mut(name)
                    .and_then(toml::Value::as_array_mut)
                    .ok_or_else(|| format!("the file has no [[{name}]] entries"))?;
                let len = arr.len();
                let slot = arr.get_mut(i).ok_or_else(|| {
                    format!("index {i} is out of range: the file has {len} [[{name}]] entries")
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                table = slot
                    .as_table_mut()
                    .ok_or_else(|| format!("`{name}[{i}]` is not a table"))?;
            }
        }
    }
    Ok(())
}

/// The scenario text with `sets` applied (the text unchanged without overrides). Errors
/// name `--set <key>`; the values themselves are checked afterwards by the scenario
/// validation like any value in the file.
pub fn apply_overrides(text: &str, sets: &[SetOverride]) -> Result<String, ScenarioError> {
    if sets.is_empty() {
        return Ok(text.to_string());
    }
    // A document that does not parse is reported by the normal parse, with its line.
    let Ok(mut doc) = toml::from_str::<toml::Table>(text) else {
        return Ok(text.to_string());
    };
    for s in sets {
        set_in(&mut doc, &s.key, value_of(&s.value))
            .map_err(|e| ScenarioError::new(format!("--set {}", s.key), e))?;
    }
    toml::to_string(&doc).map_err(|e| ScenarioError::new("--set", e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(s: &str) -> SetOverride {
        s.parse().unwrap()
    }

    #[test]
    fn values_tables_and_indices() {
        let text = "[simulation]\nduration = 1.0\n[[material]]\nname = \"a\"\nEA = 1.0\n";
        let out = apply_overrides(
            text,
            &[
                set("simulation.duration=2.5"),
                set("simulation.precision=f32"),
                set("material[0].EA = 3e3"),
                set("drive.friction_scatter=[1.0, 1.1]"),
            ],
        )
        .unwrap();
        let doc: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(doc["simulation"]["duration"].as_float(), Some(2.5));
        assert_eq!(doc["simulation"]["precision"].as_str(), Some("f32"));
        assert_eq!(doc["material"][0]["EA"].as_float(), Some(3e3));
        assert_eq!(doc["drive"]["friction_scatter"][1].as_float(), Some(1.1));
        assert_eq!(apply_overrides(text, &[]).unwrap(), text);
    }

    #[test]
    fn bad_keys_are_named() {
        assert!("simulation.duration".parse::<SetOverride>().is_err());
        assert!("=3".parse::<SetOverride>().is_err());
        assert!("a..b=3".parse::<SetOverride>().is_err());
        let e = apply_overrides("[[material]]\nname = \"a\"\n", &[set("material[3].EA=1")])
            .unwrap_err();
        assert_eq!(e.key, "--set material[3].EA");
        assert!(e.to_string().contains("1 [[material]] entries"), "{e}");
        let e = apply_overrides("x = 1\n", &[set("x.y=1")]).unwrap_err();
        assert!(e.to_string().contains("`x` is not a table"), "{e}");
    }
}
