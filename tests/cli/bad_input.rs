//! Broken scenarios: each must be refused by both `check` and `run` with exit code 2 and a
//! message naming the offending key, never a panic. The antenna cases (the shipped
//! jiang2020 scenario broken in one place) go through `check` only: an antenna `run` folds
//! the net first and is slower.

use crate::common::{BASE, TempFile, edit, hoopsim, shipped_scenario};

/// BASE followed by more tables.
fn append(extra: &str) -> String {
    format!("{BASE}\n{extra}\n")
}

struct Case {
    name: &'static str,
    /// Scenario text; None: the file is not created.
    text: Option<String>,
    /// Extra arguments after the file, for both `check` and `run`.
    args: &'static [&'static str],
    /// Key path the message must name, in backticks.
    key: &'static str,
    /// Further words the message must contain.
    words: &'static [&'static str],
}

fn case(
    name: &'static str,
    text: String,
    key: &'static str,
    words: &'static [&'static str],
) -> Case {
    Case {
        name,
        text: Some(text),
        args: &[],
        key,
        words,
    }
}

fn cases() -> Vec<Case> {
    let mut v = vec![
        // Unknown keys.
        case(
            "unknown key at top level",
            format!("foo = 1\n{BASE}"),
            "foo",
            &["unknown field"],
        ),
        case(
            "unknown key in [simulation]",
            edit("duration = 0.01", "duration = 0.01\nbogus = 2"),
            "simulation.bogus",
            &["unknown field"],
        ),
        case(
            "unknown key in [[material]]",
            edit("rhoA = 0.01", "rhoA = 0.01\nEA_typo = 1.0"),
            "material[0].EA_typo",
            &["unknown field"],
        ),
        case(
            "unknown key in the last [[pin]]",
            append("stifness = 1.0"),
            "pin[1].stifness",
            &["unknown field"],
        ),
        // Wrong types.
        case(
            "string for a number",
            edit("EA = 1.0e5", "EA = \"stiff\""),
            "material[0].EA",
            &["invalid type"],
        ),
        case(
            "string for the duration",
            edit("duration = 0.01", "duration = \"long\""),
            "simulation.duration",
            &["invalid type"],
        ),
        case(
            "negative element count",
            edit("elements = 4", "elements = -1"),
            "cable[0].elements",
            &["-1"],
        ),
        case(
            "point with two coordinates",
            edit("[1.0, 0.0, 0.0]]", "[1.0, 0.0]]"),
            "cable[0].points",
            &["[x, y, z]"],
        ),
        case(
            "unknown strain measure",
            edit(
                "material = \"wire\"",
                "material = \"wire\"\nstrain = \"log\"",
            ),
            "group[0].strain",
            &["unknown variant"],
        ),
        case(
            "unknown motion type",
            edit(
                "node = \"a\"",
                "node = \"a\"\nmotion = { type = \"spin\", velocity = [0.0, 0.0, 1.0] }",
            ),
            "pin[0].motion.type",
            &["unknown variant"],
        ),
        // Missing required fields and tables.
        case(
            "missing simulation.duration",
            edit("duration = 0.01", "dt = 1.0e-6"),
            "simulation.duration",
            &["missing field"],
        ),
        case(
            "missing cable.elements",
            edit("elements = 4\n", ""),
            "cable[0].elements",
            &["missing field"],
        ),
        case(
            "missing cable.group",
            edit("group = \"g\"\n", ""),
            "cable[0].group",
            &["missing field"],
        ),
        case(
            "missing [simulation]",
            edit("[simulation]\nduration = 0.01\n", ""),
            "simulation",
            &["missing field"],
        ),
        case(
            "empty file",
            String::new(),
            "simulation",
            &["missing field"],
        ),
        case(
            "no cable",
            "[simulation]\nduration = 0.01\n".into(),
            "cable",
            &["at least one"],
        ),
        case(
            "material without rhoA",
            edit("rhoA = 0.01\n", ""),
            "material[0].rhoA",
            &["missing"],
        ),
        case(
            "round section without diameter",
            edit(
                "EA = 1.0e5\nrhoA = 0.01",
                "youngs_modulus = 2.0e11\ndensity = 7800.0",
            ),
            "material[0].diameter",
            &["missing"],
        ),
        case(
            "syntax error",
            append("[[cable]\nname = \"d\""),
            "toml",
            &["line "],
        ),
        // Lengths, stiffness, mass, counts.
        case(
            "zero-length segment (two equal points)",
            edit("[1.0, 0.0, 0.0]]", "[0.0, 0.0, 0.0]]"),
            "cable[0].points[1]",
            &["zero length"],
        ),
        case(
            "cable with one point",
            edit("points = [\"a\", [1.0, 0.0, 0.0]]", "points = [\"a\"]"),
            "cable[0].points",
            &["at least 2"],
        ),
        case(
            "zero EA",
            edit("EA = 1.0e5", "EA = 0.0"),
            "material[0].EA",
            &["must be > 0"],
        ),
        case(
            "negative EA",
            edit("EA = 1.0e5", "EA = -1.0e5"),
            "material[0].EA",
            &["must be > 0"],
        ),
        case(
            "zero rhoA",
            edit("rhoA = 0.01", "rhoA = 0.0"),
            "material[0].rhoA",
            &["must be > 0"],
        ),
        case(
            "negative rhoA",
            edit("rhoA = 0.01", "rhoA = -0.01"),
            "material[0].rhoA",
            &["must be > 0"],
        ),
        case(
            "zero element count",
            edit("elements = 4", "elements = 0"),
            "cable[0].elements",
            &[">= 1"],
        ),
        case(
            "absurd element count",
            edit("elements = 4", "elements = 1000000000000"),
            "cable[0].elements",
            &["at most"],
        ),
        case(
            "zero stress-free length",
            edit("pretension = 10.0", "stress_free_length = 0.0"),
            "cable[0].stress_free_length",
            &["must be > 0"],
        ),
        case(
            "negative pretension",
            edit("pretension = 10.0", "pretension = -10.0"),
            "cable[0].pretension",
            &["must be >= 0"],
        ),
        // Non-finite values.
        case(
            "NaN EA",
            edit("EA = 1.0e5", "EA = nan"),
            "material[0].EA",
            &["not a finite number"],
        ),
        case(
            "NaN node coordinate",
            edit("position = [0.0, 0.0, 0.0]", "position = [0.0, nan, 0.0]"),
            "node[0].position[1]",
            &["not a finite number"],
        ),
        case(
            "inf duration",
            edit("duration = 0.01", "duration = inf"),
            "simulation.duration",
            &["not a finite number"],
        ),
        case(
            "-inf gravity",
            edit(
                "duration = 0.01",
                "duration = 0.01\ngravity = [0.0, 0.0, -inf]",
            ),
            "simulation.gravity[2]",
            &["not a finite number"],
        ),
        // Time step.
        case(
            "negative duration",
            edit("duration = 0.01", "duration = -1.0"),
            "simulation.duration",
            &["must be > 0"],
        ),
        case(
            "dt above the stable bound",
            edit("duration = 0.01", "duration = 2.0\ndt = 1.0"),
            "simulation.dt",
            &["stable"],
        ),
        case(
            "dt longer than the duration",
            edit("duration = 0.01", "duration = 0.01\ndt = 1.0"),
            "simulation.dt",
            &["duration"],
        ),
        case(
            "zero dt",
            edit("duration = 0.01", "duration = 0.01\ndt = 0.0"),
            "simulation.dt",
            &["must be > 0"],
        ),
        case(
            "dt_safety = 0",
            edit("duration = 0.01", "duration = 0.01\ndt_safety = 0.0"),
            "simulation.dt_safety",
            &["(0, 1]"],
        ),
        case(
            "dt_safety > 1",
            edit("duration = 0.01", "duration = 0.01\ndt_safety = 1.5"),
            "simulation.dt_safety",
            &["(0, 1]"],
        ),
        case(
            "zero output interval",
            edit(
                "duration = 0.01",
                "duration = 0.01\n\n[output]\ninterval = 0.0",
            ),
            "output.interval",
            &["must be > 0"],
        ),
        case(
            "too many threads",
            edit("duration = 0.01", "duration = 0.01\nthreads = 5000"),
            "simulation.threads",
            &["1024"],
        ),
        // References between tables.
        case(
            "cable point names a missing node",
            edit("points = [\"a\",", "points = [\"nope\","),
            "cable[0].points[0]",
            &["\"nope\""],
        ),
        case(
            "cable names a missing group",
            edit("group = \"g\"", "group = \"nope\""),
            "cable[0].group",
            &["\"nope\""],
        ),
        case(
            "group names a missing material",
            edit("material = \"wire\"", "material = \"nope\""),
            "group[0].material",
            &["\"nope\""],
        ),
        case(
            "pin on a missing node",
            edit("node = \"a\"", "node = \"nope\""),
            "pin[0].node",
            &["\"nope\""],
        ),
        case(
            "pin on a missing cable",
            edit("cable = \"c\"\nat = 1.0", "cable = \"nope\"\nat = 1.0"),
            "pin[1].cable",
            &["\"nope\""],
        ),
        case(
            "pin at = 1.5",
            edit("at = 1.0", "at = 1.5"),
            "pin[1].at",
            &["[0, 1]"],
        ),
        case(
            "pin cable without at",
            edit("at = 1.0\n", ""),
            "pin[1].at",
            &["missing"],
        ),
        case(
            "node pinned twice",
            append("[[pin]]\ncable = \"c\"\nat = 0.0"),
            "pin[2].node",
            &["already pinned"],
        ),
        case(
            "penalty pin without stiffness",
            edit("node = \"a\"", "node = \"a\"\nkind = \"penalty\""),
            "pin[0].stiffness",
            &["missing"],
        ),
        case(
            "penalty pin with zero stiffness",
            edit(
                "node = \"a\"",
                "node = \"a\"\nkind = \"penalty\"\nstiffness = 0.0",
            ),
            "pin[0].stiffness",
            &["must be > 0"],
        ),
        case(
            "fixed pin with stiffness",
            edit("node = \"a\"", "node = \"a\"\nstiffness = 1.0e3"),
            "pin[0].stiffness",
            &["penalty"],
        ),
        case(
            "position+gradient pin without cable",
            edit("node = \"a\"", "node = \"a\"\ndofs = \"position+gradient\""),
            "pin[0].cable",
            &["gradient"],
        ),
        case(
            "pin dofs: unknown component",
            edit(
                "cable = \"c\"\nat = 1.0",
                "cable = \"c\"\nat = 1.0\ndofs = [\"x\", \"r'x\"]",
            ),
            "pin[1].dofs",
            &["unknown component", "\"r'x\"", "\"y'\""],
        ),
        case(
            "pin dofs: a component twice",
            edit(
                "cable = \"c\"\nat = 1.0",
                "cable = \"c\"\nat = 1.0\ndofs = [\"y\", \"z'\", \"y\"]",
            ),
            "pin[1].dofs",
            &["\"y\"", "twice"],
        ),
        case(
            "pin dofs: unknown word",
            edit(
                "cable = \"c\"\nat = 1.0",
                "cable = \"c\"\nat = 1.0\ndofs = \"gradient\"",
            ),
            "pin[1].dofs",
            &["\"gradient\"", "\"position+gradient\""],
        ),
        case(
            "pin dofs: not a string or a list",
            edit(
                "cable = \"c\"\nat = 1.0",
                "cable = \"c\"\nat = 1.0\ndofs = 3",
            ),
            "pin[1].dofs",
            &["list of component names"],
        ),
        case(
            "pin dofs: a component held by two pins",
            append("[[pin]]\ncable = \"c\"\nat = 0.0\ndofs = [\"z\", \"y'\"]"),
            "pin[2].node",
            &["\"z\"", "already pinned", "pin[0]"],
        ),
        case(
            "pin dofs: gradient components held twice",
            append(
                "[[pin]]\ncable = \"c\"\nat = 0.5\ndofs = [\"y'\"]\n[[pin]]\ncable = \"c\"\nat = 0.5\ndofs = [\"x'\", \"y'\"]",
            ),
            "pin[3].node",
            &["gradient", "\"y'\"", "pin[2]"],
        ),
        case(
            "pin dofs: gradient components without cable",
            edit("node = \"a\"", "node = \"a\"\ndofs = [\"x\", \"z'\"]"),
            "pin[0].cable",
            &["gradient"],
        ),
        case(
            "pin dofs: partial list on a penalty pin",
            edit(
                "cable = \"c\"\nat = 1.0",
                "cable = \"c\"\nat = 1.0\ndofs = [\"x\", \"y\"]\nkind = \"penalty\"\nstiffness = 1.0",
            ),
            "pin[1].dofs",
            &["kind = \"fixed\""],
        ),
        case(
            "pin dofs: motion without a position component",
            edit(
                "cable = \"c\"\nat = 1.0",
                "cable = \"c\"\nat = 1.0\ndofs = [\"y'\"]\nmotion = { type = \"linear\", velocity = [0.0, 0.0, 1.0] }",
            ),
            "pin[1].motion",
            &["position component"],
        ),
        case(
            "duplicate cable names",
            append(
                "[[cable]]\nname = \"c\"\ngroup = \"g\"\npoints = [\"a\", [0.0, 1.0, 0.0]]\nelements = 2",
            ),
            "cable[1].name",
            &["duplicate", "\"c\""],
        ),
        case(
            "duplicate node names",
            append("[[node]]\nname = \"a\"\nposition = [0.0, 1.0, 0.0]"),
            "node[1].name",
            &["duplicate", "\"a\""],
        ),
        case(
            "duplicate probe names",
            append(
                "[[probe]]\nname = \"p\"\nnode = \"a\"\n\n[[probe]]\nname = \"p\"\ncable = \"c\"\nat = 0.5",
            ),
            "probe[1].name",
            &["duplicate"],
        ),
        case(
            "pretension and stress_free_length both given",
            edit(
                "pretension = 10.0",
                "pretension = 10.0\nstress_free_length = 0.99",
            ),
            "cable[0].pretension",
            &["not both"],
        ),
        case(
            "material mixes EA and youngs_modulus",
            edit("rhoA = 0.01", "rhoA = 0.01\nyoungs_modulus = 2.0e11"),
            "material[0].EA",
            &["not both"],
        ),
        case(
            "bending without EI",
            edit("material = \"wire\"", "material = \"wire\"\nbending = true"),
            "group[0].bending",
            &["EI"],
        ),
        case(
            "bending with EI = 0",
            edit("material = \"wire\"", "material = \"wire\"\nbending = true").replacen(
                "rhoA = 0.01",
                "rhoA = 0.01\nEI = 0.0",
                1,
            ),
            "group[0].bending",
            &["EI = 0"],
        ),
        case(
            "pin with neither node nor cable",
            edit("node = \"a\"", "dofs = \"position\""),
            "pin[0].node",
            &["missing"],
        ),
        case(
            "pin with both node and at",
            edit("node = \"a\"", "node = \"a\"\nat = 0.0"),
            "pin[0].at",
            &["not both"],
        ),
        case(
            "load ends before it starts",
            append(
                "[[load]]\ncable = \"c\"\nat = 0.5\nforce = [0.0, 0.0, 1.0]\nstart = 0.005\nend = 0.001",
            ),
            "load[0].end",
            &["start"],
        ),
        case(
            "load on a missing node",
            append("[[load]]\nnode = \"nope\"\nforce = [0.0, 0.0, 1.0]"),
            "load[0].node",
            &["\"nope\""],
        ),
        case(
            "probe on a missing cable",
            append("[[probe]]\nname = \"p\"\ncable = \"nope\"\nat = 0.5"),
            "probe[0].cable",
            &["\"nope\""],
        ),
        case(
            "perturbation mode = 0",
            append("[[perturbation]]\ncable = \"c\"\nmode = 0\namplitude = [0.0, 0.0, 1.0e-4]"),
            "perturbation[0].mode",
            &[">= 1"],
        ),
        case(
            "perturbation of a missing cable",
            append("[[perturbation]]\ncable = \"nope\"\nmode = 1\namplitude = [0.0, 0.0, 1.0e-4]"),
            "perturbation[0].cable",
            &["\"nope\""],
        ),
        // [[initial_velocity]]
        case(
            "initial velocity without a target",
            append("[[initial_velocity]]\nvelocity = [1.0, 0.0, 0.0]"),
            "initial_velocity[0].node",
            &["missing"],
        ),
        case(
            "initial velocity on an unknown cable",
            append("[[initial_velocity]]\ncable = \"nope\"\nvelocity = [1.0, 0.0, 0.0]"),
            "initial_velocity[0].cable",
            &["\"nope\""],
        ),
        case(
            "initial velocity not finite",
            append(
                "[[initial_velocity]]\ncable = \"c\"\nvelocity_gradient = [[0.0, 0.0, 0.0], [0.0, nan, 0.0], [0.0, 0.0, 0.0]]",
            ),
            "initial_velocity[0].velocity_gradient[1][1]",
            &["finite"],
        ),
        case(
            "initial velocity against a fixed pin",
            append("[[initial_velocity]]\ncable = \"c\"\nvelocity = [0.0, 0.0, 1.0]"),
            "initial_velocity[0]",
            &["pin[0]", "fixed", "node \"a\""],
        ),
        case(
            "two initial velocities disagree at a node",
            append(
                "[[initial_velocity]]\ncable = \"c\"\nvelocity_gradient = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]\n\n[[initial_velocity]]\nnode = \"a\"\nvelocity = [0.0, 1.0, 0.0]",
            ),
            "initial_velocity[1]",
            &["initial_velocity[0]", "node \"a\"", "agree"],
        ),
    ];
    // CLI overrides.
    v.push(Case {
        args: &["--dt", "1.0"],
        ..case(
            "--dt above the stable bound",
            BASE.into(),
            "--dt",
            &["stable"],
        )
    });
    v.push(Case {
        args: &["--dt", "0"],
        ..case("--dt = 0", BASE.into(), "--dt", &["> 0"])
    });
    v.push(Case {
        args: &["--until=-1"],
        ..case("--until < 0", BASE.into(), "--until", &["> 0"])
    });
    v.push(Case {
        args: &["--dt", "nan"],
        ..case("--dt = NaN", BASE.into(), "--dt", &["NaN"])
    });
    v.push(Case {
        args: &["--until=inf"],
        ..case("--until = inf", BASE.into(), "--until", &["inf"])
    });
    v.push(Case {
        text: None,
        ..case(
            "file that does not exist",
            String::new(),
            "file",
            &["cannot read"],
        )
    });
    v
}

