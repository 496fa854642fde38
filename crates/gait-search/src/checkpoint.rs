//! The identity of a grid run (basins, atlases, sweeps): what the CLI's checkpoints and a
//! merge of shards check ([`Provenance`], [`fingerprint`]). Writing checkpoints (the partial
//! file of a run, resuming it) is the CLI's: the library reads and writes no files.

use serde::{Deserialize, Serialize};

/// What identifies a run apart from its shard: stored in the final `<name>.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Provenance {
    /// `basin`, `atlas` or `sweep`.
    pub kind: String,
    /// Fingerprint of the specification ([`fingerprint`]).
    pub spec: String,
    /// What the run's figures are titled after (the walker's label), so that a merge of the
    /// shards draws the figures the unsharded run draws. Empty if unknown.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub title: String,
}

/// 64-bit FNV-1a of `text`, as 16 hexadecimal digits: the same on every platform and run.
pub fn fingerprint(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprints_are_fnv1a() {
        // Reference values of 64-bit FNV-1a.
        assert_eq!(fingerprint(""), "cbf29ce484222325");
        assert_eq!(fingerprint("a"), "af63dc4c8601ec8c");
        assert_ne!(fingerprint("basin 1"), fingerprint("basin 2"));
    }
}
