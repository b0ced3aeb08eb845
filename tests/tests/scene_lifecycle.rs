//! A whole scene's life through the public API: built, compiled, attached, animated, re-shared, detached.

use glam::{Mat4, Vec3};
use scenegraph::*;

#[test]
fn build_compile_attach_animate_detach() {
    let mut u = VirtualUniverse::new();
    let scene = u.new_branch_group();
    u.set_capability(scene, Capability::AllowDetach).unwrap();
    let spin = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(spin, Capability::AllowTransformWrite).unwrap();
    u.add_child(scene, spin).unwrap();

    // A shared tree instanced four times around the spinning group.
    let tree = u.new_shared_group();
    let trunk = u.add_geometry(color_cube(0.1));
    let s = u.new_shape(&[trunk], None).unwrap();
    u.add_child(tree, s).unwrap();
    for k in 0..4 {
        let a = k as f32 * std::f32::consts::FRAC_PI_2;
        let at = u.new_transform_group(Transform3D::from_translation(Vec3::new(a.cos(), 0.0, a.sin())).unwrap());
        let l = u.new_link(Some(tree)).unwrap();
        u.add_child(at, l).unwrap();
        u.add_child(spin, at).unwrap();
    }
    u.compile(scene).unwrap();
    u.add_branch_graph(u.default_locale(), scene).unwrap();
    assert!(u.is_live(s).unwrap(), "live through Links");

    for frame in 0..5 {
        let angle = frame as f32 * 0.1;
        u.set_transform(spin, Transform3D::rot_y(angle)).unwrap();
        let inst = u.instances();
        assert_eq!(inst.len(), 4);
        for (k, i) in inst.iter().enumerate() {
            let a = k as f32 * std::f32::consts::FRAC_PI_2;
            let expect = Mat4::from_rotation_y(angle) * Mat4::from_translation(Vec3::new(a.cos(), 0.0, a.sin()));
            assert!(i.local_to_vworld.abs_diff_eq(expect, 1e-5));
        }
        u.check_invariants().unwrap();
    }
    let b = u.bounds(scene).unwrap().to_box();
    assert!(b.upper.x > 1.0 && b.lower.x < -1.0);

    u.detach(scene).unwrap();
    assert!(!u.is_live(s).unwrap());
    assert!(u.instances().is_empty());
    u.check_invariants().unwrap();
}
