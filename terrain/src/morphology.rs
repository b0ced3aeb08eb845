//! Grey-scale morphology on height maps: erosion, dilation, opening, closing, white and black top-hat and the
//! morphological gradient, with flat structuring elements (disc, square, any boolean footprint) and a non-flat ball.
//!
//! Cells outside the map are ignored, which for flat elements equals scipy.ndimage's `mode='nearest'`; nodata cells
//! are ignored the same way (a data cell's result uses its data neighbours only) and stay nodata, their heights kept
//! as read (scipy with nodata cells set to +∞ for erosions and −∞ for dilations). Results equal scipy.ndimage's
//! `grey_erosion`, `grey_dilation`, `grey_opening`, `grey_closing`, `white_tophat`, `black_tophat` and
//! `morphological_gradient` (footprint for flat elements, structure for the ball) bit for bit; the tests compare with
//! fixtures a committed script made with scipy. Flat elements run in O(1) per cell per distinct row run (van Herk /
//! Gil-Werman running extrema over the element's row runs: a square is one run, a disc of radius r at most r + 1),
//! rows in parallel with rayon; the result never depends on the thread count. The ball is applied directly, O(k)
//! per cell, in f32 as scipy computes for float32 maps.

use rayon::prelude::*;

use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;

/// A structuring element.
#[derive(Clone, Debug, PartialEq)]
pub enum StructuringElement {
    /// Flat: the offsets with dx² + dy² ≤ r² (radius 1.5 covers the 8 neighbours, as in the thesis).
    Disc(f32),
    /// Flat: an n×n square (centred at n/2, as scipy centres even sizes).
    Square(usize),
    /// Flat: any boolean footprint, `width × height` row-major, centred at (width/2, height/2).
    Footprint {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
        /// `true` where the element is.
        mask: Vec<bool>,
    },
    /// Non-flat: the disc of radius r with heights √(r² − dx² − dy²) (the thesis's "sphere").
    Ball(f32),
}

/// A morphological operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MorphOp {
    /// Minimum over the element (minus its heights).
    Erosion,
    /// Maximum over the reflected element (plus its heights).
    Dilation,
    /// Dilation of the erosion.
    Opening,
    /// Erosion of the dilation.
    Closing,
    /// Original minus opening.
    WhiteTopHat,
    /// Closing minus original.
    BlackTopHat,
    /// Dilation minus erosion.
    Gradient,
}

impl std::str::FromStr for MorphOp {
    type Err = TerrainError;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "erosion" | "erode" => MorphOp::Erosion,
            "dilation" | "dilate" => MorphOp::Dilation,
            "opening" | "open" => MorphOp::Opening,
            "closing" | "close" => MorphOp::Closing,
            "white-tophat" | "white_tophat" => MorphOp::WhiteTopHat,
            "black-tophat" | "black_tophat" => MorphOp::BlackTopHat,
            "gradient" => MorphOp::Gradient,
            _ => {
                return Err(TerrainError::InvalidParameter {
                    name: "operation",
                    reason: format!(
                        "{s:?} (use erosion, dilation, opening, closing, white-tophat, black-tophat, gradient)"
                    ),
                });
            }
        })
    }
}

impl std::str::FromStr for StructuringElement {
    type Err = TerrainError;
    /// `disc:R`, `square:N` or `ball:R`.
    fn from_str(s: &str) -> Result<Self> {
        let bad = || TerrainError::InvalidParameter {
            name: "structuring element",
            reason: format!("{s:?} (use disc:R, square:N, ball:R)"),
        };
        let (kind, value) = s.split_once(':').ok_or_else(bad)?;
        let se = match kind {
            "disc" => StructuringElement::Disc(value.parse().map_err(|_| bad())?),
            "ball" => StructuringElement::Ball(value.parse().map_err(|_| bad())?),
            "square" => StructuringElement::Square(value.parse().map_err(|_| bad())?),
            _ => return Err(bad()),
        };
        se.validate()?;
        Ok(se)
    }
}

