//! `hoopsim bench`: element-steps per second on straight cables, CPU or GPU.
//!
//! A benchmark, not a test: each case runs a pretensioned straight cable, pinned at both
//! ends and plucked, for at least `--seconds` of wall time after a warm-up, and reports
//! element-steps per second. Cases run one after another in one process, so ratios
//! between them are measured side by side. With `--backend gpu` every size runs on the
//! GPU and then on the CPU (f32, lumped, all cores) in the same process, and the GPU's
//! wall time is split into command recording, `finish` (wgpu validation) and execution
//! (submit to read-back: wgpu's translation into driver commands, the driver's launches
//! and the kernels), with the fixed cost of a substep measured on a 16-element cable
//! (dispatch and launch overhead, no real work).

use crate::error::HoopError;
use crate::solver::run::{Overrides, Prepared};
use std::time::Instant;

/// Backends `hoopsim bench` can measure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchBackend {
    /// The CPU backend (every precision and thread count asked for).
    Cpu,
    /// The GPU backend, each size compared with the CPU (f32, lumped, all cores).
    Gpu,
}

/// Options of `hoopsim bench`.
#[derive(clap::Args, Clone, Debug)]
pub struct BenchArgs {
    /// Backend to measure.
    #[arg(long, value_enum, default_value_t = BenchBackend::Cpu)]
    pub backend: BenchBackend,
    /// Element counts of the straight cables (default 64,1024,16384 on the CPU and
    /// 1650,26400,422400 on the GPU).
    #[arg(long, value_delimiter = ',')]
    pub elements: Vec<usize>,
    /// Thread counts to measure.
    #[arg(long, value_delimiter = ',', default_values_t = vec![1usize, 2])]
    pub threads: Vec<usize>,
    /// Precisions to measure (f64, f32).
    #[arg(long, value_delimiter = ',', default_values_t = vec!["f64".to_string(), "f32".to_string()])]
    pub precision: Vec<String>,
    /// Bending settings to measure (on, off).
    #[arg(long, value_delimiter = ',', default_values_t = vec!["on".to_string(), "off".to_string()])]
    pub bending: Vec<String>,
    /// Mass option (consistent or lumped; default consistent on the CPU, lumped with
    /// `--backend gpu`).
    #[arg(long)]
    pub mass: Option<String>,
    /// Minimum wall time per repetition [s].
    #[arg(long, default_value_t = 0.3)]
    pub seconds: f64,
    /// Repetitions per case; the best is reported (the least disturbed by other load).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Run exactly this many substeps per repetition instead of timing by `--seconds`
    /// (for instruction counting under callgrind).
    #[arg(long)]
    pub steps: Option<u64>,
}

/// Scenario text of a plucked straight cable with `n` elements.
pub fn straight_cable_scenario(
    n: usize,
    bending: bool,
    precision: &str,
    mass: &str,
    threads: usize,
) -> String {
    // The bench advances the backend for its own substep count; `duration` only has to
    // pass preparation's substep limit (1e10), which 1 ms does at any bench size.
    format!(
        r#"
[simulation]
duration = 1e-3
precision = "{precision}"
mass = "{mass}"
threads = {threads}

[output]
positions_interval = 0

[[material]]
name = "cable"
EA = 1.0e4
EI = 1.0e-2
rhoA = 0.02
damping_axial = 1e-4

[[group]]
name = "line"
material = "cable"
bending = {bending}

[[cable]]
name = "c"
group = "line"
points = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]
elements = {n}
pretension = 10.0

[[perturbation]]
cable = "c"
mode = 1
amplitude = [0.0, 0.0, 0.01]

[[pin]]
cable = "c"
at = 0.0

[[pin]]
cable = "c"
at = 1.0
"#
    )
}

/// One measured case.
#[derive(Clone, Debug)]
pub struct BenchResult {
    /// Elements.
    pub elements: usize,
    /// Threads.
    pub threads: usize,
    /// "f64" or "f32".
    pub precision: String,
    /// Bending on.
    pub bending: bool,
    /// Substeps timed.
    pub steps: u64,
    /// Wall seconds timed.
    pub wall: f64,
}

