//! Records on the requested grid, in the solver: every record of a topic with interval I
//! is stamped t = k I exactly (k = 0, 1, ...), whatever the step, so runs with different
//! dt give records at the same times.
//!
//! The solver advances in whole steps of its unit u (dt for a net, the macro step
//! H = substeps x dt for an antenna), which in general does not divide I. Stopping on the
//! grid would need a partial step: a different dt for the net (so different numbers for
//! every run, and a partial macro step the co-simulation schedule does not have). Instead
//! the run loop ends a chunk at both step ends around each grid time,
//! t_a = a u < t_k < t_b = (a + 1) u, samples the state at both and writes the linear
//! interpolant x(t_k) = x_a + w (x_b - x_a), w = (t_k - t_a) / (t_b - t_a).
//!
//! Exact enough: the interpolation error is w (1 - w) u^2 |x''| / 2 <= u^2 |x''| / 8, of
//! second order in the step: the order of the explicit net integrator's own error, and
//! below the co-simulation's, which is first order in H. A quantity that is affine in time
//! between two steps (a velocity under a constant force) comes out exact to rounding and a
//! quadratic one is off by exactly -x'' (t_k - t_a)(t_b - t_k) / 2 (tests/record/grid.rs
//! checks both on a falling cable at two dt). A grid time within 1e-9 u of a step end takes
//! that step's sample bit for bit. A field that counts (the [`Sim::held_fields`]: locked
//! cells) holds the earlier sample: its change is seen at the step end t_b.
//! `/net/positions` and `/scene` are interpolated the same way, node by node and rod end by
//! rod end (a node's tension bin is the nearer sample's). The first record is the state
//! the run starts from and the last one the state it ends in, at their own times when
//! those are not grid times (a resumed run's start, the end ceil(duration / u) u).

use super::sim::Sim;
use crate::error::HoopError;
use crate::record::scene::RodSet;
use crate::record::{HeldRecords, Recorder, TopicId};

/// A step end this close to a grid time (in steps) is on it.
const ON_STEP: f64 = 1e-9;

/// The times t = k `interval` over steps of `unit`, from the first at or after a start step.
#[derive(Clone, Debug)]
pub struct Grid {
    interval: f64,
    unit: f64,
    next: u64,
}

impl Grid {
    /// The grid of `interval` [s] over steps of `unit` [s] whose next time is the first at or
    /// after step `start` (within [`ON_STEP`]).
    pub fn new(interval: f64, unit: f64, start: u64) -> Grid {
        let k = (start as f64 * unit / interval - ON_STEP * unit / interval).ceil();
        Grid {
            interval,
            unit,
            next: k.max(0.0) as u64,
        }
    }

    /// The next grid time [s].
    pub fn next_time(&self) -> f64 {
        self.next as f64 * self.interval
    }

    /// The steps around the next grid time: (b - 1, b) with (b - 1) u < t_k < b u, or
    /// (n, n) when step n ends on it.
    pub fn bracket(&self) -> (u64, u64) {
        let x = self.next_time() / self.unit;
        let n = x.round();
        if (x - n).abs() <= ON_STEP {
            (n as u64, n as u64)
        } else {
            let b = x.ceil() as u64;
            (b - 1, b)
        }
    }

    /// Moves on to the grid time after the next.
    pub fn advance(&mut self) {
        self.next += 1;
    }

    /// Whether this grid needs the state at the end of step `s`.
    pub fn needs(&self, s: u64) -> bool {
        let (a, b) = self.bracket();
        a == s || b == s
    }

    /// The first step after `s` whose state this grid needs (`s` has been handled).
    pub fn needed_after(&self, s: u64) -> u64 {
        let (a, b) = self.bracket();
        if a > s { a } else { b.max(s + 1) }
    }
}

/// A sample of the state at the end of one step.
#[derive(Clone, Debug)]
pub struct Sample<T> {
    /// The step it was taken at.
    pub step: u64,
    /// Its simulated time [s].
    pub t: f64,
    /// What was sampled.
    pub data: T,
}

