//! The water crate's integration tests, one module a file, linked into one binary: each test file as its own
//! binary linked the whole dependency tree again (70 binaries, 1.4 GB, for the workspace).

mod bad_input;
mod balance;
mod determinism;
mod drawn_size;
mod following;
mod interaction;
mod lakes;
mod losses;
mod merge;
mod pbf;
mod phase_colors;
mod physics;
mod pool;
