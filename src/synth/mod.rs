//! Generators of test inputs whose truth is known exactly: a dancing humanoid BVH and
//! human bodies with known joints.
//!
//! Used for `samples/` (through `examples/make_samples.rs`), in tests and in benchmarks.

pub mod body;
pub mod dance;
