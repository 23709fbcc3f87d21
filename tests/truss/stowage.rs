//! Stowability of the folded antenna (issue 9, Build 5) on coarse nets (subdivision 2,
//! about 1 s of fold each): the stowed strain and its geometric lower bound.
//!
//! The identity tested: along the shortest net path between two anchored corners, the
//! elements' lengths add up to at least the distance of the path's end nodes (a curve is
//! no shorter than its chord), so the largest stowed strain is at least
//! (|q_i - q_j|) / P - 1 >= (d - o_i - o_j) / P - 1, with d the anchor points' folded
//! distance and o the end nodes' offsets from their anchor points (the anchor springs'
//! give, measured here, not assumed). The element lengths come from a 5-point Gauss rule
//! on |r_x| (exact for straight elements; for the slightly curved stowed ones its error is
//! far below the 1e-6 allowed).

use super::common::*;
use hoopsim::antenna::stowage::{corners, of_start_state};
use hoopsim::solver::run::{Overrides, Prepared};

fn coarse(name: &str) -> Prepared {
    let ov = Overrides {
        sets: vec!["net.subdivision=2".parse().unwrap()],
        ..Overrides::default()
    };
    Prepared::from_text(&scenario_text(name), &ov).unwrap()
}

#[test]
fn stowed_strain_is_at_least_the_geometric_bound() {
    for name in ["jiang2020.toml", "jiang2020_calibrated.toml"] {
        let prep = coarse(name);
        let a = prep.antenna.as_ref().unwrap();
        let k = a.substeps as u64;
        let st = hoopsim::antenna::sim::fold_state(&prep, a, prep.dt * k as f64, k, 0).unwrap();
        let s = of_start_state(&prep, a, &st).expect("a fold result has stowage figures");
        assert_eq!(s.groups.len(), 4, "{s:?}");
        let b = s.path_bound.as_ref().expect("two corners or more");
        let largest = s
            .groups
            .iter()
            .map(|g| g.max_strain)
            .fold(f64::NEG_INFINITY, f64::max);
        // Offsets of the bounding pair's end nodes from their anchor points.
        let truss = &st.truss.as_ref().unwrap().state;
        let cs = corners(&prep, a, truss);
        let offset = |n: &str| {
            let c = cs.iter().find(|c| c.2 == n).expect("named corner");
            let q = st.q[c.0 as usize];
            (0..3).map(|i| (q[i] - c.1[i]).powi(2)).sum::<f64>().sqrt()
        };
        let (oi, oj) = (offset(&b.from), offset(&b.to));
        let floor = (b.folded_distance_m - oi - oj) / b.path_length_m - 1.0;
        for line in s.lines() {
            eprintln!("{name} (m = 2): {:<20}{}", line.0, line.1);
        }
        eprintln!(
            "{name} (m = 2): largest stowed strain {largest:.5}, bound {:.5}, with the anchors' give ({oi:.2e}, {oj:.2e} m) {floor:.5}",
            b.strain
        );
        assert!(
            largest >= floor - 1e-6,
            "{name}: stowed {largest} below the bound {floor}"
        );
        // The bound names the groups of its path, and the tie/rim path stretches when stowed
        // (docs/model.md 5: the fold kinematics lengthen the rim paths).
        assert!(!b.groups.is_empty() && b.elements >= 1);
        assert!(b.strain > 0.0, "{name}: {b:?}");
    }
}
