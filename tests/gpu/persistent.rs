//! The persistent small-net path (one dispatch per submission, src/gpu/persistent.rs)
//! against the multi-dispatch path: BIT-identical results.
//!
//! Why bit-identity is the right bound, not a tolerance: both paths call the same WGSL
//! functions (shaders/*_body.wgsl) with the same substep index and mode, each element and
//! slot is computed by one invocation from the same inputs, the gather sums in the
//! incidence list's fixed order, and the accumulators are per element / per slot. What
//! differs is only which invocation does an item and how the phases are separated
//! (storage barriers inside one workgroup against dispatch boundaries), neither of which
//! enters the arithmetic. A single differing bit therefore means a real difference (a
//! missed barrier, a wrong substep index, a different compiled expression), not noise.
//!
//! Each case runs a few hundred substeps in uneven chunks (so submissions start mid-way
//! through load windows and pin motions) with an energy evaluation between chunks, and
//! compares positions (both two-float parts, through `state`), rates, energies,
//! accumulators, element tensions, group statistics and anchor reactions bit for bit.

use super::common::*;
use hoopsim::gpu::{GpuBackend, GpuContext, GpuPath};
use hoopsim::net::model::{Anchor, NetModel};
use hoopsim::solver::NetBackend;

/// Everything a run exposes, as bits.
fn fingerprint(b: &mut GpuBackend) -> Vec<u64> {
    let (q, v) = b.state();
    let e = b.energies();
    let mut bits: Vec<u64> = q.iter().chain(&v).flatten().map(|x| x.to_bits()).collect();
    bits.extend(
        [
            e.kinetic,
            e.strain,
            e.gravity,
            e.penalty,
            e.work_loads,
            e.dissipated,
        ]
        .map(f64::to_bits),
    );
    bits.extend(b.element_tensions().iter().map(|x| x.to_bits()));
    for g in b.group_stats() {
        bits.extend([g.mean, g.max, g.min].map(f64::to_bits));
    }
    bits.extend(
        b.take_anchor_reactions()
            .iter()
            .flatten()
            .map(|x| x.to_bits()),
    );
    bits
}

fn backend(model: &NetModel, dt: f64, path: GpuPath) -> GpuBackend {
    let ctx = GpuContext::new().expect("adapter");
    GpuBackend::with_path(ctx, model, dt, path).expect("GPU backend")
}

/// Runs `chunks` on both paths (after `setup`) and asserts the fingerprints equal after
/// every chunk.
fn assert_paths_identical(
    name: &str,
    model: &NetModel,
    dt: f64,
    chunks: &[u64],
    setup: impl Fn(&mut GpuBackend),
) {
    let mut p = backend(model, dt, GpuPath::Persistent);
    let mut d = backend(model, dt, GpuPath::Dispatch);
    assert!(p.persistent() && !d.persistent());
    eprintln!("{name}: {} | {}", p.describe(), d.path_description());
    setup(&mut p);
    setup(&mut d);
    let mut done = 0;
    for &k in chunks {
        p.advance(k).unwrap();
        d.advance(k).unwrap();
        done += k;
        let (fp, fd) = (fingerprint(&mut p), fingerprint(&mut d));
        let differ = fp.iter().zip(&fd).filter(|(a, b)| a != b).count();
        assert!(
            fp.len() == fd.len() && differ == 0,
            "{name}: {differ} of {} values differ after {done} substeps",
            fp.len()
        );
    }
    // The run must have moved (a frozen state would compare equal trivially).
    let (q, _) = p.state();
    let moved = max_diff(&q, &model.q0);
    eprintln!("{name}: {done} substeps bit-identical; largest motion {moved:.2e} m");
    assert!(moved > 1e-6, "{name}: nothing moved");
}

/// The taut string with both ends moving along its axis (fixed pins with a prescribed
/// motion: the per-substep pin table) while it vibrates, over full 4096-substep
/// submissions (a single 4096-substep dispatch was measured to go wrong on lavapipe from
/// ~3600 substeps on: the kernel runs at most PERSISTENT_SUBSTEPS per dispatch).
#[test]
fn persistent_matches_dispatch_on_a_moving_taut_string() {
    if gpu_or_skip("persistent_matches_dispatch_on_a_moving_taut_string").is_none() {
        return;
    }
    let text = with_sim(
        &scenario_text("taut_string.toml"),
        "mass = \"lumped\"\nprecision = \"f32\"",
    )
    .replace(
        "at = 0.0\n",
        "at = 0.0\nmotion = { type = \"linear\", velocity = [0.02, 0.0, 0.0] }\n",
    )
    .replace(
        "at = 1.0\n",
        "at = 1.0\nmotion = { type = \"linear\", velocity = [0.02, 0.0, 0.0] }\n",
    );
    let prep = prepare(&text);
    assert!(prep.model.pins.len() == 2);
    assert_paths_identical(
        "moving taut string",
        &prep.model,
        prep.dt,
        // 4096: a whole submission (8 persistent dispatches); 5000: one and a part.
        &[1, 99, 200, 4096, 5000],
        |_| {},
    );
}

