//! The static cable-network model: topology, per-element parameters, pins, loads, probes
//! and the initial state, built once from a validated scenario.
//!
//! DOFs are 3-vector "slots": one position slot per node (shared by every cable through
//! the node) and one gradient slot per (cable, node) pair, so cables crossing at a node
//! share its position only while each keeps its own tangent (docs/model.md section 3).

use super::element::{StrainMeasure, consistent_line_load};
use super::pins::motion_of;
pub use super::pins::{HeldComponent, Motion, Pin, PinMode};
use crate::scenario::{CableSpec, MassKind, PinKind, PointSpec, Scenario, ScenarioError, Target};
use std::collections::HashMap;

/// Material and element options of one cable group, resolved to section values.
#[derive(Clone, Debug)]
pub struct GroupParams {
    /// Group name.
    pub name: String,
    /// Axial stiffness [N].
    pub ea: f64,
    /// Bending stiffness [N m^2].
    pub ei: f64,
    /// Mass per stress-free length [kg/m].
    pub rho_a: f64,
    /// Axial Kelvin-Voigt time [s].
    pub beta_axial: f64,
    /// Bending Kelvin-Voigt time [s].
    pub beta_bending: f64,
    /// Strain measure.
    pub strain: StrainMeasure,
    /// Bending energy on.
    pub bending: bool,
    /// Tension-only cable.
    pub tension_only: bool,
    /// Curvature measure of the bending energy.
    pub curvature: super::element::CurvatureMeasure,
}

/// One element: its four slots [r_a, r_a,x, r_b, r_b,x], group and stress-free length.
#[derive(Clone, Copy, Debug)]
pub struct Element {
    /// Slot indices.
    pub slots: [u32; 4],
    /// Group index.
    pub group: u32,
    /// Stress-free length [m].
    pub l0: f64,
}

/// A cable as built: its nodes in order and the element range it owns.
#[derive(Clone, Debug)]
pub struct Cable {
    /// Cable name.
    pub name: String,
    /// Node indices along the cable.
    pub nodes: Vec<u32>,
    /// Gradient slot of the cable at each of its nodes.
    pub gradient_slots: Vec<u32>,
    /// First element index and count.
    pub elements: std::ops::Range<usize>,
}

/// A point load on a position slot, active for start <= t < end.
#[derive(Clone, Copy, Debug)]
pub struct Load {
    /// Position slot loaded.
    pub slot: u32,
    /// Force [N].
    pub force: [f64; 3],
    /// Switch-on time [s].
    pub start: f64,
    /// Switch-off time [s].
    pub end: f64,
}

/// A penalty anchor: a net slot pulled towards a moving target supplied by the host each
/// macro step (a truss joint), f = k (p - r) + c (p-dot - r-dot).
#[derive(Clone, Copy, Debug)]
pub struct Anchor {
    /// Position slot anchored.
    pub slot: u32,
    /// Stiffness [N/m].
    pub stiffness: f64,
    /// Damping [N s/m].
    pub damping: f64,
}

/// A recorded node.
#[derive(Clone, Debug)]
pub struct Probe {
    /// Name.
    pub name: String,
    /// Node index (= its position slot).
    pub node: u32,
}

