//! Drawing time histories with plotters: the same chart code on the bitmap (PNG) and SVG
//! backends. A chart is one or more panels sharing the time axis, each with its legend in
//! a column to the right of the plots (so a 24-cell legend hides no data).
//!
//! Text needs a TrueType font (plotters' `ab_glyph` feature, no system font library): the
//! first of `$HOOPSIM_FONT` and the usual DejaVu Sans / Liberation Sans / Arial paths is
//! loaded once and registered as "sans-serif". On Debian: `apt-get install fonts-dejavu-core`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Chart, Dash, Figure, Panel, PanelInfo, Pen, PlotOptions, short};
use crate::error::HoopError;

pub(crate) const FONT: &str = "sans-serif";

/// Candidate font files, in order of preference.
const FONT_PATHS: [&str; 7] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// The font file `plot` uses: `$HOOPSIM_FONT` if set, else the first existing candidate.
pub fn font_path() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("HOOPSIM_FONT") {
        return Some(PathBuf::from(p));
    }
    FONT_PATHS.iter().map(PathBuf::from).find(|p| p.exists())
}

/// Loads and registers the font once; an error names what to install.
pub(crate) fn ensure_font() -> Result<(), HoopError> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    let result = LOADED.get_or_init(|| {
        let path = font_path().ok_or_else(|| {
            "no TrueType font found for the plot text: install one (Debian: \
             apt-get install fonts-dejavu-core) or set HOOPSIM_FONT=/path/to/font.ttf"
                .to_string()
        })?;
        let bytes = std::fs::read(&path)
            .map_err(|e| format!("cannot read font {}: {e}", path.display()))?;
        // The font lives as long as the process (plotters keeps a 'static reference).
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font(FONT, FontStyle::Normal, bytes)
            .map_err(|_| format!("{} is not a usable TrueType font", path.display()))
    });
    result.clone().map_err(|msg| HoopError::Io {
        context: "plot".into(),
        source: std::io::Error::other(msg),
    })
}

pub(crate) fn draw_error<E: std::fmt::Display>(what: &Path) -> impl FnOnce(E) -> HoopError + '_ {
    move |e| HoopError::Io {
        context: format!("cannot draw {}", what.display()),
        source: std::io::Error::other(e.to_string()),
    }
}

/// Writes a text file (an SVG), naming it on failure.
pub(crate) fn write_file(path: &Path, text: &str) -> Result<(), HoopError> {
    std::fs::write(path, text).map_err(|source| HoopError::Io {
        context: format!("cannot write {}", path.display()),
        source,
    })
}

/// Axis range of values: min..max padded by 5% (a flat series gets a small band).
pub(crate) fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    // A flat series gets 5% of its value either side; a flat zero (a drive that never
    // pulled) gets -1..1 rather than a +-1e-12 axis of rounding-noise labels.
    let pad = if span > 0.0 {
        0.05 * span
    } else if lo == 0.0 {
        1.0
    } else {
        0.05 * lo.abs()
    };
    (lo - pad, hi + pad)
}

/// The time span of every finite point of the chart.
fn time_extent(chart: &Chart) -> (f64, f64) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let all = chart.panels.iter().flat_map(|p| {
        p.curves
            .iter()
            .flat_map(|c| &c.points)
            .chain(p.bands.iter().flat_map(|b| b.lower.iter().chain(&b.upper)))
    });
    for &(px, py) in all {
        if px.is_finite() && py.is_finite() {
            x = (x.0.min(px), x.1.max(px));
        }
    }
    x
}

/// The y extent of a panel's finite points within the time range `x`.
fn y_extent(panel: &Panel, x: (f64, f64)) -> (f64, f64) {
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    let all = panel.curves.iter().flat_map(|c| &c.points).chain(
        panel
            .bands
            .iter()
            .flat_map(|b| b.lower.iter().chain(&b.upper)),
    );
    for &(px, py) in all {
        if px.is_finite() && py.is_finite() && px >= x.0 && px <= x.1 {
            y = (y.0.min(py), y.1.max(py));
        }
    }
    y
}

