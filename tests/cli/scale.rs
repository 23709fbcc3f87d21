//! Scale: `check` on a 20 000-element net in bounded time, refusals of scenarios beyond
//! the machine before anything large is allocated, the real-antenna scenarios (check,
//! fold and the first moments of the deployment on coarse variants) and the mass-scaling
//! lever.

use crate::common::{TempFile, hoopsim, report_field, report_number, shipped_scenario};
use crate::support::scenario_text;
use std::time::Instant;

/// jiang2020 at subdivision 22: 20 713 elements. The dense form-finding took more than
/// 60 s at 17 149 elements (and O(n^3)); the sparse one plus the rest of `check` takes
/// 0.35 s on this 2-core machine (README "Scaling"), plus the 0.3 s calibration. The
/// bound of 30 s is ~45x the measured time, generous for a loaded CI machine, and still
/// fails for any return of the cubic or quadratic stages (> 60 s here).
#[test]
fn check_of_a_20k_element_net_finishes_in_seconds() {
    let text = scenario_text("jiang2020.toml").replace("subdivision = 6", "subdivision = 22");
    let f = TempFile::with_text("jiang-m22", &text);
    let t = Instant::now();
    let r = hoopsim(["check", f.path.to_str().unwrap()]).ok();
    let wall = t.elapsed().as_secs_f64();
    assert_eq!(report_field(&r.stdout, "elements"), "20713", "{}", r.stdout);
    assert!(wall < 30.0, "check took {wall:.1} s:\n{}", r.stdout);
    let budget = report_number(&r.stdout, "peak memory budget");
    assert!(budget > 1.0 && budget < 1024.0, "{}", r.stdout);
    assert!(
        r.stdout.contains("wall-time estimate  cpu")
            && r.stdout.contains("element-steps/s measured"),
        "{}",
        r.stdout
    );
}

/// A scenario at the documented element limit (10^8, one cable) and an antenna net of
/// 3.6e7 elements are refused with exit 2 and the key and figures, not aborted on an
/// allocation (which would be exit 134 with no message).
#[test]
fn scenarios_beyond_the_machine_are_refused_before_allocating() {
    let huge = r#"
[simulation]
duration = 1.0
[[material]]
name = "m"
EA = 100.0
rhoA = 0.01
[[group]]
name = "g"
material = "m"
[[cable]]
name = "c"
group = "g"
points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
elements = 100000000
"#;
    let f = TempFile::with_text("huge-cable", huge);
    let antenna = scenario_text("jiang2020.toml").replace("subdivision = 6", "subdivision = 1000");
    let g = TempFile::with_text("huge-net", &antenna);
    for (file, key) in [(&f, "cable[0].elements"), (&g, "net.subdivision")] {
        let t = Instant::now();
        let r = hoopsim(["check", file.path.to_str().unwrap()]);
        assert_eq!(r.code, Some(2), "{}", r.describe());
        assert!(
            r.stderr.contains(&format!("`{key}`"))
                && r.stderr.contains("bytes")
                && r.stderr.contains("MemTotal"),
            "{}",
            r.describe()
        );
        assert!(r.stdout.is_empty(), "{}", r.describe());
        // Refused from the counts: no generation, no model (well under a second here).
        assert!(t.elapsed().as_secs_f64() < 10.0);
    }
}

/// The real-antenna scenarios check: counts, a stable step set by the stiff cords
/// (c = sqrt(E/rho) = 8.6 km/s over elements of centimetres to decimetres: 1e-6 to
/// 1e-5 s), element-steps, memory and a calibrated CPU estimate.
#[test]
fn real_antennas_check_with_a_calibrated_estimate() {
    for name in ["astromesh12m.toml", "antenna30m.toml"] {
        let r = hoopsim(["check", shipped_scenario(name).to_str().unwrap()]).ok();
        let out = &r.stdout;
        assert_eq!(report_field(out, "elements"), "30985", "{name}:\n{out}");
        let bound = report_number(out, "stable dt bound");
        assert!(bound > 1e-7 && bound < 1e-5, "{name}: {bound:e}\n{out}");
        assert!(report_number(out, "element-steps") > 1e11, "{name}:\n{out}");
        assert!(out.contains("peak memory budget"), "{name}:\n{out}");
        let cpu = out
            .lines()
            .find(|l| l.starts_with("wall-time estimate  cpu"))
            .unwrap_or_else(|| panic!("{name}: no CPU estimate:\n{out}"));
        assert!(cpu.contains("fold") && cpu.contains("run"), "{cpu}");
        assert!(out.contains("wall-time estimate  gpu"), "{name}:\n{out}");
    }
}

