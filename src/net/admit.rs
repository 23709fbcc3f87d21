//! Admission of a built net model: the checks that make every finite scenario either run
//! with finite arithmetic or be refused with the responsible key, before any mass matrix
//! is factored or any step is taken.
//!
//! Validation (`scenario::validate`) checks each value on its own (finite, positive, in
//! range). Some faults only show in derived quantities: a stress-free length of 1e-300 m
//! gives a gradient mass rhoA L0^3 that underflows to zero (the consistent mass matrix is
//! then not positive definite), a diameter of 1e160 m gives an EA that overflows, a node
//! that no cable uses has no mass at all. This module checks those derived quantities
//! against stated ranges:
//!
//! - every `[[node]]` lies on at least one cable (a node without elements has no mass, so
//!   a load or pin on it would act on nothing);
//! - every quantity the integrator stores (EA, EI, rhoA, L0, the element mass rhoA L0 and
//!   the gradient mass rhoA L0^3, gravity loads, pin and anchor stiffnesses, prescribed
//!   accelerations) lies within [`RANGE_F64`] (or [`RANGE_F32`] in f32): the product or
//!   quotient of any two stays a normal number, so no force or energy can overflow or
//!   underflow from the scale of the input alone;
//! - the initial stretch of every cable (chord / stress-free length) lies within
//!   [`STRETCH_RANGE`]: beyond it the pretension or the stress-free length is not a cable
//!   state this model describes (a strain of more than 100 %, or a cable more than a
//!   thousand times longer than its chord);
//! - the highest element frequency omega^2 = lambda EA / (rhoA L0^2) is finite.

use super::model::NetModel;
use crate::scenario::{MotionSpec, Precision, Scenario, ScenarioError};

/// Magnitude range [min, max] of the stored quantities in f64 (products of two stay
/// within f64's normal range 2.2e-308 .. 1.8e308 with margin for sums).
pub const RANGE_F64: (f64, f64) = (1e-150, 1e150);
/// Magnitude range in f32 (products of two stay within f32's 1.2e-38 .. 3.4e38).
pub const RANGE_F32: (f64, f64) = (1e-18, 1e18);
/// Allowed initial stretch (chord / stress-free length) of a cable.
pub const STRETCH_RANGE: (f64, f64) = (1e-3, 2.0);

