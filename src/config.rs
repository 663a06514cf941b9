//! Configuration of `splinetrack serve`: command-line flags, each also an environment variable, over
//! an optional JSON configuration file, over defaults. Precedence: flag, then environment, then file,
//! then default.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use serde::Deserialize;

use crate::service::store::{
    StoreSettings, DEFAULT_STORE_COOLDOWN_MS, DEFAULT_STORE_LOCK_WAIT_MS, DEFAULT_STORE_TIMEOUT_MS,
    DEFAULT_STORE_TTL_S,
};
use crate::service::ServiceConfig;
use splinetrack_core::conic::SolverLimits;
use splinetrack_core::geometry::DecomposeSettings;
use splinetrack_core::synthesis::SynthesisSettings;
use splinetrack_core::Limits;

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

/// The settings of `splinetrack serve`, one struct for both sources: each field is a flag (also an
/// environment variable) and a key of the optional JSON configuration file. Every one is optional
/// so that the file can fill what neither a flag nor the environment gives; [`ServeArgs::resolve`]
/// applies defaults.
#[derive(Debug, Clone, Default, clap::Args, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServeArgs {
    /// Address to listen on [default: 127.0.0.1:8080; 0.0.0.0:8080 in the container].
    #[arg(long, env = "SPLINETRACK_ADDR")]
    pub addr: Option<SocketAddr>,
    /// CPU worker threads for solves, rollouts and pictures [default: the number of cores].
    #[arg(long, env = "SPLINETRACK_WORKERS")]
    pub workers: Option<usize>,
    /// Threads that run only cheap jobs (solves of a few cells, trajectories, controller bundles)
    /// besides the workers, so that cheap requests never wait behind plans, fleets, maps, rollouts
    /// and pictures; 0 lets heavy work hold every thread [default: 1].
    #[arg(long, env = "SPLINETRACK_RESERVE_WORKERS")]
    pub reserve_workers: Option<usize>,
    /// Pending jobs (one per cell to solve) the queue holds before requests are refused with 503
    /// [default: 1024].
    #[arg(long, env = "SPLINETRACK_QUEUE")]
    pub queue: Option<usize>,
    /// Per-request deadline in milliseconds; past it the request gets 503 and its queued jobs are
    /// dropped [default: 30000].
    #[arg(long, env = "SPLINETRACK_DEADLINE_MS")]
    pub deadline_ms: Option<u64>,
    /// Entries of each result cache (cells, scenarios, plans); 0 turns caching off [default: 4096].
    #[arg(long, env = "SPLINETRACK_CACHE_ENTRIES")]
    pub cache_entries: Option<usize>,
    /// Largest request body, in bytes or with a suffix (`512KiB`, `8MiB`) [default: 8MiB]. In the
    /// file, a number of bytes or such a string.
    #[arg(long, env = "SPLINETRACK_BODY_LIMIT", value_parser = parse_size)]
    #[serde(default, deserialize_with = "size")]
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
    /// How long a client has to send a request's head (request line and headers), in
    /// milliseconds: on a new connection from when it is accepted, on a kept-alive one from the
    /// request's first byte; past it the connection is closed (with a 408 when part of a head
    /// came) [default: 10000].
    #[arg(long, env = "SPLINETRACK_HEADER_TIMEOUT_MS")]
    pub header_timeout_ms: Option<u64>,
    /// How long a client has to send a whole request body once the handler reads it, in
    /// milliseconds; past it the request gets 408 `request_timeout` and the connection is closed
    /// [default: 30000].
    #[arg(long, env = "SPLINETRACK_BODY_TIMEOUT_MS")]
    pub body_timeout_ms: Option<u64>,
    /// How long a kept-alive connection may wait for its next request, in milliseconds
    /// [default: 75000].
    #[arg(long, env = "SPLINETRACK_IDLE_TIMEOUT_MS")]
    pub idle_timeout_ms: Option<u64>,
    /// How long a response write may wait for a client that does not read, in milliseconds:
    /// past it, with no byte written meanwhile, the connection is dropped [default: 30000].
    #[arg(long, env = "SPLINETRACK_WRITE_TIMEOUT_MS")]
    pub write_timeout_ms: Option<u64>,
    /// Open connections served at once; at the cap the longest-waiting connection without a
    /// request in flight is closed for a new one. Lowered to fit the process's descriptor limit
    /// [default: 1024].
    #[arg(long, env = "SPLINETRACK_MAX_CONNECTIONS")]
    pub max_connections: Option<usize>,
    /// Connections accepted beyond `max_connections`, when every connection has a request in
    /// flight, for `/healthz` and `/readyz` only (anything else gets 503 `overloaded`)
    /// [default: 8].
    #[arg(long, env = "SPLINETRACK_RESERVE_CONNECTIONS")]
    pub reserve_connections: Option<usize>,
    /// Request-body bytes held in memory at once, across all connections, with a suffix like
    /// `--body-limit` [default: 256MiB]; at least the body limit.
    #[arg(long, env = "SPLINETRACK_BODY_BUDGET", value_parser = parse_size)]
    #[serde(default, deserialize_with = "size")]
    pub body_budget: Option<usize>,
    /// Longest request target (path and query); longer gets 414 `uri_too_long` [default: 8KiB].
    #[arg(long, env = "SPLINETRACK_URI_LIMIT", value_parser = parse_size)]
    #[serde(default, deserialize_with = "size")]
    pub uri_limit: Option<usize>,
    /// Largest request head (request line and headers); larger gets 431 `headers_too_large`
    /// [default: 32KiB].
    #[arg(long, env = "SPLINETRACK_HEADER_LIMIT", value_parser = parse_size)]
    #[serde(default, deserialize_with = "size")]
    pub header_limit: Option<usize>,
    /// Clarabel's time limit for one solve, in milliseconds [default: 10000].
    #[arg(long, env = "SPLINETRACK_SOLVER_TIME_LIMIT_MS")]
    pub solver_time_limit_ms: Option<u64>,
    /// Clarabel's iteration limit for one solve [default: 200].
    #[arg(long, env = "SPLINETRACK_SOLVER_MAX_ITER")]
    pub solver_max_iter: Option<u32>,
    /// Largest response body, in bytes or with a suffix [default: 16MiB]; larger answers are
    /// refused with 413 `too_large` (a rollout before it runs, from its estimated size).
    #[arg(long, env = "SPLINETRACK_MAX_RESPONSE", value_parser = parse_size)]
    #[serde(default, deserialize_with = "size")]
    pub max_response: Option<usize>,
    /// The store shared by the replicas of one deployment: `redis://host:port/db` or
    /// `rediss://…` (TLS), a password in the URL (`redis://:password@host`) or in
    /// `--store-password`. Without it, each replica keeps its results to itself (in memory).
    #[arg(long, env = "SPLINETRACK_STORE_URL")]
    pub store_url: Option<String>,
    /// The shared store's password, when it is not in the URL.
    #[arg(long, env = "SPLINETRACK_STORE_PASSWORD", hide_env_values = true)]
    pub store_password: Option<Secret>,
    /// The key that seals every value in the shared store (HMAC-SHA-256), the same on every
    /// replica: values written without it are refused. Without it, values are sealed with a
    /// plain hash and verified by their content only.
    #[arg(long, env = "SPLINETRACK_STORE_SECRET", hide_env_values = true)]
    pub store_secret: Option<Secret>,
    /// How long a value lives in the shared store, in seconds [default: 86400].
    #[arg(long, env = "SPLINETRACK_STORE_TTL_S")]
    pub store_ttl_s: Option<u64>,
    /// The longest a shared store call may take, in milliseconds [default: 50].
    #[arg(long, env = "SPLINETRACK_STORE_TIMEOUT_MS")]
    pub store_timeout_ms: Option<u64>,
    /// After the store failed three calls in a row, how long it is left alone before one call
    /// probes it, in milliseconds [default: 1000].
    #[arg(long, env = "SPLINETRACK_STORE_COOLDOWN_MS")]
    pub store_cooldown_ms: Option<u64>,
    /// How long a replica waits for another one that is solving the same cell, in milliseconds,
    /// before it solves the cell itself [default: 2000].
    #[arg(long, env = "SPLINETRACK_STORE_LOCK_WAIT_MS")]
    pub store_lock_wait_ms: Option<u64>,
    /// A JSON file with any of the keys above (snake_case) and `limits` (the core's size limits).
    #[arg(long, env = "SPLINETRACK_CONFIG")]
    #[serde(skip)]
    pub config: Option<PathBuf>,
    /// The core's size limits, any subset (file only).
    #[arg(skip)]
    pub limits: Option<Box<LimitOverrides>>,
}

