//! Single flight: one solve per cell key, however many requests ask for it at once.
//!
//! A flight is in the map from the moment its job is queued until it completes. Each request asking
//! for the key holds a [`Waiter`]; dropping it (the request answered, timed out, or the client went
//! away) leaves the flight. When the last waiter leaves a flight that is still *queued*, its job is
//! cancelled and the flight removed; a flight that already *runs* stays in the map (new requests
//! join it) and its result is cached for whoever asks next. So a disconnecting client never cancels
//! a solve that another request waits for, and abandoned work is dropped before it starts.
//!
//! Locking: the map's mutex is taken before the pool's (submit, cancel), never the other way round,
//! and never across an `.await`.

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, MutexGuard};
use std::time::Instant;

use tokio::sync::watch;

use super::pool::{Job, Lane, Ticket};
use super::store::{records, Kind};
use super::{panic_message, submit, Deadline, Inner, ServiceError};
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::CellStatus;
use splinetrack_core::synthesis::{
    CellProblem, CellSolution, CellSource, Diagnosis, SynthesisSettings,
};

/// What a flight delivers: the cell's solution, or why there is none.
pub(super) type Outcome = Result<Arc<CellSolution>, ServiceError>;

pub(super) struct Flight {
    tx: watch::Sender<Option<Outcome>>,
    ticket: Arc<Ticket>,
    /// The lane its job was queued in.
    lane: Lane,
}

struct Entry {
    flight: Arc<Flight>,
    /// Invariant: the number of live [`Waiter`]s of this flight.
    waiters: usize,
}

/// The flights in progress by cell key.
#[derive(Default)]
pub(super) struct Flights(HashMap<String, Entry>);

fn lock(inner: &Inner) -> MutexGuard<'_, Flights> {
    inner.flights.lock().unwrap_or_else(|p| p.into_inner())
}

/// One request's interest in one flight (for one or more of its cells with the same key).
pub(super) struct Waiter {
    inner: Arc<Inner>,
    key: String,
    /// `None` when the value was found in the cache after all (a flight finished meanwhile).
    flight: Option<(Arc<Flight>, watch::Receiver<Option<Outcome>>)>,
    value: Option<Arc<CellSolution>>,
    /// The request's cells with this key.
    pub cells: Vec<usize>,
}

impl Waiter {
    /// True when the value came from the cache rather than from a solve.
    pub fn was_cached(&self) -> bool {
        self.flight.is_none()
    }

    /// Waits for the flight's outcome.
    pub async fn wait(&mut self) -> Outcome {
        if let Some(v) = &self.value {
            return Ok(v.clone());
        }
        let Some((_, rx)) = &mut self.flight else {
            return Err(ServiceError::JobFailed(
                "a waiter has neither value nor flight",
            ));
        };
        match rx.wait_for(Option::is_some).await {
            Ok(v) => v.clone().unwrap_or(Err(ServiceError::JobFailed(
                "a flight ended without a result",
            ))),
            // The flight's sender is gone without a value: its job was dropped (pool closed).
            Err(_) => Err(ServiceError::JobFailed("the solve was dropped")),
        }
    }
}

impl Drop for Waiter {
    fn drop(&mut self) {
        let Some((flight, _)) = &self.flight else {
            return;
        };
        let mut map = lock(&self.inner);
        let Some(entry) = map.0.get_mut(&self.key) else {
            return; // completed
        };
        if !Arc::ptr_eq(&entry.flight, flight) {
            return;
        }
        entry.waiters -= 1;
        if entry.waiters == 0 && self.inner.pool.cancel(flight.lane, &flight.ticket) {
            map.0.remove(&self.key);
        }
    }
}

