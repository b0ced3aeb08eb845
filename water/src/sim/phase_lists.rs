//! A chunk's drops listed by phase, eight phases at a time.
//!
//! The phases are bytes (`Phase` is `repr(u8)`: air 0, ground 1), so eight of them are one `u64`: a byte test
//! without carries between bytes marks those equal to a phase, a multiplication gathers the marks into an 8-bit mask,
//! and a table gives the mask's lanes as indices, written in one store (the list's length moved by the mask's
//! count). About four instructions a drop, where a loop over the drops took fourteen.

use super::Phase;
use crate::lane_masks::COUNT8;

/// For each mask of eight lanes, its set lanes in rising order (then zeros).
const COMPACT: [[u16; 8]; 256] = crate::lane_masks::compact_table!(u16);

/// The bytes of `x` equal to `byte`, as a mask of eight bits (bit `k`: byte `k`, little-endian).
#[inline(always)]
fn equal_bytes(x: u64, byte: u8) -> usize {
    const LOW7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    let t = x ^ (byte as u64 * 0x0101_0101_0101_0101);
    // The high bit of each byte of `t` that is zero (no carry crosses bytes: each byte's low seven bits plus 0x7f
    // stays within the byte).
    let zero = !(((t & LOW7) + LOW7) | t | LOW7);
    // Bit 7 of byte k to bit k.
    (((zero >> 7).wrapping_mul(0x0102_0408_1020_4080)) >> 56) as usize
}

/// Appends the lanes of `mask` (offset by `base`) to `list` from `len`, in one store (`list` has room for eight past
/// its end); returns the new length.
#[inline(always)]
fn append(list: &mut [u16], len: usize, base: u16, mask: usize) -> usize {
    let lanes = wide::u16x8::from(COMPACT[mask]) + wide::u16x8::splat(base);
    list[len..len + 8].copy_from_slice(&lanes.to_array());
    len + COUNT8[mask] as usize
}

/// Lists the chunk indices of the falling drops in `air` and of the grounded ones in `ground`, each in rising order;
/// returns their lengths. Both lists need room for eight entries past the drops (`phase.len() + 8`), and `phase`
/// holds at most 2¹⁶ drops.
pub(super) fn split(phase: &[Phase], air: &mut [u16], ground: &mut [u16]) -> (usize, usize) {
    assert!(phase.len() <= 1 << 16 && air.len() >= phase.len() + 8 && ground.len() >= phase.len() + 8);
    let (mut na, mut ng) = (0, 0);
    let (eights, rest) = phase.as_chunks::<8>();
    for (k, eight) in eights.iter().enumerate() {
        let x = u64::from_le_bytes(eight.map(|p| p as u8));
        let base = (8 * k) as u16;
        na = append(air, na, base, equal_bytes(x, Phase::Air as u8));
        ng = append(ground, ng, base, equal_bytes(x, Phase::Ground as u8));
    }
    for (j, &p) in rest.iter().enumerate() {
        let j = (8 * eights.len() + j) as u16;
        air[na] = j;
        na += (p == Phase::Air) as usize;
        ground[ng] = j;
        ng += (p == Phase::Ground) as usize;
    }
    (na, ng)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lists_hold_each_phase_in_order() {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        for n in (0..70).chain([4096, 4095]) {
            for mix in 0..4 {
                let phase: Vec<Phase> = (0..n)
                    .map(|_| match (next() % 4, mix) {
                        (_, 0) => Phase::Air,
                        (_, 1) => Phase::Ground,
                        (3, _) => Phase::Resting,
                        (r, _) => [Phase::Air, Phase::Ground, Phase::Air][r as usize],
                    })
                    .collect();
                let (mut air, mut ground) = (vec![0u16; n + 8], vec![0u16; n + 8]);
                let (na, ng) = split(&phase, &mut air, &mut ground);
                let want = |q: Phase| (0..n as u16).filter(|&j| phase[j as usize] == q).collect::<Vec<_>>();
                assert_eq!(air[..na], want(Phase::Air)[..], "{n} drops, mix {mix}");
                assert_eq!(ground[..ng], want(Phase::Ground)[..], "{n} drops, mix {mix}");
            }
        }
        // Every byte value against every phase byte: the test marks exactly the equal ones.
        for b in 0..=255u8 {
            for q in [0u8, 1, 2] {
                let x = u64::from_le_bytes([b, q, b, b, q, q, b, 0]);
                let want = (0..8).fold(0, |m, k| m | ((x.to_le_bytes()[k] == q) as usize) << k);
                assert_eq!(equal_bytes(x, q), want, "byte {b} against {q}");
            }
        }
    }
}
