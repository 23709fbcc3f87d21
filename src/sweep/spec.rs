//! The sweep file (`hoopsim sweep SWEEP.toml`): a base scenario, fixed overrides, grid
//! parameters and random draws, expanded into numbered variants, each a list of `--set`
//! overrides of the base. The expansion is a pure function of the file: variant i has the
//! same overrides whatever the core count, the shard or the order of running.

use crate::scenario::{ScenarioError, SetOverride};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// `sweep.toml` as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Base scenario, relative to the sweep file.
    pub base: PathBuf,
    /// Random samples per grid point (default 1).
    #[serde(default = "one")]
    pub samples: usize,
    /// Seed of the random draws.
    #[serde(default)]
    pub seed: u64,
    /// Overrides applied to every variant (`key = value`, dotted keys).
    #[serde(default)]
    pub set: toml::Table,
    /// Grid parameters (all combinations).
    #[serde(default)]
    pub grid: Vec<GridParam>,
    /// Random parameters (drawn per variant).
    #[serde(default)]
    pub random: Vec<RandomParam>,
}

fn one() -> usize {
    1
}

/// `[[grid]]`: a key and its values (a list or an evenly spaced range).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridParam {
    /// Scenario key (dotted, as for `--set`).
    pub key: String,
    /// Explicit values.
    pub values: Option<Vec<toml::Value>>,
    /// `[start, stop, count]`: count values from start to stop inclusive.
    pub range: Option<[f64; 3]>,
}

/// `[[random]]`: a key drawn from a distribution, once per variant, or `per` independent
/// draws as a list (vector-valued keys such as drive.friction_scatter).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomParam {
    /// Scenario key.
    pub key: String,
    /// "uniform" (low, high), "normal" (mean, std) or "lognormal" (mu, sigma of ln x).
    pub dist: String,
    /// Lower bound (uniform).
    pub low: Option<f64>,
    /// Upper bound (uniform).
    pub high: Option<f64>,
    /// Mean (normal) or mean of ln x (lognormal).
    pub mean: Option<f64>,
    /// Standard deviation (normal) or of ln x (lognormal).
    pub std: Option<f64>,
    /// Draw a list of this many independent values instead of one.
    pub per: Option<usize>,
}

/// One variant: its number and its overrides of the base scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// Number (0-based), the row order of the table.
    pub id: usize,
    /// The swept values (grid and random), in parameter order.
    pub swept: Vec<SetOverride>,
}

/// A parsed, validated and expanded sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// Base scenario path.
    pub base: PathBuf,
    /// Base scenario text.
    pub base_text: String,
    /// Overrides every variant gets.
    pub fixed: Vec<SetOverride>,
    /// Swept keys, in column order.
    pub keys: Vec<String>,
    /// The variants.
    pub variants: Vec<Variant>,
}

fn err(key: &str, msg: impl Into<String>) -> ScenarioError {
    ScenarioError::new(format!("sweep.{key}"), msg)
}

/// Dotted keys of a table of fixed overrides (`[set] simulation.duration = 3`).
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<SetOverride>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => flatten(&key, sub, out),
            v => out.push(SetOverride {
                key,
                value: v.to_string(),
            }),
        }
    }
}

/// splitmix64: the stream of one variant's draws, seeded by (seed, variant, parameter).
struct Stream(u64);

