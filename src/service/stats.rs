//! The service's own metrics: solver calls and statuses, solve times, caches, pool, shedding.
//!
//! Counts are metric families the service registers once ([`register`]); the fields here are
//! handles into them, which the service also reads. What is a state, not a count (cache sizes,
//! workers busy, jobs queued), is read when `/metrics` is scraped ([`ServiceGauges`]).

use std::sync::atomic::Ordering;
use std::sync::{Arc, Weak};

use super::cache::CacheCounters;
use super::metrics::{
    counter_family, gauges, Collector, Counter, DescriptorEncoder, EncodeLabelSet, Family,
    Histogram, Registry,
};
use super::pool::{Lane, LaneLabels};
use super::Inner;
use splinetrack_core::synthesis::CellStatus;

/// Solve-time buckets (seconds): 100 µs to 60 s.
pub const SOLVE_BUCKETS: &[f64] = &[
    0.0001, 0.00025, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0,
    10.0, 30.0, 60.0,
];

/// A cell solve's outcome, as `splinetrack_solver_status_total` labels it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolveOutcome {
    Certified,
    Infeasible,
    NumericalFailure,
    Panicked,
}

impl SolveOutcome {
    const ALL: [SolveOutcome; 4] = [
        SolveOutcome::Certified,
        SolveOutcome::Infeasible,
        SolveOutcome::NumericalFailure,
        SolveOutcome::Panicked,
    ];

    pub fn name(self) -> &'static str {
        match self {
            SolveOutcome::Certified => "certified",
            SolveOutcome::Infeasible => "infeasible",
            SolveOutcome::NumericalFailure => "numerical_failure",
            SolveOutcome::Panicked => "panicked",
        }
    }
}

/// Why a request was answered 503.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShedReason {
    QueueFull,
    /// The lane held more work than the request's deadline leaves time for.
    Backlog,
    Deadline,
}

impl ShedReason {
    pub fn name(self) -> &'static str {
        match self {
            ShedReason::QueueFull => "queue_full",
            ShedReason::Backlog => "backlog",
            ShedReason::Deadline => "deadline",
        }
    }
}

/// The service's caches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CacheName {
    Cell,
    Scenario,
    Plan,
}

impl CacheName {
    const ALL: [CacheName; 3] = [CacheName::Cell, CacheName::Scenario, CacheName::Plan];

    pub fn name(self) -> &'static str {
        match self {
            CacheName::Cell => "cell",
            CacheName::Scenario => "scenario",
            CacheName::Plan => "plan",
        }
    }
}

crate::label_value!(SolveOutcome, ShedReason, CacheName);

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
pub struct StatusLabels {
    pub status: SolveOutcome,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
pub struct ShedLabels {
    pub reason: ShedReason,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
pub struct CacheLabels {
    pub cache: CacheName,
}

/// The families of the caches' counts, by cache.
#[derive(Debug)]
pub struct CacheFamilies {
    hits: Family<CacheLabels, Counter>,
    misses: Family<CacheLabels, Counter>,
    evictions: Family<CacheLabels, Counter>,
}

impl CacheFamilies {
    fn new() -> Self {
        let caches = || CacheName::ALL.map(|cache| CacheLabels { cache });
        CacheFamilies {
            hits: counter_family(caches()),
            misses: counter_family(caches()),
            evictions: counter_family(caches()),
        }
    }

    /// The counters of `cache`, for its [`ClockCache`](super::cache::ClockCache).
    pub fn of(&self, cache: CacheName) -> CacheCounters {
        let l = CacheLabels { cache };
        CacheCounters {
            hits: self.hits.get_or_create_owned(&l),
            misses: self.misses.get_or_create_owned(&l),
            evictions: self.evictions.get_or_create_owned(&l),
        }
    }
}

#[derive(Debug)]
pub struct ServiceStats {
    /// Calls of the cell solver.
    pub solves: Counter,
    pub solve_seconds: Histogram,
    status: Family<StatusLabels, Counter>,
    pub certified: Counter,
    pub infeasible: Counter,
    pub numerical_failure: Counter,
    pub panicked: Counter,
    /// The pool's count of jobs that panicked, which a solver's caught panic adds to.
    job_panics: Counter,
    pub joins: Counter,
    shed: Family<ShedLabels, Counter>,
    pub shed_queue_full: Counter,
    pub shed_backlog: Counter,
    pub deadline_exceeded: Counter,
    pub caches: CacheFamilies,
}

impl ServiceStats {
    /// The service's counts; a solver's panic also counts in `job_panics` (the pool's).
    pub fn new(job_panics: Counter) -> Self {
        let status = counter_family(SolveOutcome::ALL.map(|status| StatusLabels { status }));
        let shed = counter_family(
            [
                ShedReason::QueueFull,
                ShedReason::Backlog,
                ShedReason::Deadline,
            ]
            .map(|reason| ShedLabels { reason }),
        );
        let of = |outcome| status.get_or_create_owned(&StatusLabels { status: outcome });
        let shed_of = |reason| shed.get_or_create_owned(&ShedLabels { reason });
        ServiceStats {
            solves: Counter::default(),
            solve_seconds: Histogram::new(SOLVE_BUCKETS.iter().copied()),
            certified: of(SolveOutcome::Certified),
            infeasible: of(SolveOutcome::Infeasible),
            numerical_failure: of(SolveOutcome::NumericalFailure),
            panicked: of(SolveOutcome::Panicked),
            job_panics,
            joins: Counter::default(),
            shed_queue_full: shed_of(ShedReason::QueueFull),
            shed_backlog: shed_of(ShedReason::Backlog),
            deadline_exceeded: shed_of(ShedReason::Deadline),
            status,
            shed,
            caches: CacheFamilies::new(),
        }
    }

