//! Grey-scale morphology on height maps: erosion, dilation, opening, closing, white and black top-hat and the
//! morphological gradient, with flat structuring elements (disc, square, any boolean footprint) and a non-flat ball.
//!
//! Cells outside the map are ignored, which for flat elements equals scipy.ndimage's `mode='nearest'`; nodata cells
//! are ignored the same way (a data cell's result uses its data neighbours only) and stay nodata, their heights kept
//! as read (scipy with nodata cells set to +∞ for erosions and −∞ for dilations). Results equal scipy.ndimage's
//! `grey_erosion`, `grey_dilation`, `grey_opening`, `grey_closing`, `white_tophat`, `black_tophat` and
//! `morphological_gradient` (footprint for flat elements, structure for the ball) bit for bit; the tests compare with
//! fixtures a committed script made with scipy. Flat elements are separable into row runs: each distinct run's
//! running extremum along a row is computed once per row (a 3-wide run in one pass over shifted slices, other short
//! runs one pass per offset, the centred runs of a disc or odd square one pass per radius, the others in O(1) per
//! cell by van Herk / Gil-Werman), and a result row is the extremum of the element's rows of those (a square: the
//! column extremum of row extrema), in bands of rows in parallel with rayon; the result never depends on the thread
//! count. Nodata is masked row by row as rows are read; openings, closings and top-hats run both passes in one sweep
//! (the first pass's rows feed the second as they are made, the top-hat's difference taken as rows are stored). The
//! ball is applied directly, O(k) per cell, in f32 as scipy computes for float32 maps.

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
    let (f, mask) = (map.data(), map.nodata());
    // Nodata cells are ignored as cells beyond the border are: each pass sees them as the identity of its extremum
    // (+∞ for an erosion, −∞ for a dilation), so a data cell's result uses data cells only.
    let run = |data: &[f32], min: bool, finish: Finish| {
        extremum(data, mask, map.width(), map.height(), &offsets, flat, min, finish)
    };
    // Flat openings, closings and top-hats: both passes in one sweep (the intermediate map is never stored).
    let reflected: Vec<Offset> = offsets.iter().map(|&(x, y, s)| (-x, -y, s)).collect();
    let two = |first_min: bool, finish: Finish| {
        let element = |min: bool| (if min { &offsets[..] } else { &reflected[..] }, min);
        flat_two_passes(f, mask, map.width(), map.height(), element(first_min), element(!first_min), finish)
    };
    let mut out = match op {
        MorphOp::Opening if flat => two(true, Finish::Keep),
        MorphOp::Closing if flat => two(false, Finish::Keep),
        MorphOp::WhiteTopHat if flat => two(true, Finish::SubtractFrom(f)),
        MorphOp::BlackTopHat if flat => two(false, Finish::Subtract(f)),
        MorphOp::Erosion => run(f, true, Finish::Keep),
        MorphOp::Dilation => run(f, false, Finish::Keep),
        MorphOp::Opening => run(&run(f, true, Finish::Keep), false, Finish::Keep),
        MorphOp::Closing => run(&run(f, false, Finish::Keep), true, Finish::Keep),
        MorphOp::WhiteTopHat => run(&run(f, true, Finish::Keep), false, Finish::SubtractFrom(f)),
        MorphOp::BlackTopHat => run(&run(f, false, Finish::Keep), true, Finish::Subtract(f)),
        MorphOp::Gradient => {
            let e = run(f, true, Finish::Keep);
            run(f, false, Finish::Subtract(&e))
        }
    };
    if let Some(mask) = mask {
        // Nodata cells keep their heights as read.
        out.par_iter_mut().zip(f.par_iter().zip(mask)).for_each(|(o, (v, m))| {
            if *m {
                *o = *v;
            }
        });
    }
    if finite && matches!(op, MorphOp::Erosion | MorphOp::Dilation | MorphOp::Opening | MorphOp::Closing) {
        Ok(map.with_finite_data(out))
    } else {
        map.with_data(out)
    }
}

