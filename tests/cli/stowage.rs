//! `failure_strain` and the stowability lines of `hoopsim check` (issue 9, Build 5): bad
//! values refused naming the key, the warning on and off. `check` needs no fold for the
//! geometric bound (it is kinematic), so these cost one `check` each.

use super::common::*;

fn check(sets: &[&str]) -> crate::support::Run {
    let scenario = shipped_scenario("jiang2020.toml");
    let mut args: Vec<std::ffi::OsString> = vec!["check".into(), scenario.into()];
    for s in ["net.subdivision=2"].iter().chain(sets) {
        args.push("--set".into());
        args.push(s.into());
    }
    hoopsim(args)
}

#[test]
fn failure_strain_out_of_range_is_refused_naming_the_key() {
    for bad in ["0.0", "1.0", "-0.01", "1.5", "nan", "inf"] {
        let r = check(&[&format!("material[0].failure_strain={bad}")]);
        assert_eq!(r.code, Some(2), "{bad}: {}", r.describe());
        assert!(
            r.stderr.contains("material[0].failure_strain"),
            "{bad}: {}",
            r.describe()
        );
        assert!(!r.stderr.contains("panicked"), "{}", r.describe());
    }
    let r = check(&["material[0].failure_strain=\"two\""]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("failure_strain"), "{}", r.describe());
}

#[test]
fn check_reports_the_bound_and_warns_above_the_failure_strain() {
    // jiang2020's rim paths are stretched when stowed (the bound is positive, see README
    // "Stowability"): a failure strain of 0.1 % lies below it, 90 % far above.
    let r = check(&[]).ok();
    let bound = report_number(&r.stdout, "stowed strain bound");
    assert!(bound > 0.001 && bound < 0.9, "{}", r.stdout);
    assert!(!r.stdout.contains("\nwarning "), "{}", r.stdout);
    let r = check(&["material[0].failure_strain=0.001"]).ok();
    assert!(
        r.stdout
            .lines()
            .any(|l| l.starts_with("warning ") && l.contains("failure_strain 0.001")),
        "{}",
        r.stdout
    );
    let r = check(&["material[0].failure_strain=0.9"]).ok();
    assert!(!r.stdout.contains("\nwarning "), "{}", r.stdout);
}