/// A password or key: never shown by `Debug` (configurations are logged).
#[derive(Clone, PartialEq, Eq, Deserialize)]
#[serde(transparent)]
pub struct Secret(pub String);

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("\"***\"")
    }
}

impl std::str::FromStr for Secret {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(Secret(s.to_string()))
    }
}

/// The shared store of `serve --store-url`.
#[derive(Debug, Clone, PartialEq)]
pub struct StoreConfig {
    pub url: String,
    pub password: Option<Secret>,
    pub settings: StoreSettings,
}

/// Any subset of the core's [`Limits`]; the rest keep their defaults. An unknown name is an error.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitOverrides {
    pub max_cells: Option<usize>,
    pub max_walls_per_cell: Option<usize>,
    pub max_degree: Option<usize>,
    pub max_dimension: Option<usize>,
    pub max_inputs: Option<usize>,
    pub max_vertex_subsets: Option<u64>,
    pub max_agents: Option<usize>,
    pub max_steps_per_agent: Option<u64>,
    pub max_path_samples: Option<u64>,
    pub max_map_vertices: Option<usize>,
    pub max_map_holes: Option<usize>,
    pub max_map_polygons: Option<usize>,
    pub max_agent_steps: Option<u64>,
    pub max_trajectory_samples: Option<u64>,
    pub max_fleet_robots: Option<usize>,
    pub max_grid_cells: Option<usize>,
    pub max_grid_image_bytes: Option<usize>,
    /// The decomposition's work budget ([`DecomposeSettings::max_wall_tests`]).
    pub max_wall_tests: Option<u64>,
    /// The decomposition's memory budget ([`DecomposeSettings::max_overlaps`]).
    pub max_overlaps: Option<usize>,
}

