//! The service layer between HTTP and the core: a pool of CPU workers, the result caches, the
//! optional store shared with other replicas ([`store`]) and the single flight of identical cell
//! solves. It knows nothing of HTTP (no axum here); tokio appears
//! only for waiting (channels and deadlines), never for computing.
//!
//! Invariants:
//! - every solve and every rollout or picture runs on a [`pool::Pool`] worker thread;
//! - at most one solve per cell key is queued or running at any time (module `flight`);
//! - a cell result enters the cache only when it is deterministic (certified or infeasible; a
//!   numerical failure may be the time limit of a busy machine and is solved again next time);
//! - nothing read from the shared store is used before it is verified (module [`store::records`]).

pub mod cache;
mod flight;
pub mod metrics;
pub mod pool;
mod stats;
pub mod store;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use splinetrack_core::cancel::Cancel;
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::CellStatus;
use splinetrack_core::synthesis::{
    solve_cell, CellProblem, CellSolution, ScenarioSolution, SynthesisSettings,
};
use splinetrack_core::Limits;
use splinetrack_documents::{CellDoc, ScenarioDoc, SolveReport};

use cache::ClockCache;
use flight::Flights;
pub use flight::WorkerCells;
use pool::{Job, Lane, Pool, PoolSize};
use stats::CacheName;
pub use stats::ServiceStats;
use store::{records, Kind, SharedStore, StoreError, StoreState};

/// What solves one cell. The real one is [`Clarabel`]; tests substitute slow or failing ones.
pub trait CellSolver: Send + Sync + 'static {
    fn solve(&self, problem: &CellProblem, settings: &SynthesisSettings) -> CellSolution;
}

/// The synthesis of method §3 through Clarabel.
#[derive(Debug, Clone, Copy, Default)]
pub struct Clarabel;

impl CellSolver for Clarabel {
    fn solve(&self, problem: &CellProblem, settings: &SynthesisSettings) -> CellSolution {
        solve_cell(problem, settings)
    }
}

impl<F> CellSolver for F
where
    F: Fn(&CellProblem, &SynthesisSettings) -> CellSolution + Send + Sync + 'static,
{
    fn solve(&self, problem: &CellProblem, settings: &SynthesisSettings) -> CellSolution {
        self(problem, settings)
    }
}

/// How the service is sized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServiceConfig {
    /// CPU worker threads (at least one): they run both lanes' jobs, cheap first.
    pub workers: usize,
    /// Threads that run only cheap jobs (see [`pool`]), so that cheap requests never wait behind
    /// heavy ones; 0 lets heavy work hold every thread.
    pub reserve: usize,
    /// Pending jobs each lane's queue holds; a request whose jobs do not all fit is refused.
    pub queue: usize,
    /// Entries of each cache (cells, scenarios); zero turns caching off.
    pub cache_entries: usize,
    /// Per-solve settings; `threads` is ignored (one cell is one job).
    pub synthesis: SynthesisSettings,
    /// The limits scenarios read back from the shared store are validated under (the server's).
    pub limits: Limits,
}

/// Why the service could not answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ServiceError {
    /// The lane's queue has no room for the request's jobs: try again after `retry_after`.
    #[error("the {} queue is full ({queued} of {capacity} jobs pending, {wanted} more asked)", .lane.name())]
    Overloaded {
        lane: Lane,
        queued: usize,
        capacity: usize,
        wanted: usize,
        retry_after: Duration,
    },
    /// The lane holds more work than the request's deadline leaves time for: its jobs would wait
    /// about `backlog` (the lane's jobs pending, at their mean run time, shared among its
    /// threads) and the deadline is `left` away. Nothing was queued; try again after
    /// `retry_after`.
    #[error(
        "the {} lane holds about {} ms of work for its threads, and this request's deadline is \
         {} ms away",
        .lane.name(),
        .backlog.as_millis(),
        .left.as_millis()
    )]
    Backlogged {
        lane: Lane,
        backlog: Duration,
        left: Duration,
        retry_after: Duration,
    },
    /// The request's deadline (`budget` after it arrived) passed; its queued jobs were dropped.
    #[error("the request's deadline of {} ms passed before its jobs finished", .budget.as_millis())]
    DeadlineExceeded { budget: Duration },
    /// A job panicked or was lost (the pool closed); logged where it happened.
    #[error("a job failed: {0}")]
    JobFailed(&'static str),
}

