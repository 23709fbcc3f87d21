//! Parsing and value checks. Every error names the key, the value and what is allowed.

use super::schema::*;
use crate::net::admit::num;
use std::collections::HashSet;
use std::fmt;
use std::path::Path;

/// A scenario that cannot be run, with the offending key.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// Dotted key path, e.g. `cable[2].elements` (or `file` / `toml` for I/O and syntax).
    pub key: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid scenario: `{}`: {}", self.key, self.message)
    }
}

impl std::error::Error for ScenarioError {}

impl ScenarioError {
    /// Builds an error for `key`. Key and message are cut (at 120 and 600 characters)
    /// so that names and values echoed from a hostile file cannot flood the terminal.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        ScenarioError {
            key: cut_to(&key.into(), 2 * MAX_QUOTED - 40),
            message: cut_to(&message.into(), 600),
        }
    }
}

/// Reads and validates a scenario file.
pub fn load_scenario(path: &Path) -> Result<(Scenario, String), ScenarioError> {
    if let (Ok(meta), Some(total)) = (std::fs::metadata(path), super::budget::machine_memory()) {
        super::budget::refuse_text_beyond(meta.len(), total)?;
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| ScenarioError::new("file", format!("cannot read {}: {e}", path.display())))?;
    let scenario = parse_scenario(&text)?;
    Ok((scenario, text))
}

/// Parses and validates scenario text.
pub fn parse_scenario(text: &str) -> Result<Scenario, ScenarioError> {
    let scenario: Scenario = toml::from_str(text).map_err(|e| toml_error(text, &e))?;
    validate(&scenario)?;
    Ok(scenario)
}

/// Turns a toml/serde error into a ScenarioError whose key is the dotted path of the
/// offending entry (`cable[1].elements`, `simulation.bogus`), found by matching the error's
/// span against the spans of the parsed document; the line is quoted in the message.
/// Syntax errors (the document does not parse) get the key `toml`.
fn toml_error(text: &str, e: &toml::de::Error) -> ScenarioError {
    let raw_full = e.message().trim_end();
    // toml echoes unknown keys and values: a 5000-character key must not fill the screen.
    let raw_cut = cut_to(raw_full, 4 * MAX_QUOTED);
    let raw = raw_cut.as_str();
    let message = if raw.contains("untagged enum PointSpec") {
        "each point must be the name of a [[node]] or coordinates [x, y, z]".to_string()
    } else if raw.contains("untagged enum PinDofs") {
        "dofs must be \"position\", \"position+gradient\" or a list of component names such as [\"x\", \"y\", \"z\", \"y'\", \"z'\"]".to_string()
    } else {
        raw.to_string()
    };
    // "missing field `duration`": the span is the table that lacks it.
    let missing = raw
        .strip_prefix("missing field `")
        .and_then(|r| r.split_once('`'))
        .map(|(f, _)| f.to_string());
    let Some(span) = e.span() else {
        return ScenarioError::new(missing.unwrap_or_else(|| "toml".into()), message);
    };
    let start = span.start.min(text.len());
    let line = text[..start].matches('\n').count() + 1;
    let line_text = cut_to(text.lines().nth(line - 1).unwrap_or("").trim(), MAX_QUOTED);
    let message = if span.is_empty() && missing.is_some() {
        message // the root table lacks a table: no line to point at
    } else if line_text.is_empty() {
        format!("{message} (line {line})")
    } else {
        format!("{message} (line {line}: `{line_text}`)")
    };
    let path = match toml::de::DeTable::parse(text) {
        Ok(doc) => entry_path(doc.get_ref(), span),
        Err(_) => return ScenarioError::new("toml", message),
    };
    let path = path.map(|p| cut_to(&p, MAX_QUOTED));
    let missing = missing.map(|m| cut_to(&m, MAX_QUOTED));
    let key = match (path, missing) {
        (Some(p), Some(f)) => format!("{p}.{f}"),
        (Some(p), None) => p,
        (None, Some(f)) => f,
        (None, None) => "toml".into(),
    };
    ScenarioError::new(key, message)
}

