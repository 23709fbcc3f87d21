//! Extreme finite input (issue 13, class 1): every finite value gets exit 0 or 2 from
//! `check`, never a panic or a saturated count; values whose derived physics over- or
//! underflows are refused with the responsible key; numbers in messages are short.

use crate::common::{BASE, TempFile, edit, hoopsim, shipped_scenario};
use hoopsim::error::HoopError;
use hoopsim::fuzz::check_case;
use hoopsim::solver::run::{Overrides, Prepared};

/// The key of the refusal, failing the test on acceptance or another error.
fn refused_key(text: &str, ov: &Overrides) -> String {
    match Prepared::from_text(text, ov) {
        Err(HoopError::Scenario(e)) => {
            assert!(!e.message.contains("000000000"), "long number: {e}");
            e.key
        }
        Err(e) => panic!("not a scenario error: {e}\n{text}"),
        Ok(p) => panic!("accepted ({} steps, dt {:e}):\n{text}", p.steps, p.dt),
    }
}

#[test]
fn extreme_values_are_refused_with_the_responsible_key() {
    let solid = "youngs_modulus = 2e11\ndensity = 7800.0\ndiameter = 1e160";
    let cases: Vec<(String, &str)> = vec![
        // The examples, one of each kind.
        (
            format!("{BASE}\n[[node]]\nname = \"orphan\"\nposition = [5.0, 5.0, 5.0]\n"),
            "node[1].name",
        ),
        (
            format!(
                "{}\n[[node]]\nname = \"orphan\"\nposition = [5.0, 5.0, 5.0]\n[[load]]\nnode = \"orphan\"\nforce = [1.0, 0.0, 0.0]\n",
                edit("duration = 0.01", "duration = 0.01\nmass = \"lumped\"")
            ),
            "node[1].name",
        ),
        (edit("rhoA = 0.01", "rhoA = 1e-320"), "material[0].rhoA"),
        // The implicit scheme's keys: rho_inf out of range, and given to the
        // energy-momentum scheme, which has no such parameter.
        (
            edit(
                "duration = 0.01",
                "duration = 0.01\nimplicit = { rho_inf = 1.5 }",
            ),
            "simulation.implicit.rho_inf",
        ),
        (
            edit(
                "duration = 0.01",
                "duration = 0.01\nimplicit = { scheme = \"energy_momentum\", rho_inf = 0.5 }",
            ),
            "simulation.implicit.rho_inf",
        ),
        (edit("rhoA = 0.01", "rhoA = 1e300"), "material[0].rhoA"),
        (edit("EA = 1.0e5", "EA = 1e308"), "material[0].EA"),
        (edit("EA = 1.0e5", "EA = 1e300"), "material[0].EA"),
        (
            edit("EA = 1.0e5\nrhoA = 0.01", solid),
            "material[0].diameter",
        ),
        (
            edit("pretension = 10.0", "stress_free_length = 1e-300"),
            "cable[0].stress_free_length",
        ),
        (
            edit("pretension = 10.0", "stress_free_length = 1e300"),
            "cable[0].stress_free_length",
        ),
        (
            edit("pretension = 10.0", "pretension = 1e300"),
            "cable[0].pretension",
        ),
        (
            edit("pretension = 10.0", "pretension = 1e6"),
            "cable[0].pretension",
        ),
        (
            edit("[1.0, 0.0, 0.0]", "[1e308, 0.0, 0.0]"),
            "cable[0].points[1][0]",
        ),
        (
            edit("[0.0, 0.0, 0.0]", "[0.0, -1e200, 0.0]"),
            "node[0].position[1]",
        ),
        // Tiny geometry: the gradient mass rhoA L0^3 underflows.
        (
            edit("[1.0, 0.0, 0.0]", "[1e-60, 0.0, 0.0]"),
            "cable[0].points",
        ),
        (
            edit("duration = 0.01", "duration = 0.01\ndt = 1e-320"),
            "simulation.dt",
        ),
        (
            edit("duration = 0.01", "duration = 0.01\ndt = 5e-324"),
            "simulation.dt",
        ),
        (
            edit("duration = 0.01", "duration = 1e300"),
            "simulation.duration",
        ),
        (
            edit(
                "duration = 0.01",
                "duration = 0.01\ngravity = [0.0, 0.0, -1e300]",
            ),
            "simulation.gravity",
        ),
        (
            format!("{BASE}\n[[load]]\nnode = \"a\"\nforce = [1e300, 0.0, 0.0]\n"),
            "load[0].force",
        ),
        (
            edit(
                "[[pin]]\nnode = \"a\"",
                "[[pin]]\nnode = \"a\"\nkind = \"penalty\"\nstiffness = 1e300",
            ),
            "pin[0].stiffness",
        ),
        (
            edit(
                "[[pin]]\nnode = \"a\"",
                "[[pin]]\nnode = \"a\"\nmotion = { type = \"sine\", amplitude = [1.0, 0.0, 0.0], frequency = 1e200 }",
            ),
            "pin[0].motion",
        ),
    ];
    for (text, key) in &cases {
        assert_eq!(refused_key(text, &Overrides::default()), *key, "{text}");
    }
    let until = Overrides {
        until: Some(1e300),
        ..Default::default()
    };
    assert_eq!(refused_key(BASE, &until), "--until");
    let dt = Overrides {
        dt: Some(1e-300),
        ..Default::default()
    };
    assert_eq!(refused_key(BASE, &dt), "--dt");
    // A fold that would take 1e300 s.
    let jiang = std::fs::read_to_string(shipped_scenario("jiang2020.toml")).unwrap();
    let slow = jiang.replacen("rate = 1.0\n", "rate = 1e-300\n", 1);
    assert_ne!(slow, jiang);
    assert_eq!(refused_key(&slow, &Overrides::default()), "fold.rate");
}

