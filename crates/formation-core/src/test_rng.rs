//! The unit tests' random numbers: one small deterministic generator, so every randomized test
//! replays exactly.

/// A xorshift64 generator (Marsaglia 2003, shifts 13, 7, 17) started at `seed` (not 0): each
/// call returns the next 64-bit state.
pub(crate) fn xorshift(mut seed: u64) -> impl FnMut() -> u64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    }
}
