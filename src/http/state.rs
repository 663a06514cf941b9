//! What every handler shares.

use splinetrack_core::geometry::DecomposeSettings;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use super::budget::BodyBudget;
use super::memo::BodyMemo;
use super::metrics::HttpMetrics;
use crate::service::metrics::Registry;
use crate::service::Service;
use splinetrack_core::Limits;

/// The part of the configuration handlers read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HttpSettings {
    /// The configured limits (plans are made under them: their cells are solved inside the
    /// plan's own job).
    pub limits: Limits,
    /// The limits a scenario to solve is validated under: `limits` with at most `--queue` cells,
    /// since its cells are queued as one batch of jobs.
    pub scenario_limits: Limits,
    pub decompose: DecomposeSettings,
    pub deadline: Duration,
    pub body_limit: usize,
    /// Largest response body (bytes).
    pub max_response: usize,
    /// How long a request body may take to arrive once it is read.
    pub body_timeout: Duration,
}

/// Shared by every handler; cloning is cheap (handles and `Arc`s).
#[derive(Clone)]
pub struct AppState {
    pub service: Service,
    pub settings: Arc<HttpSettings>,
    pub readiness: Readiness,
    pub metrics: Arc<HttpMetrics>,
    /// Every series of `/metrics`, registered once at startup.
    pub registry: Arc<Registry>,
    pub memo: Arc<BodyMemo>,
    /// The request-body bytes all connections may hold at once.
    pub budget: Arc<BodyBudget>,
}

/// Whether `/readyz` says ready: true from start until shutdown begins.
#[derive(Debug, Clone)]
pub struct Readiness(Arc<AtomicBool>);

impl Readiness {
    pub fn new() -> Self {
        Readiness(Arc::new(AtomicBool::new(true)))
    }

    pub fn is_ready(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }

    /// From now on `/readyz` answers 503 `draining`.
    pub fn set_draining(&self) {
        self.0.store(false, Ordering::Release);
    }
}

impl Default for Readiness {
    fn default() -> Self {
        Self::new()
    }
}
