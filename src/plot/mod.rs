//! `hoopsim plot RUN.mcap --out DIR`: the paper's figures, and the figures that show what
//! the paper's hide, as PNG and SVG files (and as SVG text for `hoopsim report`).
//!
//! From a recording (finished, or killed: it reads up to the last flush), in the manner
//! of Jiang & Bai (2020):
//!
//! | file | content | paper |
//! | --- | --- | --- |
//! | `fig06_configurations` | net (and truss rods, from `/scene`) at chosen times, top and side view | Fig. 6 |
//! | `fig07_diagonal` | diagonal length of every cell vs time (`/truss/diagonal`) | Fig. 7 |
//! | `fig08_theta` | cell angle theta of every cell vs time (`/truss/theta`) | Fig. 8 |
//! | `fig08a_theta_asynchrony` | theta_k minus the ring mean [mrad]: the asynchrony itself | - |
//! | `fig08b_lock_window` | theta and theta minus the ring mean, zoomed on the locks | - |
//! | `fig09_tie_tension` | tie tension: mean with its moving average; min-max band | Fig. 9 |
//! | `fig10_net_tension` | front and rear net tension: the same | Fig. 10 |
//! | `fig12_probe_outer`, `fig13_probe_inner` | velocity of the outer / inner probe node | Figs. 12-13 |
//! | `ring` | ring diameter; theta spread (max - min) [mrad] | - |
//! | `drive` | motor force and drive-cable tension per diagonal; attenuation per pulley | - |
//! | `energy` | stored energies and works; the balance residual on its own axis | - |
//! | `tension_<group>` | any other group (plain cable scenarios too): as fig09 | - |
//! | `probe_<name>` | velocity of any other probe | - |
//!
//! On antenna figures a dashed vertical line marks the motor start and a grey span the
//! lock window (first to last lock); per-cell figures put a dot on each cell's curve where
//! it locked. Series are named in plain words with units (the schema's descriptions);
//! cells 1-12 are twelve distinct colours, 13-24 the same colours dashed. A recording
//! without `/truss` topics (a plain cable scenario) gets what exists: energy, tensions,
//! probes and configurations. Every figure reports its panels' axis ranges ([`Figure`]),
//! so a test can check that they span the recorded data.

mod charts;
mod configurations;
pub(crate) mod draw;
pub(crate) mod series;

use std::path::{Path, PathBuf};

use plotters::style::RGBColor;

use crate::error::HoopError;
use crate::record::read::{ReadError, Recording};

pub use draw::font_path;

/// Options of `hoopsim plot`.
#[derive(Clone, Debug, Default)]
pub struct PlotOptions {
    /// Times of the configuration drawings [s]; empty: four evenly spaced snapshots.
    pub times: Vec<f64>,
    /// Write PNG files.
    pub png: bool,
    /// Write SVG files.
    pub svg: bool,
}

/// Axis ranges of one panel of a [`Figure`].
#[derive(Clone, Debug, PartialEq)]
pub struct PanelInfo {
    /// Y axis label with its unit, e.g. "theta [rad]".
    pub y_label: String,
    /// X axis range.
    pub x_range: (f64, f64),
    /// Y axis range.
    pub y_range: (f64, f64),
    /// Smallest and largest plotted y value (NaN-free) within the x range.
    pub data_y: (f64, f64),
    /// The series' legend names, in drawing order.
    pub series: Vec<String>,
}

/// One figure written by [`plot_recording`].
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem, e.g. "fig08_theta".
    pub name: String,
    /// Title drawn on it.
    pub title: String,
    /// Files written (PNG and/or SVG).
    pub files: Vec<PathBuf>,
    /// X axis label with its unit, e.g. "time [s]".
    pub x_label: String,
    /// Every panel, top to bottom.
    pub panels: Vec<PanelInfo>,
    /// Vertical markers (name, time [s]): "motor start", "first lock", "last lock".
    pub markers: Vec<(String, f64)>,
}

impl Figure {
    /// The axis ranges in words, for `hoopsim plot`'s listing:
    /// `time 0 to 7.003 s; theta 0.04909 to 1.571 rad`.
    pub fn ranges_text(&self) -> String {
        let mut parts = Vec::new();
        if let Some(p) = self.panels.first() {
            parts.push(range_words(&self.x_label, p.x_range));
        }
        for p in &self.panels {
            parts.push(range_words(&p.y_label, p.data_y));
        }
        parts.join("; ")
    }
}

/// "theta [rad]" and (a, b) give "theta a to b rad".
fn range_words(label: &str, (a, b): (f64, f64)) -> String {
    let (name, unit) = match label.rsplit_once(" [") {
        Some((n, u)) => (n, u.trim_end_matches(']')),
        None => (label, ""),
    };
    let unit = if unit.is_empty() || unit == "-" {
        String::new()
    } else {
        format!(" {unit}")
    };
    format!("{name} {} to {}{unit}", short(a), short(b))
}

/// `x` to four significant digits, plain for moderate magnitudes, scientific otherwise.
pub fn short(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.3e}")
    }
}

