//! A scan's texture image, embedded only once it decodes as PNG or JPEG within limits.
//!
//! The format is the one the bytes decode as, whatever the file's name says. Limits: at most
//! [`MAX_SIDE_PX`] pixels a side, the one most GPUs and the glTF sample viewer take (a larger
//! texture would not show anyway); at most [`MAX_DECODED_BYTES`] decoded, an 8k RGBA
//! texture with room to spare; at most [`MAX_FILE_BYTES`] on disk.

use std::io::Cursor;
use std::path::Path;

use image::{ImageFormat, ImageReader, Limits};

use super::refs;
use crate::error::Mismatch;

/// The widest or tallest texture accepted, pixels.
pub const MAX_SIDE_PX: u32 = 16_384;

/// The most memory a texture may take decoded, bytes (512 MiB).
pub const MAX_DECODED_BYTES: u64 = 512 << 20;

/// The largest texture file read, bytes (256 MiB).
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// A verified image: the file's bytes and the format they decode as.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// The file's bytes, as they will be embedded.
    pub bytes: Vec<u8>,
    /// `image/png` or `image/jpeg`, from the decoded format.
    pub mime_type: &'static str,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

/// Reads and verifies the texture at `path` (already resolved inside the scan's folder).
///
/// # Errors
/// A [`Mismatch`] for the warning: what the image should have been, and what it is.
pub fn load(path: &Path) -> Result<Image, Mismatch> {
    let expected = || format!("{} to be a PNG or JPEG within limits", path.display());
    let bytes = refs::read_limited(path, MAX_FILE_BYTES).map_err(|r| Mismatch::new(expected(), r.to_string()))?;
    verify(bytes).map_err(|found| Mismatch::new(expected(), format!("it {found}")))
}

/// Decodes `bytes` within the limits and names their format.
///
/// # Errors
/// What the bytes are instead of a PNG or JPEG within limits (`is not an image`, ...).
pub fn verify(bytes: Vec<u8>) -> Result<Image, String> {
    let reader =
        ImageReader::new(Cursor::new(&bytes)).with_guessed_format().map_err(|e| format!("could not be read ({e})"))?;
    let mime_type = match reader.format() {
        Some(ImageFormat::Png) => "image/png",
        Some(ImageFormat::Jpeg) => "image/jpeg",
        Some(other) => return Err(format!("is {other:?}, not PNG or JPEG")),
        None => return Err("is not an image (expected PNG or JPEG)".into()),
    };
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_SIDE_PX);
    limits.max_image_height = Some(MAX_SIDE_PX);
    limits.max_alloc = Some(MAX_DECODED_BYTES);
    let mut reader = reader;
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| format!("does not decode within the limits ({e})"))?;
    let (width, height) = (decoded.width(), decoded.height());
    drop(decoded);
    Ok(Image { bytes, mime_type, width, height })
}
