//! bvh2gltf turns a 3D body scan and a BVH motion capture into one skinned, animated glTF 2.0
//! file.
//!
//! ```text
//! dance.bvh --bvh::read--> Bvh (joint tree, offsets, channels, frames, frame time)
//!            --bvh::pose--> world transforms per frame (file units and axes)
//! ```
//!
//! # Conventions
//! - Column vectors: a transform maps a point as `p' = M * p`, and `a_from_b * b_from_c`
//!   is `a_from_c`. Transforms are named `a_from_b`.
//! - Quaternions are `[x, y, z, w]`, unit length.
//! - Radians inside; degrees only as read from a BVH file.
//! - Scene space is metres, right-handed, +Y up, the body facing +Z (glTF's front), feet on
//!   y = 0. Only [`space`] converts units and axes; each reader keeps its file's own.
//! - BVH rotation channels compose in listed order: `Zrotation Xrotation Yrotation` is
//!   `Rz * Rx * Ry`.

/// Generated inputs with known truth: a dancing humanoid BVH.
pub mod synth;
/// The drive skeleton: BVH reading, posing and analysis.
pub mod bvh;
/// Errors, locations and the crate's `Result`.
pub mod error;
/// `inspect`: BVH summaries and posed frames.
pub mod inspect;
/// Units and axes: the one module that converts them.
pub mod space;

pub use error::{Error, Location, Result};
