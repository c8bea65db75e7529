//! The seeded random streams: one PCG stream per work item, so that a result depends on the
//! seed alone, never on the number of threads or the order work is scheduled in.
//!
//! A user's seed is spread over the 128-bit PCG state by SplitMix64 (Steele, Lea and Flood,
//! "Fast splittable pseudorandom number generators", 2014); each kind of work (photon
//! batches, sensor gathers, pixels) first mixes the seed with its own constant, and each work
//! item (a batch's chunk, a sensor, a pixel tile) takes its own stream of that state
//! (`Pcg64::new(state, item)`), so no two items draw the same numbers.

/// The photon tracer's batches: the state is the user's seed itself.
pub(crate) fn photon_state(seed: u64) -> u128 {
    state_of(seed)
}

/// The gathers at sensors, one stream per sensor.
pub(crate) fn sensor_state(seed: u64) -> u128 {
    state_of(seed ^ 0xbb67_ae85_84ca_a73b)
}

/// The final pass's pixels, one stream per tile.
pub(crate) fn pixel_state(seed: u64) -> u128 {
    state_of(seed ^ 0x6a09_e667_f3bc_c908)
}

/// The PCG state for a seed (SplitMix64 spreads small seeds over the state).
fn state_of(seed: u64) -> u128 {
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let a = mix(seed.wrapping_add(0x9e37_79b9_7f4a_7c15));
    u128::from(a) << 64 | u128::from(mix(a))
}
