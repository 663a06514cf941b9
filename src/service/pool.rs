//! A fixed pool of CPU worker threads (plain `std` threads, never the async runtime's) fed by two
//! bounded FIFO queues, one a [`Lane`]: cheap work (a few cells, a trajectory, a bundle) and heavy
//! work (plans, fleets, maps, rollouts, pictures, large scenarios).
//!
//! The `workers` general threads take cheap work first, then heavy; the `reserve` threads take
//! only cheap work. So heavy work uses every general worker, and cheap work never waits behind it:
//! while heavy jobs hold every general worker, a reserve thread runs the cheap ones (sharing the
//! cores with them; a cheap job is short). Each lane has its own capacity.
//!
//! Admission is all or nothing: [`Pool::try_submit`] takes every job of a request or none, so a
//! request is never half queued. A queued job can be cancelled through its [`Ticket`]; it then no
//! longer counts against the capacity and a worker discards it unrun. A job that already runs is
//! never interrupted (Clarabel's own limits bound it).

use std::collections::VecDeque;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, AtomicU8, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::metrics::{
    counter_family, histogram_family, Counter, Durations, EncodeLabelSet, Family, Histogram,
    HistogramFamily, Registry,
};

const NEW: u8 = 0;
const QUEUED: u8 = 1;
const RUNNING: u8 = 2;
const CANCELLED: u8 = 3;

/// Which queue a job waits in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Lane {
    /// Short work: general workers take it first, reserve threads take only it.
    Cheap,
    /// Long work: only general workers take it.
    Heavy,
}

impl Lane {
    pub const ALL: [Lane; 2] = [Lane::Cheap, Lane::Heavy];

    pub fn name(self) -> &'static str {
        match self {
            Lane::Cheap => "cheap",
            Lane::Heavy => "heavy",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

crate::label_value!(Lane);

/// The labels of a lane's series.
#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
pub struct LaneLabels {
    pub lane: Lane,
}

/// The pool's metric families, by lane (each lane's [`LaneStats`] holds its series).
#[derive(Debug)]
struct PoolFamilies {
    started: Family<LaneLabels, Counter>,
    refused: Family<LaneLabels, Counter>,
    wait: HistogramFamily<LaneLabels>,
}

impl PoolFamilies {
    fn new() -> Self {
        let lanes = || Lane::ALL.map(|lane| LaneLabels { lane });
        PoolFamilies {
            started: counter_family(lanes()),
            refused: counter_family(lanes()),
            wait: histogram_family(|| Histogram::new(WAIT_BUCKETS.iter().copied())),
        }
    }
}

/// Queue-wait buckets (seconds): 100 µs to 60 s.
const WAIT_BUCKETS: &[f64] = &[
    0.0001, 0.0005, 0.001, 0.005, 0.01, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0,
];

/// The state of one job: new, queued once submitted, then running or cancelled (never both).
#[derive(Debug, Default)]
pub struct Ticket(AtomicU8);

impl Ticket {
    /// The ticket of work that runs outside the queue (a cell solved inside a plan's job): it
    /// cannot be cancelled through the pool.
    pub fn running() -> Ticket {
        Ticket(AtomicU8::new(RUNNING))
    }

    pub fn is_running(&self) -> bool {
        self.0.load(Ordering::Acquire) == RUNNING
    }
}

/// Work for a worker thread. A panic inside `run` is caught by the worker, which keeps serving.
pub struct Job {
    pub ticket: Arc<Ticket>,
    pub run: Box<dyn FnOnce() + Send>,
}

impl Job {
    pub fn new(run: impl FnOnce() + Send + 'static) -> Job {
        Job {
            ticket: Arc::new(Ticket::default()),
            run: Box::new(run),
        }
    }
}

/// A lane had no room for every job of the request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QueueFull {
    pub lane: Lane,
    pub queued: usize,
    pub capacity: usize,
    pub wanted: usize,
}

/// A job in its queue, with when it was queued.
struct Queued {
    job: Job,
    since: Instant,
}

struct State {
    /// Per lane; may also hold cancelled jobs (tombstones) not yet popped.
    queues: [VecDeque<Queued>; 2],
    /// Invariant: per lane, the number of jobs in its queue whose ticket is `QUEUED`.
    live: [usize; 2],
    closed: bool,
}

/// What the pool counts per lane.
#[derive(Debug)]
pub struct LaneStats {
    pub capacity: usize,
    /// Jobs of the lane running now.
    pub running: AtomicUsize,
    /// Jobs of the lane run (started) so far.
    pub started: Counter,
    /// Requests refused because the lane was full.
    pub refused: Counter,
    /// How long jobs waited in the queue before a worker took them.
    pub wait: Histogram,
    /// How long jobs ran, for the retry estimate.
    pub run: Durations,
}

impl LaneStats {
    fn new(lane: Lane, capacity: usize, families: &PoolFamilies) -> Self {
        let labels = LaneLabels { lane };
        LaneStats {
            capacity,
            running: AtomicUsize::new(0),
            started: families.started.get_or_create_owned(&labels),
            refused: families.refused.get_or_create_owned(&labels),
            wait: families.wait.get_or_create_owned(&labels),
            run: Durations::default(),
        }
    }
}

struct Shared {
    state: Mutex<State>,
    /// General workers wait here for any job; reserve threads on `cheap`.
    any: Condvar,
    cheap: Condvar,
    lanes: [LaneStats; 2],
    families: PoolFamilies,
    busy: AtomicUsize,
    panics: Counter,
    dropped: Counter,
    /// When each general worker began its current job, in microseconds since `epoch` (plus
    /// one); 0 while it waits for a job.
    started: Vec<AtomicU64>,
    epoch: Instant,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic never happens while the lock is held (jobs run outside it), so poisoning would
        // only come from a bug in this file; the state is still consistent then.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn lane(&self, lane: Lane) -> &LaneStats {
        &self.lanes[lane.index()]
    }
}

