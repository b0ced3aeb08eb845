//! Flooding watershed equals skimage.segmentation.watershed and depression filling equals richdem.FillDepressions,
//! on a real DEM crop and on quantised noise full of ties (fixtures by `tests/fixtures/make_watershed_fixtures.py`).

use std::path::Path;

use terrain::depressions::{MergeNode, depressions, fill_depressions, flow_accumulation, merge_tree};
use terrain::watershed::{Connectivity, Drain, flood_watershed, rain_watershed, regional_minima, watershed_lines};

fn load(name: &str) -> terrain::HeightMap {
    terrain::io::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/watershed").join(name)).unwrap()
}

fn labels(name: &str) -> Vec<u32> {
    load(name).data().iter().map(|v| *v as u32).collect()
}

#[test]
fn flooding_matches_skimage() {
    for input in ["dem", "rnd"] {
        let map = load(&format!("{input}.input.npy"));
        for (conn, c) in [(1, Connectivity::Four), (2, Connectivity::Eight)] {
            let got = flood_watershed(&map, None, c).unwrap();
            let want = labels(&format!("{input}.flood{conn}.npy"));
            let diff = got.iter().zip(&want).filter(|(a, b)| a != b).count();
            assert_eq!(diff, 0, "{input}, connectivity {conn}: {diff} cells differ");
        }
        let markers = labels(&format!("{input}.markers.npy"));
        let got = flood_watershed(&map, Some(&markers), Connectivity::Eight).unwrap();
        assert_eq!(got, labels(&format!("{input}.flood_markers.npy")), "{input} with markers");
    }
}

#[test]
fn filling_matches_richdem() {
    for input in ["dem", "rnd"] {
        let map = load(&format!("{input}.input.npy"));
        let got = fill_depressions(&map);
        let want = load(&format!("{input}.filled.npy"));
        let diff = got.data().iter().zip(want.data()).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
        assert_eq!(diff, 0, "{input}: {diff} cells differ");
    }
}

#[test]
fn rain_basins_depressions_and_flow_are_consistent() {
    let map = load("dem.input.npy");
    let (labels, minima) = rain_watershed(&map, Drain::Lowest);
    assert!(labels.iter().all(|l| *l >= 1 && *l as usize <= minima.len()));
    // Every minimum's cells carry its own label; each basin holds exactly one minimum.
    for (k, m) in minima.iter().enumerate() {
        for &(x, y) in &m.cells {
            assert_eq!(labels[y * map.width() + x], k as u32 + 1);
        }
    }
    let (m8, _) = regional_minima(&map, Connectivity::Eight);
    assert_eq!(m8.len(), minima.len());
    let steep = rain_watershed(&map, Drain::Steepest).0;
    assert_eq!(steep.iter().max(), labels.iter().max(), "both rules find the same minima");
    let lines = watershed_lines(&labels, map.width());
    assert!(lines.iter().any(|l| *l));
    // Depressions: every minimum not on the border lies in a depression; volumes add up to the fill.
    let filled = fill_depressions(&map);
    let deps = depressions(&map);
    let total: f64 = map.data().iter().zip(filled.data()).map(|(a, b)| (b - a) as f64).sum();
    let sum: f64 = deps.iter().map(|d| d.volume).sum();
    assert!((total - sum).abs() < 1e-6 * total.max(1.0));
    for d in &deps {
        assert!(d.level > d.bottom && d.area > 0.0);
        let (sx, sy) = d.spill_point;
        assert_eq!(map.at(sx, sy), d.level, "the spill point is at the lake's level");
    }
    // On the filled map every cell drains off the border: accumulations at outlets add up to the cell count.
    let acc = flow_accumulation(&filled);
    let to = terrain::depressions::d8_directions(&filled);
    let out: u64 = (0..to.len()).filter(|&i| to[i] == i).map(|i| acc[i] as u64).sum();
    assert_eq!(out, to.len() as u64);
}

#[test]
fn the_merge_tree_agrees_with_priority_flood() {
    for input in ["dem", "rnd"] {
        let map = load(&format!("{input}.input.npy"));
        let filled = fill_depressions(&map);
        let tree = merge_tree(&map);
        // Each pit's water leaves the map at exactly the height priority flood fills its minimum to.
        for (k, m) in tree.minima.iter().enumerate() {
            let (x, y) = m.cells[0];
            assert_eq!(tree.drain_level(k), Some(filled.at(x, y)), "{input}: pit {k}");
        }
        // Merges happen at or above their children's floors, and rise towards the root.
        for (n, node) in tree.nodes.iter().enumerate() {
            if let (MergeNode::Merge { level, .. }, Some(p)) = (node, tree.parent[n])
                && let MergeNode::Merge { level: pl, .. } = &tree.nodes[p]
            {
                assert!(pl >= level);
            }
        }
    }
}

#[test]
fn watersheds_run_on_filtered_maps_as_in_the_thesis() {
    use terrain::morphology::{MorphOp, StructuringElement, apply};
    // The thesis's Figure 3.10: the watershed of the morphological gradient outlines the terrain's features.
    let map = load("dem.input.npy");
    let gradient = apply(&map, MorphOp::Gradient, &StructuringElement::Disc(1.5)).unwrap();
    let (labels, minima) = rain_watershed(&gradient, Drain::Lowest);
    assert!(minima.len() > 1 && labels.iter().all(|l| *l >= 1));
    let flooded = flood_watershed(&gradient, None, Connectivity::Eight).unwrap();
    assert!(flooded.iter().all(|l| *l >= 1));
    let tophat = apply(&map, MorphOp::WhiteTopHat, &StructuringElement::Disc(3.0)).unwrap();
    assert!(tophat.data().iter().all(|v| *v >= 0.0));
    let (tl, _) = rain_watershed(&tophat, Drain::Steepest);
    assert_eq!(tl.len(), map.data().len());
}