/// A scenario with its solution, as stored under the scenario's id.
#[derive(Debug)]
pub struct Stored {
    pub scenario: Arc<Scenario>,
    pub solution: ScenarioSolution,
    /// The report with every cell `cached: true`, serialized once on first use.
    cached_body: OnceLock<Arc<[u8]>>,
    /// Whether the shared store has the scenario's document (a write succeeded): until then each
    /// POST of it writes it again, so that one solved while the store was away is shared too.
    shared: Arc<AtomicBool>,
}

impl Stored {
    fn new(scenario: Arc<Scenario>, solution: ScenarioSolution) -> Stored {
        Stored {
            scenario,
            solution,
            cached_body: OnceLock::new(),
            shared: Arc::new(AtomicBool::new(false)),
        }
    }

    /// The report, each cell's `cached` flag from `cached[e]`.
    pub fn report(&self, cached: &[bool]) -> SolveReport {
        let mut r = SolveReport::from(&self.solution);
        for (c, &hit) in r.cells.iter_mut().zip(cached) {
            c.cached = Some(hit);
        }
        r
    }

    /// The JSON of the report with every cell cached, computed once and shared.
    pub fn cached_body(&self) -> Arc<[u8]> {
        self.cached_body
            .get_or_init(|| {
                let all = vec![true; self.solution.cells.len()];
                // A report holds only finite numbers, strings and lists: it always serializes.
                serde_json::to_vec(&self.report(&all))
                    .unwrap_or_default()
                    .into()
            })
            .clone()
    }

    /// True when no cell needs solving again (none is a numerical failure).
    fn is_final(&self) -> bool {
        self.solution
            .cells
            .iter()
            .all(|c| c.status != CellStatus::NumericalFailure)
    }
}

/// The largest plan answer the plan cache keeps (bytes): with `--cache-entries` 4096, at most
/// 256 MiB in all (the plan across the 20-pillar room answers in 15 KiB).
pub const PLAN_CACHE_MAX_BODY: usize = 64 * 1024;

/// A plan's answer as the plan cache keeps it.
#[derive(Debug)]
struct Planned {
    /// The id its scenario is stored under.
    scenario: String,
    body: Arc<[u8]>,
}

/// What [`Service::lookup`] found under an id.
#[derive(Debug, Clone)]
pub enum Lookup {
    Found(Arc<Stored>),
    /// Neither this replica nor the shared store holds it.
    Unknown,
    /// This replica does not hold it, and the shared store could not be asked.
    StoreUnavailable,
}

/// The answer to a solve: the stored result and which cells came from the cache.
#[derive(Debug, Clone)]
pub struct Solved {
    pub stored: Arc<Stored>,
    pub cached: Vec<bool>,
}

impl Solved {
    pub fn all_cached(&self) -> bool {
        self.cached.iter().all(|&c| c)
    }
}

/// Work below this estimate (see [`validation_cost`]) runs inline on the caller's thread.
pub const INLINE_COST: u64 = 20_000;

/// Work from this estimate (see [`validation_cost`]) on waits in the heavy lane.
pub const HEAVY_COST: u64 = 2_000_000;

/// The units of [`Cost`] one rollout agent-step counts for (an integration step runs in about
/// 40–90 ns, the units are about 10 ns): a rollout of under 250 000 agent-steps is cheap.
pub const AGENT_STEP_UNITS: u64 = 8;

/// A solve of at most this many cells not cached waits in the cheap lane; a larger one in the
/// heavy lane, so that a scenario of a thousand cells does not queue ahead of a two-cell one.
pub const CHEAP_CELLS: usize = 16;

