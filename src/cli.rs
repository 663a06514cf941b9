//! Helpers shared by the command-line front end: reading documents and printing answers. A bad
//! document is classified as the service classifies it (the same parser and validators), and its
//! errors are printed as the service's problem documents list them.

use std::io::Read;

use serde::de::DeserializeOwned;
use serde::Serialize;

use splinetrack_core::error::Invalid;
use splinetrack_documents::{parse_document, ParseFailure};

/// Why a CLI command could not run; printed as JSON on stderr.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path} is not a valid document: {}", .failure.message)]
    Parse { path: String, failure: ParseFailure },
    #[error("{0}")]
    Invalid(Invalid),
    #[error("{0}")]
    Refused(String),
}

impl CliError {
    /// A JSON description of the error with the fields and codes of the HTTP problem documents:
    /// `code` (`malformed_json`, `schema_mismatch`, `invalid_document`, `too_large`, `io`,
    /// `refused`), `detail`, and for documents `errors` with each error's code and pointer.
    pub fn to_json(&self) -> serde_json::Value {
        let detail = self.to_string();
        match self {
            CliError::Invalid(inv) => {
                let code = if inv.is_too_large() {
                    "too_large"
                } else {
                    "invalid_document"
                };
                let errors: Vec<serde_json::Value> = inv
                    .errors()
                    .iter()
                    .map(|e| {
                        serde_json::json!({"code": e.code.as_str(), "pointer": e.pointer, "message": e.message})
                    })
                    .collect();
                serde_json::json!({"code": code, "detail": detail, "errors": errors})
            }
            CliError::Parse { failure, .. } => {
                let code = failure.kind.as_str();
                serde_json::json!({"code": code, "detail": detail, "errors": [
                    {"code": code, "pointer": failure.pointer, "message": failure.message}
                ]})
            }
            CliError::Io { .. } => serde_json::json!({"code": "io", "detail": detail}),
            CliError::Refused(_) => serde_json::json!({"code": "refused", "detail": detail}),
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

/// Reads and parses a JSON document from a path (`-` for standard input).
pub fn read_document<T: DeserializeOwned>(path: &str) -> Result<T, CliError> {
    parse(path, &read_input(path)?)
}

/// The bytes of a file (`-` for standard input).
pub fn read_input(path: &str) -> Result<Vec<u8>, CliError> {
    let mut bytes = Vec::new();
    let io = |source| CliError::Io {
        path: path.to_string(),
        source,
    };
    if path == "-" {
        std::io::stdin().read_to_end(&mut bytes).map_err(io)?;
    } else {
        bytes = std::fs::read(path).map_err(io)?;
    }
    Ok(bytes)
}

/// Parses the bytes read from `path` as the service parses a request body.
pub fn parse<T: DeserializeOwned>(path: &str, bytes: &[u8]) -> Result<T, CliError> {
    parse_document(bytes).map_err(|failure| CliError::Parse {
        path: path.to_string(),
        failure,
    })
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

/// A ROS map_server `map.yaml` (what Nav2's map_saver writes); other keys are ignored.
#[derive(serde::Deserialize)]
struct RosMapYaml {
    image: String,
    resolution: f64,
    origin: Vec<f64>,
    #[serde(default)]
    negate: RosFlag,
    occupied_thresh: Option<f64>,
    free_thresh: Option<f64>,
    #[serde(default)]
    mode: splinetrack_documents::GridModeDoc,
}

/// map.yaml writes `negate: 0` or `1`; `true`/`false` are taken too.
#[derive(serde::Deserialize, Default)]
#[serde(untagged)]
enum RosFlag {
    #[default]
    Off,
    Int(i64),
    Bool(bool),
}

/// Whether a path names a ROS map.yaml rather than a JSON document.
pub fn is_map_yaml(path: &str) -> bool {
    path.ends_with(".yaml") || path.ends_with(".yml")
}

/// The map of a ROS `map.yaml` (its image read from beside it unless absolute), as the service
/// takes it: `{"occupancy_grid": …}` with the image inline.
pub fn read_map_yaml(path: &str) -> Result<splinetrack_documents::MapDoc, CliError> {
    use base64::Engine;
    let text = read_input(path)?;
    let y: RosMapYaml = serde_norway::from_slice(&text)
        .map_err(|e| CliError::Refused(format!("{path}: not a ROS map.yaml: {e}")))?;
    let image_path = std::path::Path::new(path)
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join(&y.image);
    let image = std::fs::read(&image_path).map_err(|source| CliError::Io {
        path: image_path.display().to_string(),
        source,
    })?;
    let negate = match y.negate {
        RosFlag::Off => false,
        RosFlag::Int(v) => v != 0,
        RosFlag::Bool(b) => b,
    };
    let defaults = splinetrack_core::geometry::GridReading::default();
    Ok(splinetrack_documents::MapDoc::Grid(
        splinetrack_documents::GridMapDoc {
            occupancy_grid: splinetrack_documents::OccupancyGridDoc {
                image: base64::engine::general_purpose::STANDARD.encode(image),
                resolution: y.resolution,
                origin: y.origin,
                negate,
                occupied_thresh: y.occupied_thresh.unwrap_or(defaults.occupied_thresh),
                free_thresh: y.free_thresh.unwrap_or(defaults.free_thresh),
                mode: y.mode,
                tolerance: None,
                min_area: None,
            },
            frame: None,
        },
    ))
}
