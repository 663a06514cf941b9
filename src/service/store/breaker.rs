//! The circuit breaker in front of the shared store: after `threshold` consecutive failures it
//! opens and the store is not called for `cooldown`; then one call goes through as a probe (half
//! open): its success closes the breaker, its failure opens it for another cooldown. So a dead
//! store costs each request nothing once the breaker is open, and sharing resumes by itself within
//! a cooldown of the store coming back.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::service::metrics::Counter;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Closed {
        failures: u32,
    },
    Open {
        until: Instant,
    },
    /// One probe is out; other calls are refused until it reports.
    Probing,
}

/// What the breaker lets through.
#[derive(Debug)]
pub struct Breaker {
    state: Mutex<State>,
    threshold: u32,
    cooldown: Duration,
    /// Times the breaker opened.
    pub opened: Counter,
}

/// The breaker's state as `/readyz` and the metrics report it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Health {
    /// Calls go through.
    Closed,
    /// The store failed; calls are skipped until a probe succeeds.
    Open,
}

impl Breaker {
    pub fn new(threshold: u32, cooldown: Duration) -> Breaker {
        Breaker {
            state: Mutex::new(State::Closed { failures: 0 }),
            threshold: threshold.max(1),
            cooldown,
            opened: Counter::default(),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Whether a call may go to the store now (a `true` must be followed by
    /// [`success`](Self::success) or [`failure`](Self::failure)).
    pub fn allow(&self, now: Instant) -> bool {
        let mut s = self.lock();
        match *s {
            State::Closed { .. } => true,
            State::Open { until } if now >= until => {
                *s = State::Probing;
                true
            }
            State::Open { .. } | State::Probing => false,
        }
    }

    pub fn success(&self) {
        *self.lock() = State::Closed { failures: 0 };
    }

    pub fn failure(&self, now: Instant) {
        let mut s = self.lock();
        let next = match *s {
            State::Closed { failures } if failures + 1 < self.threshold => State::Closed {
                failures: failures + 1,
            },
            // a call let through before the breaker opened may fail after it: no new cooldown
            State::Open { until } => State::Open { until },
            _ => {
                self.opened.inc();
                State::Open {
                    until: now + self.cooldown,
                }
            }
        };
        *s = next;
    }

    pub fn health(&self) -> Health {
        match *self.lock() {
            State::Closed { .. } => Health::Closed,
            State::Open { .. } | State::Probing => Health::Open,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_opens_after_the_threshold_and_probes_after_the_cooldown() {
        let b = Breaker::new(3, Duration::from_secs(1));
        let t0 = Instant::now();
        for _ in 0..2 {
            assert!(b.allow(t0));
            b.failure(t0);
        }
        assert_eq!(b.health(), Health::Closed);
        assert!(b.allow(t0));
        b.failure(t0);
        assert_eq!((b.health(), b.opened.get()), (Health::Open, 1));
        assert!(!b.allow(t0 + Duration::from_millis(999)));
        // one probe after the cooldown, the others wait for its verdict
        let t1 = t0 + Duration::from_secs(1);
        assert!(b.allow(t1));
        assert!(!b.allow(t1));
        b.failure(t1);
        assert_eq!(b.opened.get(), 2);
        assert!(!b.allow(t1 + Duration::from_millis(500)));
        let t2 = t1 + Duration::from_secs(1);
        assert!(b.allow(t2));
        b.success();
        assert_eq!(b.health(), Health::Closed);
        assert!(b.allow(t2));
    }

    #[test]
    fn a_success_resets_the_count_of_failures() {
        let b = Breaker::new(2, Duration::from_secs(1));
        let t = Instant::now();
        b.failure(t);
        b.success();
        b.failure(t);
        assert_eq!(b.health(), Health::Closed);
        b.failure(t);
        assert_eq!(b.health(), Health::Open);
    }
}