/// One element offset: (dx, dy, height).
type Offset = (isize, isize, f64);

/// The most offsets [`StructuringElement::offsets`] lists for an element not bounded by a map.
pub const MAX_OFFSETS: usize = 1 << 22;

impl StructuringElement {
    /// Checks the element without listing its offsets: a radius must be positive and finite, a square at least 1,
    /// a footprint non-empty and of the stated size.
    pub fn validate(&self) -> Result<()> {
        let bad = |reason: String| Err(TerrainError::InvalidParameter { name: "structuring element", reason });
        match self {
            StructuringElement::Disc(r) | StructuringElement::Ball(r) if !(r.is_finite() && *r > 0.0) => {
                bad(format!("radius {r} must be positive and finite"))
            }
            StructuringElement::Square(0) => bad("a square needs a side of at least 1".into()),
            StructuringElement::Footprint { width, height, mask } => {
                if width.checked_mul(*height) != Some(mask.len()) || !mask.iter().any(|m| *m) {
                    return bad(format!("a {width}×{height} footprint needs that many cells, some set"));
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// The offsets and heights, checked ([`StructuringElement::validate`]); refused beyond [`MAX_OFFSETS`] (an
    /// element used on a map is bounded by it: see [`StructuringElement::offsets_within`]).
    pub fn offsets(&self) -> Result<Vec<Offset>> {
        let side = 2 * MAX_OFFSETS;
        let v = self.offsets_within(side, side)?;
        if v.len() > MAX_OFFSETS {
            return Err(TerrainError::InvalidParameter {
                name: "structuring element",
                reason: format!("more than {MAX_OFFSETS} offsets; apply it to a map, which bounds it"),
            });
        }
        Ok(v)
    }

    /// The offsets that can reach a cell of a `width × height` map (larger ones never do: an element larger than
    /// the map is equivalent to its part within ±(width − 1, height − 1)), checked.
    pub fn offsets_within(&self, width: usize, height: usize) -> Result<Vec<Offset>> {
        self.validate()?;
        let (bx, by) = (width.saturating_sub(1), height.saturating_sub(1));
        let mut v = Vec::new();
        let push = |v: &mut Vec<Offset>, o: Offset| -> Result<()> {
            if v.len() >= MAX_OFFSETS.saturating_mul(4) {
                return Err(TerrainError::InvalidParameter {
                    name: "structuring element",
                    reason: format!("more than {} offsets within the map", MAX_OFFSETS * 4),
                });
            }
            v.push(o);
            Ok(())
        };
        match self {
            StructuringElement::Disc(r) | StructuringElement::Ball(r) => {
                let r = *r as f64;
                let (kx, ky) = (r.floor().min(bx as f64) as isize, r.floor().min(by as f64) as isize);
                for dy in -ky..=ky {
                    for dx in -kx..=kx {
                        let d2 = (dx as f64).powi(2) + (dy as f64).powi(2);
                        if d2 <= r * r {
                            let h = if matches!(self, StructuringElement::Ball(_)) { (r * r - d2).sqrt() } else { 0.0 };
                            push(&mut v, (dx, dy, h))?;
                        }
                    }
                }
            }
            StructuringElement::Square(n) => {
                // Centred at n / 2, as scipy centres even sizes: offsets −c ..= n − 1 − c, clamped to the map.
                let c = *n / 2;
                let (lo_x, hi_x) = (c.min(bx) as isize, (n - 1 - c).min(bx) as isize);
                let (lo_y, hi_y) = (c.min(by) as isize, (n - 1 - c).min(by) as isize);
                for dy in -lo_y..=hi_y {
                    for dx in -lo_x..=hi_x {
                        push(&mut v, (dx, dy, 0.0))?;
                    }
                }
            }
            StructuringElement::Footprint { width: fw, height: fh, mask } => {
                let (cx, cy) = (*fw / 2, *fh / 2);
                for y in 0..*fh {
                    for x in 0..*fw {
                        if !mask[y * fw + x] {
                            continue;
                        }
                        let (dx, dy) = (x as i128 - cx as i128, y as i128 - cy as i128);
                        if dx.unsigned_abs() <= bx as u128 && dy.unsigned_abs() <= by as u128 {
                            push(&mut v, (dx as isize, dy as isize, 0.0))?;
                        }
                    }
                }
            }
        }
        Ok(v)
    }

    /// Whether every height is zero.
    pub fn is_flat(&self) -> bool {
        !matches!(self, StructuringElement::Ball(_))
    }
}

/// Applies an operation.
///
/// ```
/// use terrain::HeightMap;
/// use terrain::morphology::{apply, MorphOp, StructuringElement};
///
/// let m = HeightMap::new(3, 3, vec![1.0, 2.0, 3.0, 4.0, 9.0, 6.0, 7.0, 8.0, 5.0], 1.0).unwrap();
/// let e = apply(&m, MorphOp::Erosion, &StructuringElement::Disc(1.5)).unwrap();
/// assert_eq!(e.at(1, 1), 1.0);
/// let d = apply(&m, MorphOp::Dilation, &StructuringElement::Disc(1.0)).unwrap();
/// assert_eq!(d.at(0, 0), 4.0, "the corner sees itself, its right and its lower neighbour");
/// ```
pub fn apply(map: &HeightMap, op: MorphOp, se: &StructuringElement) -> Result<HeightMap> {
    let offsets = se.offsets_within(map.width(), map.height())?;
    let flat = se.is_flat();
    // A flat element holding its centre gives every cell a finite extremum (the cell sees itself); without its
    // centre a cell may see no cell (beyond the border, or only nodata), and the ball's sums and all differences can
    // overflow: those results are checked, a non-finite one refused.
    let finite = flat && offsets.iter().any(|&(dx, dy, _)| dx == 0 && dy == 0);
    let f = map.data();
    let Some(mask) = map.nodata() else {
        let run = |data: &[f32], min: bool| extremum(data, map.width(), map.height(), &offsets, flat, min);
        let plain = |v: Vec<f32>| if finite { Ok(map.with_finite_data(v)) } else { map.with_data(v) };
        return match op {
            MorphOp::Erosion => plain(run(f, true)),
            MorphOp::Dilation => plain(run(f, false)),
            MorphOp::Opening => plain(run(&run(f, true), false)),
            MorphOp::Closing => plain(run(&run(f, false), true)),
            _ => map.with_data(derived(f, op, run)),
        };
    };
    // Nodata cells are ignored as cells beyond the border are: each pass sees them as the identity of its extremum
    // (+∞ for an erosion, −∞ for a dilation), so a data cell's result uses data cells only.
    let run = |data: &[f32], min: bool| {
        let identity = if min { f32::INFINITY } else { f32::NEG_INFINITY };
        let masked: Vec<f32> = data.par_iter().zip(mask).map(|(v, m)| if *m { identity } else { *v }).collect();
        extremum(&masked, map.width(), map.height(), &offsets, flat, min)
    };
    let mut out = derived(f, op, run);
    // Nodata cells keep their heights as read.
    out.par_iter_mut().zip(f.par_iter().zip(mask)).for_each(|(o, (v, m))| {
        if *m {
            *o = *v;
        }
    });
    if finite && matches!(op, MorphOp::Erosion | MorphOp::Dilation | MorphOp::Opening | MorphOp::Closing) {
        Ok(map.with_finite_data(out))
    } else {
        map.with_data(out)
    }
}

/// Operation `op` from the erosion / dilation pass `run` (`run(data, true)` erodes).
fn derived(f: &[f32], op: MorphOp, run: impl Fn(&[f32], bool) -> Vec<f32>) -> Vec<f32> {
    match op {
        MorphOp::WhiteTopHat => {
            let o = run(&run(f, true), false);
            f.iter().zip(&o).map(|(a, b)| a - b).collect()
        }
        MorphOp::BlackTopHat => {
            let c = run(&run(f, false), true);
            c.iter().zip(f).map(|(a, b)| a - b).collect()
        }
        MorphOp::Gradient => {
            let (d, e) = (run(f, false), run(f, true));
            d.iter().zip(&e).map(|(a, b)| a - b).collect()
        }
        MorphOp::Erosion => run(f, true),
        MorphOp::Dilation => run(f, false),
        MorphOp::Opening => run(&run(f, true), false),
        MorphOp::Closing => run(&run(f, false), true),
    }
}

/// Erosion (`min`) or dilation over the offsets. Dilation uses the reflected element, as scipy does.
fn extremum(f: &[f32], w: usize, h: usize, offsets: &[Offset], flat: bool, min: bool) -> Vec<f32> {
    let offsets: Vec<Offset> =
        if min { offsets.to_vec() } else { offsets.iter().map(|&(x, y, s)| (-x, -y, s)).collect() };
    if flat { flat_extremum(f, w, h, &offsets, min) } else { direct_extremum(f, w, h, &offsets, min) }
}

/// Non-flat: O(k) per cell, in the map's f32 with the heights rounded to f32 (`value ∓ height`), as scipy computes
/// for a float32 input.
fn direct_extremum(f: &[f32], w: usize, h: usize, offsets: &[Offset], min: bool) -> Vec<f32> {
    let offsets: Vec<(isize, isize, f32)> = offsets.iter().map(|&(x, y, s)| (x, y, s as f32)).collect();
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            let mut best = if min { f32::INFINITY } else { f32::NEG_INFINITY };
            for &(dx, dy, s) in &offsets {
                let (xx, yy) = (x as isize + dx, y as isize + dy);
                if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                    continue;
                }
                let v = f[yy as usize * w + xx as usize];
                best = if min { best.min(v - s) } else { best.max(v + s) };
            }
            *o = best;
        }
    });
    out
}

