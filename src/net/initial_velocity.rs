//! The initial velocity of every slot: the `[[initial_velocity]]` fields, then the
//! prescribed rates of the fixed pins (a fixed slot moves as its pin says from t = 0).
//!
//! Two entries that give one slot different velocities, or an entry that contradicts a
//! fixed pin's prescribed rate at t = 0, are errors naming both keys: a later entry
//! silently winning would be a hidden default.

use crate::scenario::{InitialVelocitySpec, ScenarioError};
use std::collections::HashMap;

/// Velocities agree when every component differs by at most 1e-12 of their size: the
/// same field evaluated twice at a shared node differs by round-off only.
fn agree(a: [f64; 3], b: [f64; 3]) -> bool {
    let scale = a.iter().chain(&b).fold(0.0f64, |m, x| m.max(x.abs()));
    (0..3).all(|c| (a[c] - b[c]).abs() <= 1e-12 * scale)
}

fn fmt3(v: [f64; 3]) -> String {
    format!("[{:e}, {:e}, {:e}]", v[0], v[1], v[2])
}

/// One cable's slots (final slot numbers), as the model built them.
pub struct CableSlots<'a> {
    /// Cable name.
    pub name: &'a str,
    /// Node (position slot) of each point along the cable.
    pub nodes: &'a [u32],
    /// The cable's gradient slot at each of those nodes.
    pub gradient_slots: &'a [u32],
}

/// A slot held by a fixed pin and its prescribed rate at t = 0.
pub struct FixedRate {
    /// Slot held.
    pub slot: u32,
    /// Index of the `[[pin]]` entry.
    pub entry: usize,
    /// Prescribed rate at t = 0.
    pub rate: [f64; 3],
    /// Components held (all three for a whole-slot pin).
    pub comps: [bool; 3],
}

/// What the model needs to place the fields (kept free of the model's types, which
/// depend on this module).
pub struct Placement<'a> {
    /// Cables as built.
    pub cables: Vec<CableSlots<'a>>,
    /// Named nodes.
    pub node_names: &'a HashMap<String, u32>,
    /// Initial slot values.
    pub q0: &'a [[f64; 3]],
    /// Number of nodes (slots below are positions, the rest gradients).
    pub n_nodes: usize,
    /// Slots held by fixed pins (penalty pins are springs: any start velocity suits them).
    pub fixed: Vec<FixedRate>,
}

impl Placement<'_> {
    /// Slots an entry sets: a node's position slot and its gradient slots on every cable
    /// through it, or a cable's every node and gradient slot.
    fn slots_of(&self, key: &str, spec: &InitialVelocitySpec) -> Result<Vec<u32>, ScenarioError> {
        let mut slots = Vec::new();
        if let Some(name) = &spec.node {
            let node = *self.node_names.get(name).ok_or_else(|| {
                ScenarioError::new(
                    format!("{key}.node"),
                    format!("no [[node]] named \"{name}\""),
                )
            })?;
            slots.push(node);
            for c in &self.cables {
                for (j, &n) in c.nodes.iter().enumerate() {
                    if n == node {
                        slots.push(c.gradient_slots[j]);
                    }
                }
            }
        }
        if let Some(name) = &spec.cable {
            let c = self.cables.iter().find(|c| c.name == name).ok_or_else(|| {
                ScenarioError::new(
                    format!("{key}.cable"),
                    format!("no [[cable]] named \"{name}\""),
                )
            })?;
            slots.extend(c.nodes);
            slots.extend(c.gradient_slots);
        }
        Ok(slots)
    }

    fn describe(&self, slot: u32) -> String {
        if (slot as usize) < self.n_nodes {
            match self.node_names.iter().find(|(_, n)| **n == slot) {
                Some((name, _)) => format!("node \"{name}\""),
                None => format!("node {slot}"),
            }
        } else {
            format!("gradient slot {slot}")
        }
    }

    /// The initial velocity of every slot.
    pub fn velocities(
        &self,
        specs: &[InitialVelocitySpec],
    ) -> Result<Vec<[f64; 3]>, ScenarioError> {
        let mut v0 = vec![[0.0; 3]; self.q0.len()];
        let mut source: Vec<Option<usize>> = vec![None; self.q0.len()];
        for (i, spec) in specs.iter().enumerate() {
            let key = format!("initial_velocity[{i}]");
            for slot in self.slots_of(&key, spec)? {
                let s = slot as usize;
                let v = if s < self.n_nodes {
                    spec.at_position(self.q0[s])
                } else {
                    spec.at_gradient(self.q0[s])
                };
                if let Some(j) = source[s]
                    && j != i
                    && !agree(v0[s], v)
                {
                    return Err(ScenarioError::new(
                        key,
                        format!(
                            "gives {} the velocity {} but initial_velocity[{j}] gives it {}; entries that share a slot must agree",
                            self.describe(slot),
                            fmt3(v),
                            fmt3(v0[s])
                        ),
                    ));
                }
                v0[s] = v;
                source[s] = Some(i);
            }
        }
        for &FixedRate {
            slot,
            entry,
            rate,
            comps,
        } in &self.fixed
        {
            let s = slot as usize;
            let held = |v: [f64; 3]| [0, 1, 2].map(|c| if comps[c] { v[c] } else { 0.0 });
            if let Some(i) = source[s]
                && !agree(held(v0[s]), held(rate))
            {
                return Err(ScenarioError::new(
                    format!("initial_velocity[{i}]"),
                    format!(
                        "gives {} the velocity {}, but pin[{entry}] (kind \"fixed\") prescribes {} there at t = 0; make them agree or leave that slot out",
                        self.describe(slot),
                        fmt3(v0[s]),
                        fmt3(rate)
                    ),
                ));
            }
            for c in (0..3).filter(|&c| comps[c]) {
                v0[s][c] = rate[c];
            }
        }
        Ok(v0)
    }
}