/// Joins the flights of the `missing` cells' keys, starting the ones not in flight in `lane`. All
/// new jobs are queued together or, when they do not fit, none is and nothing is joined.
pub(super) fn join_or_start(
    inner: &Arc<Inner>,
    scenario: &Arc<Scenario>,
    keys: &[String],
    missing: &[usize],
    lane: Lane,
    deadline: Deadline,
) -> Result<Vec<Waiter>, ServiceError> {
    // Group the request's cells by key (a scenario may repeat a cell).
    let mut groups: Vec<(&String, Vec<usize>)> = Vec::new();
    let mut seen: HashMap<&String, usize> = HashMap::new();
    for &e in missing {
        match seen.get(&keys[e]) {
            Some(&g) => groups[g].1.push(e),
            None => {
                seen.insert(&keys[e], groups.len());
                groups.push((&keys[e], vec![e]));
            }
        }
    }
    enum Got {
        Cached(Arc<CellSolution>),
        Joined(Arc<Flight>),
        Started(Arc<Flight>),
    }
    let mut got: Vec<Got> = Vec::with_capacity(groups.len());
    let mut jobs = Vec::new();
    {
        let mut map = lock(inner);
        for (key, cells) in &groups {
            // A flight may have finished since the caller looked in the cache.
            if let Some(c) = inner.cells.peek(key) {
                got.push(Got::Cached(c));
                continue;
            }
            if let Some(entry) = map.0.get_mut(*key) {
                entry.waiters += 1;
                inner.stats.joins.inc();
                got.push(Got::Joined(entry.flight.clone()));
                continue;
            }
            let (tx, _) = watch::channel(None);
            let job_run = solve_job(inner, scenario, cells[0], (*key).clone());
            let flight = Arc::new(Flight {
                tx,
                ticket: Arc::new(Ticket::default()),
                lane,
            });
            let job = Job {
                ticket: flight.ticket.clone(),
                run: job_run(flight.clone()),
            };
            jobs.push(job);
            map.0.insert(
                (*key).clone(),
                Entry {
                    flight: flight.clone(),
                    waiters: 1,
                },
            );
            got.push(Got::Started(flight));
        }
        if let Err(e) = submit(inner, lane, jobs, deadline) {
            // Undo under the same lock: nobody saw the new flights, the joins are taken back.
            for ((key, _), g) in groups.iter().zip(&got) {
                match g {
                    Got::Started(_) => {
                        map.0.remove(*key);
                    }
                    Got::Joined(_) => {
                        if let Some(entry) = map.0.get_mut(*key) {
                            entry.waiters -= 1;
                        }
                    }
                    Got::Cached(_) => {}
                }
            }
            return Err(e);
        }
    }
    // Waiters are made after the lock is released: dropping one takes it.
    Ok(groups
        .into_iter()
        .zip(got)
        .map(|((key, cells), g)| {
            let (flight, value) = match g {
                Got::Cached(c) => (None, Some(c)),
                Got::Joined(f) | Got::Started(f) => {
                    let rx = f.tx.subscribe();
                    (Some((f, rx)), None)
                }
            };
            Waiter {
                inner: inner.clone(),
                key: key.clone(),
                flight,
                value,
                cells,
            }
        })
        .collect())
}

/// The job that solves cell `e` of `scenario` for the flight it is given.
fn solve_job(
    inner: &Arc<Inner>,
    scenario: &Arc<Scenario>,
    e: usize,
    key: String,
) -> impl FnOnce(Arc<Flight>) -> Box<dyn FnOnce() + Send> {
    let inner = inner.clone();
    let scenario = scenario.clone();
    move |flight| {
        Box::new(move || {
            // the waiters are told through the flight
            let _ = fly(&inner, &scenario, e, &key, &flight, Asked::Already);
        })
    }
}

/// Solves cell `e` of `scenario` for `flight`: caches a deterministic result, leaves the map and
/// then tells the waiters.
fn fly(
    inner: &Inner,
    scenario: &Scenario,
    e: usize,
    key: &str,
    flight: &Arc<Flight>,
    asked: Asked,
) -> Outcome {
    // a plan's job may have solved this key while this flight was queued
    let outcome = match inner.cells.peek(key) {
        Some(done) => Ok(done),
        None => match from_other_replicas(inner, scenario, e, key, asked) {
            Ok(found) => Ok(found),
            Err(lock) => {
                let solved = solve_once(inner, scenario, e, key);
                if let (Some(shared), Some(token)) = (&inner.shared, lock) {
                    shared.unlock_later(Kind::Cell, key, token);
                }
                solved
            }
        },
    };
    {
        let mut map = lock(inner);
        if map
            .0
            .get(key)
            .is_some_and(|entry| Arc::ptr_eq(&entry.flight, flight))
        {
            map.0.remove(key);
        }
    }
    flight.tx.send_replace(Some(outcome.clone()));
    outcome
}

/// Whether the shared store was asked for a cell's key just before its flight started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Asked {
    /// Yes, and it had no verified value (a solve asked for all of a scenario's cells at once).
    Already,
    Not,
}

/// Cell `e`'s solution from the shared store, when another replica solved it (verified on this
/// replica's own cell, and then cached here); else `Err` with this replica's solve lock on the
/// cell, when it took one. When another replica holds the lock, its result is waited for, at most
/// the store's `lock_wait`: if it does not come (the holder is slow, gone, or found the cell
/// infeasible, which is not shared), the lock is taken over or the cell solved without it.
/// Runs on a worker thread; without a store (or on a runtime thread) it is `Err(None)` at once.
fn from_other_replicas(
    inner: &Inner,
    scenario: &Scenario,
    e: usize,
    key: &str,
    asked: Asked,
) -> Result<Arc<CellSolution>, Option<String>> {
    let Some(shared) = &inner.shared else {
        return Err(None);
    };
    let problem = CellProblem::from_scenario(scenario, e);
    let fetch = || -> Option<Arc<CellSolution>> {
        let values = shared.block_on(shared.get_many(Kind::Cell, &[key]))?.ok()?;
        let body = values.into_iter().next().flatten()?;
        match records::decode_cell(&problem, &body) {
            Ok(sol) => {
                let sol = Arc::new(sol);
                inner.cells.insert(key.to_string(), sol.clone());
                Some(sol)
            }
            Err(why) => {
                shared.reject(Kind::Cell, why);
                None
            }
        }
    };
    if asked == Asked::Not {
        if let Some(found) = fetch() {
            return Ok(found);
        }
    }
    let wait = shared.settings().lock_wait;
    let until = Instant::now() + wait;
    loop {
        match shared.block_on(shared.lock(Kind::Cell, key, wait)) {
            Some(Ok(Some(token))) => return Err(Some(token)),
            // held by another replica: wait for its result below
            Some(Ok(None)) => {}
            // no store to ask (failed, down, or not on a worker thread): solve here
            _ => return Err(None),
        }
        std::thread::sleep(LOCK_POLL.min(until.saturating_duration_since(Instant::now())));
        if let Some(found) = fetch() {
            return Ok(found);
        }
        if Instant::now() >= until {
            return Err(None);
        }
    }
}

