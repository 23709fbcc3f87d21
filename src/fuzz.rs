//! A seeded mutation fuzzer for scenario input, on stable Rust with no extra crate: it
//! mutates the shipped scenarios (structured edits of the parsed TOML and raw text edits)
//! and runs each case through parse, validation, the model build and the `check` report,
//! exactly as `hoopsim check` does. A case passes when it ends in `Ok` (exit 0) or a
//! [`ScenarioError`](crate::scenario::ScenarioError) (exit 2); a panic, any other error, a
//! non-finite number in the report or a case slower than the time limit is a failure.
//! State files are fuzzed too: mutated bytes of a valid state must parse or be refused.
//!
//! The short run is a test (tests/cli/fuzz.rs); the long run is
//! `cargo run --release --example fuzz -- --cases 1000000` (README, "Fuzzing").

use crate::error::HoopError;
use crate::solver::run::{Overrides, Prepared};
use std::time::{Duration, Instant};

/// SplitMix64: small, fast, and the same sequence on every platform for a seed.
pub struct Rng(u64);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^ (z >> 31)
    }
    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    /// True with probability p.
    pub fn chance(&mut self, p: f64) -> bool {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
}

/// Floats a careless or hostile user types: zeros, signs, subnormals, the extremes of f64,
/// non-finite literals, and near-limits of the stated ranges.
const EXTREME_FLOATS: &[f64] = &[
    0.0,
    -0.0,
    -1.0,
    1.0,
    5e-324,
    1e-320,
    1e-300,
    1e-151,
    1e-150,
    1e-30,
    1e-9,
    0.5,
    2.0,
    1e9,
    1e30,
    1e150,
    1e151,
    1e300,
    1e308,
    f64::MAX,
    f64::MIN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
];

/// Integers likewise (element counts, cells, substeps, modes, threads).
const EXTREME_INTS: &[i64] = &[0, 1, 2, 3, 7, 64, -1, 1025, 100_000, i64::MAX, i64::MIN];

/// The cases of one fuzz run and what they gave.
#[derive(Clone, Debug, Default)]
pub struct FuzzStats {
    /// Cases run.
    pub cases: u64,
    /// Cases accepted (check would exit 0).
    pub accepted: u64,
    /// Cases refused with a scenario error (exit 2).
    pub refused: u64,
    /// Cases skipped because they mesh more elements than the run's cap (their cost is
    /// the memory estimate's to bound, not this harness's).
    pub skipped_large: u64,
    /// State-file cases (mutated bytes parsed or refused).
    pub state_cases: u64,
    /// Slowest case, wall time [s].
    pub slowest: f64,
    /// Slowest case, CPU time of the process [s] (what the time limit applies to: on a
    /// loaded machine, or under `nice`, the wall time says more of the others than of
    /// the case).
    pub slowest_cpu: f64,
    /// Failures: the case text and what went wrong (panic message, error, time).
    pub failures: Vec<(String, String)>,
}

/// Settings of a fuzz run.
#[derive(Clone, Debug)]
pub struct FuzzConfig {
    /// First seed; case i uses seed + i, so any case is reproducible alone.
    pub seed: u64,
    /// Number of cases.
    pub cases: u64,
    /// Scenario texts to mutate (name, text).
    pub corpus: Vec<(String, String)>,
    /// Relative weight of each corpus entry (e.g. the 30 m antenna rarely: it is slow).
    pub weights: Vec<u32>,
    /// Cases meshing more elements than this are skipped and counted.
    pub max_elements: usize,
    /// A case taking longer than this fails.
    pub time_limit: Duration,
    /// Index of the first case (a range of a long run can be rerun alone).
    pub first: u64,
}

/// CPU time used by this process so far [s] (0 where it cannot be read).
pub(crate) fn process_cpu_seconds() -> f64 {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: clock_gettime writes one timespec.
        if unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) } == 0 {
            return ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9;
        }
    }
    0.0
}

