//! What lies under the cursor: the core's [`PickCanvas`] on the demo's terrain gives the point, and the terrain
//! and water modules what is there — height, slope, rain-watershed basin and water depth. A click makes that point
//! the orbit's centre of rotation (Java3D's `OrbitBehavior.setRotationCenter`).

use glam::{DVec3, Vec3};
use scenegraph::behavior::navigation::OrbitBehavior;
use scenegraph::pick::{PickCanvas, PickRoot, PickShape};
use scenegraph::{ViewId, VirtualUniverse};
use terrain::grid::surface_at;

use crate::demo::DemoScene;

/// The terrain under the cursor.
#[derive(Clone, Debug, PartialEq)]
pub struct HoverInfo {
    /// The picked point, world coordinates.
    pub world: DVec3,
    /// The point on the height map (x and z in the map's units, as the terrain crate's `surface_at` takes them).
    pub map: (f32, f32),
    /// Ground height there (map units).
    pub height: f32,
    /// Slope of the triangle there, degrees from horizontal.
    pub slope_deg: f32,
    /// The rain-watershed basin of the nearest vertex (1-based; `None` on a vertex with no basin).
    pub basin: Option<u32>,
    /// Depth of the lake over the point, when one covers it.
    pub water_depth: Option<f32>,
}

impl HoverInfo {
    /// One line for the panel and the window's summary.
    pub fn text(&self) -> String {
        let basin = self.basin.map_or("none".to_string(), |b| b.to_string());
        let water = self.water_depth.map_or(String::new(), |d| format!(", water {d:.3} deep"));
        format!(
            "height {:.3} at x {:.3}, z {:.3}, slope {:.1}°, basin {basin}{water}",
            self.height, self.map.0, self.map.1, self.slope_deg
        )
    }
}

/// A full terrain mesh of more triangles than this is picked on its grid (`terrain::grid::raycast`, the same
/// watertight test as picking) rather than through a BVH, whose build would stall the frame loop (a 2049² mesh's
/// takes seconds); level-of-detail chunks are small and always go through the PickTool.
pub const BVH_TRIANGLES: usize = 2_200_000;

/// Picks the demo's terrain through its view, keeping the pick structures between frames (the basin labels come
/// with the terrain, made off the frame loop).
pub struct Hover {
    canvas: Option<PickCanvas>,
    /// A full mesh of more triangles than this is picked on its grid ([`BVH_TRIANGLES`] by default).
    pub grid_above: usize,
}

impl Default for Hover {
    fn default() -> Self {
        Hover { canvas: None, grid_above: BVH_TRIANGLES }
    }
}

impl Hover {
    /// What is under canvas position `cursor` (pixels from the top-left corner) on a `size` canvas: `None` over the
    /// sky (or anything that is not the terrain).
    pub fn probe(
        &mut self,
        scene: &DemoScene,
        size: (u32, u32),
        cursor: (f64, f64),
    ) -> Result<Option<HoverInfo>, scenegraph::SceneGraphError> {
        let u = &scene.universe;
        let Some(view) = first_view(u) else { return Ok(None) };
        let big = scene.lod.is_none()
            && scene.params.morph_seed.is_none()
            && scene.map.width().saturating_mul(scene.map.height()).saturating_mul(2) > self.grid_above;
        let canvas = self.canvas_for(view, size)?;
        let (world, local) = if big {
            // The same watertight test on the grid under the ray: no BVH of millions of triangles to build here.
            let PickShape::Ray { origin, direction } = canvas.shape_at(u, cursor.0, cursor.1)? else {
                return Ok(None);
            };
            let to_world = u.local_to_vworld_f64(scene.terrain)?;
            let to_map = to_world.inverse();
            let (o, d) = (to_map.transform_point3(origin), to_map.transform_vector3(direction));
            let Some((_, p)) = terrain::grid::raycast(&scene.map, o.as_vec3(), d.as_vec3()) else { return Ok(None) };
            (to_world.transform_point3(p.as_dvec3()), p.as_dvec3())
        } else {
            canvas.set_root(PickRoot::Branch(scene.terrain_branch()));
            canvas.set_shape_location(u, cursor.0, cursor.1)?;
            let Some(hit) = canvas.pick_closest(u)? else { return Ok(None) };
            let (Some(world), Some(to_world)) = (hit.closest_point, hit.local_to_vworld) else { return Ok(None) };
            (world, to_world.inverse().transform_point3(world))
        };
        let (px, pz) = (local.x as f32, local.z as f32);
        let map = &scene.map;
        let Some(mut surface) = surface_at(map, px, pz) else { return Ok(None) };
        if scene.params.morph_seed.is_some() {
            // A morph shows a blend of two maps: the height is the picked surface's.
            surface.height = local.y as f32;
        }
        let c = map.cell_size();
        let (vx, vz) = (
            ((px / c).round().max(0.0) as usize).min(map.width() - 1),
            ((pz / c).round().max(0.0) as usize).min(map.height() - 1),
        );
        let cell = vz * map.width() + vx;
        let basin = scene.basin_labels().get(cell).copied().filter(|&l| l > 0);
        let water_depth = scene.water.as_ref().and_then(|w| {
            let run = w.run.borrow();
            // The water's own map is the window of the scene's it simulates.
            let (_, level) = run.sim.lakes()?.at_cell(crate::demo::water_cell(map, vx, vz)?, map.at(vx, vz))?;
            let depth = level - surface.height;
            (depth > 0.0).then_some(depth)
        });
        Ok(Some(HoverInfo {
            world,
            map: (px, pz),
            height: surface.height,
            slope_deg: surface.normal.y.clamp(-1.0, 1.0).acos().to_degrees(),
            basin,
            water_depth,
        }))
    }