/// The finite points of `points` within the time range `x`.
fn within(points: &[(f64, f64)], x: (f64, f64)) -> Vec<(f64, f64)> {
    points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite() && p.0 >= x.0 && p.0 <= x.1)
        .collect()
}

const WIDTH_PLOTS: u32 = 1080;
const LEGEND_FONT: u32 = 15;
const LEGEND_ROW: u32 = 20;

/// A legend entry: its sample (line, band or span) and its text.
enum Sample {
    Line(Pen),
    Fill(RGBColor, f64),
}

struct Entry {
    sample: Sample,
    text: String,
}

fn entries(chart: &Chart, panel: &Panel, first: bool) -> Vec<Entry> {
    let mut out = Vec::new();
    for b in &panel.bands {
        out.push(Entry {
            sample: Sample::Fill(b.colour, 0.25),
            text: b.label.clone(),
        });
    }
    for c in &panel.curves {
        out.push(Entry {
            sample: Sample::Line(c.pen),
            text: c.label.clone(),
        });
    }
    if first {
        if let Some(t) = chart.motor_start {
            out.push(Entry {
                sample: Sample::Line(MOTOR_PEN),
                text: format!("motor start ({} s)", short(t)),
            });
        }
        if let Some((a, b)) = chart.lock_window {
            out.push(Entry {
                sample: Sample::Fill(LOCK_GREY, LOCK_ALPHA),
                text: format!("lock window ({} to {} s)", short(a), short(b)),
            });
        }
        if chart
            .panels
            .iter()
            .any(|p| p.curves.iter().any(|c| !c.dots.is_empty()))
        {
            out.push(Entry {
                sample: Sample::Fill(BLACK, 1.0),
                text: "dot: the cell locks".into(),
            });
        }
    }
    out
}

/// Rows that fit a panel of `height` px, and the legend columns `n` entries need.
fn legend_columns(n: usize, height: u32) -> usize {
    let rows = ((height.saturating_sub(30)) / LEGEND_ROW).max(1) as usize;
    n.div_ceil(rows).max(1)
}

/// Legend column width [px] of the chart: the widest entry times the columns needed.
fn legend_width(chart: &Chart, panel_height: u32) -> (u32, u32) {
    let mut widest = 0usize;
    let mut cols = 1usize;
    for (i, p) in chart.panels.iter().enumerate() {
        let e = entries(chart, p, i == 0);
        widest = widest.max(e.iter().map(|e| e.text.chars().count()).max().unwrap_or(0));
        cols = cols.max(legend_columns(e.len(), panel_height));
    }
    // DejaVu Sans averages ~0.55 em per character: 8.5 px at 15 px.
    let col = (widest as f64 * 8.5) as u32 + 48;
    (col, col * cols as u32 + 10)
}

fn size(chart: &Chart) -> ((u32, u32), u32) {
    let panels = chart.panels.len().max(1) as u32;
    let height = 440 + 280 * panels;
    let panel_height = (height - 50) / panels;
    let (col, legend) = legend_width(chart, panel_height);
    ((WIDTH_PLOTS + legend, height), col)
}

/// The axis ranges of every panel: the chart's time window (or the data's span) and each
/// panel's padded y extent within it.
/// An axis range (from, to).
type Range = (f64, f64);

fn ranges(chart: &Chart) -> (Range, Vec<(Range, Range)>) {
    let (x0, x1) = chart.x_window.unwrap_or_else(|| time_extent(chart));
    let x = if x1 > x0 { (x0, x1) } else { padded(x0, x1) };
    let panels = chart
        .panels
        .iter()
        .map(|p| {
            let data = y_extent(p, x);
            (padded(data.0, data.1), data)
        })
        .collect();
    (x, panels)
}

