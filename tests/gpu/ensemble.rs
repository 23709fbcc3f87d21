//! GPU ensembles (src/gpu/ensemble): each variant of a batch against its own single GPU
//! run of the same scenario at the same dt. The arithmetic per element and slot is the
//! same by construction (see src/gpu/ensemble/union.rs), so states, energies and outcomes
//! must be bit-identical; the one exception is argued where it is tested (the survivors'
//! dissipation after another variant diverged).

use super::common::*;
use hoopsim::gpu::GpuBackend;
use hoopsim::gpu::ensemble::{GpuEnsemble, run_batch};
use hoopsim::outcome::Outcomes;
use hoopsim::solver::NetBackend;
use hoopsim::solver::run::{Overrides, Prepared, RunOptions, execute_with};
use std::sync::atomic::AtomicBool;

/// Simulated span of the parity runs [s]: several output chunks (output.interval 5 ms)
/// and the point load's window (0.1 s) still open at the end.
const UNTIL: f64 = 0.012;

fn prepare_with(sets: &[&str], dt: Option<f64>) -> Prepared {
    let ov = Overrides {
        until: Some(UNTIL),
        dt,
        // Ensembles run lumped mass (the default is consistent).
        sets: std::iter::once("simulation.mass=lumped")
            .chain(sets.iter().copied())
            .map(|s| s.parse().expect("override"))
            .collect(),
        ..Overrides::default()
    };
    Prepared::from_text(&scenario_text("crossed_net.toml"), &ov)
        .unwrap_or_else(|e| panic!("{sets:?}: {e}"))
}

/// The variants prepared at one dt: the smallest each would choose (as `hoopsim
/// ensemble` does), so that a single run with `--dt` of that value is the reference.
fn variants(sets: &[&[&str]]) -> Vec<Prepared> {
    let dt = sets
        .iter()
        .map(|s| prepare_with(s, None).dt)
        .fold(f64::INFINITY, f64::min);
    sets.iter().map(|s| prepare_with(s, Some(dt))).collect()
}

/// Different EA, pretension (stress-free lengths), Kelvin-Voigt damping, point load and
/// gravity: every per-element and per-slot parameter kind the batch carries per variant.
const VARIANTS: &[&[&str]] = &[
    &[],
    &["material[0].EA=3.1e3", "cable[2].pretension=9.0"],
    &[
        "material[0].damping_axial=3e-3",
        "load[0].force=[0.5, 0.0, -5.0]",
    ],
    &[
        "simulation.gravity=[0.0, 1.0, -3.0]",
        "cable[11].pretension=2.0",
    ],
];

fn single_outcome(ctx: hoopsim::gpu::GpuContext, prep: &Prepared) -> Outcomes {
    let mut b = GpuBackend::with_context(ctx, &prep.model, prep.dt).expect("backend");
    let s = execute_with(
        prep,
        &mut b,
        None,
        &AtomicBool::new(false),
        false,
        &RunOptions::default(),
    )
    .expect("single run");
    s.outcomes
}

fn bits(v: &[[f64; 3]]) -> Vec<[u64; 3]> {
    v.iter().map(|x| x.map(f64::to_bits)).collect()
}

