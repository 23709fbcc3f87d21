//! The front net's design paraboloid and its nodes, for the surface-accuracy outcome
//! (crate::outcome::surface) and the /surface/front topic.

use super::build::AntennaModel;
use crate::net::model::NetModel;
use crate::outcome::surface::{Paraboloid, SurfaceAccuracy, surface_accuracy};
use crate::scenario::Scenario;

/// The design surface of the front net and the nodes measured against it.
#[derive(Clone, Debug)]
pub struct FrontSurface {
    /// Design paraboloid in the deployed design frame (root translation 0).
    pub design: Paraboloid,
    /// Front-net nodes (the generator names them "f_...").
    pub nodes: Vec<u32>,
}

/// The front surface of a generated net: the generator's
/// z = z_u - ((R + d)^2 - ((dx + d)^2 + dy^2)) / (4 F_f) about the upper polygon's centre
/// (net::generator::front_surface_z) is the paraboloid with vertex
/// (c_x - d, c_y, z_u - (R + d)^2 / (4 F_f)). None without a net.
pub fn front_surface(s: &Scenario, a: &AntennaModel, model: &NetModel) -> Option<FrontSurface> {
    let net = s.net.as_ref()?;
    let g = &a.truss.geom;
    let deployed = g.configure(&vec![a.truss.lock_angle; g.n]);
    let upper = &deployed.upper[..g.n];
    let k = g.n as f64;
    let cx = upper.iter().map(|p| p[0]).sum::<f64>() / k;
    let cy = upper.iter().map(|p| p[1]).sum::<f64>() / k;
    let z_u = upper.iter().map(|p| p[2]).sum::<f64>() / k;
    let r = upper
        .iter()
        .map(|p| (p[0] - cx).hypot(p[1] - cy))
        .sum::<f64>()
        / k;
    let (d, f) = (net.offset, net.focal_length_front);
    let mut nodes: Vec<u32> = model
        .node_names
        .iter()
        .filter(|(name, _)| name.starts_with("f_"))
        .map(|(_, &i)| i)
        .collect();
    nodes.sort_unstable();
    Some(FrontSurface {
        design: Paraboloid {
            vertex: [cx - d, cy, z_u - (r + d) * (r + d) / (4.0 * f)],
            focal_length: f,
        },
        nodes,
    })
}

/// Surface accuracy of the model's initial net state q0: the deployed net as generated and
/// (with `net.form_finding`) form-found, before any fold. A cheap figure for nets whose
/// deployment is out of reach: the form-found net is the static equilibrium of the design
/// tensions with its anchors on the deployed truss. None without a net.
pub fn design_state_accuracy(
    s: &Scenario,
    a: &AntennaModel,
    model: &NetModel,
) -> Option<SurfaceAccuracy> {
    let f = front_surface(s, a, model)?;
    let points: Vec<[f64; 3]> = f.nodes.iter().map(|&n| model.q0[n as usize]).collect();
    Some(surface_accuracy(&f.design, &points))
}