/// Draws a time-history chart into PNG and/or SVG files.
pub(crate) fn time_history(
    chart: &Chart,
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Figure, HoopError> {
    let (x, panel_ranges) = ranges(chart);
    let (dims, col) = size(chart);
    let mut files = Vec::new();
    if opts.png {
        let path = dir.join(format!("{}.png", chart.name));
        let root = BitMapBackend::new(&path, dims).into_drawing_area();
        draw_chart(&root, chart, col).map_err(draw_error(&path))?;
        root.present().map_err(draw_error(&path))?;
        files.push(path.clone());
    }
    if opts.svg {
        let path = dir.join(format!("{}.svg", chart.name));
        write_file(&path, &time_history_svg(chart)?)?;
        files.push(path);
    }
    let panels = chart
        .panels
        .iter()
        .zip(panel_ranges)
        .map(|(p, (y_range, data_y))| PanelInfo {
            y_label: p.y_label.clone(),
            x_range: x,
            y_range,
            data_y,
            series: p
                .bands
                .iter()
                .map(|b| b.label.clone())
                .chain(p.curves.iter().map(|c| c.label.clone()))
                .collect(),
        })
        .collect();
    let mut markers = Vec::new();
    if let Some(t) = chart.motor_start {
        markers.push(("motor start".to_string(), t));
    }
    if let Some((a, b)) = chart.lock_window {
        markers.push(("first lock".to_string(), a));
        markers.push(("last lock".to_string(), b));
    }
    Ok(Figure {
        name: chart.name.clone(),
        title: chart.title.clone(),
        files,
        x_label: chart.x_label.clone(),
        panels,
        markers,
    })
}

/// A time-history chart as SVG text.
pub(crate) fn time_history_svg(chart: &Chart) -> Result<String, HoopError> {
    let (dims, col) = size(chart);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, dims).into_drawing_area();
        let what = Path::new(&chart.name);
        draw_chart(&root, chart, col).map_err(draw_error(what))?;
        root.present().map_err(draw_error(what))?;
    }
    Ok(svg)
}

const MOTOR_PEN: Pen = Pen {
    colour: RGBColor(0, 0, 0),
    dash: Dash::Dashed,
    width: 2,
    alpha: 0.8,
};
const LOCK_GREY: RGBColor = RGBColor(120, 120, 120);
const LOCK_ALPHA: f64 = 0.18;

/// A tick label: [`short`], and 0 for values within 1e-9 of the axis span of zero.
fn tick(v: f64, range: (f64, f64)) -> String {
    if v.abs() <= 1e-9 * (range.1 - range.0).abs() {
        "0".into()
    } else {
        short(v)
    }
}

fn style(pen: Pen) -> ShapeStyle {
    pen.colour.mix(pen.alpha).stroke_width(pen.width)
}