/// The static network.
#[derive(Clone, Debug)]
pub struct NetModel {
    /// Number of nodes; slots 0..n_nodes are the node positions.
    pub n_nodes: usize,
    /// Total slots (positions then gradients).
    pub n_slots: usize,
    /// Elements.
    pub elements: Vec<Element>,
    /// Groups.
    pub groups: Vec<GroupParams>,
    /// Cables.
    pub cables: Vec<Cable>,
    /// Pins of whole slots, at most one per slot.
    pub pins: Vec<Pin>,
    /// Single held components of slots no [`Pin`] holds (partial clamps).
    pub held: Vec<HeldComponent>,
    /// Point loads.
    pub loads: Vec<Load>,
    /// Anchors to host-driven targets (empty for plain cable structures).
    pub anchors: Vec<Anchor>,
    /// Probes.
    pub probes: Vec<Probe>,
    /// Initial slot values.
    pub q0: Vec<[f64; 3]>,
    /// Initial slot rates (`[[initial_velocity]]`, and the fixed pins' prescribed rates).
    pub v0: Vec<[f64; 3]>,
    /// Constant consistent gravity load per slot [N].
    pub gravity_load: Vec<[f64; 3]>,
    /// Gravity vector [m/s^2] (for the potential energy).
    pub gravity: [f64; 3],
    /// Mass option.
    pub mass_kind: MassKind,
    /// Mass-proportional damping [1/s].
    pub mass_damping: f64,
    /// Node names given in the scenario.
    pub node_names: HashMap<String, u32>,
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Stretch l / L0 at which a straight element carries tension `t` under the measure.
pub fn stretch_for_tension(t: f64, ea: f64, strain: StrainMeasure) -> f64 {
    match strain {
        StrainMeasure::Engineering => 1.0 + t / ea,
        StrainMeasure::Green => {
            // Tension = EA (s^2 - 1)/2 * s: Newton from the engineering guess (monotone, convex).
            let mut s = 1.0 + t / ea;
            for _ in 0..50 {
                let f = 0.5 * ea * (s * s - 1.0) * s - t;
                let df = 0.5 * ea * (3.0 * s * s - 1.0);
                let step = f / df;
                s -= step;
                if step.abs() < 1e-15 * s {
                    break;
                }
            }
            s
        }
    }
}

fn resolve_group(s: &Scenario, i: usize) -> Result<GroupParams, ScenarioError> {
    let g = &s.groups[i];
    let m = s
        .materials
        .iter()
        .find(|m| m.name == g.material)
        .ok_or_else(|| {
            ScenarioError::new(
                format!("group[{i}].material"),
                format!("no [[material]] named \"{}\"", g.material),
            )
        })?;
    let (ea, ei, rho_a) = match (m.youngs_modulus, m.density, m.diameter) {
        (Some(e), Some(rho), Some(d)) => {
            let area = std::f64::consts::PI * d * d / 4.0;
            let inertia = std::f64::consts::PI * d.powi(4) / 64.0;
            (e * area, e * inertia, rho * area)
        }
        _ => (
            m.ea.unwrap_or(f64::NAN),
            m.ei.unwrap_or(0.0),
            m.rho_a.unwrap_or(f64::NAN),
        ),
    };
    if g.bending && ei <= 0.0 {
        return Err(ScenarioError::new(
            format!("group[{i}].bending"),
            format!(
                "bending = true but material \"{}\" has EI = {ei}; give EI > 0",
                m.name
            ),
        ));
    }
    Ok(GroupParams {
        name: g.name.clone(),
        ea,
        ei,
        rho_a,
        beta_axial: m.damping_axial,
        beta_bending: m.damping_bending,
        strain: g.strain,
        bending: g.bending,
        tension_only: g.tension_only,
        curvature: g.curvature,
    })
}

struct Builder {
    positions: Vec<[f64; 3]>,
    gradients: Vec<[f64; 3]>,
    elements: Vec<Element>,
    cables: Vec<Cable>,
    node_names: HashMap<String, u32>,
}

impl Builder {
    fn add_cable(
        &mut self,
        ci: usize,
        spec: &CableSpec,
        groups: &[GroupParams],
    ) -> Result<(), ScenarioError> {
        let key = format!("cable[{ci}]");
        let gi = groups
            .iter()
            .position(|g| g.name == spec.group)
            .ok_or_else(|| {
                ScenarioError::new(
                    format!("{key}.group"),
                    format!("no [[group]] named \"{}\"", spec.group),
                )
            })?;
        // Vertices: an existing (named) node, or coordinates whose node is created when the
        // mesh reaches it, so a cable's new nodes are numbered in order along it (points
        // and interior nodes alike; README "Node numbering").
        let mut vertices: Vec<(Option<u32>, [f64; 3])> = Vec::with_capacity(spec.points.len());
        for (j, p) in spec.points.iter().enumerate() {
            let vertex = match p {
                PointSpec::Node(name) => {
                    let n = *self.node_names.get(name).ok_or_else(|| {
                        ScenarioError::new(
                            format!("{key}.points[{j}]"),
                            format!("no [[node]] named \"{name}\""),
                        )
                    })?;
                    (Some(n), self.positions[n as usize])
                }
                PointSpec::Coord(x) => (None, *x),
            };
            if let Some(&(_, prev)) = vertices.last()
                && norm(sub(vertex.1, prev)) <= 0.0
            {
                return Err(ScenarioError::new(
                    format!("{key}.points[{j}]"),
                    "coincides with the previous point: segment of zero length".to_string(),
                ));
            }
            vertices.push(vertex);
        }
        let node_of = |v: (Option<u32>, [f64; 3]), positions: &mut Vec<[f64; 3]>| match v.0 {
            Some(n) => n,
            None => {
                positions.push(v.1);
                (positions.len() - 1) as u32
            }
        };
        // Mesh each segment.
        let mut nodes = vec![node_of(vertices[0], &mut self.positions)];
        for w in vertices.windows(2) {
            let (a, b) = (w[0].1, w[1].1);
            for k in 1..spec.elements {
                let f = k as f64 / spec.elements as f64;
                self.positions
                    .push([0, 1, 2].map(|i| a[i] + f * (b[i] - a[i])));
                nodes.push((self.positions.len() - 1) as u32);
            }
            nodes.push(node_of(w[1], &mut self.positions));
        }
        let lengths: Vec<f64> = nodes
            .windows(2)
            .map(|w| {
                norm(sub(
                    self.positions[w[1] as usize],
                    self.positions[w[0] as usize],
                ))
            })
            .collect();
        let total: f64 = lengths.iter().sum();
        let g = &groups[gi];
        let stretch_all = match (spec.pretension, spec.stress_free_length) {
            (Some(t), _) => stretch_for_tension(t, g.ea, g.strain),
            (None, Some(l0)) => total / l0,
            (None, None) => 1.0,
        };
        let first = self.elements.len();
        let grad_base = self.gradients.len() as u32;
        for (k, w) in nodes.windows(2).enumerate() {
            self.elements.push(Element {
                slots: [w[0], grad_base + k as u32, w[1], grad_base + k as u32 + 1],
                group: gi as u32,
                l0: lengths[k] / stretch_all,
            });
        }
        // Gradients: unit tangent (averaged at vertices) times the stretch.
        for k in 0..nodes.len() {
            let dir_of = |e: usize| {
                let d = sub(
                    self.positions[nodes[e + 1] as usize],
                    self.positions[nodes[e] as usize],
                );
                let l = norm(d);
                d.map(|x| x / l)
            };
            let t = match (k.checked_sub(1), (k + 1 < nodes.len()).then_some(k)) {
                (Some(a), Some(b)) => {
                    let (u, v) = (dir_of(a), dir_of(b));
                    let s = [u[0] + v[0], u[1] + v[1], u[2] + v[2]];
                    let n = norm(s);
                    if n < 1e-9 { u } else { s.map(|x| x / n) }
                }
                (Some(a), None) => dir_of(a),
                (None, Some(b)) => dir_of(b),
                (None, None) => unreachable!("a cable has at least two nodes"),
            };
            self.gradients.push(t.map(|x| x * stretch_all));
        }
        self.cables.push(Cable {
            name: spec.name.clone(),
            nodes,
            gradient_slots: (0..self.gradients.len() as u32 - grad_base)
                .map(|k| grad_base + k)
                .collect(),
            elements: first..self.elements.len(),
        });
        Ok(())
    }