/// Longest quoted line in a message [chars]: a 50 MB one-line file is not echoed back.
const MAX_QUOTED: usize = 80;

/// A user-given name or value cut for quoting in a message.
pub(super) fn cut_quoted(text: &str) -> String {
    cut_to(text, MAX_QUOTED)
}

/// Text cut to `max` characters (on a char boundary), marked with "...".
fn cut_to(line: &str, max: usize) -> String {
    match line.char_indices().nth(max) {
        Some((i, _)) => format!("{}...", &line[..i]),
        None => line.to_string(),
    }
}

/// Dotted path of the smallest key or value whose span contains `span` (the deepest on a
/// tie); None for an empty span (the root table) or when nothing contains it.
fn entry_path(doc: &toml::de::DeTable<'_>, span: std::ops::Range<usize>) -> Option<String> {
    use toml::de::{DeTable, DeValue};
    type Entries = Vec<(String, std::ops::Range<usize>)>;
    fn table(t: &DeTable<'_>, prefix: &str, out: &mut Entries) {
        for (k, v) in t.iter() {
            let path = if prefix.is_empty() {
                k.get_ref().to_string()
            } else {
                format!("{prefix}.{}", k.get_ref())
            };
            out.push((path.clone(), k.span()));
            value(v, path, out);
        }
    }
    fn value(v: &toml::Spanned<DeValue<'_>>, path: String, out: &mut Entries) {
        out.push((path.clone(), v.span()));
        match v.get_ref() {
            DeValue::Table(t) => table(t, &path, out),
            DeValue::Array(a) => {
                for (i, item) in a.iter().enumerate() {
                    value(item, format!("{path}[{i}]"), out);
                }
            }
            _ => {}
        }
    }
    if span.is_empty() {
        return None;
    }
    let mut entries = Entries::new();
    table(doc, "", &mut entries);
    let mut best: Option<(String, usize)> = None;
    for (path, s) in entries {
        if s.start <= span.start && span.end <= s.end {
            let len = s.end - s.start;
            if best.as_ref().is_none_or(|b| len <= b.1) {
                best = Some((path, len));
            }
        }
    }
    best.map(|b| b.0)
}

struct Checker {
    errors: Vec<ScenarioError>,
}

