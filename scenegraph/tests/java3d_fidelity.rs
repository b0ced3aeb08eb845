//! Java3D 1.5.2's numbers: Alpha's setters and getters, and path interpolators that blend rotations as Java3D does (`RotationPathInterpolator.computeTransform`): the
//! second quaternion negated when the dot product is negative, a component-wise linear blend, normalised — checked
//! against that formula written out here in f64, at every alpha between ordinary, sign-flipped, duplicate and
//! unnormalised knots. Slerp stays available on request.

use glam::{Quat, Vec3};
use scenegraph::interpolate::*;
use scenegraph::*;

/// Java3D's formula, then `Transform3D.set(Quat4f)`'s matrix, in f64.
fn java3d(q0: Quat, q1: Quat, t: f64) -> [[f64; 3]; 3] {
    let a = q0.to_array().map(|v| v as f64);
    let mut b = q1.to_array().map(|v| v as f64);
    if a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>() < 0.0 {
        b = b.map(|v| -v);
    }
    let q: Vec<f64> = (0..4).map(|k| a[k] + (b[k] - a[k]) * t).collect();
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let (x, y, z, w) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    [
        [1.0 - 2.0 * y * y - 2.0 * z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * x * x - 2.0 * z * z, 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * x * x - 2.0 * y * y],
    ]
}

fn alpha() -> Alpha {
    Alpha::new(1, 1000).unwrap()
}

#[test]
fn rotation_paths_blend_as_java3d_at_every_alpha() {
    let a = Quat::from_axis_angle(Vec3::new(1.0, 2.0, 0.5).normalize(), 0.4);
    let b = Quat::from_axis_angle(Vec3::Y, 2.6);
    let knots = vec![0.0, 0.3, 0.3, 0.6, 0.8, 1.0];
    // Ordinary, duplicate knot, sign-flipped (−b is b's rotation), a far turn, and an unnormalised quaternion.
    let quats = vec![a, b, b, -b, Quat::from_axis_angle(Vec3::X, 3.0), a * 2.5];
    let u = {
        let mut u = VirtualUniverse::new();
        u.new_transform_group(Transform3D::IDENTITY)
    };
    let interp =
        RotationPathInterpolator::rotation_path(alpha(), u, Transform3D::IDENTITY, knots.clone(), quats.clone())
            .unwrap();
    let mut worst_slerp = 0.0f64;
    let mut slerp =
        RotationPathInterpolator::rotation_path(alpha(), u, Transform3D::IDENTITY, knots.clone(), quats.clone())
            .unwrap();
    slerp.curve.set_rotation_blend(RotationBlend::Slerp);
    assert_eq!(interp.curve.rotation_blend(), RotationBlend::Java3D, "the default");
    for step in 0..=1000 {
        let al = step as f32 / 1000.0;
        // Java3D's computePathInterpolation: the knot segment and the fraction in it.
        let i = (1..knots.len()).find(|&i| al >= knots[i - 1] && al <= knots[i]).unwrap();
        let span = knots[i] - knots[i - 1];
        let t = if span > 0.0 { (al - knots[i - 1]) / span } else { 0.0 };
        let want = java3d(quats[i - 1], quats[i], t as f64);
        let got = interp.transform_at(al);
        let other = slerp.transform_at(al);
        for (r, row) in want.iter().enumerate() {
            for (c, w) in row.iter().enumerate() {
                let g = got.col(c)[r] as f64;
                assert!((g - w).abs() < 2e-6, "alpha {al}: m{r}{c} = {g}, Java3D {w}");
                worst_slerp = worst_slerp.max((other.col(c)[r] as f64 - w).abs());
            }
        }
    }
    assert!(worst_slerp > 0.01, "slerp differs from Java3D's blend ({worst_slerp})");
}

#[test]
fn rot_pos_and_rot_pos_scale_paths_use_the_same_blend() {
    let (a, b) = (Quat::from_rotation_z(0.2), Quat::from_rotation_x(2.0));
    let tg = VirtualUniverse::new().new_transform_group(Transform3D::IDENTITY);
    let rp = RotPosPathInterpolator::rot_pos_path(
        alpha(),
        tg,
        Transform3D::IDENTITY,
        vec![0.0, 1.0],
        vec![a, b],
        vec![Vec3::ZERO, Vec3::new(4.0, 0.0, 0.0)],
    )
    .unwrap();
    let rps = RotPosScalePathInterpolator::rot_pos_scale_path(
        alpha(),
        tg,
        Transform3D::IDENTITY,
        vec![0.0, 1.0],
        vec![a, b],
        vec![Vec3::ZERO, Vec3::new(4.0, 0.0, 0.0)],
        vec![1.0, 3.0],
    )
    .unwrap();
    for al in [0.05f32, 0.25, 0.5, 0.9] {
        let w = java3d(a, b, al as f64);
        let m = rp.transform_at(al);
        let s = rps.transform_at(al);
        let scale = 1.0 + 2.0 * al;
        for (r, row) in w.iter().enumerate() {
            for (c, want) in row.iter().enumerate() {
                assert!((m.col(c)[r] as f64 - want).abs() < 2e-6);
                assert!((s.col(c)[r] as f64 - want * scale as f64).abs() < 1e-5);
            }
        }
        assert!((m.col(3).truncate() - Vec3::new(4.0 * al, 0.0, 0.0)).length() < 1e-6);
    }
}