/// The base scenario itself is valid, so each case fails for the edit it makes.
#[test]
fn base_scenario_is_valid() {
    let f = TempFile::with_text("base", BASE);
    let path = f.path.to_str().expect("utf-8 temp path");
    let check = hoopsim(["check", path]);
    assert_eq!(check.code, Some(0), "check: {}", check.describe());
    let run = hoopsim(["run", path, "--no-record"]);
    assert_eq!(run.code, Some(0), "run: {}", run.describe());
}

/// What is wrong with a refusal of a bad scenario: anything but exit code 2, a panic,
/// stderr without `key` or any of `words`, or output on stdout. Empty when it is right.
fn refusal_faults(r: &crate::support::Run, key: &str, words: &[&str]) -> Vec<String> {
    let mut wrong = Vec::new();
    if r.code != Some(2) {
        wrong.push(format!("exit code {:?}, expected 2", r.code));
    }
    if r.stderr.contains("panicked") {
        wrong.push("panicked".to_string());
    }
    if !r.stderr.contains(key) {
        wrong.push(format!("stderr does not name {key}"));
    }
    for w in words {
        if !r.stderr.contains(w) {
            wrong.push(format!("stderr lacks {w:?}"));
        }
    }
    if !r.stdout.is_empty() {
        wrong.push("stdout is not empty".to_string());
    }
    wrong
}

