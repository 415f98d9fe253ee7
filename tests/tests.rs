//! Integration tests, one binary. Modules by theme:
//! - `cli`: the real binary, its exit codes, its output.
//! - `bad_inputs`: every file under `tests/bad/` fails with its expected message.
//! - `truncated`: cut and corrupted inputs end in `Ok` or a clean error, never a panic.
//! - `damaged`: bad glTF files fail `check` cleanly; a mutation loop over the OBJ, MTL and glTF readers.
//! - `formats`: the same body read from PLY, STL and GLB measures and converts as from OBJ.
//! - `corpus`: the real files of `BVH2GLTF_CORPUS` read with the facts their README states.
//! - `threejs`: world positions agree with three.js's BVHLoader.
//! - `hostile`: references a scan makes that reach outside its folder or at no image.
//! - `regression`: the sample conversion gives the values recorded in `tests/data`.
//! - `strain`: smooth weights stretch the skin less than the paper's.
//! - `motion`: `--fps`, `--max-error-mm`, `--feet lock`, and the skeleton against the skin.

// Tests may unwrap: a failure is the test failing, with the value shown.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod util;

mod bad_inputs;
mod cli;
mod convert;
mod corpus;
mod damaged;
mod formats;
mod hostile;
mod measure_accuracy;
mod measure_generated;
mod motion;
mod regression;
mod strain;
mod threejs;
mod truncated;
