//! Named random streams derived from a run's seed.

/// A seed for one named random stream of a run, so that streams never share draws.
pub fn stream_seed(seed: u64, stream: &str, index: u64) -> u64 {
    // FNV-1a over the stream name, mixed with the run seed and index (SplitMix64 finaliser).
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for byte in stream.bytes() {
        hash = (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
    }
    let mut mixed =
        hash ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ index.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    mixed = (mixed ^ (mixed >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    mixed = (mixed ^ (mixed >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    mixed ^ (mixed >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_name_index_and_seed() {
        let base = stream_seed(7, "actions", 3);
        assert_eq!(base, stream_seed(7, "actions", 3));
        assert_ne!(base, stream_seed(7, "actions", 4));
        assert_ne!(base, stream_seed(7, "minibatches", 3));
        assert_ne!(base, stream_seed(8, "actions", 3));
    }
}
