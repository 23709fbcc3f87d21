//! `distributions.png`: for each shown outcome a histogram and its empirical CDF (ECDF),
//! the 5/50/95 % quantiles marked, and in the title the share of variants that did not
//! lock every cell with its 95 % Wilson interval and the counts per completion
//! ([`super::stats`]). A Monte Carlo's jam probability and its spread of deployment time
//! and peak tension are read off this one figure.

use super::axes::{Shown, err, range, short, tick};
use super::exec::VariantResult;
use super::stats::{completion_counts, quantile};
use crate::error::HoopError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Draws `dir/distributions.png`; returns its path.
pub(super) fn draw(
    results: &[VariantResult],
    outs: &[Shown],
    dir: &Path,
) -> Result<PathBuf, HoopError> {
    let path = dir.join("distributions.png");
    draw_into(results, outs, &path)?;
    Ok(path)
}

fn draw_into(results: &[VariantResult], outs: &[Shown], path: &Path) -> Result<(), HoopError> {
    let e = |x: String| err(path)(x);
    let counts = completion_counts(results);
    let root =
        BitMapBackend::new(path, (1100, 60 + 280 * outs.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let (head, body) = root.split_vertically(60);
    for (k, line) in counts.line().split("; ").enumerate() {
        head.draw_text(
            line,
            &("sans-serif", if k == 0 { 17 } else { 13 })
                .into_font()
                .color(&BLACK),
            (12, 8 + 26 * k as i32),
        )
        .map_err(|x| e(x.to_string()))?;
    }
    let rows = body.split_evenly((outs.len().max(1), 2));
    for (i, out) in outs.iter().enumerate() {
        let mut vals: Vec<f64> = out.values.iter().flatten().copied().collect();
        vals.sort_by(f64::total_cmp);
        let with = format!(
            "{} ({} of {} with a value)",
            out.label,
            vals.len(),
            counts.ran
        );
        if vals.is_empty() {
            for a in [&rows[2 * i], &rows[2 * i + 1]] {
                a.draw_text(
                    &format!(
                        "{}: no variant has a value ({})",
                        out.label, out.missing_why
                    ),
                    &("sans-serif", 14).into_font().color(&RED),
                    (40, 120),
                )
                .map_err(|x| e(x.to_string()))?;
            }
            continue;
        }
        histogram(&vals, &with, &rows[2 * i]).map_err(e)?;
        ecdf(&vals, &with, &rows[2 * i + 1]).map_err(e)?;
    }
    root.present().map_err(|x| e(x.to_string()))
}

fn histogram(
    vals: &[f64],
    name: &str,
    area: &DrawingArea<BitMapBackend, Shift>,
) -> Result<(), String> {
    let (lo, hi) = range(vals.iter().copied());
    let bins = 20usize;
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0u32; bins];
    for x in vals {
        counts[(((x - lo) / w) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1);
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(44)
        .build_cartesian_2d(lo..hi, 0..top + 1)
        .map_err(|x| x.to_string())?;
    chart
        .configure_mesh()
        .x_desc(name)
        .y_desc("variants")
        .x_labels(6)
        .x_label_formatter(&|v| tick(*v, (lo, hi)))
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|x| x.to_string())?;
    chart
        .draw_series(counts.iter().enumerate().map(|(b, &c)| {
            let x0 = lo + b as f64 * w;
            Rectangle::new([(x0, 0), (x0 + w, c)], BLUE.mix(0.6).filled())
        }))
        .map_err(|x| x.to_string())?;
    Ok(())
}

fn ecdf(vals: &[f64], name: &str, area: &DrawingArea<BitMapBackend, Shift>) -> Result<(), String> {
    let (lo, hi) = range(vals.iter().copied());
    let n = vals.len() as f64;
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(44)
        .build_cartesian_2d(lo..hi, 0.0..1.0)
        .map_err(|x| x.to_string())?;
    chart
        .configure_mesh()
        .x_desc(name)
        .y_desc("fraction <= x")
        .x_labels(6)
        .x_label_formatter(&|v| tick(*v, (lo, hi)))
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|x| x.to_string())?;
    // The step function: 0 before the first value, k/n from the k-th.
    let mut steps = vec![(lo, 0.0)];
    for (k, x) in vals.iter().enumerate() {
        steps.push((*x, k as f64 / n));
        steps.push((*x, (k + 1) as f64 / n));
    }
    steps.push((hi, 1.0));
    chart
        .draw_series(LineSeries::new(steps, BLUE.stroke_width(2)))
        .map_err(|x| x.to_string())?;
    let q: Vec<(f64, f64)> = [0.05, 0.5, 0.95]
        .iter()
        .filter_map(|&p| quantile(vals, p).map(|v| (p, v)))
        .collect();
    for (p, v) in &q {
        chart
            .draw_series(LineSeries::new(
                [(*v, 0.0), (*v, *p)],
                RED.mix(0.6).stroke_width(1),
            ))
            .map_err(|x| x.to_string())?;
    }
    let label = q
        .iter()
        .map(|(p, v)| format!("q{:.0} = {}", p * 100.0, short(*v)))
        .collect::<Vec<_>>()
        .join("   ");
    area.draw_text(
        &label,
        &("sans-serif", 13).into_font().color(&RED),
        (60, 14),
    )
    .map_err(|x| x.to_string())?;
    Ok(())
}
