//! Series arithmetic of the figures: the ring-mean deviation (the asynchrony itself), the
//! moving average beside noisy series, the deployment events (motor start, cell locks) and
//! the colours that tell up to 24 cells apart.

use plotters::style::RGBColor;

use crate::record::read::Recording;

/// The deployment events of a recording, from `/events` (so a killed run's file has those
/// up to its last flush).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Events {
    /// When the motor started [s].
    pub motor_start: Option<f64>,
    /// (cell number, 1-based; lock time [s]) in the order they locked.
    pub locks: Vec<(usize, f64)>,
}

impl Events {
    /// Reads "motor started" and "cell k locked" from `/events`.
    pub fn of(rec: &Recording) -> Events {
        let mut ev = Events::default();
        let Some(data) = rec.topics.get("/events") else {
            return ev;
        };
        for (_, payload) in &data.messages {
            let Some(v) = data.decode(payload) else {
                continue;
            };
            let (Some(t), Some(msg)) = (
                v.get("t").and_then(|t| t.as_f64()),
                v.get("message").and_then(|m| m.as_str()),
            ) else {
                continue;
            };
            if msg == "motor started" {
                ev.motor_start.get_or_insert(t);
            } else if let Some(cell) = msg
                .strip_prefix("cell ")
                .and_then(|r| r.strip_suffix(" locked"))
                .and_then(|c| c.parse::<usize>().ok())
            {
                ev.locks.push((cell, t));
            }
        }
        ev
    }

    /// First and last lock time [s], if any cell locked.
    pub fn lock_window(&self) -> Option<(f64, f64)> {
        let first = self.locks.iter().map(|l| l.1).reduce(f64::min)?;
        let last = self.locks.iter().map(|l| l.1).reduce(f64::max)?;
        Some((first, last))
    }

    /// Lock time of cell `cell` (1-based).
    pub fn lock_of(&self, cell: usize) -> Option<f64> {
        self.locks.iter().find(|l| l.0 == cell).map(|l| l.1)
    }
}

/// `theta_k(t) - mean_k theta_k(t)` for every cell, from per-cell series sampled at the same
/// times (one message holds every cell), optionally scaled (1e3 for mrad). A sample where
/// any cell is non-finite is NaN in every output series (the mean is undefined).
pub(crate) fn minus_ring_mean(cells: &[Vec<(f64, f64)>], scale: f64) -> Vec<Vec<(f64, f64)>> {
    let len = cells.iter().map(Vec::len).min().unwrap_or(0);
    let n = cells.len() as f64;
    let mut out = vec![Vec::with_capacity(len); cells.len()];
    for i in 0..len {
        let mean = cells.iter().map(|c| c[i].1).sum::<f64>() / n;
        for (o, c) in out.iter_mut().zip(cells) {
            o.push((c[i].0, (c[i].1 - mean) * scale));
        }
    }
    out
}

/// The width [s] of the moving average drawn beside noisy series: a hundredth of the
/// recorded span, so that the smoothing hides the sample-to-sample jitter (the net's
/// element modes, ~100 Hz on jiang2020) but keeps features that last longer than 1% of
/// the run; at least three samples; rounded to two significant digits (it is named in
/// the legend).
pub(crate) fn moving_average_width(points: &[(f64, f64)]) -> f64 {
    let (Some(a), Some(b)) = (points.first(), points.last()) else {
        return 0.0;
    };
    let span = b.0 - a.0;
    let step = span / (points.len().max(2) - 1) as f64;
    let w = (span / 100.0).max(3.0 * step);
    if !(w.is_finite() && w > 0.0) {
        return 0.0;
    }
    let unit = 10f64.powf(w.log10().floor() - 1.0);
    (w / unit).round() * unit
}

/// Centred moving average over `width` seconds: each output sample is the mean of the
/// finite samples within +/- width/2 of it (prefix sums: O(n)). Non-finite samples are
/// skipped; a window with none gives NaN.
pub(crate) fn moving_average(points: &[(f64, f64)], width: f64) -> Vec<(f64, f64)> {
    let mut sum = vec![0.0; points.len() + 1];
    let mut count = vec![0usize; points.len() + 1];
    for (i, p) in points.iter().enumerate() {
        let finite = p.1.is_finite();
        sum[i + 1] = sum[i] + if finite { p.1 } else { 0.0 };
        count[i + 1] = count[i] + usize::from(finite);
    }
    let (mut lo, mut hi) = (0usize, 0usize);
    let half = 0.5 * width;
    points
        .iter()
        .map(|&(t, _)| {
            while lo < points.len() && points[lo].0 < t - half {
                lo += 1;
            }
            while hi < points.len() && points[hi].0 <= t + half {
                hi += 1;
            }
            let c = count[hi] - count[lo];
            let v = if c == 0 {
                f64::NAN
            } else {
                (sum[hi] - sum[lo]) / c as f64
            };
            (t, v)
        })
        .collect()
}