/// Flat: split the element into row runs (dy, x0..=x1); compute each distinct window's running extremum along
/// every row once (van Herk / Gil-Werman), then take the extremum over the element's rows.
fn flat_extremum(f: &[f32], w: usize, h: usize, offsets: &[Offset], min: bool) -> Vec<f32> {
    let mut runs: Vec<(isize, isize, isize)> = Vec::new();
    let mut sorted: Vec<(isize, isize)> = offsets.iter().map(|&(x, y, _)| (y, x)).collect();
    sorted.sort_unstable();
    for (y, x) in sorted {
        match runs.last_mut() {
            Some((ry, _, x1)) if *ry == y && *x1 + 1 == x => *x1 = x,
            _ => runs.push((y, x, x)),
        }
    }
    let mut windows: Vec<(isize, isize)> = runs.iter().map(|&(_, a, b)| (a, b)).collect();
    windows.sort_unstable();
    windows.dedup();
    let idx: Vec<(isize, usize)> =
        runs.iter().map(|&(dy, a, b)| (dy, windows.binary_search(&(a, b)).expect("listed"))).collect();
    let (dy_min, dy_max) = (idx.iter().map(|r| r.0).min().unwrap_or(0), idx.iter().map(|r| r.0).max().unwrap_or(0));
    let span = (dy_max - dy_min + 1) as usize;
    let identity = if min { f32::INFINITY } else { f32::NEG_INFINITY };
    let mut out = vec![identity; w * h];
    // Bands of rows in parallel; in each, a ring of the element's rows holds every window's running extremum of an
    // input row, computed once per band.
    let band = h.div_ceil(rayon::current_num_threads() * 4).max(16);
    out.par_chunks_mut(band * w).enumerate().for_each(|(b, chunk)| {
        let y0 = b * band;
        let rows = chunk.len() / w;
        let nwin = windows.len();
        let mut ring = vec![identity; span * nwin * w];
        let mut ring_row = vec![isize::MIN; span];
        let mut scratch = Scratch::default();
        for (r, o) in chunk.chunks_mut(w).enumerate() {
            let y = (y0 + r) as isize;
            for &(dy, k) in &idx {
                let yy = y + dy;
                if yy < 0 || yy >= h as isize {
                    continue;
                }
                let slot = yy.rem_euclid(span as isize) as usize;
                if ring_row[slot] != yy {
                    ring_row[slot] = yy;
                    let src = &f[yy as usize * w..yy as usize * w + w];
                    for (wi, &(a, bb)) in windows.iter().enumerate() {
                        let dst = &mut ring[(slot * nwin + wi) * w..(slot * nwin + wi + 1) * w];
                        running_extremum(src, a, bb, min, dst, &mut scratch);
                    }
                }
                let src = &ring[(slot * nwin + k) * w..(slot * nwin + k + 1) * w];
                if min {
                    for (a, v) in o.iter_mut().zip(src) {
                        *a = a.min(*v);
                    }
                } else {
                    for (a, v) in o.iter_mut().zip(src) {
                        *a = a.max(*v);
                    }
                }
            }
        }
        let _ = rows;
    });
    out
}

