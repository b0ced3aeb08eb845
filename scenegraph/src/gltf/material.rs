//! glTF's metallic-roughness material and Java3D's Phong [`Material`], both ways.
//!
//! Java3D lights with Phong's model (ambient, diffuse, specular colours and a shininess exponent in 1–128); glTF
//! describes a physically based surface (a base colour, how metallic, how rough). The mapping used both ways:
//!
//! * **diffuse** = baseColor (rgb); **ambient** = 0.2 × baseColor (Java3D's default ratio);
//! * **specular** = lerp(0.04, baseColor, metallic): a dielectric reflects 4 % white, a metal its own colour;
//! * **shininess** = 2 / α² − 2 with α = roughness² (the Blinn-Phong exponent of the same highlight width),
//!   clamped to Java3D's 1–128;
//! * **emissive** = emissiveFactor.
//!
//! Back from Phong: baseColor = diffuse, roughness = (2 / (shininess + 2))^¼, metallic = the mean over the colour
//! channels of (specular − 0.04) / (diffuse − 0.04) where the diffuse channel differs from 0.04, clamped to 0–1
//! (0 where none does). The round trip glTF → Phong → glTF gives back baseColor and emissive exactly and
//! metallic and roughness to within float rounding while the shininess stays inside 1–128 (roughness about
//! 0.36–0.90; rougher surfaces all map to shininess 1).

use glam::Vec3;

use crate::appearance::Material;

/// The dielectric specular reflectance glTF assumes (4 %).
pub const DIELECTRIC_SPECULAR: f32 = 0.04;

/// Java3D's shininess range.
const SHININESS: (f32, f32) = (1.0, 128.0);

/// The Phong material for a glTF metallic-roughness one (see the [module](self) for the mapping).
///
/// ```
/// use scenegraph::gltf::material::{pbr_to_phong, phong_to_pbr};
/// use glam::Vec3;
///
/// let m = pbr_to_phong(Vec3::new(0.8, 0.2, 0.1), 1.0, 0.5, Vec3::ZERO);
/// assert_eq!(m.specular, Vec3::new(0.8, 0.2, 0.1)); // a metal's highlight is its colour
/// assert!((m.shininess - 30.0).abs() < 1e-4);
/// let (base, metallic, roughness) = phong_to_pbr(&m);
/// assert_eq!(base, Vec3::new(0.8, 0.2, 0.1));
/// assert!((metallic - 1.0).abs() < 1e-5 && (roughness - 0.5).abs() < 1e-5);
/// ```
pub fn pbr_to_phong(base_color: Vec3, metallic: f32, roughness: f32, emissive: Vec3) -> Material {
    let metallic = metallic.clamp(0.0, 1.0);
    let alpha = roughness.clamp(0.0, 1.0).powi(2);
    let shininess = if alpha > 0.0 { 2.0 / (alpha * alpha) - 2.0 } else { SHININESS.1 };
    Material {
        ambient: 0.2 * base_color,
        diffuse: base_color,
        specular: Vec3::splat(DIELECTRIC_SPECULAR).lerp(base_color, metallic),
        emissive,
        shininess: shininess.clamp(SHININESS.0, SHININESS.1),
        ..Material::default()
    }
}

/// The glTF (baseColor rgb, metallic, roughness) for a Phong material, the inverse of [`pbr_to_phong`].
pub fn phong_to_pbr(m: &Material) -> (Vec3, f32, f32) {
    let roughness = (2.0 / (m.shininess.clamp(SHININESS.0, SHININESS.1) + 2.0)).powf(0.25);
    let mut sum = 0.0;
    let mut n = 0;
    for k in 0..3 {
        let d = m.diffuse[k] - DIELECTRIC_SPECULAR;
        if d.abs() > 1e-3 {
            sum += (m.specular[k] - DIELECTRIC_SPECULAR) / d;
            n += 1;
        }
    }
    let metallic = if n > 0 { (sum / n as f32).clamp(0.0, 1.0) } else { 0.0 };
    (m.diffuse, metallic, roughness)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mapping_inverts_over_the_representable_range() {
        for &base in &[Vec3::new(0.9, 0.5, 0.1), Vec3::ONE, Vec3::new(0.3, 0.3, 0.7)] {
            for &metallic in &[0.0, 0.25, 1.0] {
                for &roughness in &[0.4, 0.7, 0.9] {
                    let m = pbr_to_phong(base, metallic, roughness, Vec3::ZERO);
                    assert!((1.0..=128.0).contains(&m.shininess));
                    let (b, mt, r) = phong_to_pbr(&m);
                    assert_eq!(b, base);
                    assert!((mt - metallic).abs() < 1e-4, "{base} {metallic} {roughness}: {mt}");
                    assert!((r - roughness).abs() < 1e-4, "{base} {metallic} {roughness}: {r}");
                }
            }
        }
        // Very smooth surfaces clamp at Java3D's sharpest highlight.
        assert_eq!(pbr_to_phong(Vec3::ONE, 0.0, 0.0, Vec3::ZERO).shininess, 128.0);
        assert_eq!(pbr_to_phong(Vec3::ONE, 0.0, 0.1, Vec3::ZERO).shininess, 128.0);
        // A dielectric's highlight is 4 % white, whatever its colour.
        assert_eq!(pbr_to_phong(Vec3::X, 0.0, 1.0, Vec3::ZERO).specular, Vec3::splat(0.04));
    }
}
