//! hoopsim command line: a thin client of the library.

use clap::{Parser, Subcommand};
use hoopsim::error::{EXIT_DIVERGED, EXIT_OK, HoopError};
use hoopsim::scenario::ScenarioError;
use hoopsim::solver::run::{Outcome, Overrides, Prepared, RunOptions, execute_with};
use hoopsim::solver::select::BackendChoice;
use hoopsim::state::SimState;
use std::path::{Path, PathBuf};

/// Writes to stdout without panicking: `hoopsim check s.toml | head -1` (EPIPE) ends
/// quietly with 141 (128 + SIGPIPE, as a shell tool killed by the pipe), a full or closed
/// stdout with a message and exit 1, never a panic with 101.
fn emit(args: std::fmt::Arguments) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_fmt(args).and_then(|_| o.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("error: cannot write to stdout: {e}");
        std::process::exit(hoopsim::error::EXIT_FAILURE);
    }
}

macro_rules! out {
    ($($t:tt)*) => { emit(format_args!($($t)*)) };
}
macro_rules! outln {
    ($($t:tt)*) => { emit(format_args!("{}\n", format_args!($($t)*))) };
}

/// Deployment dynamics of hoop-truss mesh reflector antennas (ANCF cable net).
#[derive(Parser)]
#[command(name = "hoopsim", version = hoopsim::version::describe(), about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario and record it to MCAP.
    Run {
        /// Scenario file (TOML); omitted: the paper's antenna, scenarios/jiang2020.toml as
        /// built into the binary (found wherever hoopsim is started).
        scenario: Option<PathBuf>,
        /// Recording path (default: out/<scenario name>.mcap).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Stop at this simulated time [s] instead of simulation.duration.
        #[arg(long)]
        until: Option<f64>,
        /// Time step [s] instead of the scenario's (refused above the stable bound).
        #[arg(long)]
        dt: Option<f64>,
        /// Accept a dt above the stable bound.
        #[arg(long)]
        force_dt: bool,
        /// Net backend: auto takes the GPU when a hardware adapter exists and the model is
        /// supported, else the CPU, and says so on one line.
        #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
        backend: BackendChoice,
        /// Worker threads (0 = auto: all cores for large nets, one for small) instead of simulation.threads.
        #[arg(long)]
        threads: Option<usize>,
        /// Do not record.
        #[arg(long)]
        no_record: bool,
        /// Start from a state file (from `hoopsim fold` or a checkpoint).
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Write a checkpoint state file at every recording flush and at the end.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Always fold anew instead of reusing out/<scenario name>.fold.state.
        #[arg(long)]
        no_fold_cache: bool,
        /// Interval of the 3D scene updates on /scene [s] instead of output.scene_interval
        /// (0 disables the scene).
        #[arg(long)]
        scene_interval: Option<f64>,
        /// Override a scenario value, validated like the file: --set table.key=value
        /// (repeatable; `name[i]` picks an array entry, e.g. material[0].EA=2e3).
        #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
        set: Vec<hoopsim::scenario::SetOverride>,
        /// Print the outcome metrics as one JSON object on stdout (the human summary then
        /// goes to stderr).
        #[arg(long)]
        json: bool,
        /// Serve the run live over the Foxglove WebSocket protocol at ADDR (HOST:PORT,
        /// default 127.0.0.1:8765; port 0 picks a free one): in Foxglove, Open connection ->
        /// Foxglove WebSocket -> ws://ADDR. The recording's topics and schemas; a slow client
        /// drops messages, the run never waits for it.
        #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = hoopsim::record::live::DEFAULT_LIVE_ADDR)]
        live: Option<String>,
    },
    /// Fold an antenna scenario from its deployed design state and save the initial state.
    Fold {
        /// Scenario file (TOML) with a [truss]; omitted: the built-in jiang2020.
        scenario: Option<PathBuf>,
        /// State file to write (default: out/<scenario name>.fold.state, the fold cache
        /// that `run` reuses).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scenario value, validated like the file: --set table.key=value
        /// (repeatable; `name[i]` picks an array entry, e.g. material[0].EA=2e3).
        #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
        set: Vec<hoopsim::scenario::SetOverride>,
    },
    /// Validate a scenario and print counts, mass, step and cost without running it.
    Check {
        /// Scenario file (TOML); omitted: the built-in jiang2020.
        scenario: Option<PathBuf>,
        /// Also check that this net backend can run the scenario and say what it would
        /// run (exit 4 when `gpu` has no adapter or is not built, as `run` would).
        #[arg(long, value_enum)]
        backend: Option<BackendChoice>,
        /// Time step to check [s].
        #[arg(long)]
        dt: Option<f64>,
        /// Simulated span to check [s].
        #[arg(long)]
        until: Option<f64>,
        /// Accept a dt above the stable bound.
        #[arg(long)]
        force_dt: bool,
        /// Override a scenario value, validated like the file: --set table.key=value
        /// (repeatable; `name[i]` picks an array entry, e.g. material[0].EA=2e3).
        #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
        set: Vec<hoopsim::scenario::SetOverride>,
    },
    /// Solve the static equilibrium of a scenario's net (Newton with line search on the
    /// exact tangent) and print the residual, iterations and probe positions (exit 3 when
    /// no equilibrium is found).
    Static {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Relative residual |F|_inf / F_ref to reach.
        #[arg(long, default_value_t = 1e-9)]
        tol: f64,
        /// Newton iterations at most.
        #[arg(long, default_value_t = 200)]
        max_iter: u32,
        /// Time at which loads and pin targets are taken [s].
        #[arg(long, default_value_t = 0.0)]
        time: f64,
        /// Override a scenario value: --set table.key=value (repeatable).
        #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
        set: Vec<hoopsim::scenario::SetOverride>,
    },
    /// Measure element-steps per second on straight cables.
    Bench(hoopsim::bench::BenchArgs),
    /// Draw the paper's figures from a recording (PNG and SVG).
    Plot {
        /// Recording (MCAP) to read.
        recording: PathBuf,
        /// Directory for the figures, created if needed (default: <recording without
        /// .mcap>-figures next to the recording).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Times of the configuration drawings [s], e.g. 0.2,1.2,3.1,4.1 (default: four
        /// evenly spaced snapshots).
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        times: Vec<f64>,
        /// Only PNG files.
        #[arg(long, conflicts_with = "svg_only")]
        png_only: bool,
        /// Only SVG files.
        #[arg(long)]
        svg_only: bool,
    },
    /// Write a self-contained HTML report of a run: summary, outcome metrics, energy and
    /// stowability checks, warnings, every figure inline (SVG) and the scenario.
    Report {
        /// Recording (MCAP) to read; a killed run's file reads up to its last flush.
        recording: PathBuf,
        /// HTML file (default: the recording's path with .html).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Measure the cost of recording: a scenario run with recording off, with the scalar
    /// topics only, and with everything (scene included), interleaved in one process.
    BenchRecording {
        /// Scenario file; omitted: the built-in jiang2020.
        scenario: Option<PathBuf>,
        /// Stop at this simulated time [s] instead of simulation.duration.
        #[arg(long)]
        until: Option<f64>,
        /// Repetitions of each case; the best wall time is compared.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// Solver threads for every case (default: the scenario's `simulation.threads`,
        /// and where that is 0 (auto) the count auto picks once, before the first case, so
        /// that the load the cases themselves raise cannot give them different teams).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Export the scalar topics of a recording as CSV files (one per topic, units in the header).
    Export {
        /// Recording (MCAP) to read; a killed run's file reads up to its last flush.
        recording: PathBuf,
        /// Directory for the CSV files, created if needed (default: <recording without
        /// .mcap>-csv next to the recording).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Interpolate the scalar topics onto t = k GRID seconds (runs with different dt
        /// line up; README "Viewing and exporting a run"). Default: the recorded times.
        #[arg(long, allow_negative_numbers = true)]
        grid: Option<f64>,
    },
    /// Write a Foxglove layout for a recording: its own cells, groups and probes, the 3D
    /// scene, the Log panel and one plot per scalar topic.
    Layout {
        /// Recording (MCAP) to read.
        recording: PathBuf,
        /// Layout file (default: the recording's path with .layout.json).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a parameter sweep or Monte Carlo study (README "Sweeps"), or merge shard results.
    Sweep(SweepArgs),
    /// Run a sweep file's net-only variants as GPU batches, one dispatch per kernel and
    /// substep for the whole batch (README "GPU ensembles"); the same results and table
    /// as `sweep`.
    Ensemble {
        /// Sweep file (TOML), as for `sweep`.
        file: PathBuf,
        /// Results directory (default: out/<sweep name>-gpu/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Variants per batch (default 0: all in one batch).
        #[arg(long, default_value_t = 0)]
        batch: usize,
        /// Do not draw the figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// List every GPU adapter (name, backend, type, key limits, f64 support) and the one
    /// `--backend auto` picks.
    Info,
}

/// `hoopsim sweep SWEEP.toml [options]` or `hoopsim sweep merge SWEEP.toml DIR...`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
struct SweepArgs {
    #[command(subcommand)]
    merge: Option<SweepCommand>,
    /// Sweep file (TOML).
    file: Option<PathBuf>,
    /// Results directory (default: out/<sweep name>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads, one variant each (default: all cores).
    #[arg(long)]
    workers: Option<usize>,
    /// Run only shard I of N (variants with id % N == I).
    #[arg(long, value_parser = hoopsim::sweep::parse_shard)]
    shard: Option<(usize, usize)>,
    /// Record every variant to <out>/mcap/variant_<id>.mcap.
    #[arg(long)]
    mcap: bool,
    /// Do not draw the figures.
    #[arg(long)]
    no_figures: bool,
    /// Write a Slurm job array (task I runs shard I/N) and a dependent merge job into
    /// <out>/slurm/ (README "Sweeps on Slurm").
    #[arg(long, conflicts_with = "shard")]
    slurm: bool,
    /// With --slurm: submit both jobs (sbatch; the merge job --dependency=afterok).
    #[arg(long, requires = "slurm")]
    submit: bool,
    /// With --slurm: array tasks, i.e. shards (default: one per variant, at most 1000).
    #[arg(long, requires = "slurm")]
    tasks: Option<usize>,
    /// With --slurm: one more #SBATCH option for both jobs (repeatable), e.g.
    /// --sbatch=--time=2:00:00.
    #[arg(long = "sbatch", requires = "slurm", allow_hyphen_values = true)]
    sbatch: Vec<String>,
}

#[derive(Subcommand)]
enum SweepCommand {
    /// Combine the results of shard directories into the table a single run would write.
    Merge {
        /// Sweep file (TOML).
        file: PathBuf,
        /// Shard result directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write outcomes.csv (default: the first directory).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Do not draw the figures.
        #[arg(long)]
        no_figures: bool,
    },
}

/// `sweep --slurm`: writes the array and merge scripts, and submits them with `--submit`.
fn slurm_command(
    a: &SweepArgs,
    file: &Path,
    out: &Path,
    variants: usize,
) -> Result<i32, HoopError> {
    use hoopsim::sweep::slurm::{MAX_DEFAULT_TASKS, SlurmPlan, submit};
    let io = |what: &str, p: &Path| {
        let context = format!("cannot resolve {what} {}", p.display());
        move |source| HoopError::Io { context, source }
    };
    let stem = file
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy());
    let plan = SlurmPlan {
        hoopsim: std::env::current_exe().map_err(io("the hoopsim binary", Path::new("")))?,
        sweep_file: file.canonicalize().map_err(io("the sweep file", file))?,
        out: std::path::absolute(out).map_err(io("--out", out))?,
        tasks: a.tasks.unwrap_or(variants.min(MAX_DEFAULT_TASKS)),
        workers: a.workers.unwrap_or(1),
        job_name: format!("hoopsim-{stem}"),
        sbatch_options: a.sbatch.clone(),
        figures: !a.no_figures,
    };
    let (array, merge) = plan.write()?;
    outln!("Slurm array ({} tasks): {}", plan.tasks, array.display());
    outln!("merge job: {}", merge.display());
    if a.submit {
        let (aid, mid) = submit(&array, &merge)?;
        outln!("submitted array job {aid}; merge job {mid} after it (afterok)");
    } else {
        outln!(
            "submit: jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:$jid --kill-on-invalid-dep=yes {}",
            array.display(),
            merge.display()
        );
    }
    Ok(EXIT_OK)
}

fn sweep_command(a: SweepArgs) -> Result<i32, HoopError> {
    use hoopsim::sweep::{exec, figures, spec, write_table};
    if let Some(SweepCommand::Merge {
        file,
        dirs,
        out,
        no_figures,
    }) = a.merge
    {
        let sweep = spec::load_sweep(&file)?;
        let out = out.unwrap_or_else(|| dirs[0].clone());
        std::fs::create_dir_all(&out).map_err(|source| HoopError::Io {
            context: format!("cannot create {}", out.display()),
            source,
        })?;
        let (rows, missing) = write_table(&sweep, &dirs, &out)?;
        outln!(
            "{rows} variants merged into {}",
            hoopsim::sweep::table_files(&out)
        );
        if !missing.is_empty() {
            eprintln!("missing variants (not finished in any shard): {missing:?}");
            return Ok(hoopsim::signals::exit_code());
        }
        let (results, _) = exec::collect(&sweep, &dirs)?;
        outln!(
            "{}",
            hoopsim::sweep::stats::completion_counts(&results).line()
        );
        if !no_figures {
            for f in figures::draw(&sweep, &results, &out)? {
                outln!("figure: {}", f.display());
            }
        }
        return Ok(EXIT_OK);
    }
    let Some(file) = a.file.clone() else {
        return Err(
            ScenarioError::new("sweep", "give a sweep file: hoopsim sweep SWEEP.toml").into(),
        );
    };
    let sweep = spec::load_sweep(&file)?;
    let stem = file
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().to_string());
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(stem));
    if a.slurm {
        return slurm_command(&a, &file, &out, sweep.variants.len());
    }
    let workers = match a.workers {
        Some(0) => {
            return Err(ScenarioError::new("--workers", "value 0; must be >= 1").into());
        }
        Some(w) => w,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let opts = exec::SweepOptions {
        out: out.clone(),
        workers,
        shard: a.shard.unwrap_or((0, 1)),
        mcap: a.mcap,
        progress: true,
    };
    let interrupt = hoopsim::signals::install();
    eprintln!(
        "sweep: {} variants, shard {}/{}, {workers} workers, results in {}",
        sweep.variants.len(),
        opts.shard.0,
        opts.shard.1,
        out.display()
    );
    let r = exec::run_sweep(&sweep, &opts, interrupt)?;
    outln!(
        "{} variants in this shard: {} run now, {} already done, {} unfinished; {:.2} s wall",
        r.shard_variants,
        r.ran,
        r.skipped,
        r.unfinished,
        r.wall
    );
    if r.unfinished > 0 {
        eprintln!("interrupted: rerun the same command to finish the remaining variants");
        return Ok(hoopsim::signals::exit_code());
    }
    if opts.shard.1 == 1 {
        let (rows, _) = write_table(&sweep, std::slice::from_ref(&out), &out)?;
        outln!("table: {} ({rows} rows)", hoopsim::sweep::table_files(&out));
        let (results, _) = exec::collect(&sweep, std::slice::from_ref(&out))?;
        outln!(
            "{}",
            hoopsim::sweep::stats::completion_counts(&results).line()
        );
        if !a.no_figures {
            for f in figures::draw(&sweep, &results, &out)? {
                outln!("figure: {}", f.display());
            }
        }
    }
    Ok(EXIT_OK)
}

#[cfg(not(feature = "gpu"))]
fn ensemble_command(_: &Path, _: Option<PathBuf>, _: usize, _: bool) -> Result<i32, HoopError> {
    Err(HoopError::GpuNotBuilt("ensemble"))
}

#[cfg(feature = "gpu")]
fn ensemble_command(
    file: &Path,
    out: Option<PathBuf>,
    batch: usize,
    no_figures: bool,
) -> Result<i32, HoopError> {
    use hoopsim::gpu::ensemble::{EnsembleOptions, run_ensemble};
    use hoopsim::sweep::{exec, figures, spec, write_table};
    let sweep = spec::load_sweep(file)?;
    let stem = file
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().to_string());
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{stem}-gpu")));
    let interrupt = hoopsim::signals::install();
    let opts = EnsembleOptions {
        out: out.clone(),
        batch,
        progress: true,
    };
    let r = run_ensemble(&sweep, &opts, interrupt)?;
    let unfinished = r.variants - r.skipped - r.invalid - r.ran;
    outln!(
        "{} variants: {} run now in {} batches at dt {:.6e} s, {} invalid, {} already done, {unfinished} unfinished; {:.2} s wall",
        r.variants,
        r.ran,
        r.batches,
        r.dt,
        r.invalid,
        r.skipped,
        r.wall
    );
    if unfinished > 0 {
        eprintln!("interrupted: rerun the same command to finish the remaining variants");
        return Ok(hoopsim::signals::exit_code());
    }
    let (rows, _) = write_table(&sweep, std::slice::from_ref(&out), &out)?;
    outln!(
        "table: {} ({rows} rows)",
        out.join("outcomes.csv").display()
    );
    if !no_figures {
        let (results, _) = exec::collect(&sweep, std::slice::from_ref(&out))?;
        for f in figures::draw(&sweep, &results, &out)? {
            outln!("figure: {}", f.display());
        }
    }
    Ok(EXIT_OK)
}