/// Buffers reused across rows.
#[derive(Default)]
struct Scratch {
    g: Vec<f32>,
    h: Vec<f32>,
}

/// `out[i] = extremum of row[i + a ..= i + b]` (cells outside ignored), in O(1) per cell (van Herk / Gil-Werman):
/// blocks of the window's length, prefix extrema forward and suffix extrema backward.
fn running_extremum(row: &[f32], a: isize, b: isize, min: bool, out: &mut [f32], scratch: &mut Scratch) {
    let n = row.len() as isize;
    let k = (b - a + 1) as usize;
    let identity = if min { f32::INFINITY } else { f32::NEG_INFINITY };
    let pick = |x: f32, y: f32| if min { x.min(y) } else { x.max(y) };
    if k <= 4 {
        // Short windows: directly, cheaper than the two sweeps.
        for i in 0..n {
            let (lo, hi) = ((i + a).max(0), (i + b).min(n - 1));
            let mut v = identity;
            for j in lo..=hi {
                v = pick(v, row[j as usize]);
            }
            out[i as usize] = v;
        }
        return;
    }
    // Padded index p = j − a: covers j from a to n − 1 + b.
    let len = (n + b - a) as usize;
    let get = |p: usize| {
        let j = p as isize + a;
        if j >= 0 && j < n { row[j as usize] } else { identity }
    };
    let (g, hh) = (&mut scratch.g, &mut scratch.h);
    g.clear();
    g.resize(len, identity);
    hh.clear();
    hh.resize(len, identity);
    for p in 0..len {
        g[p] = if p % k == 0 { get(p) } else { pick(g[p - 1], get(p)) };
    }
    for p in (0..len).rev() {
        hh[p] = if p % k == k - 1 || p == len - 1 { get(p) } else { pick(hh[p + 1], get(p)) };
    }
    // Window of output i covers padded p = i .. i + k − 1.
    for i in 0..n as usize {
        out[i] = pick(hh[i], g[i + k - 1]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(f: &[f32], w: usize, h: usize, offsets: &[Offset], min: bool) -> Vec<f32> {
        let offs: Vec<Offset> =
            if min { offsets.to_vec() } else { offsets.iter().map(|&(x, y, s)| (-x, -y, s)).collect() };
        direct_extremum(f, w, h, &offs, min)
    }

    #[test]
    fn fast_flat_equals_brute_force() {
        let (w, h) = (23, 17);
        let f: Vec<f32> = (0..w * h).map(|i| ((i * 7919) % 101) as f32 * 0.37 - 5.0).collect();
        let mask = vec![true, false, true, true, true, false, false, true, true, false, true, true];
        for se in [
            StructuringElement::Disc(1.5),
            StructuringElement::Disc(4.2),
            StructuringElement::Square(1),
            StructuringElement::Square(4),
            StructuringElement::Square(5),
            StructuringElement::Footprint { width: 4, height: 3, mask },
        ] {
            let offs = se.offsets().unwrap();
            for min in [true, false] {
                assert_eq!(extremum(&f, w, h, &offs, true, min), brute(&f, w, h, &offs, min), "{se:?} min={min}");
            }
        }
    }

    #[test]
    fn disc_radius_one_and_a_half_is_the_eight_neighbourhood() {
        assert_eq!(StructuringElement::Disc(1.5).offsets().unwrap().len(), 9);
        assert_eq!(StructuringElement::Disc(1.0).offsets().unwrap().len(), 5);
        assert!(StructuringElement::Disc(0.0).offsets().is_err());
        assert!(StructuringElement::Ball(-1.0).offsets().is_err());
        assert!(StructuringElement::Square(0).offsets().is_err());
        assert!("disc:0".parse::<StructuringElement>().is_err());
        assert_eq!("square:3".parse::<StructuringElement>().unwrap(), StructuringElement::Square(3));
        assert!("closing".parse::<MorphOp>().is_ok() && "smudge".parse::<MorphOp>().is_err());
    }

    #[test]
    fn an_element_without_its_centre_that_sees_no_cell_is_refused() {
        // Only the left neighbour: column 0 sees beyond the border, column 2 sees only nodata.
        let se = StructuringElement::Footprint { width: 3, height: 1, mask: vec![true, false, false] };
        let m = HeightMap::new(4, 1, vec![1.0, 2.0, 3.0, 4.0], 1.0).unwrap();
        assert!(matches!(apply(&m, MorphOp::Erosion, &se), Err(TerrainError::NonFinite { x: 0, y: 0 })));
        let inner = HeightMap::new(4, 1, vec![1.0, 2.0, 3.0, 4.0], 1.0).unwrap();
        let holed = inner.with_nodata(vec![false, false, false, true]).unwrap();
        let two = StructuringElement::Footprint { width: 3, height: 1, mask: vec![true, false, true] };
        // Columns 0 and 2 see only their right (column 1 and the nodata 3) or left neighbour.
        let e = apply(&holed, MorphOp::Erosion, &two).unwrap();
        assert_eq!(&e.data()[..3], &[2.0, 1.0, 2.0]);
        let shifted = StructuringElement::Footprint { width: 3, height: 1, mask: vec![false, false, true] };
        assert!(matches!(apply(&holed, MorphOp::Erosion, &shifted), Err(TerrainError::NonFinite { x: 2, y: 0 })));
    }

    #[test]
    fn derived_operations_follow_their_definitions() {
        let m = crate::generate(&crate::FractalParams { amplitude: 5.0, ..crate::FractalParams::new(4, 2) }).unwrap();
        let se = StructuringElement::Disc(2.0);
        let get = |op| apply(&m, op, &se).unwrap().into_data();
        let (e, d, o, c) =
            (get(MorphOp::Erosion), get(MorphOp::Dilation), get(MorphOp::Opening), get(MorphOp::Closing));
        for i in 0..m.data().len() {
            let f = m.data()[i];
            assert!(e[i] <= o[i] && o[i] <= f && f <= c[i] && c[i] <= d[i]);
        }
        let wt = get(MorphOp::WhiteTopHat);
        assert!(wt.iter().zip(m.data()).zip(&o).all(|((t, f), o)| *t == f - o));
        let g = get(MorphOp::Gradient);
        assert!(g.iter().zip(&d).zip(&e).all(|((g, d), e)| *g == d - e));
    }
}
