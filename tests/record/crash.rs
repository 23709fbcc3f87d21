//! Crash safety on a real child process: SIGKILL mid-run leaves a file whose messages up
//! to the last flush read linearly; SIGINT leaves a complete, indexed file and exit 130.

use crate::common::{TempPath, binary, hoopsim, scenario};
use std::collections::BTreeMap;
use std::process::{Child, Stdio};
use std::time::Duration;

/// Starts a long jiang2020 run (30 s simulated, several seconds of wall time) recording to
/// `out`, and returns once the recording has been flushed a few times (it holds 200 kB).
///
/// The wait is on the file's content, never on the wall clock: on a loaded machine the
/// fold before the first record may take a minute, and that is no failure. The loop ends
/// when the condition holds or when the child exits (a failure).
fn start_long_run(out: &TempPath) -> Child {
    let mut child = binary()
        .args([
            "run",
            &scenario("jiang2020.toml"),
            "--until",
            "30",
            "--no-fold-cache",
        ])
        .args(["--out", out.str()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn hoopsim");
    // Flushes happen every simulated second and every 2 s of wall time; 200 kB is
    // several flushes of jiang2020's topics.
    // (350 kB: about 1.5 simulated seconds of the protobuf recording, ~0.2 MB/s.)
    while std::fs::metadata(&out.path).map_or(0, |m| m.len()) < 350_000 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before its recording reached 350 kB: make it longer"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    child
}

/// Messages of a linear read that stops at the first damaged record: (topic, sequence,
/// log_time, payload).
fn linear(bytes: &[u8]) -> Vec<(String, u32, u64, serde_json::Value)> {
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new_with_options(bytes, opts).expect("header reads") {
        let Ok(m) = m else { break };
        let v = hoopsim::record::read::TopicData::of_channel(&m.channel)
            .decode(&m.data)
            .expect("payload decodes");
        out.push((m.channel.topic.clone(), m.sequence, m.log_time, v));
    }
    out
}

#[test]
fn sigkill_leaves_the_flushed_prefix_readable() {
    let out = TempPath::new("killed.mcap");
    let mut child = start_long_run(&out);
    child.kill().expect("SIGKILL");
    let status = child.wait().unwrap();
    assert_eq!(status.code(), None, "killed by a signal");

    let bytes = std::fs::read(&out.path).unwrap();
    assert!(
        !matches!(mcap::Summary::read(&bytes), Ok(Some(_))),
        "a killed run cannot have written its summary"
    );
    let msgs = linear(&bytes);
    let mut seq: BTreeMap<&str, u32> = BTreeMap::new();
    let mut last: BTreeMap<&str, u64> = BTreeMap::new();
    for (topic, s, t, _) in &msgs {
        // Per channel the readable messages are a prefix: sequences 0, 1, 2, ...
        let next = seq.entry(topic).or_insert(0);
        assert_eq!(*s, *next, "{topic}: sequence gap");
        *next += 1;
        let l = last.entry(topic).or_insert(0);
        assert!(*t >= *l, "{topic}: time goes back");
        *l = *t;
    }
    // At least one simulated second was flushed, on every scalar topic alike.
    let t_energy = msgs
        .iter()
        .filter(|m| m.0 == "/energy")
        .map(|m| m.3["t"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(t_energy >= 1.0, "only {t_energy} s readable");
    for topic in [
        "/truss/theta",
        "/tension/tie",
        "/probe/outer",
        "/net/positions",
        "/scene",
    ] {
        assert!(
            seq.get(topic).is_some_and(|&n| n > 0),
            "nothing readable on {topic}"
        );
    }
    // export reads the killed file too, up to the same point.
    let csv = TempPath::new("killed-csv");
    hoopsim(["export", out.str(), "--csv", csv.str()]).ok();
    let theta = std::fs::read_to_string(csv.path.join("truss.theta.csv")).unwrap();
    assert_eq!(theta.lines().count() - 1, seq["/truss/theta"] as usize);
}

#[test]
fn sigint_finishes_an_indexed_file_and_exits_130() {
    stop_by_signal("INT", 130);
}

/// Batch schedulers and `timeout` send SIGTERM, a closed terminal SIGHUP: both stop the
/// run like Ctrl-C, with the recording finalised and exit 128 + signal.
#[test]
fn sigterm_and_sighup_finish_the_file_and_exit_128_plus_signal() {
    stop_by_signal("TERM", 143);
    stop_by_signal("HUP", 129);
}

fn stop_by_signal(signal: &str, code: i32) {
    let out = TempPath::new(&format!("interrupted-{signal}.mcap"));
    let mut child = start_long_run(&out);
    let pid = child.id().to_string();
    let kill = std::process::Command::new("kill")
        .args([format!("-{signal}").as_str(), &pid])
        .status()
        .expect("run kill");
    assert!(kill.success());
    // No wall-clock limit: the run stops at its next chunk boundary, however slow.
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(code), "SIG{signal}");

    let bytes = std::fs::read(&out.path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .expect("summary reads")
        .expect("an interrupted run finishes its file");
    assert!(!summary.chunk_indexes.is_empty());
    let stats = summary.stats.expect("statistics");
    let strict: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .collect::<Result<_, _>>()
        .expect("every message reads, end magic included");
    assert_eq!(strict.len() as u64, stats.message_count);
    let texts: Vec<String> = strict
        .iter()
        .filter(|m| m.channel.topic == "/events" || m.channel.topic == "/log")
        .map(|m| String::from_utf8_lossy(&m.data).into_owned())
        .collect();
    assert!(texts.iter().any(|t| t.contains("interrupted")), "{texts:?}");
    let last_t = strict
        .iter()
        .filter(|m| m.channel.topic == "/energy")
        .map(|m| m.log_time)
        .max()
        .unwrap();
    assert!(
        last_t > 1_000_000_000 && last_t < 30_000_000_000,
        "{last_t} ns"
    );
    let meta = summary
        .metadata_indexes
        .iter()
        .map(|m| m.name.as_str())
        .collect::<Vec<_>>();
    assert!(meta.contains(&"hoopsim"), "{meta:?}");
}

/// Spawns `hoopsim ARGS` in `dir` with a net whose fold takes over a minute (11 029
/// elements: `net.subdivision = 16`, 78 s on the developer VM), waits until it says it is
/// folding, lets the fold run a moment and sends `signal`. Returns (exit code, stderr).
fn signal_mid_fold(dir: &std::path::Path, args: &[&str], signal: i32) -> (Option<i32>, String) {
    use std::io::{BufRead, BufReader, Read};
    let mut child = binary()
        .current_dir(dir)
        .args(args)
        .args(["--set", "net.subdivision=16"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn hoopsim");
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut said = String::new();
    loop {
        let mut line = String::new();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "hoopsim ended before it folded: {said}"
        );
        said.push_str(&line);
        if line.contains("folding the antenna") {
            break;
        }
    }
    // Into the fold (its first macro steps), far from its end.
    std::thread::sleep(Duration::from_millis(500));
    unsafe { libc::kill(child.id() as i32, signal) };
    err.read_to_string(&mut said).unwrap();
    (child.wait().unwrap().code(), said)
}

/// A fine net's fold takes minutes before the first deployment step: a signal during it
/// must end the command as promptly as one during the run loop (the fold loop polls the
/// stop flag every macro step), with exit 128 + signal, the recording finished and
/// saying why it is empty, and no partial fold cached or written. Both commands that
/// fold: `run` (SIGINT, recording and fold cache) and `fold` (SIGTERM, state output).
#[test]
fn a_signal_during_the_fold_stops_it_and_keeps_nothing_partial() {
    let dir = TempPath::new("fold-signal");
    std::fs::create_dir_all(&dir.path).unwrap();
    let jiang = scenario("jiang2020.toml");
    let (code, said) = signal_mid_fold(
        &dir.path,
        &["run", &jiang, "--until", "1", "--out", "r.mcap"],
        libc::SIGINT,
    );
    assert_eq!(code, Some(130), "{said}");
    assert!(
        said.contains("interrupted by signal 2 during the fold") && !said.contains("folded in"),
        "the fold must stop, not finish: {said}"
    );
    assert!(!said.contains("error:"), "a signal is no error: {said}");
    let cache = dir.path.join("out").join("jiang2020.fold.state");
    assert!(!cache.exists(), "a partial fold was cached");
    let rec = dir.path.join("r.mcap");
    let msgs = crate::common::messages(&rec);
    assert!(
        msgs.iter()
            .any(|m| m.topic == "/events" && m.json().to_string().contains("during the fold")),
        "the recording says why it holds no deployment"
    );
    let summary = crate::common::metadata_record(&rec, "summary");
    assert_eq!(summary["outcome"], "interrupted", "{summary:?}");
    assert_eq!(summary["interrupted_in"], "fold", "{summary:?}");
    assert_eq!(summary["signal"], "2", "{summary:?}");

    let (code, said) = signal_mid_fold(
        &dir.path,
        &["fold", &jiang, "--out", "f.state"],
        libc::SIGTERM,
    );
    assert_eq!(code, Some(143), "{said}");
    assert!(
        said.contains("interrupted by signal 15 during the fold"),
        "{said}"
    );
    assert!(
        !dir.path.join("f.state").exists(),
        "a partial fold was written"
    );
}