fn main() {
    // Before any thread exists (see the function's docs).
    #[cfg(feature = "gpu")]
    hoopsim::gpu::quiet::quiet_wayland_probe();
    let cli = Cli::parse();
    let code = match run(cli) {
        Ok(code) => code,
        // A signal is no error: said as the run loop says it, without "error:".
        Err(e @ HoopError::Interrupted { .. }) => {
            eprintln!("{e}");
            e.exit_code()
        }
        Err(e) => {
            eprintln!("error: {}", e.chain());
            e.exit_code()
        }
    };
    std::process::exit(code);
}

/// The prepared scenario (the file, or the built-in default) and its name stem for the
/// default output paths.
fn prepare(scenario: Option<&Path>, ov: &Overrides) -> Result<(Prepared, String), HoopError> {
    match scenario {
        Some(p) => {
            let stem = p
                .file_stem()
                .map_or("run".into(), |s| s.to_string_lossy().to_string());
            Ok((Prepared::from_file(p, ov)?, stem))
        }
        None => Ok((Prepared::default_scenario(ov)?, "jiang2020".into())),
    }
}

/// A CLI number that must be finite and > 0 (`positive`) or >= 0.
fn checked_arg(key: &str, v: f64, positive: bool) -> Result<f64, HoopError> {
    let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
    if ok {
        Ok(v)
    } else {
        let want = if positive { "> 0" } else { ">= 0" };
        Err(ScenarioError::new(key, format!("value {v}; must be finite and {want}")).into())
    }
}

