//! `hoopsim sweep --slurm`: a sweep as a Slurm job array (README "Sweeps on Slurm").
//!
//! Two batch scripts in `DIR/slurm/`: `array.sbatch`, an `sbatch --array=0-(N-1)` job
//! whose task I runs `hoopsim sweep FILE --shard I/N --out DIR` (I from
//! `SLURM_ARRAY_TASK_ID`), and `merge.sbatch`, submitted with
//! `--dependency=afterok:<array>` so that it runs `hoopsim sweep merge FILE DIR` once every
//! task succeeded. All tasks write into the one results directory (a shared file system):
//! each variant's result is its own file, written by rename, and the shards' variant sets
//! are disjoint, so the tasks never write the same file.
//!
//! Slurm ends a task (scancel, time limit, preemption) with SIGTERM and, KillWait seconds
//! later, SIGKILL. The task `exec`s hoopsim, so the signal reaches it directly: the workers
//! stop between chunks, finished variants stay on disk, the interrupted ones are not
//! written, and the task exits 143. Submitting the same array again resumes: each task
//! skips the variants whose result files exist. The merge job is submitted with
//! `--kill-on-invalid-dep=yes`, so a failed or cancelled task cancels it instead of leaving
//! it pending for ever.

use crate::error::HoopError;
use crate::scenario::ScenarioError;
use std::path::{Path, PathBuf};

/// What the scripts run and where.
#[derive(Clone, Debug)]
pub struct SlurmPlan {
    /// The hoopsim binary the tasks run (absolute).
    pub hoopsim: PathBuf,
    /// The sweep file (absolute).
    pub sweep_file: PathBuf,
    /// Results directory shared by every task (absolute).
    pub out: PathBuf,
    /// Array tasks (= shards), >= 1.
    pub tasks: usize,
    /// Worker threads per task (its `--cpus-per-task`).
    pub workers: usize,
    /// Job name of the array (the merge job adds `-merge`).
    pub job_name: String,
    /// Further `#SBATCH` options for both jobs, e.g. `--partition=long`, `--time=2:00:00`.
    pub sbatch_options: Vec<String>,
    /// Draw the figures in the merge job.
    pub figures: bool,
}

/// The most array tasks the default picks (Slurm's default MaxArraySize is 1001).
pub const MAX_DEFAULT_TASKS: usize = 1000;

/// A word for a bash command line, single-quoted.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// `#SBATCH` lines cannot quote: a path there must not hold white space or `%` (Slurm's
/// filename pattern character).
fn sbatch_path(key: &str, p: &Path) -> Result<String, ScenarioError> {
    let s = p
        .to_str()
        .ok_or_else(|| ScenarioError::new(key, format!("{}: not UTF-8", p.display())))?;
    if s.contains(|c: char| c.is_whitespace() || c == '%') {
        return Err(ScenarioError::new(
            key,
            format!("`{s}`: a path in #SBATCH lines must not contain white space or `%`"),
        ));
    }
    Ok(s.to_string())
}

impl SlurmPlan {
    /// Checks the plan: tasks >= 1, workers >= 1, paths usable in `#SBATCH` lines, each
    /// extra option one `--name[=value]` word.
    pub fn check(&self) -> Result<(), ScenarioError> {
        if self.tasks == 0 {
            return Err(ScenarioError::new("--tasks", "value 0; must be >= 1"));
        }
        if self.workers == 0 {
            return Err(ScenarioError::new("--workers", "value 0; must be >= 1"));
        }
        sbatch_path("--out", &self.out)?;
        for o in &self.sbatch_options {
            if !o.starts_with("--") || o.contains(char::is_whitespace) {
                return Err(ScenarioError::new(
                    "--sbatch",
                    format!("`{o}`: give one option as --name=value, without white space"),
                ));
            }
        }
        Ok(())
    }

    fn dir(&self) -> PathBuf {
        self.out.join("slurm")
    }

    fn header(&self, name: &str, log: &str, extra: &[String]) -> String {
        let mut s = String::from("#!/bin/bash\n");
        s.push_str(&format!("#SBATCH --job-name={name}\n"));
        for e in extra {
            s.push_str(&format!("#SBATCH {e}\n"));
        }
        s.push_str(&format!(
            "#SBATCH --output={}\n",
            self.dir().join(log).display()
        ));
        for o in &self.sbatch_options {
            s.push_str(&format!("#SBATCH {o}\n"));
        }
        s
    }

    /// The array job: task I runs shard I of N into the shared results directory.
    pub fn array_script(&self) -> String {
        let mut s = self.header(
            &self.job_name,
            "task_%a.log",
            &[
                format!("--array=0-{}", self.tasks - 1),
                "--ntasks=1".into(),
                format!("--cpus-per-task={}", self.workers),
            ],
        );
        s.push_str(
            "# Written by `hoopsim sweep --slurm`. exec: Slurm's SIGTERM reaches hoopsim itself,\n\
             # which stops cleanly (finished variants kept); resubmitting resumes.\n",
        );
        s.push_str(&format!(
            "exec {} sweep {} --shard \"${{SLURM_ARRAY_TASK_ID:?run this script with sbatch --array}}/{}\" --workers {} --out {} --no-figures\n",
            shell_quote(&self.hoopsim.display().to_string()),
            shell_quote(&self.sweep_file.display().to_string()),
            self.tasks,
            self.workers,
            shell_quote(&self.out.display().to_string()),
        ));
        s
    }