/// How much work a request hands the service, as far as it is known before the work starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cost {
    /// An estimate in the units of [`validation_cost`]: below [`INLINE_COST`] the work runs inline
    /// on the caller's task, above it on a worker.
    Estimated(u64),
    /// Work on a worker whose size is estimated in the same units before it starts (a
    /// rollout's agent-steps times [`AGENT_STEP_UNITS`]): in the cheap lane below
    /// [`HEAVY_COST`], else in the heavy lane. It never runs inline.
    Sized(u64),
    /// Work whose size is bounded by the limits to a few milliseconds (a trajectory, a
    /// controller bundle): on a worker, in the cheap lane.
    Bounded,
    /// Work whose size is not estimated (a decomposition, a plan, a picture): on a worker, in
    /// the heavy lane.
    Unestimated,
}

impl Cost {
    fn runs_inline(self) -> bool {
        matches!(self, Cost::Estimated(units) if units < INLINE_COST)
    }

    /// A rollout of `agent_steps` (see [`RolloutSpec::agent_steps`]).
    ///
    /// [`RolloutSpec::agent_steps`]: splinetrack_core::rollout::RolloutSpec::agent_steps
    pub fn rollout(agent_steps: u64) -> Cost {
        Cost::Sized(agent_steps.saturating_mul(AGENT_STEP_UNITS))
    }

    /// The lane the work waits in when it runs on a worker.
    pub fn lane(self) -> Lane {
        match self {
            Cost::Estimated(units) | Cost::Sized(units) if units < HEAVY_COST => Lane::Cheap,
            Cost::Bounded => Lane::Cheap,
            Cost::Estimated(_) | Cost::Sized(_) | Cost::Unestimated => Lane::Heavy,
        }
    }
}

/// When a request must be answered: `at`, its arrival plus `budget`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Deadline {
    pub at: Instant,
    pub budget: Duration,
}

impl Deadline {
    /// The deadline of a request that arrived at `arrival` with `budget` to be answered in.
    pub fn after(arrival: Instant, budget: Duration) -> Deadline {
        Deadline {
            at: arrival + budget,
            budget,
        }
    }

    fn exceeded(self) -> ServiceError {
        ServiceError::DeadlineExceeded {
            budget: self.budget,
        }
    }
}

pub(crate) struct Inner {
    pool: Pool,
    cells: ClockCache<Arc<CellSolution>>,
    scenarios: ClockCache<Arc<Stored>>,
    /// Plan answers by plan key.
    plans: ClockCache<Arc<Planned>>,
    flights: Mutex<Flights>,
    solver: Arc<dyn CellSolver>,
    settings: SynthesisSettings,
    stats: ServiceStats,
    /// The store shared with other replicas, if any.
    shared: Option<Arc<SharedStore>>,
    limits: Limits,
}

/// A cheap handle (an `Arc`) to the shared service.
#[derive(Clone)]
pub struct Service {
    inner: Arc<Inner>,
}

impl Service {
    /// The service with `solver`, sharing results through `shared` when given.
    pub fn new(
        config: ServiceConfig,
        solver: Arc<dyn CellSolver>,
        shared: Option<Arc<SharedStore>>,
    ) -> std::io::Result<Service> {
        let mut settings = config.synthesis;
        settings.threads = 1;
        let pool = Pool::new(PoolSize {
            workers: config.workers,
            reserve: config.reserve,
            cheap_capacity: config.queue,
            heavy_capacity: config.queue,
        })?;
        let stats = ServiceStats::new(pool.panics().clone());
        let entries = config.cache_entries;
        Ok(Service {
            inner: Arc::new(Inner {
                cells: ClockCache::counted(entries, stats.caches.of(CacheName::Cell)),
                scenarios: ClockCache::counted(entries, stats.caches.of(CacheName::Scenario)),
                plans: ClockCache::counted(entries, stats.caches.of(CacheName::Plan)),
                pool,
                flights: Mutex::new(Flights::default()),
                solver,
                settings,
                stats,
                shared,
                limits: config.limits,
            }),
        })
    }