impl LimitOverrides {
    /// `base` with every given field replaced.
    pub fn apply(&self, base: Limits) -> Limits {
        Limits {
            max_cells: self.max_cells.unwrap_or(base.max_cells),
            max_walls_per_cell: self.max_walls_per_cell.unwrap_or(base.max_walls_per_cell),
            max_degree: self.max_degree.unwrap_or(base.max_degree),
            max_dimension: self.max_dimension.unwrap_or(base.max_dimension),
            max_inputs: self.max_inputs.unwrap_or(base.max_inputs),
            max_vertex_subsets: self.max_vertex_subsets.unwrap_or(base.max_vertex_subsets),
            max_agents: self.max_agents.unwrap_or(base.max_agents),
            max_steps_per_agent: self.max_steps_per_agent.unwrap_or(base.max_steps_per_agent),
            max_path_samples: self.max_path_samples.unwrap_or(base.max_path_samples),
            max_map_vertices: self.max_map_vertices.unwrap_or(base.max_map_vertices),
            max_map_holes: self.max_map_holes.unwrap_or(base.max_map_holes),
            max_map_polygons: self.max_map_polygons.unwrap_or(base.max_map_polygons),
            max_agent_steps: self.max_agent_steps.unwrap_or(base.max_agent_steps),
            max_trajectory_samples: self
                .max_trajectory_samples
                .unwrap_or(base.max_trajectory_samples),
            max_fleet_robots: self.max_fleet_robots.unwrap_or(base.max_fleet_robots),
            max_grid_cells: self.max_grid_cells.unwrap_or(base.max_grid_cells),
            max_grid_image_bytes: self
                .max_grid_image_bytes
                .unwrap_or(base.max_grid_image_bytes),
        }
    }

    /// `base` with the decomposition's budgets replaced where given.
    pub fn apply_decompose(&self, base: DecomposeSettings) -> DecomposeSettings {
        DecomposeSettings {
            max_wall_tests: self.max_wall_tests.unwrap_or(base.max_wall_tests),
            max_overlaps: self.max_overlaps.unwrap_or(base.max_overlaps),
            ..base
        }
    }
}

/// A size in the file: a number of bytes or a string with a suffix.
fn size<'de, D: serde::Deserializer<'de>>(de: D) -> Result<Option<usize>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum SizeValue {
        Bytes(usize),
        Text(String),
    }
    match Option::<SizeValue>::deserialize(de)? {
        None => Ok(None),
        Some(SizeValue::Bytes(b)) => Ok(Some(b)),
        Some(SizeValue::Text(t)) => parse_size(&t).map(Some).map_err(serde::de::Error::custom),
    }
}

