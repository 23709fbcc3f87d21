//! From a scenario with `[truss]` to the truss model, the drive model and the net: the net
//! is generated in the deployed design geometry (all cells at the lock angle), added to the
//! scenario as ordinary nodes and cables, and its boundary nodes anchored to the joints.

use crate::net::generator::{self, Joint, NetDesign};
use crate::net::model::{Anchor, NetModel};
use crate::scenario::antenna::{DriveSpec, TrussSpec};
use crate::scenario::{ProbeSpec, Scenario, ScenarioError};
use crate::truss::drive::DriveModel;
use crate::truss::dynamics::TrussModel;
use crate::truss::kinematics::TrussGeometry;

/// Everything of an antenna scenario besides the net model itself.
#[derive(Clone, Debug)]
pub struct AntennaModel {
    /// The truss.
    pub truss: TrussModel,
    /// The drive.
    pub drive: DriveModel,
    /// Joint of each net anchor (same order as `NetModel::anchors`).
    pub anchor_joints: Vec<Joint>,
    /// Per anchor, how far below its joint (along the vertical rod) the anchor point sits
    /// [m]: the standoffs of an offset front net, else 0.
    pub anchor_drops: Vec<f64>,
    /// Net substeps per macro step.
    pub substeps: usize,
    /// Initial cell angle [rad].
    pub theta0: f64,
    /// Net element counts, if a net was generated.
    pub net_counts: Option<generator::NetCounts>,
}

/// Builds the truss model from `[truss]`: rods lumped half to each end joint.
pub fn truss_model(t: &TrussSpec) -> TrussModel {
    let n = t.cells;
    let geom = TrussGeometry {
        n,
        l1: t.vertical_length,
        l2: t.horizontal_length,
        psi1: t.psi1,
        base: t.base,
    };
    let area = std::f64::consts::PI / 4.0 * (t.rod_diameter.powi(2) - t.rod_inner_diameter.powi(2));
    let per_length = t.rod_density * area;
    let m_vertical = per_length * t.vertical_length;
    let m_horizontal = per_length * t.horizontal_length;
    let m_diagonal = per_length * (t.vertical_length.powi(2) + t.horizontal_length.powi(2)).sqrt();
    let mut mass = vec![0.0; n + 1];
    // Vertical 1 is both U_0 and, once closed, U_n: its rod and joints are split half and
    // half between the two, so every physical vertical carries the same mass and the open
    // chain is mirror-symmetric about the cut (cell k <-> cell n+1-k).
    for j in 1..n {
        mass[j] += m_vertical + 2.0 * t.joint_mass;
    }
    mass[0] += 0.5 * (m_vertical + 2.0 * t.joint_mass);
    mass[n] += 0.5 * (m_vertical + 2.0 * t.joint_mass);
    for k in 0..n {
        // Two horizontals (upper and lower) and one diagonal sleeve per cell, half to each vertical.
        let cell = 2.0 * m_horizontal + m_diagonal;
        mass[k] += 0.5 * cell;
        mass[k + 1] += 0.5 * cell;
    }
    let total_mass = n as f64 * (m_vertical + 2.0 * m_horizontal + m_diagonal + 2.0 * t.joint_mass);
    TrussModel {
        geom,
        mass,
        total_mass,
        closure_stiffness: t.closure_stiffness,
        closure_damping: t.closure_damping,
        joint_damping: t.joint_damping,
        lock_angle: t.lock_angle,
        floating: t.root == crate::scenario::antenna::RootKind::Floating,
        lock_stiffness: t.lock_stiffness,
        lock_damping: t.lock_damping,
    }
}

/// Builds the drive model from `[drive]`.
pub fn drive_model(d: &DriveSpec) -> DriveModel {
    DriveModel {
        spring_stiffness: d.spring_stiffness,
        spring_free_angle: d.spring_free_angle,
        spring_damping: d.spring_damping,
        spring_end: d.spring_end,
        motor: d.motor.clone(),
        motor_start_time: d.motor_start_time,
        stall_speed: d.stall_speed,
        stall_after: d.stall_after,
        stall_hold: d.stall_hold,
        pulley_radius: d.pulley_radius,
        friction: d.friction_factor * d.bearing_diameter,
        pulley_friction_scale: d.friction_scatter.clone().unwrap_or_default(),
    }
}

/// Generated anchors: node name and the joint it follows.
pub type NamedAnchors = Vec<(String, Joint)>;

