//! Shared set-up for the truss tests.

use hoopsim::antenna::build::{drive_model, truss_model};
use hoopsim::scenario::parse_scenario;
use hoopsim::truss::drive::DriveModel;
use hoopsim::truss::dynamics::TrussModel;

pub use crate::support::{rel, scenario_text};

/// jiang2020 without its net (the truss alone), with optional text replacements.
pub fn truss_alone(replacements: &[(&str, &str)]) -> String {
    let text = scenario_text("jiang2020.toml");
    let cut = text.find("[net]").expect("jiang2020 has a [net] table");
    let end = text[cut..]
        .find("[coupling]")
        .map(|i| cut + i)
        .expect("[coupling] after [net]");
    let mut t = format!("{}{}", &text[..cut], &text[end..]);
    for (a, b) in replacements {
        assert!(t.contains(a), "replacement target `{a}` not found");
        t = t.replacen(a, b, 1);
    }
    t
}

/// Truss and drive models of scenario text.
pub fn models(text: &str) -> (TrussModel, DriveModel) {
    let s = parse_scenario(text).unwrap_or_else(|e| panic!("{e}"));
    (
        truss_model(s.truss.as_ref().unwrap()),
        drive_model(s.drive.as_ref().unwrap()),
    )
}