/// The weight of the later sample at time `t` between times `ta` and `tb`.
pub fn weight(ta: f64, tb: f64, t: f64) -> f64 {
    if tb > ta {
        ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// xa + w (xb - xa); equal values (infinities included) stay as they are.
pub fn lerp(xa: f64, xb: f64, w: f64) -> f64 {
    if xa == xb || w == 0.0 {
        xa
    } else {
        xa + w * (xb - xa)
    }
}

fn lerp3(a: [f64; 3], b: [f64; 3], w: f64) -> [f64; 3] {
    [0, 1, 2].map(|c| lerp(a[c], b[c], w))
}

/// Node positions interpolated node by node (the later list when the counts differ).
pub fn lerp_nodes(a: &[[f64; 3]], b: &[[f64; 3]], w: f64) -> Vec<[f64; 3]> {
    if a.len() != b.len() {
        return b.to_vec();
    }
    a.iter().zip(b).map(|(p, q)| lerp3(*p, *q, w)).collect()
}

/// Rods interpolated end by end (the later set where the sets differ in shape).
pub fn lerp_rods(a: &[RodSet], b: &[RodSet], w: f64) -> Vec<RodSet> {
    b.iter()
        .map(|rb| match a.iter().find(|ra| ra.name == rb.name) {
            Some(ra) if ra.segments.len() == rb.segments.len() => RodSet {
                name: rb.name,
                segments: ra
                    .segments
                    .iter()
                    .zip(&rb.segments)
                    .map(|(sa, sb)| [lerp3(sa[0], sb[0], w), lerp3(sa[1], sb[1], w)])
                    .collect(),
            },
            _ => rb.clone(),
        })
        .collect()
}

/// The scalar records of one step (held back from the recorder) and its energy balance.
#[derive(Clone, Debug, Default)]
pub struct Scalars {
    /// Topic and values of every scalar record, in the order the simulation wrote them.
    pub records: HeldRecords,
    /// Energy balance residual [J].
    pub residual: f64,
    /// Energy scale [J].
    pub scale: f64,
}

/// Samples the scalar topics at the current step: the records `sim` writes, held back
/// (with no recorder only the energy balance).
pub fn sample_scalars<S: Sim + ?Sized>(
    sim: &mut S,
    rec: Option<&mut Recorder>,
) -> Result<Sample<Scalars>, HoopError> {
    let (step, t) = (sim.units_done(), sim.time());
    let data = match rec {
        Some(r) => {
            r.begin_capture();
            let balance = sim.record(r);
            let records = r.end_capture();
            let (residual, scale) = balance?;
            Scalars {
                records,
                residual,
                scale,
            }
        }
        None => {
            let (residual, scale) = sim.energy_check();
            Scalars {
                records: HeldRecords::default(),
                residual,
                scale,
            }
        }
    };
    Ok(Sample { step, t, data })
}

/// The records at `t` between samples `a` and `b` (`b` alone when `a` is None), into
/// `out` (cleared first; reused from call to call): each topic of `b` interpolated with
/// the same topic of `a`, the `held` fields (topic, field index) taking `a`'s value.
pub fn interpolate_scalars(
    a: Option<&Sample<Scalars>>,
    b: &Sample<Scalars>,
    t: f64,
    held: &[(TopicId, usize)],
    out: &mut HeldRecords,
) {
    out.clear();
    let Some(a) = a else {
        out.clone_from(&b.data.records);
        return;
    };
    let w = weight(a.t, b.t, t);
    for (topic, vb) in b.data.records.iter() {
        let va = a.data.records.iter().find(|(ta, _)| *ta == topic);
        match va {
            Some((_, va)) if va.len() == vb.len() => out.push_iter(
                topic,
                va.iter().zip(vb).enumerate().map(|(i, (xa, xb))| {
                    if held.contains(&(topic, i)) {
                        *xa
                    } else {
                        lerp(*xa, *xb, w)
                    }
                }),
            ),
            _ => out.push(topic, vb),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brackets of jiang2020's 0.01 s grid over its macro step H = 0.0051042...: the
    /// steps around k I are floor(k I / H) and the next; t = 0 is on step 0.
    #[test]
    fn brackets_around_each_grid_time() {
        let (interval, unit) = (0.01, 0.005_104_25);
        let mut g = Grid::new(interval, unit, 0);
        assert_eq!(g.bracket(), (0, 0));
        let mut seen = Vec::new();
        for _ in 0..6 {
            g.next += 1;
            let (a, b) = g.bracket();
            let t = g.next_time();
            assert!(
                a as f64 * unit < t && t < b as f64 * unit,
                "{t} in ({a}, {b})"
            );
            assert_eq!(b, a + 1);
            seen.push((a, b));
        }
        assert_eq!(seen, [(1, 2), (3, 4), (5, 6), (7, 8), (9, 10), (11, 12)]);
    }

    /// A step end within 1e-9 steps of a grid time is on it; one 1e-6 steps off is not.
    /// 0.1 / 0.001 is 100.00000000000001 in f64: on step 100.
    #[test]
    fn a_step_end_on_the_grid_is_taken_as_it_is() {
        let mut g = Grid::new(0.1, 0.001, 0);
        g.next = 1;
        assert_eq!(g.bracket(), (100, 100));
        let mut off = Grid::new(0.1, 0.001 * (1.0 + 1e-8), 0);
        off.next = 1;
        assert_eq!(off.bracket(), (99, 100));
    }

    /// A grid started at a step between grid times begins at the next grid time; one
    /// started on a grid time begins there.
    #[test]
    fn a_resumed_grid_starts_at_the_next_grid_time() {
        let g = Grid::new(0.01, 0.004, 6); // t0 = 0.024; 0.03 = 7.5 steps
        assert_eq!(g.next_time(), 0.03);
        assert_eq!(g.bracket(), (7, 8));
        let on = Grid::new(0.01, 0.005, 4); // t0 = 0.02
        assert_eq!(on.next_time(), 0.02);
        assert_eq!(on.bracket(), (4, 4));
    }

    /// The loop's next chunk end: the earlier step of the bracket, then the later one.
    #[test]
    fn needed_steps_follow_the_bracket() {
        let mut g = Grid::new(0.01, 0.003, 0);
        g.next = 1; // t = 0.01 in (3, 4) steps
        assert_eq!(g.needed_after(0), 3);
        assert_eq!(g.needed_after(3), 4);
        assert!(g.needs(3) && g.needs(4) && !g.needs(2));
    }

    /// Linear interpolation: exact at both ends, affine data reproduced, equal infinities
    /// kept, NaN passed on, held fields taking the earlier value, a topic missing from
    /// the earlier sample taking the later values.
    #[test]
    fn interpolation_of_records() {
        let mut rec_ids = Vec::new();
        let path = std::env::temp_dir().join(format!("hoopsim-grid-{}.mcap", std::process::id()));
        let meta = crate::record::RunMetadata::default();
        let mut rec = Recorder::create(&path, &meta).unwrap();
        for name in ["/a", "/b"] {
            rec_ids.push(
                rec.add_scalar_topic(name, &[("x", "x [m]"), ("n", "count [-]")])
                    .unwrap(),
            );
        }
        let sample = |t: f64, recs: &[(TopicId, Vec<f64>)]| {
            let mut records = HeldRecords::default();
            for (topic, values) in recs {
                records.push(*topic, values);
            }
            Sample {
                step: 0,
                t,
                data: Scalars {
                    records,
                    residual: 0.0,
                    scale: 0.0,
                },
            }
        };
        let a = sample(1.0, &[(rec_ids[0], vec![2.0, 3.0])]);
        let b = sample(
            3.0,
            &[
                (rec_ids[0], vec![6.0, 4.0]),
                (rec_ids[1], vec![f64::INFINITY, f64::NAN]),
            ],
        );
        let mut out = HeldRecords::default();
        let mut at = |a: Option<&Sample<Scalars>>, t: f64, held: &[(TopicId, usize)]| {
            interpolate_scalars(a, &b, t, held, &mut out);
            out.iter().map(|(_, v)| v.to_vec()).collect::<Vec<_>>()
        };
        let got = at(Some(&a), 1.5, &[(rec_ids[0], 1)]);
        assert_eq!(got[0], [3.0, 3.0]);
        assert_eq!(got[1][0], f64::INFINITY);
        assert!(got[1][1].is_nan());
        assert_eq!(at(Some(&a), 1.0, &[])[0], [2.0, 3.0]);
        assert_eq!(at(Some(&a), 3.0, &[])[0], [6.0, 4.0]);
        assert_eq!(at(None, 2.0, &[])[0], [6.0, 4.0]);
        assert_eq!(lerp(f64::INFINITY, f64::INFINITY, 0.5), f64::INFINITY);
        rec.finish().unwrap();
        let _ = std::fs::remove_file(path);
    }
}
