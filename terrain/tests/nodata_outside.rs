//! A nodata cell is outside the map: a map framed by a ring of nodata cells (holding heights lower and higher than
//! any data) gives, on its data cells, exactly what the bare map gives for every algorithm; and on maps with nodata
//! holes, D8 directions and flow accumulation keep the rule cell by cell (checked against a brute-force D8).

use std::path::Path;

use terrain::HeightMap;
use terrain::depressions::{d8_directions, depressions, fill_depressions, flow_accumulation, merge_tree};
use terrain::morphology::{MorphOp, StructuringElement, apply};
use terrain::watershed::{
    Connectivity, Drain, NEIGHBOURS, flood_watershed, rain_watershed, regional_minima, watershed_lines,
};

fn load(dir: &str, name: &str) -> HeightMap {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(dir).join(name);
    terrain::io::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// Margins of the nodata frame: top, left, right, bottom.
const FRAME: (usize, usize, usize, usize) = (2, 1, 3, 2);

/// `m` inside a frame of nodata cells whose heights alternate far below and far above the data.
fn framed(m: &HeightMap) -> HeightMap {
    let (t, l, r, b) = FRAME;
    let (w, h) = (m.width() + l + r, m.height() + t + b);
    let mut data = vec![0.0; w * h];
    let mut mask = vec![true; w * h];
    for (i, v) in data.iter_mut().enumerate() {
        *v = if i % 3 == 0 { 1e4 } else { -1e4 };
    }
    for y in 0..m.height() {
        for x in 0..m.width() {
            data[(y + t) * w + x + l] = m.at(x, y);
            mask[(y + t) * w + x + l] = false;
        }
    }
    HeightMap::new(w, h, data, m.cell_size()).unwrap().with_nodata(mask).unwrap()
}

/// The raster index in the framed map of cell `i` of the bare map of width `w`.
fn inner(i: usize, w: usize) -> usize {
    let (t, l, r, _) = FRAME;
    (i / w + t) * (w + l + r) + i % w + l
}

/// The values of a framed map's result at the bare map's cells.
fn crop<T: Copy>(v: &[T], bare: &HeightMap) -> Vec<T> {
    (0..bare.data().len()).map(|i| v[inner(i, bare.width())]).collect()
}

fn frame_cells(f: &HeightMap) -> impl Iterator<Item = usize> + '_ {
    let mask = f.nodata().unwrap();
    (0..mask.len()).filter(|&i| mask[i])
}

#[test]
fn a_nodata_frame_is_the_border() {
    for input in ["dem", "rnd"] {
        let m = load("watershed", &format!("{input}.input.npy"));
        let f = framed(&m);
        let w = m.width();
        // Filling, and D8 and accumulation on the filled maps.
        let (fm, ff) = (fill_depressions(&m), fill_depressions(&f));
        assert_eq!(crop(ff.data(), &m), fm.data(), "{input}: filling");
        let (dm, df) = (d8_directions(&fm), d8_directions(&ff));
        let mapped: Vec<usize> = dm.iter().map(|&j| inner(j, w)).collect();
        assert_eq!(crop(&df, &m), mapped, "{input}: D8");
        assert!(frame_cells(&f).all(|i| df[i] == i), "{input}: nodata points to itself");
        let (am, af) = (flow_accumulation(&fm), flow_accumulation(&ff));
        assert_eq!(crop(&af, &m), am, "{input}: accumulation");
        assert!(frame_cells(&f).all(|i| af[i] == 0), "{input}: no accumulation on nodata");
        // Minima and watersheds.
        for c in [Connectivity::Four, Connectivity::Eight] {
            let ((mm, lm), (mf, lf)) = (regional_minima(&m, c), regional_minima(&f, c));
            assert_eq!(mm.len(), mf.len(), "{input} {c:?}: as many minima");
            assert_eq!(crop(&lf, &m), lm, "{input} {c:?}: minima");
            let (wm, wf) = (flood_watershed(&m, None, c).unwrap(), flood_watershed(&f, None, c).unwrap());
            assert_eq!(crop(&wf, &m), wm, "{input} {c:?}: flooding");
            assert!(frame_cells(&f).all(|i| wf[i] == 0 && lf[i] == 0));
        }
        for rule in [Drain::Lowest, Drain::Steepest] {
            let ((lm, _), (lf, _)) = (rain_watershed(&m, rule), rain_watershed(&f, rule));
            assert_eq!(crop(&lf, &m), lm, "{input} {rule:?}: rain");
            assert!(frame_cells(&f).all(|i| lf[i] == 0));
            let (wm, wf) = (watershed_lines(&lm, m.width()), watershed_lines(&lf, f.width()));
            assert_eq!(crop(&wf, &m), wm, "{input} {rule:?}: no line along the nodata frame");
            assert!(frame_cells(&f).all(|i| !wf[i]));
        }
        // Depressions and the merge tree.
        let (pm, pf) = (depressions(&m), depressions(&f));
        assert_eq!(pm.len(), pf.len(), "{input}: as many depressions");
        let (t, l, _, _) = FRAME;
        for (a, b) in pm.iter().zip(&pf) {
            let shifted: Vec<(usize, usize)> = a.cells.iter().map(|&(x, y)| (x + l, y + t)).collect();
            assert_eq!(shifted, b.cells);
            assert_eq!((a.level, a.bottom, a.volume), (b.level, b.bottom, b.volume));
            assert_eq!((a.spill_point.0 + l, a.spill_point.1 + t), b.spill_point, "{input}: spill point");
        }
        let (tm, tf) = (merge_tree(&m), merge_tree(&f));
        assert_eq!(crop(&tf.labels, &m), tm.labels, "{input}: merge tree basins");
        assert_eq!((tm.nodes.len(), &tm.spill_level), (tf.nodes.len(), &tf.spill_level), "{input}: merge tree");
        // Morphology.
        for se in [StructuringElement::Disc(1.5), StructuringElement::Square(4), StructuringElement::Ball(2.0)] {
            for op in [MorphOp::Erosion, MorphOp::Dilation, MorphOp::Opening, MorphOp::BlackTopHat, MorphOp::Gradient] {
                let (rm, rf) = (apply(&m, op, &se).unwrap(), apply(&f, op, &se).unwrap());
                assert_eq!(crop(rf.data(), &m), rm.data(), "{input} {se:?} {op:?}");
                assert_eq!(rf.nodata(), f.nodata());
            }
        }
    }
}

