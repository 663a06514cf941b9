//! The service's own metrics: solver calls and statuses, solve times, caches, pool, shedding.

use super::metrics::{encode_histogram, header, sample, Counter, Histogram};
use super::pool::{Lane, Pool};
use super::Inner;
use splinetrack_core::synthesis::CellStatus;
use std::sync::atomic::Ordering;

/// Solve-time buckets (seconds): 100 µs to 60 s.
pub const SOLVE_BUCKETS: &[f64] = &[
    0.0001, 0.00025, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0,
    10.0, 30.0, 60.0,
];

#[derive(Debug)]
pub struct ServiceStats {
    /// Calls of the cell solver.
    pub solves: Counter,
    pub solve_seconds: Histogram,
    pub certified: Counter,
    pub infeasible: Counter,
    pub numerical_failure: Counter,
    pub panicked: Counter,
    pub joins: Counter,
    pub shed_queue_full: Counter,
    pub deadline_exceeded: Counter,
}

impl Default for ServiceStats {
    fn default() -> Self {
        ServiceStats {
            solves: Counter::default(),
            solve_seconds: Histogram::new(SOLVE_BUCKETS),
            certified: Counter::default(),
            infeasible: Counter::default(),
            numerical_failure: Counter::default(),
            panicked: Counter::default(),
            joins: Counter::default(),
            shed_queue_full: Counter::default(),
            deadline_exceeded: Counter::default(),
        }
    }
}

impl ServiceStats {
    /// One solver call: its duration and status (`None`: it panicked).
    pub fn record_solve(&self, seconds: f64, status: Option<CellStatus>) {
        self.solves.inc();
        self.solve_seconds.observe(seconds);
        match status {
            Some(CellStatus::Certified) => self.certified.inc(),
            Some(CellStatus::Infeasible) => self.infeasible.inc(),
            Some(CellStatus::NumericalFailure) => self.numerical_failure.inc(),
            None => self.panicked.inc(),
        }
    }
}

pub(super) fn encode(inner: &Inner, out: &mut String) {
    let st = &inner.stats;
    header(
        out,
        "splinetrack_cell_solves_total",
        "counter",
        "Calls of the cell solver (one synthesis of one cell, diagnosis included).",
    );
    sample(out, "splinetrack_cell_solves_total", "", st.solves.get());
    encode_histogram(
        out,
        "splinetrack_cell_solve_duration_seconds",
        "Wall time of one cell synthesis on a worker.",
        &st.solve_seconds,
    );
    header(
        out,
        "splinetrack_solver_status_total",
        "counter",
        "Cell solves by outcome.",
    );
    for (status, c) in [
        ("certified", &st.certified),
        ("infeasible", &st.infeasible),
        ("numerical_failure", &st.numerical_failure),
        ("panicked", &st.panicked),
    ] {
        sample(
            out,
            "splinetrack_solver_status_total",
            &format!("status=\"{status}\""),
            c.get(),
        );
    }
    for (name, help, pick) in [
        (
            "splinetrack_cache_hits_total",
            "Cache lookups that found an entry.",
            0,
        ),
        (
            "splinetrack_cache_misses_total",
            "Cache lookups that found nothing.",
            1,
        ),
        (
            "splinetrack_cache_evictions_total",
            "Entries evicted to make room (CLOCK).",
            2,
        ),
        ("splinetrack_cache_entries", "Entries held.", 3),
        (
            "splinetrack_cache_capacity",
            "Entries the cache may hold.",
            4,
        ),
    ] {
        let kind = if pick <= 2 { "counter" } else { "gauge" };
        header(out, name, kind, help);
        let caches: [(&str, [u64; 5]); 3] = [
            (
                "cell",
                [
                    inner.cells.hits.get(),
                    inner.cells.misses.get(),
                    inner.cells.evictions.get(),
                    inner.cells.len() as u64,
                    inner.cells.capacity() as u64,
                ],
            ),
            (
                "scenario",
                [
                    inner.scenarios.hits.get(),
                    inner.scenarios.misses.get(),
                    inner.scenarios.evictions.get(),
                    inner.scenarios.len() as u64,
                    inner.scenarios.capacity() as u64,
                ],
            ),
            (
                "plan",
                [
                    inner.plans.hits.get(),
                    inner.plans.misses.get(),
                    inner.plans.evictions.get(),
                    inner.plans.len() as u64,
                    inner.plans.capacity() as u64,
                ],
            ),
        ];
        for (cache, values) in caches {
            sample(out, name, &format!("cache=\"{cache}\""), values[pick]);
        }
    }
    let pool = &inner.pool;
    for (name, kind, help, value) in [
        (
            "splinetrack_workers",
            "gauge",
            "CPU worker threads.",
            pool.workers() as u64,
        ),
        (
            "splinetrack_workers_busy",
            "gauge",
            "Workers running a job now.",
            pool.busy() as u64,
        ),
        (
            "splinetrack_jobs_queued",
            "gauge",
            "Jobs waiting for a worker.",
            pool.queued() as u64,
        ),
        (
            "splinetrack_queue_capacity",
            "gauge",
            "Jobs the queue may hold.",
            pool.capacity() as u64,
        ),
        (
            "splinetrack_jobs_dropped_total",
            "counter",
            "Queued jobs dropped unrun (deadline passed, every waiter gone, or shutdown).",
            pool.dropped(),
        ),
        (
            "splinetrack_job_panics_total",
            "counter",
            "Jobs that panicked on a worker (caught; the worker went on).",
            pool.panics() + st.panicked.get(),
        ),
        (
            "splinetrack_single_flight_joins_total",
            "counter",
            "Requests that waited for an identical solve already in flight instead of starting one.",
            st.joins.get(),
        ),
    ] {
        header(out, name, kind, help);
        sample(out, name, "", value);
    }
    header(
        out,
        "splinetrack_requests_shed_total",
        "counter",
        "Requests answered 503: the queue was full, or the deadline passed.",
    );
    sample(
        out,
        "splinetrack_requests_shed_total",
        "reason=\"queue_full\"",
        st.shed_queue_full.get(),
    );
    sample(
        out,
        "splinetrack_requests_shed_total",
        "reason=\"deadline\"",
        st.deadline_exceeded.get(),
    );
    encode_lanes(&inner.pool, out);
}