/// Erosion (`min`) or dilation over the offsets, cells under `mask` ignored, `finish` applied to the result.
/// Dilation uses the reflected element, as scipy does.
#[allow(clippy::too_many_arguments)]
fn extremum(
    f: &[f32],
    mask: Option<&[bool]>,
    w: usize,
    h: usize,
    offsets: &[Offset],
    flat: bool,
    min: bool,
    finish: Finish,
) -> Vec<f32> {
    let offsets: Vec<Offset> =
        if min { offsets.to_vec() } else { offsets.iter().map(|&(x, y, s)| (-x, -y, s)).collect() };
    if flat {
        return flat_extremum(f, mask, w, h, &offsets, min, finish);
    }
    let identity = if min { f32::INFINITY } else { f32::NEG_INFINITY };
    let masked: Vec<f32>;
    let src = match mask {
        Some(mask) => {
            masked = f.par_iter().zip(mask).map(|(v, m)| if *m { identity } else { *v }).collect();
            &masked
        }
        None => f,
    };
    let mut out = direct_extremum(src, w, h, &offsets, min);
    match finish {
        Finish::Keep => {}
        Finish::SubtractFrom(other) => out.par_iter_mut().zip(other).for_each(|(a, v)| *a = v - *a),
        Finish::Subtract(other) => out.par_iter_mut().zip(other).for_each(|(a, v)| *a -= v),
    }
    out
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

/// What a flat pass does with each result row before it stores it: nothing, or a difference with a map of the same
/// size (the top-hats and the gradient, fused into their last pass instead of a pass of their own).
#[derive(Clone, Copy)]
enum Finish<'a> {
    /// The extremum itself.
    Keep,
    /// `other − extremum` (the white top-hat: the map minus its opening).
    SubtractFrom(&'a [f32]),
    /// `extremum − other` (the black top-hat: closing minus the map; the gradient: dilation minus erosion).
    Subtract(&'a [f32]),
}

/// A flat element split into row runs (dy, x0..=x1) for one pass (erosion if `min`): each distinct window's running
/// extremum along an input row is computed once (short windows directly over shifted slices, centred ones one pass
/// a radius, others van Herk / Gil-Werman), and a result row is the extremum over the element's rows of those: a
/// square is the column extremum of its row extrema.
struct Element {
    windows: Vec<(isize, isize)>,
    /// (dy, window) per run.
    runs: Vec<(isize, usize)>,
    dy_min: isize,
    dy_max: isize,
    /// Windows all centred (discs, odd squares): every width from one pass per radius.
    centred: bool,
    min: bool,
    identity: f32,
}

impl Element {
    fn new(offsets: &[Offset], min: bool) -> Self {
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
        let runs: Vec<(isize, usize)> =
            runs.iter().map(|&(dy, a, b)| (dy, windows.binary_search(&(a, b)).expect("listed"))).collect();
        let dy_min = runs.iter().map(|r| r.0).min().unwrap_or(0);
        let dy_max = runs.iter().map(|r| r.0).max().unwrap_or(0);
        let centred = windows.iter().all(|&(a, b)| a == -b);
        let identity = if min { f32::INFINITY } else { f32::NEG_INFINITY };
        Element { windows, runs, dy_min, dy_max, centred, min, identity }
    }
}

/// One band's sweep of an [`Element`] down a `w × h` map: a ring of the element's rows holds every window's running
/// extremum of the input rows loaded so far. Input rows are loaded once each, in increasing order.
struct Sweep<'e> {
    e: &'e Element,
    w: usize,
    h: usize,
    span: usize,
    ring: Vec<f32>,
    /// The next input row to load.
    next: usize,
    scratch: Scratch,
    /// Where in the ring the rows of the result row being made start.
    rows: Vec<usize>,
}

impl<'e> Sweep<'e> {
    fn new(e: &'e Element, w: usize, h: usize) -> Self {
        let span = (e.dy_max - e.dy_min + 1) as usize;
        Sweep {
            e,
            w,
            h,
            span,
            ring: vec![e.identity; span * e.windows.len() * w],
            next: 0,
            scratch: Scratch::default(),
            rows: Vec::new(),
        }
    }

    /// The input rows result row `y` needs that are not loaded yet.
    fn need(&self, y: usize) -> std::ops::Range<usize> {
        let lo = (y as isize + self.e.dy_min).clamp(0, self.h as isize) as usize;
        let hi = (y as isize + self.e.dy_max + 1).clamp(0, self.h as isize) as usize;
        lo.max(self.next)..hi.max(lo.max(self.next))
    }

    /// Loads input row `yy` (its cells to ignore already the identity).
    fn load(&mut self, yy: usize, src: &[f32]) {
        let (w, nwin) = (self.w, self.e.windows.len());
        let slot = yy % self.span;
        let dst = &mut self.ring[slot * nwin * w..(slot + 1) * nwin * w];
        if self.e.centred {
            centred_extrema(src, &self.e.windows, self.e.min, dst, &mut self.scratch);
        } else {
            for (k, &(a, b)) in self.e.windows.iter().enumerate() {
                running_extremum(src, a, b, self.e.min, &mut dst[k * w..(k + 1) * w], &mut self.scratch);
            }
        }
        self.next = yy + 1;
    }

    /// Result row `y` into `o`, every row of [`Sweep::need`] loaded.
    fn emit(&mut self, y: usize, o: &mut [f32]) {
        let (w, nwin) = (self.w, self.e.windows.len());
        self.rows.clear();
        for &(dy, k) in &self.e.runs {
            let yy = y as isize + dy;
            if yy >= 0 && yy < self.h as isize {
                self.rows.push((yy as usize % self.span * nwin + k) * w);
            }
        }
        let row = |i: usize| &self.ring[self.rows[i]..self.rows[i] + w];
        // Ring rows never hold NaN (extrema start from the identity), so copying the first equals taking its
        // extremum with the identity; the first three rows in one pass, then one pass a row.
        let min = self.e.min;
        let done = match self.rows.len() {
            0 => {
                o.fill(self.e.identity);
                0
            }
            1 => {
                o.copy_from_slice(row(0));
                1
            }
            2 if min => {
                o.iter_mut().zip(row(0).iter().zip(row(1))).for_each(|(a, (u, v))| *a = u.min(*v));
                2
            }
            2 => {
                o.iter_mut().zip(row(0).iter().zip(row(1))).for_each(|(a, (u, v))| *a = u.max(*v));
                2
            }
            _ => {
                let three = o.iter_mut().zip(row(0).iter().zip(row(1)).zip(row(2)));
                if min {
                    three.for_each(|(a, ((u, v), x))| *a = u.min(*v).min(*x));
                } else {
                    three.for_each(|(a, ((u, v), x))| *a = u.max(*v).max(*x));
                }
                3
            }
        };
        for i in done..self.rows.len() {
            if min {
                o.iter_mut().zip(row(i)).for_each(|(a, v)| *a = a.min(*v));
            } else {
                o.iter_mut().zip(row(i)).for_each(|(a, v)| *a = a.max(*v));
            }
        }
    }
}

/// Row `y` of `f` into `buf` with the cells under `mask` set to `identity`, or the row itself without a mask.
fn source_row<'a>(
    f: &'a [f32],
    mask: Option<&[bool]>,
    w: usize,
    y: usize,
    identity: f32,
    buf: &'a mut [f32],
) -> &'a [f32] {
    let row = &f[y * w..(y + 1) * w];
    match mask {
        Some(m) => {
            for ((d, v), m) in buf.iter_mut().zip(row).zip(&m[y * w..(y + 1) * w]) {
                *d = if *m { identity } else { *v };
            }
            buf
        }
        None => row,
    }
}

