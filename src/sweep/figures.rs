//! Figures of a sweep (PNG): each key outcome against each swept parameter (a vector value
//! is plotted by its mean), a tornado chart of the parameters' effects on each outcome, and
//! the outcomes' distributions with the jam probability ([`super::distributions`]).
//!
//! An outcome can have no value for a variant (no deployment time where not every cell
//! locked, no theta spread where none locked). Those variants are not left out silently:
//! they are drawn as crosses on the panel's floor and the panel says how many and why; a
//! panel without a single value says so in words instead of showing empty axes.
//!
//! Effect in the tornado chart: the least-squares slope of the outcome on the parameter
//! times the parameter's 10-90% spread over the variants, i.e. how much the outcome moves
//! across the bulk of the swept range (linear sensitivity; signed), over the variants that
//! have the outcome (their count is printed on the bar).

use super::axes::{Shown, err, outcomes, range, short, tick};
use super::exec::VariantResult;
use super::spec::Sweep;
use super::table::scalar;
use crate::error::HoopError;
use crate::outcome::Completion;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Point colour of a variant by its completion: blue every cell locked (or a net-only run
/// finished), orange still moving at the end (incomplete), red jammed, black diverged or
/// interrupted.
pub(super) fn completion_colour(c: &Completion) -> RGBColor {
    match c {
        Completion::AllLocked | Completion::Finished => BLUE,
        Completion::Incomplete => RGBColor(240, 140, 0),
        Completion::Jammed => RED,
        _ => BLACK,
    }
}

/// A swept parameter: its key and the scalar value per result.
type Param = (String, Vec<Option<f64>>);

/// Draws the figures into `dir`; returns the files written.
pub fn draw(
    sweep: &Sweep,
    results: &[VariantResult],
    dir: &Path,
) -> Result<Vec<PathBuf>, HoopError> {
    crate::plot::draw::ensure_font()?;
    let mut files = Vec::new();
    let outs = outcomes(results);
    let params: Vec<Param> = sweep
        .keys
        .iter()
        .enumerate()
        .map(|(k, key)| {
            let v = results
                .iter()
                .map(|r| r.swept.get(k).and_then(|s| scalar(&s.value)))
                .collect::<Vec<Option<f64>>>();
            // A vector-valued key (e.g. drive.friction_scatter) is plotted by the mean of
            // its entries (`scalar`): the axis says so.
            let list = results.iter().any(|r| {
                r.swept
                    .get(k)
                    .is_some_and(|s| s.value.trim_start().starts_with('['))
            });
            let label = if list {
                format!("mean of {key}")
            } else {
                key.clone()
            };
            (label, v)
        })
        .filter(|(_, v)| v.iter().any(Option::is_some))
        .collect();
    if !params.is_empty() && !outs.is_empty() {
        let path = dir.join("outcomes_vs_parameters.png");
        scatter_grid(results, &params, &outs, &path)?;
        files.push(path);
        let path = dir.join("tornado.png");
        tornado(&params, &outs, &path)?;
        files.push(path);
    }
    files.push(super::distributions::draw(results, &outs, dir)?);
    Ok(files)
}

fn scatter_grid(
    results: &[VariantResult],
    params: &[Param],
    outs: &[Shown],
    path: &Path,
) -> Result<(), HoopError> {
    let e = |x: String| err(path)(x);
    let (w, h) = (400 * params.len() as u32, 40 + 270 * outs.len() as u32);
    // At least 780 px wide: the legend line fits with one parameter.
    let root = BitMapBackend::new(path, (w.max(780), h)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let (head, body) = root.split_vertically(40);
    let colours = if super::axes::net_only(results) {
        "blue: ran to its end   black: diverged or interrupted"
    } else {
        "blue: every cell locked   orange: still moving at the end   red: jammed   black: diverged"
    };
    for (k, line) in [
        colours,
        "x on the floor: no value (why: in the panel)   grey lines: same other parameters",
    ]
    .iter()
    .enumerate()
    {
        head.draw_text(
            line,
            &("sans-serif", 13).into_font().color(&BLACK),
            (10, 4 + 17 * k as i32),
        )
        .map_err(|x| e(x.to_string()))?;
    }
    let panels = body.split_evenly((outs.len(), params.len()));
    for (i, out) in outs.iter().enumerate() {
        for (j, (pname, pv)) in params.iter().enumerate() {
            panel(
                results,
                params,
                j,
                pname,
                pv,
                out,
                &panels[i * params.len() + j],
            )
            .map_err(e)?;
        }
    }
    root.present().map_err(|x| e(x.to_string()))
}

/// One panel: outcome `out` against parameter `pname` (index `j`).
fn panel(
    results: &[VariantResult],
    params: &[Param],
    j: usize,
    pname: &str,
    pv: &[Option<f64>],
    out: &Shown,
    area: &DrawingArea<BitMapBackend, Shift>,
) -> Result<(), String> {
    let colour = |r: &VariantResult| {
        r.outcomes
            .as_ref()
            .map_or(BLACK, |o| completion_colour(&o.completion))
    };
    // (x, y, colour by completion, other parameters' values as a group key)
    let mut pts = Vec::new();
    let mut missing = Vec::new();
    for (k, r) in results.iter().enumerate() {
        let Some(x) = pv[k] else { continue };
        if r.outcomes.is_none() {
            continue;
        }
        let group: Vec<String> = (0..params.len())
            .filter(|&q| q != j)
            .map(|q| params[q].1[k].map_or(String::new(), |v| format!("{v:?}")))
            .collect();
        match out.values[k] {
            Some(y) => pts.push((x, y, colour(r), group)),
            None => missing.push(x),
        }
    }
    let xr = range(pts.iter().map(|p| p.0).chain(missing.iter().copied()));
    let yr = range(pts.iter().map(|p| p.1));
    let caption = match (pts.is_empty(), missing.len()) {
        (true, k) => format!("no variant has a value ({k}: {})", out.missing_why),
        (false, 0) => String::new(),
        (false, k) => format!("x: {k} without a value ({})", out.missing_why),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 13).into_font().color(&RED))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(62)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(|x| x.to_string())?;
    chart
        .configure_mesh()
        .x_desc(pname)
        .y_desc(out.label.as_str())
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| tick(*v, xr))
        .y_label_formatter(&|v| tick(*v, yr))
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|x| x.to_string())?;
    // Lines through the variants that share the other parameters (a grid's series).
    let mut groups: Vec<&Vec<String>> = pts.iter().map(|p| &p.3).collect();
    groups.sort();
    groups.dedup();
    if groups.len() > 1 && groups.len() <= 40 {
        for g in &groups {
            let mut line: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| &&p.3 == g)
                .map(|p| (p.0, p.1))
                .collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            if line.len() > 1 {
                chart
                    .draw_series(LineSeries::new(line, RGBColor(190, 190, 190)))
                    .map_err(|x| x.to_string())?;
            }
        }
    }
    chart
        .draw_series(
            pts.iter()
                .map(|(x, y, c, _)| Circle::new((*x, *y), 3, c.filled())),
        )
        .map_err(|x| x.to_string())?;
    chart
        .draw_series(
            missing
                .iter()
                .map(|x| Cross::new((*x, yr.0), 5, RED.stroke_width(2))),
        )
        .map_err(|x| x.to_string())?;
    Ok(())
}

