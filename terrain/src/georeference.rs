//! [`Georeference`]: the GeoTIFF tags that place a map on the Earth, kept as read so that a map written back as a
//! GeoTIFF lies where its input did.

/// The georeferencing tags of a GeoTIFF, verbatim (any of them may be absent).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Georeference {
    /// ModelPixelScaleTag (33550): the cell size along x, y and z, in the model's units (metres, or degrees for a
    /// geographic model).
    pub pixel_scale: Option<Vec<f64>>,
    /// ModelTiepointTag (33922): (i, j, k, x, y, z) sextuplets tying raster points to model points.
    pub tiepoints: Option<Vec<f64>>,
    /// ModelTransformationTag (34264): a 4 × 4 raster-to-model matrix, row-major.
    pub transformation: Option<Vec<f64>>,
    /// GeoKeyDirectoryTag (34735): the GeoKey directory (a header of 4 shorts, then 4 per key).
    pub geo_keys: Option<Vec<u16>>,
    /// GeoDoubleParamsTag (34736): the GeoKeys' double values.
    pub geo_doubles: Option<Vec<f64>>,
    /// GeoAsciiParamsTag (34737): the GeoKeys' text values.
    pub geo_ascii: Option<String>,
}

/// GTModelTypeGeoKey: 1 projected, 2 geographic, 3 geocentric.
const GT_MODEL_TYPE: u16 = 1024;
/// GeographicTypeGeoKey: the geographic coordinate system (EPSG:4326 is WGS 84).
const GEOGRAPHIC_TYPE: u16 = 2048;
/// ProjectedCSTypeGeoKey: a projected coordinate system.
const PROJECTED_CS_TYPE: u16 = 3072;

impl Georeference {
    /// The value of GeoKey `id` when it is stored inline in the directory (location 0), if present.
    pub fn geo_key(&self, id: u16) -> Option<u16> {
        let keys = self.geo_keys.as_deref()?;
        let count = *keys.get(3)? as usize;
        keys.get(4..)?.chunks_exact(4).take(count).find(|k| k[0] == id && k[1] == 0 && k[2] == 1).map(|k| k[3])
    }

    /// Whether the model's coordinates are degrees of latitude and longitude: GTModelTypeGeoKey says geographic, or
    /// the keys name a geographic system (GeographicTypeGeoKey, e.g. EPSG:4326) and no projected one.
    pub fn is_geographic(&self) -> bool {
        match self.geo_key(GT_MODEL_TYPE) {
            Some(2) => true,
            Some(_) => false,
            None => self.geo_key(GEOGRAPHIC_TYPE).is_some() && self.geo_key(PROJECTED_CS_TYPE).is_none(),
        }
    }

    /// The latitude, in degrees, of the centre of a raster of `height` rows (pixel-is-area: the centre is at raster
    /// row height / 2), from the first tiepoint and the pixel scale; `None` without them or outside ±90°.
    pub fn centre_latitude(&self, height: usize) -> Option<f64> {
        let t = self.tiepoints.as_deref()?;
        let s = self.pixel_scale.as_deref()?;
        let (j, y, sy) = (*t.get(1)?, *t.get(4)?, *s.get(1)?);
        let lat = y - (height as f64 / 2.0 - j) * sy;
        (lat.is_finite() && lat.abs() <= 90.0).then_some(lat)
    }
}

impl Georeference {
    /// The georeference of a window of the raster whose first pixel is this raster's pixel (`dx`, `dy`): every
    /// raster point keeps its model point (the tiepoints' raster coordinates move back by the offset; the
    /// transformation takes the offset into its translation).
    pub fn shifted(&self, dx: f64, dy: f64) -> Georeference {
        let mut g = self.clone();
        if let Some(t) = g.tiepoints.as_mut() {
            for tie in t.chunks_exact_mut(6) {
                tie[0] -= dx;
                tie[1] -= dy;
            }
        }
        if let Some(m) = g.transformation.as_mut().filter(|m| m.len() == 16) {
            for row in m.chunks_exact_mut(4) {
                row[3] += row[0] * dx + row[1] * dy;
            }
        }
        g
    }
}

