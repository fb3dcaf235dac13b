//! One error type for the whole core. Every message is a single line that says where and what
//! was expected, so the CLI can print it as is.

/// Everything that can go wrong in posefield-core. Errors are values: nothing in the core panics
/// on user input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A BVH file that does not follow the format.
    #[error("{file}:{line}: {message}")]
    Bvh {
        /// The file (or label) being read.
        file: String,
        /// 1-based line number where the problem was found.
        line: usize,
        /// What was found and what was expected.
        message: String,
    },
    /// A glTF file that does not follow the format, or holds what posefield cannot read.
    #[error("{file}: {message}")]
    Gltf {
        /// The file (or label) being read.
        file: String,
        /// What was found and what was expected.
        message: String,
    },
    /// Reading or writing a file failed at the operating-system level.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A rig the core cannot work with (missing roles, bad mapping file, degenerate bones).
    #[error("{0}")]
    Rig(String),
    /// A pose database file that is truncated, corrupted, of another version or of another rig.
    #[error("{path}: {message}")]
    Database {
        /// The database file (or label).
        path: String,
        /// What is wrong with it.
        message: String,
    },
    /// A value passed in by the caller that cannot be used (NaN target, unknown effector, ...).
    #[error("{0}")]
    InvalidInput(String),
    /// An array of the wrong length: what it is, how many values were given and how many are
    /// needed.
    #[error("{0}")]
    WrongLength(String),
    /// Two inputs that must agree do not (a motion of another rig than the database, ...).
    #[error("{0}")]
    Mismatch(String),
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }

    /// A database error on `path`.
    pub fn database(path: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Database {
            path: path.into(),
            message: message.into(),
        }
    }

    /// A glTF error in `file`.
    pub fn gltf(file: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Gltf {
            file: file.into(),
            message: message.into(),
        }
    }

    /// An invalid-input error.
    pub fn invalid(message: impl Into<String>) -> Self {
        Error::InvalidInput(message.into())
    }
}

/// "a, b, c" for "x not found; valid choices are: a, b, c" messages (shortened when long).
pub(crate) fn list_choices<'a>(choices: impl IntoIterator<Item = &'a str>) -> String {
    const MAX: usize = 40;
    let all: Vec<&str> = choices.into_iter().collect();
    let mut text = all.iter().take(MAX).copied().collect::<Vec<_>>().join(", ");
    if all.len() > MAX {
        text.push_str(&format!(", ... ({} in all)", all.len()));
    }
    text
}
