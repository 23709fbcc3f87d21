//! The contract every net backend (CPU reference, GPU) fulfils, so the schedule and the
//! recorder never know which one runs.

/// Energy bookkeeping of the net [J].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energies {
    /// 1/2 v^T M v.
    pub kinetic: f64,
    /// Elastic strain energy (axial + bending).
    pub strain: f64,
    /// Gravity potential -f_g . q (zero at q = 0).
    pub gravity: f64,
    /// Energy stored in penalty pins.
    pub penalty: f64,
    /// Work done by point loads since t = 0.
    pub work_loads: f64,
    /// Energy dissipated by damping since t = 0 (never negative).
    pub dissipated: f64,
}

impl Energies {
    /// Kinetic + strain + gravity + penalty.
    pub fn mechanical(&self) -> f64 {
        self.kinetic + self.strain + self.gravity + self.penalty
    }
}

/// Tension statistics of one cable group [N].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GroupStats {
    /// Mean over the group's elements of the element mean tension.
    pub mean: f64,
    /// Largest element tension.
    pub max: f64,
    /// Smallest element tension.
    pub min: f64,
}

/// Why a run stopped early: the state stopped being physical.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// Simulated time of the step that failed [s].
    pub time: f64,
    /// Step index.
    pub step: u64,
    /// Element where it was detected.
    pub element: usize,
    /// What was seen.
    pub reason: String,
}

/// The part of an integrator's state beyond (q, v) that a state file must carry for an
/// exact resume: the implicit scheme's algorithmic acceleration, the point where the
/// reused Newton factor was assembled (so a resumed run rebuilds the very same factor)
/// and the solver counters (so the resumed summary reports the whole run).
#[derive(Clone, Debug, PartialEq)]
pub struct SchemeSnapshot {
    /// Algorithmic acceleration per slot.
    pub a: Vec<[f64; 3]>,
    /// Where the current factor was assembled; None when no factor is held.
    pub tangent: Option<TangentPoint>,
    /// Steps, Newton iterations, factorizations, most iterations in a step, steps with a
    /// frozen active set, steps split after a failed Newton solve.
    pub counters: [u64; 6],
}

/// The state a Newton matrix was assembled at.
#[derive(Clone, Debug, PartialEq)]
pub struct TangentPoint {
    /// Slot values (at the alpha_f instant).
    pub q: Vec<[f64; 3]>,
    /// Slot rates (at the alpha_f instant).
    pub v: Vec<[f64; 3]>,
    /// The tension-only active set frozen at assembly (per element), if one was.
    pub frozen: Option<Vec<bool>>,
}

/// A net integrator advancing the cable network by explicit substeps.
pub trait NetBackend {
    /// Advances `steps` substeps of the fixed step; stops at the first unphysical step.
    fn advance(&mut self, steps: u64) -> Result<(), Divergence>;
    /// Current simulated time [s].
    fn time(&self) -> f64;
    /// Substeps taken so far.
    fn steps_taken(&self) -> u64;
    /// The step [s].
    fn dt(&self) -> f64;
    /// Node positions (the first n_nodes slots) in f64.
    fn positions(&self) -> Vec<[f64; 3]>;
    /// Value and rate of one slot in f64.
    fn slot(&self, slot: usize) -> ([f64; 3], [f64; 3]);
    /// Values of the given slots in f64 (the surface fit reads its nodes at every record
    /// sample: one call instead of one per node).
    fn slot_values(&self, slots: &[u32]) -> Vec<[f64; 3]> {
        slots.iter().map(|&s| self.slot(s as usize).0).collect()
    }
    /// Whole state (q, v) in f64.
    fn state(&self) -> (Vec<[f64; 3]>, Vec<[f64; 3]>);
    /// Energies at the current state (may evaluate forces, hence `&mut`).
    fn energies(&mut self) -> Energies;
    /// Tension statistics per group, at the last force evaluation.
    fn group_stats(&self) -> Vec<GroupStats>;
    /// Mean tension of every element (model order) at the last force evaluation [N].
    fn element_tensions(&self) -> Vec<f64>;
    /// Short description, e.g. "cpu f64, 2 threads".
    fn describe(&self) -> String;
    /// Sets the anchor targets for the next substeps: target_i(t) = p_i + v_i (t - now),
    /// moving linearly inside the macro step (docs/model.md section 4).
    fn set_anchor_motion(&mut self, positions: &[[f64; 3]], velocities: &[[f64; 3]]);
    /// Mean force each anchor exerted on the net since the last call [N] (the reaction on
    /// the host is its negative), and resets the averages.
    fn take_anchor_reactions(&mut self) -> Vec<[f64; 3]>;
    /// Replaces the state (q, v) and the clock (fold result, resume).
    fn set_state(&mut self, q: &[[f64; 3]], v: &[[f64; 3]], time: f64, steps: u64);
    /// Energy accumulators (work of loads, dissipated) [J], for checkpoints.
    fn accumulators(&self) -> (f64, f64);
    /// Restores the energy accumulators from a checkpoint.
    fn set_accumulators(&mut self, work_loads: f64, dissipated: f64);
    /// The scheme state beyond (q, v) for a state file; None for the explicit backends,
    /// whose (q, v) is their whole state.
    fn scheme_snapshot(&self) -> Option<SchemeSnapshot> {
        None
    }
    /// Restores what [`NetBackend::scheme_snapshot`] gave, after `set_state`. Backends
    /// without such state accept only None.
    fn restore_scheme(&mut self, snapshot: Option<&SchemeSnapshot>) -> Result<(), String> {
        match snapshot {
            None => Ok(()),
            Some(_) => Err(
                "the state carries an implicit integrator's scheme state; this run is explicit"
                    .into(),
            ),
        }
    }
    /// Solver counters for the run summary (the implicit backend's Newton iterations and
    /// factorizations); None for the explicit backends.
    fn solver_report(&self) -> Option<String> {
        None
    }
}