/// How a pool is sized.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PoolSize {
    /// General worker threads (at least one).
    pub workers: usize,
    /// Threads that run only cheap jobs.
    pub reserve: usize,
    /// Pending jobs each lane holds.
    pub cheap_capacity: usize,
    pub heavy_capacity: usize,
}

/// Invariant: `workers + reserve` threads serve the queues until the pool is closed.
pub struct Pool {
    shared: Arc<Shared>,
    workers: usize,
    reserve: usize,
}

impl Pool {
    /// Starts the threads of `size` and their queues.
    pub fn new(size: PoolSize) -> std::io::Result<Pool> {
        let workers = size.workers.max(1);
        let families = PoolFamilies::new();
        let shared = Arc::new(Shared {
            state: Mutex::new(State {
                queues: [
                    VecDeque::with_capacity(size.cheap_capacity.min(1 << 16)),
                    VecDeque::with_capacity(size.heavy_capacity.min(1 << 12)),
                ],
                live: [0, 0],
                closed: false,
            }),
            any: Condvar::new(),
            cheap: Condvar::new(),
            lanes: [
                LaneStats::new(Lane::Cheap, size.cheap_capacity, &families),
                LaneStats::new(Lane::Heavy, size.heavy_capacity, &families),
            ],
            families,
            busy: AtomicUsize::new(0),
            panics: Counter::default(),
            dropped: Counter::default(),
            started: (0..workers).map(|_| AtomicU64::new(0)).collect(),
            epoch: Instant::now(),
        });
        for i in 0..workers {
            let shared = shared.clone();
            std::thread::Builder::new()
                .name(format!("splinetrack-worker-{i}"))
                .spawn(move || work(&shared, Some(i)))?;
        }
        for i in 0..size.reserve {
            let shared = shared.clone();
            std::thread::Builder::new()
                .name(format!("splinetrack-reserve-{i}"))
                .spawn(move || work(&shared, None))?;
        }
        Ok(Pool {
            shared,
            workers,
            reserve: size.reserve,
        })
    }

