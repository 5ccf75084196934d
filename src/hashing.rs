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
}