/// The length in metres of a degree of longitude and of latitude at latitude `lat` (degrees), on the WGS 84
/// ellipsoid.
pub fn metres_per_degree(lat: f64) -> (f64, f64) {
    // WGS 84: semi-major axis a and first eccentricity squared e².
    let (a, e2) = (6_378_137.0f64, 6.694_379_990_14e-3f64);
    let phi = lat.to_radians();
    let s2 = 1.0 - e2 * phi.sin().powi(2);
    let lon = std::f64::consts::PI / 180.0 * a * phi.cos() / s2.sqrt();
    let lat_m = std::f64::consts::PI / 180.0 * a * (1.0 - e2) / s2.powf(1.5);
    (lon, lat_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shifted_georeference_keeps_every_raster_point_in_place() {
        let g = Georeference {
            pixel_scale: Some(vec![30.0, 30.0, 0.0]),
            tiepoints: Some(vec![
                0.0,
                0.0,
                0.0,
                500_000.0,
                4_000_000.0,
                0.0,
                10.0,
                5.0,
                0.0,
                500_300.0,
                3_999_850.0,
                0.0,
            ]),
            transformation: Some(vec![
                30.0,
                2.0,
                0.0,
                500_000.0,
                1.0,
                -30.0,
                0.0,
                4_000_000.0,
                0.0,
                0.0,
                1.0,
                0.0,
                0.0,
                0.0,
                0.0,
                1.0,
            ]),
            ..Georeference::default()
        };
        let s = g.shifted(7.0, 3.0);
        let t = s.tiepoints.as_deref().unwrap();
        assert_eq!(&t[..2], &[-7.0, -3.0]);
        assert_eq!(&t[6..8], &[3.0, 2.0]);
        assert_eq!(&t[3..6], &[500_000.0, 4_000_000.0, 0.0], "model points unchanged");
        let model = |m: &[f64], i: f64, j: f64| [m[0] * i + m[1] * j + m[3], m[4] * i + m[5] * j + m[7]];
        let (a, b) = (g.transformation.as_deref().unwrap(), s.transformation.as_deref().unwrap());
        for (i, j) in [(0.0, 0.0), (4.5, 9.0), (-2.0, 1.0)] {
            assert_eq!(model(b, i, j), model(a, i + 7.0, j + 3.0));
        }
        assert_eq!(s.pixel_scale, g.pixel_scale);
    }

    #[test]
    fn degrees_in_metres() {
        // The WGS 84 lengths of a degree tabulated in the literature (e.g. Wikipedia's "Latitude" article).
        let (lon, lat) = metres_per_degree(0.0);
        assert!((lon - 111_319.491).abs() < 0.1 && (lat - 110_574.276).abs() < 0.1, "{lon} {lat}");
        let (lon, lat) = metres_per_degree(45.0);
        assert!((lon - 78_846.80).abs() < 0.1 && (lat - 111_131.745).abs() < 0.1, "{lon} {lat}");
        assert!(metres_per_degree(90.0).0.abs() < 1e-6);
    }

    #[test]
    fn geographic_keys() {
        let keys = |k: &[[u16; 4]]| {
            let mut v = vec![1, 1, 0, k.len() as u16];
            v.extend(k.iter().flatten());
            Georeference { geo_keys: Some(v), ..Georeference::default() }
        };
        assert!(keys(&[[1024, 0, 1, 2], [2048, 0, 1, 4326]]).is_geographic());
        assert!(keys(&[[2048, 0, 1, 4326]]).is_geographic());
        assert!(!keys(&[[1024, 0, 1, 1], [3072, 0, 1, 32614]]).is_geographic());
        assert!(!keys(&[[2048, 0, 1, 4326], [3072, 0, 1, 32614]]).is_geographic());
        assert!(!Georeference::default().is_geographic());
        let g = Georeference {
            tiepoints: Some(vec![0.0, 0.0, 0.0, -97.0, 33.5, 0.0]),
            pixel_scale: Some(vec![0.01, 0.01, 0.0]),
            ..Georeference::default()
        };
        assert!((g.centre_latitude(100).unwrap() - 33.0).abs() < 1e-12);
        assert_eq!(Georeference::default().centre_latitude(1), None);
    }
}