impl BenchResult {
    /// Element-steps per second.
    pub fn rate(&self) -> f64 {
        self.elements as f64 * self.steps as f64 / self.wall
    }
}

/// Measures one case: the best of `args.repeat` repetitions.
pub fn bench_case(
    n: usize,
    bending: bool,
    precision: &str,
    threads: usize,
    args: &BenchArgs,
) -> Result<BenchResult, HoopError> {
    let mass = args.mass.as_deref().unwrap_or("consistent");
    let text = straight_cable_scenario(n, bending, precision, mass, threads);
    let prep = Prepared::from_text(&text, &Overrides::default())?;
    let mut backend = prep.cpu_backend()?;
    let diverged = |d: crate::solver::Divergence| HoopError::Backend(d.reason);
    let warm = (200_000 / n.max(1)).max(10) as u64;
    backend.advance(warm).map_err(diverged)?;
    let batch = (2_000_000 / n.max(1)).clamp(10, 100_000) as u64;
    let mut best: Option<(u64, f64)> = None;
    for _ in 0..args.repeat.max(1) {
        let (steps, wall) = timed_repetition(backend.as_mut(), args, batch)?;
        if best.is_none_or(|(s, w)| steps as f64 / wall > s as f64 / w) {
            best = Some((steps, wall));
        }
    }
    let (steps, wall) = best.expect("at least one repetition");
    Ok(BenchResult {
        elements: n,
        threads,
        precision: precision.to_string(),
        bending,
        steps,
        wall,
    })
}

/// One timed repetition: `args.steps` substeps if given, else batches of `batch` until
/// `args.seconds` have passed. Returns (substeps, wall seconds).
fn timed_repetition(
    backend: &mut dyn crate::solver::NetBackend,
    args: &BenchArgs,
    batch: u64,
) -> Result<(u64, f64), HoopError> {
    let diverged = |d: crate::solver::Divergence| HoopError::Backend(d.reason);
    let start = Instant::now();
    let mut steps = 0u64;
    match args.steps {
        Some(k) => {
            backend.advance(k).map_err(diverged)?;
            steps = k;
        }
        None => {
            while start.elapsed().as_secs_f64() < args.seconds {
                backend.advance(batch).map_err(diverged)?;
                steps += batch;
            }
        }
    }
    Ok((steps, start.elapsed().as_secs_f64()))
}

#[cfg(feature = "gpu")]
/// One measured GPU case.
pub struct GpuCase {
    /// Substeps and wall time of the best repetition.
    pub result: BenchResult,
    /// Where that repetition's wall time went.
    pub timing: crate::gpu::backend::GpuTiming,
    /// The adapter and the integration path.
    pub adapter: String,
    /// Dispatches recorded per substep.
    pub dispatches: f64,
    /// Process CPU time of that repetition [s], every thread (on a software adapter the
    /// kernels' own work; less disturbed by other load than the wall time).
    pub cpu: f64,
}