    /// Solves every cell of `scenario` that is not cached, joining identical solves in flight.
    /// Past `deadline` the request's queued jobs are dropped (solves others wait for go on).
    pub async fn solve(
        &self,
        scenario: Scenario,
        deadline: Deadline,
    ) -> Result<Solved, ServiceError> {
        let inner = &self.inner;
        let n = scenario.cells().len();
        if let Some(stored) = inner.scenarios.get(scenario.id()) {
            if stored.is_final() {
                self.share_again(&stored);
                return Ok(Solved {
                    stored,
                    cached: vec![true; n],
                });
            }
        }
        let scenario = Arc::new(scenario);
        let keys: Vec<String> = (0..n).map(|e| scenario.cell_key(e)).collect();
        let mut results: Vec<Option<Arc<CellSolution>>> = vec![None; n];
        let mut cached = vec![false; n];
        let mut missing: Vec<usize> = Vec::new();
        for (e, key) in keys.iter().enumerate() {
            match inner.cells.get(key) {
                Some(c) => {
                    results[e] = Some(c);
                    cached[e] = true;
                }
                None => missing.push(e),
            }
        }
        if !missing.is_empty() {
            missing = self
                .shared_cells(&scenario, &keys, missing, &mut results, &mut cached)
                .await;
        }
        if !missing.is_empty() {
            let lane = if missing.len() <= CHEAP_CELLS {
                Lane::Cheap
            } else {
                Lane::Heavy
            };
            let waits =
                flight::join_or_start(&self.inner, &scenario, &keys, &missing, lane, deadline)?;
            let gathered = tokio::time::timeout_at(deadline.at.into(), async move {
                let mut out = Vec::with_capacity(waits.len());
                for mut w in waits {
                    let r = w.wait().await;
                    out.push((w.cells.clone(), w.was_cached(), r));
                }
                out
            })
            .await;
            let Ok(gathered) = gathered else {
                inner.stats.deadline_exceeded.inc();
                return Err(deadline.exceeded());
            };
            for (cells, from_cache, r) in gathered {
                let sol = r?;
                for e in cells {
                    results[e] = Some(sol.clone());
                    cached[e] = from_cache;
                }
            }
        }
        let cells: Option<Vec<CellSolution>> = results
            .into_iter()
            .map(|c| c.map(|c| (*c).clone()))
            .collect();
        let cells = cells.ok_or(ServiceError::JobFailed("a cell result is missing"))?;
        let solution = ScenarioSolution {
            id: scenario.id().to_string(),
            cells,
        };
        let stored = Arc::new(Stored::new(scenario.clone(), solution));
        inner
            .scenarios
            .insert(scenario.id().to_string(), stored.clone());
        self.share_scenario(&stored);
        Ok(Solved { stored, cached })
    }

    /// The cells among `missing` that the shared store holds and that pass the check on this
    /// scenario's own cells go into `results` (marked cached, and kept in the cell cache); the rest
    /// are returned. A store that fails or is down gives nothing: every cell is then solved here.
    async fn shared_cells(
        &self,
        scenario: &Scenario,
        keys: &[String],
        missing: Vec<usize>,
        results: &mut [Option<Arc<CellSolution>>],
        cached: &mut [bool],
    ) -> Vec<usize> {
        let Some(shared) = &self.inner.shared else {
            return missing;
        };
        let asked: Vec<&str> = missing.iter().map(|&e| keys[e].as_str()).collect();
        let Ok(values) = shared.get_many(Kind::Cell, &asked).await else {
            return missing;
        };
        let mut still = Vec::new();
        for (&e, value) in missing.iter().zip(values) {
            let verified = value.and_then(|body| {
                let problem = CellProblem::from_scenario(scenario, e);
                records::decode_cell(&problem, &body)
                    .map_err(|why| shared.reject(Kind::Cell, why))
                    .ok()
            });
            match verified {
                Some(sol) => {
                    let sol = Arc::new(sol);
                    self.inner.cells.insert(keys[e].clone(), sol.clone());
                    results[e] = Some(sol);
                    cached[e] = true;
                }
                None => still.push(e),
            }
        }
        still
    }

