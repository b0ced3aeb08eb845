//! Generational handles (slotmap keys) for everything the universe owns.

slotmap::new_key_type! {
    /// A node of the scene graph.
    pub struct NodeId;
    /// A geometry array.
    pub struct GeometryId;
    /// An appearance.
    pub struct AppearanceId;
    /// A locale of the universe.
    pub struct LocaleId;
    /// A view.
    pub struct ViewId;
}
