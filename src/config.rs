//! Configuration of `splinetrack serve`: command-line flags, each also an environment variable, over
//! an optional JSON configuration file, over defaults. Precedence: flag, then environment, then file,
//! then default.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use serde::Deserialize;

use crate::conic::SolverLimits;
use crate::document::Limits;
use crate::service::ServiceConfig;
use crate::synthesis::SynthesisSettings;

/// Log line format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum LogFormat {
    /// Human-readable lines.
    #[default]
    Text,
    /// One JSON object per line (for log collectors).
    Json,
}

/// The flags of `splinetrack serve`. Every one is optional here so that the configuration file
/// can fill what neither a flag nor the environment gives; [`ServeArgs::resolve`] applies defaults.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on [default: 127.0.0.1:8080; 0.0.0.0:8080 in the container].
    #[arg(long, env = "SPLINETRACK_ADDR")]
    pub addr: Option<SocketAddr>,
    /// CPU worker threads for solves, rollouts and pictures [default: the number of cores].
    #[arg(long, env = "SPLINETRACK_WORKERS")]
    pub workers: Option<usize>,
    /// Pending jobs (one per cell to solve) the queue holds before requests are refused with 503
    /// [default: 1024].
    #[arg(long, env = "SPLINETRACK_QUEUE")]
    pub queue: Option<usize>,
    /// Per-request deadline in milliseconds; past it the request gets 503 and its queued jobs are
    /// dropped [default: 30000].
    #[arg(long, env = "SPLINETRACK_DEADLINE_MS")]
    pub deadline_ms: Option<u64>,
    /// Entries of each result cache (cells, scenarios); 0 turns caching off [default: 4096].
    #[arg(long, env = "SPLINETRACK_CACHE_ENTRIES")]
    pub cache_entries: Option<usize>,
    /// Largest request body, in bytes or with a suffix (`512KiB`, `8MiB`) [default: 8MiB].
    #[arg(long, env = "SPLINETRACK_BODY_LIMIT", value_parser = parse_size)]
    pub body_limit: Option<usize>,
    /// Log format [default: text]. The level is set with `RUST_LOG` (default `info`).
    #[arg(long, env = "SPLINETRACK_LOG_FORMAT", value_enum)]
    pub log_format: Option<LogFormat>,
    /// After SIGINT/SIGTERM, how long in-flight requests may take to finish, in milliseconds
    /// [default: 10000].
    #[arg(long, env = "SPLINETRACK_GRACE_MS")]
    pub grace_ms: Option<u64>,
    /// After SIGINT/SIGTERM, how long to keep accepting requests while `/readyz` already says not
    /// ready, so that load balancers stop sending, in milliseconds [default: 0].
    #[arg(long, env = "SPLINETRACK_DRAIN_MS")]
    pub drain_ms: Option<u64>,
    /// Clarabel's time limit for one solve, in milliseconds [default: 10000].
    #[arg(long, env = "SPLINETRACK_SOLVER_TIME_LIMIT_MS")]
    pub solver_time_limit_ms: Option<u64>,
    /// Clarabel's iteration limit for one solve [default: 200].
    #[arg(long, env = "SPLINETRACK_SOLVER_MAX_ITER")]
    pub solver_max_iter: Option<u32>,
    /// A JSON file with any of the keys above (snake_case) and `limits` (the core's size limits).
    #[arg(long, env = "SPLINETRACK_CONFIG")]
    pub config: Option<PathBuf>,
}

/// The configuration file: the same settings as the flags, plus the document size limits.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    pub addr: Option<SocketAddr>,
    pub workers: Option<usize>,
    pub queue: Option<usize>,
    pub deadline_ms: Option<u64>,
    pub cache_entries: Option<usize>,
    pub body_limit: Option<SizeValue>,
    pub log_format: Option<LogFormat>,
    pub grace_ms: Option<u64>,
    pub drain_ms: Option<u64>,
    pub solver_time_limit_ms: Option<u64>,
    pub solver_max_iter: Option<u32>,
    /// Any subset of [`Limits`]' fields; the rest keep their defaults.
    pub limits: Option<serde_json::Map<String, serde_json::Value>>,
}

