//! Pins as the model holds them: whole slots ([`Pin`], position or gradient, fixed or
//! penalty) and single components of a slot ([`HeldComponent`], the partial clamps of
//! `dofs = ["x", "y", "z", "y'", "z'"]`), built from the resolved `[[pin]]` entries with
//! the conflict checks (a component held twice is an error naming both entries).
//!
//! Whole fixed slots are eliminated from the mass solve (net::mass); held components
//! stay in it and are enforced exactly by a constraint force on their rows
//! (solver::held_components), which gives the same accelerations as eliminating them.

use crate::scenario::{COMPONENT_NAMES, HeldDofs, MotionSpec, ScenarioError};
use std::collections::HashMap;

/// A prescribed trajectory relative to the initial position.
#[derive(Clone, Copy, Debug)]
pub enum Motion {
    /// No motion.
    Still,
    /// amplitude sin(2 pi f t + phase).
    Sine {
        /// Amplitude [m].
        amplitude: [f64; 3],
        /// Angular frequency [rad/s].
        omega: f64,
        /// Phase [rad].
        phase: f64,
    },
    /// velocity t.
    Linear {
        /// Velocity [m/s].
        velocity: [f64; 3],
    },
}

impl Motion {
    /// Offset, velocity and acceleration at time t.
    pub fn eval(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        match *self {
            Motion::Still => ([0.0; 3], [0.0; 3], [0.0; 3]),
            Motion::Sine {
                amplitude: a,
                omega,
                phase,
            } => {
                let (s, c) = (omega * t + phase).sin_cos();
                (
                    a.map(|x| x * s),
                    a.map(|x| x * omega * c),
                    a.map(|x| -x * omega * omega * s),
                )
            }
            Motion::Linear { velocity: v } => (v.map(|x| x * t), v, [0.0; 3]),
        }
    }
}

/// How a pinned slot is held.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PinMode {
    /// Eliminated: the slot follows its prescribed motion exactly.
    Fixed,
    /// Spring-damper towards the prescribed point.
    Penalty {
        /// Stiffness [N/m].
        stiffness: f64,
        /// Damping [N s/m].
        damping: f64,
    },
}

/// A constraint on one slot.
#[derive(Clone, Copy, Debug)]
pub struct Pin {
    /// Slot held.
    pub slot: u32,
    /// Enforcement.
    pub mode: PinMode,
    /// Value of the slot at t = 0 (target origin).
    pub origin: [f64; 3],
    /// Motion of the target (position slots only; gradients are held still).
    pub motion: Motion,
}

impl Pin {
    /// Target value, rate and second rate at time t.
    pub fn target(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let (d, v, a) = self.motion.eval(t);
        ([0, 1, 2].map(|i| self.origin[i] + d[i]), v, a)
    }
}

/// The model's motion of a scenario `motion` (frequency in Hz to omega in rad/s).
pub fn motion_of(m: &Option<MotionSpec>) -> Motion {
    match m {
        None => Motion::Still,
        Some(MotionSpec::Sine {
            amplitude,
            frequency,
            phase,
        }) => Motion::Sine {
            amplitude: *amplitude,
            omega: 2.0 * std::f64::consts::PI * frequency,
            phase: *phase,
        },
        Some(MotionSpec::Linear { velocity }) => Motion::Linear {
            velocity: *velocity,
        },
    }
}

/// One component of a slot held by a fixed pin whose `dofs` list holds part of the
/// slot: the component follows its pin's motion (gradient components stay still).
#[derive(Clone, Copy, Debug)]
pub struct HeldComponent {
    /// Slot.
    pub slot: u32,
    /// Component 0, 1, 2 (x, y, z of the position, or of the gradient).
    pub comp: usize,
    /// The component's value at t = 0.
    pub origin: f64,
    /// Motion of the pin's target (its `comp` component applies).
    pub motion: Motion,
    /// Index of the `[[pin]]` entry.
    pub entry: usize,
}

impl HeldComponent {
    /// Target value, rate and second rate at time t.
    pub fn target(&self, t: f64) -> (f64, f64, f64) {
        let (d, v, a) = self.motion.eval(t);
        let c = self.comp;
        (self.origin + d[c], v[c], a[c])
    }
}

/// One `[[pin]]` entry resolved to slots: its node's position slot and (when it holds
/// gradient components) the cable's gradient slot at that node.
pub struct PinEntry {
    /// Index of the `[[pin]]` entry.
    pub entry: usize,
    /// Position slot (the node).
    pub node: u32,
    /// Gradient slot and the cable's name.
    pub gradient: Option<(u32, String)>,
    /// Components held.
    pub held: HeldDofs,
    /// Enforcement.
    pub mode: PinMode,
    /// Motion of the position target.
    pub motion: Motion,
}

/// The pins of a model: whole slots, held components, and for each whole pin its entry.
pub struct BuiltPins {
    /// Whole-slot pins, at most one per slot.
    pub pins: Vec<Pin>,
    /// `[[pin]]` index of each of `pins`.
    pub entries: Vec<usize>,
    /// Held single components, at most one per (slot, component).
    pub held: Vec<HeldComponent>,
}

/// Assigns the entries to slots: a slot an entry holds in full becomes a [`Pin`], a slot
/// held in part a [`HeldComponent`] per component; a component held by two entries is an
/// error naming the later entry's `node` key and the earlier entry.
pub fn build_pins(list: &[PinEntry], q0: &[[f64; 3]]) -> Result<BuiltPins, ScenarioError> {
    let mut owner: HashMap<u32, [Option<usize>; 3]> = HashMap::new();
    let mut out = BuiltPins {
        pins: Vec::new(),
        entries: Vec::new(),
        held: Vec::new(),
    };
    for p in list {
        let mut parts = vec![(p.node, p.held.position, p.motion, None)];
        if let Some((g, cable)) = &p.gradient {
            parts.push((*g, p.held.gradient, Motion::Still, Some(cable.as_str())));
        }
        for (slot, mask, motion, cable) in parts {
            if !mask.iter().any(|&m| m) {
                continue;
            }
            let own = owner.entry(slot).or_insert([None; 3]);
            for c in 0..3 {
                if let (true, Some(j)) = (mask[c], own[c]) {
                    let (what, name) = match cable {
                        None => ("this node's position", COMPONENT_NAMES[c]),
                        Some(_) => ("this node's gradient", COMPONENT_NAMES[c + 3]),
                    };
                    let on = cable.map_or(String::new(), |n| format!(" on cable \"{n}\""));
                    return Err(ScenarioError::new(
                        format!("pin[{}].node", p.entry),
                        format!(
                            "{what}{on} component \"{name}\" is already pinned by an earlier [[pin]] (pin[{j}]); each component may be held by one pin"
                        ),
                    ));
                }
                if mask[c] {
                    own[c] = Some(p.entry);
                }
            }
            let origin = q0[slot as usize];
            if mask.iter().all(|&m| m) {
                out.pins.push(Pin {
                    slot,
                    mode: p.mode,
                    origin,
                    motion,
                });
                out.entries.push(p.entry);
            } else {
                for (comp, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
                    out.held.push(HeldComponent {
                        slot,
                        comp,
                        origin: origin[comp],
                        motion,
                        entry: p.entry,
                    });
                }
            }
        }
    }
    Ok(out)
}