    fn cable_index(&self, key: &str, name: &str) -> Result<usize, ScenarioError> {
        self.cables
            .iter()
            .position(|c| c.name == name)
            .ok_or_else(|| {
                ScenarioError::new(
                    format!("{key}.cable"),
                    format!("no [[cable]] named \"{name}\""),
                )
            })
    }

    /// Resolves a target to (node, cable index if named).
    fn target(&self, key: &str, t: &Target) -> Result<(u32, Option<usize>), ScenarioError> {
        let cable = match &t.cable {
            Some(name) => Some(self.cable_index(key, name)?),
            None => None,
        };
        if let Some(name) = &t.node {
            let node = *self.node_names.get(name).ok_or_else(|| {
                ScenarioError::new(
                    format!("{key}.node"),
                    format!("no [[node]] named \"{name}\""),
                )
            })?;
            if let Some(ci) = cable
                && !self.cables[ci].nodes.contains(&node)
            {
                return Err(ScenarioError::new(
                    format!("{key}.node"),
                    format!(
                        "node \"{name}\" is not on cable \"{}\"",
                        self.cables[ci].name
                    ),
                ));
            }
            return Ok((node, cable));
        }
        let ci = cable.expect("validated: node or cable+at");
        let at = t.at.expect("validated: cable comes with at");
        Ok((self.node_at(ci, at), Some(ci)))
    }