/// The value of a series at time `t` by linear interpolation (the lock events fall
/// between records); None outside the series or next to a non-finite sample.
pub(crate) fn value_at(points: &[(f64, f64)], t: f64) -> Option<f64> {
    let i = points.partition_point(|p| p.0 < t);
    let b = points.get(i)?;
    if b.0 == t || i == 0 {
        return (b.0 == t && b.1.is_finite()).then_some(b.1);
    }
    let a = points[i - 1];
    let v = a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0);
    v.is_finite().then_some(v)
}

/// Twelve colours far apart in hue and lightness (Tableau 10 plus black and gold).
const CELL_COLOURS: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(20, 20, 20),
    RGBColor(230, 171, 2),
];

/// The pen of series `i` (0-based) among many: twelve colours, solid for the first twelve
/// (cells 1-12), dashed for the next twelve (cells 13-24), dotted beyond; so cell 13 is
/// cell 1's colour dashed, and the 12 and 24 cells of jiang2020 and antenna30m all differ.
pub(crate) fn cell_pen(i: usize) -> super::Pen {
    super::Pen {
        colour: CELL_COLOURS[i % CELL_COLOURS.len()],
        dash: match i / CELL_COLOURS.len() {
            0 => super::Dash::Solid,
            1 => super::Dash::Dashed,
            _ => super::Dash::Dotted,
        },
        width: 2,
        alpha: 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_average_of_a_line_is_the_line_inside_and_averages_noise() {
        // A straight line is its own centred average away from the ends (symmetric window:
        // the width 0.105 s puts its edges between samples 0.01 s apart, so rounding of
        // t +- width/2 cannot drop one end's sample and keep the other's).
        let line: Vec<(f64, f64)> = (0..101)
            .map(|i| (i as f64 * 0.01, 2.0 * i as f64))
            .collect();
        let avg = moving_average(&line, 0.105);
        for i in 5..96 {
            assert!((avg[i].1 - line[i].1).abs() < 1e-9, "{i}: {:?}", avg[i]);
        }
        // +1/-1 alternating noise averages to at most 1/(window samples) in magnitude.
        let noise: Vec<(f64, f64)> = (0..100)
            .map(|i| (i as f64, if i % 2 == 0 { 1.0 } else { -1.0 }))
            .collect();
        let avg = moving_average(&noise, 10.0);
        assert!(avg[10..90].iter().all(|p| p.1.abs() <= 1.0 / 11.0 + 1e-12));
        // Non-finite samples are skipped, not propagated.
        let gap = vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0)];
        assert_eq!(moving_average(&gap, 4.0)[1].1, 2.0);
    }

    #[test]
    fn moving_average_width_is_a_hundredth_of_the_span_rounded() {
        let s: Vec<(f64, f64)> = (0..701).map(|i| (i as f64 * 0.010004, 0.0)).collect();
        assert!((moving_average_width(&s) - 0.07).abs() < 1e-12);
        // Few samples: at least three sample intervals.
        let s: Vec<(f64, f64)> = (0..11).map(|i| (i as f64, 0.0)).collect();
        assert!((moving_average_width(&s) - 3.0).abs() < 1e-12);
        assert_eq!(moving_average_width(&[]), 0.0);
    }

    #[test]
    fn ring_mean_deviation_sums_to_zero_and_keeps_differences() {
        let a = vec![(0.0, 1.0), (1.0, 2.0)];
        let b = vec![(0.0, 3.0), (1.0, 2.5)];
        let c = vec![(0.0, 2.0), (1.0, 1.0)];
        let d = minus_ring_mean(&[a, b, c], 1e3);
        for i in 0..2 {
            let s: f64 = d.iter().map(|s| s[i].1).sum();
            assert!(s.abs() < 1e-9);
        }
        assert!((d[1][0].1 - d[0][0].1 - 2000.0).abs() < 1e-9);
    }

    #[test]
    fn value_at_interpolates_and_refuses_outside() {
        let s = vec![(0.0, 0.0), (1.0, 10.0), (2.0, 0.0)];
        assert_eq!(value_at(&s, 0.25), Some(2.5));
        assert_eq!(value_at(&s, 1.0), Some(10.0));
        assert_eq!(value_at(&s, 0.0), Some(0.0));
        assert_eq!(value_at(&s, 2.5), None);
        assert_eq!(value_at(&s, -0.5), None);
    }

    #[test]
    fn cells_up_to_24_get_distinct_pens() {
        let pens: Vec<_> = (0..24).map(cell_pen).collect();
        for i in 0..24 {
            for j in 0..i {
                assert!(
                    pens[i].colour != pens[j].colour || pens[i].dash != pens[j].dash,
                    "cells {} and {} look alike",
                    j + 1,
                    i + 1
                );
            }
        }
    }
}