impl Checker {
    fn fail(&mut self, key: String, msg: String) {
        self.errors.push(ScenarioError::new(key, msg));
    }
    fn finite(&mut self, key: String, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(key, format!("value {} is not a finite number", num(v)));
            return false;
        }
        true
    }
    fn positive(&mut self, key: String, v: f64) {
        if self.finite(key.clone(), v) && v <= 0.0 {
            self.fail(key, format!("value {}; must be > 0", num(v)));
        }
    }
    fn non_negative(&mut self, key: String, v: f64) {
        if self.finite(key.clone(), v) && v < 0.0 {
            self.fail(key, format!("value {}; must be >= 0", num(v)));
        }
    }
    fn vector(&mut self, key: String, v: [f64; 3]) {
        for (i, x) in v.iter().enumerate() {
            self.finite(format!("{key}[{i}]"), *x);
        }
    }
    /// A position: finite and within +-MAX_COORDINATE, so that distances stay finite.
    fn position(&mut self, key: String, v: [f64; 3]) {
        for (i, x) in v.iter().enumerate() {
            let k = format!("{key}[{i}]");
            if self.finite(k.clone(), *x) && x.abs() > MAX_COORDINATE {
                self.fail(
                    k,
                    format!(
                        "value {}; coordinates must lie within +-{MAX_COORDINATE:e} m",
                        crate::net::admit::num(*x)
                    ),
                );
            }
        }
    }
    fn fraction(&mut self, key: String, v: Option<f64>) {
        if let Some(v) = v
            && self.finite(key.clone(), v)
            && !(0.0..=1.0).contains(&v)
        {
            self.fail(key, format!("value {}; must lie in [0, 1]", num(v)));
        }
    }
    /// Hashed, so that a scenario of 10^6 named nodes validates in linear time.
    fn name<'a>(&mut self, key: String, name: &'a str, seen: &mut HashSet<&'a str>) {
        if name.trim().is_empty() {
            self.fail(key, "empty name; give every entry a unique name".into());
        } else if let Some(c) = name.chars().find(|c| c.is_control()) {
            // Names become topic names and viewer labels, where a control character is
            // invisible or garbles the display; quotes, backslashes and any letters are fine.
            self.fail(
                key,
                format!(
                    "name {name:?} contains the control character U+{:04X}; use printable characters",
                    c as u32
                ),
            );
        } else if !seen.insert(name) {
            self.fail(
                key,
                format!("duplicate name \"{name}\"; names must be unique"),
            );
        }
    }
    fn target(
        &mut self,
        key: &str,
        node: &Option<String>,
        cable: &Option<String>,
        at: Option<f64>,
    ) {
        match (node, cable, at) {
            (Some(_), None, None) | (None, Some(_), Some(_)) => {}
            (Some(_), Some(_), None) => {} // gradient pins name both the node and the cable
            (None, Some(_), None) => self.fail(
                format!("{key}.at"),
                "missing; a target on a cable needs `at` in [0, 1] (or name the `node`)".into(),
            ),
            (Some(_), _, Some(_)) => self.fail(
                format!("{key}.at"),
                "give `node` or `at` (with `cable`), not both".into(),
            ),
            (None, None, Some(_)) => self.fail(
                format!("{key}.cable"),
                "missing; `at` is a fraction along the cable named by `cable`".into(),
            ),
            (None, None, None) => self.fail(
                format!("{key}.node"),
                "missing; give either `node = \"name\"` or `cable = \"name\"` with `at` in [0, 1]"
                    .into(),
            ),
        }
        self.fraction(format!("{key}.at"), at);
    }
}

/// Largest coordinate magnitude [m]: far beyond any structure, small enough that squared
/// distances cannot overflow (see `net::admit`).
pub const MAX_COORDINATE: f64 = 1e150;

/// Most elements a scenario may mesh (all cables together): far above any net this
/// simulator targets, low enough that a typo like `elements = 1000000000000` is an error.
pub const MAX_ELEMENTS: usize = 100_000_000;

