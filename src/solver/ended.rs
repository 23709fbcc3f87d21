//! How a run loop ended (its own module so that the outcome metrics and the summary can
//! both name it without importing each other).

use super::backend::Divergence;

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Reached the end time.
    Completed,
    /// Stopped by an unphysical step.
    Diverged(Divergence),
    /// Stopped by Ctrl-C.
    Interrupted,
}

impl Outcome {
    /// In one word: "completed", "interrupted" or "diverged".
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Interrupted => "interrupted",
            Outcome::Diverged(_) => "diverged",
        }
    }
}
