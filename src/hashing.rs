//! Hash maps and sets whose iteration order depends only on what went into them.
//!
//! The standard library seeds its default hasher at random in every process, so anything
//! built by walking such a map (a hull's horizon, groups of vertices, an edge list) could come
//! out in another order, and a mesh with other triangles, from one run to the next. Every map
//! in the crate uses these types instead (clippy's `disallowed-types`, in `clippy.toml`, says
//! so where the standard ones are named), so a job gives the same files on every run.

/// The standard SipHash hasher with its fixed default keys.
pub type FixedState = std::hash::BuildHasherDefault<std::collections::hash_map::DefaultHasher>;

/// A `std::collections::HashMap` with [`FixedState`].
#[allow(clippy::disallowed_types)]
pub type HashMap<K, V> = std::collections::HashMap<K, V, FixedState>;

/// A `std::collections::HashSet` with [`FixedState`].
#[allow(clippy::disallowed_types)]
pub type HashSet<K> = std::collections::HashSet<K, FixedState>;

/// A fast hasher for integer keys (lattice indices, vertex ids): each word is mixed in with
/// the SplitMix64 finaliser, so every output bit depends on every input bit. Deterministic,
/// like [`FixedState`], but some ten times quicker than SipHash on one `u64`; not meant for
/// keys an adversary chooses.
#[derive(Clone, Copy, Debug, Default)]
pub struct IntegerHasher(u64);

impl std::hash::Hasher for IntegerHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }

    fn write_u64(&mut self, x: u64) {
        let mut z = (self.0 ^ x).wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        self.0 = z ^ (z >> 31);
    }

    fn write_u32(&mut self, x: u32) {
        self.write_u64(x as u64)
    }

    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64)
    }
}

/// A `std::collections::HashMap` with [`IntegerHasher`], for integer keys.
#[allow(clippy::disallowed_types)]
pub type IntegerMap<K, V> = std::collections::HashMap<K, V, std::hash::BuildHasherDefault<IntegerHasher>>;

#[cfg(test)]
mod tests {
    use super::*;

    /// Two maps filled alike walk their keys alike: the order does not depend on a seed drawn
    /// per map (the standard `RandomState` draws one per map as well as per process).
    #[test]
    #[allow(clippy::disallowed_types)]
    fn maps_filled_alike_iterate_alike() {
        let fill = || (0..1000u32).map(|i| (i.wrapping_mul(2_654_435_761), i)).collect::<HashMap<u32, u32>>();
        let (a, b) = (fill(), fill());
        assert!(a.keys().eq(b.keys()));
        let std_order = |m: &std::collections::HashMap<u32, u32>| m.keys().copied().collect::<Vec<_>>();
        let random: Vec<Vec<u32>> = (0..8).map(|_| std_order(&a.iter().map(|(k, v)| (*k, *v)).collect())).collect();
        // The standard maps (the thing this module avoids) do differ between instances.
        assert!(random.windows(2).any(|w| w[0] != w[1]), "std maps iterated alike 8 times");
    }

    /// Keys that differ in one bit land in different buckets of a small table, and maps filled
    /// alike iterate alike.
    #[test]
    fn integer_keys_spread_over_the_table() {
        use std::hash::BuildHasher;
        let state = std::hash::BuildHasherDefault::<IntegerHasher>::default();
        let buckets: HashSet<u64> = (0..64).map(|b| state.hash_one(1u64 << b) & 63).collect();
        assert!(buckets.len() > 32, "{} buckets of 64", buckets.len());
        let fill = || (0..1000u64).map(|i| (i << 21, i)).collect::<IntegerMap<u64, u64>>();
        assert!(fill().keys().eq(fill().keys()));
    }
}
