//! Errors of the robot model: bad URDF or description input, each naming the file and the element.

use std::path::PathBuf;

/// Everything that can go wrong while reading a robot description.
///
/// Every variant names the file (`file`) and, where there is one, the URDF or JSON element at fault.
/// Dimension mismatches in the per-cycle algorithms are programmer errors and panic instead.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The URDF is not well-formed XML or does not follow the URDF schema.
    #[error("{file}: malformed URDF: {message}")]
    UrdfSyntax { file: PathBuf, message: String },
    /// A joint names a link that the file does not define.
    #[error("{file}: joint `{joint}`: {role} link `{link}` is not defined")]
    MissingLink {
        file: PathBuf,
        joint: String,
        role: &'static str,
        link: String,
    },
    /// A link is the child of two joints.
    #[error("{file}: link `{link}` has two parents (joints `{first_joint}` and `{second_joint}`)")]
    TwoParents {
        file: PathBuf,
        link: String,
        first_joint: String,
        second_joint: String,
    },
    /// The joints form a closed loop.
    #[error("{file}: kinematic cycle through link `{link}` (joint `{joint}`)")]
    Cycle {
        file: PathBuf,
        link: String,
        joint: String,
    },
    /// More than one link has no parent.
    #[error("{file}: several root links: {roots:?} (a robot is one tree)")]
    MultipleRoots { file: PathBuf, roots: Vec<String> },
    /// The URDF has no link.
    #[error("{file}: the robot has no link")]
    Empty { file: PathBuf },
    /// Two links or two joints share a name.
    #[error("{file}: duplicate {kind} name `{name}`")]
    DuplicateName {
        file: PathBuf,
        kind: &'static str,
        name: String,
    },
    /// A number is NaN or infinite.
    #[error("{file}: {element}: `{field}` is not a finite number")]
    NonFinite {
        file: PathBuf,
        element: String,
        field: &'static str,
    },
    /// Any other invalid value (zero axis, negative mass, unsupported joint type, bad mimic, ...).
    #[error("{file}: {element}: {problem}")]
    Invalid {
        file: PathBuf,
        element: String,
        problem: String,
    },
    /// The JSON description file does not parse; `path` is the JSON path of the offending field.
    #[error("{file}: at `{path}`: {message}")]
    DescriptionSyntax {
        file: PathBuf,
        path: String,
        message: String,
    },
}
