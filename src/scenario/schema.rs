//! Serde types of a scenario file. Units are SI; see README "Scenario format".

use super::pin_dofs::PinDofs;
use crate::net::element::StrainMeasure;
use serde::Deserialize;

/// A whole scenario file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Time span, step and integrator options.
    pub simulation: Simulation,
    /// Recording cadence.
    #[serde(default)]
    pub output: Output,
    /// Cable materials.
    #[serde(default, rename = "material")]
    pub materials: Vec<Material>,
    /// Cable groups: a material plus the element options.
    #[serde(default, rename = "group")]
    pub groups: Vec<Group>,
    /// Named nodes, shared by every cable that lists them.
    #[serde(default, rename = "node")]
    pub nodes: Vec<NodeSpec>,
    /// Cables, each a polyline of points meshed with `elements` per segment.
    #[serde(default, rename = "cable")]
    pub cables: Vec<CableSpec>,
    /// Initial sine-shaped displacements of whole cables.
    #[serde(default, rename = "perturbation")]
    pub perturbations: Vec<Perturbation>,
    /// Pins (fixed or penalty), optionally following a prescribed motion.
    #[serde(default, rename = "pin")]
    pub pins: Vec<PinSpec>,
    /// Point loads on nodes.
    #[serde(default, rename = "load")]
    pub loads: Vec<LoadSpec>,
    /// Nodes whose position and velocity are recorded as scalar topics.
    #[serde(default, rename = "probe")]
    pub probes: Vec<ProbeSpec>,
    /// Initial velocities (`[[initial_velocity]]`, plain cable structures only).
    #[serde(default, rename = "initial_velocity")]
    pub initial_velocities: Vec<super::InitialVelocitySpec>,
    /// The hoop truss (antenna scenarios).
    pub truss: Option<super::antenna::TrussSpec>,
    /// Springs, motor and pulleys (with `truss`).
    pub drive: Option<super::antenna::DriveSpec>,
    /// The generated antenna net (with `truss`).
    pub net: Option<super::antenna::NetSpec>,
    /// Co-simulation schedule.
    #[serde(default)]
    pub coupling: super::antenna::CouplingSpec,
    /// Fold procedure producing the initial state.
    #[serde(default)]
    pub fold: super::antenna::FoldSpec,
}

/// `[simulation]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// Simulated time span [s].
    pub duration: f64,
    /// Time step [s]; default: `dt_safety` times the stable bound.
    pub dt: Option<f64>,
    /// Fraction of the stable bound used when `dt` is not given, in (0, 1].
    #[serde(default = "default_safety")]
    pub dt_safety: f64,
    /// Accept a `dt` above the stable bound (for instability studies).
    #[serde(default)]
    pub force_dt: bool,
    /// Strain added to the current strain when bounding the tangent stiffness for dt.
    #[serde(default = "default_strain_margin")]
    pub dt_strain_margin: f64,
    /// Mass matrix: consistent (exact, factored once) or HRZ lumped.
    #[serde(default)]
    pub mass: MassKind,
    /// Number type of the CPU backend.
    #[serde(default)]
    pub precision: Precision,
    /// Worker threads (0 = auto, see `solver::cpu::auto_threads`).
    #[serde(default)]
    pub threads: usize,
    /// Gravitational acceleration [m/s^2].
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Mass-proportional damping coefficient [1/s].
    #[serde(default)]
    pub mass_damping: f64,
    /// Net integrator: explicit, implicit or auto.
    #[serde(default)]
    pub integrator: super::implicit::Integrator,
    /// Controls of the implicit integrator.
    #[serde(default)]
    pub implicit: super::implicit::ImplicitSpec,
    /// Selective mass scaling: the step [s] every group's elements are lifted to by
    /// added mass (net::mass_scaling); none by default.
    #[serde(default)]
    pub mass_scaling_dt: Option<f64>,
}

fn default_safety() -> f64 {
    0.8
}
fn default_strain_margin() -> f64 {
    0.05
}

