//! Figures of a sweep (PNG): each key outcome against each swept parameter (a vector value
//! is plotted by its mean), a tornado chart of the parameters' effects on one outcome, and
//! histograms of the outcomes with the jam probability (Monte Carlo).
//!
//! Effect in the tornado chart: the least-squares slope of the outcome on the parameter
//! times the parameter's 10-90% spread over the variants, i.e. how much the outcome moves
//! across the bulk of the swept range (linear sensitivity; signed).

use super::exec::VariantResult;
use super::spec::Sweep;
use super::table::{group_names, outcome_columns, scalar};
use crate::error::HoopError;
use crate::outcome::Completion;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The outcomes drawn: deployment time, theta spread at the first lock, peak tension of the
/// first group, motor peak force.
const SHOWN: [&str; 4] = [
    "deployment_time_s",
    "theta_spread_at_first_lock_rad",
    "peak_tension",
    "motor_peak_force_n",
];

fn err(path: &Path) -> impl Fn(String) -> HoopError + '_ {
    move |e| HoopError::Io {
        context: format!("cannot draw {}", path.display()),
        source: std::io::Error::other(e),
    }
}

/// (name, values per result) of the shown outcomes.
fn outcomes(results: &[VariantResult]) -> Vec<(String, Vec<Option<f64>>)> {
    let cols = outcome_columns(&group_names(results));
    SHOWN
        .iter()
        .filter_map(|want| cols.iter().find(|c| c.name.starts_with(want)))
        .map(|c| {
            let v = results
                .iter()
                .map(|r| r.outcomes.as_ref().and_then(|o| (c.get)(o)))
                .collect();
            (c.name.clone(), v)
        })
        .collect()
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.05 * lo.abs().max(1e-9)
    };
    (lo - pad, hi + pad)
}

/// Draws the figures into `dir`; returns the files written.
pub fn draw(
    sweep: &Sweep,
    results: &[VariantResult],
    dir: &Path,
) -> Result<Vec<PathBuf>, HoopError> {
    crate::plot::draw::ensure_font()?;
    let mut files = Vec::new();
    let outs = outcomes(results);
    let params: Vec<(String, Vec<Option<f64>>)> = sweep
        .keys
        .iter()
        .enumerate()
        .map(|(k, key)| {
            (
                key.clone(),
                results
                    .iter()
                    .map(|r| r.swept.get(k).and_then(|s| scalar(&s.value)))
                    .collect::<Vec<Option<f64>>>(),
            )
        })
        .filter(|(_, v)| v.iter().any(Option::is_some))
        .collect();
    if !params.is_empty() && !outs.is_empty() {
        let path = dir.join("outcomes_vs_parameters.png");
        let (w, h) = (360 * params.len() as u32, 260 * outs.len() as u32);
        let root = BitMapBackend::new(&path, (w.max(400), h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&path)(e.to_string()))?;
        let panels = root.split_evenly((outs.len(), params.len()));
        for (i, (oname, ov)) in outs.iter().enumerate() {
            for (j, (pname, pv)) in params.iter().enumerate() {
                let pts: Vec<(f64, f64, bool)> = pv
                    .iter()
                    .zip(ov)
                    .zip(results)
                    .filter_map(|((p, o), r)| {
                        let jam = r
                            .outcomes
                            .as_ref()
                            .is_some_and(|o| o.completion != Completion::AllLocked);
                        Some(((*p)?, (*o)?, jam))
                    })
                    .collect();
                let xr = range(pts.iter().map(|p| p.0));
                let yr = range(pts.iter().map(|p| p.1));
                let mut chart = ChartBuilder::on(&panels[i * params.len() + j])
                    .margin(8)
                    .x_label_area_size(34)
                    .y_label_area_size(58)
                    .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
                    .map_err(|e| err(&path)(e.to_string()))?;
                chart
                    .configure_mesh()
                    .x_desc(pname.as_str())
                    .y_desc(oname.as_str())
                    .label_style(("sans-serif", 11))
                    .draw()
                    .map_err(|e| err(&path)(e.to_string()))?;
                chart
                    .draw_series(pts.iter().map(|&(x, y, jam)| {
                        let c = if jam { RED } else { BLUE };
                        Circle::new((x, y), 3, c.filled())
                    }))
                    .map_err(|e| err(&path)(e.to_string()))?;
            }
        }
        root.present().map_err(|e| err(&path)(e.to_string()))?;
        files.push(path.clone());
    }
    if !params.is_empty()
        && let Some((oname, ov)) = outs.first()
    {
        let path = dir.join("tornado.png");
        let mut effects: Vec<(String, f64)> = params
            .iter()
            .map(|(pname, pv)| {
                let xy: Vec<(f64, f64)> = pv
                    .iter()
                    .zip(ov)
                    .filter_map(|(p, o)| Some(((*p)?, (*o)?)))
                    .collect();
                (pname.clone(), effect(&xy))
            })
            .collect();
        effects.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        let m = effects.iter().map(|e| e.1.abs()).fold(1e-12, f64::max) * 1.1;
        let root =
            BitMapBackend::new(&path, (720, 120 + 50 * effects.len() as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&path)(e.to_string()))?;
        let n = effects.len();
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("effect on {oname} (slope x 10-90% spread)"),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(220)
            .build_cartesian_2d(-m..m, (0..n).into_segmented())
            .map_err(|e| err(&path)(e.to_string()))?;
        let names: Vec<String> = effects.iter().map(|e| e.0.clone()).collect();
        chart
            .configure_mesh()
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| err(&path)(e.to_string()))?;
        chart
            .draw_series(effects.iter().enumerate().map(|(i, (_, e))| {
                let (a, b) = if *e < 0.0 { (*e, 0.0) } else { (0.0, *e) };
                Rectangle::new(
                    [(a, SegmentValue::Exact(i)), (b, SegmentValue::Exact(i + 1))],
                    if *e < 0.0 {
                        RED.mix(0.7).filled()
                    } else {
                        BLUE.mix(0.7).filled()
                    },
                )
            }))
            .map_err(|e| err(&path)(e.to_string()))?;
        root.present().map_err(|e| err(&path)(e.to_string()))?;
        files.push(path.clone());
    }
    files.push(histograms(results, &outs, dir)?);
    Ok(files)
}