/// Tornado chart: one panel per outcome, the parameters sorted by the size of their effect.
fn tornado(params: &[Param], outs: &[Shown], path: &Path) -> Result<(), HoopError> {
    let e = |x: String| err(path)(x);
    let ph = 70 + 46 * params.len() as u32;
    let root = BitMapBackend::new(path, (820, 30 + ph * outs.len() as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let root = root
        .titled(
            "effect of each parameter: least-squares slope x its 10-90% spread",
            ("sans-serif", 16),
        )
        .map_err(|x| e(x.to_string()))?;
    let panels = root.split_evenly((outs.len(), 1));
    for (out, area) in outs.iter().zip(&panels) {
        let mut effects: Vec<(String, f64, usize)> = params
            .iter()
            .map(|(pname, pv)| {
                let xy: Vec<(f64, f64)> = pv
                    .iter()
                    .zip(&out.values)
                    .filter_map(|(p, o)| Some(((*p)?, (*o)?)))
                    .collect();
                (pname.clone(), effect(&xy), xy.len())
            })
            .collect();
        // Smallest first: segment 0 is the bottom row, so the largest effect is on top.
        effects.sort_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let big = effects.iter().map(|e| e.1.abs()).fold(0.0, f64::max);
        // Below 1e-12 of the largest effect is rounding of an exact zero (a parameter the
        // outcome does not depend on): drawn and labelled as 0.
        for e in &mut effects {
            if e.1.abs() <= 1e-12 * big {
                e.1 = 0.0;
            }
        }
        // No effect at all (or none computable): a unit axis, not a 1e-12 one.
        let m = if big > 0.0 { big * 1.25 } else { 1.0 };
        let n = effects.len();
        let mut chart = ChartBuilder::on(area)
            .caption(format!("on {}", out.label), ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(200)
            // 0..n: n + 1 rows (the segmented axis adds one past the last), the top one
            // left as a margin; 0..n-1 would be empty for one parameter.
            .build_cartesian_2d(-m..m, (0..n).into_segmented())
            .map_err(|x| e(x.to_string()))?;
        let names: Vec<String> = effects.iter().map(|e| e.0.clone()).collect();
        chart
            .configure_mesh()
            .x_labels(6)
            .x_label_formatter(&|v| tick(*v, (-m, m)))
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|x| e(x.to_string()))?;
        chart
            .draw_series(effects.iter().enumerate().map(|(i, (_, v, _))| {
                let (a, b) = if *v < 0.0 { (*v, 0.0) } else { (0.0, *v) };
                Rectangle::new(
                    [(a, SegmentValue::Exact(i)), (b, SegmentValue::Exact(i + 1))],
                    if *v < 0.0 { RED } else { BLUE }.mix(0.7).filled(),
                )
            }))
            .map_err(|x| e(x.to_string()))?;
        chart
            .draw_series(effects.iter().enumerate().map(|(i, (_, v, k))| {
                let label = if *k < 2 {
                    format!("too few values ({k})")
                } else {
                    format!("{} (n = {k})", short(*v))
                };
                // The label sits on the other side of the axis from its bar.
                let (x, h) = if *v < 0.0 {
                    (0.02 * m, HPos::Left)
                } else {
                    (-0.02 * m, HPos::Right)
                };
                let style = ("sans-serif", 12)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(h, VPos::Center));
                Text::new(label, (x, SegmentValue::CenterOf(i)), style)
            }))
            .map_err(|x| e(x.to_string()))?;
    }
    root.present().map_err(|x| e(x.to_string()))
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
