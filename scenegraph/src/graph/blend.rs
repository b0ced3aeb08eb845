//! A read of the universe: the geometry a Morph draws now, blended from its geometries by its weights.

use super::{NodeId, VirtualUniverse};
use crate::error::Result;
use crate::geometry::array::{GeometryArray, GeometryBuilder};
use crate::node::NodeKind;

impl VirtualUniverse {
    /// The geometry a Morph draws now: its geometries' per-vertex weighted sum of coordinates, normals (then
    /// normalised), colours, texture coordinates and generic vertex attributes, with their kind and indices.
    pub fn blended_geometry(&self, id: NodeId) -> Result<GeometryArray> {
        let n = self.expect_kind(id, "Morph", |k| matches!(k, NodeKind::Morph(_)))?;
        let NodeKind::Morph(m) = &n.kind else { unreachable!() };
        let geoms: Vec<&GeometryArray> = m.geometries.iter().map(|g| self.geometry(*g)).collect::<Result<_>>()?;
        let first = geoms[0];
        let f = first.format();
        let vc = first.vertex_count();
        let blend = |get: &dyn Fn(&GeometryArray, usize) -> glam::Vec4| -> Vec<glam::Vec4> {
            (0..vc).map(|i| geoms.iter().zip(&m.weights).map(|(g, w)| get(g, i) * *w).sum()).collect()
        };
        let coords: Vec<f32> =
            blend(&|g, i| g.data().coordinate(i).extend(0.0)).iter().flat_map(|v| v.truncate().to_array()).collect();
        let mut b = GeometryBuilder::new(first.primitive().clone()).coordinates(coords);
        if f.normals {
            let n: Vec<f32> = blend(&|g, i| g.data().normal(i).unwrap_or_default().extend(0.0))
                .iter()
                .flat_map(|v| v.truncate().normalize_or_zero().to_array())
                .collect();
            b = b.normals(n);
        }
        match f.color.components() {
            3 => {
                b = b.colors3(
                    blend(&|g, i| g.data().color(i).unwrap_or_default())
                        .iter()
                        .flat_map(|v| v.truncate().to_array())
                        .collect(),
                )
            }
            4 => {
                b = b.colors4(
                    blend(&|g, i| g.data().color(i).unwrap_or_default()).iter().flat_map(|v| v.to_array()).collect(),
                )
            }
            _ => {}
        }
        for set in 0..f.tex_coord_sets as usize {
            let t = blend(&|g, i| g.data().tex_coord(set, i).unwrap_or_default().extend(0.0));
            b = if f.tex_coord_dim == 2 {
                b.tex_coords2(t.iter().flat_map(|v| [v.x, v.y]).collect())
            } else {
                b.tex_coords3(t.iter().flat_map(|v| [v.x, v.y, v.z]).collect())
            };
        }
        for k in 0..f.vertex_attrs.count() {
            let size = f.vertex_attrs.size(k);
            let a = blend(&|g, i| {
                let mut v = [0.0; 4];
                if let Some(x) = g.data().vertex_attr(k, i) {
                    v[..x.len()].copy_from_slice(x);
                }
                glam::Vec4::from(v)
            });
            b = b.vertex_attr(size as u8, a.iter().flat_map(|v| v.to_array()[..size].to_vec()).collect());
        }
        if let Some(ix) = first.indices() {
            b = b.indices(ix.to_vec());
        }
        b.build()
    }
}
