//! A nodata cell is outside the map, for every algorithm: on a real DEM crop and on quantised noise, each with a
//! ragged nodata border and holes, the results on data cells equal scipy's, scikit-image's and pyflwdir's with the
//! nodata cells masked (fixtures by `tests/fixtures/make_nodata_fixtures.py`; NaN in a fixture marks nodata), and every output
//! keeps the input's mask.

use std::path::Path;

use terrain::HeightMap;
use terrain::d8_codes::{D8Encoding, d8_codes};
use terrain::depressions::{accumulate, fill_depressions};
use terrain::morphology::{MorphOp, StructuringElement, apply};
use terrain::watershed::{Connectivity, flood_watershed, regional_minima};

fn load(name: &str) -> HeightMap {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/nodata").join(name);
    terrain::io::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// The fixture's values on data cells, 0 at nodata cells (as labels are).
fn labels(name: &str) -> Vec<u32> {
    let m = load(name);
    let mask = m.nodata().map(<[bool]>::to_vec).unwrap_or_else(|| vec![false; m.data().len()]);
    m.data().iter().zip(&mask).map(|(v, n)| if *n { 0 } else { *v as u32 }).collect()
}

const INPUTS: [&str; 2] = ["dem", "rnd"];

#[test]
fn the_fixtures_have_a_nodata_border_and_holes() {
    for input in INPUTS {
        let m = load(&format!("{input}.input.npy"));
        let mask = m.nodata().expect("nodata cells");
        let (w, h) = (m.width(), m.height());
        let inner = (1..h - 1).flat_map(|y| (1..w - 1).map(move |x| y * w + x)).filter(|&i| mask[i]);
        assert!(inner.count() > 20, "{input}: holes inside");
        assert!((0..w).filter(|&x| mask[x]).count() > w / 2, "{input}: a nodata top border");
        assert!(mask.iter().filter(|b| !**b).count() > w * h / 2, "{input}: mostly data");
    }
}

#[test]
fn morphology_ignores_nodata_like_cells_beyond_the_border() {
    // The fixtures' names are the CLI's operation names.
    let ops = ["erosion", "dilation", "opening", "closing", "white-tophat", "black-tophat", "gradient"]
        .map(|name| (name, name.parse::<MorphOp>().unwrap()));
    let ses = [
        ("disc1.5", StructuringElement::Disc(1.5)),
        ("square4", StructuringElement::Square(4)),
        ("ball2", StructuringElement::Ball(2.0)),
    ];
    let mut checked = 0;
    for input in INPUTS {
        let map = load(&format!("{input}.input.npy"));
        let mask = map.nodata().expect("nodata cells");
        for (se_name, se) in &ses {
            for (op_name, op) in ops {
                let want = load(&format!("{input}.{se_name}.{op_name}.npy"));
                let got = apply(&map, op, se).unwrap();
                assert_eq!(got.nodata(), Some(mask), "{input} {se_name} {op_name}: the mask is kept");
                let diff = (0..mask.len())
                    .filter(|&i| !mask[i] && got.data()[i].to_bits() != want.data()[i].to_bits())
                    .count();
                assert_eq!(diff, 0, "{input} {se_name} {op_name}: {diff} data cells differ");
                let kept = (0..mask.len()).all(|i| !mask[i] || got.data()[i] == map.data()[i]);
                assert!(kept, "{input} {se_name} {op_name}: nodata heights are kept as read");
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 42);
}

#[test]
fn regional_minima_and_flooding_match_skimage_with_a_mask() {
    for input in INPUTS {
        let map = load(&format!("{input}.input.npy"));
        for (conn, c) in [(1, Connectivity::Four), (2, Connectivity::Eight)] {
            let (minima, got) = regional_minima(&map, c);
            let want = labels(&format!("{input}.minima{conn}.npy"));
            let diff = got.iter().zip(&want).filter(|(a, b)| a != b).count();
            assert_eq!(diff, 0, "{input}, minima with connectivity {conn}: {diff} cells differ");
            assert_eq!(minima.len() as u32, want.iter().copied().max().unwrap());
            let got = flood_watershed(&map, None, c).unwrap();
            let want = labels(&format!("{input}.flood{conn}.npy"));
            let diff = got.iter().zip(&want).filter(|(a, b)| a != b).count();
            assert_eq!(diff, 0, "{input}, flooding with connectivity {conn}: {diff} cells differ");
        }
        let markers = labels(&format!("{input}.markers.npy"));
        assert_eq!(markers[0], 5, "a marker on a nodata cell, which the mask drops");
        let got = flood_watershed(&map, Some(&markers), Connectivity::Eight).unwrap();
        let want = labels(&format!("{input}.flood_markers.npy"));
        assert_eq!(got, want, "{input} with markers");
        let mask = map.nodata().unwrap();
        assert!(got.iter().zip(mask).all(|(l, m)| !*m || *l == 0), "{input}: no label on nodata");
        // Markers only on nodata are no markers.
        let mut only_nodata = vec![0; markers.len()];
        only_nodata[0] = 1;
        assert!(flood_watershed(&map, Some(&only_nodata), Connectivity::Eight).is_err());
    }
}

#[test]
fn filling_matches_pyflwdir_from_the_edge_of_the_data() {
    for input in INPUTS {
        let map = load(&format!("{input}.input.npy"));
        let mask = map.nodata().unwrap();
        let want = load(&format!("{input}.filled.npy"));
        assert_eq!(want.nodata(), Some(mask));
        let got = fill_depressions(&map);
        let diff = (0..mask.len()).filter(|&i| !mask[i] && got.data()[i].to_bits() != want.data()[i].to_bits()).count();
        assert_eq!(diff, 0, "{input}: {diff} data cells differ");
        let raised = (0..mask.len()).filter(|&i| !mask[i] && got.data()[i] > map.data()[i]).count();
        assert!(raised > 10, "{input}: the fixture has depressions ({raised} cells raised)");
    }
}

/// ESRI codes (pyflwdir's, 0 = no flow) to downstream indices; a step off the grid is an outlet.
fn decode_esri(codes: &[u32], w: usize, h: usize) -> Vec<usize> {
    let step = |c: u32| match c {
        1 => (1, 0),
        2 => (1, 1),
        4 => (0, 1),
        8 => (-1, 1),
        16 => (-1, 0),
        32 => (-1, -1),
        64 => (0, -1),
        128 => (1, -1),
        _ => (0, 0),
    };
    (0..codes.len())
        .map(|i| {
            let (dx, dy) = step(codes[i]);
            let (x, y) = ((i % w) as isize + dx, (i / w) as isize + dy);
            if x < 0 || y < 0 || x >= w as isize || y >= h as isize { i } else { y as usize * w + x as usize }
        })
        .collect()
}

#[test]
fn accumulation_over_pyflwdir_directions_matches_its_upstream_area() {
    for input in INPUTS {
        let map = load(&format!("{input}.input.npy"));
        let mask = map.nodata().unwrap();
        let codes = labels(&format!("{input}.pyflwdir_d8.npy"));
        let to = decode_esri(&codes, map.width(), map.height());
        assert!((0..to.len()).all(|i| !mask[i] || to[i] == i || codes[i] == 0));
        // Our ESRI table is pyflwdir's: encoding the decoded directions gives its codes back on data cells.
        let again = d8_codes(&to, map.width(), D8Encoding::Esri).unwrap();
        assert!((0..to.len()).all(|i| mask[i] || again[i] as u32 == codes[i]), "{input}: ESRI codes");
        let got = accumulate(&to, Some(mask)).unwrap();
        let want = labels(&format!("{input}.pyflwdir_upstream.npy"));
        assert_eq!(got, want, "{input}: accumulation (0 at nodata)");
        assert!(got.iter().copied().max().unwrap() > 100);
    }
    // Directions out of the grid, into nodata, or a mask of another size are refused.
    assert!(accumulate(&[0, 5], None).is_err());
    assert!(accumulate(&[1, 1], Some(&[false, true])).is_err());
    assert!(accumulate(&[0, 1], Some(&[false])).is_err());
    assert_eq!(accumulate(&[1, 0, 1], None).unwrap()[2], 1, "a cycle: counted once each, not around");
}