    fn canvas_for(&mut self, view: ViewId, size: (u32, u32)) -> Result<&mut PickCanvas, scenegraph::SceneGraphError> {
        let stale = self.canvas.as_ref().is_none_or(|c| c.view() != view);
        if stale {
            let mut c = PickCanvas::new(view, size.0, size.1)?;
            // An exact ray: the point under the cursor, not the nearest within a few pixels.
            c.set_tolerance(0.0)?;
            self.canvas = Some(c);
        }
        let canvas = self.canvas.as_mut().expect("made above");
        if canvas.size() != size {
            canvas.set_size(size.0, size.1)?;
        }
        Ok(canvas)
    }
}

/// Makes `world` the demo orbit's centre of rotation, the view staying where it is; false when the orbit refuses
/// it (a point behind the eye).
pub fn set_orbit_center(scene: &mut DemoScene, world: DVec3) -> Result<bool, scenegraph::SceneGraphError> {
    let u = &mut scene.universe;
    // The orbit's centre lives in the frame above the eye's TransformGroup.
    let to_rig = u.local_to_vworld_f64(scene.eye)?.inverse();
    let center: Vec3 = to_rig.transform_point3(world).as_vec3();
    Ok(u.behavior_mut::<OrbitBehavior>(scene.orbit)?.set_rotation_center(center))
}

fn first_view(u: &VirtualUniverse) -> Option<ViewId> {
    u.views().next().map(|(id, _)| id)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::DemoParams;
    use glam::DVec4;

    fn scene() -> DemoScene {
        let mut p = DemoParams { iterations: 5, ..DemoParams::default() };
        p.water.rain = false;
        let mut s = DemoScene::build(&p).unwrap();
        // The behaviors place the eye on their first tick.
        s.universe.tick(0, &[]).unwrap();
        s
    }

    fn project(u: &VirtualUniverse, (w, h): (u32, u32), p: DVec3) -> (f64, f64) {
        let view = first_view(u).unwrap();
        let proj = u.view(view).unwrap().projection_matrix(w as f32 / h as f32).as_dmat4();
        let clip = proj * u.view_matrix_f64(view).unwrap() * DVec4::from((p, 1.0));
        ((clip.x / clip.w + 1.0) * 400.0, (1.0 - clip.y / clip.w) * 300.0)
    }

    #[test]
    fn the_cursor_over_the_terrain_reads_its_height_slope_and_basin() {
        let s = scene();
        let mut hover = Hover::default();
        let size = (800, 600);
        let info = hover.probe(&s, size, (400.0, 300.0)).unwrap().expect("the terrain fills the middle of the view");
        let surface = surface_at(&s.map, info.map.0, info.map.1).unwrap();
        assert!((info.height - surface.height).abs() < 1e-4, "{} vs {}", info.height, surface.height);
        let (lo, hi) = s.map.min_max();
        assert!(info.height >= lo && info.height <= hi);
        assert!(info.slope_deg >= 0.0 && info.slope_deg < 90.0);
        assert!(info.basin.is_some(), "every vertex of a generated terrain drains to some pit");
        let (x, y) = project(&s.universe, size, info.world);
        assert!((x - 400.0).abs() < 1e-2 && (y - 300.0).abs() < 1e-2, "the point is under the cursor: ({x}, {y})");
        assert!(info.text().starts_with("height "));
        // The sky: the top-right corner of the home view.
        assert_eq!(hover.probe(&s, size, (799.0, 1.0)).unwrap(), None);
    }

    #[test]
    fn a_big_terrain_is_picked_on_its_grid_where_the_pick_tool_would_hit() {
        let s = scene();
        let (mut tool, mut grid) = (Hover::default(), Hover { grid_above: 0, ..Hover::default() });
        for cursor in [(400.0, 300.0), (250.5, 340.25), (610.0, 200.0), (799.0, 1.0)] {
            let (a, b) = (tool.probe(&s, (800, 600), cursor).unwrap(), grid.probe(&s, (800, 600), cursor).unwrap());
            match (a, b) {
                (Some(a), Some(b)) => {
                    assert!((a.map.0 - b.map.0).hypot(a.map.1 - b.map.1) < 1e-3, "{cursor:?}: {a:?} vs {b:?}");
                    assert!((a.height - b.height).abs() < 1e-3 && a.basin == b.basin);
                }
                (None, None) => {}
                (a, b) => panic!("{cursor:?}: the PickTool says {a:?}, the grid walk {b:?}"),
            }
        }
        assert!(grid.canvas.as_ref().unwrap().tool().cached_geometry_count() == 0, "no BVH was built");
    }

    #[test]
    fn a_click_makes_the_picked_point_the_orbit_centre_without_moving_the_view() {
        let mut s = scene();
        let mut hover = Hover::default();
        let info = hover.probe(&s, (800, 600), (450.0, 320.0)).unwrap().unwrap();
        let before = s.universe.transform(s.eye).unwrap().matrix();
        assert!(set_orbit_center(&mut s, info.world).unwrap());
        let orbit = s.universe.behavior::<OrbitBehavior>(s.orbit).unwrap();
        let after = orbit.transform();
        let moved = after.w_axis.truncate().distance(before.w_axis.truncate());
        assert!(moved < 1e-2, "the eye stays ({moved} apart at {} from the origin)", before.w_axis.length());
        assert!(after.z_axis.truncate().abs_diff_eq(before.z_axis.truncate(), 1e-5), "and looks the same way");
        let to_world = s.universe.local_to_vworld_f64(s.eye).unwrap();
        let center = to_world.transform_point3(orbit.rotation_center().as_dvec3());
        assert!(center.distance(info.world) < 1e-3 * crate::demo::WORLD_SIZE as f64);
    }
}
