//! The body budget: how many bytes of request bodies the whole server holds in memory at once.
//!
//! The body limit bounds one body; the budget bounds them all together. A body reserves its
//! declared length (`Content-Length`) before its first byte is read, or, sent chunked, its bytes
//! in steps as they come. A reservation that does not fit waits up to [`BUDGET_WAIT`] for other
//! bodies to be released, then the request gets 503 `overloaded` with `Retry-After`. The
//! reservation is held by the body's bytes ([`Reserved`]) and released when the last reference to
//! them is dropped, whatever the handler does with them.
//!
//! Grids being read take their room from the same budget ([`BodyBudget::wait_for`]), without
//! queueing in front of the bodies: a large grid that waits for room must not hold back a small
//! body that fits.

use std::sync::Arc;
use std::time::Duration;

use axum::body::Bytes;
use tokio::sync::{Notify, OwnedSemaphorePermit, Semaphore};

/// How long a body waits for room in the budget before its request gets 503.
pub const BUDGET_WAIT: Duration = Duration::from_secs(1);

/// The bytes of request bodies held at once, across all connections.
#[derive(Debug)]
pub struct BodyBudget {
    permits: Arc<Semaphore>,
    total: usize,
    /// Woken whenever a reservation gives its room back.
    freed: Arc<Notify>,
}

/// Part of the budget, held until dropped.
#[derive(Debug)]
pub struct Reservation {
    permit: Option<OwnedSemaphorePermit>,
    freed: Arc<Notify>,
}

impl Drop for Reservation {
    fn drop(&mut self) {
        if self.permit.take().is_some() {
            self.freed.notify_waiters();
        }
    }
}

impl BodyBudget {
    /// A budget of `total` bytes (at most [`Semaphore::MAX_PERMITS`]).
    pub fn new(total: usize) -> Self {
        let total = total.min(Semaphore::MAX_PERMITS);
        BodyBudget {
            permits: Arc::new(Semaphore::new(total)),
            total,
            freed: Arc::new(Notify::new()),
        }
    }

    pub fn total(&self) -> usize {
        self.total
    }

    /// Bytes reserved now.
    pub fn in_use(&self) -> usize {
        self.total.saturating_sub(self.permits.available_permits())
    }

    /// An empty reservation, to grow.
    pub fn none(&self) -> Reservation {
        Reservation {
            permit: None,
            freed: self.freed.clone(),
        }
    }

    /// A reservation of `bytes`, waiting until `wait` passes for them to be free, without taking
    /// a place in the queue of the bodies' reservations: a waiting grid does not hold back a
    /// body that fits. `None` when they did not become free in time.
    pub async fn wait_for(&self, bytes: usize, wait: Duration) -> Option<Reservation> {
        let n = u32::try_from(bytes).ok()?;
        let until = tokio::time::Instant::now() + wait;
        loop {
            // registered before the attempt, so that a release in between is not missed
            let freed = self.freed.notified();
            tokio::pin!(freed);
            freed.as_mut().enable();
            if let Ok(permit) = self.permits.clone().try_acquire_many_owned(n) {
                return Some(Reservation {
                    permit: Some(permit),
                    freed: self.freed.clone(),
                });
            }
            if tokio::time::timeout_at(until, freed).await.is_err() {
                return None;
            }
        }
    }

    /// Adds `bytes` to `r`, waiting until `wait` passes for them to be free; false when they did
    /// not become free in time (`r` is unchanged then).
    pub async fn grow(&self, r: &mut Reservation, bytes: usize, wait: Duration) -> bool {
        if bytes == 0 {
            return true;
        }
        let Ok(n) = u32::try_from(bytes) else {
            return false;
        };
        let acquire = self.permits.clone().acquire_many_owned(n);
        match tokio::time::timeout(wait, acquire).await {
            Ok(Ok(permit)) => {
                match &mut r.permit {
                    Some(held) => held.merge(permit),
                    None => r.permit = Some(permit),
                }
                true
            }
            // closed (never: the semaphore is never closed) or timed out
            _ => false,
        }
    }
}

impl Reservation {
    /// Bytes reserved.
    pub fn bytes(&self) -> usize {
        self.permit
            .as_ref()
            .map_or(0, OwnedSemaphorePermit::num_permits)
    }
}

/// A body's bytes with the reservation that holds their room in the budget.
pub struct Reserved {
    pub bytes: Bytes,
    pub reservation: Reservation,
}

impl AsRef<[u8]> for Reserved {
    fn as_ref(&self) -> &[u8] {
        &self.bytes
    }
}

impl Reserved {
    /// The bytes, holding the reservation until the last of their clones is dropped.
    pub fn into_bytes(self) -> Bytes {
        if self.reservation.bytes() == 0 {
            return self.bytes;
        }
        Bytes::from_owner(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn reservations_are_released_with_the_last_clone_of_their_bytes() {
        let budget = BodyBudget::new(100);
        let mut r = budget.none();
        assert!(budget.grow(&mut r, 60, Duration::ZERO).await);
        assert!(budget.grow(&mut r, 30, Duration::ZERO).await);
        assert_eq!((r.bytes(), budget.in_use()), (90, 90));
        let mut other = budget.none();
        assert!(!budget.grow(&mut other, 20, Duration::from_millis(1)).await);
        assert_eq!(other.bytes(), 0);
        let bytes = Reserved {
            bytes: Bytes::from_static(b"abc"),
            reservation: r,
        }
        .into_bytes();
        let clone = bytes.clone();
        drop(bytes);
        assert_eq!(budget.in_use(), 90);
        drop(clone);
        assert_eq!(budget.in_use(), 0);
        assert!(budget.grow(&mut other, 100, Duration::ZERO).await);
        assert!(!budget.grow(&mut other, usize::MAX, Duration::ZERO).await);
    }

    #[tokio::test]
    async fn a_waiting_grid_takes_room_when_it_is_freed_and_holds_back_no_body() {
        let budget = std::sync::Arc::new(BodyBudget::new(100));
        let mut held = budget.none();
        assert!(budget.grow(&mut held, 70, Duration::ZERO).await);
        // 50 do not fit: the grid waits...
        let waiting = {
            let budget = budget.clone();
            tokio::spawn(async move { budget.wait_for(50, Duration::from_secs(10)).await })
        };
        tokio::time::sleep(Duration::from_millis(20)).await;
        // ...and a body of 30, which fits, is not queued behind it
        let mut body = budget.none();
        assert!(budget.grow(&mut body, 30, Duration::ZERO).await);
        drop(body);
        // the holder goes: the grid gets its room
        drop(held);
        let room = waiting.await.unwrap().expect("room once freed");
        assert_eq!((room.bytes(), budget.in_use()), (50, 50));
        // and one that never comes free in time is refused
        assert!(budget
            .wait_for(60, Duration::from_millis(20))
            .await
            .is_none());
        drop(room);
        assert_eq!(budget.in_use(), 0);
    }
}
