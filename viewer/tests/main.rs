//! The viewer crate's integration tests, one module a file, linked into one binary: each test file as its own
//! binary linked the whole dependency tree again (70 binaries, 1.4 GB, for the workspace).

mod common;
mod demo;
mod golden;
mod render;
mod sprites;
mod texture;
mod window;
