//! The viewer crate's rendering tests, one module a file, linked into one binary (each test file as its own binary
//! linked the whole dependency tree again: 70 binaries, 1.4 GB, for the workspace). The tests that run the
//! `viewer` program, in windows (`tests/window.rs`) and headless (`tests/demo.rs`), are binaries of their own, so
//! that the renderer's tests never run beside them and slow their frames.

mod common;
mod golden;
mod render;
mod sprites;
mod texture;