#[cfg(feature = "gpu")]
/// Measures the GPU backend on one case, integrating on `path`: the best of
/// `args.repeat` repetitions, with the timing split of that repetition, the adapter and
/// path, and the dispatches recorded per substep in it.
pub fn bench_gpu_case(
    n: usize,
    bending: bool,
    args: &BenchArgs,
    path: crate::gpu::GpuPath,
) -> Result<GpuCase, HoopError> {
    use crate::solver::NetBackend;
    let mass = args.mass.as_deref().unwrap_or("lumped");
    let text = straight_cable_scenario(n, bending, "f32", mass, 0);
    let prep = Prepared::from_text(&text, &Overrides::default())?;
    let ctx = crate::gpu::GpuContext::new()?;
    let mut backend = crate::gpu::GpuBackend::with_path(ctx, &prep.model, prep.dt, path)?;
    let diverged = |d: crate::solver::Divergence| HoopError::Backend(d.reason);
    let warm = (200_000 / n.max(1)).max(10) as u64;
    backend.advance(warm).map_err(diverged)?;
    let batch = (2_000_000 / n.max(1)).clamp(10, 4096) as u64;
    let mut best: Option<(u64, f64, crate::gpu::backend::GpuTiming, f64)> = None;
    for _ in 0..args.repeat.max(1) {
        backend.reset_timing();
        let cpu0 = crate::fuzz::process_cpu_seconds();
        let (steps, wall) = timed_repetition(&mut backend, args, batch)?;
        let cpu = crate::fuzz::process_cpu_seconds() - cpu0;
        if best.is_none_or(|(s, w, _, _)| steps as f64 / wall > s as f64 / w) {
            best = Some((steps, wall, backend.timing(), cpu));
        }
    }
    let (steps, wall, timing, cpu) = best.expect("at least one repetition");
    let dispatches = dispatches_per_substep(
        &timing,
        backend.persistent(),
        backend.dispatches_per_substep(),
    );
    Ok(GpuCase {
        result: BenchResult {
            elements: n,
            threads: 0,
            precision: "f32".into(),
            bending,
            steps,
            wall,
        },
        timing,
        adapter: format!("{}; {}", backend.adapter(), backend.path_description()),
        dispatches,
        cpu,
    })
}

#[cfg(feature = "gpu")]
/// Dispatches per substep measured by a timing: each submission records its substeps'
/// dispatches (`per_substep` each; on the persistent path one per
/// `PERSISTENT_SUBSTEPS` substeps) and the two reductions.
fn dispatches_per_substep(
    t: &crate::gpu::backend::GpuTiming,
    persistent: bool,
    per_substep: usize,
) -> f64 {
    let substeps = t.substeps.max(1);
    let reductions = 2.0 * t.submissions as f64 / substeps as f64;
    if persistent {
        // The bench's submissions all have the same length.
        let per = substeps.div_ceil(t.submissions.max(1));
        let loops = per.div_ceil(crate::gpu::layout::PERSISTENT_SUBSTEPS as u64);
        reductions + (loops * t.submissions) as f64 / substeps as f64
    } else {
        per_substep as f64 + reductions
    }
}

