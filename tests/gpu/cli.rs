//! The CLI's backend selection: `hoopsim info`, `--backend gpu` without an adapter (exit
//! 4), `auto` falling back to the CPU on one line, and real `--backend gpu` runs (lumped
//! and consistent mass) when an adapter exists. WGPU_BACKEND=metal hides every
//! adapter on Linux, which is how "no adapter" is tested on a machine that has one.

use super::common::*;
use std::process::Command;

struct Out {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn hoopsim(args: &[&str], hide_gpu: bool) -> Out {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hoopsim"));
    c.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    if hide_gpu {
        c.env("WGPU_BACKEND", "metal");
    }
    let o = c.output().expect("run hoopsim");
    Out {
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into(),
        stderr: String::from_utf8_lossy(&o.stderr).into(),
    }
}

fn lumped_file(tag: &str) -> std::path::PathBuf {
    let text = with_sim(&scenario_text("taut_string.toml"), "mass = \"lumped\"")
        .replace("duration = 0.2", "duration = 0.002");
    let p = std::env::temp_dir().join(format!("hoopsim-gpu-{}-{tag}.toml", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn gpu_backend_without_adapter_exits_4() {
    let f = lumped_file("noadapter");
    let o = hoopsim(
        &[
            "run",
            f.to_str().unwrap(),
            "--backend",
            "gpu",
            "--no-record",
        ],
        true,
    );
    let _ = std::fs::remove_file(&f);
    assert_eq!(o.code, Some(4), "{}", o.stderr);
    assert!(o.stderr.contains("no GPU adapter"), "{}", o.stderr);
}

#[test]
fn auto_without_adapter_falls_back_on_one_line() {
    let f = lumped_file("auto");
    let o = hoopsim(&["run", f.to_str().unwrap(), "--no-record"], true);
    let _ = std::fs::remove_file(&f);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let lines: Vec<&str> = o
        .stderr
        .lines()
        .filter(|l| l.starts_with("backend auto:"))
        .collect();
    assert_eq!(lines.len(), 1, "{}", o.stderr);
    assert!(lines[0].contains("using the CPU"), "{}", lines[0]);
    assert!(o.stdout.contains("backend             cpu"), "{}", o.stdout);
}

#[test]
fn info_lists_adapters_and_the_pick() {
    let o = hoopsim(&["info"], false);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(o.stdout.contains("auto picks"), "{}", o.stdout);
    let hidden = hoopsim(&["info"], true);
    assert!(
        hidden.stdout.contains("no GPU adapter found"),
        "{}",
        hidden.stdout
    );
    assert!(
        hidden.stdout.contains("auto picks the CPU backend"),
        "{}",
        hidden.stdout
    );
    if gpu_or_skip("info_lists_adapters_and_the_pick").is_some() {
        assert!(o.stdout.contains("adapter 0:"), "{}", o.stdout);
        assert!(o.stdout.contains("SHADER_F64"), "{}", o.stdout);
    }
}

/// With only a software adapter (lavapipe, as in CI), `auto` runs the CPU backend and
/// says why; with a hardware GPU it names the adapter.
#[test]
fn auto_with_an_adapter_says_which_backend() {
    let Some(ctx) = gpu_or_skip("auto_with_an_adapter_says_which_backend") else {
        return;
    };
    let f = lumped_file("auto-real");
    let o = hoopsim(&["run", f.to_str().unwrap(), "--no-record"], false);
    let _ = std::fs::remove_file(&f);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let lines: Vec<&str> = o
        .stderr
        .lines()
        .filter(|l| l.starts_with("backend auto:"))
        .collect();
    assert_eq!(lines.len(), 1, "{}", o.stderr);
    if ctx.is_software() {
        assert!(lines[0].contains("software rasteriser"), "{}", lines[0]);
        assert!(o.stdout.contains("backend             cpu"), "{}", o.stdout);
    } else {
        assert!(lines[0].contains("backend auto: GPU"), "{}", lines[0]);
        assert!(o.stdout.contains("backend             gpu"), "{}", o.stdout);
    }
}

#[test]
fn consistent_mass_runs_on_the_gpu() {
    if gpu_or_skip("consistent_mass_runs_on_the_gpu").is_none() {
        return;
    }
    let o = hoopsim(
        &[
            "run",
            "scenarios/taut_string.toml",
            "--backend",
            "gpu",
            "--until",
            "0.0005",
            "--no-record",
        ],
        false,
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(
        o.stdout.contains("consistent mass (Jacobi-Chebyshev"),
        "{}",
        o.stdout
    );
}

#[test]
fn gpu_run_from_the_cli() {
    if gpu_or_skip("gpu_run_from_the_cli").is_none() {
        return;
    }
    let f = lumped_file("run");
    let out = std::env::temp_dir().join(format!("hoopsim-gpu-{}.mcap", std::process::id()));
    let o = hoopsim(
        &[
            "run",
            f.to_str().unwrap(),
            "--backend",
            "gpu",
            "--out",
            out.to_str().unwrap(),
        ],
        false,
    );
    let size = std::fs::metadata(&out).map_or(0, |m| m.len());
    let _ = std::fs::remove_file(&f);
    let _ = std::fs::remove_file(&out);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(
        o.stdout.contains("backend             gpu f32"),
        "{}",
        o.stdout
    );
    assert!(size > 1000, "recording written ({size} bytes)");
}

/// A partial clamp (`dofs` holding part of a slot) is refused by `--backend gpu` with
/// exit 2 naming the pin's `dofs` key (checked before any adapter is opened, so also
/// where there is none), and `auto` runs it on the CPU saying why.
#[test]
fn partial_clamp_is_refused_by_the_gpu_backend() {
    let text = scenario_text("cantilever.toml")
        .replace(
            "dofs = \"position+gradient\"",
            "dofs = [\"x\", \"y\", \"z\", \"y'\", \"z'\"]",
        )
        .replace("duration = 5.0", "duration = 0.01");
    let p = std::env::temp_dir().join(format!("hoopsim-gpu-{}-partial.toml", std::process::id()));
    std::fs::write(&p, text).unwrap();
    let f = p.to_str().unwrap();
    let gpu = hoopsim(&["run", f, "--backend", "gpu", "--no-record"], true);
    let auto = hoopsim(&["run", f, "--no-record"], false);
    let _ = std::fs::remove_file(&p);
    assert_eq!(gpu.code, Some(2), "{}", gpu.stderr);
    assert!(gpu.stderr.contains("pin[0].dofs"), "{}", gpu.stderr);
    assert_eq!(auto.code, Some(0), "{}", auto.stderr);
    assert!(auto.stderr.contains("using the CPU"), "{}", auto.stderr);
}
