//! The scenegraph crate's integration tests, one module a file, linked into one binary: each test file as its own
//! binary linked the whole dependency tree again (70 binaries, 1.4 GB, for the workspace).

mod behavior;
mod compile;
mod feed;
mod fuzz;
mod gltf_import;
mod gltf_roundtrip;
mod graph;
mod hostile;
mod java3d_fidelity;
mod model;
mod obj_import;
mod pick;
mod pick_canvas;
mod pick_exact;
mod pick_java3d_terrain;
mod pick_robust;