fn draw_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart,
    legend_col: u32,
) -> Result<(), String> {
    let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(s)?;
    let area = root
        .margin(6, 0, 0, 0)
        .titled(&chart.title, (FONT, 28))
        .map_err(s)?;
    let (plots, legends) = area.split_horizontally(WIDTH_PLOTS);
    let n = chart.panels.len().max(1);
    let plot_areas = plots.split_evenly((n, 1));
    let legend_areas = legends.split_evenly((n, 1));
    let (x, panel_ranges) = ranges(chart);
    for (i, (panel, (y, _))) in chart.panels.iter().zip(panel_ranges).enumerate() {
        let bottom = i + 1 == n;
        let mut ctx = ChartBuilder::on(&plot_areas[i])
            .margin(14)
            .x_label_area_size(if bottom { 56 } else { 30 })
            .y_label_area_size(110)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)
            .map_err(s)?;
        // A tick a rounding error away from zero (-5.6e-17) reads as 0.
        let fx = |v: &f64| tick(*v, x);
        let fy = |v: &f64| tick(*v, y);
        let mut mesh = ctx.configure_mesh();
        mesh.y_desc(&panel.y_label)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style((FONT, 17))
            .axis_desc_style((FONT, 19))
            .light_line_style(RGBColor(238, 238, 238));
        if bottom {
            mesh.x_desc(&chart.x_label);
        }
        mesh.draw().map_err(s)?;
        if let Some((a, b)) = chart.lock_window {
            let (a, b) = (a.max(x.0), b.min(x.1));
            if b >= a {
                // At least 2 px wide so that near-simultaneous locks still show.
                let min_w = 2.0 * (x.1 - x.0) / WIDTH_PLOTS as f64;
                let b = b.max(a + min_w);
                ctx.draw_series(std::iter::once(Rectangle::new(
                    [(a, y.0), (b, y.1)],
                    LOCK_GREY.mix(LOCK_ALPHA).filled(),
                )))
                .map_err(s)?;
            }
        }
        if let Some(t) = chart.motor_start.filter(|t| *t >= x.0 && *t <= x.1) {
            ctx.draw_series(DashedLineSeries::new(
                [(t, y.0), (t, y.1)],
                10,
                6,
                style(MOTOR_PEN),
            ))
            .map_err(s)?;
        }
        for b in &panel.bands {
            let mut outline = within(&b.upper, x);
            let mut lower = within(&b.lower, x);
            lower.reverse();
            outline.extend(lower);
            if outline.len() >= 3 {
                ctx.draw_series(std::iter::once(Polygon::new(
                    outline,
                    b.colour.mix(0.25).filled(),
                )))
                .map_err(s)?;
            }
        }
        for c in &panel.curves {
            let points = within(&c.points, x);
            let st = style(c.pen);
            match c.pen.dash {
                Dash::Solid => {
                    ctx.draw_series(LineSeries::new(points, st)).map_err(s)?;
                }
                Dash::Dashed => {
                    ctx.draw_series(DashedLineSeries::new(points, 9, 5, st))
                        .map_err(s)?;
                }
                Dash::Dotted => {
                    ctx.draw_series(DashedLineSeries::new(points, 2, 4, st))
                        .map_err(s)?;
                }
            }
            let dots: Vec<(f64, f64)> = c
                .dots
                .iter()
                .filter(|t| **t >= x.0 && **t <= x.1)
                .filter_map(|&t| super::series::value_at(&c.points, t).map(|v| (t, v)))
                .collect();
            ctx.draw_series(
                dots.iter()
                    .map(|&p| Circle::new(p, 5, c.pen.colour.filled())),
            )
            .map_err(s)?;
            ctx.draw_series(
                dots.iter()
                    .map(|&p| Circle::new(p, 5, BLACK.stroke_width(1))),
            )
            .map_err(s)?;
        }
        draw_legend(&legend_areas[i], &entries(chart, panel, i == 0), legend_col).map_err(s)?;
    }
    Ok(())
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    col_width: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (_, h) = area.dim_in_pixel();
    let rows = ((h.saturating_sub(30)) / LEGEND_ROW).max(1) as usize;
    for (k, e) in entries.iter().enumerate() {
        let (c, r) = (k / rows, k % rows);
        let x = (c as u32 * col_width + 8) as i32;
        let y = (r as u32 * LEGEND_ROW + 24) as i32;
        match e.sample {
            Sample::Line(pen) => {
                let st = style(pen);
                let (a, b) = ((x, y), (x + 30, y));
                match pen.dash {
                    Dash::Solid => area.draw(&PathElement::new(vec![a, b], st))?,
                    Dash::Dashed => {
                        area.draw(&PathElement::new(vec![a, (x + 11, y)], st))?;
                        area.draw(&PathElement::new(vec![(x + 18, y), b], st))?;
                    }
                    Dash::Dotted => {
                        for d in (0..30).step_by(6) {
                            area.draw(&PathElement::new(vec![(x + d, y), (x + d + 2, y)], st))?;
                        }
                    }
                }
            }
            Sample::Fill(colour, alpha) => {
                if alpha >= 1.0 {
                    area.draw(&Circle::new((x + 15, y), 5, colour.filled()))?;
                } else {
                    area.draw(&Rectangle::new(
                        [(x, y - 6), (x + 30, y + 6)],
                        colour.mix(alpha).filled(),
                    ))?;
                }
            }
        }
        area.draw(&Text::new(
            e.text.clone(),
            (x + 38, y - 8),
            (FONT, LEGEND_FONT).into_font().color(&BLACK),
        ))?;
    }
    Ok(())
}
