//! Recording and viewing: CSV export, plots, the Foxglove scene, crash safety of the
//! recorder on a real child process, and the run summary. The modules live in tests/record/.

#[allow(dead_code)] // each module uses its own subset
#[path = "record/common.rs"]
mod common;
#[path = "record/crash.rs"]
mod crash;
#[path = "record/export.rs"]
mod export;
#[path = "record/grid.rs"]
mod grid;
#[cfg(feature = "live")]
#[path = "record/live.rs"]
mod live;
#[path = "record/names.rs"]
mod names;
#[path = "record/plot.rs"]
mod plot;
#[path = "record/report.rs"]
mod report;
#[path = "record/scene.rs"]
mod scene;
#[path = "record/summary.rs"]
mod summary;
#[allow(dead_code)] // each test binary uses a subset
#[path = "support.rs"]
mod support;
