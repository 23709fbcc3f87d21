//! `hoopsim check` on a valid scenario: exit 0 and a report whose counts, mass and steps
//! agree with values worked out by hand.

use crate::common::{TempFile, hoopsim, report_field, report_number, shipped_scenario};

/// Two cables sharing node "o":
/// - "a" (section material, rhoA = 0.02 kg/m) along (0,0,0) -> (3,0,0) -> (3,4,0): two
///   segments of 5 elements, drawn length 7 m, stress-free length 6.993 m,
///   mass 0.02 * 6.993 = 0.13986 kg;
/// - "b" (solid round steel rod, d = 1 mm, rho = 8000 kg/m^3, so rhoA = 8000 pi 1e-6 / 4
///   = 6.2831853e-3 kg/m) from "o" to (0,0,2): 3 elements, no pretension, so the
///   stress-free length is the drawn 2 m, mass 0.012566371 kg.
///
/// 13 elements; nodes: "a" has 11, "b" adds 3 ("o" is shared): 14.
const TWO_CABLES: &str = r#"[simulation]
duration = 0.002
dt_safety = 0.5

[[material]]
name = "wire"
EA = 1.0e5
rhoA = 0.02

[[material]]
name = "rod"
youngs_modulus = 2.0e11
density = 8000.0
diameter = 1.0e-3

[[group]]
name = "net"
material = "wire"
strain = "engineering"

[[group]]
name = "stiff"
material = "rod"
bending = true

[[node]]
name = "o"
position = [0.0, 0.0, 0.0]

[[cable]]
name = "a"
group = "net"
points = ["o", [3.0, 0.0, 0.0], [3.0, 4.0, 0.0]]
elements = 5
stress_free_length = 6.993

[[cable]]
name = "b"
group = "stiff"
points = ["o", [0.0, 0.0, 2.0]]
elements = 3

[[pin]]
node = "o"

[[pin]]
cable = "a"
at = 1.0

[[pin]]
cable = "b"
at = 1.0
dofs = "position+gradient"
"#;

fn expected_mass() -> f64 {
    let rod_rho_a = 8000.0 * std::f64::consts::PI * 1.0e-3 * 1.0e-3 / 4.0;
    0.02 * 6.993 + rod_rho_a * 2.0
}

fn assert_close(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: got {got:e}, expected {want:e} (relative tolerance {rel:e})"
    );
}

#[test]
fn check_reports_counts_mass_and_step() {
    let f = TempFile::with_text("two-cables", TWO_CABLES);
    let path = f.path.to_str().expect("utf-8 temp path");
    let r = hoopsim(["check", path]);
    assert_eq!(r.code, Some(0), "{}", r.describe());
    assert!(!r.stderr.contains("panicked"), "{}", r.describe());
    let out = &r.stdout;
    for label in [
        "elements",
        "total mass",
        "stable dt bound",
        "chosen dt",
        "steps",
        "memory estimate",
    ] {
        assert!(
            out.lines().any(|l| l.starts_with(label)),
            "no \"{label}\" line in:\n{out}"
        );
    }
    assert_eq!(report_field(out, "elements"), "13", "{out}");
    assert_eq!(report_field(out, "nodes"), "14", "{out}");
    assert_eq!(report_field(out, "cables"), "2", "{out}");
    assert!(
        out.lines()
            .any(|l| l.trim_start().starts_with("group net") && l.contains(" 10 elements")),
        "group net should have 10 elements:\n{out}"
    );
    assert!(
        out.lines()
            .any(|l| l.trim_start().starts_with("group stiff") && l.contains(" 3 elements")),
        "group stiff should have 3 elements:\n{out}"
    );
    // Printed with 7 significant digits.
    assert_close(
        "total mass",
        report_number(out, "total mass"),
        expected_mass(),
        1e-6,
    );
    assert!(report_field(out, "total mass").len() > 1);
    assert!(out.contains(" kg\n"), "{out}");

    let bound = report_number(out, "stable dt bound");
    assert!(bound.is_finite() && bound > 0.0, "{out}");
    let dt = report_number(out, "chosen dt");
    assert_close("chosen dt = dt_safety * bound", dt, 0.5 * bound, 2e-6);
    let steps = report_number(out, "steps");
    let want = (0.002 / dt).ceil();
    assert!(
        (steps - want).abs() <= 1.0,
        "steps {steps}, expected about {want}:\n{out}"
    );
    let memory = report_number(out, "memory estimate");
    assert!(memory > 0.0 && memory < 1.0, "memory {memory} MiB:\n{out}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("memory estimate") && l.ends_with("MiB")),
        "{out}"
    );

    // Overrides: an explicit step and span replace the chosen ones.
    assert!(
        bound > 1.0e-7,
        "the test's --dt must lie below the bound {bound:e}"
    );
    let r = hoopsim(["check", path, "--dt", "1e-7", "--until", "1e-4"]);
    assert_eq!(r.code, Some(0), "{}", r.describe());
    assert_close(
        "chosen dt",
        report_number(&r.stdout, "chosen dt"),
        1e-7,
        1e-9,
    );
    assert_eq!(report_field(&r.stdout, "steps"), "1000", "{}", r.stdout);
    assert_eq!(
        report_field(&r.stdout, "duration"),
        "0.0001",
        "{}",
        r.stdout
    );
    // The mass does not depend on the step.
    assert_close(
        "total mass",
        report_number(&r.stdout, "total mass"),
        expected_mass(),
        1e-6,
    );
}

