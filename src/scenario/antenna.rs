//! Scenario sections of the antenna: `[truss]`, `[drive]`, `[net]`, `[coupling]`, `[fold]`.
//! A scenario with a `[truss]` table is an antenna deployment; without it, a plain cable
//! structure (the verification cases).

use serde::Deserialize;

/// `[truss]`: the hoop truss of n parallelogram cells (docs/model.md section 1).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrussSpec {
    /// Number of cells n (even, >= 4).
    pub cells: usize,
    /// Vertical rod length L1 [m].
    pub vertical_length: f64,
    /// Horizontal rod length L2 [m].
    pub horizontal_length: f64,
    /// Rod material density [kg/m^3].
    pub rod_density: f64,
    /// Rod outer diameter [m].
    pub rod_diameter: f64,
    /// Rod inner diameter [m] (0: solid rods).
    #[serde(default)]
    pub rod_inner_diameter: f64,
    /// Extra lumped mass at every joint (hinges, pulleys) [kg].
    #[serde(default)]
    pub joint_mass: f64,
    /// Initial (folded) cell angle theta_0 [rad], in (0, pi/2).
    pub theta0: f64,
    /// Direction of cell 1 in the x-y plane [rad].
    #[serde(default)]
    pub psi1: f64,
    /// Position of the root joint U_1 [m].
    #[serde(default)]
    pub base: [f64; 3],
    /// `"fixed"`: U_1 held by a spacecraft much heavier than the ring; `"floating"`: the
    /// ring's root translates freely (momentum conserved).
    #[serde(default)]
    pub root: RootKind,
    /// Ring-closure penalty stiffness k_c [N/m].
    pub closure_stiffness: f64,
    /// Ring-closure damping c_c [N s/m].
    #[serde(default)]
    pub closure_damping: f64,
    /// Hinge damping acting on every cell at all times [N m s/rad] (joint friction; not
    /// in the paper, whose only damping is the springs' and ends with their range).
    #[serde(default)]
    pub joint_damping: f64,
    /// Lock angle theta_lock [rad] (default pi/2).
    #[serde(default = "half_pi")]
    pub lock_angle: f64,
    /// Lock stop stiffness k_l [N m/rad].
    pub lock_stiffness: f64,
    /// Lock stop damping c_l [N m s/rad].
    #[serde(default)]
    pub lock_damping: f64,
}

fn half_pi() -> f64 {
    std::f64::consts::FRAC_PI_2
}

/// How the truss root is held.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum RootKind {
    /// U_1 fixed in space.
    #[default]
    Fixed,
    /// U_1 free: three more coordinates.
    Floating,
}

/// How the motor force evolves once the motor has started.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "profile", rename_all = "lowercase", deny_unknown_fields)]
pub enum MotorSpec {
    /// F_m = force.
    Constant {
        /// Cable force at the motor [N].
        force: f64,
    },
    /// F_m rises linearly from 0 to `force` over `ramp_time`, then stays.
    Ramp {
        /// Final cable force [N].
        force: f64,
        /// Rise time [s].
        ramp_time: f64,
    },
    /// F_m = clamp(gain (speed - reel speed), 0, force_limit): reels the cable in at `speed`.
    Speed {
        /// Target reel-in speed of the cable [m/s].
        speed: f64,
        /// Force limit [N].
        force_limit: f64,
        /// Proportional gain [N s/m].
        gain: f64,
    },
}

/// `[drive]`: torsional springs, the motor and the pulleys (docs/model.md section 2).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSpec {
    /// Spring stiffness K [N m/rad] (two springs per cell).
    pub spring_stiffness: f64,
    /// Spring free angle alpha_0 [rad]: tau = K (alpha_0 - theta) - c theta-dot.
    pub spring_free_angle: f64,
    /// Spring damping c [N m s/rad].
    #[serde(default)]
    pub spring_damping: f64,
    /// The springs act while theta < spring_end [rad].
    pub spring_end: f64,
    /// Motor force profile.
    pub motor: MotorSpec,
    /// Motor start time [s]; without it the motor starts when the spring phase stalls.
    pub motor_start_time: Option<f64>,
    /// Stall criterion: progress slower than this mean rate does not count [rad/s].
    #[serde(default = "default_stall_speed")]
    pub stall_speed: f64,
    /// Earliest time the stall criterion is checked [s].
    #[serde(default = "default_stall_after")]
    pub stall_after: f64,
    /// Persistence of the stall criterion [s]: the motor starts once the ring has made no
    /// progress (a new maximum of the mean cell angle at a mean rate >= `stall_speed`) for
    /// this long, so a turning point is not a stall.
    #[serde(default = "default_stall_hold")]
    pub stall_hold: f64,
    /// Pulley radius R [m].
    pub pulley_radius: f64,
    /// Bearing friction factor u (Palmgren) [-].
    pub friction_factor: f64,
    /// Bearing pitch diameter d [m]; f = u d.
    pub bearing_diameter: f64,
    /// Per-pulley factors on f (cells - 1 values, pulley k between diagonals k and k+1),
    /// for friction scatter between pulleys; absent: every pulley has f.
    pub friction_scatter: Option<Vec<f64>>,
}