/// Rough element count of a scenario text (cables times elements, plus the generated
/// net of an antenna), to skip cases that would only exercise allocation.
fn rough_elements(t: &toml::Table) -> usize {
    let mut n = 0usize;
    if let Some(toml::Value::Array(cables)) = t.get("cable") {
        for c in cables {
            let e = c.get("elements").and_then(|v| v.as_integer()).unwrap_or(1);
            let p = c
                .get("points")
                .and_then(|v| v.as_array())
                .map_or(2, |a| a.len());
            n = n.saturating_add((e.max(0) as usize).saturating_mul(p.saturating_sub(1)));
        }
    }
    if let Some(truss) = t.get("truss") {
        let cells = truss.get("cells").and_then(|v| v.as_integer()).unwrap_or(0);
        let net = t.get("net");
        let sub = net
            .and_then(|v| v.get("subdivision"))
            .and_then(|v| v.as_integer())
            .unwrap_or(1);
        let tie = net
            .and_then(|v| v.get("tie_elements"))
            .and_then(|v| v.as_integer())
            .unwrap_or(1);
        let (c, s, k) = (
            cells.max(0) as usize,
            sub.max(0) as usize,
            tie.max(0) as usize,
        );
        n = n.saturating_add(
            c.saturating_mul(s)
                .saturating_mul(s)
                .saturating_mul(k.max(1))
                .saturating_mul(8),
        );
    }
    n
}

