//! The memory budget of a scenario, computed from its counts before anything large is
//! built, and the refusal of a scenario that would not fit the machine.
//!
//! `hoopsim check`, `fold` and `run` all call [`refuse_beyond_machine`] first, so a
//! scenario at the documented element limit (10^8) is refused with exit 2 and the figure
//! instead of aborting on a failed allocation inside the generator, the form-finding or the
//! model build.
//!
//! The estimate is linear in the counts with per-element and per-slot byte figures
//! measured as the peak resident set of `hoopsim run --no-record` on jiang2020 refined to
//! 10^5 and 2 x 10^5 elements (README, "Scaling": the peak of the whole pipeline, scenario
//! entries, form-finding factor, model, CPU backend), rounded up. Consistent mass adds its
//! envelope factor, bounded from the counts by the profile of an RCM-ordered net
//! (documented below).

use super::{MassKind, Scenario, ScenarioError};

/// Peak bytes per element of the whole pipeline with lumped mass (measured 2.2 kB per
/// element at 2 x 10^5 elements, `tools/scaling.sh`; rounded up).
pub const BYTES_PER_ELEMENT: u64 = 2600;
/// Fixed part: the binary, its libraries and the allocator (measured ~9 MB for an empty
/// run of a small scenario).
pub const BYTES_FIXED: u64 = 16 << 20;

/// Bytes per position or gradient slot besides the elements' share (state, velocity,
/// forces and mass of the backend, the model's copies and the name map: 890 000 named
/// nodes with one cable, 1.1e2 MiB of backend and model; rounded up).
pub const BYTES_PER_SLOT: u64 = 256;
/// Peak bytes of parsing per byte of scenario text: the TOML document tree, the spans and
/// the deserialised entries (measured: a 51.7 MB file of 890 000 `[[node]]` tables peaks
/// at 2.43 GB, 47 bytes per byte; rounded up).
pub const PARSE_BYTES_PER_BYTE: u64 = 64;

/// What a scenario will need, from its counts alone.
#[derive(Clone, Debug, PartialEq)]
pub struct Budget {
    /// Net elements.
    pub elements: u64,
    /// Position and gradient slots (3 DOF each).
    pub slots: u64,
    /// Estimated peak resident bytes.
    pub bytes: u64,
    /// The key that sets the size (named in a refusal).
    pub key: String,
}

/// Counts the elements and slots a scenario will mesh, without meshing it.
pub fn budget(s: &Scenario) -> Budget {
    let mut elements: u64 = 0;
    let mut nodes: u64 = s.nodes.len() as u64;
    // Each cable holds its own gradient slot at each of its mesh nodes.
    let mut gradients: u64 = 0;
    let mut key = "cable".to_string();
    let mut largest = 0u64;
    for (i, c) in s.cables.iter().enumerate() {
        let e = (c.elements as u64).saturating_mul(c.points.len().saturating_sub(1) as u64);
        elements = elements.saturating_add(e);
        // Interior nodes of the mesh plus coordinate points (named nodes counted above).
        nodes = nodes.saturating_add(e.saturating_add(1));
        gradients = gradients.saturating_add(e.saturating_add(1));
        if e > largest {
            largest = e;
            key = format!("cable[{i}].elements");
        }
    }
    if let (Some(t), Some(n)) = (&s.truss, &s.net) {
        let c = crate::net::generator::expected_counts(t.cells, n.subdivision, n.tie_elements);
        let e = c.total_elements as u64;
        elements = elements.saturating_add(e);
        // Every net edge is its own cable: two gradient slots per element; interior tie
        // nodes (tie_elements - 1 per tie) besides the two nets' nodes.
        let ties = (c.nodes_per_net - t.cells) as u64;
        nodes = nodes
            .saturating_add(2 * c.nodes_per_net as u64)
            .saturating_add((c.tie_elements as u64).saturating_sub(ties));
        gradients = gradients.saturating_add(2 * e);
        if e >= largest {
            key = if n.tie_elements > 1 && c.tie_elements > c.total_elements / 2 {
                "net.tie_elements".into()
            } else {
                "net.subdivision".into()
            };
        }
    }
    let slots = nodes.saturating_add(gradients);
    let mut bytes = BYTES_FIXED
        .saturating_add(elements.saturating_mul(BYTES_PER_ELEMENT))
        .saturating_add(slots.saturating_mul(BYTES_PER_SLOT));
    if s.simulation.mass == MassKind::Consistent {
        // Envelope factor of the RCM-ordered consistent mass: a net of N slots has a
        // profile of about sqrt(N) entries per row (a 2D mesh), 8 bytes each, held once in
        // f64 while factoring and once in the backend's precision.
        let per_row = (slots as f64).sqrt().max(8.0) as u64;
        bytes = bytes.saturating_add(slots.saturating_mul(per_row).saturating_mul(16));
    }
    Budget {
        elements,
        slots,
        bytes,
        key,
    }
}

