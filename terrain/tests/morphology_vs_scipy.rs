//! Morphology equals scipy.ndimage bit for bit, on a real DEM crop and a random field (fixtures made by
//! `tests/fixtures/make_morphology_fixtures.py`).

use std::path::Path;

use terrain::morphology::{MorphOp, StructuringElement, apply};

fn fixture(name: &str) -> terrain::HeightMap {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/morphology").join(name);
    terrain::io::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_operation_and_element_matches_scipy_exactly() {
    // The fixtures' names are the CLI's operation names.
    let ops = ["erosion", "dilation", "opening", "closing", "white-tophat", "black-tophat", "gradient"]
        .map(|name| (name, name.parse::<MorphOp>().unwrap()));
    let ses = [
        ("disc1.5", StructuringElement::Disc(1.5)),
        ("disc3", StructuringElement::Disc(3.0)),
        ("square3", StructuringElement::Square(3)),
        ("square4", StructuringElement::Square(4)),
        ("ball2", StructuringElement::Ball(2.0)),
    ];
    let mut checked = 0;
    for input in ["dem", "rnd"] {
        let map = fixture(&format!("{input}.input.npy"));
        for (se_name, se) in &ses {
            for (op_name, op) in ops {
                let want = fixture(&format!("{input}.{se_name}.{op_name}.npy"));
                let got = apply(&map, op, se).unwrap();
                let diff = got.data().iter().zip(want.data()).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
                assert_eq!(diff, 0, "{input} {se_name} {op_name}: {diff} cells differ");
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 70);
}
