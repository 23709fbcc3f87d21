//! Statistics of a sweep's outcomes: the share of variants that did not lock every cell
//! (the jam probability of a Monte Carlo) with a Wilson score interval, the counts per
//! completion, and empirical quantiles.
//!
//! Wilson, not the normal approximation p +- z sqrt(p(1-p)/n): with 0 or n jams in n runs
//! (a common Monte Carlo result) the normal interval has zero width, the Wilson interval
//! stays honest (0 of 40 gives [0, 0.088] at 95 %).

use super::exec::VariantResult;
use crate::outcome::Completion;

/// z of a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Wilson score interval of a binomial proportion k / n at normal quantile z; (0, 1) for
/// n = 0.
pub fn wilson(k: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / d;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// How the variants of a sweep ended.
#[derive(Clone, Debug, PartialEq)]
pub struct CompletionCounts {
    /// Variants that ran (status "ok").
    pub ran: usize,
    /// Refused before running.
    pub invalid: usize,
    /// Every cell locked.
    pub all_locked: usize,
    /// Stopped short, still moving (out of time).
    pub incomplete: usize,
    /// Stopped short, no progress (jam).
    pub jammed: usize,
    /// Diverged.
    pub diverged: usize,
    /// Net-only runs (no truss, so no cells to lock) that reached their end.
    pub finished: usize,
    /// Stopped by an interrupt before their end.
    pub interrupted: usize,
    /// Variants that ran and did not lock every cell (incomplete + jammed + diverged).
    pub not_locked: usize,
    /// 95 % Wilson interval of not_locked / ran.
    pub not_locked_ci95: (f64, f64),
}

/// Counts the completions of `results`.
pub fn completion_counts(results: &[VariantResult]) -> CompletionCounts {
    let mut c = CompletionCounts {
        ran: 0,
        invalid: 0,
        all_locked: 0,
        incomplete: 0,
        jammed: 0,
        diverged: 0,
        finished: 0,
        interrupted: 0,
        not_locked: 0,
        not_locked_ci95: (0.0, 1.0),
    };
    for r in results {
        let Some(o) = &r.outcomes else {
            c.invalid += 1;
            continue;
        };
        c.ran += 1;
        match o.completion {
            Completion::AllLocked => c.all_locked += 1,
            Completion::Incomplete => c.incomplete += 1,
            Completion::Jammed => c.jammed += 1,
            Completion::Diverged => c.diverged += 1,
            Completion::Finished => c.finished += 1,
            Completion::Interrupted => c.interrupted += 1,
        }
    }
    c.not_locked = c.incomplete + c.jammed + c.diverged;
    c.not_locked_ci95 = wilson(c.not_locked, c.ran, Z95);
    c
}

impl CompletionCounts {
    /// One line: "P(not all locked) = k/n = p (95 % CI lo-hi); all locked a, incomplete b,
    /// ...". A sweep of net-only runs (some finished, none with cells) has no locks to
    /// count: its line is "P(diverged) = k/n ...; finished a, diverged b, ...", so the
    /// header of `distributions.png` and the summary do not report 0 of n "not locked"
    /// for runs that had nothing to lock. Classes with no variant beyond the antenna's
    /// (finished, interrupted) are left out.
    pub fn line(&self) -> String {
        let share = |k: usize| {
            let p = if self.ran > 0 {
                k as f64 / self.ran as f64
            } else {
                f64::NAN
            };
            let (lo, hi) = wilson(k, self.ran, Z95);
            format!("{k}/{} = {p:.3} (95% Wilson CI {lo:.3}-{hi:.3})", self.ran)
        };
        let extra = |name: &str, k: usize| {
            if k > 0 {
                format!(", {name} {k}")
            } else {
                String::new()
            }
        };
        if self.finished > 0 && self.all_locked + self.incomplete + self.jammed == 0 {
            return format!(
                "P(diverged) = {}; finished {}, diverged {}{}, invalid {}",
                share(self.diverged),
                self.finished,
                self.diverged,
                extra("interrupted", self.interrupted),
                self.invalid
            );
        }
        format!(
            "P(not all locked) = {}; all locked {}, incomplete {}, jammed {}, diverged {}{}{}, invalid {}",
            share(self.not_locked),
            self.all_locked,
            self.incomplete,
            self.jammed,
            self.diverged,
            extra("finished", self.finished),
            extra("interrupted", self.interrupted),
            self.invalid
        )
    }
}

/// Empirical quantile of sorted values (linear between order statistics, as numpy's
/// default); None for none.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let h = (sorted.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let (i, f) = (h.floor() as usize, h.fract());
    let next = sorted[(i + 1).min(sorted.len() - 1)];
    Some(sorted[i] + f * (next - sorted[i]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_hand_computed_intervals() {
        // 0 of 40: [0, z^2 / (n + z^2)] = [0, 3.8415 / 43.8415] = [0, 0.08762].
        let (lo, hi) = wilson(0, 40, Z95);
        assert!(lo.abs() < 1e-12, "{lo}");
        assert!((hi - Z95 * Z95 / (40.0 + Z95 * Z95)).abs() < 1e-12, "{hi}");
        assert!((hi - 0.087_62).abs() < 1e-5, "{hi}");
        // 20 of 40: symmetric about 1/2, half width
        // z sqrt(1/160 + z^2/6400) / (1 + z^2/40) = 0.14801.
        let (lo, hi) = wilson(20, 40, Z95);
        assert!((lo + hi - 1.0).abs() < 1e-12);
        assert!(((hi - lo) / 2.0 - 0.148_01).abs() < 1e-5, "{lo} {hi}");
        // k and n - k mirror each other.
        let (a, b) = wilson(3, 17, Z95);
        let (c, d) = wilson(14, 17, Z95);
        assert!((a - (1.0 - d)).abs() < 1e-12 && (b - (1.0 - c)).abs() < 1e-12);
        assert_eq!(wilson(0, 0, Z95), (0.0, 1.0));
    }

    #[test]
    fn quantiles_interpolate_order_statistics() {
        let v = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 1.0), Some(8.0));
        // h = 3 * 0.5 = 1.5: halfway between 2 and 4.
        assert_eq!(quantile(&v, 0.5), Some(3.0));
        assert_eq!(quantile(&[], 0.5), None);
    }

    fn counts(classes: [usize; 6], invalid: usize) -> CompletionCounts {
        let [
            all_locked,
            incomplete,
            jammed,
            diverged,
            finished,
            interrupted,
        ] = classes;
        let ran = classes.iter().sum();
        let not_locked = incomplete + jammed + diverged;
        CompletionCounts {
            ran,
            invalid,
            all_locked,
            incomplete,
            jammed,
            diverged,
            finished,
            interrupted,
            not_locked,
            not_locked_ci95: wilson(not_locked, ran, Z95),
        }
    }

    #[test]
    fn the_line_names_every_class_and_counts_net_only_runs_as_finished() {
        // An antenna sweep: the lock probability, no empty net-only classes.
        let antenna = counts([30, 5, 3, 2, 0, 0], 1).line();
        assert!(
            antenna.starts_with("P(not all locked) = 10/40 = 0.250"),
            "{antenna}"
        );
        assert!(
            antenna.ends_with("all locked 30, incomplete 5, jammed 3, diverged 2, invalid 1"),
            "{antenna}"
        );
        // Net-only runs (no cells): the divergence probability, the finished counted.
        let net = counts([0, 0, 0, 1, 6, 1], 0).line();
        assert!(net.starts_with("P(diverged) = 1/8 = 0.125"), "{net}");
        assert!(
            net.ends_with("finished 6, diverged 1, interrupted 1, invalid 0"),
            "{net}"
        );
        assert!(!net.contains("locked"), "{net}");
        // A mix names the finished beside the antenna classes.
        let mix = counts([2, 0, 0, 0, 3, 0], 0).line();
        assert!(mix.contains("diverged 0, finished 3, invalid 0"), "{mix}");
    }
}