/// Line pattern of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Dash {
    Solid,
    Dashed,
    Dotted,
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pen {
    pub colour: RGBColor,
    pub dash: Dash,
    pub width: u32,
    /// Opacity: 1 for a plain series, less for a noisy raw series behind its average.
    pub alpha: f64,
}

impl Pen {
    pub fn solid(colour: RGBColor) -> Pen {
        Pen {
            colour,
            dash: Dash::Solid,
            width: 2,
            alpha: 1.0,
        }
    }
}

/// One curve of a time-history panel.
#[derive(Clone, Debug)]
pub(crate) struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub pen: Pen,
    /// Lock dots drawn on this curve (times [s]).
    pub dots: Vec<f64>,
}

/// A filled min-max band.
#[derive(Clone, Debug)]
pub(crate) struct Band {
    pub label: String,
    pub lower: Vec<(f64, f64)>,
    pub upper: Vec<(f64, f64)>,
    pub colour: RGBColor,
}

/// One panel (a y axis) of a chart; the panels of a chart share the time axis.
#[derive(Clone, Debug)]
pub(crate) struct Panel {
    pub y_label: String,
    pub curves: Vec<Curve>,
    pub bands: Vec<Band>,
}

/// A time-history chart before drawing.
#[derive(Clone, Debug)]
pub(crate) struct Chart {
    pub name: String,
    pub title: String,
    pub x_label: String,
    pub panels: Vec<Panel>,
    /// Time window shown (None: the recorded span).
    pub x_window: Option<(f64, f64)>,
    /// Motor start [s], drawn as a dashed vertical line.
    pub motor_start: Option<f64>,
    /// First and last lock [s], drawn as a grey span.
    pub lock_window: Option<(f64, f64)>,
}

impl Chart {
    fn is_empty(&self) -> bool {
        self.panels
            .iter()
            .all(|p| p.curves.iter().all(|c| c.points.is_empty()) && p.bands.is_empty())
    }
}

/// Writes the figures of the recording `mcap` into `dir` (created if needed), the paper's
/// figures first by number, then the others by name.
pub fn plot_recording(
    mcap: &Path,
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Vec<Figure>, HoopError> {
    let rec = Recording::open(mcap).map_err(ReadError::into_hoop)?;
    std::fs::create_dir_all(dir).map_err(|source| HoopError::Io {
        context: format!("cannot create {}", dir.display()),
        source,
    })?;
    draw::ensure_font()?;
    let mut figures = Vec::new();
    for chart in charts::charts(&rec) {
        if !chart.is_empty() {
            figures.push(draw::time_history(&chart, dir, opts)?);
        }
    }
    let snapshots = configurations::snapshots(&rec, &opts.times);
    if !snapshots.is_empty() {
        figures.push(configurations::draw(
            &snapshots,
            &configurations::group_names(&rec),
            dir,
            opts,
        )?);
    }
    figures.sort_by(|a, b| figure_order(&a.name).cmp(&figure_order(&b.name)));
    Ok(figures)
}

/// Every figure of a recording as SVG text (name, title, SVG), in listing order: what
/// `hoopsim report` inlines. The configurations use the default snapshot times.
pub fn figures_svg(rec: &Recording) -> Result<Vec<(String, String, String)>, HoopError> {
    draw::ensure_font()?;
    let mut out = Vec::new();
    for chart in charts::charts(rec) {
        if !chart.is_empty() {
            let svg = draw::time_history_svg(&chart)?;
            out.push((chart.name.clone(), chart.title.clone(), svg));
        }
    }
    let snapshots = configurations::snapshots(rec, &[]);
    if !snapshots.is_empty() {
        let groups = configurations::group_names(rec);
        let (name, title, svg) = configurations::draw_svg(&snapshots, &groups)?;
        out.push((name, title, svg));
    }
    out.sort_by(|a, b| figure_order(&a.0).cmp(&figure_order(&b.0)));
    Ok(out)
}

/// The listing order: the paper's figures (`figNN...`) by number, then the others by name.
fn figure_order(name: &str) -> (bool, &str) {
    (!name.starts_with("fig"), name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers_read_plainly() {
        assert_eq!(short(0.0), "0");
        assert_eq!(short(7.003014), "7.003");
        assert_eq!(short(1.2345678), "1.235");
        assert_eq!(short(-0.0272), "-0.0272");
        assert_eq!(short(160.0), "160");
        assert_eq!(short(12345.6), "12346");
        assert_eq!(short(2.5e-5), "2.500e-5");
        assert_eq!(short(3.2e7), "3.200e7");
    }

    #[test]
    fn range_words_put_the_unit_last() {
        assert_eq!(
            range_words("theta [rad]", (0.0, 1.2346)),
            "theta 0 to 1.235 rad"
        );
        assert_eq!(
            range_words("attenuation [-]", (0.9, 1.0)),
            "attenuation 0.9 to 1"
        );
        assert_eq!(range_words("count", (1.0, 2.0)), "count 1 to 2");
    }
}
