//! Java3D's HelloUniverse, headless: a colour cube under a rotated TransformGroup, a shared subgraph instanced
//! twice through Links, a Switch, and a compiled static branch; prints every instance with its world position.
//!
//! `cargo run -p scenegraph --example hello_universe`

use glam::Vec3;
use scenegraph::*;

fn main() -> Result<()> {
    let mut u = VirtualUniverse::new();
    let scene = u.new_branch_group();

    // The spinning cube.
    let spin = u.new_transform_group(Transform3D::rot_y(std::f32::consts::FRAC_PI_4));
    u.set_capability(spin, Capability::AllowTransformWrite)?;
    let cube = u.add_geometry(color_cube(0.4));
    let shape = u.new_shape(&[cube], None)?;
    u.add_child(spin, shape)?;
    u.add_child(scene, spin)?;

    // A shared subgraph (a small cube) instanced left and right through Links.
    let small = u.add_geometry(color_cube(0.1));
    let shared = u.new_shared_group();
    let s = u.new_shape(&[small], None)?;
    u.add_child(shared, s)?;
    for x in [-1.0f32, 1.0] {
        let at = u.new_transform_group(Transform3D::from_translation(Vec3::new(x, 0.0, 0.0))?);
        let link = u.new_link(Some(shared))?;
        u.add_child(at, link)?;
        u.add_child(scene, at)?;
    }

    // A Switch showing the second of two shapes.
    let switch = u.new_switch(WhichChild::Index(1));
    for y in [1.0f32, -1.0] {
        let at = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, y, 0.0))?);
        let s = u.new_shape(&[small], None)?;
        u.add_child(at, s)?;
        u.add_child(switch, at)?;
    }
    u.add_child(scene, switch)?;

    // A static row of cubes: compile() merges them into one shape.
    let row = u.new_branch_group();
    for i in 0..8 {
        let at = u.new_transform_group(Transform3D::from_translation(Vec3::new(i as f32 * 0.3 - 1.0, 0.0, -2.0))?);
        let s = u.new_shape(&[small], None)?;
        u.add_child(at, s)?;
        u.add_child(row, at)?;
    }
    let before = u.node_count();
    let stats = u.compile(row)?;
    println!("compile(): {stats:?}, nodes {before} -> {}", u.node_count());
    u.add_child(scene, row)?;

    u.add_branch_graph(u.default_locale(), scene)?;
    for t in 0..3 {
        u.set_transform(spin, Transform3D::rot_y(t as f32 * 0.5))?;
        println!("\nframe {t}:");
        for inst in u.instances() {
            let kind = u.node_kind(inst.path.node)?.name();
            let at = inst.local_to_vworld.transform_point3(Vec3::ZERO);
            let x_axis = inst.local_to_vworld.transform_vector3(Vec3::X);
            println!(
                "  {kind:<8} via {} link(s) at ({:+.2}, {:+.2}, {:+.2}), x axis -> ({:+.2}, {:+.2}, {:+.2})",
                inst.path.links.len(),
                at.x,
                at.y,
                at.z,
                x_axis.x,
                x_axis.y,
                x_axis.z
            );
        }
    }
    println!("\nscene bounds: {:?}", u.bounds(scene)?.to_box());
    Ok(())
}