/// Applies `finish` to result row `y`.
fn finish_row(o: &mut [f32], finish: Finish, y: usize) {
    let (w, at) = (o.len(), y * o.len());
    match finish {
        Finish::Keep => {}
        Finish::SubtractFrom(other) => o.iter_mut().zip(&other[at..at + w]).for_each(|(a, v)| *a = v - *a),
        Finish::Subtract(other) => o.iter_mut().zip(&other[at..at + w]).for_each(|(a, v)| *a -= v),
    }
}

/// Bands of rows for the parallel sweeps: a few per thread (each recomputes the rows it shares with the band above).
fn band_rows(h: usize) -> usize {
    h.div_ceil(rayon::current_num_threads() * 4).max(16)
}

/// One flat pass (erosion if `min`) over `offsets`, cells under `mask` ignored (read as the extremum's identity,
/// row by row, without a masked copy of the map), `finish` applied to each result row as it is stored.
fn flat_extremum(
    f: &[f32],
    mask: Option<&[bool]>,
    w: usize,
    h: usize,
    offsets: &[Offset],
    min: bool,
    finish: Finish,
) -> Vec<f32> {
    let e = Element::new(offsets, min);
    // Zeroed memory comes from the allocator as untouched pages: each cell is written once, by its band.
    let mut out = vec![0.0f32; w * h];
    let band = band_rows(h);
    out.par_chunks_mut(band * w).enumerate().for_each(|(b, chunk)| {
        let mut sweep = Sweep::new(&e, w, h);
        let mut buf = vec![0.0f32; if mask.is_some() { w } else { 0 }];
        for (r, o) in chunk.chunks_mut(w).enumerate() {
            let y = b * band + r;
            for yy in sweep.need(y) {
                let src = source_row(f, mask, w, yy, e.identity, &mut buf);
                sweep.load(yy, src);
            }
            sweep.emit(y, o);
            finish_row(o, finish, y);
        }
    });
    out
}

