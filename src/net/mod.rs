//! The cable network: element math, the static model built from a scenario, the mass
//! matrix and the stable time-step bound.

pub mod admit;
pub mod assembly;
pub mod element;
pub mod element_dg;
pub mod envelope;
pub mod form_finding;
pub mod generator;
pub mod held_solve;
pub mod initial_velocity;
pub mod mass;
pub mod mass_scaling;
pub mod model;
pub mod pins;
pub mod real;
pub mod renumber;
pub mod stable_dt;
