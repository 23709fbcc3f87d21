//! Drawing with plotters: the same chart code on the bitmap (PNG) and SVG backends.
//!
//! Text needs a TrueType font (plotters' `ab_glyph` feature, no system font library): the
//! first of `$HOOPSIM_FONT` and the usual DejaVu Sans / Liberation Sans / Arial paths is
//! loaded once and registered as "sans-serif". On Debian: `apt-get install fonts-dejavu-core`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Chart, Figure, PlotOptions, Snapshot};
use crate::error::HoopError;

const FONT: &str = "sans-serif";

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

fn draw_error<E: std::fmt::Display>(what: &Path) -> impl FnOnce(E) -> HoopError + '_ {
    move |e| HoopError::Io {
        context: format!("cannot draw {}", what.display()),
        source: std::io::Error::other(e.to_string()),
    }
}

/// Colour of series `i` of `n`: evenly spaced hues (one per cell).
fn colour(i: usize, n: usize) -> RGBColor {
    if n <= 1 {
        return RGBColor(31, 119, 180);
    }
    let (r, g, b) = HSLColor(i as f64 / n as f64 * 0.9, 0.8, 0.42)
        .to_backend_color()
        .rgb;
    RGBColor(r, g, b)
}

/// Axis range of values: min..max padded by 5% (a flat series gets a small band).
pub(crate) fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        (0.05 * lo.abs()).max(1e-12)
    };
    (lo - pad, hi + pad)
}

/// The data extent (x, y) of the finite points of all curves.
fn extent(chart: &Chart) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = x;
    for c in &chart.curves {
        for &(px, py) in &c.points {
            if px.is_finite() && py.is_finite() {
                x = (x.0.min(px), x.1.max(px));
                y = (y.0.min(py), y.1.max(py));
            }
        }
    }
    (x, y)
}

/// The legend corner holding the fewest data points.
fn legend_corner(chart: &Chart, x: (f64, f64), y: (f64, f64)) -> SeriesLabelPosition {
    let fx = |px: f64| (px - x.0) / (x.1 - x.0).max(1e-300);
    let fy = |py: f64| (py - y.0) / (y.1 - y.0).max(1e-300);
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, right, upper) in corners {
        let count = chart
            .curves
            .iter()
            .flat_map(|c| &c.points)
            .filter(|&&(px, py)| {
                let (a, b) = (fx(px), fy(py));
                (if right { a > 0.7 } else { a < 0.3 }) && (if upper { b > 0.5 } else { b < 0.5 })
            })
            .count();
        if count < best.0 {
            best = (count, pos);
        }
    }
    best.1
}

const SIZE: (u32, u32) = (1200, 720);

/// Draws a time-history chart into PNG and/or SVG files.
pub(crate) fn time_history(
    chart: &Chart,
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Figure, HoopError> {
    let ((x0, x1), data_y) = extent(chart);
    let x_range = if x1 > x0 { (x0, x1) } else { padded(x0, x1) };
    let y_range = padded(data_y.0, data_y.1);
    let mut files = Vec::new();
    if opts.png {
        let path = dir.join(format!("{}.png", chart.name));
        let root = BitMapBackend::new(&path, SIZE).into_drawing_area();
        draw_chart(&root, chart, x_range, y_range).map_err(draw_error(&path))?;
        root.present().map_err(draw_error(&path))?;
        files.push(path.clone());
    }
    if opts.svg {
        let path = dir.join(format!("{}.svg", chart.name));
        let root = SVGBackend::new(&path, SIZE).into_drawing_area();
        draw_chart(&root, chart, x_range, y_range).map_err(draw_error(&path))?;
        root.present().map_err(draw_error(&path))?;
        files.push(path.clone());
    }
    Ok(Figure {
        name: chart.name.clone(),
        title: chart.title.clone(),
        files,
        x_range,
        y_range,
        data_y,
    })
}

fn draw_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<(), String> {
    let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(s)?;
    let mut ctx = ChartBuilder::on(root)
        .caption(&chart.title, (FONT, 28))
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(100)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(s)?;
    ctx.configure_mesh()
        .x_desc(&chart.x_label)
        .y_desc(&chart.y_label)
        .label_style((FONT, 18))
        .axis_desc_style((FONT, 20))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(s)?;
    let n = chart.curves.len();
    for (i, c) in chart.curves.iter().enumerate() {
        let col = colour(i, n);
        let style = col.stroke_width(2);
        let points: Vec<(f64, f64)> = c
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let series = if c.dashed {
            ctx.draw_series(DashedLineSeries::new(points, 8, 5, style))
                .map_err(s)?
        } else {
            ctx.draw_series(LineSeries::new(points, style)).map_err(s)?
        };
        series
            .label(c.label.clone())
            .legend(move |(px, py)| PathElement::new(vec![(px, py), (px + 24, py)], style));
    }
    ctx.configure_series_labels()
        .position(legend_corner(chart, x, y))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 16))
        .draw()
        .map_err(s)?;
    Ok(())
}