/// Two flat passes in one sweep (the opening, closing and top-hats): the first pass's result rows feed the second
/// as they are made, a band at a time, so the intermediate map is never stored. Each pass ignores the cells under
/// `mask` as [`flat_extremum`] does; the result equals the two passes run one after the other.
#[allow(clippy::too_many_arguments)]
fn flat_two_passes(
    f: &[f32],
    mask: Option<&[bool]>,
    w: usize,
    h: usize,
    first: (&[Offset], bool),
    second: (&[Offset], bool),
    finish: Finish,
) -> Vec<f32> {
    let (e1, e2) = (Element::new(first.0, first.1), Element::new(second.0, second.1));
    let mut out = vec![0.0f32; w * h];
    let band = band_rows(h);
    out.par_chunks_mut(band * w).enumerate().for_each(|(b, chunk)| {
        let (mut s1, mut s2) = (Sweep::new(&e1, w, h), Sweep::new(&e2, w, h));
        let mut buf = vec![0.0f32; if mask.is_some() { w } else { 0 }];
        let mut mid = vec![0.0f32; w];
        for (r, o) in chunk.chunks_mut(w).enumerate() {
            let y = b * band + r;
            for y2 in s2.need(y) {
                for y1 in s1.need(y2) {
                    let src = source_row(f, mask, w, y1, e1.identity, &mut buf);
                    s1.load(y1, src);
                }
                s1.emit(y2, &mut mid);
                if let Some(m) = mask {
                    mid.iter_mut()
                        .zip(&m[y2 * w..(y2 + 1) * w])
                        .filter(|(_, m)| **m)
                        .for_each(|(v, _)| *v = e2.identity);
                }
                s2.load(y2, &mid);
            }
            s2.emit(y, o);
            finish_row(o, finish, y);
        }
    });
    out
}

/// Buffers reused across rows.
#[derive(Default)]
struct Scratch {
    g: Vec<f32>,
    h: Vec<f32>,
}