fn default_stall_speed() -> f64 {
    0.02
}
fn default_stall_after() -> f64 {
    0.1
}
fn default_stall_hold() -> f64 {
    0.2
}

/// `[net]`: the front and rear nets, ties and boundary cables (docs/model.md section 3, 6).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetSpec {
    /// Focal length of the front paraboloid [m].
    pub focal_length_front: f64,
    /// Focal length of the rear paraboloid [m].
    pub focal_length_rear: f64,
    /// Offset of the front net's parent paraboloid axis from the ring axis, towards -x [m]
    /// (0: centred reflector).
    #[serde(default)]
    pub offset: f64,
    /// Subdivision m of each of the n fan sectors.
    pub subdivision: usize,
    /// Elements per tie.
    #[serde(default = "one")]
    pub tie_elements: usize,
    /// Group names of the four cable kinds.
    pub group_front: String,
    /// Rear-net group.
    pub group_rear: String,
    /// Tie group.
    pub group_tie: String,
    /// Boundary-cable group.
    pub group_boundary: String,
    /// Design tensions [N].
    pub tension_front: f64,
    /// Rear-net design tension [N].
    pub tension_rear: f64,
    /// Tie design tension [N].
    pub tension_tie: f64,
    /// Boundary-cable design tension [N].
    pub tension_boundary: f64,
    /// Force-density form-finding of the deployed net (true: the design state is an exact
    /// equilibrium with tensions q l; false: the generated geometry as is, which settles).
    #[serde(default = "yes")]
    pub form_finding: bool,
    /// Anchor penalty stiffness k_a [N/m] (net boundary node to truss joint).
    pub anchor_stiffness: f64,
    /// Anchor penalty damping c_a [N s/m].
    #[serde(default)]
    pub anchor_damping: f64,
}

fn one() -> usize {
    1
}
fn yes() -> bool {
    true
}

/// `[coupling]`: the co-simulation schedule (docs/model.md section 4).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingSpec {
    /// Net substeps K per truss macro step H = K dt.
    #[serde(default = "default_substeps")]
    pub substeps: usize,
}

fn default_substeps() -> usize {
    10
}

impl Default for CouplingSpec {
    fn default() -> Self {
        CouplingSpec {
            substeps: default_substeps(),
        }
    }
}

/// `[fold]`: the quasi-static fold that produces the initial state (docs/model.md section 5).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoldSpec {
    /// Angular rate of the fold, identical for every cell [rad/s].
    #[serde(default = "default_fold_rate")]
    pub rate: f64,
    /// Mass-proportional damping of the net while folding [1/s].
    #[serde(default = "default_fold_damping")]
    pub net_damping: f64,
    /// Settling time at theta_0 after the fold [s].
    #[serde(default = "default_settle")]
    pub settle: f64,
    /// The net integrator of the fold (see [`FoldNetIntegrator`]).
    #[serde(default)]
    pub net_integrator: FoldNetIntegrator,
}

/// `fold.net_integrator`: which net integrator folds an implicit run's antenna.
///
/// Why a choice: the fold pushes the cords of a stiff tension-only net through slack and
/// taut all the way to the stowage, which is where the implicit Newton is slowest (the
/// Kevlar net's energy-momentum fold: 121 s CPU against ~1 s on the explicit net, README
/// "Energy-momentum scheme"), while the fold's own dynamics (heavily damped,
/// quasi-static) need no large step. The deployment then runs on the implicit net from
/// the explicit fold's state.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum FoldNetIntegrator {
    /// The run's own net integrator (and step).
    #[default]
    Run,
    /// The explicit CPU net (f64) at its stable step, k substeps per macro step of the
    /// run (k = ceil(H / (dt_safety x stable bound))); on an explicit run, the same as `run`.
    Explicit,
}

fn default_fold_rate() -> f64 {
    1.0
}
fn default_fold_damping() -> f64 {
    20.0
}
fn default_settle() -> f64 {
    0.3
}

impl Default for FoldSpec {
    fn default() -> Self {
        FoldSpec {
            rate: default_fold_rate(),
            net_damping: default_fold_damping(),
            settle: default_settle(),
            net_integrator: FoldNetIntegrator::Run,
        }
    }
}