    /// Node of cable `ci` nearest to arc-length fraction `at`.
    fn node_at(&self, ci: usize, at: f64) -> u32 {
        let nodes = &self.cables[ci].nodes;
        let mut s = vec![0.0];
        for w in nodes.windows(2) {
            let d = norm(sub(
                self.positions[w[1] as usize],
                self.positions[w[0] as usize],
            ));
            s.push(s.last().unwrap() + d);
        }
        let goal = at * s.last().unwrap();
        let best = (0..nodes.len())
            .min_by(|&a, &b| (s[a] - goal).abs().total_cmp(&(s[b] - goal).abs()))
            .unwrap();
        nodes[best]
    }
}

impl NetModel {
    /// Builds the model, resolving every name; errors name the key that failed.
    pub fn build(s: &Scenario) -> Result<NetModel, ScenarioError> {
        let groups = (0..s.groups.len())
            .map(|i| resolve_group(s, i))
            .collect::<Result<Vec<_>, _>>()?;
        let mut b = Builder {
            positions: Vec::new(),
            gradients: Vec::new(),
            elements: Vec::new(),
            cables: Vec::new(),
            node_names: HashMap::new(),
        };
        for n in &s.nodes {
            b.positions.push(n.position);
            b.node_names
                .insert(n.name.clone(), (b.positions.len() - 1) as u32);
        }
        for (ci, spec) in s.cables.iter().enumerate() {
            b.add_cable(ci, spec, &groups)?;
        }
        for (i, p) in s.perturbations.iter().enumerate() {
            let ci = b.cable_index(&format!("perturbation[{i}]"), &p.cable)?;
            let cable = b.cables[ci].clone();
            let mut arc = vec![0.0];
            for w in cable.nodes.windows(2) {
                let d = norm(sub(b.positions[w[1] as usize], b.positions[w[0] as usize]));
                arc.push(arc.last().unwrap() + d);
            }
            let total = *arc.last().unwrap();
            let k = p.mode as f64 * std::f64::consts::PI / total;
            for (j, (&node, &gs)) in cable.nodes.iter().zip(&cable.gradient_slots).enumerate() {
                // Material-coordinate derivative of s is the stretch |r_x| along the cable.
                let stretch = norm(b.gradients[gs as usize]);
                for c in 0..3 {
                    b.positions[node as usize][c] += p.amplitude[c] * (k * arc[j]).sin();
                    b.gradients[gs as usize][c] +=
                        p.amplitude[c] * k * (k * arc[j]).cos() * stretch;
                }
            }
        }
        let n_nodes = b.positions.len();
        let grad_offset = n_nodes as u32;
        for e in &mut b.elements {
            e.slots[1] += grad_offset;
            e.slots[3] += grad_offset;
        }
        for c in &mut b.cables {
            for g in &mut c.gradient_slots {
                *g += grad_offset;
            }
        }
        let mut q0 = b.positions.clone();
        q0.extend_from_slice(&b.gradients);
        let n_slots = q0.len();

        let mut entries = Vec::with_capacity(s.pins.len());
        for (i, p) in s.pins.iter().enumerate() {
            let key = format!("pin[{i}]");
            let (node, cable) = b.target(&key, &p.target())?;
            let held = p
                .dofs
                .resolve()
                .map_err(|why| ScenarioError::new(format!("{key}.dofs"), why))?;
            let mode = match p.kind {
                PinKind::Fixed => PinMode::Fixed,
                PinKind::Penalty => PinMode::Penalty {
                    stiffness: p.stiffness.unwrap_or(0.0),
                    damping: p.damping,
                },
            };
            let gradient = if held.any_gradient() {
                let c = &b.cables[cable.expect("validated: gradient pins name a cable")];
                let j = c
                    .nodes
                    .iter()
                    .position(|&n| n == node)
                    .expect("node on cable");
                Some((c.gradient_slots[j], c.name.clone()))
            } else {
                None
            };
            entries.push(super::pins::PinEntry {
                entry: i,
                node,
                gradient,
                held,
                mode,
                motion: motion_of(&p.motion),
            });
        }
        let super::pins::BuiltPins {
            pins,
            entries: pin_entry,
            held,
        } = super::pins::build_pins(&entries, &q0)?;
        let v0 = super::initial_velocity::Placement {
            cables: b
                .cables
                .iter()
                .map(|c| super::initial_velocity::CableSlots {
                    name: &c.name,
                    nodes: &c.nodes,
                    gradient_slots: &c.gradient_slots,
                })
                .collect(),
            node_names: &b.node_names,
            q0: &q0,
            n_nodes,
            fixed: pins
                .iter()
                .zip(&pin_entry)
                .filter(|(p, _)| p.mode == PinMode::Fixed)
                .map(|(p, &entry)| super::initial_velocity::FixedRate {
                    slot: p.slot,
                    entry,
                    rate: p.target(0.0).1,
                    comps: [true; 3],
                })
                .chain(held.iter().map(|h| {
                    let mut rate = [0.0; 3];
                    rate[h.comp] = h.target(0.0).1;
                    let mut comps = [false; 3];
                    comps[h.comp] = true;
                    super::initial_velocity::FixedRate {
                        slot: h.slot,
                        entry: h.entry,
                        rate,
                        comps,
                    }
                }))
                .collect(),
        }
        .velocities(&s.initial_velocities)?;
        let mut loads = Vec::new();
        for (i, l) in s.loads.iter().enumerate() {
            let (node, _) = b.target(&format!("load[{i}]"), &l.target())?;
            loads.push(Load {
                slot: node,
                force: l.force,
                start: l.start,
                end: l.end.unwrap_or(f64::INFINITY),
            });
        }
        let mut probes = Vec::new();
        for (i, p) in s.probes.iter().enumerate() {
            let (node, _) = b.target(&format!("probe[{i}]"), &p.target())?;
            probes.push(Probe {
                name: p.name.clone(),
                node,
            });
        }
        let mut gravity_load = vec![[0.0; 3]; n_slots];
        for e in &b.elements {
            let w = consistent_line_load(e.l0);
            let rho_a = groups[e.group as usize].rho_a;
            for (k, &slot) in e.slots.iter().enumerate() {
                for c in 0..3 {
                    gravity_load[slot as usize][c] += rho_a * s.simulation.gravity[c] * w[k];
                }
            }
        }
        Ok(NetModel {
            n_nodes,
            n_slots,
            elements: b.elements,
            groups,
            cables: b.cables,
            pins,
            held,
            loads,
            anchors: Vec::new(),
            probes,
            q0,
            v0,
            gravity_load,
            gravity: s.simulation.gravity,
            mass_kind: s.simulation.mass,
            mass_damping: s.simulation.mass_damping,
            node_names: b.node_names,
        })
    }

