//! Helpers shared by the command-line front end: reading documents and printing answers. A bad
//! document is classified as the service classifies it (the same parser and validators), and its
//! errors are printed as the service's problem documents list them.

use std::io::Read;

use serde::de::DeserializeOwned;
use serde::Serialize;

use splinetrack_core::error::{ErrorCode, Invalid};
use splinetrack_core::Limits;
use splinetrack_documents::{
    mapf_fleet_request, parse_document, parse_mapf_map, parse_mapf_scenario, pick_agents,
    FleetPlanRequestDoc, MapfFleetOptions, ParseFailure, TextError,
};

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
    /// A MAPF map or scenario file that cannot be read, every error with its line.
    #[error("{path}:{}", .errors.first().map_or_else(String::new, |e| format!("{}: {}", e.line, e.message)))]
    Text {
        path: String,
        errors: Vec<TextError>,
    },
}

impl CliError {
    /// A JSON description of the error with the fields and codes of the HTTP problem documents:
    /// `code` (`malformed_json`, `schema_mismatch`, `invalid_document`, `too_large`, `io`,
    /// `refused`, `invalid_file`), `detail`, and for documents `errors` with each error's code
    /// and pointer (for MAPF files, its file and line instead).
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
            CliError::Text { path, errors } => {
                let errors: Vec<serde_json::Value> = errors
                    .iter()
                    .map(|e| {
                        serde_json::json!({"code": e.code.as_str(), "file": path, "line": e.line, "message": e.message})
                    })
                    .collect();
                serde_json::json!({"code": "invalid_file", "detail": detail, "errors": errors})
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

/// A text file (`-` for standard input): not UTF-8 is an error naming the line.
pub fn read_text(path: &str) -> Result<String, CliError> {
    String::from_utf8(read_input(path)?).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        CliError::Text {
            path: path.to_string(),
            errors: vec![TextError {
                line: 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count(),
                code: ErrorCode::InvalidGridText,
                message: "the file is not UTF-8 text".into(),
            }],
        }
    })
}

/// The fleet request of `splinetrack mapf`: the map file (either form), the first `agents`
/// agents of the scenario file with distinct starts and distinct goals, and the options.
pub fn read_mapf_request(
    map: &str,
    scen: &str,
    agents: usize,
    options: &MapfFleetOptions,
) -> Result<FleetPlanRequestDoc, CliError> {
    fn text(path: &str) -> impl Fn(Vec<TextError>) -> CliError + '_ {
        move |errors| CliError::Text {
            path: path.to_string(),
            errors,
        }
    }
    let map_text = read_text(map)?;
    let grid = parse_mapf_map(&map_text, Limits::default().max_grid_cells).map_err(text(map))?;
    let scenario = parse_mapf_scenario(&read_text(scen)?).map_err(text(scen))?;
    let picked = pick_agents(&scenario, &grid, agents).map_err(text(scen))?;
    Ok(mapf_fleet_request(
        &map_text, &grid, &scenario, &picked, options,
    ))
}