/// The resolved configuration. Invariants: `workers ≥ 1`, `deadline > 0`, `body_limit > 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeConfig {
    pub addr: SocketAddr,
    pub workers: usize,
    pub reserve_workers: usize,
    pub queue: usize,
    pub deadline: Duration,
    pub cache_entries: usize,
    pub body_limit: usize,
    pub log_format: LogFormat,
    pub grace: Duration,
    pub drain: Duration,
    pub connections: ConnectionLimits,
    pub solver: SolverLimits,
    pub limits: Limits,
    /// The decomposition's settings, with the work and memory budgets of the `limits` key.
    pub decompose: DecomposeSettings,
    pub max_response: usize,
    /// The store shared with other replicas (`None`: this process keeps its results alone).
    pub store: Option<StoreConfig>,
}

pub const DEFAULT_MAX_RESPONSE: usize = 16 * 1024 * 1024;
/// The limits of connections and of reading requests (docs/api.md, "Limits and timeouts").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConnectionLimits {
    pub header_timeout: Duration,
    pub body_timeout: Duration,
    pub idle_timeout: Duration,
    pub write_timeout: Duration,
    pub max_connections: usize,
    pub reserve_connections: usize,
    pub body_budget: usize,
    pub uri_limit: usize,
    pub header_limit: usize,
}

pub const DEFAULT_HEADER_TIMEOUT_MS: u64 = 10_000;
pub const DEFAULT_BODY_TIMEOUT_MS: u64 = 30_000;
pub const DEFAULT_IDLE_TIMEOUT_MS: u64 = 75_000;
pub const DEFAULT_WRITE_TIMEOUT_MS: u64 = 30_000;
pub const DEFAULT_MAX_CONNECTIONS: usize = 1024;
pub const DEFAULT_RESERVE_CONNECTIONS: usize = 8;
pub const DEFAULT_BODY_BUDGET: usize = 256 * 1024 * 1024;
pub const DEFAULT_URI_LIMIT: usize = 8 * 1024;
pub const DEFAULT_HEADER_LIMIT: usize = 32 * 1024;

impl Default for ConnectionLimits {
    fn default() -> Self {
        ConnectionLimits {
            header_timeout: Duration::from_millis(DEFAULT_HEADER_TIMEOUT_MS),
            body_timeout: Duration::from_millis(DEFAULT_BODY_TIMEOUT_MS),
            idle_timeout: Duration::from_millis(DEFAULT_IDLE_TIMEOUT_MS),
            write_timeout: Duration::from_millis(DEFAULT_WRITE_TIMEOUT_MS),
            max_connections: DEFAULT_MAX_CONNECTIONS,
            reserve_connections: DEFAULT_RESERVE_CONNECTIONS,
            body_budget: DEFAULT_BODY_BUDGET,
            uri_limit: DEFAULT_URI_LIMIT,
            header_limit: DEFAULT_HEADER_LIMIT,
        }
    }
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
            reserve_workers: 1,
            queue: DEFAULT_QUEUE,
            deadline: Duration::from_millis(DEFAULT_DEADLINE_MS),
            cache_entries: DEFAULT_CACHE_ENTRIES,
            body_limit: DEFAULT_BODY_LIMIT,
            log_format: LogFormat::Text,
            grace: Duration::from_millis(DEFAULT_GRACE_MS),
            drain: Duration::ZERO,
            connections: ConnectionLimits::default(),
            solver: SolverLimits::default(),
            limits: Limits::default(),
            decompose: DecomposeSettings::default(),
            max_response: DEFAULT_MAX_RESPONSE,
            store: None,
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
            None => ServeArgs::default(),
        };
        let d = ServeConfig::default();
        let cfg = ServeConfig {
            addr: self.addr.or(file.addr).unwrap_or(d.addr),
            workers: self.workers.or(file.workers).unwrap_or(d.workers),
            reserve_workers: self
                .reserve_workers
                .or(file.reserve_workers)
                .unwrap_or(d.reserve_workers),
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
            body_limit: self.body_limit.or(file.body_limit).unwrap_or(d.body_limit),
            log_format: self.log_format.or(file.log_format).unwrap_or(d.log_format),
            grace: Duration::from_millis(
                self.grace_ms.or(file.grace_ms).unwrap_or(DEFAULT_GRACE_MS),
            ),
            drain: Duration::from_millis(self.drain_ms.or(file.drain_ms).unwrap_or(0)),
            connections: self.connection_limits(&file, d.connections),
            solver: SolverLimits {
                max_iter: self
                    .solver_max_iter
                    .or(file.solver_max_iter)
                    .unwrap_or(d.solver.max_iter),
                time_limit_s: self
                    .solver_time_limit_ms
                    .or(file.solver_time_limit_ms)
                    .map_or(d.solver.time_limit_s, |ms| ms as f64 / 1e3),
                path: d.solver.path,
            },
            limits: self
                .limits
                .as_deref()
                .or(file.limits.as_deref())
                .map_or(d.limits, |o| o.apply(d.limits)),
            decompose: self
                .limits
                .as_deref()
                .or(file.limits.as_deref())
                .map_or(d.decompose, |o| o.apply_decompose(d.decompose)),
            max_response: self
                .max_response
                .or(file.max_response)
                .unwrap_or(d.max_response),
            store: self.store(&file),
        };
        cfg.check()?;
        Ok(cfg)
    }
}