impl Stream {
    fn new(seed: u64, variant: usize, param: usize) -> Stream {
        let mut s = Stream(seed ^ 0x9E37_79B9_7F4A_7C15);
        s.0 =
            s.0.wrapping_add((variant as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
        s.0 =
            s.0.wrapping_add((param as u64).wrapping_mul(0x8CB9_2BA7_2F3D_8DD7));
        s
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1): 53 random bits, never 0.
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller, one value per pair of uniforms).
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

impl RandomParam {
    fn check(&self, i: usize) -> Result<(), ScenarioError> {
        let k = format!("random[{i}]");
        let need = |name: &str, v: Option<f64>| {
            v.filter(|x| x.is_finite())
                .ok_or_else(|| err(&format!("{k}.{name}"), "missing or not finite"))
        };
        match self.dist.as_str() {
            "uniform" => {
                let (lo, hi) = (need("low", self.low)?, need("high", self.high)?);
                if hi < lo {
                    return Err(err(
                        &format!("{k}.high"),
                        format!("{hi} is below low = {lo}"),
                    ));
                }
            }
            "normal" | "lognormal" => {
                need("mean", self.mean)?;
                if need("std", self.std)? < 0.0 {
                    return Err(err(&format!("{k}.std"), "must be >= 0"));
                }
            }
            d => {
                return Err(err(
                    &format!("{k}.dist"),
                    format!("`{d}`; use uniform, normal or lognormal"),
                ));
            }
        }
        if self.per == Some(0) {
            return Err(err(&format!("{k}.per"), "must be >= 1"));
        }
        Ok(())
    }

    fn draw(&self, s: &mut Stream) -> f64 {
        match self.dist.as_str() {
            "uniform" => {
                let (lo, hi) = (self.low.unwrap_or(0.0), self.high.unwrap_or(1.0));
                lo + (hi - lo) * s.uniform()
            }
            "normal" => self.mean.unwrap_or(0.0) + self.std.unwrap_or(0.0) * s.normal(),
            _ => (self.mean.unwrap_or(0.0) + self.std.unwrap_or(0.0) * s.normal()).exp(),
        }
    }

    /// The value of variant `variant` as TOML text (shortest round-trip numbers).
    fn value(&self, seed: u64, variant: usize, param: usize) -> String {
        let mut s = Stream::new(seed, variant, param);
        match self.per {
            None => format!("{:?}", self.draw(&mut s)),
            Some(n) => {
                let v: Vec<String> = (0..n).map(|_| format!("{:?}", self.draw(&mut s))).collect();
                format!("[{}]", v.join(", "))
            }
        }
    }
}

impl GridParam {
    fn values(&self, i: usize) -> Result<Vec<String>, ScenarioError> {
        let k = format!("grid[{i}]");
        match (&self.values, self.range) {
            (Some(v), None) if !v.is_empty() => Ok(v.iter().map(|x| x.to_string()).collect()),
            (None, Some([a, b, n])) => {
                if !(a.is_finite() && b.is_finite() && n >= 1.0 && n.fract() == 0.0) {
                    return Err(err(
                        &format!("{k}.range"),
                        "[start, stop, count]: finite ends and a whole count >= 1",
                    ));
                }
                let n = n as usize;
                Ok((0..n)
                    .map(|j| {
                        let t = if n == 1 {
                            0.0
                        } else {
                            j as f64 / (n - 1) as f64
                        };
                        format!("{:?}", a + (b - a) * t)
                    })
                    .collect())
            }
            _ => Err(err(
                &k,
                "give either values = [...] (non-empty) or range = [start, stop, count]",
            )),
        }
    }
}

/// Reads, validates and expands a sweep file.
pub fn load_sweep(path: &Path) -> Result<Sweep, ScenarioError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ScenarioError::new("file", format!("cannot read {}: {e}", path.display())))?;
    let file: SweepFile =
        toml::from_str(&text).map_err(|e| ScenarioError::new("sweep", e.message().to_string()))?;
    let base = path.parent().unwrap_or(Path::new(".")).join(&file.base);
    let base_text = std::fs::read_to_string(&base)
        .map_err(|e| err("base", format!("cannot read {}: {e}", base.display())))?;
    expand(file, base, base_text)
}