#[test]
fn every_extreme_in_every_numeric_slot_gets_exit_0_or_2() {
    // The class, not the examples: each number of the base scenario replaced by each
    // extreme a user can type must be accepted with finite numbers or refused with a key.
    let extremes = [
        "0.0",
        "-0.0",
        "-1.0",
        "5e-324",
        "1e-320",
        "1e-300",
        "1e-151",
        "1e-30",
        "1e30",
        "1e151",
        "1e300",
        "1.7976931348623157e308",
        "-1e308",
        "nan",
        "inf",
        "-inf",
    ];
    let numbers: Vec<(usize, usize)> = {
        // (start, end) of every numeric literal in BASE.
        let b = BASE.as_bytes();
        let mut v = Vec::new();
        let mut i = 0;
        while i < b.len() {
            let starts =
                (b[i].is_ascii_digit() || b[i] == b'-') && i > 0 && matches!(b[i - 1], b' ' | b'[');
            if starts {
                let j = (i + 1..b.len())
                    .find(|&j| !(b[j].is_ascii_alphanumeric() || b"+-.".contains(&b[j])))
                    .unwrap_or(b.len());
                v.push((i, j));
                i = j;
            } else {
                i += 1;
            }
        }
        v
    };
    assert!(numbers.len() >= 12, "found {} numbers", numbers.len());
    let mut accepted = 0;
    for &(a, b) in &numbers {
        for x in extremes {
            let text = format!("{}{x}{}", &BASE[..a], &BASE[b..]);
            match check_case(&text, &Overrides::default()) {
                Ok(true) => accepted += 1,
                Ok(false) => {}
                Err(e) => panic!("{e}\n{text}"),
            }
        }
    }
    // Some replacements are harmless (a zero coordinate), so not everything is refused.
    assert!(accepted > 0);
}

#[test]
fn check_refuses_with_exit_2_and_short_numbers() {
    let f = TempFile::with_text("ea-overflow", &edit("EA = 1.0e5", "EA = 1e300"));
    let r = hoopsim(["check".as_ref(), f.path.as_os_str()]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("`material[0].EA`"), "{}", r.describe());
    assert!(r.stderr.contains("1e300"), "{}", r.describe());
    let f = TempFile::with_text("until", BASE);
    let r = hoopsim([
        "check".as_ref(),
        f.path.as_os_str(),
        "--until".as_ref(),
        "1e300".as_ref(),
    ]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("`--until`"), "{}", r.describe());
    assert!(
        !r.stdout.contains("18446744073709551615"),
        "{}",
        r.describe()
    );
    // An echoed line is cut.
    let long = format!("{BASE}\n{} = 1\n", "k".repeat(5000));
    let f = TempFile::with_text("long-line", &long);
    let r = hoopsim(["check".as_ref(), f.path.as_os_str()]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.len() < 1500, "{} bytes on stderr", r.stderr.len());
}

/// jiang2020's truss without its net, with `from` replaced by `to` and a given dt (the
/// net's bound is then absent, so only the truss's values decide).
fn truss_alone(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(shipped_scenario("jiang2020.toml")).unwrap();
    let (cut, end) = (
        text.find("[net]").unwrap(),
        text.find("[coupling]").unwrap(),
    );
    let t = format!("{}{}", &text[..cut], &text[end..]);
    assert!(t.contains(from), "{from:?} not in jiang2020.toml");
    t.replacen(from, to, 1).replacen(
        "[simulation]",
        "[simulation]\ndt = 1e-4\nforce_dt = true",
        1,
    )
}

/// A truss whose values are each finite but whose mass matrix overflows (rods of 1e120 m:
/// entries L2^2 m ~ 1e360) or whose masses do: `check` passed them and the run panicked in
/// the truss step's Cholesky factorization (dynamics.rs, "M + h C_l + h^2 K_l is SPD").
/// Now refused with the most extreme of the values that set the matrix.
#[test]
fn a_truss_whose_mass_matrix_overflows_is_refused_with_its_key() {
    for (from, to, key) in [
        (
            "horizontal_length = 1.0",
            "horizontal_length = 1e160",
            "truss.horizontal_length",
        ),
        (
            "horizontal_length = 1.0",
            "horizontal_length = 1e120",
            "truss.horizontal_length",
        ),
        (
            "vertical_length = 1.2",
            "vertical_length = 1e160",
            "truss.vertical_length",
        ),
        ("joint_mass = 0.2", "joint_mass = 1e308", "truss.joint_mass"),
    ] {
        let text = truss_alone(from, to);
        assert_eq!(refused_key(&text, &Overrides::default()), key, "{to}");
        // And through the CLI: exit 2 from both check and run, never 101.
        let f = TempFile::with_text("truss_scale", &text);
        let path = f.path.to_str().unwrap();
        for args in [vec!["check", path], vec!["run", path, "--no-record"]] {
            let r = hoopsim(&args);
            assert_eq!(r.code, Some(2), "{args:?} {to}: {}", r.stderr);
            assert!(r.stderr.contains(key), "{}", r.stderr);
        }
    }
}
