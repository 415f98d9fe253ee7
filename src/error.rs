//! Errors of every stage, grouped by cause: malformed input, resource limits, usage, I/O.
//!
//! The parse layers know line numbers; the `read(path)` functions add the path. Every message
//! reads `path:line: expected …, found …` so that an editor can jump to it.

use std::fmt;
use std::io;
use std::path::PathBuf;

use crate::bvh::ParseError;

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A position in an input file. `line` is 1-based.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file as the user named it.
    pub path: PathBuf,
    /// 1-based line number.
    pub line: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.path.display(), self.line)
    }
}

/// Everything that can go wrong in a conversion.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: io::Error,
    },
    /// A BVH file is malformed.
    #[error("{at}: {}", kind)]
    Bvh {
        /// Where in the file.
        at: Location,
        /// What is wrong there.
        kind: crate::bvh::ParseErrorKind,
    },
    /// An OBJ file is malformed (`tobj` gives no line; `line` is found where it can be).
    #[error("{}{}: {}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default(), obj_problem(source))]
    Obj {
        /// The file.
        path: PathBuf,
        /// The line at fault, when it could be found.
        line: Option<usize>,
        /// What `tobj` said.
        source: tobj::LoadError,
    },
    /// A mesh parsed but breaks an invariant (no faces, indices out of range, non-finite
    /// positions).
    #[error("{}: {problem}", path.display())]
    Mesh {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the expected and the found.
        problem: String,
    },
    /// The mesh is not what the stage needs (for example not a standing human).
    #[error("{}: {problem}", path.display())]
    Body {
        /// The file.
        path: PathBuf,
        /// What was looked for and not found.
        problem: String,
    },
    /// The request itself is wrong (for example a frame number past the end of the motion).
    #[error("{0}")]
    Usage(String),
}

/// What a `tobj` error means, as expected and found.
fn obj_problem(err: &tobj::LoadError) -> String {
    use tobj::LoadError as E;
    let expected = match err {
        E::PositionParseError => "expected 3 numbers after \"v\"",
        E::NormalParseError => "expected 3 numbers after \"vn\"",
        E::TexcoordParseError => "expected 2 numbers after \"vt\"",
        E::FaceParseError => "expected vertex indices after \"f\"",
        E::FaceVertexOutOfBounds => "expected face indices within the vertices defined before the face",
        E::FaceTexCoordOutOfBounds => "expected texture indices within the \"vt\" lines before the face",
        E::FaceNormalOutOfBounds => "expected normal indices within the \"vn\" lines before the face",
        E::InvalidPolygon => "expected a face with at least three vertices",
        _ => "expected a valid OBJ file",
    };
    format!("{expected}, found a line tobj rejects ({err})")
}

impl Error {
    /// Tags a BVH parse error with the file it came from.
    pub fn bvh(path: impl Into<PathBuf>, err: ParseError) -> Self {
        Error::Bvh { at: Location { path: path.into(), line: err.line }, kind: err.kind }
    }

    /// The process exit code this error maps to: 2 for bad input or usage.
    pub fn exit_code(&self) -> u8 {
        2
    }
}