    /// Queues every job in `lane` or, when they do not all fit, none (and returns them dropped).
    pub fn try_submit(&self, lane: Lane, jobs: Vec<Job>) -> Result<(), QueueFull> {
        if jobs.is_empty() {
            return Ok(());
        }
        let stats = self.shared.lane(lane);
        let mut st = self.shared.lock();
        let live = st.live[lane.index()];
        if st.closed || live + jobs.len() > stats.capacity {
            stats.refused.inc();
            return Err(QueueFull {
                lane,
                queued: live,
                capacity: stats.capacity,
                wanted: jobs.len(),
            });
        }
        st.live[lane.index()] += jobs.len();
        let n = jobs.len();
        let since = Instant::now();
        for j in &jobs {
            debug_assert_eq!(
                j.ticket.0.load(Ordering::Relaxed),
                NEW,
                "a job is submitted once"
            );
            j.ticket.0.store(QUEUED, Ordering::Release);
        }
        st.queues[lane.index()].extend(jobs.into_iter().map(|job| Queued { job, since }));
        drop(st);
        // A cheap job may go to either kind of thread: wake one of each (the one that loses the
        // race waits again).
        if n == 1 {
            self.shared.any.notify_one();
            if lane == Lane::Cheap {
                self.shared.cheap.notify_one();
            }
        } else {
            self.shared.any.notify_all();
            if lane == Lane::Cheap {
                self.shared.cheap.notify_all();
            }
        }
        Ok(())
    }

    /// Cancels a job that is still queued in `lane`; returns false when it already runs (or
    /// ran).
    pub fn cancel(&self, lane: Lane, ticket: &Ticket) -> bool {
        let mut st = self.shared.lock();
        if ticket
            .0
            .compare_exchange(QUEUED, CANCELLED, Ordering::AcqRel, Ordering::Acquire)
            .is_err()
        {
            return false;
        }
        st.live[lane.index()] -= 1;
        self.shared.dropped.inc();
        // Keep tombstones bounded when workers are all stuck on long jobs.
        let capacity = self.shared.lane(lane).capacity;
        let queue = &mut st.queues[lane.index()];
        if queue.len() > 2 * capacity + 64 {
            queue.retain(|q| q.job.ticket.0.load(Ordering::Acquire) == QUEUED);
        }
        true
    }

    /// Stops the threads once they finish their jobs; jobs still queued are dropped unrun.
    pub fn close(&self) {
        let mut st = self.shared.lock();
        st.closed = true;
        let dropped: usize = st.queues.iter().map(VecDeque::len).sum();
        for q in &mut st.queues {
            q.clear();
        }
        st.live = [0, 0];
        self.shared.dropped.inc_by(dropped as u64);
        drop(st);
        self.shared.any.notify_all();
        self.shared.cheap.notify_all();
    }

    /// Pending jobs of both lanes (cancelled ones excluded).
    pub fn queued(&self) -> usize {
        self.shared.lock().live.iter().sum()
    }

    /// Pending jobs of `lane` (cancelled ones excluded).
    pub fn queued_in(&self, lane: Lane) -> usize {
        self.shared.lock().live[lane.index()]
    }

    /// What the pool counts of `lane`.
    pub fn lane(&self, lane: Lane) -> &LaneStats {
        self.shared.lane(lane)
    }

    /// The capacity of both lanes.
    pub fn capacity(&self) -> usize {
        self.shared.lanes.iter().map(|l| l.capacity).sum()
    }

    /// Threads running a job now.
    pub fn busy(&self) -> usize {
        self.shared.busy.load(Ordering::Relaxed)
    }

    /// General workers.
    pub fn workers(&self) -> usize {
        self.workers
    }

    /// Threads that run only cheap jobs.
    pub fn reserve(&self) -> usize {
        self.reserve
    }

    /// Threads that take jobs of `lane`.
    pub fn serving(&self, lane: Lane) -> usize {
        match lane {
            Lane::Cheap => self.workers + self.reserve,
            Lane::Heavy => self.workers,
        }
    }

    /// How long every general worker has been on a job: the time since the latest of their
    /// current jobs began; `None` while one waits for work.
    pub fn saturated_for(&self) -> Option<Duration> {
        let mut latest = 0;
        for s in &self.shared.started {
            let since = s.load(Ordering::Relaxed);
            if since == 0 {
                return None;
            }
            latest = latest.max(since);
        }
        let now = self.shared.epoch.elapsed().as_micros() as u64 + 1;
        Some(Duration::from_micros(now.saturating_sub(latest)))
    }