/// Expands a parsed sweep: grid points in row-major order (the first grid parameter
/// slowest), `samples` random draws at each.
pub fn expand(file: SweepFile, base: PathBuf, base_text: String) -> Result<Sweep, ScenarioError> {
    if file.samples == 0 {
        return Err(err("samples", "must be >= 1"));
    }
    let mut fixed = Vec::new();
    flatten("", &file.set, &mut fixed);
    let grids: Vec<Vec<String>> = file
        .grid
        .iter()
        .enumerate()
        .map(|(i, g)| g.values(i))
        .collect::<Result<_, _>>()?;
    for (i, r) in file.random.iter().enumerate() {
        r.check(i)?;
    }
    let points: usize = grids.iter().map(Vec::len).product();
    let total = points
        .checked_mul(file.samples)
        .filter(|n| *n <= 10_000_000)
        .ok_or_else(|| err("samples", "the sweep would have more than 1e7 variants"))?;
    let mut keys: Vec<String> = file.grid.iter().map(|g| g.key.clone()).collect();
    keys.extend(file.random.iter().map(|r| r.key.clone()));
    let mut variants = Vec::with_capacity(total);
    for id in 0..total {
        let (mut point, mut swept) = (id / file.samples, Vec::new());
        let mut idx = vec![0; grids.len()];
        for g in (0..grids.len()).rev() {
            idx[g] = point % grids[g].len();
            point /= grids[g].len();
        }
        for (g, p) in file.grid.iter().enumerate() {
            swept.push(SetOverride {
                key: p.key.clone(),
                value: grids[g][idx[g]].clone(),
            });
        }
        for (r, p) in file.random.iter().enumerate() {
            swept.push(SetOverride {
                key: p.key.clone(),
                value: p.value(file.seed, id, r),
            });
        }
        variants.push(Variant { id, swept });
    }
    Ok(Sweep {
        base,
        base_text,
        fixed,
        keys,
        variants,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> Result<Sweep, ScenarioError> {
        let file: SweepFile = toml::from_str(text).unwrap();
        expand(file, "base.toml".into(), String::new())
    }

    #[test]
    fn grid_times_samples_in_row_major_order() {
        let s = sweep(
            "base = 'b.toml'\nsamples = 2\n[[grid]]\nkey = 'a'\nvalues = [1, 2]\n[[grid]]\nkey = 'b'\nrange = [0.0, 1.0, 3]\n[[random]]\nkey = 'c'\ndist = 'uniform'\nlow = 2.0\nhigh = 3.0\n",
        )
        .unwrap();
        assert_eq!(s.variants.len(), 12);
        assert_eq!(s.keys, ["a", "b", "c"]);
        let v = |i: usize, k: usize| s.variants[i].swept[k].value.clone();
        assert_eq!((v(0, 0), v(0, 1)), ("1".into(), "0.0".into()));
        assert_eq!((v(1, 0), v(1, 1)), ("1".into(), "0.0".into()));
        assert_eq!((v(2, 0), v(2, 1)), ("1".into(), "0.5".into()));
        assert_eq!((v(11, 0), v(11, 1)), ("2".into(), "1.0".into()));
        for var in &s.variants {
            let c: f64 = var.swept[2].value.parse().unwrap();
            assert!((2.0..3.0).contains(&c));
        }
        // Same file, same draws.
        let again = sweep(
            "base = 'b.toml'\nsamples = 2\n[[grid]]\nkey = 'a'\nvalues = [1, 2]\n[[grid]]\nkey = 'b'\nrange = [0.0, 1.0, 3]\n[[random]]\nkey = 'c'\ndist = 'uniform'\nlow = 2.0\nhigh = 3.0\n",
        )
        .unwrap();
        assert_eq!(s.variants, again.variants);
    }

    #[test]
    fn draws_have_their_moments() {
        // 20000 draws: the sample mean of a normal(1, 0.5) is within 4 standard errors
        // (4 * 0.5 / sqrt(20000) = 0.014) of 1; lognormal(0, 0.25) has mean exp(0.25^2/2).
        let s = sweep("base = 'b.toml'\nsamples = 20000\nseed = 7\n[[random]]\nkey = 'n'\ndist = 'normal'\nmean = 1.0\nstd = 0.5\n[[random]]\nkey = 'l'\ndist = 'lognormal'\nmean = 0.0\nstd = 0.25\nper = 3\n").unwrap();
        let n: Vec<f64> = s
            .variants
            .iter()
            .map(|v| v.swept[0].value.parse().unwrap())
            .collect();
        let mean = n.iter().sum::<f64>() / n.len() as f64;
        let var = n.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n.len() as f64;
        assert!((mean - 1.0).abs() < 0.014, "{mean}");
        assert!((var.sqrt() - 0.5).abs() < 0.01, "{var}");
        let l: Vec<f64> = s
            .variants
            .iter()
            .flat_map(|v| {
                let t: toml::Table = toml::from_str(&format!("x = {}", v.swept[1].value)).unwrap();
                t["x"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_float().unwrap())
                    .collect::<Vec<_>>()
            })
            .collect();
        assert_eq!(l.len(), 60000);
        let lm = l.iter().sum::<f64>() / l.len() as f64;
        // sd of the lognormal ~ 0.26; 4 standard errors over 60000 draws: 0.0043.
        assert!((lm - (0.25f64 * 0.25 / 2.0).exp()).abs() < 0.0043, "{lm}");
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = sweep("base = 'b'\n[[grid]]\nkey = 'a'\n").unwrap_err();
        assert_eq!(e.key, "sweep.grid[0]");
        let e = sweep("base = 'b'\n[[random]]\nkey = 'a'\ndist = 'cauchy'\n").unwrap_err();
        assert_eq!(e.key, "sweep.random[0].dist");
        let e =
            sweep("base = 'b'\n[[random]]\nkey = 'a'\ndist = 'uniform'\nlow = 2.0\nhigh = 1.0\n")
                .unwrap_err();
        assert_eq!(e.key, "sweep.random[0].high");
    }
}