/// The crossed net (green + bending and engineering tension-only kinds, shared nodes,
/// gravity) with a fixed pin in sine motion, a penalty pin in sine motion, mass damping,
/// a point load whose window ends inside a submission, and an anchor with a moving
/// target (set as the antenna's truss sets them).
#[test]
fn persistent_matches_dispatch_on_the_crossed_net_with_pins_loads_anchor() {
    if gpu_or_skip("persistent_matches_dispatch_on_the_crossed_net_with_pins_loads_anchor")
        .is_none()
    {
        return;
    }
    let base = with_sim(
        &scenario_text("crossed_net.toml"),
        "mass = \"lumped\"\nprecision = \"f32\"\nmass_damping = 0.5",
    );
    let dt = prepare(&base).dt;
    let text = base
        .replace(
            "end = 0.1\n",
            &format!("start = {:e}\nend = {:e}\n", 20.5 * dt, 230.5 * dt),
        )
        .replace(
            "node = \"n0_4\"\n",
            "node = \"n0_4\"\nmotion = { type = \"sine\", amplitude = [0.0, 0.0, 0.02], frequency = 4.0, phase = 0.3 }\n",
        )
        + "\n[[pin]]\nnode = \"n2_2\"\nkind = \"penalty\"\nstiffness = 300.0\ndamping = 0.4\nmotion = { type = \"sine\", amplitude = [0.01, 0.0, 0.02], frequency = 3.0, phase = 0.0 }\n";
    let prep = prepare(&text);
    let mut model = prep.model.clone();
    let anchor_slot = model.q0[..model.n_nodes]
        .iter()
        .position(|x| (x[0] - 3.0).abs() < 1e-9 && (x[1] - 3.0).abs() < 1e-9)
        .expect("node at (3, 3)");
    model.anchors.push(Anchor {
        slot: anchor_slot as u32,
        stiffness: 400.0,
        damping: 0.2,
    });
    let target = model.q0[anchor_slot];
    assert_paths_identical(
        "crossed net",
        &model,
        prep.dt,
        &[150, 250],
        move |b: &mut GpuBackend| {
            let p = [target[0], target[1], target[2] - 0.01];
            b.set_anchor_motion(&[p], &[[0.0, 0.01, -0.02]]);
        },
    );
}

/// Above the stable step both paths stop at the same step, naming the same element, in
/// the same state (the replay after a divergence runs on the path's own kernel).
#[test]
fn persistent_divergence_is_reported_like_dispatch() {
    if gpu_or_skip("persistent_divergence_is_reported_like_dispatch").is_none() {
        return;
    }
    let text = with_sim(
        &scenario_text("taut_string.toml"),
        "mass = \"lumped\"\nprecision = \"f32\"\ndt = 6e-5\nforce_dt = true",
    );
    let prep = prepare(&text);
    let mut p = backend(&prep.model, prep.dt, GpuPath::Persistent);
    let mut d = backend(&prep.model, prep.dt, GpuPath::Dispatch);
    let dp = p.advance(prep.steps).expect_err("must diverge");
    let dd = d.advance(prep.steps).expect_err("must diverge");
    eprintln!("persistent: {dp:?}");
    assert_eq!(
        (dp.step, dp.element, &dp.reason),
        (dd.step, dd.element, &dd.reason)
    );
    let bits = |b: &GpuBackend| -> Vec<u64> {
        let (q, v) = b.state();
        q.iter().chain(&v).flatten().map(|x| x.to_bits()).collect()
    };
    assert!(bits(&p) == bits(&d), "states at the failing step differ");
}

/// Auto takes the persistent path on a small lumped net and the multi-dispatch path for
/// the consistent mass; forcing the persistent path on the consistent mass is refused
/// with the reason.
#[test]
fn persistent_path_choice() {
    let Some(ctx) = gpu_or_skip("persistent_path_choice") else {
        return;
    };
    let lumped = prepare(&with_sim(
        &scenario_text("taut_string.toml"),
        "mass = \"lumped\"\nprecision = \"f32\"",
    ));
    let g = GpuBackend::with_context(ctx, &lumped.model, lumped.dt).unwrap();
    assert!(g.persistent(), "{}", g.describe());
    assert!(g.describe().contains("persistent"), "{}", g.describe());
    let consistent = prepare(&with_sim(
        &scenario_text("taut_string.toml"),
        "mass = \"consistent\"\nprecision = \"f32\"",
    ));
    let ctx = GpuContext::new().unwrap();
    let g = GpuBackend::with_context(ctx, &consistent.model, consistent.dt).unwrap();
    assert!(!g.persistent());
    assert!(g.describe().contains("multi-dispatch"), "{}", g.describe());
    let ctx = GpuContext::new().unwrap();
    let err = GpuBackend::with_path(ctx, &consistent.model, consistent.dt, GpuPath::Persistent)
        .err()
        .expect("refused");
    assert!(err.to_string().contains("consistent"), "{err}");
}
