//! Outcome metrics on real scenarios: the generated front net lies on its design
//! paraboloid (surface RMS 0), a known perturbation gives its RMS, and a motor too weak to
//! finish is reported as a deployment that did not complete (exit 0, cells named), with
//! its stowability figures.

use crate::support::{hoopsim, scenario_path, scenario_text};
use hoopsim::antenna::surface::front_surface;
use hoopsim::outcome::surface::surface_accuracy;
use hoopsim::solver::run::{Overrides, Prepared};

/// Front-net node positions of the design state q0 and the design surface.
/// Form finding is off: the generated geometry as is (form finding moves the nodes to the
/// force-density equilibrium, which is not the design paraboloid: reported, not tested).
fn design_nodes(name: &str) -> (hoopsim::antenna::surface::FrontSurface, Vec<[f64; 3]>) {
    let ov = Overrides {
        sets: vec!["net.form_finding=false".parse().unwrap()],
        ..Overrides::default()
    };
    let prep = Prepared::from_text(&scenario_text(name), &ov).unwrap();
    let a = prep.antenna.as_ref().unwrap();
    let f = front_surface(&prep.scenario, a, &prep.model).unwrap();
    let pts = f.nodes.iter().map(|&n| prep.model.q0[n as usize]).collect();
    (f, pts)
}

#[test]
fn generated_front_nets_lie_on_their_design_paraboloid() {
    // jiang2020 (on-axis) and antenna30m (offset): the generator places every front node on
    // z_u - ((R + d)^2 - ((dx + d)^2 + dy^2)) / (4 F); the RMS is roundoff of metre-sized
    // coordinates (1e-15 m per operation, a few dozen operations): 1e-12 m bounds it.
    for name in ["jiang2020.toml", "antenna30m.toml"] {
        let (f, pts) = design_nodes(name);
        assert!(pts.len() > 100, "{name}: {} front nodes", pts.len());
        let s = surface_accuracy(&f.design, &pts);
        assert!(s.rms_design_m < 1e-12, "{name}: {s:?}");
        assert!(s.rms_best_fit_m < 1e-9, "{name}: {s:?}");
        let rel = (s.best_fit_focal_length_m - f.design.focal_length).abs() / f.design.focal_length;
        assert!(rel < 1e-9, "{name}: {s:?}");
    }
}

#[test]
fn an_axial_perturbation_of_the_generated_net_gives_its_rms() {
    // Every front node 2 mm up (jiang2020, F = 2.32 m): the normal distance of node i is
    // 2 mm cos(psi_i/2), cos^2(psi/2) = 1 / (1 + r^2 / (4 F^2)); the best fit takes the
    // shift into its vertex height (RMS 0).
    let (f, pts) = design_nodes("jiang2020.toml");
    let up: Vec<[f64; 3]> = pts.iter().map(|p| [p[0], p[1], p[2] + 2e-3]).collect();
    let s = surface_accuracy(&f.design, &up);
    let v = f.design.vertex;
    let fl = f.design.focal_length;
    let mean_c2 = pts
        .iter()
        .map(|p| {
            let r2 = (p[0] - v[0]).powi(2) + (p[1] - v[1]).powi(2);
            1.0 / (1.0 + r2 / (4.0 * fl * fl))
        })
        .sum::<f64>()
        / pts.len() as f64;
    assert!(
        (s.rms_design_m - 2e-3 * mean_c2.sqrt()).abs() < 1e-12,
        "{s:?}"
    );
    assert!(s.rms_best_fit_m < 1e-9, "{s:?}");
}

#[test]
fn a_motor_too_weak_to_finish_is_reported_not_completed() {
    // A coarse jiang2020 (m = 2) whose motor pulls 0.05 N: the springs bring the ring to
    // ~1.25 rad by t = 4 s, the motor cannot hold it against the net, which pulls it back;
    // by t = 8 s no cell has gained ground for 0.5 s: "jammed", the cells named, exit 0.
    // (At t = 3 s the same run is still advancing: "incomplete".)
    let out = std::env::temp_dir().join(format!("hoopsim-weak-{}.mcap", std::process::id()));
    let r = hoopsim([
        "run".as_ref(),
        scenario_path("jiang2020.toml").as_os_str(),
        "--json".as_ref(),
        "--no-fold-cache".as_ref(),
        "--set".as_ref(),
        "net.subdivision=2".as_ref(),
        "--set".as_ref(),
        "drive.motor = { profile = \"constant\", force = 0.05 }".as_ref(),
        "--set".as_ref(),
        "simulation.duration=8.0".as_ref(),
        "--set".as_ref(),
        "material[0].failure_strain=0.001".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ])
    .ok();
    let o: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON on stdout");
    let completion = o["completion"].as_str().unwrap();
    assert_eq!(completion, "jammed", "{}", r.describe());
    let unlocked = o["unlocked_cells"].as_array().unwrap();
    assert!(!unlocked.is_empty(), "{}", r.describe());
    assert!(unlocked[0]["theta_rad"].as_f64().unwrap() < 2.0);
    assert!(
        r.stderr.contains(&format!(
            "completion          {completion}: cells not locked"
        )),
        "{}",
        r.describe()
    );
    // Stowability (Build 5): the folded state's strain per group and the geometric bound,
    // in the JSON, the summary and (warning above the 0.1 % failure strain) the log.
    let sw = &o["stowage"];
    assert_eq!(sw["groups"].as_array().map(Vec::len), Some(4), "{sw}");
    let bound = sw["path_bound"]["strain"].as_f64().unwrap();
    assert!(bound > 0.001, "{sw}");
    assert!(!sw["warnings"].as_array().unwrap().is_empty(), "{sw}");
    for label in [
        "stowed strain       group front",
        "stowed strain bound",
        "warning ",
    ] {
        assert!(r.stderr.contains(label), "{label}: {}", r.describe());
    }
    // The recording's log and summary metadata say it too.
    let bytes = std::fs::read(&out).unwrap();
    let _ = std::fs::remove_file(&out);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let logs: Vec<String> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/log" || m.channel.topic == "/events")
        .map(|m| String::from_utf8_lossy(&m.data).into_owned())
        .collect();
    assert!(
        logs.iter()
            .any(|l| l.contains(&format!("deployment {completion}"))),
        "{logs:?}"
    );
    assert!(
        logs.iter().any(|l| l.contains("stowage: group")),
        "{logs:?}"
    );
    assert!(!summary.metadata_indexes.is_empty());
    assert!(
        String::from_utf8_lossy(&bytes).contains(&format!("\"completion\":\"{completion}\"")),
        "the summary metadata carries the outcomes JSON"
    );
}
