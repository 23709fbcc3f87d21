//! The CPU-only build (`cargo test --no-default-features --test cli`): every GPU path is
//! a clear refusal with exit code 4 (no usable GPU backend, as with no adapter), `auto`
//! runs the CPU and says why, and `info` says the backend is not built. In the default
//! build (feature `gpu` on) these tests are compiled out: tests/gpu covers those paths.
#![cfg(not(feature = "gpu"))]

use crate::common::{hoopsim, shipped_scenario};
use hoopsim::error::EXIT_NO_GPU;

#[test]
fn backend_gpu_is_refused_with_exit_4_naming_the_feature() {
    let s = shipped_scenario("taut_string.toml");
    for args in [
        vec![
            "run",
            s.to_str().unwrap(),
            "--backend",
            "gpu",
            "--no-record",
        ],
        vec![
            "bench",
            "--backend",
            "gpu",
            "--elements",
            "16",
            "--repeat",
            "1",
        ],
    ] {
        let r = hoopsim(&args);
        assert_eq!(r.code, Some(EXIT_NO_GPU), "{args:?}: {}", r.describe());
        assert!(
            r.stderr.contains("--backend gpu") && r.stderr.contains("feature `gpu`"),
            "{args:?}: {}",
            r.describe()
        );
        assert!(!r.stderr.contains("panicked"), "{}", r.describe());
    }
}

#[test]
fn backend_auto_runs_the_cpu_and_says_why() {
    let s = shipped_scenario("taut_string.toml");
    let r = hoopsim([
        "run",
        s.to_str().unwrap(),
        "--until",
        "0.002",
        "--no-record",
    ])
    .ok();
    assert!(
        r.stderr
            .contains("using the CPU (built without the `gpu` cargo feature)"),
        "{}",
        r.describe()
    );
}

#[test]
fn info_says_the_gpu_backend_is_not_built() {
    let r = hoopsim(["info"]).ok();
    assert!(r.stdout.contains("not built"), "{}", r.describe());
}
