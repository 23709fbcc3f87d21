//! The point cloud's default cadence on big nets, so that a long run's recording stays
//! within its size budget: 2 GB for 500 simulated seconds (issue 12), 4 MB per simulated
//! second in all.
//!
//! `/net/positions` is what grows with the net: 13 bytes per node and frame (x, y, z as f32
//! and the tension bin), 382 kB per frame for jiang2020 refined to 101 713 elements
//! (29 402 nodes), 7.6 MB per simulated second at the default 0.05 s. zstd takes a frame of
//! that net to 24% (the fold state, measured) up to ~50% (the same frame with its nodes
//! scattered by 1-20 cm and quantised again: coordinates that lost their regularity), so
//! compression alone may not keep 500 s under 2 GB. The rule: when a scenario leaves
//! `output.positions_interval` out, its default 0.05 s is raised to the smallest multiple
//! of 0.05 s at which the cloud's *uncompressed* bytes stay within
//! [`CLOUD_BYTES_PER_S`] = 3.5 MB per simulated second (1.75 GB per 500 s before
//! compression), leaving 0.5 MB/s for everything else (an antenna's scalar topics at
//! 0.01 s take ~0.15 MB/s uncompressed, the scene at 0.1 s 0.03 MB/s, message indexes and
//! framing ~0.08 MB/s). Nets of up to 13 461 nodes keep 0.05 s (jiang2020: 0.05 s,
//! 101 713 elements: 0.15 s). A value the scenario (or `--set`) gives is always kept.

/// Uncompressed point-cloud bytes per simulated second the default cadence allows.
pub const CLOUD_BYTES_PER_S: f64 = 3.5e6;

/// `output.positions_interval` when the scenario leaves it out, before the rule [s].
pub const BASE_POSITIONS_INTERVAL: f64 = 1.0 / 20.0;

/// Bytes of one node in a `/net/positions` frame (x, y, z f32 and the tension bin u8).
pub const CLOUD_NODE_BYTES: usize = 13;

/// The default `output.positions_interval` of a net of `nodes` nodes [s].
pub fn default_positions_interval(nodes: usize) -> f64 {
    let per_frame = (nodes * CLOUD_NODE_BYTES) as f64;
    let k = (per_frame / (CLOUD_BYTES_PER_S * BASE_POSITIONS_INTERVAL)).ceil();
    // k / 20 rather than k x 0.05: 3 / 20 is the double nearest 0.15, 3 x 0.05 is not.
    k.max(1.0) / 20.0
}

/// Whether the scenario text (with the `--set` overrides applied) sets
/// `output.positions_interval` itself.
pub fn positions_interval_given(text: &str) -> bool {
    let Ok(doc) = text.parse::<toml::Table>() else {
        return false;
    };
    doc.get("output")
        .and_then(|o| o.as_table())
        .is_some_and(|o| o.contains_key("positions_interval"))
}

/// The note a run prints when the default was raised for a net of `nodes` nodes.
pub fn raised_note(interval: f64, nodes: usize) -> Option<String> {
    (interval > BASE_POSITIONS_INTERVAL && interval == default_positions_interval(nodes)).then(|| {
        format!(
            "note: /net/positions every {interval} s (default {BASE_POSITIONS_INTERVAL} s raised for {nodes} nodes: \
             the cloud's {} kB per frame within {} MB per simulated second; set output.positions_interval to choose)",
            nodes * CLOUD_NODE_BYTES / 1000,
            CLOUD_BYTES_PER_S / 1e6
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0.05 s up to 13 461 nodes (13 461 x 13 B = 175 kB = 3.5 MB/s x 0.05 s), then the
    /// next multiples: 29 402 nodes (jiang2020 at 101 713 elements) 0.15 s, and the raw
    /// cloud rate never above 3.5 MB/s.
    #[test]
    fn the_default_cadence_keeps_the_cloud_within_its_rate() {
        assert_eq!(default_positions_interval(470), 0.05);
        assert_eq!(default_positions_interval(13_461), 0.05);
        assert_eq!(default_positions_interval(13_462), 0.1);
        assert_eq!(default_positions_interval(29_402), 0.15);
        for nodes in [1, 1000, 13_462, 29_402, 100_001, 1_000_000] {
            let rate = (nodes * CLOUD_NODE_BYTES) as f64 / default_positions_interval(nodes);
            assert!(
                rate <= CLOUD_BYTES_PER_S * (1.0 + 1e-12),
                "{nodes} nodes: {rate} B/s"
            );
        }
        assert!(raised_note(0.05, 470).is_none());
        assert!(raised_note(default_positions_interval(29_402), 29_402).is_some());
    }

    #[test]
    fn a_given_interval_is_recognised() {
        assert!(positions_interval_given(
            "[output]\npositions_interval = 0.05\n"
        ));
        assert!(!positions_interval_given("[output]\ninterval = 0.01\n"));
        assert!(!positions_interval_given("[simulation]\nduration = 1.0\n"));
    }
}