    /// Total mass of the net [kg].
    pub fn total_mass(&self) -> f64 {
        self.elements
            .iter()
            .map(|e| self.groups[e.group as usize].rho_a * e.l0)
            .sum()
    }

    /// The slots whose value is prescribed (fixed pins), flagged per slot.
    pub fn fixed_mask(&self) -> Vec<bool> {
        let mut m = vec![false; self.n_slots];
        for p in &self.pins {
            if p.mode == PinMode::Fixed {
                m[p.slot as usize] = true;
            }
        }
        m
    }
}

/// The CSR incidence of `n` slots over elements with slots `elem_slots`: slot s's entries
/// are `inc[start[s]..start[s + 1]]`, each `element * 4 + local slot`, in element order.
/// That is the fixed order of every gather, on the CPU and the GPU alike, which is why
/// both build it here.
pub fn incidence(elem_slots: &[[u32; 4]], n: usize) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; n + 1];
    for s in elem_slots {
        for &x in s {
            start[x as usize + 1] += 1;
        }
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut inc = vec![0u32; start[n] as usize];
    for (ie, s) in elem_slots.iter().enumerate() {
        for (local, &x) in s.iter().enumerate() {
            inc[fill[x as usize] as usize] = (ie * 4 + local) as u32;
            fill[x as usize] += 1;
        }
    }
    (start, inc)
}