/// A size in a file: a number of bytes or a string with a suffix.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum SizeValue {
    Bytes(usize),
    Text(String),
}

/// The resolved configuration. Invariants: `workers ≥ 1`, `deadline > 0`, `body_limit > 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeConfig {
    pub addr: SocketAddr,
    pub workers: usize,
    pub queue: usize,
    pub deadline: Duration,
    pub cache_entries: usize,
    pub body_limit: usize,
    pub log_format: LogFormat,
    pub grace: Duration,
    pub drain: Duration,
    pub solver: SolverLimits,
    pub limits: Limits,
}

pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";
pub const DEFAULT_QUEUE: usize = 1024;
pub const DEFAULT_DEADLINE_MS: u64 = 30_000;
pub const DEFAULT_CACHE_ENTRIES: usize = 4096;
pub const DEFAULT_BODY_LIMIT: usize = 8 * 1024 * 1024;
pub const DEFAULT_GRACE_MS: u64 = 10_000;

impl Default for ServeConfig {
    fn default() -> Self {
        ServeConfig {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            workers: cores(),
            queue: DEFAULT_QUEUE,
            deadline: Duration::from_millis(DEFAULT_DEADLINE_MS),
            cache_entries: DEFAULT_CACHE_ENTRIES,
            body_limit: DEFAULT_BODY_LIMIT,
            log_format: LogFormat::Text,
            grace: Duration::from_millis(DEFAULT_GRACE_MS),
            drain: Duration::ZERO,
            solver: SolverLimits::default(),
            limits: Limits::default(),
        }
    }
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Why the configuration cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read the configuration file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the configuration file {path} is not valid: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{0}")]
    Invalid(String),
}

impl ServeArgs {
    /// Flags and environment over the configuration file (if any) over defaults.
    pub fn resolve(&self) -> Result<ServeConfig, ConfigError> {
        let file = match &self.config {
            Some(path) => read_file(path)?,
            None => ConfigFile::default(),
        };
        let d = ServeConfig::default();
        let body_limit = match (self.body_limit, &file.body_limit) {
            (Some(b), _) => b,
            (None, Some(SizeValue::Bytes(b))) => *b,
            (None, Some(SizeValue::Text(t))) => parse_size(t).map_err(ConfigError::Invalid)?,
            (None, None) => d.body_limit,
        };
        let limits = match &file.limits {
            Some(overrides) => merge_limits(overrides)?,
            None => d.limits,
        };
        let cfg = ServeConfig {
            addr: self.addr.or(file.addr).unwrap_or(d.addr),
            workers: self.workers.or(file.workers).unwrap_or(d.workers),
            queue: self.queue.or(file.queue).unwrap_or(d.queue),
            deadline: Duration::from_millis(
                self.deadline_ms
                    .or(file.deadline_ms)
                    .unwrap_or(DEFAULT_DEADLINE_MS),
            ),
            cache_entries: self
                .cache_entries
                .or(file.cache_entries)
                .unwrap_or(d.cache_entries),
            body_limit,
            log_format: self.log_format.or(file.log_format).unwrap_or(d.log_format),
            grace: Duration::from_millis(
                self.grace_ms.or(file.grace_ms).unwrap_or(DEFAULT_GRACE_MS),
            ),
            drain: Duration::from_millis(self.drain_ms.or(file.drain_ms).unwrap_or(0)),
            solver: SolverLimits {
                max_iter: self
                    .solver_max_iter
                    .or(file.solver_max_iter)
                    .unwrap_or(d.solver.max_iter),
                time_limit_s: self
                    .solver_time_limit_ms
                    .or(file.solver_time_limit_ms)
                    .map_or(d.solver.time_limit_s, |ms| ms as f64 / 1e3),
            },
            limits,
        };
        cfg.check()?;
        Ok(cfg)
    }
}