/// `check` on an antenna prints the generated net's counts, which equal the closed
/// formulas (jiang2020: n = 12, m = 6, 1609 elements), and the surfaces with the largest
/// front standoff d (R - dx_min) / (2 F_f): 0 for the centred net; with an offset, the
/// joint farthest along -x has dx_min between -R and -R cos(pi/12) whatever the polygon's
/// rotation, which brackets the standoff.
#[test]
fn check_reports_the_generated_net() {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/jiang2020.toml"),
    )
    .unwrap();
    for offset in [0.0, 0.3] {
        let t = text.replace(
            "anchor_stiffness = 1.0e4",
            &format!("anchor_stiffness = 1.0e4\noffset = {offset}"),
        );
        let f = TempFile::with_text("jiang-offset", &t);
        let r = hoopsim(["check", f.path.to_str().unwrap()]);
        assert_eq!(r.code, Some(0), "{}", r.describe());
        let line = r
            .stdout
            .lines()
            .find(|l| l.starts_with("generated net"))
            .unwrap_or_else(|| panic!("no generated-net line:\n{}", r.stdout));
        assert!(
            line.contains("= 1609 (as the closed formulas give for n = 12, m = 6)"),
            "{line}"
        );
        let surf = r
            .stdout
            .lines()
            .find(|l| l.starts_with("net surfaces"))
            .unwrap();
        let drop: f64 = surf
            .split("largest front standoff ")
            .nth(1)
            .and_then(|x| x.split(' ').next())
            .and_then(|x| x.parse().ok())
            .unwrap_or_else(|| panic!("{surf}"));
        let r_rim = 1.0 / (2.0 * (std::f64::consts::PI / 12.0).sin());
        let most = offset * 2.0 * r_rim / (2.0 * 2.32);
        assert!(drop <= most + 1e-6, "{surf}");
        assert!(
            drop >= most * (1.0 + (std::f64::consts::PI / 12.0).cos()) / 2.0 - 1e-6,
            "{surf}"
        );
    }
}