/// Coarse variants (subdivision 4: 1465 elements; a 50 rad/s fold with 2 ms settling)
/// fold and deploy for their first 2 ms on the CPU: exit 0, a completed outcome and
/// finite peak tensions. (The full scenarios' fold alone is hours: see their estimates.)
#[test]
fn real_antennas_fold_and_start_deploying_coarse() {
    for name in ["astromesh12m.toml", "antenna30m.toml"] {
        let text = scenario_text(name)
            .replace("subdivision = 19", "subdivision = 4")
            .replace("rate = 1.0", "rate = 50.0")
            .replace("settle = 0.3", "settle = 0.002");
        let f = TempFile::with_text("coarse-antenna", &text);
        let r = hoopsim([
            "run",
            f.path.to_str().unwrap(),
            "--no-record",
            "--no-fold-cache",
            "--until",
            "0.002",
        ])
        .ok();
        assert_eq!(
            report_field(&r.stdout, "outcome"),
            "completed",
            "{name}:\n{}",
            r.stdout
        );
        let peaks = r
            .stdout
            .lines()
            .find(|l| l.starts_with("peak tensions"))
            .unwrap_or_else(|| panic!("{name}: no peak tensions:\n{}", r.stdout));
        for w in peaks
            .split_whitespace()
            .filter_map(|w| w.parse::<f64>().ok())
        {
            assert!(w.is_finite() && w > 0.0, "{name}: {peaks}");
        }
    }
}

/// `simulation.mass_scaling_dt` is validated (exit 2 naming it) and, on the coarse 12 m
/// antenna with a target above the net's own bounds, reports the added mass per scaled
/// group and a heavier net (total mass grows by the reported sum).
#[test]
fn mass_scaling_is_validated_and_reported() {
    let base = scenario_text("astromesh12m.toml").replace("subdivision = 19", "subdivision = 4");
    let bad = TempFile::with_text(
        "ms-bad",
        &base.replace(
            "mass = \"lumped\"",
            "mass = \"lumped\"\nmass_scaling_dt = -1.0",
        ),
    );
    let r = hoopsim(["check", bad.path.to_str().unwrap()]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(
        r.stderr.contains("simulation.mass_scaling_dt"),
        "{}",
        r.describe()
    );

    let plain = TempFile::with_text("ms-plain", &base);
    let scaled = TempFile::with_text(
        "ms-scaled",
        &base.replace(
            "mass = \"lumped\"",
            "mass = \"lumped\"\nmass_scaling_dt = 3.0e-5",
        ),
    );
    let a = hoopsim(["check", plain.path.to_str().unwrap()]).ok().stdout;
    let b = hoopsim(["check", scaled.path.to_str().unwrap()])
        .ok()
        .stdout;
    assert!(!a.contains("mass scaling"), "{a}");
    let added: f64 = b
        .lines()
        .filter(|l| l.starts_with("mass scaling"))
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            let i = w.iter().position(|x| *x == "added").expect("added");
            w[i + 1].parse::<f64>().expect("number")
        })
        .sum();
    assert!(added > 0.0, "{b}");
    let net = |s: &str| {
        let l = s.lines().find(|l| l.starts_with("total mass")).unwrap();
        let i = l.find("(net ").unwrap() + 5;
        l[i..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse::<f64>()
            .unwrap()
    };
    // Printed with 7 significant digits: the sum agrees to ~1e-6 relative.
    assert!(
        (net(&b) - net(&a) - added).abs() < 1e-5 * net(&b),
        "{a}\n{b}"
    );
}
