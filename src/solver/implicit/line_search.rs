//! Newton's globalization on the residual norm (newton.rs), as a small state machine
//! judged once per residual evaluation, so that its rules are tested by themselves:
//! backtracking, the energy-momentum scheme's watchdog step, and generalized-alpha's
//! frozen tension-only set.
//!
//! - Backtracking: a correction that does not reduce the residual norm (Armijo factor
//!   1e-4 lambda) is halved back towards the last accepted iterate (the base), down to
//!   1/64 (generalized-alpha) or 1/256 (energy-momentum); past that Newton goes on from
//!   the last trial point.
//! - Stale direction (energy-momentum): a direction solved with a reused factor assembled
//!   elsewhere need not descend; one that fails sends Newton back to its base with a
//!   fresh tangent there.
//! - Frozen set (generalized-alpha): a full step that fails is the active set of
//!   tension-only elements switching (the force has a kink at eps = 0, and with
//!   Kelvin-Voigt damping a jump, which has no root between the sets): the set is frozen
//!   where the base has it and Newton solves that smooth problem from the base.
//! - Watchdog (energy-momentum; Chamberlain et al. 1982): a full step from a fresh
//!   tangent that does not reduce the residual is taken anyway, once per base, and judged
//!   one iteration later against the base it left; no better there, Newton goes back to
//!   that base and halves. Why: on a slack net a cord the step draws taut has no axial
//!   stiffness in the tangent (none below the kink, and the discrete gradient's slope is
//!   zero at it), so the full step lands just past where the cord tightens, and the cord's
//!   stiff overstretch makes the residual there large although the solution is close;
//!   halving back crept towards it by one bisection per iteration, each with a new
//!   factorization (Kevlar net, subdivision 8: 13 iterations and 5 factorizations per
//!   step; with the watchdog 9 and 3.8, README "Energy-momentum scheme"). One Newton step
//!   from the trial point, where the cord's stiffness is seen, lands near the solution.

/// Armijo factor of the sufficient-decrease test.
const ARMIJO: f64 = 1e-4;
/// Smallest backtracking fraction before Newton goes on from the trial point.
const MIN_LAMBDA: [f64; 2] = [1.0 / 64.0, 1.0 / 256.0];
/// Smallest fraction an iterate past the element energy limit is halved to.
const MIN_LAMBDA_ENERGY_LIMIT: f64 = 1.0 / 1024.0;

/// An accepted iterate: the free slots' algorithmic accelerations, the residual norm^2
/// there and the Newton correction solved from it.
pub struct Base {
    /// Accelerations per slot.
    pub a: Vec<[f64; 3]>,
    /// Residual norm^2.
    pub norm2: f64,
    /// Correction, in the free-DOF order.
    pub d: Vec<f64>,
}

/// What Newton does with the iterate just evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// Solve from it; `refresh`: assemble and factor the tangent there first.
    Solve {
        /// Whether the judgement asks for a fresh factor.
        refresh: bool,
    },
    /// Move to base.a + lambda base.d and evaluate again, with a fresh tangent.
    Retreat {
        /// Fraction of the base's correction.
        lambda: f64,
    },
    /// Freeze the tension-only set where the base has it, then evaluate the base again
    /// (lambda 0) with a fresh tangent.
    FreezeAndRetreat,
}

/// The line search's state over one step's Newton iterations.
pub struct LineSearch {
    energy_momentum: bool,
    base: Option<Base>,
    lambda: f64,
    base_fresh: bool,
    watchdog: Option<Base>,
    watchdog_spent: bool,
}

impl LineSearch {
    /// A step's start (no base yet) on the energy-momentum scheme or generalized-alpha.
    pub fn new(energy_momentum: bool) -> LineSearch {
        LineSearch {
            energy_momentum,
            base: None,
            lambda: 1.0,
            base_fresh: false,
            watchdog: None,
            watchdog_spent: false,
        }
    }

    /// The base Newton retreats towards (set whenever a verdict says Retreat).
    pub fn base(&self) -> &Base {
        self.base.as_ref().expect("a retreat has a base")
    }

    /// Judges the iterate just evaluated (residual norm^2 `norm2`; `frozen`: the step's
    /// tension-only set is frozen already).
    pub fn judge(&mut self, norm2: f64, frozen: bool) -> Verdict {
        if let Some(w) = &self.watchdog {
            if norm2 <= (1.0 - ARMIJO) * w.norm2 {
                self.watchdog = None;
                return Verdict::Solve { refresh: false };
            }
            return self.fall_back();
        }
        let worse = |b: &Base, lambda: f64| norm2 > (1.0 - ARMIJO * lambda) * b.norm2;
        if self.energy_momentum
            && self.base_fresh
            && self.lambda == 1.0
            && !self.watchdog_spent
            && self.base.as_ref().is_some_and(|b| worse(b, 1.0))
        {
            self.watchdog = self.base.take();
            return Verdict::Solve { refresh: true };
        }
        let min_lambda = MIN_LAMBDA[self.energy_momentum as usize];
        let Some(b) = &self.base else {
            return Verdict::Solve { refresh: false };
        };
        if !(worse(b, self.lambda)
            && (self.lambda > min_lambda || (!frozen && !self.energy_momentum)))
        {
            return Verdict::Solve { refresh: false };
        }
        if self.energy_momentum && !self.base_fresh {
            self.lambda = 0.0;
            Verdict::Retreat { lambda: 0.0 }
        } else if !frozen && !self.energy_momentum {
            self.lambda = 0.0;
            Verdict::FreezeAndRetreat
        } else {
            self.lambda *= 0.5;
            Verdict::Retreat {
                lambda: self.lambda,
            }
        }
    }

