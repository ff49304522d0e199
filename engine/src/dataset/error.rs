use std::io;
use std::path::PathBuf;

/// Why an episode file could not be read or written. Every error names the file; errors about
/// the contents also name the JSON field, e.g. `episodes[3].info.geodesic_distance`.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The file could not be opened, read, written or renamed.
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: io::Error },
    /// The file is not gzip data, or its gzip stream is corrupt or truncated.
    #[error("{}: not a valid gzip file: {message}", path.display())]
    NotGzip { path: PathBuf, message: String },
    /// The decompressed contents are not JSON.
    #[error("{}: not valid JSON: {source}", path.display())]
    NotJson {
        path: PathBuf,
        /// Line of the first offending character, from 1.
        line: usize,
        /// Column of the first offending character, from 1.
        column: usize,
        source: serde_json::Error,
    },
    /// The JSON does not have the shape of a vxn Habitat episode file: a field is missing, has
    /// the wrong type or holds a number that is not finite.
    #[error("{}: at `{field}`: {message}", path.display())]
    Schema {
        path: PathBuf,
        field: String,
        message: String,
    },
    /// The file holds another task or split than the one asked for.
    #[error("{}: holds {found} episodes, expected {expected}", path.display())]
    WrongContents {
        path: PathBuf,
        expected: String,
        found: String,
    },
    /// An episode names a scene the scene names do not know.
    #[error("{}: at `{field}`: unknown scene `{scene}`", path.display())]
    UnknownScene {
        path: PathBuf,
        field: String,
        scene: String,
    },
    /// An episode's `scene_id` ends in the names of several scenes, so it names none of them.
    #[error(
        "{}: at `{field}`: scene `{scene}` is ambiguous: it ends in the names of scenes {}",
        path.display(),
        candidates.join(", ")
    )]
    AmbiguousScene {
        path: PathBuf,
        field: String,
        scene: String,
        candidates: Vec<String>,
    },
    /// A value is well-formed but wrong: a rotation that is not about +y, an unknown category,
    /// a token outside the vocabulary, an episode that does not fit the file's task.
    #[error("{}: at `{field}`: {message}", path.display())]
    Invalid {
        path: PathBuf,
        field: String,
        message: String,
    },
}