#[test]
fn batched_states_and_energies_equal_single_runs_bit_for_bit() {
    let Some(ctx) = gpu_or_skip("batched_states_and_energies_equal_single_runs_bit_for_bit") else {
        return;
    };
    let preps = variants(VARIANTS);
    let models: Vec<_> = preps.iter().map(|p| &p.model).collect();
    let dt = preps[0].dt;
    let mut ens = GpuEnsemble::with_context(ctx, &models, dt).expect("ensemble");
    // Two calls: the per-variant bookkeeping must carry over between submissions.
    assert!(ens.advance(150).expect("advance").is_empty());
    assert!(ens.advance(90).expect("advance").is_empty());
    let energies = ens.energies().expect("energies");
    let stats = ens.group_stats();
    let tensions = ens.element_tensions();
    for (j, p) in preps.iter().enumerate() {
        let ctx = gpu_or_skip("single").expect("adapter");
        let mut b = GpuBackend::with_context(ctx, &p.model, dt).expect("backend");
        b.advance(150).unwrap();
        b.advance(90).unwrap();
        let (q, v) = b.state();
        let (bq, bv) = ens.state(j);
        assert_eq!(bits(&bq), bits(&q), "variant {j}: positions");
        assert_eq!(bits(&bv), bits(&v), "variant {j}: rates");
        let e = b.energies();
        let be = &energies[j];
        for (name, x, y) in [
            ("kinetic", be.kinetic, e.kinetic),
            ("strain", be.strain, e.strain),
            ("gravity", be.gravity, e.gravity),
            ("penalty", be.penalty, e.penalty),
            ("work", be.work_loads, e.work_loads),
            ("dissipated", be.dissipated, e.dissipated),
        ] {
            assert_eq!(
                x.to_bits(),
                y.to_bits(),
                "variant {j}: {name} {x:e} vs {y:e}"
            );
        }
        assert_eq!(tensions[j], b.element_tensions(), "variant {j}: tensions");
        let s: Vec<_> = b
            .group_stats()
            .iter()
            .map(|g| (g.mean, g.max, g.min))
            .collect();
        let bs: Vec<_> = stats[j].iter().map(|g| (g.mean, g.max, g.min)).collect();
        assert_eq!(bs, s, "variant {j}: group statistics");
    }
    // The variants really differ (a batch of copies would pass the above trivially).
    assert_ne!(bits(&ens.state(0).0), bits(&ens.state(1).0));
    assert_ne!(energies[0].strain, energies[3].strain);
}

#[test]
fn batched_outcomes_equal_each_single_run_outcome() {
    let Some(ctx) = gpu_or_skip("batched_outcomes_equal_each_single_run_outcome") else {
        return;
    };
    let preps = variants(VARIANTS);
    let refs: Vec<&Prepared> = preps.iter().collect();
    let run = run_batch(ctx, &refs, &AtomicBool::new(false)).expect("batch");
    assert_eq!(run.steps, preps[0].steps);
    for (j, p) in preps.iter().enumerate() {
        let single = single_outcome(gpu_or_skip("single").expect("adapter"), p);
        let batch = run.outcomes[j].as_ref().expect("finished");
        assert_eq!(batch, &single, "variant {j}");
    }
}

#[test]
fn a_diverging_variant_reports_its_single_divergence_and_the_others_go_on() {
    let Some(ctx) = gpu_or_skip("a_diverging_variant_reports_its_single_divergence") else {
        return;
    };
    // Variant 1's point load (2e4 N on a 20 g/m net) tears it apart within the run.
    let sets: &[&[&str]] = &[
        &[],
        &["load[0].force=[0.0, 0.0, -2e4]"],
        &["material[0].EA=3.1e3"],
    ];
    let preps = variants(sets);
    let refs: Vec<&Prepared> = preps.iter().collect();
    let run = run_batch(ctx, &refs, &AtomicBool::new(false)).expect("batch");
    let singles: Vec<Outcomes> = preps
        .iter()
        .map(|p| single_outcome(gpu_or_skip("single").expect("adapter"), p))
        .collect();
    let got: Vec<&Outcomes> = run.outcomes.iter().map(|o| o.as_ref().unwrap()).collect();
    assert_eq!(singles[1].run, "diverged", "the reference must diverge");
    assert_eq!(
        got[1], &singles[1],
        "the diverged variant: its single run's report"
    );
    for j in [0, 2] {
        assert_eq!(got[j].run, "completed");
        // The survivors' states, tensions and probes are bit-identical. Their dissipation
        // is summed per submission in f32 (Kahan) and the divergence split one
        // submission in two at the failing step: that sum is rounded once more, an
        // error of at most 2^-23 of one submission's dissipation per segment, far below
        // 1e-6 of the energy scale (which bounds every submission's dissipation).
        let (mut a, mut b) = (got[j].clone(), singles[j].clone());
        let bound = 1e-6 * b.energy_scale_j;
        assert!(
            (a.energy_residual_j - b.energy_residual_j).abs() <= bound,
            "variant {j}: residual {} vs {} (bound {bound:e})",
            a.energy_residual_j,
            b.energy_residual_j
        );
        assert!((a.energy_scale_j - b.energy_scale_j).abs() <= bound);
        for o in [&mut a, &mut b] {
            o.energy_residual_j = 0.0;
            o.energy_scale_j = 0.0;
            o.energy_residual_relative = 0.0;
        }
        assert_eq!(a, b, "variant {j}: everything but the energy bookkeeping");
    }
}