impl ServeArgs {
    fn store(&self, file: &ServeArgs) -> Option<StoreConfig> {
        let url = self.store_url.clone().or(file.store_url.clone())?;
        let ms = |flag: Option<u64>, file: Option<u64>, d: u64| {
            Duration::from_millis(flag.or(file).unwrap_or(d))
        };
        Some(StoreConfig {
            url,
            password: self.store_password.clone().or(file.store_password.clone()),
            settings: StoreSettings {
                ttl: Duration::from_secs(
                    self.store_ttl_s
                        .or(file.store_ttl_s)
                        .unwrap_or(DEFAULT_STORE_TTL_S),
                ),
                timeout: ms(
                    self.store_timeout_ms,
                    file.store_timeout_ms,
                    DEFAULT_STORE_TIMEOUT_MS,
                ),
                cooldown: ms(
                    self.store_cooldown_ms,
                    file.store_cooldown_ms,
                    DEFAULT_STORE_COOLDOWN_MS,
                ),
                lock_wait: ms(
                    self.store_lock_wait_ms,
                    file.store_lock_wait_ms,
                    DEFAULT_STORE_LOCK_WAIT_MS,
                ),
                secret: self
                    .store_secret
                    .clone()
                    .or(file.store_secret.clone())
                    .filter(|s| !s.0.is_empty())
                    .map(|s| s.0.into_bytes()),
            },
        })
    }

    fn connection_limits(&self, file: &ServeArgs, d: ConnectionLimits) -> ConnectionLimits {
        let ms = |flag: Option<u64>, file: Option<u64>, d: Duration| {
            flag.or(file).map_or(d, Duration::from_millis)
        };
        ConnectionLimits {
            header_timeout: ms(
                self.header_timeout_ms,
                file.header_timeout_ms,
                d.header_timeout,
            ),
            body_timeout: ms(self.body_timeout_ms, file.body_timeout_ms, d.body_timeout),
            idle_timeout: ms(self.idle_timeout_ms, file.idle_timeout_ms, d.idle_timeout),
            write_timeout: ms(
                self.write_timeout_ms,
                file.write_timeout_ms,
                d.write_timeout,
            ),
            max_connections: self
                .max_connections
                .or(file.max_connections)
                .unwrap_or(d.max_connections),
            reserve_connections: self
                .reserve_connections
                .or(file.reserve_connections)
                .unwrap_or(d.reserve_connections),
            body_budget: self
                .body_budget
                .or(file.body_budget)
                .unwrap_or(d.body_budget),
            uri_limit: self.uri_limit.or(file.uri_limit).unwrap_or(d.uri_limit),
            header_limit: self
                .header_limit
                .or(file.header_limit)
                .unwrap_or(d.header_limit),
        }
    }
}