#[test]
fn broken_scenarios_exit_2_naming_the_key() {
    let cases = cases();
    assert!(cases.len() >= 25);
    let mut names: Vec<_> = cases.iter().map(|c| c.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), cases.len(), "case names must be unique");

    let mut failures = Vec::new();
    for c in &cases {
        let file = match &c.text {
            Some(text) => TempFile::with_text("bad", text),
            None => TempFile::new("missing", "toml"),
        };
        let path = file.path.to_str().expect("utf-8 temp path");
        let check: Vec<&str> = ["check", path].iter().chain(c.args).copied().collect();
        let run: Vec<&str> = ["run", path, "--no-record"]
            .iter()
            .chain(c.args)
            .copied()
            .collect();
        for args in [check, run] {
            let r = hoopsim(&args);
            let wrong = refusal_faults(&r, &format!("`{}`", c.key), c.words);
            if !wrong.is_empty() {
                failures.push(format!(
                    "[{}] hoopsim {}: {}\n  stderr: {}",
                    c.name,
                    args[0],
                    wrong.join("; "),
                    r.stderr.trim_end()
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} invocations misbehaved:\n{}",
        failures.len(),
        2 * cases.len(),
        failures.join("\n")
    );
}

/// `run`-only overrides are checked like the scenario values they replace.
#[test]
fn run_overrides_are_checked() {
    let f = TempFile::with_text("threads", BASE);
    let path = f.path.to_str().expect("utf-8 temp path");
    let r = hoopsim(["run", path, "--no-record", "--threads", "5000"]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("`--threads`"), "{}", r.describe());
    assert!(!r.stderr.contains("panicked"), "{}", r.describe());
}

/// The shipped jiang2020 antenna, which every antenna case breaks in one place.
fn antenna_base() -> String {
    let path = shipped_scenario("jiang2020.toml");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

/// Line range (header excluded) of top-level table `[table]` in `text`.
fn table_lines(lines: &[&str], table: &str) -> (usize, usize) {
    let header = format!("[{table}]");
    let start = lines
        .iter()
        .position(|l| l.trim() == header)
        .unwrap_or_else(|| panic!("no {header} in jiang2020.toml"));
    let end = lines[start + 1..]
        .iter()
        .position(|l| l.trim_start().starts_with('['))
        .map_or(lines.len(), |i| start + 1 + i);
    (start, end)
}

/// jiang2020 with `key = ...` of `[table]` replaced by `key = value`; the key must be in the
/// file, so no case is a no-op whatever its value there.
fn antenna_edit(table: &str, key: &str, value: &str) -> String {
    let text = antenna_base();
    let mut lines: Vec<&str> = text.lines().collect();
    let (start, end) = table_lines(&lines, table);
    let i = (start + 1..end)
        .find(|&i| {
            lines[i]
                .strip_prefix(key)
                .is_some_and(|r| r.trim_start().starts_with('='))
        })
        .unwrap_or_else(|| panic!("no `{key} =` in [{table}] of jiang2020.toml"));
    let line = format!("{key} = {value}");
    lines[i] = &line;
    lines.join("\n") + "\n"
}

/// jiang2020 with `line` added at the top of `[table]` (a key the file does not set).
fn antenna_add(table: &str, line: &str) -> String {
    let text = antenna_base();
    let mut lines: Vec<&str> = text.lines().collect();
    let (start, _) = table_lines(&lines, table);
    let key = line.split('=').next().unwrap_or("").trim();
    assert!(
        !lines
            .iter()
            .any(|l| l.split('=').next().unwrap_or("").trim() == key),
        "jiang2020.toml already sets {key:?}: use antenna_edit"
    );
    lines.insert(start + 1, line);
    lines.join("\n") + "\n"
}

/// jiang2020 without the table `[table]`.
fn antenna_without(table: &str) -> String {
    let text = antenna_base();
    let mut lines: Vec<&str> = text.lines().collect();
    let (start, end) = table_lines(&lines, table);
    lines.drain(start..end);
    lines.join("\n") + "\n"
}

fn antenna_cases() -> Vec<Case> {
    vec![
        // [truss]
        case(
            "odd number of cells",
            antenna_edit("truss", "cells", "7"),
            "truss.cells",
            &["value 7", "even"],
        ),
        case(
            "fewer than 4 cells",
            antenna_edit("truss", "cells", "2"),
            "truss.cells",
            &["value 2", ">= 4"],
        ),
        case(
            "absurd number of cells",
            antenna_edit("truss", "cells", "1000000000"),
            "truss.cells",
            &["at most 1000"],
        ),
        case(
            "zero vertical length",
            antenna_edit("truss", "vertical_length", "0.0"),
            "truss.vertical_length",
            &["value 0", "> 0"],
        ),
        case(
            "negative horizontal length",
            antenna_edit("truss", "horizontal_length", "-1.0"),
            "truss.horizontal_length",
            &["value -1", "> 0"],
        ),
        case(
            "theta0 = 0",
            antenna_edit("truss", "theta0", "0.0"),
            "truss.theta0",
            &["value 0", "(0, pi/2)"],
        ),
        case(
            "theta0 = 1.6 (beyond pi/2)",
            antenna_edit("truss", "theta0", "1.6"),
            "truss.theta0",
            &["value 1.6", "(0, pi/2)"],
        ),
        case(
            "theta0 = NaN",
            antenna_edit("truss", "theta0", "nan"),
            "truss.theta0",
            &["NaN"],
        ),
        case(
            "lock angle below theta0",
            antenna_add("truss", "lock_angle = 0.03"),
            "truss.lock_angle",
            &["value 0.03", "theta0"],
        ),
        case(
            "lock angle off pi/2 with a net",
            antenna_add("truss", "lock_angle = 1.5"),
            "truss.lock_angle",
            &["value 1.5", "pi/2", "[net]"],
        ),
        case(
            "tube bore wider than the rod",
            antenna_add("truss", "rod_inner_diameter = 0.03"),
            "truss.rod_inner_diameter",
            &["value 0.03", "rod_diameter"],
        ),
        case(
            "zero closure stiffness",
            antenna_edit("truss", "closure_stiffness", "0.0"),
            "truss.closure_stiffness",
            &["> 0"],
        ),
        case(
            "unknown root kind",
            antenna_edit("truss", "root", "\"hovering\""),
            "truss.root",
            &["unknown variant", "hovering"],
        ),
        case(
            "unknown key in [truss]",
            antenna_add("truss", "bogus = 1"),
            "truss.bogus",
            &["unknown field"],
        ),
        // [drive]
        case(
            "bearing friction at or above the pulley radius",
            antenna_edit("drive", "friction_factor", "2.0"),
            "drive.friction_factor",
            &["pulley_radius", "(0, 1]"],
        ),
        case(
            "zero pulley radius",
            antenna_edit("drive", "pulley_radius", "0.0"),
            "drive.pulley_radius",
            &["value 0", "> 0"],
        ),
        case(
            "spring range ends at 0",
            antenna_edit("drive", "spring_end", "0.0"),
            "drive.spring_end",
            &["(0, pi]"],
        ),
        case(
            "unknown motor profile",
            antenna_edit("drive", "motor", "{ profile = \"warp\", force = 8.0 }"),
            "drive.motor.profile",
            &["unknown variant", "warp"],
        ),
        case(
            "ramp profile without ramp_time",
            antenna_edit("drive", "motor", "{ profile = \"ramp\", force = 8.0 }"),
            "drive.motor.ramp_time",
            &["missing field"],
        ),
        case(
            "speed profile with zero gain",
            antenna_edit(
                "drive",
                "motor",
                "{ profile = \"speed\", speed = 0.1, force_limit = 8.0, gain = 0.0 }",
            ),
            "drive.motor.gain",
            &["> 0"],
        ),
        case(
            "negative motor start time",
            antenna_add("drive", "motor_start_time = -1.0"),
            "drive.motor_start_time",
            &[">= 0"],
        ),
        // [net]
        case(
            "zero subdivision",
            antenna_edit("net", "subdivision", "0"),
            "net.subdivision",
            &["value 0", ">= 1"],
        ),
        case(
            "absurd subdivision",
            antenna_edit("net", "subdivision", "100000"),
            "net.subdivision",
            &["at most"],
        ),
        case(
            "absurd tie element count",
            antenna_add("net", "tie_elements = 100000000"),
            "net.tie_elements",
            &["at most"],
        ),
        case(
            "zero front focal length",
            antenna_edit("net", "focal_length_front", "0.0"),
            "net.focal_length_front",
            &["value 0", "> 0"],
        ),
        case(
            "negative net offset",
            antenna_add("net", "offset = -0.5"),
            "net.offset",
            &["value -0.5", ">= 0"],
        ),
        case(
            "net offset bringing the front net down to the rear net",
            antenna_add("net", "offset = 4.0"),
            "net.offset",
            &["value 4", "rear net", "truss.vertical_length"],
        ),
        case(
            "front focal length too short for the truss height",
            antenna_edit("net", "focal_length_front", "0.5"),
            "net.focal_length_front",
            &["rear apex", "truss.vertical_length"],
        ),
        case(
            "rear net without tension under form-finding",
            antenna_edit("net", "tension_rear", "0.0"),
            "net.tension_rear",
            &["form_finding"],
        ),
        case(
            "front net names a missing group",
            antenna_edit("net", "group_front", "\"nope\""),
            "net.group_front",
            &["\"nope\""],
        ),
        // [coupling], [fold]
        case(
            "zero substeps",
            antenna_edit("coupling", "substeps", "0"),
            "coupling.substeps",
            &["value 0", ">= 1"],
        ),
        case(
            "zero fold rate",
            antenna_edit("fold", "rate", "0.0"),
            "fold.rate",
            &["value 0", "> 0"],
        ),
        case(
            "initial velocity on an antenna",
            format!("{}\n[[initial_velocity]]\nnode = \"x\"\n", antenna_base()),
            "initial_velocity[0]",
            &["antenna", "at rest"],
        ),
        // Tables that need each other.
        case(
            "[drive] without [truss]",
            antenna_without("truss"),
            "drive",
            &["[truss]"],
        ),
        case(
            "[truss] without [drive]",
            antenna_without("drive"),
            "drive",
            &["missing", "[drive]"],
        ),
    ]
}

/// The antenna base itself is valid, so each antenna case fails for the edit it makes.
#[test]
fn antenna_base_is_valid() {
    let f = TempFile::with_text("antenna-base", &antenna_base());
    let path = f.path.to_str().expect("utf-8 temp path");
    let check = hoopsim(["check", path]);
    assert_eq!(check.code, Some(0), "check: {}", check.describe());
}

#[test]
fn broken_antenna_scenarios_exit_2_naming_the_key() {
    let cases = antenna_cases();
    let mut names: Vec<_> = cases.iter().map(|c| c.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), cases.len(), "case names must be unique");

    let mut failures = Vec::new();
    for c in &cases {
        let text = c.text.as_deref().expect("antenna cases carry text");
        let file = TempFile::with_text("bad-antenna", text);
        let path = file.path.to_str().expect("utf-8 temp path");
        let r = hoopsim(["check", path]);
        // The key is the error's own key, not one quoted inside another key's message.
        let key = format!("invalid scenario: `{}`", c.key);
        let wrong = refusal_faults(&r, &key, c.words);
        if !wrong.is_empty() {
            failures.push(format!(
                "[{}] hoopsim check: {}\n  stderr: {}",
                c.name,
                wrong.join("; "),
                r.stderr.trim_end()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} antenna cases misbehaved:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
