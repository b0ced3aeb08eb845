//! The terrain crate's integration tests, one module a file, linked into one binary: each test file as its own
//! binary linked the whole dependency tree again (70 binaries, 1.4 GB, for the workspace).

mod files;
mod following;
mod fuzz_readers;
mod hostile;
mod lod;
mod morphology_vs_scipy;
mod nodata_files;
mod nodata_outside;
mod nodata_vs_python;
mod watershed_vs_python;