/// The running extrema of `row` over centred windows `[−m, m]` (cells outside ignored), window `k` of `windows`
/// into `dst[k·n ..][.. n]`: radius 1 directly, then radius m + 1 as the extremum of radius m one cell left and one
/// right (the two cover it for m ≥ 1; at a row's end the one inside covers it alone), one vectorised pass a radius.
fn centred_extrema(row: &[f32], windows: &[(isize, isize)], min: bool, dst: &mut [f32], scratch: &mut Scratch) {
    let n = row.len();
    let top = windows.iter().map(|w| w.1).max().unwrap_or(0) as usize;
    let store = |m: usize, level: &[f32], dst: &mut [f32]| {
        for (k, &(_, b)) in windows.iter().enumerate() {
            if b as usize == m {
                dst[k * n..(k + 1) * n].copy_from_slice(level);
            }
        }
    };
    store(0, row, dst);
    if top == 0 {
        return;
    }
    let (mut cur, mut next) = (std::mem::take(&mut scratch.g), std::mem::take(&mut scratch.h));
    cur.resize(n, 0.0);
    next.resize(n, 0.0);
    running_extremum(row, -1, 1, min, &mut cur, scratch);
    for m in 1..=top {
        store(m, &cur, dst);
        if m == top {
            break;
        }
        if n >= 2 {
            let inner = next[1..n - 1].iter_mut().zip(cur[..n - 2].iter().zip(&cur[2..]));
            if min {
                inner.for_each(|(o, (l, r))| *o = l.min(*r));
            } else {
                inner.for_each(|(o, (l, r))| *o = l.max(*r));
            }
            (next[0], next[n - 1]) = (cur[1], cur[n - 2]);
        } else {
            next.copy_from_slice(&cur);
        }
        std::mem::swap(&mut cur, &mut next);
    }
    (scratch.g, scratch.h) = (cur, next);
}

/// Windows up to this long are taken directly over shifted slices (k vectorised passes); longer ones by van Herk.
const SHORT_WINDOW: usize = 8;