/// An independent D8 on data cells: the steepest drop per distance to a lower data neighbour, the first in
/// [`NEIGHBOURS`] order on ties; `None` where no data neighbour is lower.
fn brute_d8(m: &HeightMap, i: usize) -> Option<usize> {
    let (w, h) = (m.width() as isize, m.height() as isize);
    let mask = m.nodata().unwrap();
    let (x, y) = (i as isize % w, i as isize / w);
    let mut best: Option<(f32, usize)> = None;
    for (dx, dy) in NEIGHBOURS {
        let (xx, yy) = (x + dx, y + dy);
        if xx < 0 || yy < 0 || xx >= w || yy >= h || mask[(yy * w + xx) as usize] {
            continue;
        }
        let j = (yy * w + xx) as usize;
        let drop = (m.data()[i] - m.data()[j]) / if dx != 0 && dy != 0 { std::f32::consts::SQRT_2 } else { 1.0 };
        if drop > 0.0 && best.is_none_or(|b| drop > b.0) {
            best = Some((drop, j));
        }
    }
    best.map(|b| b.1)
}

fn beside_nodata_or_border(m: &HeightMap, i: usize) -> bool {
    let (w, h) = (m.width() as isize, m.height() as isize);
    let mask = m.nodata().unwrap();
    let (x, y) = (i as isize % w, i as isize / w);
    NEIGHBOURS.iter().any(|(dx, dy)| {
        let (xx, yy) = (x + dx, y + dy);
        xx < 0 || yy < 0 || xx >= w || yy >= h || mask[(yy * w + xx) as usize]
    })
}

#[test]
fn d8_and_accumulation_on_maps_with_holes() {
    for input in ["dem", "rnd"] {
        let raw = load("nodata", &format!("{input}.input.npy"));
        for (what, m) in [("raw", raw.clone()), ("filled", fill_depressions(&raw))] {
            let mask = m.nodata().expect("nodata cells").to_vec();
            let to = d8_directions(&m);
            let acc = flow_accumulation(&m);
            let mut outlets_beside_nodata = 0;
            for i in 0..to.len() {
                if mask[i] {
                    assert_eq!((to[i], acc[i]), (i, 0), "{input} {what}: nodata cell {i}");
                    continue;
                }
                assert!(!mask[to[i]], "{input} {what}: data cell {i} drains into nodata");
                assert!(acc[i] >= 1);
                match brute_d8(&m, i) {
                    Some(j) => assert_eq!(to[i], j, "{input} {what}: cell {i}"),
                    None if beside_nodata_or_border(&m, i) => {
                        assert_eq!(to[i], i, "{input} {what}: cell {i} beside nodata or the border is an outlet");
                        outlets_beside_nodata += 1;
                    }
                    // A flat cell inside: drains to an equal neighbour, or is a pit of the unfilled map.
                    None => assert!(to[i] == i || m.data()[to[i]] == m.data()[i], "{input} {what}: flat {i}"),
                }
            }
            assert!(outlets_beside_nodata > 0);
            if what == "filled" {
                // Every data cell leaves the map once: the outlets' accumulations add up to the data cells.
                let out: u64 = (0..to.len()).filter(|&i| !mask[i] && to[i] == i).map(|i| acc[i] as u64).sum();
                assert_eq!(out, mask.iter().filter(|b| !**b).count() as u64, "{input}");
            }
        }
    }
}

#[test]
fn the_merge_tree_drains_into_nodata_at_the_filled_level() {
    for input in ["dem", "rnd"] {
        let map = load("nodata", &format!("{input}.input.npy"));
        let mask = map.nodata().unwrap();
        let filled = fill_depressions(&map);
        let tree = merge_tree(&map);
        assert!(tree.labels.iter().zip(mask).all(|(l, m)| (*l == 0) == *m), "{input}: basins on data cells only");
        for (k, m) in tree.minima.iter().enumerate() {
            assert!(m.cells.iter().all(|&(x, y)| !mask[y * map.width() + x]), "{input}: pit {k} is data");
            let (x, y) = m.cells[0];
            assert_eq!(tree.drain_level(k), Some(filled.at(x, y)), "{input}: pit {k}");
        }
        let lakes = terrain::lakes::LakeTree::new(&map);
        assert!((0..mask.len()).all(|i| (lakes.basin(i).is_none()) == mask[i]));
        for d in depressions(&map) {
            let (sx, sy) = d.spill_point;
            assert!(!mask[sy * map.width() + sx], "{input}: a spill point is a data cell");
            assert!(d.cells.iter().all(|&(x, y)| !mask[y * map.width() + x]));
        }
    }
}
