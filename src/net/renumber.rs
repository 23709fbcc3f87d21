//! The same network with its slots renumbered: the CPU backend stores q, v, f and a in
//! the order its team works through them (solver::cpu_layout), so that a thread's slots
//! lie together in memory.
//!
//! Why: the team splits the slots into blocks and a thread writes only its own blocks'
//! slots. In model numbering (positions by node, then gradients by cable) the blocks of a
//! net's two threads interleave slot by slot, and a cache line (64 B, 2.7 slots of three
//! f64) holds slots of both threads: every substep's update then moves lines between the
//! cores. Measured on jiang2020 (1609 elements, idle 2-core machine): the lumped solve and
//! update took 4.3x as long on two threads together as on one, and two threads ran the
//! deployment 1.4x slower than one. A straight cable's model order already is its block
//! order, which is why `hoopsim bench` never showed it.

use super::model::NetModel;

impl NetModel {
    /// This model with slot `s` renamed `new_of_old[s]` (a permutation of 0..n_slots):
    /// elements, pins, held components, loads, anchors, cables, probes, node names and
    /// the slot-indexed vectors (q0, v0, gravity_load) all follow. Element, cable and
    /// group indices are unchanged.
    ///
    /// The result no longer has the node positions in slots 0..n_nodes (`n_nodes` stays
    /// the count of nodes): it is a storage order for a backend, which maps back at its
    /// boundary, not a model to hand to code that reads node `i` from slot `i`.
    pub fn with_slots_renumbered(&self, new_of_old: &[u32]) -> NetModel {
        assert_eq!(new_of_old.len(), self.n_slots, "one new number per slot");
        let map = |s: u32| new_of_old[s as usize];
        let permute = |v: &[[f64; 3]]| {
            let mut out = vec![[0.0; 3]; v.len()];
            for (s, x) in v.iter().enumerate() {
                out[new_of_old[s] as usize] = *x;
            }
            out
        };
        let mut m = self.clone();
        for e in &mut m.elements {
            e.slots = e.slots.map(map);
        }
        for p in &mut m.pins {
            p.slot = map(p.slot);
        }
        for h in &mut m.held {
            h.slot = map(h.slot);
        }
        for l in &mut m.loads {
            l.slot = map(l.slot);
        }
        for a in &mut m.anchors {
            a.slot = map(a.slot);
        }
        for c in &mut m.cables {
            c.nodes.iter_mut().for_each(|s| *s = map(*s));
            c.gradient_slots.iter_mut().for_each(|s| *s = map(*s));
        }
        for p in &mut m.probes {
            p.node = map(p.node);
        }
        m.node_names.values_mut().for_each(|s| *s = map(*s));
        m.q0 = permute(&self.q0);
        m.v0 = permute(&self.v0);
        m.gravity_load = permute(&self.gravity_load);
        m
    }
}

#[cfg(test)]
mod tests {
    use crate::net::model::NetModel;
    use crate::scenario::parse_scenario;

    fn model() -> NetModel {
        let text = include_str!("../../scenarios/swinging_cable.toml");
        let s = parse_scenario(text).unwrap();
        NetModel::build(&s).unwrap()
    }

    /// A reversal: every slot reference and slot-indexed value moves with its slot, and
    /// renumbering back gives the model again.
    #[test]
    fn every_slot_reference_follows_and_the_inverse_restores_the_model() {
        let m = model();
        let n = m.n_slots as u32;
        let rev: Vec<u32> = (0..n).map(|s| n - 1 - s).collect();
        let r = m.with_slots_renumbered(&rev);
        for (a, b) in m.elements.iter().zip(&r.elements) {
            assert_eq!(b.slots, a.slots.map(|s| n - 1 - s));
        }
        for (a, b) in m.pins.iter().zip(&r.pins) {
            assert_eq!(b.slot, n - 1 - a.slot);
        }
        for s in 0..m.n_slots {
            assert_eq!(r.q0[n as usize - 1 - s], m.q0[s]);
            assert_eq!(r.v0[n as usize - 1 - s], m.v0[s]);
            assert_eq!(r.gravity_load[n as usize - 1 - s], m.gravity_load[s]);
        }
        for (name, s) in &m.node_names {
            assert_eq!(r.node_names[name], n - 1 - s);
        }
        let back = r.with_slots_renumbered(&rev);
        assert_eq!(format!("{back:?}"), format!("{m:?}"));
    }
}