fn hoopsim_cli(args: &[&str]) -> (Option<i32>, String, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_hoopsim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run hoopsim");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn ensemble_command_writes_the_sweep_table_resumes_and_runs_antennas() {
    if gpu_or_skip("ensemble_command").is_none() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("hoopsim-ensemble-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let sweep = dir.join("ea.toml");
    // Three EA values, one of them refused by validation (recorded as invalid).
    std::fs::write(
        &sweep,
        format!(
            "base = \"{}\"\n[set]\nsimulation.duration = 0.004\nsimulation.mass = \"lumped\"\n[[grid]]\nkey = \"material[0].EA\"\nvalues = [2.0e3, 2.6e3, -1.0]\n",
            base.join("crossed_net.toml").display()
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let (s, o) = (sweep.to_str().unwrap(), out.to_str().unwrap());
    let (code, stdout, stderr) = hoopsim_cli(&["ensemble", s, "--out", o, "--no-figures"]);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    assert!(stdout.contains("2 run now in 1 batches"), "{stdout}");
    assert!(stdout.contains("1 invalid"), "{stdout}");
    let table = std::fs::read_to_string(out.join("outcomes.csv")).unwrap();
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(rows.len(), 4, "{table}");
    assert!(
        rows[1].starts_with("0,ok,2000.0,completed,finished"),
        "{}",
        rows[1]
    );
    assert!(
        rows[2].starts_with("1,ok,2600.0,completed,finished"),
        "{}",
        rows[2]
    );
    assert!(rows[3].starts_with("2,invalid,-1.0"), "{}", rows[3]);
    // A rerun finds every variant done and writes the same table.
    let (code, stdout, _) = hoopsim_cli(&["ensemble", s, "--out", o, "--no-figures"]);
    assert_eq!(code, Some(0));
    assert!(stdout.contains("3 already done"), "{stdout}");
    assert_eq!(
        std::fs::read_to_string(out.join("outcomes.csv")).unwrap(),
        table
    );
    // An antenna sweep runs as antenna batches: each variant deploys (the coarse net, a
    // short span) and is written as `hoopsim sweep` writes it.
    let antenna = dir.join("antenna.toml");
    std::fs::write(
        &antenna,
        format!(
            "base = \"{}\"\n[set]\nnet.subdivision = 2\nsimulation.duration = 0.05\n[[grid]]\nkey = \"drive.friction_factor\"\nvalues = [0.0, 0.01]\n",
            base.join("jiang2020.toml").display()
        ),
    )
    .unwrap();
    let a = dir.join("aout");
    let (code, stdout, stderr) = hoopsim_cli(&[
        "ensemble",
        antenna.to_str().unwrap(),
        "--out",
        a.to_str().unwrap(),
        "--no-figures",
    ]);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    assert!(stdout.contains("2 run now in 1 batches"), "{stdout}");
    assert!(stderr.contains("collective rounds"), "{stderr}");
    let table = std::fs::read_to_string(a.join("outcomes.csv")).unwrap();
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(rows.len(), 3, "{table}");
    assert!(
        rows[1].starts_with("0,ok,0.0,completed,incomplete"),
        "{}",
        rows[1]
    );
    assert!(
        rows[2].starts_with("1,ok,0.01,completed,incomplete"),
        "{}",
        rows[2]
    );
    // What one batch cannot share is refused as a whole, naming the key (exit 2).
    let substeps = dir.join("substeps.toml");
    std::fs::write(
        &substeps,
        format!(
            "base = \"{}\"\n[set]\nnet.subdivision = 2\nsimulation.duration = 0.05\n[[grid]]\nkey = \"coupling.substeps\"\nvalues = [10, 5]\n",
            base.join("jiang2020.toml").display()
        ),
    )
    .unwrap();
    let b = dir.join("bout");
    let (code, _, stderr) = hoopsim_cli(&[
        "ensemble",
        substeps.to_str().unwrap(),
        "--out",
        b.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("coupling.substeps"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Coarse jiang2020 for the antenna parity: net.subdivision = 2 (a fold of seconds on the
/// CPU), a span through the spring phase with several output chunks, lumped mass as the
/// scenario has it, at the batch's one dt.
fn antenna_variants(sets: &[&[&str]]) -> Vec<Prepared> {
    let prep = |s: &[&str], dt: Option<f64>| {
        let ov = Overrides {
            until: Some(0.25),
            dt,
            sets: ["net.subdivision=2"]
                .iter()
                .chain(s)
                .map(|s| s.parse().expect("override"))
                .collect(),
            ..Overrides::default()
        };
        Prepared::from_text(&scenario_text("jiang2020.toml"), &ov)
            .unwrap_or_else(|e| panic!("{s:?}: {e}"))
    };
    let dt = sets
        .iter()
        .map(|s| prep(s, None).dt)
        .fold(f64::INFINITY, f64::min);
    sets.iter().map(|s| prep(s, Some(dt))).collect()
}

#[test]
fn batched_antenna_deployments_equal_their_single_gpu_runs_bit_for_bit() {
    let Some(ctx) = gpu_or_skip("batched_antenna_deployments_equal_their_single_gpu_runs") else {
        return;
    };
    // Truss-side (spring and hinge damping), net-side (pretension, net damping) and
    // drive-side (spring stiffness) parameters: each moves the truss, hence the anchors,
    // hence the net, and the net's reactions move the truss back. (Pulley friction acts
    // only once the motor pulls, after this span.)
    let sets: &[&[&str]] = &[
        &[],
        &["drive.spring_damping=1.5", "truss.joint_damping=10.0"],
        &["net.tension_front=1.5", "material[0].damping_axial=3e-4"],
        &["drive.spring_stiffness=1.4"],
    ];
    let preps = antenna_variants(sets);
    let refs: Vec<&Prepared> = preps.iter().collect();
    let run = run_batch(ctx, &refs, &AtomicBool::new(false)).expect("batch");
    let host = run.host.expect("an antenna batch reports its host share");
    assert!(host.rounds > 0 && host.variant_busy > 0.0, "{host:?}");
    let singles: Vec<Outcomes> = preps
        .iter()
        .map(|p| single_outcome(gpu_or_skip("single").expect("adapter"), p))
        .collect();
    for (j, single) in singles.iter().enumerate() {
        assert_eq!(run.failures[j], None, "variant {j}");
        let batch = run.outcomes[j].as_ref().expect("finished");
        // Everything a run reports: completion, theta and lock figures, motor figures,
        // peak and final tensions per group, the energy balance, the front surface RMS
        // (from the net's node positions), stowability, probes; compared exactly.
        assert_eq!(batch, single, "variant {j}");
        // Bit for bit: the JSON's shortest round-trip decimals tell every f64 apart.
        let json = |o: &Outcomes| serde_json::to_string(o).expect("outcomes serialise");
        assert_eq!(json(batch), json(single), "variant {j}");
        assert_eq!(
            batch.unlocked_cells.len(),
            12,
            "variant {j}: no cell locks by 0.25 s"
        );
    }
    // The variants really differ, in the truss (every cell's theta) and in the net.
    for j in 1..singles.len() {
        assert_ne!(
            singles[0].unlocked_cells, singles[j].unlocked_cells,
            "variant {j}"
        );
    }
    assert_ne!(singles[0].energy_residual_j, singles[2].energy_residual_j);
    assert_ne!(singles[0].energy_residual_j, singles[3].energy_residual_j);
}