    /// Writes the document of `stored`'s scenario to the shared store (in the background), so
    /// that every replica resolves its id.
    fn share_scenario(&self, stored: &Stored) {
        if let Some(shared) = &self.inner.shared {
            if let Some(body) = records::encode_scenario(&stored.scenario) {
                shared.put_later(
                    Kind::Scenario,
                    stored.scenario.id().to_string(),
                    body,
                    Some(stored.shared.clone()),
                );
            }
        }
    }

    /// The per-solve settings (solver limits, one thread) every cell synthesis of the service uses;
    /// work that synthesizes outside [`Service::solve`] (planning) takes them too.
    pub fn synthesis_settings(&self) -> SynthesisSettings {
        self.inner.settings
    }

    /// The cell solutions a job that synthesizes on its worker (a plan) takes: through the cell
    /// cache, the single flight of identical solves and the solve metrics. Call it on the async
    /// runtime, before the job is submitted.
    pub fn worker_cells(&self) -> WorkerCells {
        WorkerCells::new(self.inner.clone())
    }

    /// Stores a scenario solved elsewhere (a plan's) under its id, as a POSTed one is: GET and
    /// rollouts by id work for it. A solution with a numerical failure is stored too (it is what
    /// the plan answered), and solved again when the scenario is POSTed.
    pub fn store(&self, scenario: Scenario, solution: ScenarioSolution) {
        let id = scenario.id().to_string();
        let stored = Arc::new(Stored::new(Arc::new(scenario), solution));
        self.share_scenario(&stored);
        self.inner.scenarios.insert(id, stored);
    }

    /// The answer (its JSON) of a plan made before under `key` (see `PlanProblem::key`), while
    /// it and its stored scenario are cached: the answer promises that the scenario can be
    /// fetched by its id.
    pub fn planned(&self, key: &str) -> Option<Arc<[u8]>> {
        let planned = self.inner.plans.get(key)?;
        self.inner.scenarios.get(&planned.scenario)?;
        Some(planned.body.clone())
    }

    /// Remembers a plan's answer under its key, with the id of its stored scenario. Only a
    /// reproducible plan belongs here (`Plan::reproducible`). Answers over [`PLAN_CACHE_MAX_BODY`]
    /// are not kept, so that the cache's memory is bounded by its entries.
    pub fn remember_plan(&self, key: String, scenario: String, body: Arc<[u8]>) {
        if body.len() > PLAN_CACHE_MAX_BODY {
            return;
        }
        self.inner
            .plans
            .insert(key, Arc::new(Planned { scenario, body }));
    }

    /// A stored scenario and its solution, if still cached here.
    pub fn stored(&self, id: &str) -> Option<Arc<Stored>> {
        self.inner.scenarios.get(id)
    }

    /// The scenario stored under `id`, here or, failing that, in the shared store: a scenario
    /// another replica stored is verified (it must validate and hash to `id`), then its cells are
    /// solved as a POST of it would be (certified gains from the shared store, checked again;
    /// the rest solved here), by `deadline`.
    pub async fn lookup(&self, id: &str, deadline: Deadline) -> Result<Lookup, ServiceError> {
        if let Some(stored) = self.inner.scenarios.get(id) {
            return Ok(Lookup::Found(stored));
        }
        let Some(shared) = &self.inner.shared else {
            return Ok(Lookup::Unknown);
        };
        let body = match shared.get_many(Kind::Scenario, &[id]).await {
            Ok(mut values) => values.pop().flatten(),
            Err(StoreError::Timeout | StoreError::Unavailable | StoreError::Failed(_)) => {
                return Ok(Lookup::StoreUnavailable)
            }
        };
        let Some(body) = body else {
            return Ok(Lookup::Unknown);
        };
        let limits = self.inner.limits;
        let owned_id = id.to_string();
        let decoded = self
            .compute(Cost::Unestimated, deadline, move |_| {
                records::decode_scenario(&owned_id, &body, &limits)
            })
            .await?;
        match decoded {
            Ok(scenario) => Ok(Lookup::Found(self.solve(scenario, deadline).await?.stored)),
            Err(why) => {
                shared.reject(Kind::Scenario, why);
                Ok(Lookup::Unknown)
            }
        }
    }