#[cfg(feature = "gpu")]
/// GPU against CPU (f32, the same mass option, all cores), size by size, and where the
/// GPU's time goes.
fn run_gpu_bench(args: &BenchArgs) -> Result<Vec<BenchResult>, HoopError> {
    let sizes = if args.elements.is_empty() {
        vec![1650, 26_400, 422_400]
    } else {
        args.elements.clone()
    };
    let mut cpu_args = args.clone();
    cpu_args.mass = Some(args.mass.clone().unwrap_or_else(|| "lumped".into()));
    println!(
        "mass: {} (GPU and CPU alike)",
        cpu_args.mass.as_deref().unwrap_or("lumped")
    );
    use crate::gpu::GpuPath;
    use crate::gpu::persistent::MAX_ELEMENTS;
    // Both paths side by side: the fixed cost of a substep on each (16 elements: the work
    // is negligible), then every size on the multi-dispatch path and, up to 4x the
    // automatic limit, on the persistent one.
    let paths = [
        ("dispatch", GpuPath::Dispatch),
        ("persist", GpuPath::Persistent),
    ];
    let mut floors = [0.0f64; 2];
    for (i, (name, path)) in paths.iter().enumerate() {
        let f = bench_gpu_case(16, true, args, *path)?;
        let (floor_t, steps) = (&f.timing, f.result.steps as f64);
        floors[i] = f.result.wall / steps * 1e6;
        if i == 0 {
            println!(
                "GPU adapter: {}",
                f.adapter.split("; ").next().unwrap_or("")
            );
        }
        println!(
            "fixed cost of one substep, {name} path (16 elements, no real work): {:.1} us (encode {:.1} us, finish {:.1} us, execute {:.1} us; process CPU {:.1} us; {:.3} dispatches per substep)",
            floors[i],
            floor_t.encode / floor_t.substeps as f64 * 1e6,
            floor_t.finish / floor_t.substeps as f64 * 1e6,
            floor_t.execute / floor_t.substeps as f64 * 1e6,
            f.cpu / steps * 1e6,
            f.dispatches
        );
    }
    println!(
        "{:>8} {:>7} {:>8} {:>9} {:>14} {:>14} {:>9} {:>10} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "elements",
        "bending",
        "path",
        "disp/st",
        "GPU el-st/s",
        "CPU el-st/s",
        "GPU/CPU",
        "GPU us/st",
        "encode us",
        "finish us",
        "exec us",
        "cpu us/st",
        "kernel us*"
    );
    let mut all = Vec::new();
    for &n in &sizes {
        for b in &args.bending {
            let bending = b == "on";
            let c = bench_case(n, bending, "f32", 0, &cpu_args)?;
            for (i, (name, path)) in paths.iter().enumerate() {
                if *path == GpuPath::Persistent && n > 4 * MAX_ELEMENTS {
                    continue;
                }
                let case = bench_gpu_case(n, bending, args, *path)?;
                let (g, t) = (case.result, case.timing);
                let us = g.wall / g.steps as f64 * 1e6;
                println!(
                    "{:>8} {:>7} {:>8} {:>9.3} {:>14.4e} {:>14.4e} {:>9.3} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>12.1}",
                    n,
                    b,
                    name,
                    case.dispatches,
                    g.rate(),
                    c.rate(),
                    g.rate() / c.rate(),
                    us,
                    t.encode / t.substeps as f64 * 1e6,
                    t.finish / t.substeps as f64 * 1e6,
                    t.execute / t.substeps as f64 * 1e6,
                    case.cpu / g.steps as f64 * 1e6,
                    (us - floors[i]).max(0.0)
                );
                all.push(g);
            }
            all.push(c);
        }
    }
    println!(
        "* kernel us = GPU us/step minus the fixed cost of a substep on the same path: the part that scales with the net; cpu us/st: process CPU time (host and, on a software adapter, the kernels) per substep"
    );
    println!(
        "persist: one workgroup runs a submission's substeps in one dispatch (chosen automatically up to {MAX_ELEMENTS} elements with lumped mass; {} on a software adapter)",
        crate::gpu::persistent::MAX_ELEMENTS_SOFTWARE
    );
    Ok(all)
}

/// Runs every requested case and prints a table.
pub fn run_bench(args: &BenchArgs) -> Result<Vec<BenchResult>, HoopError> {
    if args.backend == BenchBackend::Gpu {
        #[cfg(feature = "gpu")]
        return run_gpu_bench(args);
        #[cfg(not(feature = "gpu"))]
        return Err(HoopError::GpuNotBuilt("bench --backend gpu"));
    }
    let mut args = args.clone();
    if args.elements.is_empty() {
        args.elements = vec![64, 1024, 16384];
    }
    let args = &args;
    let load_before = load_average();
    println!(
        "{:>8} {:>8} {:>5} {:>8} {:>14} {:>12} {:>10}",
        "elements", "bending", "prec", "threads", "elem-steps/s", "us/step", "vs 1 thr"
    );
    let mut all: Vec<BenchResult> = Vec::new();
    for &n in &args.elements {
        for b in &args.bending {
            let bending = b == "on";
            for p in &args.precision {
                for &t in &args.threads {
                    let r = bench_case(n, bending, p, t, args)?;
                    let speedup = speedup_over_one_thread(&all, &r)
                        .map_or_else(|| "-".to_string(), |x| format!("{x:.2}x"));
                    println!(
                        "{:>8} {:>8} {:>5} {:>8} {:>14.4e} {:>12.3} {:>10}",
                        n,
                        b,
                        p,
                        t,
                        r.rate(),
                        r.wall / r.steps as f64 * 1e6,
                        speedup
                    );
                    all.push(r);
                }
            }
        }
    }
    for line in target_lines(&all) {
        println!("{line}");
    }
    let fmt = |l: Option<f64>| l.map_or_else(|| "unknown".to_string(), |l| format!("{l:.2}"));
    println!(
        "load average {} before, {} after (cores: {}); ratios mean little on a loaded machine",
        fmt(load_before),
        fmt(load_average()),
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    Ok(all)
}

/// The 1-minute load average from /proc/loadavg (None where it cannot be read): printed
/// beside the table because the thread ratios are only meaningful on an idle machine.
fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
}

