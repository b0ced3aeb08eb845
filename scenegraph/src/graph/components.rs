//! Node components owned by the universe: geometries and appearances, shared between nodes by handle.

use std::ops::Range;

use super::{AppearanceId, Capability, Change, GeometryId, NodeId, VirtualUniverse};
use crate::appearance::Appearance;
use crate::error::{Result, SceneGraphError};
use crate::geometry::array::{GeometryArray, GeometryUpdater};

impl VirtualUniverse {
    /// Adds a geometry; shapes and morphs then share it by handle. A clone of a live or compiled geometry comes in
    /// neither live nor compiled (Java3D's `cloneNodeComponent`), keeping its data and capabilities.
    pub fn add_geometry(&mut self, g: GeometryArray) -> GeometryId {
        let mut g = g;
        g.live_users = 0;
        g.compiled = false;
        let id = self.geometries.insert(g);
        self.geometry_users.insert(id, Vec::new());
        id
    }

    /// A geometry.
    pub fn geometry(&self, id: GeometryId) -> Result<&GeometryArray> {
        self.geometries.get(id).ok_or(SceneGraphError::StaleHandle { kind: "geometry" })
    }

    /// The nodes (Shape3D, Morph) that use a geometry.
    pub fn geometry_users(&self, id: GeometryId) -> Result<&[NodeId]> {
        self.geometry_users.get(id).map(Vec::as_slice).ok_or(SceneGraphError::StaleHandle { kind: "geometry" })
    }

    /// Removes a geometry no node uses, giving it back.
    pub fn remove_geometry(&mut self, id: GeometryId) -> Result<GeometryArray> {
        let users = self.geometry_users(id)?.len();
        if users > 0 {
            return Err(SceneGraphError::InUse { kind: "geometry", users });
        }
        self.geometry_users.remove(id);
        self.removal_version += 1;
        self.record(Change::GeometryRemoved(id));
        Ok(self.geometries.remove(id).expect("checked above"))
    }

    fn geometry_mut(&mut self, id: GeometryId) -> Result<&mut GeometryArray> {
        self.geometries.get_mut(id).ok_or(SceneGraphError::StaleHandle { kind: "geometry" })
    }

    /// Sets a geometry capability; refused once the geometry is live or compiled.
    pub fn set_geometry_capability(&mut self, id: GeometryId, c: Capability) -> Result<()> {
        self.geometry_mut(id)?.set_capability(c)
    }

    /// Java3D `GeometryArray.updateData`: runs `updater` on the by-reference buffers in place and records the
    /// changed vertex range; the bounds of every node using the geometry are refreshed lazily. The updater may not
    /// change the vertex count, format or layout (see [`GeometryArray::update_data`]); a non-finite coordinate is
    /// kept but reported, left out of the bounds and never picked.
    pub fn update_geometry<U: GeometryUpdater + ?Sized>(
        &mut self,
        id: GeometryId,
        updater: &mut U,
    ) -> Result<Range<usize>> {
        let result = self.geometry_mut(id)?.update_data(updater);
        // Even a NonFinite report means the data changed: the bounds must follow. An empty update changes nothing.
        let unchanged = matches!(&result, Ok(r) if r.is_empty());
        if !unchanged
            && !matches!(result, Err(SceneGraphError::ByReference(_) | SceneGraphError::CapabilityNotSet { .. }))
        {
            self.geometry_changed(id);
            // A NonFinite report still wrote: the changed range is the geometry's last logged one.
            let range = match &result {
                Ok(r) => r.clone(),
                Err(_) => self.geometries[id].last_change().unwrap_or(0..self.geometries[id].vertex_count()),
            };
            self.record(Change::GeometryData { geometry: id, range });
        }
        result
    }

    /// Copies coordinates into copied (not by-reference) geometry from vertex `start` (Java3D `setCoordinates`).
    pub fn set_coordinates(&mut self, id: GeometryId, start: usize, coords: &[f32]) -> Result<()> {
        self.geometry_mut(id)?.set_coordinates(start, coords)?;
        self.geometry_changed(id);
        self.record_written(id, start, coords.len());
        Ok(())
    }

    /// Copies normals into copied geometry from vertex `start`.
    pub fn set_normals(&mut self, id: GeometryId, start: usize, normals: &[f32]) -> Result<()> {
        self.geometry_mut(id)?.set_normals(start, normals)?;
        self.record_written(id, start, normals.len());
        Ok(())
    }