    /// The shared store's state: `None` when there is none (`serve` without `--store-url`).
    pub fn store_state(&self) -> Option<StoreState> {
        self.inner.shared.as_ref().map(|s| s.state())
    }

    /// A stored solution that a repeated solve would return unchanged (no cell to solve again).
    /// Like that solve, it writes the scenario's document again to a shared store that never
    /// received it (one solved while the store was away).
    pub fn final_solution(&self, id: &str) -> Option<Arc<Stored>> {
        let stored = self.inner.scenarios.get(id).filter(|s| s.is_final())?;
        self.share_again(&stored);
        Some(stored)
    }

    fn share_again(&self, stored: &Stored) {
        if !stored.shared.load(Ordering::Acquire) {
            self.share_scenario(stored);
        }
    }

    /// Runs `f` as one job on a worker (or inline when `cost` is small), waiting at most
    /// until `deadline`. A job still queued at the deadline is dropped; a running one gets a
    /// [`Cancel`] that fires at the deadline, or as soon as this future is dropped (its client
    /// went away), and is expected to poll it.
    pub async fn compute<T: Send + 'static>(
        &self,
        cost: Cost,
        deadline: Deadline,
        f: impl FnOnce(&Cancel) -> T + Send + 'static,
    ) -> Result<T, ServiceError> {
        let cancel = Cancel::new(Some(deadline.at));
        if cost.runs_inline() {
            return catch_unwind(AssertUnwindSafe(|| f(&cancel))).map_err(|p| {
                tracing::error!(panic = %panic_message(&*p), "inline work panicked");
                ServiceError::JobFailed("inline work panicked")
            });
        }
        let _cancel_on_drop = CancelOnDrop(cancel.clone());
        let (tx, rx) = tokio::sync::oneshot::channel();
        let job = Job::new(move || {
            let _ = tx.send(f(&cancel));
        });
        let ticket = job.ticket.clone();
        let lane = cost.lane();
        submit(&self.inner, lane, vec![job], deadline)?;
        match tokio::time::timeout_at(deadline.at.into(), rx).await {
            Ok(Ok(v)) => Ok(v),
            // the sender was dropped unsent: the job panicked (the worker logged it) or was dropped
            Ok(Err(_)) => Err(ServiceError::JobFailed("the job panicked or was dropped")),
            Err(_) => {
                self.inner.pool.cancel(lane, &ticket);
                self.inner.stats.deadline_exceeded.inc();
                Err(deadline.exceeded())
            }
        }
    }

    /// Stops the workers; queued jobs are dropped (their waiters see a failed job).
    pub fn close(&self) {
        self.inner.pool.close();
    }

    /// Calls of the cell solver so far (each is one synthesis of one cell).
    pub fn solver_calls(&self) -> u64 {
        self.inner.stats.solves.get()
    }

    /// Waiters that joined a solve already in flight instead of starting one.
    pub fn flight_joins(&self) -> u64 {
        self.inner.stats.joins.get()
    }

    /// Pending jobs in the queue.
    pub fn queued(&self) -> usize {
        self.inner.pool.queued()
    }

    /// How long every worker has been on a job (`None` while one is free).
    pub fn saturated_for(&self) -> Option<Duration> {
        self.inner.pool.saturated_for()
    }

    /// Workers running a job now.
    pub fn busy(&self) -> usize {
        self.inner.pool.busy()
    }

    /// Registers the service's metrics (its shared store's too) in `registry`, once.
    pub fn register_metrics(&self, registry: &mut metrics::Registry) {
        stats::register(&self.inner, registry);
        if let Some(shared) = &self.inner.shared {
            shared.register_metrics(registry);
        }
    }
}

/// Fires its token when dropped: when the request's future is dropped (its client went away) or
/// finishes, its job need not go on.
struct CancelOnDrop(Cancel);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