impl ServeConfig {
    fn check(&self) -> Result<(), ConfigError> {
        let bad = |m: &str| Err(ConfigError::Invalid(m.to_string()));
        if self.workers == 0 {
            return bad("workers must be at least 1");
        }
        if self.deadline.is_zero() {
            return bad("deadline_ms must be positive");
        }
        if self.body_limit == 0 {
            return bad("body_limit must be positive");
        }
        if self.solver.max_iter == 0 || self.solver.time_limit_s <= 0.0 {
            return bad("the solver's time and iteration limits must be positive");
        }
        Ok(())
    }

    /// The service's part of the configuration.
    pub fn service(&self) -> ServiceConfig {
        ServiceConfig {
            workers: self.workers,
            queue: self.queue,
            cache_entries: self.cache_entries,
            synthesis: SynthesisSettings {
                solver: self.solver,
                diagnose: true,
                threads: 1,
            },
        }
    }
}

fn read_file(path: &PathBuf) -> Result<ConfigFile, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.clone(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| ConfigError::Parse {
        path: path.clone(),
        message: e.to_string(),
    })
}

/// The default limits with the given fields replaced; an unknown field is an error.
fn merge_limits(
    overrides: &serde_json::Map<String, serde_json::Value>,
) -> Result<Limits, ConfigError> {
    let mut base = match serde_json::to_value(Limits::default()) {
        Ok(serde_json::Value::Object(m)) => m,
        _ => {
            return Err(ConfigError::Invalid(
                "the default limits do not serialize".into(),
            ))
        }
    };
    for (k, v) in overrides {
        if !base.contains_key(k) {
            let known: Vec<&String> = base.keys().collect();
            return Err(ConfigError::Invalid(format!(
                "unknown limit `{k}` (known: {known:?})"
            )));
        }
        base.insert(k.clone(), v.clone());
    }
    serde_json::from_value(serde_json::Value::Object(base))
        .map_err(|e| ConfigError::Invalid(format!("limits: {e}")))
}

/// `"8388608"`, `"512KiB"`, `"8MiB"`, `"1GiB"` (also `KB`/`MB`/`GB` as powers of 1000).
pub fn parse_size(s: &str) -> Result<usize, String> {
    let t = s.trim();
    let split = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let n: usize = num
        .parse()
        .map_err(|_| format!("`{s}` is not a size (e.g. 8388608, 512KiB, 8MiB)"))?;
    let mult: usize = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "kib" => 1 << 10,
        "mib" => 1 << 20,
        "gib" => 1 << 30,
        "kb" => 1_000,
        "mb" => 1_000_000,
        "gb" => 1_000_000_000,
        _ => return Err(format!("`{s}`: unknown unit `{unit}` (use KiB, MiB, GiB)")),
    };
    n.checked_mul(mult)
        .ok_or_else(|| format!("`{s}` is too large"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_and_without_units() {
        assert_eq!(parse_size("8MiB"), Ok(8 << 20));
        assert_eq!(parse_size("512 KiB"), Ok(512 << 10));
        assert_eq!(parse_size("1000"), Ok(1000));
        assert!(parse_size("8 parsecs").is_err());
        assert!(parse_size("MiB").is_err());
    }

    #[test]
    fn flags_beat_the_file_which_beats_defaults() {
        let dir = std::env::temp_dir().join(format!("splinetrack-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("serve.json");
        std::fs::write(
            &path,
            r#"{"queue": 7, "workers": 3, "body_limit": "1MiB", "limits": {"max_cells": 50}}"#,
        )
        .unwrap();
        let args = ServeArgs {
            workers: Some(2),
            config: Some(path.clone()),
            ..ServeArgs::default()
        };
        let c = args.resolve().unwrap();
        assert_eq!((c.workers, c.queue, c.body_limit), (2, 7, 1 << 20));
        assert_eq!(c.limits.max_cells, 50);
        assert_eq!(c.limits.max_degree, Limits::default().max_degree);
        assert_eq!(c.deadline, Duration::from_millis(DEFAULT_DEADLINE_MS));
        std::fs::write(&path, r#"{"limits": {"max_cels": 50}}"#).unwrap();
        assert!(args.resolve().is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