#[test]
fn alpha_setters_and_getters_are_java3ds() {
    // Set one by one, an Alpha equals the one built with the same parameters, at every millisecond.
    let built = Alpha::builder()
        .loop_count(3)
        .mode(AlphaMode::IncreasingDecreasing)
        .trigger_time(1234)
        .phase_delay(77)
        .increasing(900, 300)
        .at_one(150)
        .decreasing(1100, 800)
        .at_zero(40)
        .build()
        .unwrap();
    let mut set = Alpha::new(-1, 900).unwrap();
    set.set_loop_count(3).unwrap();
    set.set_decreasing_alpha_duration(1100).unwrap();
    set.set_mode(AlphaMode::IncreasingDecreasing).unwrap();
    set.set_trigger_time(1234).unwrap();
    set.set_phase_delay_duration(77).unwrap();
    set.set_increasing_alpha_ramp_duration(300).unwrap();
    set.set_alpha_at_one_duration(150).unwrap();
    set.set_decreasing_alpha_ramp_duration(800).unwrap();
    set.set_alpha_at_zero_duration(40).unwrap();
    for t in 0..9000 {
        assert_eq!(set.value(t).to_bits(), built.value(t).to_bits(), "t = {t}");
        assert_eq!(set.finished(t), built.finished(t), "t = {t}");
    }
    // Getters return Java3D's (long)(seconds * 1000f), the ramps as given (800 although clamped to 550 inside).
    let java = |ms: i64| ((ms as f32 * 0.001) * 1000.0) as i64;
    assert_eq!(set.trigger_time(), java(1234));
    assert_eq!(set.phase_delay_duration(), java(77));
    assert_eq!(set.increasing_alpha_duration(), java(900));
    assert_eq!(set.alpha_at_one_duration(), java(150));
    assert_eq!(set.decreasing_alpha_duration(), java(1100));
    assert_eq!(set.alpha_at_zero_duration(), java(40));
    assert_eq!((set.increasing_alpha_ramp_duration(), set.decreasing_alpha_ramp_duration()), (300, 800));
    assert_eq!(set.pause_time(), 0);
    set.pause(5000).unwrap();
    assert_eq!(set.pause_time(), 5000);
    // Refused: negative durations, a loop count below −1, a running half of zero length.
    assert!(set.set_trigger_time(-1).is_err());
    assert!(set.set_loop_count(-2).is_err());
    assert!(set.set_decreasing_alpha_duration(0).is_err(), "the decreasing half runs");
    let mut inc = Alpha::new(1, 500).unwrap();
    assert!(inc.set_mode(AlphaMode::Decreasing).is_err(), "no decreasing duration yet");
    inc.set_decreasing_alpha_duration(0).unwrap();
}