/// How often a replica waiting for another's solve looks for its result.
const LOCK_POLL: std::time::Duration = std::time::Duration::from_millis(20);

/// One call of the cell solver, timed and counted; a deterministic result is cached. A panic
/// anywhere in it is caught: the flight must end whatever happens.
fn solve_once(inner: &Inner, scenario: &Scenario, e: usize, key: &str) -> Outcome {
    let started = Instant::now();
    let solved = catch_unwind(AssertUnwindSafe(|| {
        inner
            .solver
            .solve(&CellProblem::from_scenario(scenario, e), &inner.settings)
    }));
    inner.stats.record_solve(
        started.elapsed().as_secs_f64(),
        solved.as_ref().ok().map(|s| s.status),
    );
    match solved {
        Ok(sol) => {
            let sol = Arc::new(sol);
            if sol.status != CellStatus::NumericalFailure {
                inner.cells.insert(key.to_string(), sol.clone());
            }
            if let (Some(shared), Some(body)) = (&inner.shared, records::encode_cell(&sol)) {
                shared.put_later(Kind::Cell, key.to_string(), body, None);
            }
            Ok(sol)
        }
        Err(p) => {
            tracing::error!(panic = %panic_message(&*p), cell = e, "a cell solve panicked");
            Err(ServiceError::JobFailed("a cell solve panicked"))
        }
    }
}

/// Cell solutions for work that synthesizes on a worker thread (a plan's rounds): the cell cache
/// first; else a flight of the same key that is already running on another worker is waited for
/// (bounded by the solver's limits); else the cell is solved right here, as a flight that
/// requests asking for the same key meanwhile join, its result cached and counted like any other.
/// A flight that is only queued is not waited for: its job may sit behind this very one.
pub struct WorkerCells {
    inner: Arc<Inner>,
    runtime: tokio::runtime::Handle,
}

impl WorkerCells {
    /// Must be made on the async runtime (it keeps a handle to wait on flights with).
    pub(super) fn new(inner: Arc<Inner>) -> WorkerCells {
        WorkerCells {
            inner,
            runtime: tokio::runtime::Handle::current(),
        }
    }

    fn solution(&self, scenario: &Scenario, e: usize) -> Outcome {
        let inner = &self.inner;
        let key = scenario.cell_key(e);
        if let Some(c) = inner.cells.get(&key) {
            return Ok(c);
        }
        let flight = {
            let mut map = lock(inner);
            if let Some(c) = inner.cells.peek(&key) {
                return Ok(c);
            }
            match map.0.get(&key) {
                Some(entry) if entry.flight.ticket.is_running() => {
                    inner.stats.joins.inc();
                    let mut rx = entry.flight.tx.subscribe();
                    drop(map);
                    return self.runtime.block_on(async move {
                        match rx.wait_for(Option::is_some).await {
                            Ok(v) => v.clone().unwrap_or(Err(ServiceError::JobFailed(
                                "a flight ended without a result",
                            ))),
                            Err(_) => Err(ServiceError::JobFailed("the solve was dropped")),
                        }
                    });
                }
                // queued: solve here, and let the queued flight be (its waiters keep it)
                Some(_) => None,
                None => {
                    let (tx, _) = watch::channel(None);
                    let flight = Arc::new(Flight {
                        tx,
                        ticket: Arc::new(Ticket::running()),
                        lane: Lane::Heavy,
                    });
                    map.0.insert(
                        key.clone(),
                        Entry {
                            flight: flight.clone(),
                            waiters: 0,
                        },
                    );
                    Some(flight)
                }
            }
        };
        match flight {
            Some(flight) => fly(inner, scenario, e, &key, &flight, Asked::Not),
            None => {
                let (tx, _) = watch::channel(None);
                let alone = Arc::new(Flight {
                    tx,
                    ticket: Arc::new(Ticket::running()),
                    lane: Lane::Heavy,
                });
                fly(inner, scenario, e, &key, &alone, Asked::Not)
            }
        }
    }
}

impl CellSource for WorkerCells {
    fn cell(&self, scenario: &Scenario, e: usize, _: &SynthesisSettings) -> CellSolution {
        match self.solution(scenario, e) {
            Ok(c) => (*c).clone(),
            Err(err) => CellSolution::failed(Some(Diagnosis::numerical(err.to_string()))),
        }
    }
}