    /// The merge job: the table (and figures) of every shard's results.
    pub fn merge_script(&self) -> String {
        let mut s = self.header(
            &format!("{}-merge", self.job_name),
            "merge.log",
            &["--ntasks=1".into(), "--cpus-per-task=1".into()],
        );
        s.push_str(
            "# Written by `hoopsim sweep --slurm`: runs after every array task succeeded.\n",
        );
        let out = shell_quote(&self.out.display().to_string());
        s.push_str(&format!(
            "exec {} sweep merge {} {out} --out {out}{}\n",
            shell_quote(&self.hoopsim.display().to_string()),
            shell_quote(&self.sweep_file.display().to_string()),
            if self.figures { "" } else { " --no-figures" },
        ));
        s
    }

    /// Writes `DIR/slurm/array.sbatch` and `DIR/slurm/merge.sbatch`; returns their paths.
    pub fn write(&self) -> Result<(PathBuf, PathBuf), HoopError> {
        self.check()?;
        let dir = self.dir();
        std::fs::create_dir_all(&dir).map_err(|source| HoopError::Io {
            context: format!("cannot create {}", dir.display()),
            source,
        })?;
        let array = dir.join("array.sbatch");
        let merge = dir.join("merge.sbatch");
        for (p, text) in [(&array, self.array_script()), (&merge, self.merge_script())] {
            crate::safe_write::write_atomic(p, text.as_bytes()).map_err(|source| {
                HoopError::Io {
                    context: format!("cannot write {}", p.display()),
                    source,
                }
            })?;
        }
        Ok((array, merge))
    }
}

/// Runs `sbatch --parsable ARGS... SCRIPT` and returns the job id it prints.
fn sbatch(args: &[String], script: &Path) -> Result<String, HoopError> {
    let out = std::process::Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .map_err(|source| HoopError::Io {
            context: "cannot run sbatch (is Slurm installed and on PATH?)".into(),
            source,
        })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    // --parsable prints "jobid" or "jobid;cluster".
    let id = stdout.trim().split(';').next().unwrap_or("").to_string();
    if !out.status.success() || id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return Err(HoopError::Io {
            context: format!(
                "sbatch {} failed ({}): {}{}",
                script.display(),
                out.status,
                stdout.trim(),
                String::from_utf8_lossy(&out.stderr).trim()
            ),
            source: std::io::Error::other("sbatch refused the job"),
        });
    }
    Ok(id)
}

/// Submits the array, then the merge job depending on it (`afterok`); returns both ids.
pub fn submit(array: &Path, merge: &Path) -> Result<(String, String), HoopError> {
    let a = sbatch(&[], array)?;
    let m = sbatch(
        &[
            format!("--dependency=afterok:{a}"),
            "--kill-on-invalid-dep=yes".into(),
        ],
        merge,
    )?;
    Ok((a, m))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> SlurmPlan {
        SlurmPlan {
            hoopsim: "/opt/hoop sim/hoopsim".into(),
            sweep_file: "/data/it's.toml".into(),
            out: "/scratch/run1".into(),
            tasks: 4,
            workers: 2,
            job_name: "hoopsim-s".into(),
            sbatch_options: vec!["--time=1:00:00".into()],
            figures: true,
        }
    }

    #[test]
    fn scripts_run_the_shards_and_the_merge() {
        let p = plan();
        let a = p.array_script();
        assert!(a.contains("#SBATCH --array=0-3\n"), "{a}");
        assert!(a.contains("#SBATCH --cpus-per-task=2\n"), "{a}");
        assert!(a.contains("#SBATCH --time=1:00:00\n"), "{a}");
        assert!(a.contains("#SBATCH --output=/scratch/run1/slurm/task_%a.log\n"));
        assert!(a.contains(
            "exec '/opt/hoop sim/hoopsim' sweep '/data/it'\\''s.toml' --shard \"${SLURM_ARRAY_TASK_ID:?run this script with sbatch --array}/4\" --workers 2 --out '/scratch/run1' --no-figures\n"
        ), "{a}");
        let m = p.merge_script();
        assert!(m.contains("#SBATCH --job-name=hoopsim-s-merge\n"), "{m}");
        assert!(
            m.contains("sweep merge '/data/it'\\''s.toml' '/scratch/run1' --out '/scratch/run1'\n"),
            "{m}"
        );
    }

    #[test]
    fn bad_plans_are_refused_naming_the_option() {
        let mut p = plan();
        p.out = "/scratch/run 1".into();
        assert_eq!(p.check().unwrap_err().key, "--out");
        let mut p = plan();
        p.tasks = 0;
        assert_eq!(p.check().unwrap_err().key, "--tasks");
        let mut p = plan();
        p.sbatch_options = vec!["-p long".into()];
        assert_eq!(p.check().unwrap_err().key, "--sbatch");
    }

    #[test]
    fn quoting_survives_bash() {
        // The quoted word read back by bash is the original string.
        let s = "a b'c\"$HOME\\";
        let out = std::process::Command::new("bash")
            .arg("-c")
            .arg(format!("printf %s {}", shell_quote(s)))
            .output()
            .expect("bash runs");
        assert_eq!(String::from_utf8_lossy(&out.stdout), s);
    }
}