/// Total memory of this machine [bytes] (MemTotal of /proc/meminfo), if readable.
pub fn machine_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    meminfo_total(&text)
}

/// MemTotal [bytes] from the text of /proc/meminfo.
pub fn meminfo_total(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

/// Refuses (exit 2, naming the key that sets the size) a scenario whose estimated peak
/// memory exceeds `available` bytes.
pub fn refuse_beyond(s: &Scenario, available: u64) -> Result<Budget, ScenarioError> {
    let b = budget(s);
    if b.bytes > available {
        return Err(ScenarioError::new(
            b.key.clone(),
            format!(
                "the scenario meshes {} elements ({} slots), which need about {:.3e} bytes ({:.1} GiB) of memory; this machine has {:.3e} bytes ({:.1} GiB) (MemTotal in /proc/meminfo). Use fewer elements (about {:.2e} fit)",
                b.elements,
                b.slots,
                b.bytes as f64,
                b.bytes as f64 / GIB,
                available as f64,
                available as f64 / GIB,
                b.elements as f64 * available as f64 / b.bytes as f64,
            ),
        ));
    }
    Ok(b)
}

/// [`refuse_beyond`] against this machine's memory (no refusal where /proc/meminfo is
/// unreadable).
pub fn refuse_beyond_machine(s: &Scenario) -> Result<Budget, ScenarioError> {
    refuse_beyond(s, machine_memory().unwrap_or(u64::MAX))
}

/// Refuses (key `file`) scenario text of `len` bytes whose parse alone would exceed
/// `available` bytes ([`PARSE_BYTES_PER_BYTE`]), before it is parsed.
pub fn refuse_text_beyond(len: u64, available: u64) -> Result<(), ScenarioError> {
    let need = len.saturating_mul(PARSE_BYTES_PER_BYTE);
    if need > available {
        return Err(ScenarioError::new(
            "file",
            format!(
                "{len} bytes of scenario text need about {:.3e} bytes ({:.1} GiB) to parse; this machine has {:.3e} bytes ({:.1} GiB) (MemTotal in /proc/meminfo)",
                need as f64,
                need as f64 / GIB,
                available as f64,
                available as f64 / GIB
            ),
        ));
    }
    Ok(())
}

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meminfo_total_is_read_in_bytes() {
        let t = "MemTotal:       24576000 kB\nMemFree:         1000 kB\n";
        assert_eq!(meminfo_total(t), Some(24_576_000 * 1024));
        assert_eq!(meminfo_total("MemFree: 3 kB\n"), None);
    }

    /// The refusal names the key that sets the size and the figures; the same scenario
    /// passes with room to spare. Counts from the closed formulas of the generator
    /// (jiang2020 at m = 69: 201 193 elements).
    #[test]
    fn budget_counts_and_refusal() {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/jiang2020.toml"),
        )
        .unwrap()
        .replace("subdivision = 6", "subdivision = 69");
        let s = crate::scenario::parse_scenario(&text).unwrap();
        let b = budget(&s);
        assert_eq!(b.elements, 201_193);
        assert_eq!(b.key, "net.subdivision");
        assert!(refuse_beyond(&s, b.bytes).is_ok());
        let e = refuse_beyond(&s, b.bytes - 1).unwrap_err().to_string();
        assert!(
            e.contains("net.subdivision") && e.contains("201193 elements"),
            "{e}"
        );
        let e = refuse_text_beyond(1 << 30, 1 << 30)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`file`"), "{e}");
    }
}
