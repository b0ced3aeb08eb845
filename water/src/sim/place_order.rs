//! The store's order by place, for the reordering that lets grounded drops read the height map in sequence.
//!
//! The drops are ordered by the tile of 16 × 16 cells they are over, ties by index: a tile's heights (17 × 17
//! floats) stay in the first-level cache while its drops are stepped, so ordering the cells within a tile buys
//! nothing more. A stable counting sort finds that order in linear time: on a million drops of the rain bench it
//! took 6 ms where a parallel comparison sort of (cell key, index) pairs took about 20 (the whole reordering went
//! from about 50 ms to 25). It runs on one thread; the order never depends on the thread count.

use rayon::prelude::*;

/// The buffers of the sort, kept from one reordering to the next (the first touch of fresh pages cost as much as
/// the sort itself).
#[derive(Clone, Debug, Default)]
pub(super) struct PlaceOrder {
    tiles: Vec<u32>,
    order: Vec<u32>,
    counts: Vec<u32>,
}

impl PlaceOrder {
    /// The indices of drops `0..n` in order of `tile(i)` (each below `tiles`), ties in rising index.
    pub(super) fn sort(&mut self, n: usize, tiles: usize, tile: impl Fn(usize) -> u32 + Send + Sync) -> &[u32] {
        (0..n).into_par_iter().map(tile).collect_into_vec(&mut self.tiles);
        let Self { tiles: keys, order, counts } = self;
        counts.clear();
        counts.resize(tiles, 0);
        for &t in keys.iter() {
            counts[t as usize] += 1;
        }
        // Each tile's first place, then its drops in rising index.
        let mut start = 0;
        for c in counts.iter_mut() {
            (*c, start) = (start, start + *c);
        }
        order.resize(n, 0);
        for (i, &t) in keys.iter().enumerate() {
            let slot = &mut counts[t as usize];
            order[*slot as usize] = i as u32;
            *slot += 1;
        }
        order
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order is a comparison sort's of (tile, index) pairs, with runs of equal tiles, the first and the last
    /// tile, and an empty store.
    #[test]
    fn the_counting_sort_orders_as_sorting_tile_index_pairs() {
        let tiles = 1089;
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let keys: Vec<u32> = (0..20_000)
            .map(|i| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                match i % 97 {
                    0 => 0,
                    1 => tiles as u32 - 1,
                    _ => (s % (tiles as u64 / 8)) as u32 * 8,
                }
            })
            .collect();
        let mut want: Vec<(u32, u32)> = keys.iter().enumerate().map(|(i, &k)| (k, i as u32)).collect();
        want.sort_unstable();
        let want: Vec<u32> = want.into_iter().map(|(_, i)| i).collect();
        let mut order = PlaceOrder::default();
        assert_eq!(order.sort(keys.len(), tiles, |i| keys[i]), &want[..]);
        // Again with the buffers as the first sort left them, for fewer drops.
        let few: Vec<u32> = want.iter().copied().filter(|&i| i < 1000).collect();
        assert_eq!(order.sort(1000, tiles, |i| keys[i]), &few[..]);
        assert!(order.sort(0, tiles, |i| keys[i]).is_empty());
    }
}
