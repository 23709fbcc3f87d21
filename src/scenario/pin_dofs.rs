//! `dofs` of a `[[pin]]`: which components of the node's position r and of the cable's
//! gradient r' = dr/ds (s the material coordinate) the pin holds.
//!
//! Spelling: the words `"position"` (x, y, z) and `"position+gradient"` (all six, a
//! clamp), or a list of components from `"x"`, `"y"`, `"z"` (position) and `"x'"`,
//! `"y'"`, `"z'"` (gradient), e.g. `dofs = ["x", "y", "z", "y'", "z'"]`: a clamp whose
//! axial gradient component x' stays free (the partial clamps of codes such as Exudyn).

use serde::Deserialize;

/// The `dofs` value as written: a word or a list of component names.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum PinDofs {
    /// `"position"` or `"position+gradient"`.
    Word(String),
    /// Components, e.g. `["x", "y", "z", "y'", "z'"]`.
    List(Vec<String>),
}

/// The components a pin holds, resolved from [`PinDofs`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HeldDofs {
    /// Position components x, y, z held.
    pub position: [bool; 3],
    /// Gradient components x', y', z' held.
    pub gradient: [bool; 3],
}

/// The component names in the order position x, y, z, gradient x', y', z'.
pub const COMPONENT_NAMES: [&str; 6] = ["x", "y", "z", "x'", "y'", "z'"];

impl HeldDofs {
    /// Whether any gradient component is held (the pin must name its cable).
    pub fn any_gradient(&self) -> bool {
        self.gradient.iter().any(|&g| g)
    }
    /// Whether any position component is held (a motion applies to these).
    pub fn any_position(&self) -> bool {
        self.position.iter().any(|&g| g)
    }
    /// Whether the pin holds whole slots only (each of position and gradient: all three
    /// components or none), the form penalty pins and the GPU backend take.
    pub fn whole_slots(&self) -> bool {
        let whole = |m: [bool; 3]| m.iter().all(|&x| x) || m.iter().all(|&x| !x);
        whole(self.position) && whole(self.gradient)
    }
}

impl Default for PinDofs {
    fn default() -> Self {
        PinDofs::position()
    }
}

impl PinDofs {
    /// `"position"`.
    pub fn position() -> PinDofs {
        PinDofs::Word("position".into())
    }

    /// The held components, or a message saying what is wrong and what is allowed.
    pub fn resolve(&self) -> Result<HeldDofs, String> {
        let mut held = HeldDofs::default();
        match self {
            PinDofs::Word(w) => match w.as_str() {
                "position" => held.position = [true; 3],
                "position+gradient" => {
                    held.position = [true; 3];
                    held.gradient = [true; 3];
                }
                other => {
                    return Err(format!(
                        "value \"{}\"; allowed: \"position\", \"position+gradient\", or a list of components from {}",
                        super::validate::cut_quoted(other),
                        allowed_list()
                    ));
                }
            },
            PinDofs::List(names) => {
                if names.is_empty() {
                    return Err(format!(
                        "an empty list holds nothing; list components from {}",
                        allowed_list()
                    ));
                }
                for name in names {
                    let Some(k) = COMPONENT_NAMES.iter().position(|c| c == name) else {
                        return Err(format!(
                            "unknown component \"{}\"; allowed: {}",
                            super::validate::cut_quoted(name),
                            allowed_list()
                        ));
                    };
                    let slot = if k < 3 {
                        &mut held.position[k]
                    } else {
                        &mut held.gradient[k - 3]
                    };
                    if *slot {
                        return Err(format!("component \"{name}\" is listed twice"));
                    }
                    *slot = true;
                }
            }
        }
        Ok(held)
    }
}

fn allowed_list() -> String {
    COMPONENT_NAMES
        .iter()
        .map(|c| format!("\"{c}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn list(v: &[&str]) -> PinDofs {
        PinDofs::List(v.iter().map(|s| s.to_string()).collect())
    }

    #[test]
    fn words_and_lists_resolve() {
        let clamp = PinDofs::Word("position+gradient".into()).resolve().unwrap();
        assert_eq!(
            clamp,
            list(&["x", "y", "z", "x'", "y'", "z'"]).resolve().unwrap()
        );
        assert!(clamp.whole_slots());
        let partial = list(&["z", "x", "y", "z'", "y'"]).resolve().unwrap();
        assert_eq!(partial.position, [true; 3]);
        assert_eq!(partial.gradient, [false, true, true]);
        assert!(!partial.whole_slots() && partial.any_gradient());
        assert!(!list(&["y'"]).resolve().unwrap().any_position());
    }

    #[test]
    fn bad_lists_are_refused_with_the_reason() {
        let e = list(&["x", "r'x"]).resolve().unwrap_err();
        assert!(
            e.contains("unknown component \"r'x\"") && e.contains("\"y'\""),
            "{e}"
        );
        assert!(
            list(&["x", "x"])
                .resolve()
                .unwrap_err()
                .contains("listed twice")
        );
        assert!(list(&[]).resolve().unwrap_err().contains("empty list"));
        let e = PinDofs::Word("gradient".into()).resolve().unwrap_err();
        assert!(e.contains("\"position+gradient\""), "{e}");
    }
}