/// Formats a number for a message: plain for moderate magnitudes, scientific otherwise,
/// so that 1e300 is never printed as 301 digits.
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() {
        format!("{x}")
    } else if (1e-3..1e6).contains(&a) {
        let s = format!("{x}");
        // Moderate numbers: at most six decimals (1.521709, not 1.521708941582556).
        match s.split_once('.') {
            Some((_, d)) if d.len() > 6 => format!("{x:.6}").trim_end_matches('0').to_string(),
            _ => s,
        }
    } else {
        // Six significant digits, trailing zeros dropped: 1e300, 2.064372e305.
        let s = format!("{x:.5e}");
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

struct Range {
    lo: f64,
    hi: f64,
    precision: &'static str,
}

impl Range {
    /// Ok if |x| is 0 (when `zero_ok`) or within [lo, hi].
    fn check(&self, key: &str, what: &str, x: f64, zero_ok: bool) -> Result<(), ScenarioError> {
        let a = x.abs();
        if (zero_ok && x == 0.0) || (a >= self.lo && a <= self.hi) {
            return Ok(());
        }
        Err(ScenarioError::new(
            key,
            format!(
                "{what} is {}; hoopsim computes in {} and needs |value| in [{:e}, {:e}] so that no force, mass or energy over- or underflows",
                num(x),
                self.precision,
                self.lo,
                self.hi
            ),
        ))
    }
}

/// Key of the material behind group `g` (its EA, rhoA or section), for messages.
fn material_key(s: &Scenario, model: &NetModel, g: usize, field: &str) -> String {
    let name = &model.groups[g].name;
    let mat = s
        .groups
        .iter()
        .find(|sg| &sg.name == name)
        .and_then(|sg| s.materials.iter().position(|m| m.name == sg.material));
    match mat {
        Some(j) => {
            let m = &s.materials[j];
            let f = if m.diameter.is_some() && field != "EI" {
                "diameter"
            } else {
                field
            };
            format!("material[{j}].{f}")
        }
        None => format!("group[{g}].material"),
    }
}

/// Checks the derived quantities of a built model (see the module documentation).
pub fn admit(model: &NetModel, s: &Scenario) -> Result<(), ScenarioError> {
    let range = match s.simulation.precision {
        Precision::F64 => Range {
            lo: RANGE_F64.0,
            hi: RANGE_F64.1,
            precision: "f64",
        },
        Precision::F32 => Range {
            lo: RANGE_F32.0,
            hi: RANGE_F32.1,
            precision: "f32",
        },
    };
    // Nodes that no element uses.
    let mut used = vec![false; model.n_nodes];
    for e in &model.elements {
        used[e.slots[0] as usize] = true;
        used[e.slots[2] as usize] = true;
    }
    for (i, n) in s.nodes.iter().enumerate() {
        if let Some(&slot) = model.node_names.get(&n.name)
            && !used[slot as usize]
        {
            return Err(ScenarioError::new(
                format!("node[{i}].name"),
                format!(
                    "node \"{}\" lies on no cable: it has no mass, so a load, pin or probe on it would act on nothing; use it in a [[cable]] or remove it",
                    n.name
                ),
            ));
        }
    }
    for (g, p) in model.groups.iter().enumerate() {
        if !model.elements.iter().any(|e| e.group as usize == g) {
            continue;
        }
        range.check(&material_key(s, model, g, "EA"), "EA [N]", p.ea, false)?;
        range.check(
            &material_key(s, model, g, "rhoA"),
            "rhoA [kg/m]",
            p.rho_a,
            false,
        )?;
        range.check(&material_key(s, model, g, "EI"), "EI [N m^2]", p.ei, true)?;
    }
    let (lam_a, lam_b) = super::stable_dt::unit_element_eigenvalues(model.mass_kind);
    for (ci, c) in model.cables.iter().enumerate() {
        let spec = s.cables.get(ci);
        let length_key = match spec {
            Some(sp) if sp.stress_free_length.is_some() => {
                format!("cable[{ci}].stress_free_length")
            }
            Some(sp) if sp.pretension.is_some() => format!("cable[{ci}].pretension"),
            _ => format!("cable[{ci}].points"),
        };
        for ei in c.elements.clone() {
            let e = &model.elements[ei];
            let g = &model.groups[e.group as usize];
            let chord = {
                let (a, b) = (model.q0[e.slots[0] as usize], model.q0[e.slots[2] as usize]);
                ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
            };
            if !chord.is_finite() {
                return Err(ScenarioError::new(
                    format!("cable[{ci}].points"),
                    format!(
                        "element {ei} of cable \"{}\" has a chord of {}: the coordinates are too far apart to represent",
                        c.name,
                        num(chord)
                    ),
                ));
            }
            let stretch = chord / e.l0;
            if !(stretch >= STRETCH_RANGE.0 && stretch <= STRETCH_RANGE.1) {
                return Err(ScenarioError::new(
                    length_key,
                    format!(
                        "cable \"{}\" starts at a stretch (chord / stress-free length) of {}; allowed is [{:e}, {:e}] (strain at most 100 %, stress-free length at most 1000 chords)",
                        c.name,
                        num(stretch),
                        STRETCH_RANGE.0,
                        STRETCH_RANGE.1
                    ),
                ));
            }
            let what = |q: &str| format!("{q} of element {ei} (cable \"{}\")", c.name);
            let pts = format!("cable[{ci}].points");
            range.check(&pts, &what("the stress-free length L0 [m]"), e.l0, false)?;
            let mass = g.rho_a * e.l0;
            range.check(&pts, &what("the mass rhoA L0 [kg]"), mass, false)?;
            range.check(
                &pts,
                &what("the gradient mass rhoA L0^3 [kg m^2]"),
                mass * e.l0 * e.l0,
                false,
            )?;
            let mut omega2 = lam_a * g.ea / (g.rho_a * e.l0 * e.l0);
            if g.bending {
                omega2 += lam_b * g.ei / (g.rho_a * e.l0.powi(4));
            }
            if !(omega2.is_finite() && omega2 > 0.0) {
                return Err(ScenarioError::new(
                    material_key(s, model, e.group as usize, "EA"),
                    format!(
                        "{} is {}: the stiffness-to-mass ratio of this section overflows",
                        what("the squared axial/bending frequency [rad^2/s^2]"),
                        num(omega2)
                    ),
                ));
            }
        }
    }
    for (slot, l) in model.gravity_load.iter().enumerate() {
        for x in l {
            if x.abs() > range.hi {
                return Err(ScenarioError::new(
                    "simulation.gravity",
                    format!(
                        "the gravity load on slot {slot} is {} N; it must stay below {:e} N",
                        num(*x),
                        range.hi
                    ),
                ));
            }
        }
    }
    for (i, l) in s.loads.iter().enumerate() {
        for x in l.force {
            range.check(
                &format!("load[{i}].force"),
                "a force component [N]",
                x,
                true,
            )?;
        }
    }
    for (i, p) in s.pins.iter().enumerate() {
        if let Some(k) = p.stiffness {
            range.check(
                &format!("pin[{i}].stiffness"),
                "the stiffness [N/m]",
                k,
                true,
            )?;
        }
        range.check(
            &format!("pin[{i}].damping"),
            "the damping [N s/m]",
            p.damping,
            true,
        )?;
        // Prescribed motion: its largest velocity and acceleration (and the distance a
        // linear motion covers over the run) must be representable.
        let extremes: Vec<f64> = match &p.motion {
            Some(MotionSpec::Sine {
                amplitude,
                frequency,
                ..
            }) => {
                let w = 2.0 * std::f64::consts::PI * frequency;
                amplitude.iter().flat_map(|a| [a * w, a * w * w]).collect()
            }
            Some(MotionSpec::Linear { velocity }) => velocity
                .iter()
                .flat_map(|v| [*v, v * s.simulation.duration])
                .collect(),
            None => Vec::new(),
        };
        for x in extremes {
            if !(x.is_finite() && x.abs() <= range.hi) {
                return Err(ScenarioError::new(
                    format!("pin[{i}].motion"),
                    format!(
                        "the prescribed motion reaches {} (a velocity, acceleration or travel in SI units); it must stay below {:e}",
                        num(x),
                        range.hi
                    ),
                ));
            }
        }
    }
    for an in &model.anchors {
        range.check(
            "net.anchor_stiffness",
            "the anchor stiffness [N/m]",
            an.stiffness,
            true,
        )?;
        range.check(
            "net.anchor_damping",
            "the anchor damping [N s/m]",
            an.damping,
            true,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn numbers_in_messages_are_short() {
        use super::num;
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(-2.0643723163e305), "-2.06437e305");
        assert_eq!(num(1e-300), "1e-300");
        assert_eq!(num(1.521708941582556), "1.521709");
        assert_eq!(num(0.25), "0.25");
        assert_eq!(num(100.0), "100");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(f64::INFINITY), "inf");
        assert_eq!(num(4.844087e-6), "4.84409e-6");
        for x in [1e-300, 3.3e-7, 0.5, 12345.678, 9.99e5, 1e6, 7e15, 1.7e308] {
            assert!(num(x).len() <= 12, "{x} -> {}", num(x));
            assert!((num(x).parse::<f64>().unwrap() / x - 1.0).abs() < 1e-5);
        }
    }
}