/// Mass matrix option.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum MassKind {
    /// The element's consistent mass (paper Eq. 12), solved exactly.
    #[default]
    Consistent,
    /// HRZ diagonal lumping: translations m/2, gradients m L0^2/78.
    Lumped,
}

/// CPU number type.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Double precision (the reference).
    #[default]
    F64,
    /// Single precision (what the GPU computes).
    F32,
}

/// `[output]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Interval between scalar records (energies, tensions, probes) [s].
    #[serde(default = "default_interval")]
    pub interval: f64,
    /// Interval between node-position snapshots [s]; 0 disables them.
    #[serde(default = "default_positions_interval")]
    pub positions_interval: f64,
    /// Interval between 3D scene updates (foxglove.SceneUpdate on /scene) [s]; 0 disables them.
    #[serde(default = "default_scene_interval")]
    pub scene_interval: f64,
}

fn default_interval() -> f64 {
    0.01
}
fn default_positions_interval() -> f64 {
    0.05
}
fn default_scene_interval() -> f64 {
    0.1
}

impl Default for Output {
    fn default() -> Self {
        Output {
            interval: default_interval(),
            positions_interval: default_positions_interval(),
            scene_interval: default_scene_interval(),
        }
    }
}

/// `[[material]]`: either section values (EA, EI, rhoA) or a solid round section
/// (youngs_modulus, density, diameter), never a mix.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name referenced by groups.
    pub name: String,
    /// Axial stiffness [N].
    #[serde(rename = "EA")]
    pub ea: Option<f64>,
    /// Bending stiffness [N m^2].
    #[serde(rename = "EI")]
    pub ei: Option<f64>,
    /// Mass per unit stress-free length [kg/m].
    #[serde(rename = "rhoA")]
    pub rho_a: Option<f64>,
    /// Young's modulus [Pa] (with `diameter`).
    pub youngs_modulus: Option<f64>,
    /// Density [kg/m^3] (with `diameter`).
    pub density: Option<f64>,
    /// Diameter of a solid round section [m].
    pub diameter: Option<f64>,
    /// Kelvin-Voigt retardation time of the axial strain [s].
    #[serde(default)]
    pub damping_axial: f64,
    /// Kelvin-Voigt retardation time of the curvature [s].
    #[serde(default)]
    pub damping_bending: f64,
    /// Breaking load of the cord [N] (optional): the outcome reports the safety factor
    /// breaking_load / peak tension per group.
    pub breaking_load: Option<f64>,
    /// Allowable (failure) strain of the cord [-] (optional, no default): the stowability
    /// report warns when the stowed strain or its geometric bound exceeds it.
    pub failure_strain: Option<f64>,
}

/// `[[group]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Group {
    /// Name referenced by cables.
    pub name: String,
    /// Material name.
    pub material: String,
    /// Axial strain measure.
    #[serde(default = "default_strain")]
    pub strain: StrainMeasure,
    /// Include the bending energy EI kappa^2.
    #[serde(default)]
    pub bending: bool,
    /// Cables of this group carry no compression (slack).
    #[serde(default)]
    pub tension_only: bool,
    /// Curvature measure of the bending energy: `frenet` (default) or `material`.
    #[serde(default)]
    pub curvature: crate::net::element::CurvatureMeasure,
}

fn default_strain() -> StrainMeasure {
    StrainMeasure::Green
}

/// `[[node]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeSpec {
    /// Name referenced by cables, pins, loads and probes.
    pub name: String,
    /// Position [m].
    pub position: [f64; 3],
}

/// A polyline vertex: a named node (shared) or a coordinate (a new node).
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum PointSpec {
    /// Name of a `[[node]]`.
    Node(String),
    /// Coordinates [m].
    Coord([f64; 3]),
}

/// `[[cable]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CableSpec {
    /// Name referenced by perturbations, pins, loads and probes.
    pub name: String,
    /// Group name.
    pub group: String,
    /// Vertices of the polyline (at least two).
    pub points: Vec<PointSpec>,
    /// Elements on each segment between consecutive points.
    pub elements: usize,
    /// Design tension [N]: stress-free lengths chosen so the drawn geometry carries it.
    pub pretension: Option<f64>,
    /// Total stress-free length [m], distributed in proportion to the drawn lengths.
    pub stress_free_length: Option<f64>,
}