#[test]
fn short_constructors_take_java3ds_defaults_and_colour_targets_are_honoured() {
    use scenegraph::behavior::Behavior;
    let mut u = VirtualUniverse::new();
    let tg = u.new_transform_group(Transform3D::IDENTITY);
    let p = PositionInterpolator::with_defaults(alpha(), tg);
    assert_eq!(p.transform_at(0.25), glam::Mat4::from_translation(Vec3::X * 0.25), "x from 0 to 1");
    let r = RotationInterpolator::with_defaults(alpha(), tg);
    assert!((r.transform_at(0.25).transform_vector3(Vec3::X) - -Vec3::Z).length() < 1e-6, "y from 0 to 2π");
    let s = ScaleInterpolator::with_defaults(alpha(), tg);
    assert!((s.transform_at(0.0).x_axis.x - 0.1).abs() < 1e-7 && (s.transform_at(1.0).x_axis.x - 1.0).abs() < 1e-7);
    let sw = u.new_switch(WhichChild::None);
    assert!(SwitchValueInterpolator::with_defaults(&u, alpha(), sw).is_err(), "no children");
    for _ in 0..3 {
        let c = u.new_group();
        u.add_child(sw, c).unwrap();
    }
    let si = SwitchValueInterpolator::with_defaults(&u, alpha(), sw).unwrap();
    assert_eq!([0.0, 1.0].map(|a| si.child_at(a)), [0, 2], "first to last child");
    let c = ColorInterpolator::with_defaults(alpha(), u.add_appearance(Appearance::new()));
    assert_eq!((c.color_at(0.0), c.color_at(1.0)), (Vec3::ZERO, Vec3::ONE), "black to white");

    // Each colour target gets the colour; the others keep Java3D's defaults.
    let root = u.new_branch_group();
    let vp = u.new_view_platform(ViewPlatform { activation_radius: 100.0 }).unwrap();
    u.add_child(root, vp).unwrap();
    let targets = [
        ColorTarget::Diffuse,
        ColorTarget::Ambient,
        ColorTarget::Emissive,
        ColorTarget::Specular,
        ColorTarget::AmbientAndDiffuse,
    ];
    let apps: Vec<AppearanceId> = targets
        .iter()
        .map(|&t| {
            let app =
                u.add_appearance(Appearance::new().with_material(Material { color_target: t, ..Material::default() }));
            u.set_appearance_capability(app, Capability::AllowMaterialWrite).unwrap();
            let ci = ColorInterpolator::new(alpha(), app, Vec3::ZERO, Vec3::new(0.0, 0.5, 1.0)).unwrap();
            let b = u.new_behavior(
                Box::new(ci) as Box<dyn Behavior>,
                Some(BoundingSphere::new(Vec3::ZERO, 1e4).unwrap().into()),
            );
            u.add_child(root, b.unwrap()).unwrap();
            app
        })
        .collect();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    u.tick(0, &[]).unwrap();
    let r = u.tick(500, &[]).unwrap();
    assert!(r.errors.is_empty(), "{:?}", r.errors);
    let half = Vec3::new(0.0, 0.25, 0.5);
    let d = Material::default();
    for (t, app) in targets.iter().zip(&apps) {
        let m = u.appearance(*app).unwrap().material.unwrap();
        let want = |target: &[ColorTarget], default: Vec3| if target.contains(t) { half } else { default };
        assert_eq!(m.diffuse, want(&[ColorTarget::Diffuse, ColorTarget::AmbientAndDiffuse], d.diffuse), "{t:?}");
        assert_eq!(m.ambient, want(&[ColorTarget::Ambient, ColorTarget::AmbientAndDiffuse], d.ambient), "{t:?}");
        assert_eq!(m.emissive, want(&[ColorTarget::Emissive], d.emissive), "{t:?}");
        assert_eq!(m.specular, want(&[ColorTarget::Specular], d.specular), "{t:?}");
    }
}