impl ServeConfig {
    fn check(&self) -> Result<(), ConfigError> {
        let bad = |m: &str| Err(ConfigError::Invalid(m.to_string()));
        if self.workers == 0 {
            return bad("workers must be at least 1");
        }
        if self.reserve_workers > 64 {
            return bad("reserve_workers must be at most 64");
        }
        if self.queue == 0 {
            return bad("queue must be at least 1: with no room, no request could ever be solved");
        }
        if self.max_response == 0 {
            return bad("max_response must be positive");
        }
        if self.deadline.is_zero() {
            return bad("deadline_ms must be positive");
        }
        if self.body_limit == 0 {
            return bad("body_limit must be positive");
        }
        // a body's reservation of the budget is one semaphore acquisition (at most u32::MAX)
        if self.body_limit > u32::MAX as usize {
            return bad("body_limit must be below 4GiB");
        }
        let c = &self.connections;
        if [
            c.header_timeout,
            c.body_timeout,
            c.idle_timeout,
            c.write_timeout,
        ]
        .iter()
        .any(Duration::is_zero)
        {
            return bad("header, body, idle and write timeouts must be positive");
        }
        if c.max_connections == 0 {
            return bad("max_connections must be at least 1");
        }
        if c.body_budget < self.body_limit {
            return bad("body_budget must be at least body_limit (a body of the limit must fit)");
        }
        if c.uri_limit == 0 || c.header_limit == 0 {
            return bad("uri_limit and header_limit must be positive");
        }
        if self.solver.max_iter == 0 || self.solver.time_limit_s <= 0.0 {
            return bad("the solver's time and iteration limits must be positive");
        }
        if let Some(store) = &self.store {
            let st = &store.settings;
            if st.ttl.is_zero() || st.timeout.is_zero() || st.cooldown.is_zero() {
                return bad("the store's ttl, timeout and cooldown must be positive");
            }
            if !(store.url.starts_with("redis://") || store.url.starts_with("rediss://")) {
                return bad("store_url must be a redis:// or rediss:// URL");
            }
        }
        Ok(())
    }

    /// The limits scenarios to solve are validated under: the configured ones, with at most
    /// `queue` cells (a scenario's cells are solved as one batch of jobs, which must fit in the
    /// queue: a larger one could never be admitted, and is refused as too large instead).
    pub fn scenario_limits(&self) -> Limits {
        Limits {
            max_cells: self.limits.max_cells.min(self.queue.max(1)),
            ..self.limits
        }
    }

    /// The service's part of the configuration.
    pub fn service(&self) -> ServiceConfig {
        ServiceConfig {
            workers: self.workers,
            reserve: self.reserve_workers,
            queue: self.queue,
            cache_entries: self.cache_entries,
            synthesis: SynthesisSettings {
                solver: self.solver,
                diagnose: true,
                threads: 1,
            },
            limits: self.limits,
        }
    }
}

fn read_file(path: &PathBuf) -> Result<ServeArgs, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.clone(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| ConfigError::Parse {
        path: path.clone(),
        message: e.to_string(),
    })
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
        std::fs::write(&path, r#"{"wrokers": 2}"#).unwrap();
        assert!(args.resolve().is_err());
        std::fs::write(&path, r#"{"body_limit": 4096}"#).unwrap();
        assert_eq!(args.resolve().unwrap().body_limit, 4096);
        // the connection limits: file keys (sizes with units too), defaults for the rest
        std::fs::write(
            &path,
            r#"{"write_timeout_ms": 500, "body_budget": "16MiB", "uri_limit": 2048,
                "max_connections": 10}"#,
        )
        .unwrap();
        let args = ServeArgs {
            max_connections: Some(20),
            ..args
        };
        let c = args.resolve().unwrap().connections;
        assert_eq!(c.write_timeout, Duration::from_millis(500));
        assert_eq!((c.body_budget, c.uri_limit), (16 << 20, 2048));
        assert_eq!(c.max_connections, 20);
        assert_eq!(c.header_limit, DEFAULT_HEADER_LIMIT);
        assert_eq!(
            c.idle_timeout,
            Duration::from_millis(DEFAULT_IDLE_TIMEOUT_MS)
        );
        // a budget smaller than one body of the limit could never admit it
        std::fs::write(&path, r#"{"body_budget": "1MiB", "body_limit": "2MiB"}"#).unwrap();
        assert!(args.resolve().is_err());
        std::fs::write(&path, r#"{"header_timeout_ms": 0}"#).unwrap();
        assert!(args.resolve().is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
