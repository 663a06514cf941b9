//! Helpers shared by the command-line front end: reading documents and printing answers.

use std::io::Read;

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::error::{FieldError, Invalid};

/// Why a CLI command could not run; printed as JSON on stderr.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path} is not a valid document: {message}")]
    Parse {
        path: String,
        pointer: String,
        message: String,
    },
    #[error("{0}")]
    Invalid(Invalid),
    #[error("{0}")]
    Refused(String),
}

impl CliError {
    /// A JSON description of the error, the same fields as the HTTP problem documents.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            CliError::Invalid(inv) => {
                serde_json::json!({"code": "invalid_document", "errors": inv.0})
            }
            CliError::Parse {
                pointer, message, ..
            } => {
                serde_json::json!({"code": "malformed_json", "errors": [{"pointer": pointer, "message": message}]})
            }
            other => serde_json::json!({"code": "error", "message": other.to_string()}),
        }
    }

    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Io { .. } => 1,
            _ => 2,
        }
    }
}

impl From<Invalid> for CliError {
    fn from(e: Invalid) -> Self {
        CliError::Invalid(e)
    }
}

/// Reads and parses a JSON document from a path (`-` for standard input), with a JSON pointer to
/// the field a type error names.
pub fn read_document<T: DeserializeOwned>(path: &str) -> Result<T, CliError> {
    let mut text = String::new();
    let io = |source| CliError::Io {
        path: path.to_string(),
        source,
    };
    if path == "-" {
        std::io::stdin().read_to_string(&mut text).map_err(io)?;
    } else {
        text = std::fs::read_to_string(path).map_err(io)?;
    }
    parse_document(&text).map_err(|e| CliError::Parse {
        path: path.to_string(),
        pointer: e.pointer,
        message: e.message,
    })
}

/// A parse failure with the JSON pointer of the value it concerns.
#[derive(Debug, Clone, PartialEq)]
pub struct ParseFailure {
    pub pointer: String,
    pub message: String,
}

/// `serde_json` with the path of the failing value as a JSON pointer.
pub fn parse_document<T: DeserializeOwned>(text: &str) -> Result<T, ParseFailure> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let pointer = path_to_pointer(e.path());
        ParseFailure {
            pointer,
            message: e.into_inner().to_string(),
        }
    })
}

fn path_to_pointer(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        let s = match seg {
            Segment::Seq { index } => index.to_string(),
            Segment::Map { key } => key.clone(),
            Segment::Enum { variant } => variant.clone(),
            Segment::Unknown => continue,
        };
        out = crate::error::ptr(&out, s);
    }
    out
}

pub fn print_json<T: Serialize>(value: &T) -> Result<(), CliError> {
    let mut text =
        serde_json::to_string_pretty(value).map_err(|e| CliError::Refused(e.to_string()))?;
    text.push('\n');
    print_text(&text)
}

/// Writes to standard output; a reader that went away (`| head`) ends the command quietly
/// instead of the panic `println!` gives on a broken pipe.
pub fn print_text(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(source) => Err(CliError::Io {
            path: "standard output".into(),
            source,
        }),
    }
}

/// Field errors of a document, for callers that report them.
pub fn field_errors(e: &Invalid) -> &[FieldError] {
    &e.0
}
