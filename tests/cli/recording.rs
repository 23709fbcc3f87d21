//! `hoopsim run` recordings: a normal run of the shipped taut string, and a forced
//! unstable step that diverges yet leaves a complete, readable MCAP file.

use crate::common::{TempFile, hoopsim, read_mcap, report_number, shipped_scenario, topic_counts};

/// The stable step bound `check` reports for a scenario.
fn stable_bound(scenario: &str) -> f64 {
    let r = hoopsim(["check", scenario]);
    assert_eq!(r.code, Some(0), "{}", r.describe());
    report_number(&r.stdout, "stable dt bound")
}

#[test]
fn forced_unstable_step_diverges_with_a_complete_recording() {
    let scenario = shipped_scenario("taut_string.toml");
    let scenario = scenario.to_str().expect("utf-8 path");
    let dt = format!("{:e}", 3.0 * stable_bound(scenario));
    let out = TempFile::new("diverge", "mcap");
    let out_path = out.path.to_str().expect("utf-8 temp path");

    // Without --force-dt the step is refused and nothing is written.
    let refused = hoopsim(["run", scenario, "--dt", &dt, "--out", out_path]);
    assert_eq!(refused.code, Some(2), "{}", refused.describe());
    assert!(refused.stderr.contains("`--dt`"), "{}", refused.describe());
    assert!(!out.path.exists(), "a refused run wrote {out_path}");

    let r = hoopsim([
        "run",
        scenario,
        "--dt",
        &dt,
        "--force-dt",
        "--out",
        out_path,
    ]);
    assert_eq!(r.code, Some(3), "{}", r.describe());
    assert!(!r.stderr.contains("panicked"), "{}", r.describe());
    assert!(r.stderr.contains("diverged"), "{}", r.describe());
    assert!(
        r.stderr.contains("t = "),
        "no time in stderr: {}",
        r.describe()
    );
    assert!(
        r.stderr.contains("element "),
        "no element in stderr: {}",
        r.describe()
    );

    let messages = read_mcap(&out.path);
    let counts = topic_counts(&messages);
    assert!(counts.get("/energy").is_some_and(|&n| n >= 1), "{counts:?}");
    let diverged: Vec<_> = messages
        .iter()
        .filter(|(topic, m)| topic == "/events" && m.to_string().contains("diverged"))
        .collect();
    assert_eq!(
        diverged.len(),
        1,
        "one divergence event expected: {counts:?}"
    );
    // It stopped early: the last energy record is before the scenario's 0.2 s.
    let last_t = messages
        .iter()
        .filter(|(topic, _)| topic == "/energy")
        .filter_map(|(_, m)| m["t"].as_f64())
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(last_t < 0.2, "last /energy at t = {last_t}");
    let event_t = diverged[0].1["t"].as_f64().expect("event has t");
    assert!(
        event_t >= last_t - 1e-12,
        "event t {event_t} < last record {last_t}"
    );
}

#[test]
fn taut_string_run_records_every_topic() {
    let scenario = shipped_scenario("taut_string.toml");
    let scenario = scenario.to_str().expect("utf-8 path");
    let out = TempFile::new("taut", "mcap");
    let out_path = out.path.to_str().expect("utf-8 temp path");
    let r = hoopsim(["run", scenario, "--until", "0.01", "--out", out_path]);
    assert_eq!(r.code, Some(0), "{}", r.describe());
    assert!(!r.stderr.contains("panicked"), "{}", r.describe());
    assert!(r.stdout.contains(out_path), "{}", r.describe());

    let messages = read_mcap(&out.path);
    let counts = topic_counts(&messages);
    // Scalars every 1e-4 s over 0.01 s (about 100), positions every 0.01 s (t = 0 and the end).
    for (topic, at_least) in [
        ("/energy", 50),
        ("/net/positions", 2),
        ("/probe/mid", 50),
        ("/tension/string", 50),
    ] {
        let n = counts.get(topic).copied().unwrap_or(0);
        assert!(
            n >= at_least,
            "{topic}: {n} messages, expected >= {at_least}; {counts:?}"
        );
    }
    assert!(
        messages
            .iter()
            .any(|(topic, m)| topic == "/events" && m.to_string().contains("completed")),
        "no completion event: {counts:?}"
    );
    // The run reached --until, and the midpoint moves by about the 1e-4 m pluck.
    let last_t = messages
        .iter()
        .filter(|(topic, _)| topic == "/energy")
        .filter_map(|(_, m)| m["t"].as_f64())
        .fold(f64::NEG_INFINITY, f64::max);
    assert!((last_t - 0.01).abs() < 1e-4, "last /energy at t = {last_t}");
    for (_, m) in messages.iter().filter(|(topic, _)| topic == "/probe/mid") {
        let z = m["z"].as_f64().expect("probe z");
        assert!(z.abs() <= 1.01e-4, "/probe/mid z = {z}");
        let x = m["x"].as_f64().expect("probe x");
        assert!((x - 1.0).abs() < 1e-6, "/probe/mid x = {x}");
    }
}
