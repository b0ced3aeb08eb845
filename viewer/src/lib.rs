//! The wgpu renderer of any scene graph, the window and UI, and the terrain/water demo — not built yet (issue 5).