    /// Copies colours into copied geometry from vertex `start`.
    pub fn set_colors(&mut self, id: GeometryId, start: usize, colors: &[f32]) -> Result<()> {
        let g = self.geometry_mut(id)?;
        let per_vertex = g.format().color.components().max(1);
        g.set_colors(start, colors)?;
        self.record(Change::GeometryData { geometry: id, range: start..start + colors.len() / per_vertex });
        Ok(())
    }

    /// Records the vertices from `start` that `values` (three a vertex) wrote.
    fn record_written(&mut self, id: GeometryId, start: usize, values: usize) {
        self.record(Change::GeometryData { geometry: id, range: start..start + values / 3 });
    }

    /// Draws only the first `count` vertices (or indices) of a geometry.
    pub fn set_valid_count(&mut self, id: GeometryId, count: usize) -> Result<()> {
        self.geometry_mut(id)?.set_valid_count(count)?;
        self.geometry_changed(id);
        self.record(Change::GeometryTopology(id));
        Ok(())
    }

    pub(crate) fn geometry_changed(&mut self, id: GeometryId) {
        let users = self.geometry_users.get(id).cloned().unwrap_or_default();
        for n in users {
            self.mark_bounds_dirty(n);
        }
    }

    /// Adds an appearance; shapes then share it by handle. Its values are checked
    /// ([`Appearance::validate`]) when a shape or morph takes it.
    pub fn add_appearance(&mut self, a: Appearance) -> AppearanceId {
        let mut a = a;
        a.live_users = 0;
        a.compiled = false;
        let id = self.appearances.insert(a);
        self.appearance_users.insert(id, Vec::new());
        id
    }

    /// An appearance.
    pub fn appearance(&self, id: AppearanceId) -> Result<&Appearance> {
        self.appearances.get(id).ok_or(SceneGraphError::StaleHandle { kind: "appearance" })
    }

    /// Removes an appearance no node uses, giving it back.
    pub fn remove_appearance(&mut self, id: AppearanceId) -> Result<Appearance> {
        let users = self.appearance_users.get(id).ok_or(SceneGraphError::StaleHandle { kind: "appearance" })?.len();
        if users > 0 {
            return Err(SceneGraphError::InUse { kind: "appearance", users });
        }
        self.appearance_users.remove(id);
        self.removal_version += 1;
        self.record(Change::AppearanceRemoved(id));
        Ok(self.appearances.remove(id).expect("checked above"))
    }

    /// Changes an appearance through `f`. While the appearance is live or compiled, every component that `f`
    /// changed needs its `ALLOW_*_WRITE` capability; otherwise the appearance is left exactly as it was and the
    /// first missing capability is reported. A value [`Appearance::validate`] refuses is refused the same way.
    /// Capabilities themselves cannot be changed here.
    pub fn update_appearance(&mut self, id: AppearanceId, f: impl FnOnce(&mut Appearance)) -> Result<()> {
        let a = self.appearances.get_mut(id).ok_or(SceneGraphError::StaleHandle { kind: "appearance" })?;
        let mut new = a.clone();
        f(&mut new);
        new.validate()?;
        new.capabilities = a.capabilities;
        new.live_users = a.live_users;
        new.compiled = a.compiled;
        if (a.live_users > 0 || a.compiled)
            && let Some(c) = a.capabilities_to_become(&new).into_iter().find(|c| !a.capabilities.contains(*c))
        {
            return Err(SceneGraphError::CapabilityNotSet { capability: c, kind: "appearance" });
        }
        *a = new;
        self.record(Change::AppearanceChanged(id));
        Ok(())
    }

    /// Sets an appearance capability; refused once it is live or compiled.
    pub fn set_appearance_capability(&mut self, id: AppearanceId, c: Capability) -> Result<()> {
        let a = self.appearances.get_mut(id).ok_or(SceneGraphError::StaleHandle { kind: "appearance" })?;
        if a.live_users > 0 || a.compiled {
            return Err(SceneGraphError::RestrictedAccess(
                "capabilities cannot change on a live or compiled appearance",
            ));
        }
        a.capabilities.insert(c);
        Ok(())
    }

    pub(crate) fn register_users(&mut self, node: NodeId, geometries: &[GeometryId], appearance: Option<AppearanceId>) {
        for &g in geometries {
            if let Some(u) = self.geometry_users.get_mut(g) {
                u.push(node);
            }
        }
        if let Some(a) = appearance
            && let Some(u) = self.appearance_users.get_mut(a)
        {
            u.push(node);
        }
    }

