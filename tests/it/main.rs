//! The engine's integration tests, one module per area, in one binary: each test binary links burn again,
//! so one binary instead of nine saves most of the link time of `cargo test`.

mod common;

mod broken;
mod bvh;
mod diffusion;
mod eval;
mod full_disk;
mod handles;
mod motion_data;
mod quaternius;
mod roundtrip;
mod text_encoder;
mod training_loop;