/// `[[perturbation]]`: u(s) = amplitude sin(mode pi s / S) added along the whole cable
/// (s arc length, S total length), gradients perturbed consistently.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    /// Cable name.
    pub cable: String,
    /// Half-wave count (>= 1).
    pub mode: u32,
    /// Displacement amplitude vector [m].
    pub amplitude: [f64; 3],
}

/// Where a pin, load or probe acts: `node = "name"`, or `cable = "name"` with `at` the
/// arc-length fraction along the cable (snapped to the nearest node).
#[derive(Clone, Debug, Default)]
pub struct Target {
    /// Node name.
    pub node: Option<String>,
    /// Cable name.
    pub cable: Option<String>,
    /// Fraction along the cable in [0, 1].
    pub at: Option<f64>,
}

/// How a pin is enforced.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PinKind {
    /// Eliminated DOF: solved with the free block of M.
    Fixed,
    /// Spring-damper to the target point.
    Penalty,
}

/// Prescribed motion of a pin's target, relative to its initial position.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum MotionSpec {
    /// p(t) = p0 + amplitude sin(2 pi frequency t + phase).
    Sine {
        /// Amplitude vector [m].
        amplitude: [f64; 3],
        /// Frequency [Hz].
        frequency: f64,
        /// Phase [rad].
        #[serde(default)]
        phase: f64,
    },
    /// p(t) = p0 + velocity t.
    Linear {
        /// Velocity [m/s].
        velocity: [f64; 3],
    },
}

/// `[[pin]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinSpec {
    /// Node name.
    pub node: Option<String>,
    /// Cable name (required for gradient pins).
    pub cable: Option<String>,
    /// Fraction along the cable.
    pub at: Option<f64>,
    /// Constrained components (src/scenario/pin_dofs.rs).
    #[serde(default)]
    pub dofs: PinDofs,
    /// Enforcement.
    #[serde(default = "default_pin_kind")]
    pub kind: PinKind,
    /// Penalty stiffness [N/m] (penalty pins).
    pub stiffness: Option<f64>,
    /// Penalty damping [N s/m] (penalty pins).
    #[serde(default)]
    pub damping: f64,
    /// Prescribed motion of the target.
    pub motion: Option<MotionSpec>,
}

fn default_pin_kind() -> PinKind {
    PinKind::Fixed
}

/// `[[load]]`: a constant force on a node between `start` and `end`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadSpec {
    /// Node name.
    pub node: Option<String>,
    /// Cable name.
    pub cable: Option<String>,
    /// Fraction along the cable.
    pub at: Option<f64>,
    /// Force [N].
    pub force: [f64; 3],
    /// Time the load switches on [s].
    #[serde(default)]
    pub start: f64,
    /// Time the load switches off [s] (default: never).
    pub end: Option<f64>,
}

/// `[[probe]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSpec {
    /// Name used in the topic `/probe/<name>`.
    pub name: String,
    /// Node name.
    pub node: Option<String>,
    /// Cable name.
    pub cable: Option<String>,
    /// Fraction along the cable.
    pub at: Option<f64>,
}

impl PinSpec {
    /// The pin's target reference.
    pub fn target(&self) -> Target {
        Target {
            node: self.node.clone(),
            cable: self.cable.clone(),
            at: self.at,
        }
    }
}
impl LoadSpec {
    /// The load's target reference.
    pub fn target(&self) -> Target {
        Target {
            node: self.node.clone(),
            cable: self.cable.clone(),
            at: self.at,
        }
    }
}
impl ProbeSpec {
    /// The probe's target reference.
    pub fn target(&self) -> Target {
        Target {
            node: self.node.clone(),
            cable: self.cable.clone(),
            at: self.at,
        }
    }
}