    /// The count of jobs whose closure panicked (caught; the worker went on), to count other
    /// caught panics in too.
    pub fn panics(&self) -> &Counter {
        &self.shared.panics
    }

    /// Registers the pool's counters and histograms (its gauges are read at scrape time, see
    /// `super::stats`).
    pub fn register(&self, registry: &mut Registry) {
        let f = &self.shared.families;
        registry.register(
            "splinetrack_jobs_dropped",
            "Queued jobs dropped unrun (deadline passed, every waiter gone, or shutdown)",
            self.shared.dropped.clone(),
        );
        registry.register(
            "splinetrack_job_panics",
            "Jobs that panicked on a worker (caught; the worker went on)",
            self.shared.panics.clone(),
        );
        registry.register(
            "splinetrack_lane_jobs_started",
            "Jobs of the lane a thread took",
            f.started.clone(),
        );
        registry.register(
            "splinetrack_lane_refused",
            "Requests refused because the lane's queue had no room for their jobs",
            f.refused.clone(),
        );
        registry.register(
            "splinetrack_lane_wait_seconds",
            "How long a job waited in its lane's queue before a thread took it",
            f.wait.clone(),
        );
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        self.close();
    }
}

/// The next live job a thread may take, cheap first; tombstones popped on the way are dropped.
fn take(st: &mut State, heavy_too: bool) -> Option<(Lane, Queued)> {
    let lanes: &[Lane] = if heavy_too {
        &Lane::ALL
    } else {
        &[Lane::Cheap]
    };
    for &lane in lanes {
        while let Some(q) = st.queues[lane.index()].pop_front() {
            if q.job
                .ticket
                .0
                .compare_exchange(QUEUED, RUNNING, Ordering::AcqRel, Ordering::Acquire)
                .is_ok()
            {
                st.live[lane.index()] -= 1;
                return Some((lane, q));
            }
            // a cancelled tombstone: already uncounted
        }
    }
    None
}