/// `check` on an antenna prints the front-net surface RMS of the deployed net before any
/// fold (README "Real antennas"): 0 to roundoff for the generated net (form finding off:
/// the generator puts every front node on the design paraboloid; 1e-12 m as in
/// tests/truss/outcome.rs), and for the form-found net the library's figure
/// (`antenna::surface::design_state_accuracy`) to the 5 digits printed.
#[test]
fn check_reports_the_front_surface_rms_of_the_deployed_net() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/jiang2020.toml");
    let rms = |stdout: &str| -> (String, f64, f64) {
        let line = stdout
            .lines()
            .find(|l| l.starts_with("front surface"))
            .unwrap_or_else(|| panic!("no front-surface line:\n{stdout}"))
            .to_string();
        let num = |after: &str| -> f64 {
            line.split(after)
                .nth(1)
                .and_then(|x| x.split(' ').next())
                .and_then(|x| x.parse().ok())
                .unwrap_or_else(|| panic!("{line}"))
        };
        let (d, b) = (num("RMS "), num("m to the design paraboloid, "));
        (line, d, b)
    };
    let r = hoopsim([
        "check",
        path.to_str().unwrap(),
        "--set",
        "net.form_finding=false",
    ]);
    assert_eq!(r.code, Some(0), "{}", r.describe());
    let (line, d, b) = rms(&r.stdout);
    // 1 + n m (m + 1) / 2 = 253 front nodes for n = 12, m = 6.
    assert!(line.contains("generated deployed net, 253 nodes"), "{line}");
    assert!(d < 1e-12 && b < 1e-9, "{line}");
    let r = hoopsim(["check", path.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{}", r.describe());
    let (line, d, b) = rms(&r.stdout);
    assert!(line.contains("form-found deployed net"), "{line}");
    let text = std::fs::read_to_string(&path).unwrap();
    let prep = hoopsim::solver::run::Prepared::from_text(
        &text,
        &hoopsim::solver::run::Overrides::default(),
    )
    .unwrap();
    let acc = hoopsim::antenna::surface::design_state_accuracy(
        &prep.scenario,
        prep.antenna.as_ref().unwrap(),
        &prep.model,
    )
    .unwrap();
    assert!(
        (d / acc.rms_design_m - 1.0).abs() < 1e-4,
        "{line} vs {acc:?}"
    );
    assert!(
        (b / acc.rms_best_fit_m - 1.0).abs() < 1e-4,
        "{line} vs {acc:?}"
    );
    // The form finding moves the net off the design (README "Outcome metrics"): a figure
    // far above roundoff, which the print must not round away.
    assert!(acc.rms_design_m > 1e-3, "{acc:?}");
}

/// The issue's stiff steel wire pendulum (scenarios/steel_pendulum.toml: L = 2 m, d = 1
/// mm, E = 200 GPa, bending on, 256 elements, implicit h = 5e-5 s, integrator "auto"; the
/// case of tools/implicit-bench.sh), its cable bilateral or tension-only.
fn stiff_pendulum(tension_only: bool) -> String {
    let text = crate::support::scenario_text("steel_pendulum.toml");
    assert!(text.contains("tension_only = false") && text.contains("integrator = \"auto\""));
    text.replace(
        "tension_only = false",
        &format!("tension_only = {tension_only}"),
    )
}

/// The CPU-time estimates `check` prints for auto: (explicit, implicit) [s].
fn estimates(report: &str) -> (f64, f64) {
    let est = |label: &str| -> f64 {
        let line = report
            .lines()
            .find(|l| l.trim_start().starts_with(label))
            .unwrap_or_else(|| panic!("no {label} line:\n{report}"));
        let after = line.split("est. ").nth(1).expect("est. field");
        after.split_whitespace().next().unwrap().parse().unwrap()
    };
    (est("explicit estimate"), est("implicit estimate"))
}

/// `integrator = "auto"` takes the cheaper integrator by the cost estimates (the stiff
/// wire: the implicit, ~25x cheaper), except on tension-only cords at a generalized-alpha
/// step above the explicit one, where that scheme's solution gains energy (the Kevlar
/// net's fold, README "Implicit integrator"): there auto keeps the explicit integrator
/// even where the estimates favour the implicit, and says so. Same wire made
/// tension-only, and the Kevlar antenna at subdivision 16 (estimates 2.9e3 s implicit,
/// 8.9e3 s explicit). With `simulation.implicit.scheme = "energy_momentum"` too: stable
/// there, but measured slower than the explicit run where the estimate had it cheaper
/// (README "Energy-momentum scheme"), so the guard holds for it as well.
#[test]
fn auto_takes_the_cheaper_integrator_but_never_the_implicit_on_tension_only_cords_above_their_explicit_step()
 {
    // (scenario, --set arguments, integrator auto must take, whether the guard decided).
    let bilateral = TempFile::with_text("wire-bilateral", &stiff_pendulum(false));
    let slack = TempFile::with_text("wire-tension-only", &stiff_pendulum(true));
    let kevlar = shipped_scenario("jiang2020_kevlar.toml");
    let em = "simulation.implicit.scheme=\"energy_momentum\"";
    let cases: [(_, &[&str], _, _); 5] = [
        (bilateral.path.clone(), &[], "implicit", false),
        (slack.path.clone(), &[], "explicit", true),
        (slack.path.clone(), &[em], "explicit", true),
        (kevlar.clone(), &["net.subdivision=16"], "explicit", true),
        (kevlar, &["net.subdivision=16", em], "explicit", true),
    ];
    for (path, sets, want, guarded) in cases {
        let mut args = vec!["check".to_string(), path.display().to_string()];
        for kv in sets {
            args.extend(["--set".to_string(), kv.to_string()]);
        }
        let r = hoopsim(&args).ok();
        let what = format!("{}:\n{}", path.display(), r.stdout);
        assert_eq!(report_field(&r.stdout, "integrator"), want, "{what}");
        // Every case's estimates favour the implicit: the guard, not the cost, decides
        // the tension-only ones.
        let (e, i) = estimates(&r.stdout);
        assert!(i < e, "implicit {i} s, explicit {e} s: {what}");
        let said = r
            .stdout
            .contains("implicit not taken by auto: tension-only cords");
        assert_eq!(said, guarded, "{what}");
    }
}