/// The singular values of a 3×3 from the eigenvalues of mᵀm by the closed trigonometric form (independent of the
/// crate's Jacobi iteration), largest first.
fn singular_values(m: glam::DMat3) -> [f64; 3] {
    let a = m.transpose() * m;
    let e = |r: usize, c: usize| a.col(c)[r];
    let p1 = e(0, 1).powi(2) + e(0, 2).powi(2) + e(1, 2).powi(2);
    let q = (e(0, 0) + e(1, 1) + e(2, 2)) / 3.0;
    let p2 = (e(0, 0) - q).powi(2) + (e(1, 1) - q).powi(2) + (e(2, 2) - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let b = (a - glam::DMat3::IDENTITY * q) * (1.0 / p);
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let l1 = q + 2.0 * p * phi.cos();
    let l3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let l2 = 3.0 * q - l1 - l3;
    [l1.sqrt(), l2.sqrt(), l3.sqrt()]
}

#[test]
fn get_scale_is_the_svd_as_in_java3d_and_set_scale_factors_it_out() {
    use glam::{DMat3, DMat4, DVec3};
    // A general matrix: getScale() is its largest singular value, not its longest column.
    let rows = [[1.0, 2.0, 0.5], [-0.5, 3.0, 2.0], [2.0, 0.25, -1.0]];
    let m3 = DMat3::from_cols_array_2d(&rows).transpose();
    let t = Transform3D::from_dmat4(DMat4::from_mat3(m3)).unwrap();
    let sv = singular_values(m3);
    assert!((t.max_scale() - sv[0]).abs() < 1e-12, "{} vs {}", t.max_scale(), sv[0]);
    let longest = m3.x_axis.length().max(m3.y_axis.length()).max(m3.z_axis.length());
    assert!((t.max_scale() - longest).abs() > 1e-3, "the column length is not Java3D's scale");
    let mut s = t.scale_f64().to_array();
    s.sort_by(|a, b| b.total_cmp(a));
    for k in 0..3 {
        assert!((s[k] - sv[k]).abs() < 1e-12);
    }
    // A shear, then setScale(1): the polar rotation stays (m01 = a / √(4 + a²) for [[1, a], [0, 1]]).
    let a = 2.0 / 3.0;
    let shear = DMat3::from_cols(DVec3::X, DVec3::new(a, 1.0, 0.0), DVec3::Z);
    let mut t = Transform3D::from_dmat4(DMat4::from_mat3(shear)).unwrap();
    t.set_scale(1.0).unwrap();
    let m = t.matrix_f64();
    assert!((m.col(1).x - a / (4.0f64 + a * a).sqrt()).abs() < 1e-12, "m01 = {}", m.col(1).x);
    assert!((DMat3::from_mat4(m).determinant() - 1.0).abs() < 1e-12, "a rotation");
    // Orthogonal matrices keep Java3D's column-length scales, on their axes.
    let r = Transform3D::from_scale_rotation_translation(Vec3::new(1.0, 2.0, 3.0), Quat::from_rotation_y(0.4), Vec3::X)
        .unwrap();
    assert!(r.scale_f64().abs_diff_eq(DVec3::new(1.0, 2.0, 3.0), 1e-6));
}

#[test]
fn normalize_orthogonalises_a_drifted_rotation_and_keeps_its_scale() {
    use glam::{DMat3, DMat4, DVec3};
    // A rotation times scale 2, perturbed as accumulated products drift.
    let drift =
        DMat3::from_cols(DVec3::new(1e-4, -2e-4, 0.0), DVec3::new(0.0, 3e-4, 1e-4), DVec3::new(2e-4, 0.0, -1e-4));
    let m = DMat3::from_rotation_x(0.9) * DMat3::from_diagonal(DVec3::splat(2.0)) + drift;
    let mut t = Transform3D::from_dmat4(DMat4::from_mat3(m)).unwrap();
    t.normalize();
    let n = DMat3::from_mat4(t.matrix_f64());
    let c = [n.x_axis, n.y_axis, n.z_axis];
    for i in 0..3 {
        for j in i + 1..3 {
            assert!(c[i].dot(c[j]).abs() < 1e-12, "columns {i} and {j} are orthogonal");
        }
    }
    let sv = singular_values(m);
    // The scale kept: the columns' lengths are the singular values (Java3D: rot · diag(scales)).
    let mut lengths = c.map(|v| v.length());
    lengths.sort_by(|a, b| b.total_cmp(a));
    assert!((0..3).all(|k| (lengths[k] - sv[k]).abs() < 1e-12), "{lengths:?} vs {sv:?}");
    assert!((n - DMat3::from_rotation_x(0.9) * 2.0).abs().to_cols_array().iter().all(|d| *d < 1e-3));
}

#[test]
fn get_type_gives_java3ds_bits() {
    use scenegraph::math::transform_type::TransformType as T;
    let bits = |t: Transform3D| t.get_type().0;
    assert_eq!(bits(Transform3D::IDENTITY), 0x02 | 0x04 | 0x08 | 0x10 | 0x20 | 0x40 | 0x80);
    assert_eq!(bits(Transform3D::rot_x(0.5)), 0x10 | 0x20 | 0x40 | 0x80);
    assert_eq!(bits(Transform3D::from_translation(Vec3::ONE).unwrap()), 0x08 | 0x20 | 0x40 | 0x80);
    assert_eq!(bits(Transform3D::from_scale(3.0).unwrap()), 0x04 | 0x40 | 0x80);
    let mut rs = Transform3D::rot_y(0.3);
    rs.set_scale(2.0).unwrap();
    rs.set_translation(Vec3::X).unwrap();
    assert_eq!(bits(rs), 0x40 | 0x80, "congruent, affine");
    assert_eq!(bits(Transform3D::from_scale_non_uniform(Vec3::new(1.0, 2.0, 3.0)).unwrap()), 0x80);
    assert_eq!(
        bits(Transform3D::from_scale_non_uniform(Vec3::new(-1.0, 1.0, 1.0)).unwrap()),
        0x10 | 0x20 | 0x40 | 0x80 | 0x100
    );
    let p = Transform3D::perspective(1.0, 1.0, 1.0, 10.0).unwrap();
    assert_eq!(bits(p) & 0x80, 0, "a projection is not affine");
    assert_eq!(Transform3D::IDENTITY.get_best_type(), T::IDENTITY);
    assert_eq!(rs.get_best_type(), T::CONGRUENT);
    assert!(
        rs.is_congruent() && !Transform3D::from_scale_non_uniform(Vec3::new(1.0, 2.0, 1.0)).unwrap().is_congruent()
    );
}