/// `r`'s rate over the 1-thread rate of the same case already measured, if any.
fn speedup_over_one_thread(done: &[BenchResult], r: &BenchResult) -> Option<f64> {
    if r.threads == 1 {
        return None;
    }
    done.iter()
        .find(|o| {
            o.threads == 1
                && o.elements == r.elements
                && o.bending == r.bending
                && o.precision == r.precision
        })
        .map(|o| r.rate() / o.rate())
}

/// The CPU targets of issue 10 item 3 (f64, bending on): 2 threads >= 1.8x one thread at
/// 16 384 elements and >= 1.5x at 2048, and >= 2e7 element-steps/s at 1024 elements.
/// One line per target the measured cases cover, saying met or not and by what figure.
pub fn target_lines(all: &[BenchResult]) -> Vec<String> {
    let case = |n: usize, t: usize| {
        all.iter()
            .find(|r| r.elements == n && r.threads == t && r.bending && r.precision == "f64")
    };
    let verdict = |ok: bool| if ok { "met" } else { "NOT met" };
    let mut lines = Vec::new();
    for (n, want) in [(2048usize, 1.5f64), (16384, 1.8)] {
        if let (Some(one), Some(two)) = (case(n, 1), case(n, 2)) {
            let got = two.rate() / one.rate();
            lines.push(format!(
                "target: f64 bending, 2 threads >= {want}x one thread at {n} elements: {got:.2}x, {}",
                verdict(got >= want)
            ));
        }
    }
    let best_1024 = all
        .iter()
        .filter(|r| r.elements == 1024 && r.bending && r.precision == "f64")
        .max_by(|a, b| a.rate().total_cmp(&b.rate()));
    if let Some(r) = best_1024 {
        lines.push(format!(
            "target: f64 bending, >= 2e7 element-steps/s at 1024 elements: {:.3e} ({} thread{}), {}",
            r.rate(),
            r.threads,
            if r.threads == 1 { "" } else { "s" },
            verdict(r.rate() >= 2e7)
        ));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(elements: usize, threads: usize, per_second: f64) -> BenchResult {
        // wall = elements * steps / rate, so rate() returns `per_second` exactly enough.
        BenchResult {
            elements,
            threads,
            precision: "f64".into(),
            bending: true,
            steps: 1000,
            wall: elements as f64 * 1000.0 / per_second,
        }
    }

    #[test]
    fn targets_report_met_and_not_met_from_the_measured_ratios() {
        let all = vec![
            result(1024, 1, 1.4e7),
            result(1024, 2, 2.4e7),
            result(2048, 1, 1.3e7),
            result(2048, 2, 1.8e7),
            result(16384, 1, 1.2e7),
            result(16384, 2, 2.4e7),
        ];
        let lines = target_lines(&all);
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert!(
            lines[0].contains("2048") && lines[0].contains("1.38x, NOT met"),
            "{}",
            lines[0]
        );
        assert!(
            lines[1].contains("16384") && lines[1].contains("2.00x, met"),
            "{}",
            lines[1]
        );
        assert!(
            lines[2].contains("2.400e7 (2 threads), met"),
            "{}",
            lines[2]
        );
        assert_eq!(
            speedup_over_one_thread(&all[..1], &all[1]).map(|x| (x * 1e6).round()),
            Some((2.4 / 1.4 * 1e6f64).round())
        );
        assert!(speedup_over_one_thread(&all, &all[0]).is_none());
    }

    #[test]
    fn targets_absent_when_their_cases_were_not_measured() {
        assert!(target_lines(&[result(64, 1, 1e7), result(64, 2, 1.5e7)]).is_empty());
    }
}