/// Every leaf (path to a non-table value) of a TOML table, for picking one to mutate.
fn leaves(v: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                path.push(k.clone());
                leaves(x, path, out);
                path.pop();
            }
        }
        toml::Value::Array(a) if a.iter().any(|x| x.is_table()) => {
            for (i, x) in a.iter().enumerate() {
                path.push(format!("#{i}"));
                leaves(x, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn get_mut<'a>(v: &'a mut toml::Value, path: &[String]) -> Option<&'a mut toml::Value> {
    let mut cur = v;
    for p in path {
        cur = match p.strip_prefix('#') {
            Some(i) => cur.as_array_mut()?.get_mut(i.parse::<usize>().ok()?)?,
            None => cur.as_table_mut()?.get_mut(p)?,
        };
    }
    Some(cur)
}

/// A new value for a leaf: an extreme of its kind, a scaled number, or another kind.
fn mutate_value(rng: &mut Rng, v: &toml::Value) -> toml::Value {
    use toml::Value as V;
    let extreme_float = |rng: &mut Rng| EXTREME_FLOATS[rng.below(EXTREME_FLOATS.len())];
    match v {
        V::Float(x) => match rng.below(4) {
            0 => V::Float(extreme_float(rng)),
            1 => V::Float(x * 10f64.powi(rng.below(601) as i32 - 300)),
            2 => V::Float(-x),
            _ => V::Integer(rng.next_u64() as i64 >> rng.below(64)),
        },
        V::Integer(i) => match rng.below(4) {
            0 => V::Integer(EXTREME_INTS[rng.below(EXTREME_INTS.len())]),
            1 => V::Integer(i.saturating_mul(1 << rng.below(20))),
            2 => V::Float(extreme_float(rng)),
            _ => V::Integer(i.saturating_sub(1)),
        },
        V::Boolean(b) => V::Boolean(!b),
        V::String(s) => match rng.below(4) {
            0 => V::String(String::new()),
            1 => V::String(format!("{s}x")),
            2 => V::String("\u{0}\u{202e}é".into()),
            _ => V::Float(extreme_float(rng)),
        },
        V::Array(a) => {
            let mut a = a.clone();
            match rng.below(4) {
                0 if !a.is_empty() => {
                    let i = rng.below(a.len());
                    a[i] = mutate_value(rng, &a[i]);
                }
                1 if !a.is_empty() => {
                    a.remove(rng.below(a.len()));
                }
                2 if !a.is_empty() => {
                    let i = rng.below(a.len());
                    a.push(a[i].clone());
                }
                _ => a.clear(),
            }
            V::Array(a)
        }
        V::Datetime(_) | V::Table(_) => V::Float(extreme_float(rng)),
    }
}

/// One structured mutation of the document.
fn mutate_doc(rng: &mut Rng, doc: &mut toml::Value) {
    let mut all = Vec::new();
    leaves(doc, &mut Vec::new(), &mut all);
    match rng.below(10) {
        // Remove a key.
        0 if !all.is_empty() => {
            let p = &all[rng.below(all.len())];
            if let Some((last, parent)) = p.split_last()
                && let Some(t) = get_mut(doc, parent).and_then(|x| x.as_table_mut())
            {
                t.remove(last);
            }
        }
        // Duplicate or drop an entry of an array of tables ([[node]], [[cable]], ...).
        1 => {
            let arrays: Vec<String> = doc
                .as_table()
                .map(|t| {
                    t.iter()
                        .filter(|(_, v)| v.as_array().is_some_and(|a| !a.is_empty()))
                        .map(|(k, _)| k.clone())
                        .collect()
                })
                .unwrap_or_default();
            if !arrays.is_empty() {
                let k = arrays[rng.below(arrays.len())].clone();
                if let Some(a) = doc.get_mut(&k).and_then(|x| x.as_array_mut()) {
                    let i = rng.below(a.len());
                    if rng.chance(0.5) {
                        let e = a[i].clone();
                        a.push(e);
                    } else {
                        a.remove(i);
                    }
                }
            }
        }
        // Add an orphan node, or a load on a node.
        2 => {
            if let Some(t) = doc.as_table_mut() {
                let mut n = toml::Table::new();
                n.insert("name".into(), toml::Value::String("fz".into()));
                let c = EXTREME_FLOATS[rng.below(EXTREME_FLOATS.len())];
                n.insert(
                    "position".into(),
                    toml::Value::Array(vec![toml::Value::Float(c); 3]),
                );
                if let Some(a) = t
                    .entry("node")
                    .or_insert(toml::Value::Array(Vec::new()))
                    .as_array_mut()
                {
                    a.push(toml::Value::Table(n));
                }
            }
        }
        // Change a leaf.
        _ if !all.is_empty() => {
            let p = all[rng.below(all.len())].clone();
            if let Some(v) = get_mut(doc, &p) {
                *v = mutate_value(rng, v);
            }
        }
        _ => {}
    }
}

/// One raw text mutation (exercises the parser and its error messages).
fn mutate_text(rng: &mut Rng, text: &str) -> String {
    let mut b = text.as_bytes().to_vec();
    match rng.below(5) {
        0 if !b.is_empty() => {
            let i = rng.below(b.len());
            b[i] = rng.next_u64() as u8;
        }
        1 => b.truncate(rng.below(b.len() + 1)),
        2 if !b.is_empty() => {
            let i = rng.below(b.len());
            let j = (i + rng.below(200)).min(b.len());
            let chunk = b[i..j].to_vec();
            let at = rng.below(b.len());
            b.splice(at..at, chunk);
        }
        3 => {
            let at = rng.below(b.len() + 1);
            let junk: &[&[u8]] = &[
                b"[[",
                b"=",
                b"\"",
                b"\n[simulation]\n",
                b"\xff\xfe",
                b"1e999",
                b"\0",
            ];
            b.splice(at..at, junk[rng.below(junk.len())].iter().copied());
        }
        _ => {
            // A very long line: messages must cut what they echo.
            let at = rng.below(b.len() + 1);
            b.splice(at..at, std::iter::repeat_n(b'x', 5000));
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

/// Builds the text of case `i` and the CLI overrides it is checked with.
pub fn case(cfg: &FuzzConfig, i: u64) -> (String, Overrides) {
    let mut rng = Rng::new(cfg.seed.wrapping_add(i).wrapping_mul(0x2545f4914f6cdd1d));
    let total: u64 = cfg.weights.iter().map(|&w| w as u64).sum();
    let mut pick = rng.next_u64() % total.max(1);
    let mut which = 0;
    for (k, &w) in cfg.weights.iter().enumerate() {
        if pick < w as u64 {
            which = k;
            break;
        }
        pick -= w as u64;
    }
    let base = &cfg.corpus[which].1;
    let text = if rng.chance(0.15) {
        mutate_text(&mut rng, base)
    } else {
        let mut doc: toml::Value = toml::from_str(base).expect("shipped scenarios parse");
        for _ in 0..1 + rng.below(3) {
            mutate_doc(&mut rng, &mut doc);
        }
        toml::to_string(&doc).unwrap_or_default()
    };
    let mut ov = Overrides::default();
    if rng.chance(0.1) {
        ov.until = Some(EXTREME_FLOATS[rng.below(EXTREME_FLOATS.len())]);
    }
    if rng.chance(0.1) {
        ov.dt = Some(EXTREME_FLOATS[rng.below(EXTREME_FLOATS.len())]);
        ov.force_dt = rng.chance(0.5);
    }
    (text, ov)
}

/// Runs one case as `hoopsim check` would: Ok(true) accepted, Ok(false) refused (exit 2),
/// Err(what) for anything else.
pub fn check_case(text: &str, ov: &Overrides) -> Result<bool, String> {
    match Prepared::from_text(text, ov) {
        Ok(prep) => {
            let report = crate::report::check_report(&prep);
            if report.contains("NaN") {
                return Err(format!("non-finite number in the check report:\n{report}"));
            }
            if report.contains("18446744073709551615") {
                return Err(format!("saturated count in the check report:\n{report}"));
            }
            Ok(true)
        }
        Err(HoopError::Scenario(e)) => {
            if e.key.is_empty() {
                return Err(format!("refusal without a key: {e}"));
            }
            if e.key.len() > 200 {
                return Err(format!("key of {} bytes", e.key.len()));
            }
            if e.message.len() > 1000 {
                return Err(format!("message of {} bytes", e.message.len()));
            }
            Ok(false)
        }
        Err(e) => Err(format!("exit {} error (not 0 or 2): {e}", e.exit_code())),
    }
}

/// Mutated bytes of a state file must parse or be refused, never panic.
fn state_case(rng: &mut Rng) -> Result<(), String> {
    let st = crate::state::SimState::plain_net(7, 1e-4, (0.5, 5000), vec![[1.0, 2.0, 3.0]; 4], 1.0);
    let mut b = st.to_bytes();
    for _ in 0..1 + rng.below(4) {
        match rng.below(3) {
            0 if !b.is_empty() => {
                let i = rng.below(b.len());
                b[i] = rng.next_u64() as u8;
            }
            1 => b.truncate(rng.below(b.len() + 1)),
            _ => b.extend((0..rng.below(16)).map(|_| rng.next_u64() as u8)),
        }
    }
    let _ = crate::state::SimState::from_bytes(&b);
    Ok(())
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

/// Runs the cases; `progress` is called after every case. Panics are caught (and the
/// panic hook silenced for the run); a case over the time limit is recorded as a failure
/// after it ends (a true hang is the caller's watchdog's to catch).
pub fn run(cfg: &FuzzConfig, mut progress: impl FnMut(&FuzzStats)) -> FuzzStats {
    let mut st = FuzzStats::default();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    for i in cfg.first..cfg.first + cfg.cases {
        let start = Instant::now();
        let cpu0 = process_cpu_seconds();
        let mut rng = Rng::new(cfg.seed ^ i.rotate_left(17));
        if rng.chance(0.05) {
            st.state_cases += 1;
            if let Err(p) =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| state_case(&mut rng)))
            {
                st.failures
                    .push((format!("state case {i}"), panic_text(p.as_ref())));
            }
            st.cases += 1;
            progress(&st);
            continue;
        }
        let (text, ov) = case(cfg, i);
        let elements = toml::from_str::<toml::Table>(&text)
            .map(|t| rough_elements(&t))
            .unwrap_or(0);
        if elements > cfg.max_elements {
            st.skipped_large += 1;
            st.cases += 1;
            progress(&st);
            continue;
        }
        let got = std::panic::catch_unwind(|| check_case(&text, &ov));
        let wall = start.elapsed().as_secs_f64();
        let cpu = process_cpu_seconds() - cpu0;
        st.slowest = st.slowest.max(wall);
        st.slowest_cpu = st.slowest_cpu.max(cpu);
        let what = || format!("case {i}\n{ov:?}\n{text}");
        match got {
            Ok(Ok(true)) => st.accepted += 1,
            Ok(Ok(false)) => st.refused += 1,
            Ok(Err(e)) => st.failures.push((what(), e)),
            Err(p) => st
                .failures
                .push((what(), format!("panic: {}", panic_text(p.as_ref())))),
        }
        if cpu > cfg.time_limit.as_secs_f64() {
            st.failures
                .push((what(), format!("took {cpu:.1} s CPU ({wall:.1} s wall)")));
        }
        st.cases += 1;
        progress(&st);
    }
    std::panic::set_hook(hook);
    st
}

/// Scenario texts (name, text) and their draw weights.
pub type Corpus = (Vec<(String, String)>, Vec<u32>);

/// The shipped scenarios (from `dir`) with weights: the antennas are slow to check
/// (0.2 s and 3 s), so they are drawn 1/50 and 1/2000 as often as the cable cases.
pub fn shipped_corpus(dir: &std::path::Path) -> std::io::Result<Corpus> {
    let mut corpus = Vec::new();
    let mut weights = Vec::new();
    let mut names: Vec<_> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    for p in names {
        let name = p
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let w = match name.as_str() {
            "antenna30m" => 1,
            "jiang2020" => 40,
            _ => 2000,
        };
        corpus.push((name, std::fs::read_to_string(&p)?));
        weights.push(w);
    }
    Ok((corpus, weights))
}
