//! A fixed pool of CPU worker threads (plain `std` threads, never the async runtime's) fed by one
//! bounded FIFO queue.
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

use super::metrics::Counter;

const NEW: u8 = 0;
const QUEUED: u8 = 1;
const RUNNING: u8 = 2;
const CANCELLED: u8 = 3;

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

/// The queue had no room for every job of the request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QueueFull {
    pub queued: usize,
    pub capacity: usize,
    pub wanted: usize,
}

struct State {
    /// May also hold cancelled jobs (tombstones) not yet popped; `live` counts the others.
    queue: VecDeque<Job>,
    /// Invariant: the number of jobs in `queue` whose ticket is `QUEUED`.
    live: usize,
    closed: bool,
}

struct Shared {
    state: Mutex<State>,
    available: Condvar,
    capacity: usize,
    busy: AtomicUsize,
    panics: Counter,
    dropped: Counter,
    /// When each worker began its current job, in microseconds since `epoch` (plus one); 0 while
    /// it waits for a job.
    started: Vec<AtomicU64>,
    epoch: Instant,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic never happens while the lock is held (jobs run outside it), so poisoning would
        // only come from a bug in this file; the state is still consistent then.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Invariant: `workers` threads serve the queue until the pool is closed.
pub struct Pool {
    shared: Arc<Shared>,
    workers: usize,
}

impl Pool {
    /// Starts `workers` (at least one) threads and a queue of `capacity` pending jobs.
    pub fn new(workers: usize, capacity: usize) -> std::io::Result<Pool> {
        let workers = workers.max(1);
        let shared = Arc::new(Shared {
            state: Mutex::new(State {
                queue: VecDeque::with_capacity(capacity.min(1 << 16)),
                live: 0,
                closed: false,
            }),
            available: Condvar::new(),
            capacity,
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
                .spawn(move || work(&shared, i))?;
        }
        Ok(Pool { shared, workers })
    }

    /// Queues every job or, when they do not all fit, none (and returns them dropped).
    pub fn try_submit(&self, jobs: Vec<Job>) -> Result<(), QueueFull> {
        if jobs.is_empty() {
            return Ok(());
        }
        let mut st = self.shared.lock();
        if st.closed || st.live + jobs.len() > self.shared.capacity {
            return Err(QueueFull {
                queued: st.live,
                capacity: self.shared.capacity,
                wanted: jobs.len(),
            });
        }
        st.live += jobs.len();
        let n = jobs.len();
        for j in &jobs {
            debug_assert_eq!(
                j.ticket.0.load(Ordering::Relaxed),
                NEW,
                "a job is submitted once"
            );
            j.ticket.0.store(QUEUED, Ordering::Release);
        }
        st.queue.extend(jobs);
        drop(st);
        if n == 1 {
            self.shared.available.notify_one();
        } else {
            self.shared.available.notify_all();
        }
        Ok(())
    }

    /// Cancels a job that is still queued; returns false when it already runs (or ran).
    pub fn cancel(&self, ticket: &Ticket) -> bool {
        let mut st = self.shared.lock();
        if ticket
            .0
            .compare_exchange(QUEUED, CANCELLED, Ordering::AcqRel, Ordering::Acquire)
            .is_err()
        {
            return false;
        }
        st.live -= 1;
        self.shared.dropped.inc();
        // Keep tombstones bounded when workers are all stuck on long jobs.
        if st.queue.len() > 2 * self.shared.capacity + 64 {
            st.queue
                .retain(|j| j.ticket.0.load(Ordering::Acquire) == QUEUED);
        }
        true
    }

    /// Stops the workers once the queue is empty; jobs still queued are dropped unrun.
    pub fn close(&self) {
        let mut st = self.shared.lock();
        st.closed = true;
        let dropped = st.queue.len();
        st.queue.clear();
        st.live = 0;
        self.shared.dropped.add(dropped as u64);
        drop(st);
        self.shared.available.notify_all();
    }

    /// Pending jobs (cancelled ones excluded).
    pub fn queued(&self) -> usize {
        self.shared.lock().live
    }

    pub fn capacity(&self) -> usize {
        self.shared.capacity
    }

    pub fn busy(&self) -> usize {
        self.shared.busy.load(Ordering::Relaxed)
    }

    pub fn workers(&self) -> usize {
        self.workers
    }

    /// How long every worker has been on a job: the time since the latest of their current
    /// jobs began; `None` while a worker waits for work.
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

    /// Jobs whose closure panicked (caught; the worker went on).
    pub fn panics(&self) -> u64 {
        self.shared.panics.get()
    }

    /// Queued jobs dropped unrun: cancelled (deadline, every waiter gone) or at close.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.get()
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        self.close();
    }
}

fn work(shared: &Shared, me: usize) {
    loop {
        let job = {
            let mut st = shared.lock();
            loop {
                if st.closed {
                    return;
                }
                match st.queue.pop_front() {
                    Some(job) => {
                        if job
                            .ticket
                            .0
                            .compare_exchange(QUEUED, RUNNING, Ordering::AcqRel, Ordering::Acquire)
                            .is_ok()
                        {
                            st.live -= 1;
                            break job;
                        }
                        // a cancelled tombstone: already uncounted
                    }
                    None => {
                        st = shared.available.wait(st).unwrap_or_else(|p| p.into_inner());
                    }
                }
            }
        };
        shared.busy.fetch_add(1, Ordering::Relaxed);
        let since = shared.epoch.elapsed().as_micros() as u64 + 1;
        shared.started[me].store(since, Ordering::Relaxed);
        if catch_unwind(AssertUnwindSafe(job.run)).is_err() {
            shared.panics.inc();
            tracing::error!("a worker job panicked; the worker goes on");
        }
        shared.started[me].store(0, Ordering::Relaxed);
        shared.busy.fetch_sub(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc;

    /// A job that reports it started, then waits until the test lets it finish.
    fn gated(started: mpsc::Sender<()>, gate: mpsc::Receiver<()>) -> Job {
        Job::new(move || {
            let _ = started.send(());
            let _ = gate.recv();
        })
    }

    #[test]
    fn admission_is_all_or_nothing_and_cancel_frees_room() {
        let pool = Pool::new(1, 2).unwrap();
        let (started_tx, started) = mpsc::channel();
        let (open, gate) = mpsc::channel();
        pool.try_submit(vec![gated(started_tx, gate)]).unwrap();
        started.recv().unwrap(); // the worker is now busy
        let (a, b, c) = (Job::new(|| {}), Job::new(|| {}), Job::new(|| {}));
        let ta = a.ticket.clone();
        assert!(pool.try_submit(vec![a, b, c]).is_err());
        assert_eq!(pool.queued(), 0);
        let (a, b) = (Job::new(|| {}), Job::new(|| {}));
        let ta2 = a.ticket.clone();
        pool.try_submit(vec![a, b]).unwrap();
        assert!(pool.try_submit(vec![Job::new(|| {})]).is_err());
        assert!(!pool.cancel(&ta), "never queued");
        assert!(pool.cancel(&ta2));
        assert_eq!(pool.queued(), 1);
        pool.try_submit(vec![Job::new(|| {})]).unwrap();
        open.send(()).unwrap();
    }

    #[test]
    fn a_panicking_job_does_not_kill_its_worker() {
        let pool = Pool::new(1, 4).unwrap();
        let (tx, rx) = mpsc::channel();
        pool.try_submit(vec![Job::new(|| panic!("boom"))]).unwrap();
        pool.try_submit(vec![Job::new(move || tx.send(7).unwrap())])
            .unwrap();
        assert_eq!(rx.recv().unwrap(), 7);
        assert_eq!(pool.panics(), 1);
    }
}
