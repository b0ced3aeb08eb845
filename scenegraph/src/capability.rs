//! [`Capability`] bits: what may still change once an object is live or compiled.

/// A capability bit, named after Java3D's `ALLOW_*` constants.
///
/// Java3D refuses a change to a live or compiled object unless the matching capability was set before it went live
/// (`CapabilityNotSetException`); this crate does the same. Reads are always allowed: Java3D's read bits only served
/// its own optimiser, which here never hides data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Capability {
    /// Group: replace or remove children.
    AllowChildrenWrite,
    /// Group: add children.
    AllowChildrenExtend,
    /// BranchGroup: detach from its parent or locale while live.
    AllowDetach,
    /// TransformGroup: change the transform.
    AllowTransformWrite,
    /// Switch: change which children are drawn.
    AllowSwitchWrite,
    /// OrderedGroup: change the child order.
    AllowChildIndexOrderWrite,
    /// Link: change the SharedGroup.
    AllowSharedGroupWrite,
    /// Any node: set its bounds.
    AllowBoundsWrite,
    /// Any node: turn bounds auto-computation on or off.
    AllowAutoComputeBoundsWrite,
    /// Any node: change whether it is pickable.
    AllowPickableWrite,
    /// Any node: change whether it is collidable.
    AllowCollidableWrite,
    /// Any node: interior nodes appear in pick paths.
    EnablePickReporting,
    /// Shape3D / Morph: change geometry.
    AllowGeometryWrite,
    /// Shape3D / Morph: change the appearance.
    AllowAppearanceWrite,
    /// Morph: change the weights.
    AllowWeightsWrite,
    /// Lights: switch on or off.
    AllowStateWrite,
    /// Lights, fog, background: change the colour. Geometry: change colours.
    AllowColorWrite,
    /// Lights, fog: change the influencing bounds.
    AllowInfluencingBoundsWrite,
    /// Lights, fog: change the scope.
    AllowScopeWrite,
    /// Directional and spot lights: change the direction.
    AllowDirectionWrite,
    /// Point and spot lights: change the position.
    AllowPositionWrite,
    /// Point and spot lights: change the attenuation.
    AllowAttenuationWrite,
    /// Spot lights: change the spread angle.
    AllowSpreadAngleWrite,
    /// Spot lights: change the concentration.
    AllowConcentrationWrite,
    /// Linear fog: change front and back distances.
    AllowDistanceWrite,
    /// Exponential fog: change the density.
    AllowDensityWrite,
    /// Background: change the image.
    AllowImageWrite,
    /// Background: change the application bounds.
    AllowApplicationBoundsWrite,
    /// ViewPlatform: change the activation radius or policies.
    AllowPolicyWrite,
    /// Geometry: copy new coordinates in.
    AllowCoordinateWrite,
    /// Geometry: copy new normals in.
    AllowNormalWrite,
    /// Geometry: copy new texture coordinates in.
    AllowTexcoordWrite,
    /// Geometry: change the valid vertex count.
    AllowCountWrite,
    /// By-reference geometry: change the data through an updater.
    AllowRefDataWrite,
    /// Appearance: replace the material.
    AllowMaterialWrite,
    /// Appearance: replace the colouring attributes.
    AllowColoringAttributesWrite,
    /// Appearance: replace the transparency attributes.
    AllowTransparencyAttributesWrite,
    /// Appearance: replace the polygon attributes.
    AllowPolygonAttributesWrite,
    /// Appearance: replace the point attributes.
    AllowPointAttributesWrite,
    /// Appearance: replace the line attributes.
    AllowLineAttributesWrite,
    /// Appearance: replace the rendering attributes.
    AllowRenderingAttributesWrite,
    /// Appearance: replace the texture.
    AllowTextureWrite,
    /// Appearance: replace the texture attributes.
    AllowTextureAttributesWrite,
}

/// A set of [`Capability`] bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Capabilities(u64);

impl Capabilities {
    /// Every capability set (convenient for tests and fully dynamic scenes).
    pub const ALL: Capabilities = Capabilities(u64::MAX);

    /// Whether `c` is set.
    pub fn contains(self, c: Capability) -> bool {
        self.0 & (1u64 << c as u8) != 0
    }

    /// Sets `c`.
    pub fn insert(&mut self, c: Capability) {
        self.0 |= 1u64 << c as u8;
    }

    /// Clears `c`.
    pub fn remove(&mut self, c: Capability) {
        self.0 &= !(1u64 << c as u8);
    }

    /// Whether no bit is set.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl FromIterator<Capability> for Capabilities {
    fn from_iter<I: IntoIterator<Item = Capability>>(iter: I) -> Self {
        let mut s = Capabilities::default();
        for c in iter {
            s.insert(c);
        }
        s
    }
}
