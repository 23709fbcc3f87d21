//! Scenario files: the TOML schema (serde types mirroring the file) and its validation.
//!
//! Every table rejects unknown keys, so a typo is an error, never a silent default.
//! Values are checked by [`validate`]; references between tables (node and cable names)
//! are resolved when the model is built, with the same error type.

pub mod antenna;
pub mod budget;
mod implicit;
mod initial_velocity;
pub mod overrides;
mod pin_dofs;
mod schema;
mod validate;
mod validate_antenna;

pub use implicit::{ImplicitScheme, ImplicitSpec, Integrator};
pub use initial_velocity::InitialVelocitySpec;
pub use overrides::{SetOverride, apply_overrides, overrides_metadata};
pub use pin_dofs::{COMPONENT_NAMES, HeldDofs, PinDofs};
pub use schema::*;
pub use validate::{ScenarioError, load_scenario, parse_scenario, validate};