    /// One solver call: its duration and status (`None`: it panicked).
    pub fn record_solve(&self, seconds: f64, status: Option<CellStatus>) {
        self.solves.inc();
        self.solve_seconds.observe(seconds);
        match status {
            Some(CellStatus::Certified) => self.certified.inc(),
            Some(CellStatus::Infeasible) => self.infeasible.inc(),
            Some(CellStatus::NumericalFailure) => self.numerical_failure.inc(),
            None => {
                self.job_panics.inc();
                self.panicked.inc()
            }
        };
    }
}

/// Registers the service's series in `registry` (its pool's included; not its shared store's).
pub(super) fn register(inner: &Arc<Inner>, registry: &mut Registry) {
    let st = &inner.stats;
    registry.register(
        "splinetrack_cell_solves",
        "Calls of the cell solver (one synthesis of one cell, diagnosis included)",
        st.solves.clone(),
    );
    registry.register(
        "splinetrack_cell_solve_duration_seconds",
        "Wall time of one cell synthesis on a worker",
        st.solve_seconds.clone(),
    );
    registry.register(
        "splinetrack_solver_status",
        "Cell solves by outcome",
        st.status.clone(),
    );
    let c = &st.caches;
    registry.register(
        "splinetrack_cache_hits",
        "Cache lookups that found an entry",
        c.hits.clone(),
    );
    registry.register(
        "splinetrack_cache_misses",
        "Cache lookups that found nothing",
        c.misses.clone(),
    );
    registry.register(
        "splinetrack_cache_evictions",
        "Entries evicted to make room (CLOCK)",
        c.evictions.clone(),
    );
    registry.register(
        "splinetrack_single_flight_joins",
        "Requests that waited for an identical solve already in flight instead of starting one",
        st.joins.clone(),
    );
    registry.register(
        "splinetrack_requests_shed",
        "Requests answered 503: the queue was full, or the deadline passed",
        st.shed.clone(),
    );
    inner.pool.register(registry);
    registry.register_collector(Box::new(ServiceGauges(Arc::downgrade(inner))));
}

/// The service's gauges, read at scrape time: cache sizes, workers, queues. It holds the service
/// weakly: the registry does not keep the service (and its threads) alive.
struct ServiceGauges(Weak<Inner>);

impl std::fmt::Debug for ServiceGauges {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ServiceGauges")
    }
}

impl Collector for ServiceGauges {
    fn encode(&self, mut encoder: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        let Some(inner) = self.0.upgrade() else {
            return Ok(());
        };
        let caches = CacheName::ALL.map(|cache| {
            let (len, capacity) = match cache {
                CacheName::Cell => (inner.cells.len(), inner.cells.capacity()),
                CacheName::Scenario => (inner.scenarios.len(), inner.scenarios.capacity()),
                CacheName::Plan => (inner.plans.len(), inner.plans.capacity()),
            };
            (CacheLabels { cache }, len as u64, capacity as u64)
        });
        gauges::family(
            &mut encoder,
            "splinetrack_cache_entries",
            "Entries held.",
            caches.iter().map(|(l, len, _)| (l.clone(), *len)),
        )?;
        gauges::family(
            &mut encoder,
            "splinetrack_cache_capacity",
            "Entries the cache may hold.",
            caches.iter().map(|(l, _, cap)| (l.clone(), *cap)),
        )?;
        let pool = &inner.pool;
        for (name, help, value) in [
            ("splinetrack_workers", "CPU worker threads.", pool.workers()),
            (
                "splinetrack_workers_busy",
                "Workers running a job now.",
                pool.busy(),
            ),
            (
                "splinetrack_jobs_queued",
                "Jobs waiting for a worker.",
                pool.queued(),
            ),
            (
                "splinetrack_queue_capacity",
                "Jobs the queue may hold.",
                pool.capacity(),
            ),
            (
                "splinetrack_reserve_workers",
                "Threads that run only cheap jobs.",
                pool.reserve(),
            ),
        ] {
            gauges::one(&mut encoder, name, help, value as u64)?;
        }
        let lanes = |read: &dyn Fn(Lane) -> usize| {
            Lane::ALL.map(|lane| (LaneLabels { lane }, read(lane) as u64))
        };
        gauges::family(
            &mut encoder,
            "splinetrack_lane_jobs_queued",
            "Jobs waiting in the lane's queue.",
            lanes(&|l| pool.queued_in(l)),
        )?;
        gauges::family(
            &mut encoder,
            "splinetrack_lane_jobs_running",
            "Jobs of the lane running now.",
            lanes(&|l| pool.lane(l).running.load(Ordering::Relaxed)),
        )?;
        gauges::family(
            &mut encoder,
            "splinetrack_lane_capacity",
            "Jobs the lane's queue may hold.",
            lanes(&|l| pool.lane(l).capacity),
        )
    }
}