/// `out[i] = extremum of row[i + a ..= i + b]` (cells outside ignored), in O(1) per cell (van Herk / Gil-Werman):
/// blocks of the window's length, prefix extrema forward and suffix extrema backward.
fn running_extremum(row: &[f32], a: isize, b: isize, min: bool, out: &mut [f32], scratch: &mut Scratch) {
    let n = row.len() as isize;
    let k = (b - a + 1) as usize;
    let identity = if min { f32::INFINITY } else { f32::NEG_INFINITY };
    if a == -1 && b == 1 && n >= 2 {
        // The 3-wide window (3×3 squares, the 8-neighbourhood): one pass over three shifted slices, ends apart.
        let n = n as usize;
        let pick = |x: f32, y: f32| if min { x.min(y) } else { x.max(y) };
        let inner = out[1..n - 1].iter_mut().zip(row[..n - 2].iter().zip(&row[1..n - 1]).zip(&row[2..]));
        if min {
            inner.for_each(|(o, ((l, c), r))| *o = l.min(*c).min(*r));
        } else {
            inner.for_each(|(o, ((l, c), r))| *o = l.max(*c).max(*r));
        }
        (out[0], out[n - 1]) = (pick(row[0], row[1]), pick(row[n - 2], row[n - 1]));
        return;
    }
    if k <= SHORT_WINDOW {
        // Short windows: one pass per offset d over the cells i whose i + d is inside the row, each a loop over
        // two contiguous slices that vectorises.
        out.fill(identity);
        for d in a..=b {
            let (lo, hi) = ((-d).max(0).min(n), (n - d).min(n).max(0));
            if lo >= hi {
                continue;
            }
            let (lo, hi) = (lo as usize, hi as usize);
            let src = &row[(lo as isize + d) as usize..(hi as isize + d) as usize];
            if min {
                for (o, v) in out[lo..hi].iter_mut().zip(src) {
                    *o = o.min(*v);
                }
            } else {
                for (o, v) in out[lo..hi].iter_mut().zip(src) {
                    *o = o.max(*v);
                }
            }
        }
        return;
    }
    let pick = |x: f32, y: f32| if min { x.min(y) } else { x.max(y) };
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
                let fast = extremum(&f, None, w, h, &offs, true, min, Finish::Keep);
                assert_eq!(fast, brute(&f, w, h, &offs, min), "{se:?} min={min}");
            }
        }
    }

    /// A reproducible stream of heights with many ties (a 64-bit LCG's high bits, 0.25 steps in −50 ..= 50).
    fn random(n: usize, seed: u64) -> Vec<u64> {
        let mut s = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                s >> 33
            })
            .collect()
    }

    fn random_map(w: usize, h: usize, seed: u64) -> Vec<f32> {
        random(w * h, seed).iter().map(|r| (r % 401) as f32 * 0.25 - 50.0).collect()
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Elements covering the short-window passes, van Herk windows (longer than [`SHORT_WINDOW`]), even squares,
    /// discs of several row runs and footprints with holes or without their centre.
    fn elements() -> Vec<StructuringElement> {
        vec![
            StructuringElement::Disc(1.0),
            StructuringElement::Disc(1.5),
            StructuringElement::Disc(2.5),
            StructuringElement::Disc(5.3),
            StructuringElement::Square(1),
            StructuringElement::Square(2),
            StructuringElement::Square(3),
            StructuringElement::Square(8),
            StructuringElement::Square(11),
            StructuringElement::Footprint {
                width: 5,
                height: 2,
                mask: vec![true, false, true, true, false, false, true, false, false, true],
            },
            StructuringElement::Footprint {
                width: 3,
                height: 3,
                mask: vec![false, true, false, false, false, false, true, false, true],
            },
            StructuringElement::Footprint { width: 13, height: 1, mask: (0..13).map(|i| i != 6).collect() },
        ]
    }

    #[test]
    fn the_row_passes_equal_brute_force_on_random_maps_with_and_without_nodata() {
        let sizes = [(1, 1), (1, 9), (9, 1), (1, 40), (40, 1), (2, 3), (23, 17), (37, 5), (5, 41), (64, 3)];
        for (si, &(w, h)) in sizes.iter().enumerate() {
            let f = random_map(w, h, si as u64);
            let sparse: Vec<bool> = random(w * h, 100 + si as u64).iter().map(|r| r % 5 == 0).collect();
            let mut dense: Vec<bool> = vec![true; w * h];
            dense[(w * h) / 2] = false;
            for se in elements() {
                let offs = se.offsets_within(w, h).unwrap();
                for min in [true, false] {
                    let fast = extremum(&f, None, w, h, &offs, true, min, Finish::Keep);
                    assert_eq!(bits(&fast), bits(&brute(&f, w, h, &offs, min)), "{w}×{h} {se:?} min={min}");
                    for mask in [&sparse, &dense] {
                        let id = if min { f32::INFINITY } else { f32::NEG_INFINITY };
                        let masked: Vec<f32> = f.iter().zip(mask).map(|(v, m)| if *m { id } else { *v }).collect();
                        let fast = extremum(&f, Some(mask), w, h, &offs, true, min, Finish::Keep);
                        let slow = brute(&masked, w, h, &offs, min);
                        assert_eq!(bits(&fast), bits(&slow), "{w}×{h} {se:?} min={min} with nodata");
                    }
                }
            }
        }
    }

    #[test]
    fn two_passes_in_one_sweep_equal_two_sweeps() {
        // Odd sizes, 1×N and N×1, with and without nodata, on one thread (one band) and three (bands of 16 rows).
        for (si, &(w, h)) in [(1, 1), (1, 30), (30, 1), (23, 17), (7, 53), (40, 40)].iter().enumerate() {
            let f = random_map(w, h, 50 + si as u64);
            let mask: Vec<bool> = random(w * h, 60 + si as u64).iter().map(|r| r % 4 == 0).collect();
            for se in elements() {
                let offs = se.offsets_within(w, h).unwrap();
                let refl: Vec<Offset> = offs.iter().map(|&(x, y, s)| (-x, -y, s)).collect();
                for first_min in [true, false] {
                    let pick = |min: bool| (if min { &offs[..] } else { &refl[..] }, min);
                    for m in [None, Some(&mask[..])] {
                        let one = extremum(&f, m, w, h, &offs, true, first_min, Finish::Keep);
                        let two = extremum(&one, m, w, h, &offs, true, !first_min, Finish::SubtractFrom(&f));
                        for threads in [1, 3] {
                            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                            let fused = pool.install(|| {
                                flat_two_passes(
                                    &f,
                                    m,
                                    w,
                                    h,
                                    pick(first_min),
                                    pick(!first_min),
                                    Finish::SubtractFrom(&f),
                                )
                            });
                            let what = format!(
                                "{w}×{h} {se:?} first_min={first_min} nodata={} threads={threads}",
                                m.is_some()
                            );
                            assert_eq!(bits(&fused), bits(&two), "{what}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn bands_do_not_change_the_result() {
        // 100 rows: one band with one thread, seven 16-row bands with three, each recomputing the rows above it.
        let (w, h) = (19, 100);
        let f = random_map(w, h, 7);
        let mask: Vec<bool> = random(w * h, 8).iter().map(|r| r % 7 == 0).collect();
        for se in [StructuringElement::Square(3), StructuringElement::Disc(4.5), StructuringElement::Square(12)] {
            let offs = se.offsets_within(w, h).unwrap();
            let on = |threads: usize, m: Option<&[bool]>| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| extremum(&f, m, w, h, &offs, true, true, Finish::Keep))
            };
            assert_eq!(bits(&on(1, None)), bits(&on(3, None)), "{se:?}");
            assert_eq!(bits(&on(1, Some(&mask))), bits(&on(3, Some(&mask))), "{se:?} with nodata");
            assert_eq!(bits(&on(3, None)), bits(&brute(&f, w, h, &offs, true)), "{se:?}");
        }
    }

    #[test]
    fn fused_differences_equal_the_separate_ones_with_and_without_nodata() {
        for &(w, h) in &[(31, 22), (1, 17), (17, 1)] {
            let f = random_map(w, h, (w * h) as u64);
            let plain = HeightMap::new(w, h, f.clone(), 1.0).unwrap();
            let mask: Vec<bool> = random(w * h, 3).iter().map(|r| r % 6 == 0).collect();
            let holed = plain.clone().with_nodata(mask.clone()).unwrap();
            for m in [&plain, &holed] {
                for se in [StructuringElement::Square(3), StructuringElement::Disc(2.0), StructuringElement::Ball(1.5)]
                {
                    let get = |op| apply(m, op, &se).unwrap().into_data();
                    let (e, d, o, c) =
                        (get(MorphOp::Erosion), get(MorphOp::Dilation), get(MorphOp::Opening), get(MorphOp::Closing));
                    let keep = |v: Vec<f32>| -> Vec<u32> {
                        let nodata = m.nodata();
                        v.iter()
                            .enumerate()
                            .map(|(i, x)| if nodata.is_some_and(|n| n[i]) { f[i] } else { *x }.to_bits())
                            .collect()
                    };
                    let white: Vec<f32> = f.iter().zip(&o).map(|(a, b)| a - b).collect();
                    let black: Vec<f32> = c.iter().zip(&f).map(|(a, b)| a - b).collect();
                    let grad: Vec<f32> = d.iter().zip(&e).map(|(a, b)| a - b).collect();
                    assert_eq!(bits(&get(MorphOp::WhiteTopHat)), keep(white), "{w}×{h} {se:?}");
                    assert_eq!(bits(&get(MorphOp::BlackTopHat)), keep(black), "{w}×{h} {se:?}");
                    assert_eq!(bits(&get(MorphOp::Gradient)), keep(grad), "{w}×{h} {se:?}");
                    if m.nodata().is_some() {
                        assert!(
                            mask.iter().enumerate().filter(|(_, n)| **n).all(|(i, _)| e[i] == f[i] && o[i] == f[i])
                        );
                    }
                }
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
