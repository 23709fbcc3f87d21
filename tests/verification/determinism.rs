//! Determinism: the same scenario gives bit-identical states run twice, and with 1 and 2
//! threads (fixed work items, fixed gather order, no racy sums), in f64 and f32.

use super::common::*;

use hoopsim::solver::run::{Overrides, Prepared};

fn final_state(text: &str, threads: usize) -> Vec<u64> {
    let ov = Overrides {
        until: Some(0.03),
        threads: Some(threads),
        ..Overrides::default()
    };
    let prep = Prepared::from_text(text, &ov).unwrap();
    let mut b = prep.cpu_backend().unwrap();
    b.advance(prep.steps).unwrap();
    let (q, v) = b.state();
    q.iter()
        .chain(v.iter())
        .flatten()
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn identical_across_runs_and_thread_counts() {
    let base = scenario_text("crossed_net.toml");
    // Two runs and three thread counts on the reference case; 1 vs 2 threads on the rest
    // (each run costs seconds on the shared 2-core machine).
    for (precision, mass, full) in [
        ("f64", "consistent", true),
        ("f32", "consistent", false),
        ("f64", "lumped", false),
    ] {
        let text = base.replace(
            "[simulation]",
            &format!("[simulation]\nprecision = \"{precision}\"\nmass = \"{mass}\""),
        );
        let a = final_state(&text, 2);
        let c = final_state(&text, 1);
        assert!(a == c, "{precision} {mass}: 1 and 2 threads differ");
        if full {
            assert!(
                a == final_state(&text, 2),
                "{precision} {mass}: two runs differ"
            );
            assert!(
                a == final_state(&text, 3),
                "{precision} {mass}: 2 and 3 threads differ"
            );
        }
    }
}

/// The same on a cable whose consistent factor is split into two mass domains and a
/// separator (the team's parallel solve), with mass damping (per-item kinetic sums).
#[test]
fn split_mass_solve_identical_across_thread_counts() {
    let text = hoopsim::bench::straight_cable_scenario(2048, true, "f64", "consistent", 1)
        .replace("duration = 1e-3", "duration = 1e-3\nmass_damping = 0.5");
    let prep = Prepared::from_text(&text, &Overrides::default()).unwrap();
    assert!(prep.model.n_slots >= hoopsim::net::mass::SPLIT_MIN_SLOTS);
    let run = |threads: usize| {
        let ov = Overrides {
            threads: Some(threads),
            ..Overrides::default()
        };
        let prep = Prepared::from_text(&text, &ov).unwrap();
        let mut b = prep.cpu_backend().unwrap();
        b.advance(300).unwrap();
        let e = b.energies();
        b.advance(200).unwrap();
        let (q, v) = b.state();
        let mut bits: Vec<u64> = q
            .iter()
            .chain(v.iter())
            .flatten()
            .map(|x| x.to_bits())
            .collect();
        bits.push(e.dissipated.to_bits());
        bits.push(b.energies().dissipated.to_bits());
        bits
    };
    let one = run(1);
    assert!(one == run(2), "1 and 2 threads differ");
    assert!(one == run(3), "1 and 3 threads differ");
}

/// The net actually moves in that window (otherwise equality would prove nothing).
#[test]
fn determinism_case_is_not_trivial() {
    let prep = Prepared::from_text(
        &scenario_text("crossed_net.toml"),
        &Overrides {
            until: Some(0.03),
            ..Overrides::default()
        },
    )
    .unwrap();
    let node = probe_node(&prep, "centre");
    let mut b = prep.cpu_backend().unwrap();
    b.advance(prep.steps).unwrap();
    let (x, _) = b.slot(node as usize);
    assert!(x[2] < -1e-4, "centre node did not move: {x:?}");
    assert!(
        prep.model.elements.len() > 256,
        "needs several parallel work items"
    );
}

/// The CPU team's block layout (solver::cpu_layout): every element and slot appears
/// once; work items hold one block, cover the internal order in sequence and are at most
/// 256 elements; the thread ranges cover everything once for 1-5 threads; and on a
/// straight cable with two threads each thread's nodes are one contiguous half of the
/// cable (what the layout is for: a thread updates the slots it reads in the next pass).
#[test]
fn cpu_layout_covers_everything_once_and_cuts_a_cable_in_halves() {
    use hoopsim::solver::cpu_layout::Layout;
    let text = hoopsim::bench::straight_cable_scenario(2048, true, "f64", "consistent", 1);
    let prep = Prepared::from_text(&text, &Overrides::default()).unwrap();
    let model = &prep.model;
    let fixed = model.fixed_mask();
    let l = Layout::new(model, &fixed, |_| 0, 256);
    assert_eq!(l.blocks(), 4);
    let mut seen = l.order.clone();
    seen.sort_unstable();
    assert!(seen.iter().enumerate().all(|(i, &e)| i as u32 == e));
    let mut s = l.slots.clone();
    s.sort_unstable();
    assert!(s.iter().enumerate().all(|(i, &x)| i as u32 == x));
    let mut next = 0;
    for w in &l.work {
        assert_eq!(w.start, next);
        assert!(w.end > w.start && w.end - w.start <= 256);
        next = w.end;
    }
    assert_eq!(next, l.order.len());
    for t in 1..=5 {
        let (items, slots) = l.thread_ranges(t);
        assert_eq!(items.len(), t);
        assert_eq!(items[0].start, 0);
        assert_eq!(items[t - 1].end, l.work.len());
        assert_eq!(slots[0].start, 0);
        assert_eq!(slots[t - 1].end, model.n_slots);
        for p in 1..t {
            assert_eq!(items[p - 1].end, items[p].start);
            assert_eq!(slots[p - 1].end, slots[p].start);
        }
    }
    // Two threads: the nodes each thread owns (position slots 0..=2048 lie along the
    // cable) form one contiguous run, and the two runs are about equal (within the
    // handful of slots the weighting moves the cut by).
    let (items, slots) = l.thread_ranges(2);
    for r in &slots {
        let mut nodes: Vec<u32> = l.slots[r.clone()]
            .iter()
            .copied()
            .filter(|&s| (s as usize) < model.n_nodes)
            .collect();
        nodes.sort_unstable();
        let span = nodes.last().unwrap() - nodes.first().unwrap() + 1;
        assert_eq!(
            span as usize,
            nodes.len(),
            "a thread's nodes are contiguous"
        );
        assert!((nodes.len() as f64 - 1024.5).abs() < 8.0, "{}", nodes.len());
    }
    // ... and the elements each thread evaluates are the ones between its nodes.
    for (r, sr) in items.iter().zip(&slots) {
        let mine: std::collections::HashSet<u32> = l.slots[sr.clone()].iter().copied().collect();
        let w = &l.work[r.clone()];
        let (a, b) = (w[0].start, w[w.len() - 1].end);
        let inside = l.order[a..b]
            .iter()
            .filter(|&&e| mine.contains(&model.elements[e as usize].slots[1]))
            .count();
        assert!(inside + 2 >= b - a, "{inside} of {} elements", b - a);
    }
}

/// `threads = 0`: one thread below 1024 elements; above, all cores only where they are
/// spare (load average + 1 <= cores), one on a busy machine, all where the load is
/// unknown. (Bits do not depend on the choice: the tests above.)
#[test]
fn auto_threads_take_spare_cores_only() {
    use hoopsim::solver::cpu::auto_threads_for as auto;
    assert_eq!(auto(1609, 2, Some(0.0)), 1, "jiang2020's size: one thread");
    assert_eq!(auto(2047, 2, Some(0.0)), 1);
    assert_eq!(auto(2048, 2, Some(0.0)), 2);
    assert_eq!(auto(2048, 2, Some(1.0)), 2);
    assert_eq!(auto(2048, 2, Some(1.5)), 1);
    assert_eq!(auto(2048, 2, Some(14.0)), 1);
    assert_eq!(auto(2048, 2, Some(f64::NAN)), 1);
    assert_eq!(auto(2048, 16, None), 16);
}

/// The CPU backend stores an antenna net's slots in its layout's order (their model
/// numbering, node by node then cable by cable, puts two threads' slots in the same cache
/// lines); a straight cable keeps the model's. The storage order changes no bit of the
/// trajectory (lumped mass: each slot's arithmetic is the same), with 1 and 2 threads,
/// and the slot-indexed outputs (state, positions, one slot) come back in model order.
#[test]
fn storage_in_layout_order_changes_no_bit_of_the_trajectory() {
    use hoopsim::solver::backend::NetBackend;
    use hoopsim::solver::cpu::CpuBackend;
    // jiang2020 runs f64 with lumped mass.
    let text = hoopsim::solver::prepare::DEFAULT_SCENARIO;
    let prep = Prepared::from_text(text, &Overrides::default()).unwrap();
    let model = &prep.model;
    let auto = CpuBackend::<f64>::new(model, prep.dt, 1).unwrap();
    assert!(
        auto.stores_in_layout_order(),
        "jiang2020's net is renumbered"
    );
    let cable = hoopsim::bench::straight_cable_scenario(1024, true, "f64", "lumped", 1);
    let cable = Prepared::from_text(&cable, &Overrides::default()).unwrap();
    let kept = CpuBackend::<f64>::new(&cable.model, cable.dt, 1).unwrap();
    assert!(!kept.stores_in_layout_order(), "a straight cable is not");

    let bits = |b: &dyn hoopsim::solver::backend::NetBackend| {
        let (q, v) = b.state();
        let mut out: Vec<u64> = q.iter().chain(&v).flatten().map(|x| x.to_bits()).collect();
        out.extend(b.positions().iter().flatten().map(|x| x.to_bits()));
        for s in [0, model.n_nodes - 1, model.n_nodes, model.n_slots - 1] {
            let (x, xd) = b.slot(s);
            out.extend(x.iter().chain(&xd).map(|x| x.to_bits()));
        }
        out.extend(b.element_tensions().iter().map(|x| x.to_bits()));
        out
    };
    // Start from a moved state (set_state maps in), then 200 substeps.
    let (mut q, v) = auto.state();
    for (s, x) in q.iter_mut().enumerate() {
        x[2] += 1e-3 * ((s % 7) as f64 - 3.0);
    }
    let run = |layout_order: bool, threads: usize| {
        let mut b =
            CpuBackend::<f64>::with_storage(model, prep.dt, threads, Some(layout_order)).unwrap();
        b.set_state(&q, &v, 0.0, 0);
        b.advance(200).unwrap();
        bits(&b)
    };
    let reference = run(false, 1);
    assert!(reference == run(true, 1), "layout order, 1 thread");
    assert!(reference == run(true, 2), "layout order, 2 threads");
    assert!(reference == run(false, 2), "model order, 2 threads");
}

/// A recorded run samples the energies between steps (an acceleration pass at the state,
/// whose element pass the next substep reuses); an antenna run moves the anchors between
/// the sample and the next step, so only the element pass may be reused and the rest
/// must be redone with the new anchors. Either way the trajectory, the tensions and the
/// anchor reactions keep every bit of a run that never samples, with 1 and 2 threads,
/// sampling once or twice at a state.
#[test]
fn energy_samples_between_steps_change_no_bit_even_when_the_anchors_move() {
    use hoopsim::solver::backend::NetBackend;
    use hoopsim::solver::cpu::CpuBackend;
    let prep = Prepared::from_text(
        hoopsim::solver::prepare::DEFAULT_SCENARIO,
        &Overrides::default(),
    )
    .unwrap();
    let model = &prep.model;
    assert!(
        !model.anchors.is_empty(),
        "jiang2020's net hangs from anchors"
    );
    let home: Vec<[f64; 3]> = model
        .anchors
        .iter()
        .map(|a| model.q0[a.slot as usize])
        .collect();
    let run = |threads: usize, samples: usize| {
        let mut b = CpuBackend::<f64>::new(model, prep.dt, threads).unwrap();
        let mut bits: Vec<u64> = Vec::new();
        for k in 0..12 {
            for _ in 0..samples {
                // Sampled at the state before the anchors move, as the run loop does.
                let e = b.energies();
                assert!(e.strain.is_finite());
            }
            // The anchors drift radially by 0.1 mm a macro step, at 0.01 m/s.
            let p: Vec<[f64; 3]> = home
                .iter()
                .map(|x| [x[0] * (1.0 + 1e-4 * k as f64), x[1], x[2]])
                .collect();
            let v: Vec<[f64; 3]> = home.iter().map(|x| [x[0] * 1e-2, 0.0, 0.0]).collect();
            b.set_anchor_motion(&p, &v);
            b.advance(10).unwrap();
            bits.extend(
                b.take_anchor_reactions()
                    .iter()
                    .flatten()
                    .map(|x| x.to_bits()),
            );
        }
        let (q, v) = b.state();
        bits.extend(q.iter().chain(&v).flatten().map(|x| x.to_bits()));
        bits.extend(b.element_tensions().iter().map(|x| x.to_bits()));
        bits
    };
    for threads in [1, 2] {
        let plain = run(threads, 0);
        assert!(plain == run(threads, 1), "sampled once, {threads} threads");
        assert!(plain == run(threads, 2), "sampled twice, {threads} threads");
    }
}