/// Linear effect: slope times the 10-90% spread of x (0 without spread).
pub fn effect(xy: &[(f64, f64)]) -> f64 {
    if xy.len() < 2 {
        return 0.0;
    }
    let n = xy.len() as f64;
    let mx = xy.iter().map(|p| p.0).sum::<f64>() / n;
    let my = xy.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = xy.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return 0.0;
    }
    let slope = xy.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    let mut xs: Vec<f64> = xy.iter().map(|p| p.0).collect();
    xs.sort_by(f64::total_cmp);
    let q = |f: f64| xs[((xs.len() - 1) as f64 * f).round() as usize];
    slope * (q(0.9) - q(0.1))
}

/// Histograms of the shown outcomes, the title giving the share of variants that did not
/// lock every cell (jam probability) with its binomial standard error.
fn histograms(
    results: &[VariantResult],
    outs: &[(String, Vec<Option<f64>>)],
    dir: &Path,
) -> Result<PathBuf, HoopError> {
    let path = dir.join("distributions.png");
    draw_histograms(results, outs, &path)?;
    Ok(path)
}

fn draw_histograms(
    results: &[VariantResult],
    outs: &[(String, Vec<Option<f64>>)],
    path: &Path,
) -> Result<(), HoopError> {
    let ran: Vec<&crate::outcome::Outcomes> =
        results.iter().filter_map(|r| r.outcomes.as_ref()).collect();
    let n = ran.len().max(1) as f64;
    let jam = ran
        .iter()
        .filter(|o| o.completion != Completion::AllLocked)
        .count() as f64
        / n;
    let se = (jam * (1.0 - jam) / n).sqrt();
    let root = BitMapBackend::new(&path, (900, 300 * outs.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path)(e.to_string()))?;
    let root = root
        .titled(
            &format!(
                "{} variants: P(not all locked) = {:.3} +- {:.3}",
                ran.len(),
                jam,
                se
            ),
            ("sans-serif", 18),
        )
        .map_err(|e| err(path)(e.to_string()))?;
    let panels = root.split_evenly((outs.len().max(1), 1));
    for (i, (name, v)) in outs.iter().enumerate() {
        let vals: Vec<f64> = v.iter().flatten().copied().collect();
        let (lo, hi) = range(vals.iter().copied());
        let bins = 20usize;
        let w = (hi - lo) / bins as f64;
        let mut counts = vec![0u32; bins];
        for x in &vals {
            counts[(((x - lo) / w) as usize).min(bins - 1)] += 1;
        }
        let top = counts.iter().copied().max().unwrap_or(1).max(1);
        let mut chart = ChartBuilder::on(&panels[i])
            .margin(10)
            .x_label_area_size(34)
            .y_label_area_size(44)
            .build_cartesian_2d(lo..hi, 0..top + 1)
            .map_err(|e| err(path)(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(name.as_str())
            .y_desc("variants")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| err(path)(e.to_string()))?;
        chart
            .draw_series(counts.iter().enumerate().map(|(b, &c)| {
                let x0 = lo + b as f64 * w;
                Rectangle::new([(x0, 0), (x0 + w, c)], BLUE.mix(0.6).filled())
            }))
            .map_err(|e| err(path)(e.to_string()))?;
    }
    root.present().map_err(|e| err(path)(e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn effect_of_a_line() {
        // y = 3 x on x = 0..=10: slope 3, 10-90% spread 8: effect 24.
        let xy: Vec<(f64, f64)> = (0..=10).map(|i| (i as f64, 3.0 * i as f64)).collect();
        assert!((super::effect(&xy) - 24.0).abs() < 1e-12);
        assert_eq!(super::effect(&[(1.0, 2.0), (1.0, 3.0)]), 0.0);
    }
}