/// Creates the directory an output goes into (and its parents).
fn create_parent(path: &Path) -> Result<(), HoopError> {
    match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) => std::fs::create_dir_all(dir).map_err(|source| HoopError::Io {
            context: format!("cannot create {}", dir.display()),
            source,
        }),
        None => Ok(()),
    }
}

/// `<dir>/<stem><suffix>` next to `recording` (the default output of export and plot).
fn beside(recording: &Path, suffix: &str) -> PathBuf {
    let stem = recording
        .file_stem()
        .map_or("recording".into(), |s| s.to_string_lossy().to_string());
    recording.with_file_name(format!("{stem}{suffix}"))
}

fn run(cli: Cli) -> Result<i32, HoopError> {
    match cli.command {
        Command::Run {
            scenario,
            out,
            until,
            dt,
            force_dt,
            backend,
            threads,
            no_record,
            resume,
            checkpoint,
            no_fold_cache,
            scene_interval,
            set,
            json,
            live,
        } => {
            let live_addr = match live.as_deref() {
                Some(a) => Some(
                    hoopsim::record::live::parse_addr(a)
                        .map_err(|e| ScenarioError::new("--live", e.to_string()))?,
                ),
                None => None,
            };
            if live_addr.is_some() && no_record {
                return Err(ScenarioError::new(
                    "--live",
                    "publishes the recording's messages as they are written, so it needs the recording: drop --no-record (--out picks the file)",
                )
                .into());
            }
            let ov = Overrides {
                until,
                dt,
                force_dt,
                threads,
                sets: set,
            };
            let (mut prep, stem) = prepare(scenario.as_deref(), &ov)?;
            if let Some(s) = scene_interval {
                if !(s.is_finite() && s >= 0.0) {
                    return Err(ScenarioError::new(
                        "--scene-interval",
                        format!("value {s}; must be a finite number >= 0 s (0 disables the scene)"),
                    )
                    .into());
                }
                prep.scenario.output.scene_interval = s;
            }
            let out = if no_record {
                None
            } else {
                Some(out.unwrap_or_else(|| PathBuf::from("out").join(format!("{stem}.mcap"))))
            };
            // Before anything runs: no output may be an input, a special file or another
            // output, nor one that another hoopsim process is writing (locked until the
            // end of this command).
            let mut inputs: Vec<(&str, &Path)> = scenario
                .as_deref()
                .map(|p| ("scenario", p))
                .into_iter()
                .collect();
            inputs.extend(resume.as_deref().map(|p| ("--resume", p)));
            let mut outputs = Vec::new();
            outputs.extend(out.as_deref().map(|p| ("--out", p)));
            outputs.extend(checkpoint.as_deref().map(|p| ("--checkpoint", p)));
            hoopsim::safe_write::check_outputs(&inputs, &outputs)?;
            for (_, p) in &outputs {
                create_parent(p)?;
            }
            let _locks = hoopsim::lock::lock_outputs(&outputs)?;
            hoopsim::signals::install();
            let selected = prep.backend(backend)?;
            if let Some(note) = &selected.note {
                eprintln!("{note}");
            }
            let mut backend = selected.backend;
            let cloud = prep.scenario.output.positions_interval;
            if let Some(note) = hoopsim::record::cadence::raised_note(cloud, prep.model.n_nodes) {
                eprintln!("{note}");
            }
            eprintln!(
                "hoopsim: {} elements, dt = {:.4e} s ({} steps), backend {}",
                prep.model.elements.len(),
                prep.dt,
                prep.steps,
                backend.describe()
            );
            let resume = match resume {
                Some(p) => Some(SimState::read(&p).map_err(|e| ScenarioError::new("--resume", e))?),
                None => None,
            };
            if let Some(st) = &resume
                && st.totals.is_none()
                && st.net_steps > 0
            {
                eprintln!(
                    "warning: the --resume state carries no run totals (an older state file version): the summary's peaks and energy scale cover the resumed part only, and the first drive record is empty"
                );
            }
            let fold_cache = (prep.antenna.is_some() && !no_fold_cache).then(|| {
                let _ = std::fs::create_dir_all("out");
                PathBuf::from("out").join(format!("{stem}.fold.state"))
            });
            // Last before the run, so a refused option above leaves no server behind; it
            // stops (clients closed, port freed) when the run ends, however it ends.
            let server = match live_addr {
                Some(a) => Some(
                    hoopsim::record::live::LiveServer::start(a)
                        .map_err(|e| ScenarioError::new("--live", e.to_string()))?,
                ),
                None => None,
            };
            if let Some(s) = &server {
                eprintln!(
                    "hoopsim: live view on {} (Foxglove: Open connection -> Foxglove WebSocket)",
                    s.url()
                );
            }
            let opts = RunOptions {
                resume,
                checkpoint,
                fold_cache,
                live: server.as_ref().map(hoopsim::record::live::LiveServer::sink),
            };
            let s = execute_with(
                &prep,
                backend.as_mut(),
                out.as_deref(),
                hoopsim::signals::stop_flag(),
                true,
                &opts,
            );
            drop(opts);
            if let Some(server) = server {
                server.stop();
            }
            let s = s?;
            if json {
                eprint!("{}", s.report());
                outln!("{}", s.outcomes.to_json());
            } else {
                out!("{}", s.report());
            }
            Ok(match s.outcome {
                Outcome::Completed => EXIT_OK,
                Outcome::Interrupted => {
                    eprintln!(
                        "interrupted by signal {} at t = {:.6} s; recording finalised",
                        hoopsim::signals::received().unwrap_or(2),
                        s.sim_time
                    );
                    hoopsim::signals::exit_code()
                }
                Outcome::Diverged(d) => {
                    eprintln!(
                        "error: simulation diverged at t = {:.6e} s (step {}): {}",
                        d.time, d.step, d.reason
                    );
                    EXIT_DIVERGED
                }
            })
        }
        Command::Check {
            scenario,
            backend,
            dt,
            until,
            force_dt,
            set,
        } => {
            let ov = Overrides {
                until,
                dt,
                force_dt,
                threads: None,
                sets: set,
            };
            let (prep, stem) = prepare(scenario.as_deref(), &ov)?;
            out!("{}", hoopsim::report::check_report(&prep));
            let cache = PathBuf::from("out").join(format!("{stem}.fold.state"));
            for (k, v) in hoopsim::antenna::stowage::check_lines(&prep, Some(&cache)) {
                outln!("{k:<20}{v}");
            }
            if let Some(choice) = backend {
                outln!("{:<20}{}", "backend", prep.backend_plan(choice)?);
            }
            for line in hoopsim::solver::estimate::estimate_lines(&prep) {
                outln!("wall-time estimate  {line}");
            }
            Ok(EXIT_OK)
        }
        Command::Static {
            scenario,
            tol,
            max_iter,
            time,
            set,
        } => {
            use hoopsim::solver::static_solve::{StaticOptions, report_lines, solve_static};
            let ov = Overrides {
                sets: set,
                ..Overrides::default()
            };
            let opts = StaticOptions {
                tol: checked_arg("--tol", tol, true)?,
                max_iter,
                time: checked_arg("--time", time, false)?,
            };
            let (prep, _) = prepare(Some(&scenario), &ov)?;
            match solve_static(&prep.model, &opts) {
                Ok(sol) => {
                    for line in report_lines(&prep.model, &sol, &opts) {
                        outln!("{line}");
                    }
                    Ok(EXIT_OK)
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    Ok(EXIT_DIVERGED)
                }
            }
        }
        Command::Fold { scenario, out, set } => {
            let (prep, stem) = prepare(
                scenario.as_deref(),
                &Overrides {
                    sets: set,
                    ..Overrides::default()
                },
            )?;
            let out =
                out.unwrap_or_else(|| PathBuf::from("out").join(format!("{stem}.fold.state")));
            let inputs: Vec<(&str, &Path)> = scenario
                .as_deref()
                .map(|p| ("scenario", p))
                .into_iter()
                .collect();
            hoopsim::safe_write::check_outputs(&inputs, &[("--out", out.as_path())])?;
            create_parent(&out)?;
            let _lock = hoopsim::lock::lock_outputs(&[("--out", out.as_path())])?;
            let Some(a) = &prep.antenna else {
                return Err(ScenarioError::new(
                    "truss",
                    "`fold` needs an antenna scenario with a [truss] table",
                )
                .into());
            };
            let k = a.substeps as u64;
            let hash = hoopsim::state::scenario_hash(&prep.text);
            eprintln!(
                "hoopsim: folding the antenna to theta0 = {:.4} rad ...",
                a.theta0
            );
            let start = std::time::Instant::now();
            let stop = hoopsim::signals::install();
            let st = hoopsim::antenna::sim::fold_state_stoppable(
                &prep,
                a,
                (prep.dt * k as f64, k),
                hash,
                stop,
            )?;
            st.write(&out).map_err(|source| HoopError::Io {
                context: format!("cannot write {}", out.display()),
                source,
            })?;
            outln!(
                "folded to theta0 = {:.6} rad in {:.2} s wall; state written to {}",
                a.theta0,
                start.elapsed().as_secs_f64(),
                out.display()
            );
            if let Some(sw) = hoopsim::antenna::stowage::of_start_state(&prep, a, &st) {
                for (k, v) in sw.lines() {
                    outln!("{k:<20}{v}");
                }
            }
            Ok(EXIT_OK)
        }
        Command::Plot {
            recording,
            out,
            times,
            png_only,
            svg_only,
        } => {
            if let Some(t) = times.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
                return Err(ScenarioError::new(
                    "--times",
                    format!("value {t}; must be finite and >= 0 s"),
                )
                .into());
            }
            let opts = hoopsim::plot::PlotOptions {
                times,
                png: !svg_only,
                svg: !png_only,
            };
            let out = out.unwrap_or_else(|| beside(&recording, "-figures"));
            let figures = hoopsim::plot::plot_recording(&recording, &out, &opts)?;
            outln!("{} figures in {}:", figures.len(), out.display());
            for f in &figures {
                let kinds: Vec<String> = f
                    .files
                    .iter()
                    .filter_map(|p| Some(p.extension()?.to_string_lossy().into_owned()))
                    .collect();
                outln!(
                    "  {:<26} {} [{}]",
                    f.name,
                    f.ranges_text(),
                    kinds.join(", ")
                );
            }
            Ok(EXIT_OK)
        }
        Command::BenchRecording {
            scenario,
            until,
            repeat,
            threads,
        } => {
            let ov = Overrides {
                until,
                threads,
                ..Default::default()
            };
            let (mut prep, _) = prepare(scenario.as_deref(), &ov)?;
            if prep.scenario.simulation.threads == 0 {
                prep.scenario.simulation.threads =
                    hoopsim::solver::cpu::auto_threads(prep.model.elements.len());
            }
            let dir = std::env::temp_dir().join(format!("hoopsim-bench-{}", std::process::id()));
            std::fs::create_dir_all(&dir).map_err(|source| HoopError::Io {
                context: format!("cannot create {}", dir.display()),
                source,
            })?;
            let cases = hoopsim::solver::run::recording_overhead(&mut prep, &dir, repeat);
            let _ = std::fs::remove_dir_all(&dir);
            let cases = cases?;
            let base = cases[0].best();
            let base_total = cases[0].best_total();
            outln!(
                "{} for {:.3} s simulated, {} solver thread(s), best of {repeat}:",
                prep.path,
                prep.duration,
                prep.scenario.simulation.threads
            );
            for c in &cases {
                let walls: Vec<String> = c.walls.iter().map(|w| format!("{w:.3}")).collect();
                outln!(
                    "{:<20} loop best {:.3} s  ratio {:.3}  median round ratio {:.3}  whole run best {:.3} s  ratio {:.3}  file {:>10} bytes  (loop, all: {} s)",
                    c.name,
                    c.best(),
                    c.best() / base,
                    c.median_round_ratio(&cases[0]),
                    c.best_total(),
                    c.best_total() / base_total,
                    c.bytes,
                    walls.join(" ")
                );
            }
            Ok(EXIT_OK)
        }
        Command::Export {
            recording,
            csv,
            grid,
        } => {
            if let Some(g) = grid.filter(|g| !(g.is_finite() && *g > 0.0)) {
                return Err(ScenarioError::new(
                    "--grid",
                    format!("value {g}; must be a finite step > 0 s"),
                )
                .into());
            }
            let csv = csv.unwrap_or_else(|| beside(&recording, "-csv"));
            let files = hoopsim::export::export_csv_on_grid(&recording, &csv, grid)?;
            for f in &files {
                outln!("{:<40} {:>7} rows  {}", f.topic, f.rows, f.path.display());
            }
            Ok(EXIT_OK)
        }
        Command::Report { recording, out } => {
            let out = out.unwrap_or_else(|| recording.with_extension("html"));
            hoopsim::safe_write::check_outputs(
                &[("RECORDING", recording.as_path())],
                &[("--out", out.as_path())],
            )?;
            let info = hoopsim::run_report::write_report(&recording, &out)?;
            outln!(
                "{} ({} bytes, {} figures, {} warnings)",
                out.display(),
                info.bytes,
                info.figures,
                info.warnings.len()
            );
            for w in &info.warnings {
                outln!("  warning: {w}");
            }
            Ok(EXIT_OK)
        }
        Command::Layout { recording, out } => {
            let out = out.unwrap_or_else(|| recording.with_extension("layout.json"));
            let panels = hoopsim::record::layout::write_layout(&recording, &out)?;
            println!("{} ({panels} panels)", out.display());
            Ok(EXIT_OK)
        }
        Command::Sweep(a) => sweep_command(a),
        Command::Ensemble {
            file,
            out,
            batch,
            no_figures,
        } => ensemble_command(&file, out, batch, no_figures),
        Command::Info => {
            #[cfg(feature = "gpu")]
            out!("{}", hoopsim::gpu::context::info_report());
            #[cfg(not(feature = "gpu"))]
            outln!(
                "GPU backend: not built (cargo feature `gpu` off); --backend auto runs the CPU backend"
            );
            Ok(EXIT_OK)
        }
        Command::Bench(args) => {
            hoopsim::bench::run_bench(&args)?;
            Ok(EXIT_OK)
        }
    }
}
