//! Cooperative cancellation: a long computation (a decomposition, a plan, a rollout, a scenario's
//! synthesis) polls a [`Cancel`] at bounded intervals — per cell, per agent and every
//! [`POLL_STEPS`] integration steps, per decomposition piece — and stops with [`Cancelled`] once
//! its deadline passed or its owner cancelled it (nobody waits for the answer any more).
//!
//! A `Cancel` is cheap to clone (one `Arc`) and to poll (an atomic load, and a clock read when it
//! has a deadline). [`Cancel::never`] is the default and never fires: library callers that do not
//! need cancellation pass it and pay one branch per poll.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Integration steps (or a unicycle's RK4 substeps) of one agent between two polls of its
/// rollout's [`Cancel`].
pub const POLL_STEPS: u64 = 4096;

/// The computation was cancelled (its deadline passed, or its owner gave up on it); its partial
/// results are dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the computation was cancelled")]
pub struct Cancelled;

#[derive(Debug)]
struct Shared {
    flag: AtomicBool,
    deadline: Option<Instant>,
}

/// Tells a computation when to stop. Clones share one flag: cancelling one cancels all.
#[derive(Debug, Clone, Default)]
pub struct Cancel {
    shared: Option<Arc<Shared>>,
}

impl Cancel {
    /// A token that never fires.
    pub fn never() -> Cancel {
        Cancel { shared: None }
    }

    /// A token that fires when [`cancel`](Self::cancel) is called on it or a clone, or, with a
    /// `deadline`, once that instant has passed.
    pub fn new(deadline: Option<Instant>) -> Cancel {
        Cancel {
            shared: Some(Arc::new(Shared {
                flag: AtomicBool::new(false),
                deadline,
            })),
        }
    }

    /// Fires the token for every clone (no effect on [`Cancel::never`]).
    pub fn cancel(&self) {
        if let Some(s) = &self.shared {
            s.flag.store(true, Ordering::Relaxed);
        }
    }

    /// True once the token fired or its deadline passed.
    pub fn is_cancelled(&self) -> bool {
        match &self.shared {
            None => false,
            Some(s) => {
                s.flag.load(Ordering::Relaxed) || s.deadline.is_some_and(|d| Instant::now() >= d)
            }
        }
    }

    /// `Err(Cancelled)` once the token fired: the poll of a computation, for `?`.
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.is_cancelled() {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_token_fires_for_every_clone_and_at_its_deadline() {
        assert_eq!(Cancel::never().check(), Ok(()));
        Cancel::never().cancel();
        let a = Cancel::new(None);
        let b = a.clone();
        assert!(!b.is_cancelled());
        a.cancel();
        assert_eq!(b.check(), Err(Cancelled));
        let past = Cancel::new(Some(Instant::now()));
        assert!(past.is_cancelled());
        let later = Cancel::new(Some(Instant::now() + Duration::from_secs(3600)));
        assert!(!later.is_cancelled());
    }
}
