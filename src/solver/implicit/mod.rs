//! The implicit net integrator: generalized-alpha (Chung-Hulbert) steps solved by Newton
//! on the exact tangent, for stiff cords where the explicit step must resolve the axial
//! wave (see README "Implicit integrator").
//!
//! - `scheme`: the time scheme's parameters from rho_inf and its closed-form spectra;
//! - `dual`: forward-mode dual numbers, so the element kernel gives its exact Jacobian;
//! - `system`: DOF numbering, mass, the net force and its Jacobian assembly;
//! - `profile`: the envelope LDL^T / LU factorization (pattern analysed once);
//! - `sparse`: faer's sparse LL^T / LU for wide nets; `matrix`: the choice between them;
//! - `newton`: one step's Newton loop with the factor-reuse policy;
//! - `line_search`: its globalization (backtracking, watchdog, frozen tension-only set);
//! - `backend`: the [`crate::solver::NetBackend`] implementation;
//! - `choice`: `simulation.integrator = "auto"`, the cost estimates of both integrators.

pub mod backend;
pub mod choice;
pub mod dual;
pub mod line_search;
pub mod matrix;
pub mod newton;
pub mod profile;
pub mod scheme;
pub mod sparse;
pub mod system;

pub use backend::{ImplicitBackend, ImplicitOptions};
pub use newton::{NewtonOptions, NewtonStats};
pub use scheme::GeneralizedAlpha;
