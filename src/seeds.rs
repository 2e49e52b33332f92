//! Seeds: the one mixing function every derived seed goes through (calibration points, campaign
//! runs, held-out streams), so that the same inputs give the same numbers everywhere.

/// SplitMix64's finaliser of one 64-bit word (a bijection that mixes every input bit into every
/// output bit).
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
