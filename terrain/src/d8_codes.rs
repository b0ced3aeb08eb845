//! D8 direction codes as other tools write them: ESRI's powers of two and RichDEM's neighbour numbers.
//!
//! ```text
//!   ESRI            RichDEM
//!   32  64 128      2 3 4
//!   16   0   1      1 0 5
//!    8   4   2      8 7 6
//! ```
//!
//! North is the first row. 0 means no flow in both: a pit, or a cell whose water leaves the map (over the border or
//! into nodata). Nodata cells have no direction; [`d8_codes`] gives them 0 and the map written keeps them nodata.

use crate::error::{Result, TerrainError};

/// Which codes to write.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum D8Encoding {
    /// ESRI / ArcGIS: 1 E, 2 SE, 4 S, 8 SW, 16 W, 32 NW, 64 N, 128 NE.
    #[default]
    Esri,
    /// RichDEM: 1 W, 2 NW, 3 N, 4 NE, 5 E, 6 SE, 7 S, 8 SW.
    Richdem,
}

impl std::str::FromStr for D8Encoding {
    type Err = TerrainError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "esri" => Ok(D8Encoding::Esri),
            "richdem" => Ok(D8Encoding::Richdem),
            _ => {
                Err(TerrainError::InvalidParameter { name: "encoding", reason: format!("{s:?} (use esri or richdem)") })
            }
        }
    }
}

/// The code of the step (dx, dy) (dy grows southwards), or 0 for no step.
pub fn code(dx: isize, dy: isize, encoding: D8Encoding) -> u8 {
    let (esri, richdem) = match (dx, dy) {
        (1, 0) => (1, 5),
        (1, 1) => (2, 6),
        (0, 1) => (4, 7),
        (-1, 1) => (8, 8),
        (-1, 0) => (16, 1),
        (-1, -1) => (32, 2),
        (0, -1) => (64, 3),
        (1, -1) => (128, 4),
        _ => (0, 0),
    };
    match encoding {
        D8Encoding::Esri => esri,
        D8Encoding::Richdem => richdem,
    }
}

/// The codes of D8 directions `to` (as [`crate::depressions::d8_directions`] gives them) on a `width`-column grid;
/// a cell that points to itself gets 0. A direction that is not to one of the 8 neighbours is refused.
pub fn d8_codes(to: &[usize], width: usize, encoding: D8Encoding) -> Result<Vec<u8>> {
    if width == 0 {
        return Err(TerrainError::InvalidParameter { name: "width", reason: "0 columns".into() });
    }
    to.iter()
        .enumerate()
        .map(|(i, &j)| {
            let (x, y, xx, yy) =
                ((i % width) as isize, (i / width) as isize, (j % width) as isize, (j / width) as isize);
            let (dx, dy) = (xx - x, yy - y);
            if j >= to.len() || dx.abs() > 1 || dy.abs() > 1 {
                return Err(TerrainError::InvalidParameter {
                    name: "directions",
                    reason: format!("cell {i} points to {j}, not a neighbour"),
                });
            }
            Ok(code(dx, dy, encoding))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_of_the_eight_neighbours() {
        // 3 × 3 grid: the centre (4) points at each neighbour in turn.
        let want_esri = [32, 64, 128, 16, 0, 1, 8, 4, 2];
        let want_richdem = [2, 3, 4, 1, 0, 5, 8, 7, 6];
        for j in 0..9 {
            let mut to: Vec<usize> = (0..9).collect();
            to[4] = j;
            assert_eq!(d8_codes(&to, 3, D8Encoding::Esri).unwrap()[4], want_esri[j]);
            assert_eq!(d8_codes(&to, 3, D8Encoding::Richdem).unwrap()[4], want_richdem[j]);
        }
        assert!(d8_codes(&[2, 1, 2], 3, D8Encoding::Esri).is_err(), "two columns away");
        assert!(d8_codes(&[5], 1, D8Encoding::Esri).is_err());
        assert!("arcgis".parse::<D8Encoding>().is_err());
    }
}