/// Checks values that need no cross-reference (ranges, finiteness, exclusive options).
pub fn validate(s: &Scenario) -> Result<(), ScenarioError> {
    let mut c = Checker { errors: Vec::new() };
    let sim = &s.simulation;
    c.positive("simulation.duration".into(), sim.duration);
    if let Some(dt) = sim.dt {
        c.positive("simulation.dt".into(), dt);
        if dt.is_finite() && sim.duration.is_finite() && dt > sim.duration && sim.duration > 0.0 {
            c.fail(
                "simulation.dt".into(),
                format!(
                    "value {} s exceeds simulation.duration = {} s",
                    num(dt),
                    num(sim.duration)
                ),
            );
        }
    }
    if c.finite("simulation.dt_safety".into(), sim.dt_safety)
        && !(sim.dt_safety > 0.0 && sim.dt_safety <= 1.0)
    {
        c.fail(
            "simulation.dt_safety".into(),
            format!("value {}; must lie in (0, 1]", sim.dt_safety),
        );
    }
    c.non_negative("simulation.dt_strain_margin".into(), sim.dt_strain_margin);
    c.non_negative("simulation.mass_damping".into(), sim.mass_damping);
    c.errors.extend(sim.implicit.check());
    if let Some(t) = sim.mass_scaling_dt {
        c.positive("simulation.mass_scaling_dt".into(), t);
    }
    c.vector("simulation.gravity".into(), sim.gravity);
    if sim.threads > 1024 {
        c.fail(
            "simulation.threads".into(),
            format!("value {}; must be 0 (all cores) to 1024", sim.threads),
        );
    }
    c.positive("output.interval".into(), s.output.interval);
    c.non_negative(
        "output.positions_interval".into(),
        s.output.positions_interval,
    );
    c.non_negative("output.scene_interval".into(), s.output.scene_interval);

    let mut names = HashSet::new();
    for (i, m) in s.materials.iter().enumerate() {
        let k = format!("material[{i}]");
        c.name(format!("{k}.name"), &m.name, &mut names);
        let section = m.ea.is_some() || m.ei.is_some() || m.rho_a.is_some();
        let solid = m.youngs_modulus.is_some() || m.density.is_some() || m.diameter.is_some();
        if section && solid {
            c.fail(
                format!("{k}.EA"),
                "give either EA, EI, rhoA or youngs_modulus, density, diameter, not both".into(),
            );
        } else if solid {
            for (name, v) in [
                ("youngs_modulus", m.youngs_modulus),
                ("density", m.density),
                ("diameter", m.diameter),
            ] {
                match v {
                    Some(v) => c.positive(format!("{k}.{name}"), v),
                    None => c.fail(
                        format!("{k}.{name}"),
                        "missing; required with a round section".into(),
                    ),
                }
            }
        } else {
            match m.ea {
                Some(v) => c.positive(format!("{k}.EA"), v),
                None => c.fail(
                    format!("{k}.EA"),
                    "missing; give EA [N] (or youngs_modulus, density, diameter)".into(),
                ),
            }
            match m.rho_a {
                Some(v) => c.positive(format!("{k}.rhoA"), v),
                None => c.fail(format!("{k}.rhoA"), "missing; give rhoA [kg/m]".into()),
            }
            if let Some(v) = m.ei {
                c.non_negative(format!("{k}.EI"), v);
            }
        }
        c.non_negative(format!("{k}.damping_axial"), m.damping_axial);
        c.non_negative(format!("{k}.damping_bending"), m.damping_bending);
        if let Some(b) = m.breaking_load {
            c.positive(format!("{k}.breaking_load"), b);
        }
        if let Some(f) = m.failure_strain {
            let key = format!("{k}.failure_strain");
            if c.finite(key.clone(), f) && !(f > 0.0 && f < 1.0) {
                c.fail(
                    key,
                    format!(
                        "value {}; must lie in (0, 1) (a strain: 0.02 is 2 %)",
                        num(f)
                    ),
                );
            }
        }
    }
    let mut names = HashSet::new();
    for (i, g) in s.groups.iter().enumerate() {
        c.name(format!("group[{i}].name"), &g.name, &mut names);
    }
    let mut names = HashSet::new();
    for (i, n) in s.nodes.iter().enumerate() {
        c.name(format!("node[{i}].name"), &n.name, &mut names);
        c.position(format!("node[{i}].position"), n.position);
    }
    let mut names = HashSet::new();
    let mut total_elements = 0usize;
    for (i, cb) in s.cables.iter().enumerate() {
        let k = format!("cable[{i}]");
        c.name(format!("{k}.name"), &cb.name, &mut names);
        if cb.points.len() < 2 {
            c.fail(
                format!("{k}.points"),
                format!("{} point(s); a cable needs at least 2", cb.points.len()),
            );
        }
        for (j, p) in cb.points.iter().enumerate() {
            if let PointSpec::Coord(v) = p {
                c.position(format!("{k}.points[{j}]"), *v);
            }
        }
        if cb.elements == 0 {
            c.fail(
                format!("{k}.elements"),
                "value 0; must be an integer >= 1".into(),
            );
        } else {
            // Refuse absurd meshes here rather than abort on a failed allocation later.
            let n = cb
                .elements
                .saturating_mul(cb.points.len().saturating_sub(1));
            total_elements = total_elements.saturating_add(n);
            if total_elements > MAX_ELEMENTS {
                c.fail(
                    format!("{k}.elements"),
                    format!(
                        "value {} ({total_elements} elements in all up to this cable); the scenario must mesh at most {MAX_ELEMENTS} elements",
                        cb.elements
                    ),
                );
                total_elements = 0;
            }
        }
        if cb.pretension.is_some() && cb.stress_free_length.is_some() {
            c.fail(
                format!("{k}.pretension"),
                "give pretension or stress_free_length, not both".into(),
            );
        }
        if let Some(t) = cb.pretension {
            c.non_negative(format!("{k}.pretension"), t);
        }
        if let Some(l) = cb.stress_free_length {
            c.positive(format!("{k}.stress_free_length"), l);
        }
    }
    for (i, p) in s.perturbations.iter().enumerate() {
        if p.mode == 0 {
            c.fail(
                format!("perturbation[{i}].mode"),
                "value 0; must be >= 1".into(),
            );
        }
        c.vector(format!("perturbation[{i}].amplitude"), p.amplitude);
    }
    for (i, p) in s.pins.iter().enumerate() {
        let k = format!("pin[{i}]");
        c.target(&k, &p.node, &p.cable, p.at);
        match p.dofs.resolve() {
            Err(why) => c.fail(format!("{k}.dofs"), why),
            Ok(held) => {
                if held.any_gradient() && p.cable.is_none() {
                    c.fail(
                        format!("{k}.cable"),
                        "a pin that holds gradient components must name the cable whose gradient it clamps".into(),
                    );
                }
                if p.kind == PinKind::Penalty && !held.whole_slots() {
                    c.fail(
                        format!("{k}.dofs"),
                        "a component list that holds part of the position or part of the gradient needs kind = \"fixed\"; penalty pins take \"position\" or \"position+gradient\"".into(),
                    );
                }
                if p.motion.is_some() && !held.any_position() {
                    c.fail(
                        format!("{k}.motion"),
                        "the pin holds no position component (\"x\", \"y\", \"z\") for the motion to move; gradients are held still".into(),
                    );
                }
            }
        }
        match p.kind {
            PinKind::Penalty => match p.stiffness {
                Some(k_) => c.positive(format!("{k}.stiffness"), k_),
                None => c.fail(
                    format!("{k}.stiffness"),
                    "missing; a penalty pin needs stiffness [N/m] > 0".into(),
                ),
            },
            PinKind::Fixed => {
                if p.stiffness.is_some() || p.damping != 0.0 {
                    c.fail(
                        format!("{k}.stiffness"),
                        "stiffness/damping apply to kind = \"penalty\" only".into(),
                    );
                }
            }
        }
        c.non_negative(format!("{k}.damping"), p.damping);
        match &p.motion {
            Some(MotionSpec::Sine {
                amplitude,
                frequency,
                phase,
            }) => {
                c.vector(format!("{k}.motion.amplitude"), *amplitude);
                c.non_negative(format!("{k}.motion.frequency"), *frequency);
                c.finite(format!("{k}.motion.phase"), *phase);
            }
            Some(MotionSpec::Linear { velocity }) => {
                c.vector(format!("{k}.motion.velocity"), *velocity)
            }
            None => {}
        }
    }
    for (i, l) in s.loads.iter().enumerate() {
        let k = format!("load[{i}]");
        c.target(&k, &l.node, &l.cable, l.at);
        c.vector(format!("{k}.force"), l.force);
        c.non_negative(format!("{k}.start"), l.start);
        if let Some(e) = l.end
            && c.finite(format!("{k}.end"), e)
            && e < l.start
        {
            c.fail(
                format!("{k}.end"),
                format!("value {}; must be >= start = {}", num(e), num(l.start)),
            );
        }
    }
    let mut names = HashSet::new();
    for (i, p) in s.probes.iter().enumerate() {
        let k = format!("probe[{i}]");
        c.name(format!("{k}.name"), &p.name, &mut names);
        c.target(&k, &p.node, &p.cable, p.at);
    }
    super::validate_antenna::validate_antenna(s, &mut c.errors);
    super::initial_velocity::validate_initial_velocities(
        &s.initial_velocities,
        s.truss.is_some(),
        &mut c.errors,
    );
    if s.cables.is_empty() && s.truss.is_none() {
        c.fail(
            "cable".into(),
            "no [[cable]] given; a scenario needs at least one".into(),
        );
    }
    match c.errors.into_iter().next() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