/// A thread's loop: general worker `Some(i)`, or a reserve thread (`None`).
fn work(shared: &Shared, general: Option<usize>) {
    let wakeup = if general.is_some() {
        &shared.any
    } else {
        &shared.cheap
    };
    loop {
        let (lane, queued) = {
            let mut st = shared.lock();
            loop {
                if st.closed {
                    return;
                }
                match take(&mut st, general.is_some()) {
                    Some(got) => break got,
                    None => st = wakeup.wait(st).unwrap_or_else(|p| p.into_inner()),
                }
            }
        };
        let stats = shared.lane(lane);
        stats.wait.observe(queued.since.elapsed().as_secs_f64());
        stats.started.inc();
        stats.running.fetch_add(1, Ordering::Relaxed);
        shared.busy.fetch_add(1, Ordering::Relaxed);
        let began = Instant::now();
        if let Some(i) = general {
            let since = shared.epoch.elapsed().as_micros() as u64 + 1;
            shared.started[i].store(since, Ordering::Relaxed);
        }
        if catch_unwind(AssertUnwindSafe(queued.job.run)).is_err() {
            shared.panics.inc();
            tracing::error!("a worker job panicked; the worker goes on");
        }
        if let Some(i) = general {
            shared.started[i].store(0, Ordering::Relaxed);
        }
        stats.run.observe(began.elapsed().as_secs_f64());
        shared.busy.fetch_sub(1, Ordering::Relaxed);
        stats.running.fetch_sub(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc;

    fn pool(workers: usize, reserve: usize, capacity: usize) -> Pool {
        Pool::new(PoolSize {
            workers,
            reserve,
            cheap_capacity: capacity,
            heavy_capacity: capacity,
        })
        .unwrap()
    }

    /// A job that reports it started, then waits until the test lets it finish.
    fn gated(started: mpsc::Sender<()>, gate: mpsc::Receiver<()>) -> Job {
        Job::new(move || {
            let _ = started.send(());
            let _ = gate.recv();
        })
    }

    #[test]
    fn admission_is_all_or_nothing_and_cancel_frees_room() {
        let pool = pool(1, 0, 2);
        let (started_tx, started) = mpsc::channel();
        let (open, gate) = mpsc::channel();
        pool.try_submit(Lane::Cheap, vec![gated(started_tx, gate)])
            .unwrap();
        started.recv().unwrap(); // the worker is now busy
        let (a, b, c) = (Job::new(|| {}), Job::new(|| {}), Job::new(|| {}));
        let ta = a.ticket.clone();
        assert!(pool.try_submit(Lane::Cheap, vec![a, b, c]).is_err());
        assert_eq!(pool.queued(), 0);
        let (a, b) = (Job::new(|| {}), Job::new(|| {}));
        let ta2 = a.ticket.clone();
        pool.try_submit(Lane::Cheap, vec![a, b]).unwrap();
        let full = pool
            .try_submit(Lane::Cheap, vec![Job::new(|| {})])
            .unwrap_err();
        assert_eq!((full.lane, full.queued, full.capacity), (Lane::Cheap, 2, 2));
        // the other lane has its own room
        pool.try_submit(Lane::Heavy, vec![Job::new(|| {})]).unwrap();
        assert_eq!(pool.queued_in(Lane::Heavy), 1);
        assert!(!pool.cancel(Lane::Cheap, &ta), "never queued");
        assert!(pool.cancel(Lane::Cheap, &ta2));
        assert_eq!(pool.queued_in(Lane::Cheap), 1);
        pool.try_submit(Lane::Cheap, vec![Job::new(|| {})]).unwrap();
        assert_eq!(pool.lane(Lane::Cheap).refused.get(), 2);
        open.send(()).unwrap();
    }

    #[test]
    fn cheap_jobs_run_while_heavy_ones_hold_every_worker() {
        let pool = pool(1, 1, 8);
        let (started_tx, started) = mpsc::channel();
        let (open, gate) = mpsc::channel();
        pool.try_submit(Lane::Heavy, vec![gated(started_tx, gate)])
            .unwrap();
        started.recv().unwrap(); // the one general worker is on a heavy job
        let (tx, rx) = mpsc::channel();
        let heavy_tx = tx.clone();
        pool.try_submit(
            Lane::Heavy,
            vec![Job::new(move || heavy_tx.send("heavy").unwrap())],
        )
        .unwrap();
        pool.try_submit(
            Lane::Cheap,
            vec![Job::new(move || tx.send("cheap").unwrap())],
        )
        .unwrap();
        // the reserve thread runs the cheap job; the second heavy one waits for the worker
        assert_eq!(rx.recv().unwrap(), "cheap");
        assert_eq!(pool.queued_in(Lane::Heavy), 1);
        assert_eq!(pool.lane(Lane::Heavy).running.load(Ordering::Relaxed), 1);
        open.send(()).unwrap();
        assert_eq!(rx.recv().unwrap(), "heavy");
        assert_eq!(pool.lane(Lane::Heavy).started.get(), 2);
        assert_eq!(pool.lane(Lane::Cheap).started.get(), 1);
    }

    #[test]
    fn without_a_reserve_cheap_jobs_wait_behind_heavy_ones() {
        let pool = pool(1, 0, 8);
        let (started_tx, started) = mpsc::channel();
        let (open, gate) = mpsc::channel();
        pool.try_submit(Lane::Heavy, vec![gated(started_tx, gate)])
            .unwrap();
        started.recv().unwrap();
        let (tx, rx) = mpsc::channel();
        pool.try_submit(Lane::Cheap, vec![Job::new(move || tx.send(()).unwrap())])
            .unwrap();
        assert_eq!(
            rx.recv_timeout(Duration::from_millis(50)),
            Err(mpsc::RecvTimeoutError::Timeout),
            "no thread is free for it"
        );
        open.send(()).unwrap();
        rx.recv().unwrap();
    }

    #[test]
    fn a_panicking_job_does_not_kill_its_worker() {
        let pool = pool(1, 0, 4);
        let (tx, rx) = mpsc::channel();
        pool.try_submit(Lane::Heavy, vec![Job::new(|| panic!("boom"))])
            .unwrap();
        pool.try_submit(Lane::Heavy, vec![Job::new(move || tx.send(7).unwrap())])
            .unwrap();
        assert_eq!(rx.recv().unwrap(), 7);
        assert_eq!(pool.panics().get(), 1);
    }
}