/// Expands an antenna scenario: generates the net into its nodes and cables (plus the two
/// default probes "outer" and "inner") and returns the antenna parts. `None` for plain
/// cable scenarios.
pub fn expand_scenario(
    s: &mut Scenario,
) -> Result<Option<(AntennaModel, NamedAnchors)>, ScenarioError> {
    let Some(t) = s.truss.clone() else {
        return Ok(None);
    };
    let d = s.drive.clone().ok_or_else(|| {
        ScenarioError::new(
            "drive",
            "a [truss] needs a [drive] table (springs, motor, pulleys)",
        )
    })?;
    let truss = truss_model(&t);
    super::truss_admit::check_truss_scale(&truss, &t)?;
    let drive = drive_model(&d);
    let deployed = truss.geom.configure(&vec![t.lock_angle; t.cells]);
    let mut anchors = Vec::new();
    let mut drops = Vec::new();
    let mut counts = None;
    if let Some(net) = s.net.clone() {
        let design = NetDesign {
            focal_length_front: net.focal_length_front,
            focal_length_rear: net.focal_length_rear,
            offset: net.offset,
            subdivision: net.subdivision,
            tie_elements: net.tie_elements,
            tension_front: net.tension_front,
            tension_rear: net.tension_rear,
            tension_tie: net.tension_tie,
            tension_boundary: net.tension_boundary,
            group_front: net.group_front.clone(),
            group_rear: net.group_rear.clone(),
            group_tie: net.group_tie.clone(),
            group_boundary: net.group_boundary.clone(),
        };
        let mut g = generator::generate(
            &design,
            &deployed.upper[..t.cells],
            &deployed.lower[..t.cells],
        )
        .map_err(|e| ScenarioError::new("net", e))?;
        if net.form_finding {
            let fixed: Vec<String> = g.anchors.iter().map(|a| a.node.clone()).collect();
            crate::net::form_finding::force_density(&mut g.nodes, &mut g.cables, &fixed)
                .map_err(|e| ScenarioError::new("net.form_finding", e))?;
        }
        s.nodes.extend(g.nodes);
        s.cables.extend(g.cables);
        for (name, node) in [("outer", &g.probe_outer), ("inner", &g.probe_inner)] {
            if !s.probes.iter().any(|p| p.name == name) {
                s.probes.push(ProbeSpec {
                    name: name.into(),
                    node: Some(node.clone()),
                    cable: None,
                    at: None,
                });
            }
        }
        drops = g.anchors.iter().map(|a| a.drop).collect();
        anchors = g.anchors.into_iter().map(|a| (a.node, a.joint)).collect();
        counts = Some(g.counts);
    }
    Ok(Some((
        AntennaModel {
            truss,
            drive,
            anchor_joints: anchors.iter().map(|(_, j)| *j).collect(),
            anchor_drops: drops,
            substeps: s.coupling.substeps,
            theta0: t.theta0,
            net_counts: counts,
        },
        anchors,
    )))
}

/// Adds the anchors of the generated net to the built model.
pub fn attach_anchors(
    model: &mut NetModel,
    anchors: &[(String, Joint)],
    stiffness: f64,
    damping: f64,
) -> Result<(), ScenarioError> {
    for (name, _) in anchors {
        let slot = *model.node_names.get(name).ok_or_else(|| {
            ScenarioError::new("net", format!("generated anchor node \"{name}\" missing"))
        })?;
        model.anchors.push(Anchor {
            slot,
            stiffness,
            damping,
        });
    }
    Ok(())
}

/// Largest macro step of the truss alone [s]. The closure penalty, the lock stops and
/// every damping of the truss (closure, lock, hinge, drive springs) are integrated
/// linearly implicitly (`TrussModel::step`), so none of them bounds the step for
/// stability. The lock stop still must be resolved, not just stable: the step is kept at
/// 2 / omega_l with omega_l^2 = k_l (M^-1)_kk, so that an impact's contact half-period
/// pi / omega_l spans at least pi/2 steps (damping only lengthens and smooths the
/// contact, and the implicit damping is monotone for any step). Evaluated over the range
/// of theta.
pub fn truss_stable_step(truss: &TrussModel, theta0: f64) -> f64 {
    let n = truss.geom.n;
    let mut best = f64::INFINITY;
    for i in 0..=8 {
        let th = theta0 + (truss.lock_angle - theta0) * i as f64 / 8.0;
        let c = truss.geom.configure(&vec![th; n]);
        let Some(minv) = truss.mass_matrix(&c).try_inverse() else {
            continue;
        };
        let diag_max = (0..n).map(|k| minv[(k, k)]).fold(0.0f64, f64::max);
        let omega2 = truss.lock_stiffness * diag_max;
        if omega2 > 0.0 {
            best = best.min(2.0 / omega2.sqrt());
        }
    }
    best
}