    pub(crate) fn unregister_users(
        &mut self,
        node: NodeId,
        geometries: &[GeometryId],
        appearance: Option<AppearanceId>,
    ) {
        for &g in geometries {
            if let Some(u) = self.geometry_users.get_mut(g)
                && let Some(pos) = u.iter().position(|n| *n == node)
            {
                u.swap_remove(pos);
            }
        }
        if let Some(a) = appearance
            && let Some(u) = self.appearance_users.get_mut(a)
            && let Some(pos) = u.iter().position(|n| *n == node)
        {
            u.swap_remove(pos);
        }
    }

    /// Counts a live (or un-live, `delta` −1) user on components.
    pub(crate) fn component_liveness(
        &mut self,
        geometries: &[GeometryId],
        appearance: Option<AppearanceId>,
        delta: i32,
    ) {
        for &g in geometries {
            if let Some(geom) = self.geometries.get_mut(g) {
                geom.live_users = geom.live_users.saturating_add_signed(delta);
            }
        }
        if let Some(a) = appearance
            && let Some(app) = self.appearances.get_mut(a)
        {
            app.live_users = app.live_users.saturating_add_signed(delta);
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use crate::*;

    #[test]
    fn update_geometry_leaves_bounds_to_the_first_reader() {
        let mut u = VirtualUniverse::new();
        let mut g =
            GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 3000]).by_reference().build().unwrap();
        g.set_capability(Capability::AllowRefDataWrite).unwrap();
        let geom = u.add_geometry(g);
        let scene = u.new_branch_group();
        let shape = u.new_shape(&[geom], None).unwrap();
        u.add_child(scene, shape).unwrap();
        u.add_branch_graph(u.default_locale(), scene).unwrap();
        u.update();
        assert!(u.geometry(geom).unwrap().bounds_cached());
        for _ in 0..3 {
            u.update_geometry(geom, &mut |d: &mut VertexData| {
                d.set_coordinate(500, Vec3::new(4.0, 5.0, 6.0));
                500..501
            })
            .unwrap();
            assert!(!u.geometry(geom).unwrap().bounds_cached(), "the update itself does not read the bounds");
        }
        assert!(u.needs_update(), "the nodes' bounds are only flagged");
        assert_eq!(u.bounds(scene).unwrap().to_box().upper, Vec3::new(4.0, 5.0, 6.0));
        u.update();
        assert_eq!(u.bounds(shape).unwrap().to_box().upper, Vec3::new(4.0, 5.0, 6.0));
        assert!(u.geometry(geom).unwrap().bounds_cached());
    }

    #[test]
    fn point_sprites_of_bad_size_are_refused() {
        let mut u = VirtualUniverse::new();
        let g = u.add_geometry(GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 3]).build().unwrap());
        let sprite = |size| PointAttributes {
            sprite: Some(PointSprite::new(SpriteShape::Billboard, size)),
            ..Default::default()
        };
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let a = u.add_appearance(Appearance::new().with_point(sprite(bad)));
            assert!(matches!(u.new_shape(&[g], Some(a)), Err(SceneGraphError::InvalidParameter { .. })));
            assert!(matches!(u.new_morph(&[g], &[1.0], Some(a)), Err(SceneGraphError::InvalidParameter { .. })));
        }
        let good = u.add_appearance(
            Appearance::new().with_point(sprite(0.1)).with_capability(Capability::AllowPointAttributesWrite),
        );
        let s = u.new_shape(&[g], Some(good)).unwrap();
        let root = u.new_branch_group();
        u.add_child(root, s).unwrap();
        u.add_branch_graph(u.default_locale(), root).unwrap();
        // A live change to a bad size is refused whole; a good one goes through.
        let e = u.update_appearance(good, |a| a.point = Some(sprite(-2.0)));
        assert!(matches!(e, Err(SceneGraphError::InvalidParameter { .. })));
        assert_eq!(u.appearance(good).unwrap().point, Some(sprite(0.1)));
        u.update_appearance(good, |a| a.point = Some(sprite(0.5))).unwrap();
        assert_eq!(u.appearance(good).unwrap().point.unwrap().sprite.unwrap().size, 0.5);
        let bad = u.add_appearance(Appearance::new().with_point(sprite(f32::NAN)));
        let s2 = u.new_shape(&[g], None).unwrap();
        assert!(u.set_appearance(s2, Some(bad)).is_err());
    }
}
