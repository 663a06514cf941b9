//! The body budget: how many bytes of request bodies the whole server holds in memory at once.
//!
//! The body limit bounds one body; the budget bounds them all together. A body reserves its
//! declared length (`Content-Length`) before its first byte is read, or, sent chunked, its bytes
//! in steps as they come. A reservation that does not fit waits up to [`BUDGET_WAIT`] for other
//! bodies to be released, then the request gets 503 `overloaded` with `Retry-After`. The
//! reservation is held by the body's bytes ([`Reserved`]) and released when the last reference to
//! them is dropped, whatever the handler does with them.

use std::sync::Arc;
use std::time::Duration;

use axum::body::Bytes;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

/// How long a body waits for room in the budget before its request gets 503.
pub const BUDGET_WAIT: Duration = Duration::from_secs(1);

/// The bytes of request bodies held at once, across all connections.
#[derive(Debug)]
pub struct BodyBudget {
    permits: Arc<Semaphore>,
    total: usize,
}

/// Part of the budget, held until dropped.
#[derive(Debug)]
pub struct Reservation {
    permit: Option<OwnedSemaphorePermit>,
}

impl BodyBudget {
    /// A budget of `total` bytes (at most [`Semaphore::MAX_PERMITS`]).
    pub fn new(total: usize) -> Self {
        let total = total.min(Semaphore::MAX_PERMITS);
        BodyBudget {
            permits: Arc::new(Semaphore::new(total)),
            total,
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
        Reservation { permit: None }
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
}
