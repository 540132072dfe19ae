use std::path::PathBuf;

/// Why a simulation could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The device TOML is malformed or misses a field.
    #[error("malformed device file {path}: {message}")]
    DeviceToml {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// A device parameter is outside its accepted range.
    #[error("device parameter `{name}` = {value} is out of range: expected {expected}")]
    OutOfRange {
        /// The parameter's key.
        name: &'static str,
        /// Its value as written.
        value: String,
        /// The accepted range.
        expected: &'static str,
    },
    /// A scenario file is malformed, misses a field or holds a value out of range.
    #[error("bad scenario {path}: {message}")]
    Scenario {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The environment cannot be laid out for this arm.
    #[error("{0}")]
    Environment(String),
    /// The URDF is malformed or is not a three-joint Touch.
    #[error("bad URDF {path}: {message}")]
    Urdf {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// One line describing a TOML parse error: the parser's message and the offending line.
pub(crate) fn toml_error_line(text: &str, err: &toml::de::Error) -> String {
    let message = err.message().replace('\n', " ");
    match err.span() {
        Some(span) => {
            let line_no = text[..span.start.min(text.len())].matches('\n').count() + 1;
            let line = text.lines().nth(line_no - 1).unwrap_or("").trim();
            format!("line {line_no} (`{line}`): {message}")
        }
        None => message,
    }
}