    /// The iterate went past the element energy limit (no residual): where to retreat,
    /// or None when the step has failed (no base, or halved to 1/1024 already).
    pub fn energy_limit(&mut self) -> Option<f64> {
        if self.watchdog.is_some() {
            return match self.fall_back() {
                Verdict::Retreat { lambda } => Some(lambda),
                _ => unreachable!("fall_back retreats"),
            };
        }
        if self.base.is_some() && self.lambda > MIN_LAMBDA_ENERGY_LIMIT {
            self.lambda *= 0.5;
            return Some(self.lambda);
        }
        None
    }

    /// Newton solved correction `d` at iterate `a` (residual norm^2 `norm2`), with a
    /// factor assembled there when `fresh`: that iterate is the new base.
    pub fn accepted(&mut self, a: Vec<[f64; 3]>, norm2: f64, d: Vec<f64>, fresh: bool) {
        if self.watchdog.is_none() {
            // Reached by a decrease (or by a watchdog that paid off): a new try.
            self.watchdog_spent = false;
        }
        self.base = Some(Base { a, norm2, d });
        self.base_fresh = fresh;
        self.lambda = 1.0;
    }

    /// The watchdog's trial failed: back to the base it left, half its step.
    fn fall_back(&mut self) -> Verdict {
        self.base = self.watchdog.take();
        self.watchdog_spent = true;
        self.lambda = 0.5;
        Verdict::Retreat { lambda: 0.5 }
    }
}

#[cfg(test)]
mod tests {
    use super::{LineSearch, Verdict};

    const SOLVE: Verdict = Verdict::Solve { refresh: false };

    fn accept(ls: &mut LineSearch, norm: f64, fresh: bool) {
        ls.accepted(vec![[norm; 3]], norm * norm, vec![1.0; 3], fresh);
    }

    #[test]
    fn a_decrease_is_solved_from_and_an_increase_halved() {
        for em in [false, true] {
            let mut ls = LineSearch::new(em);
            // No base yet: the predictor is solved from.
            assert_eq!(ls.judge(1.0, false), SOLVE);
            accept(&mut ls, 1.0, true);
            assert_eq!(ls.judge(0.25, false), SOLVE, "em {em}");
            accept(&mut ls, 0.5, true);
            // A stale direction (factor from elsewhere) that fails: back to the base
            // (energy-momentum), or the set frozen (generalized-alpha).
            accept(&mut ls, 0.5, false);
            let v = ls.judge(1.0, false);
            if em {
                assert_eq!(v, Verdict::Retreat { lambda: 0.0 });
            } else {
                assert_eq!(v, Verdict::FreezeAndRetreat);
                // Frozen: plain halving down to 1/64, then on from the trial point.
                assert_eq!(ls.judge(1.0, true), SOLVE, "lambda 0 is not above 1/64");
                accept(&mut ls, 0.5, true);
                let mut lambdas = Vec::new();
                while let Verdict::Retreat { lambda } = ls.judge(1.0, true) {
                    lambdas.push(lambda);
                }
                assert_eq!(lambdas, [0.5, 0.25, 0.125, 0.0625, 0.03125, 0.015625]);
            }
        }
    }

    #[test]
    fn the_watchdog_takes_one_failed_full_step_per_base_and_judges_it_against_that_base() {
        let mut ls = LineSearch::new(true);
        accept(&mut ls, 1.0, true);
        // The full step raised the residual: taken anyway, with a fresh tangent there.
        assert_eq!(ls.judge(4.0, false), Verdict::Solve { refresh: true });
        accept(&mut ls, 2.0, true);
        // One iteration later, below the watchdog's base (1.0), not its own (4.0): kept.
        assert_eq!(ls.judge(0.9, false), SOLVE);
        accept(&mut ls, 0.9f64.sqrt(), true);
        // Paid off: the next base has its own try.
        assert_eq!(ls.judge(5.0, false), Verdict::Solve { refresh: true });
        accept(&mut ls, 5f64.sqrt(), true);
        // This time the iterate after the trial is worse than the base the trial left
        // (0.9): back to that base, half its step.
        assert_eq!(ls.judge(0.95, false), Verdict::Retreat { lambda: 0.5 });
        assert!((ls.base().norm2 - 0.9).abs() < 1e-15);
        // No second watchdog for that base: plain halving, down to 1/256.
        let mut lambdas = Vec::new();
        while let Verdict::Retreat { lambda } = ls.judge(2.0, false) {
            lambdas.push(lambda);
        }
        assert_eq!(lambdas.len(), 7, "{lambdas:?}");
        assert_eq!(*lambdas.last().unwrap(), 1.0 / 256.0);
    }

    #[test]
    fn generalized_alpha_has_no_watchdog_and_the_energy_limit_halves_to_1_1024() {
        let mut ls = LineSearch::new(false);
        accept(&mut ls, 1.0, true);
        assert_eq!(ls.judge(4.0, false), Verdict::FreezeAndRetreat);
        // Past the energy limit with no base: failed.
        assert_eq!(LineSearch::new(false).energy_limit(), None);
        let mut ls = LineSearch::new(false);
        accept(&mut ls, 1.0, true);
        let mut n = 0;
        while ls.energy_limit().is_some() {
            n += 1;
        }
        assert_eq!(n, 10, "1/2 .. 1/1024");
        // A watchdog trial past the energy limit: back to the base it left, half.
        let mut ls = LineSearch::new(true);
        accept(&mut ls, 1.0, true);
        assert_eq!(ls.judge(4.0, false), Verdict::Solve { refresh: true });
        accept(&mut ls, 2.0, true);
        assert_eq!(ls.energy_limit(), Some(0.5));
        assert_eq!(ls.base().norm2, 1.0);
    }
}
