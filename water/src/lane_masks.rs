//! Tables that turn a mask of eight SIMD lanes into the lanes' indices and their count: a list of the lanes that
//! pass a test is then written in one vector store and its length moved by the count (x86-64's baseline has no
//! popcount instruction: a table is one load, where `count_ones` is a dozen instructions); and the reverse, a
//! mask's bits as a select mask of lanes.

/// For each mask of eight lanes, the indices of its set lanes in rising order (then zeros), as `$t`.
macro_rules! compact_table {
    ($t:ty) => {{
        let mut table = [[0 as $t; 8]; 256];
        let mut mask = 0;
        while mask < 256 {
            let (mut lane, mut m) = (0, 0);
            while lane < 8 {
                if mask >> lane & 1 == 1 {
                    table[mask][m] = lane as $t;
                    m += 1;
                }
                lane += 1;
            }
            mask += 1;
        }
        table
    }};
}
pub(crate) use compact_table;

/// The number of set bits of each mask of eight lanes.
pub(crate) const COUNT8: [u8; 256] = {
    let mut table = [0u8; 256];
    let mut mask = 0;
    while mask < 256 {
        table[mask] = (mask as u32).count_ones() as u8;
        mask += 1;
    }
    table
};

/// The lanes of `bits` as a select mask: all ones in lane `k` where bit `k` is set, zeros elsewhere.
#[inline]
pub(crate) fn lane_mask(bits: u32) -> wide::f32x8 {
    use wide::i32x8;
    let lane = i32x8::from([1, 2, 4, 8, 16, 32, 64, 128]);
    wide::bytemuck::cast((i32x8::splat(bits as i32) & lane).simd_eq(lane))
}
