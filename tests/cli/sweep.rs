//! `hoopsim sweep` on a coarse, short jiang2020 (m = 2, 1.5 s): the table does not depend
//! on the worker count, a rerun resumes (runs only what is missing, same table), an invalid
//! variant is recorded and the sweep goes on, and shards merged give the local table.

use crate::support::{hoopsim, scenario_path};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hoopsim-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A sweep file in `dir`: 2 friction factors (one invalid: negative) x 2 motor forces,
/// plus 2 random draws of the per-pulley scatter at each: 8 variants, 2 invalid... kept
/// small: each valid variant runs ~0.2 s.
fn sweep_file(dir: &Path) -> PathBuf {
    let p = dir.join("s.toml");
    let base = scenario_path("jiang2020.toml");
    std::fs::write(
        &p,
        format!(
            "base = {:?}\nsamples = 2\nseed = 5\n[set]\nnet.subdivision = 2\nsimulation.duration = 1.5\n\
             [[grid]]\nkey = \"drive.friction_factor\"\nvalues = [-1.0, 0.015]\n\
             [[grid]]\nkey = \"drive.motor.force\"\nvalues = [4.0, 8.0]\n\
             [[random]]\nkey = \"drive.friction_scatter\"\ndist = \"lognormal\"\nmean = 0.0\nstd = 0.3\nper = 11\n",
            base.display().to_string()
        ),
    )
    .unwrap();
    p
}

fn table(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("outcomes.csv")).unwrap()
}

#[test]
fn sweep_is_deterministic_resumable_isolates_failures_and_merges_shards() {
    let dir = tmp("main");
    let file = sweep_file(&dir);
    let f = file.to_str().unwrap();
    let one = dir.join("one");
    let two = dir.join("two");
    hoopsim([
        "sweep",
        f,
        "--workers",
        "1",
        "--no-figures",
        "--out",
        one.to_str().unwrap(),
    ])
    .ok();
    let r = hoopsim(["sweep", f, "--workers", "2", "--out", two.to_str().unwrap()]).ok();
    let t = table(&one);
    assert_eq!(t, table(&two), "the table depends on the worker count");
    let rows: Vec<&str> = t.lines().collect();
    assert_eq!(rows.len(), 9, "{t}");
    assert!(rows[0].starts_with("variant,status,drive.friction_factor,drive.motor.force,drive.friction_scatter,run,completion"), "{}", rows[0]);
    // Variants 0-3 have u = -1: refused by the scenario validation, named, recorded.
    for row in &rows[1..5] {
        assert!(row.contains(",invalid,"), "{row}");
        assert!(row.contains("drive.friction_factor"), "{row}");
    }
    for row in &rows[5..] {
        assert!(row.contains(",ok,"), "{row}");
    }
    assert!(two.join("distributions.png").exists(), "{}", r.describe());
    assert!(two.join("tornado.png").exists());
    // Resume: remove one result; the rerun runs exactly that one and gives the same table.
    std::fs::remove_file(two.join("variants").join("000006.json")).unwrap();
    let again = hoopsim([
        "sweep",
        f,
        "--workers",
        "2",
        "--no-figures",
        "--out",
        two.to_str().unwrap(),
    ])
    .ok();
    assert!(
        again.stdout.contains("1 run now, 7 already done"),
        "{}",
        again.describe()
    );
    assert_eq!(table(&two), t);
    // Shards 0/2 and 1/2 in their own directories, merged: the local table.
    let s0 = dir.join("s0");
    let s1 = dir.join("s1");
    for (s, d) in [("0/2", &s0), ("1/2", &s1)] {
        hoopsim([
            "sweep",
            f,
            "--shard",
            s,
            "--workers",
            "1",
            "--out",
            d.to_str().unwrap(),
        ])
        .ok();
    }
    let merged = dir.join("merged");
    hoopsim([
        "sweep",
        "merge",
        f,
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ])
    .ok();
    assert_eq!(table(&merged), t);
    // A merge with a shard missing says which variants and exits 130 (not finished).
    let part = hoopsim([
        "sweep",
        "merge",
        f,
        s0.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(part.code, Some(130), "{}", part.describe());
    assert!(
        part.stderr.contains("missing variants"),
        "{}",
        part.describe()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_sweep_files_are_refused_naming_the_key() {
    let dir = tmp("bad");
    let p = dir.join("bad.toml");
    std::fs::write(
        &p,
        "base = \"x.toml\"\n[[random]]\nkey = \"a\"\ndist = \"cauchy\"\n",
    )
    .unwrap();
    let r = hoopsim(["sweep", p.to_str().unwrap()]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("sweep.base"), "{}", r.describe());
    std::fs::write(dir.join("x.toml"), "").unwrap();
    let r = hoopsim(["sweep", p.to_str().unwrap()]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(
        r.stderr.contains("sweep.random[0].dist"),
        "{}",
        r.describe()
    );
    let r = hoopsim(["sweep", p.to_str().unwrap(), "--shard", "2/2"]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn slurm_scripts_run_their_shard_and_the_merge_outside_slurm() {
    // The scripts `sweep --slurm` writes, run by bash with the variables Slurm would set:
    // each task runs its shard into the shared directory, the merge script writes the
    // table a local sweep writes. (tests/cli/slurm.rs runs them under a real Slurm.)
    let dir = tmp("slurm");
    let file = sweep_file(&dir);
    let f = file.to_str().unwrap();
    let out = dir.join("arr");
    let r = hoopsim([
        "sweep",
        f,
        "--slurm",
        "--tasks",
        "3",
        "--sbatch=--time=0:10:00",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.describe());
    let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=0-2\n"), "{array}");
    assert!(array.contains("#SBATCH --time=0:10:00\n"), "{array}");
    for task in 0..3 {
        let run = std::process::Command::new("bash")
            .arg(out.join("slurm/array.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .output()
            .unwrap();
        assert!(run.status.success(), "task {task}: {run:?}");
    }
    let merge = std::process::Command::new("bash")
        .arg(out.join("slurm/merge.sbatch"))
        .output()
        .unwrap();
    assert!(merge.status.success(), "{merge:?}");
    let local = dir.join("local");
    hoopsim([
        "sweep",
        f,
        "--no-figures",
        "--workers",
        "2",
        "--out",
        local.to_str().unwrap(),
    ])
    .ok();
    assert_eq!(table(&out), table(&local));
    assert!(
        out.join("tornado.png").exists(),
        "the merge job draws the figures"
    );
    // Outside Slurm the task script says how to run it; --slurm excludes --shard.
    let bare = std::process::Command::new("bash")
        .arg(out.join("slurm/array.sbatch"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert!(!bare.status.success());
    assert!(String::from_utf8_lossy(&bare.stderr).contains("run this script with sbatch"));
    let r = hoopsim(["sweep", f, "--slurm", "--shard", "0/2"]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    let r = hoopsim([
        "sweep",
        f,
        "--slurm",
        "--tasks",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("--tasks"), "{}", r.describe());
    let _ = std::fs::remove_dir_all(&dir);
}