/// Colour of net group `g` in the configuration drawings.
fn group_colour(g: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(80, 80, 80),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
    ];
    C[g % C.len()]
}

const PANEL: u32 = 420;

/// Draws the configuration snapshots: one column per time, top view (x-y) above side
/// view (x-z), common equal-aspect ranges so the unfolding reads across columns.
pub(crate) fn configurations(
    snaps: &[Snapshot],
    groups: &[String],
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Figure, HoopError> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut grow = |p: &[f64; 3]| {
        for k in 0..3 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    };
    for s in snaps {
        s.net.iter().flat_map(|e| &e.1).for_each(&mut grow);
        s.rods.iter().flatten().for_each(&mut grow);
        s.points.iter().for_each(&mut grow);
    }
    // One span for every axis keeps the aspect ratio true.
    let span = (0..3)
        .map(|k| hi[k] - lo[k])
        .filter(|s| s.is_finite())
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.08;
    let range = |k: usize| {
        let c = 0.5 * (lo[k] + hi[k]);
        if c.is_finite() {
            (c - 0.5 * span, c + 0.5 * span)
        } else {
            (-0.5, 0.5)
        }
    };
    let views = [
        (0usize, 1usize, "top view (x-y)"),
        (0, 2, "side view (x-z)"),
    ];
    let size = (PANEL * snaps.len() as u32, 2 * PANEL + 40);
    let name = "fig06_configurations";
    let title = "Configurations (cf. Fig. 6)";
    let mut files = Vec::new();
    if opts.png {
        let path = dir.join(format!("{name}.png"));
        let root = BitMapBackend::new(&path, size).into_drawing_area();
        draw_configurations(&root, snaps, groups, title, &views, &range)
            .map_err(draw_error(&path))?;
        root.present().map_err(draw_error(&path))?;
        files.push(path.clone());
    }
    if opts.svg {
        let path = dir.join(format!("{name}.svg"));
        let root = SVGBackend::new(&path, size).into_drawing_area();
        draw_configurations(&root, snaps, groups, title, &views, &range)
            .map_err(draw_error(&path))?;
        root.present().map_err(draw_error(&path))?;
        files.push(path.clone());
    }
    Ok(Figure {
        name: name.into(),
        title: title.into(),
        files,
        x_range: range(0),
        y_range: range(1),
        data_y: (lo[1], hi[1]),
    })
}

type View<'a> = (usize, usize, &'a str);

fn draw_configurations<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    snaps: &[Snapshot],
    groups: &[String],
    title: &str,
    views: &[View],
    range: &dyn Fn(usize) -> (f64, f64),
) -> Result<(), String> {
    let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(s)?;
    let root = root
        .margin(8, 0, 0, 0)
        .titled(title, (FONT, 26))
        .map_err(s)?;
    let panels = root.split_evenly((views.len(), snaps.len()));
    let axis = ["x [m]", "y [m]", "z [m]"];
    for (row, view) in views.iter().enumerate() {
        for (col, snap) in snaps.iter().enumerate() {
            let area = &panels[row * snaps.len() + col];
            let (a, b) = (range(view.0), range(view.1));
            let mut ctx = ChartBuilder::on(area)
                .caption(format!("t = {:.2} s, {}", snap.t, view.2), (FONT, 17))
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(48)
                .build_cartesian_2d(a.0..a.1, b.0..b.1)
                .map_err(s)?;
            ctx.configure_mesh()
                .x_desc(axis[view.0])
                .y_desc(axis[view.1])
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 14))
                .x_labels(5)
                .y_labels(5)
                .light_line_style(RGBColor(240, 240, 240))
                .draw()
                .map_err(s)?;
            let pick = |p: &[f64; 3]| (p[view.0], p[view.1]);
            let n_groups = snap.net.iter().map(|e| e.0 + 1).max().unwrap_or(0);
            for g in 0..n_groups {
                let style = group_colour(g).stroke_width(1);
                let series = ctx
                    .draw_series(
                        snap.net
                            .iter()
                            .filter(|e| e.0 == g)
                            .map(|e| PathElement::new(vec![pick(&e.1[0]), pick(&e.1[1])], style)),
                    )
                    .map_err(s)?;
                let label = groups.get(g).cloned().unwrap_or(format!("group {g}"));
                series
                    .label(label)
                    .legend(move |(px, py)| PathElement::new(vec![(px, py), (px + 16, py)], style));
            }
            let rod = BLACK.stroke_width(2);
            ctx.draw_series(
                snap.rods
                    .iter()
                    .map(|r| PathElement::new(vec![pick(&r[0]), pick(&r[1])], rod)),
            )
            .map_err(s)?;
            ctx.draw_series(
                snap.points
                    .iter()
                    .map(|p| Circle::new(pick(p), 2, group_colour(0).filled())),
            )
            .map_err(s)?;
            if row == 0 && col == 0 && !snap.net.is_empty() {
                ctx.configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font((FONT, 12))
                    .draw()
                    .map_err(s)?;
            }
        }
    }
    Ok(())
}