/// Per lane: the jobs queued, running and started, the requests refused, the queue's capacity and
/// how long jobs waited for a thread.
fn encode_lanes(pool: &Pool, out: &mut String) {
    type Read = fn(&Pool, Lane) -> u64;
    let series: [(&str, &str, &str, Read); 5] = [
        (
            "splinetrack_lane_jobs_queued",
            "gauge",
            "Jobs waiting in the lane's queue.",
            |p, l| p.queued_in(l) as u64,
        ),
        (
            "splinetrack_lane_jobs_running",
            "gauge",
            "Jobs of the lane running now.",
            |p, l| p.lane(l).running.load(Ordering::Relaxed) as u64,
        ),
        (
            "splinetrack_lane_jobs_started_total",
            "counter",
            "Jobs of the lane a thread took.",
            |p, l| p.lane(l).started.get(),
        ),
        (
            "splinetrack_lane_refused_total",
            "counter",
            "Requests refused because the lane's queue had no room for their jobs.",
            |p, l| p.lane(l).refused.get(),
        ),
        (
            "splinetrack_lane_capacity",
            "gauge",
            "Jobs the lane's queue may hold.",
            |p, l| p.lane(l).capacity as u64,
        ),
    ];
    for (name, kind, help, read) in series {
        header(out, name, kind, help);
        for lane in Lane::ALL {
            sample(
                out,
                name,
                &format!("lane=\"{}\"", lane.name()),
                read(pool, lane),
            );
        }
    }
    header(
        out,
        "splinetrack_reserve_workers",
        "gauge",
        "Threads that run only cheap jobs.",
    );
    sample(out, "splinetrack_reserve_workers", "", pool.reserve());
    let name = "splinetrack_lane_wait_seconds";
    header(
        out,
        name,
        "histogram",
        "How long a job waited in its lane's queue before a thread took it.",
    );
    for lane in Lane::ALL {
        pool.lane(lane)
            .wait
            .encode(out, name, &format!("lane=\"{}\"", lane.name()));
    }
}
