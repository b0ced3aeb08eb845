//! A cube spun by a RotationInterpolator (one turn every 4 s), advanced on a simulated clock: prints the cube's
//! transform as the frames go by. No window and no wall clock: the same run prints the same numbers.
//!
//! `cargo run -p scenegraph --example spinning_cube`

use glam::Vec3;
use scenegraph::interpolate::{Alpha, RotationInterpolator};
use scenegraph::*;

fn main() -> Result<()> {
    let mut u = VirtualUniverse::new();
    let scene = u.new_branch_group();
    let spin = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(spin, Capability::AllowTransformWrite)?;
    let cube = u.add_geometry(color_cube(0.4));
    let shape = u.new_shape(&[cube], None)?;
    u.add_child(spin, shape)?;
    u.add_child(scene, spin)?;

    let rotor =
        RotationInterpolator::new(Alpha::new(-1, 4000)?, spin, Transform3D::IDENTITY, 0.0, std::f32::consts::TAU)?;
    let bounds: Bounds = BoundingSphere::new(Vec3::ZERO, 100.0)?.into();
    let behavior = u.new_behavior(Box::new(rotor), Some(bounds))?;
    u.add_child(scene, behavior)?;

    // The viewer: a platform 3 units back, whose activation volume schedules the behavior.
    let eye = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, 0.0, 3.0))?);
    let platform = u.new_view_platform(ViewPlatform::default())?;
    u.add_child(eye, platform)?;
    u.add_child(scene, eye)?;
    u.add_branch_graph(u.default_locale(), scene)?;

    for frame in 0..=16 {
        let t = frame * 250;
        u.tick(t, &[])?;
        let m = u.local_to_vworld(shape)?;
        let x = m.transform_vector3(Vec3::X);
        let angle = (-x.z).atan2(x.x).to_degrees().rem_euclid(360.0);
        println!("t = {t:>4} ms  cube x axis -> ({:+.3}, {:+.3}, {:+.3})  angle {angle:6.1}°", x.x, x.y, x.z);
    }
    Ok(())
}
