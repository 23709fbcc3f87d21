//! The net's recorded topics shared by every simulation (tension per group, probes) and
//! the "net" metadata record (topology for viewers).

use super::backend::NetBackend;
use crate::error::HoopError;
use crate::net::model::NetModel;
use crate::record::{Recorder, TopicId};

/// Topics of the net shared by both simulations.
pub struct NetTopics {
    groups: Vec<TopicId>,
    probes: Vec<TopicId>,
}

/// Registers the tension and probe topics of the net.
pub fn register_net_topics(rec: &mut Recorder, model: &NetModel) -> Result<NetTopics, HoopError> {
    let mut groups = Vec::new();
    for g in &model.groups {
        groups.push(rec.add_scalar_topic(
            &format!("/tension/{}", g.name),
            &[
                ("mean", "mean element tension of the group [N]"),
                ("max", "largest element tension [N]"),
                (
                    "min",
                    "smallest element tension (negative: compression) [N]",
                ),
            ],
        )?);
    }
    let mut probes = Vec::new();
    for p in &model.probes {
        probes.push(rec.add_scalar_topic(
            &format!("/probe/{}", p.name),
            &[
                ("x", "position x [m]"),
                ("y", "position y [m]"),
                ("z", "position z [m]"),
                ("vx", "velocity x [m/s]"),
                ("vy", "velocity y [m/s]"),
                ("vz", "velocity z [m/s]"),
                ("speed", "speed [m/s]"),
            ],
        )?);
    }
    Ok(NetTopics { groups, probes })
}

/// Writes the tension and probe records of the net.
pub fn record_net_topics(
    rec: &mut Recorder,
    topics: &NetTopics,
    model: &NetModel,
    backend: &dyn NetBackend,
) -> Result<(), HoopError> {
    let t = backend.time();
    for (g, s) in topics.groups.iter().zip(backend.group_stats()) {
        rec.write_scalars(*g, t, &[s.mean, s.max, s.min])?;
    }
    for (id, p) in topics.probes.iter().zip(&model.probes) {
        let (x, v) = backend.slot(p.node as usize);
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        rec.write_scalars(*id, t, &[x[0], x[1], x[2], v[0], v[1], v[2], speed])?;
    }
    Ok(())
}

/// The "net" metadata record: node count, group names, and the end nodes and group of
/// every element, so a viewer can draw the net from `/net/positions`.
pub fn net_topology(model: &NetModel) -> std::collections::BTreeMap<String, String> {
    let mut edges = String::from("[");
    let mut groups = String::from("[");
    for (i, e) in model.elements.iter().enumerate() {
        if i > 0 {
            edges.push(',');
            groups.push(',');
        }
        edges.push_str(&format!("{},{}", e.slots[0], e.slots[2]));
        groups.push_str(&e.group.to_string());
    }
    edges.push(']');
    groups.push(']');
    let names: Vec<&str> = model.groups.iter().map(|g| g.name.as_str()).collect();
    [
        ("nodes".to_string(), model.n_nodes.to_string()),
        (
            "groups".to_string(),
            serde_json::to_string(&names).unwrap_or_default(),
        ),
        ("edges".to_string(), edges),
        ("edge_groups".to_string(), groups),
    ]
    .into_iter()
    .collect()
}