/// Submits to `lane` of the pool, turning a full queue into [`ServiceError::Overloaded`].
/// Queues a request's `jobs` in `lane`, all or none. Admission is by the work ahead, in
/// worker-seconds: when the lane's pending jobs and these (at the lane's mean run time, shared
/// among its threads) would take longer than the deadline leaves, nothing is queued and the
/// request is refused at once (it would only wait for its deadline); else when the lane's queue
/// has no room for them.
pub(crate) fn submit(
    inner: &Inner,
    lane: Lane,
    jobs: Vec<Job>,
    deadline: Deadline,
) -> Result<(), ServiceError> {
    let left = deadline.at.saturating_duration_since(Instant::now());
    if left.is_zero() {
        inner.stats.deadline_exceeded.inc();
        return Err(deadline.exceeded());
    }
    let backlog = backlog(&inner.pool, lane, jobs.len());
    if backlog > left {
        inner.stats.shed_backlog.inc();
        inner.pool.lane(lane).refused.inc();
        return Err(ServiceError::Backlogged {
            lane,
            backlog,
            left,
            retry_after: retry_after(&inner.pool, lane, inner.pool.queued_in(lane)),
        });
    }
    inner.pool.try_submit(lane, jobs).map_err(|full| {
        inner.stats.shed_queue_full.inc();
        ServiceError::Overloaded {
            lane,
            queued: full.queued,
            capacity: full.capacity,
            wanted: full.wanted,
            retry_after: retry_after(&inner.pool, lane, full.queued),
        }
    })
}

/// The lane's mean job time so far (1 ms before any ran).
fn mean_run(pool: &Pool, lane: Lane) -> f64 {
    let stats = pool.lane(lane);
    let ran = stats.run.count();
    if ran > 0 {
        stats.run.sum() / ran as f64
    } else {
        0.001
    }
}

/// The time for the threads that serve `lane` to run its queued and running jobs and `more`, at
/// the lane's mean job time: the work ahead, in worker-seconds shared among its threads.
fn backlog(pool: &Pool, lane: Lane, more: usize) -> Duration {
    let pending = pool.queued_in(lane) + pool.lane(lane).running.load(Ordering::Relaxed) + more;
    let secs = pending as f64 * mean_run(pool, lane) / pool.serving(lane) as f64;
    Duration::try_from_secs_f64(secs).unwrap_or(Duration::MAX)
}

/// The time for the threads that serve `lane` to drain its `queued` jobs and the ones running,
/// at the lane's mean job time, 1 s to 60 s.
fn retry_after(pool: &Pool, lane: Lane, queued: usize) -> Duration {
    let pending = queued + pool.lane(lane).running.load(Ordering::Relaxed);
    let secs = (pending as f64 * mean_run(pool, lane) / pool.serving(lane) as f64).ceil();
    Duration::from_secs(secs.clamp(1.0, 60.0) as u64)
}

/// A rough count of the elementary steps validation takes: vertex enumeration of half-space cells
/// (`C(walls, d)` subsets) dominates; polygons and control points are linear.
pub fn validation_cost(doc: &ScenarioDoc) -> u64 {
    let mut cost = cells_cost(&doc.cells);
    for s in &doc.segments {
        cost = cost.saturating_add(s.control_points.len() as u64 * 4);
    }
    cost
}

/// The part of [`validation_cost`] that cells take (also a plan's given cells).
pub fn cells_cost(cells: &[CellDoc]) -> u64 {
    let mut cost: u64 = 0;
    for c in cells {
        if let Some(v) = &c.vertices {
            cost = cost.saturating_add((v.len() as u64).saturating_mul(v.len() as u64));
        }
        if let Some(h) = &c.halfspaces {
            let d = h.normals.first().map_or(0, Vec::len) as u64;
            cost = cost.saturating_add(
                splinetrack_core::geometry::binomial(h.normals.len() as u64, d)
                    .saturating_mul(d.max(1)),
            );
        }
    }
    cost
}

/// The text of a panic payload.
pub fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "a non-string panic payload".to_string()
    }
}
