//! The store that the replicas of one deployment share (Redis), behind the service's own caches.
//!
//! Each replica keeps its in-process caches ([`super::cache::ClockCache`]) as the first level; this
//! is the second. What goes in: a solved scenario's document, under its id (the hash of its
//! content), and a certified cell's gain, under the cell's key. What comes out is never trusted:
//! every value carries a [`seal`], and what the seal lets through is verified again by its reader
//! (module [`records`]): a scenario must hash to the id it was asked for, a gain must pass the
//! independent check of the asking replica's own cell. A value that fails is dropped and counted,
//! and the work is done again.
//!
//! The store is optional in every sense: no call waits longer than the store timeout; after a few
//! failures in a row the [`breaker`] opens and the replica works alone (its own caches, its own
//! solves) until a probe finds the store back. No request fails because of the store.
//!
//! Keys: `splinetrack:v1:<kind>:<key>`; a format change bumps `v1`, so that replicas of two
//! versions never read each other's values.

pub mod breaker;
pub mod memory;
pub mod records;
pub mod redis;
pub mod seal;

use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::metrics::{
    counter_family, gauges, latency_histogram, Collector, Counter, DescriptorEncoder,
    EncodeLabelSet, Family, Histogram, Registry,
};
use breaker::{Breaker, Health};

/// The prefix of every key, with the format's version.
pub const PREFIX: &str = "splinetrack:v1:";

/// Consecutive failures that open the breaker.
pub const BREAKER_THRESHOLD: u32 = 3;

/// A store call's future.
pub type StoreFuture<'a, T> = Pin<Box<dyn Future<Output = Result<T, StoreError>> + Send + 'a>>;

/// Why a store call gave nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StoreError {
    #[error("the store did not answer within the store timeout")]
    Timeout,
    #[error("the store is unavailable (its breaker is open)")]
    Unavailable,
    #[error("the store failed: {0}")]
    Failed(String),
}

/// A key-value engine several processes share: full keys, opaque values.
pub trait Backend: Send + Sync + 'static {
    /// The values of `keys`, in order (`None`: absent or expired).
    /// The values of `keys`, in order; a value over `max_bytes` is not read
    /// ([`Fetched::TooLarge`]), so that nothing another process wrote can make this one hold more.
    fn get_many<'a>(
        &'a self,
        keys: &'a [String],
        max_bytes: usize,
    ) -> StoreFuture<'a, Vec<Fetched>>;
    /// Sets `key` to `value`, expiring after `ttl`.
    fn put<'a>(&'a self, key: &'a str, value: &'a [u8], ttl: Duration) -> StoreFuture<'a, ()>;
    /// Takes the lock `key` with `token` for `ttl` unless someone holds it: true when taken.
    fn lock<'a>(&'a self, key: &'a str, token: &'a str, ttl: Duration) -> StoreFuture<'a, bool>;
    /// Releases the lock `key` if it is still `token`'s.
    fn unlock<'a>(&'a self, key: &'a str, token: &'a str) -> StoreFuture<'a, ()>;
    /// Whether the store answers.
    fn ping(&self) -> StoreFuture<'_, ()>;
    /// Where the store is, for logs (no password).
    fn describe(&self) -> String;
}

/// One value as a backend read it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Fetched {
    Missing,
    /// Over the reader's `max_bytes`: left unread.
    TooLarge {
        bytes: u64,
    },
    Value(Vec<u8>),
}

/// The largest value a replica reads back: a scenario's document (at most a request body,
/// 8 MiB by default) sealed, with room to spare. Larger values are not read, and are refused.
pub const MAX_VALUE_BYTES: usize = 16 << 20;

/// What is stored. Each kind has its own keys and its own verification.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// A solved scenario's document, under its id.
    Scenario,
    /// A certified cell's gain, under the cell's key.
    Cell,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Scenario => "scenario",
            Kind::Cell => "cell",
        }
    }

    const ALL: [Kind; 2] = [Kind::Scenario, Kind::Cell];
}

/// How the shared store is used.
#[derive(Debug, Clone, PartialEq)]
pub struct StoreSettings {
    /// How long a value lives in the store.
    pub ttl: Duration,
    /// The longest any store call may take, connecting included.
    pub timeout: Duration,
    /// How long the breaker keeps the store uncalled after it opened.
    pub cooldown: Duration,
    /// How long a replica waits for another replica that is solving the same cell before it
    /// solves the cell itself.
    pub lock_wait: Duration,
    /// The seal's key (HMAC): the same on every replica of a deployment.
    pub secret: Option<Vec<u8>>,
}

pub const DEFAULT_STORE_TTL_S: u64 = 24 * 3600;
pub const DEFAULT_STORE_TIMEOUT_MS: u64 = 50;
pub const DEFAULT_STORE_COOLDOWN_MS: u64 = 1000;
pub const DEFAULT_STORE_LOCK_WAIT_MS: u64 = 2000;

impl Default for StoreSettings {
    fn default() -> Self {
        StoreSettings {
            ttl: Duration::from_secs(DEFAULT_STORE_TTL_S),
            timeout: Duration::from_millis(DEFAULT_STORE_TIMEOUT_MS),
            cooldown: Duration::from_millis(DEFAULT_STORE_COOLDOWN_MS),
            lock_wait: Duration::from_millis(DEFAULT_STORE_LOCK_WAIT_MS),
            secret: None,
        }
    }
}

/// The outcome of a read, a call or a lock, as the store's series label it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// Found, with an intact seal.
    Hit,
    Miss,
    Error,
    Timeout,
    /// Not made: the breaker was open.
    Skipped,
    /// The lock was taken: this replica solves.
    Taken,
    /// Another replica holds the lock: this one waits for its result.
    Held,
}

impl Outcome {
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Hit => "hit",
            Outcome::Miss => "miss",
            Outcome::Error => "error",
            Outcome::Timeout => "timeout",
            Outcome::Skipped => "skipped",
            Outcome::Taken => "taken",
            Outcome::Held => "held",
        }
    }
}

crate::label_value!(Kind, Outcome);

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct ReadLabels {
    kind: Kind,
    outcome: Outcome,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct KindLabels {
    kind: Kind,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct OutcomeLabels {
    outcome: Outcome,
}

/// Outcomes of store calls, for the metrics: families, and handles into them.
#[derive(Debug)]
struct Stats {
    reads: Family<ReadLabels, Counter>,
    hits: [Counter; 2],
    misses: [Counter; 2],
    puts: Counter,
    calls: Family<OutcomeLabels, Counter>,
    errors: Counter,
    timeouts: Counter,
    skipped: Counter,
    /// Values refused by their seal or by their reader's verification, per kind.
    rejected_family: Family<KindLabels, Counter>,
    rejected: [Counter; 2],
    locks: Family<OutcomeLabels, Counter>,
    locks_taken: Counter,
    locks_waited: Counter,
    seconds: Histogram,
}

impl Default for Stats {
    fn default() -> Self {
        let reads = counter_family(Kind::ALL.into_iter().flat_map(|kind| {
            [Outcome::Hit, Outcome::Miss].map(|outcome| ReadLabels { kind, outcome })
        }));
        let read = |kind, outcome| reads.get_or_create_owned(&ReadLabels { kind, outcome });
        let calls = counter_family(
            [Outcome::Error, Outcome::Timeout, Outcome::Skipped]
                .map(|outcome| OutcomeLabels { outcome }),
        );
        let call = |outcome| calls.get_or_create_owned(&OutcomeLabels { outcome });
        let rejected_family = counter_family(Kind::ALL.map(|kind| KindLabels { kind }));
        let locks = counter_family(
            [Outcome::Taken, Outcome::Held].map(|outcome| OutcomeLabels { outcome }),
        );
        let lock = |outcome| locks.get_or_create_owned(&OutcomeLabels { outcome });
        Stats {
            hits: Kind::ALL.map(|k| read(k, Outcome::Hit)),
            misses: Kind::ALL.map(|k| read(k, Outcome::Miss)),
            puts: Counter::default(),
            errors: call(Outcome::Error),
            timeouts: call(Outcome::Timeout),
            skipped: call(Outcome::Skipped),
            rejected: Kind::ALL
                .map(|kind| rejected_family.get_or_create_owned(&KindLabels { kind })),
            locks_taken: lock(Outcome::Taken),
            locks_waited: lock(Outcome::Held),
            seconds: latency_histogram(),
            reads,
            calls,
            rejected_family,
            locks,
        }
    }
}

fn index(kind: Kind) -> usize {
    kind as usize
}

/// The shared store as the service uses it: keys, seals, timeouts, the breaker and the metrics
/// over a [`Backend`].
pub struct SharedStore {
    backend: Arc<dyn Backend>,
    settings: StoreSettings,
    breaker: Breaker,
    stats: Stats,
    /// For calls from worker threads, which are not on the async runtime.
    runtime: tokio::runtime::Handle,
}

/// The state of the store for `/readyz`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StoreState {
    Up,
    /// Its breaker is open: this replica works alone.
    Down,
}

impl SharedStore {
    /// Must be made on the async runtime.
    pub fn new(backend: Arc<dyn Backend>, settings: StoreSettings) -> SharedStore {
        SharedStore {
            breaker: Breaker::new(BREAKER_THRESHOLD, settings.cooldown),
            backend,
            settings,
            stats: Stats::default(),
            runtime: tokio::runtime::Handle::current(),
        }
    }

    pub fn settings(&self) -> &StoreSettings {
        &self.settings
    }

    pub fn describe(&self) -> String {
        self.backend.describe()
    }

    pub fn state(&self) -> StoreState {
        match self.breaker.health() {
            Health::Closed => StoreState::Up,
            Health::Open => StoreState::Down,
        }
    }

    fn full_key(kind: Kind, key: &str) -> String {
        format!("{PREFIX}{}:{key}", kind.name())
    }

    /// One backend call through the breaker and the timeout, timed and counted.
    async fn call<'a, T>(&'a self, fut: StoreFuture<'a, T>) -> Result<T, StoreError> {
        let started = Instant::now();
        if !self.breaker.allow(started) {
            self.stats.skipped.inc();
            return Err(StoreError::Unavailable);
        }
        let out = match tokio::time::timeout(self.settings.timeout, fut).await {
            Ok(r) => r,
            Err(_) => Err(StoreError::Timeout),
        };
        self.stats.seconds.observe(started.elapsed().as_secs_f64());
        match &out {
            Ok(_) => self.breaker.success(),
            Err(e) => {
                match e {
                    StoreError::Timeout => self.stats.timeouts.inc(),
                    _ => self.stats.errors.inc(),
                };
                self.breaker.failure(Instant::now());
                tracing::debug!(error = %e, store = %self.backend.describe(), "a store call failed");
            }
        }
        out
    }

    /// The unsealed bodies of `keys` of `kind`, in order: `None` for a key absent, or whose value
    /// fails its seal (counted as rejected). The caller verifies what it gets (see [`records`])
    /// and reports a failure with [`reject`](Self::reject).
    pub async fn get_many(
        &self,
        kind: Kind,
        keys: &[&str],
    ) -> Result<Vec<Option<Vec<u8>>>, StoreError> {
        let full: Vec<String> = keys.iter().map(|k| Self::full_key(kind, k)).collect();
        let values = self
            .call(self.backend.get_many(&full, MAX_VALUE_BYTES))
            .await?;
        let secret = self.settings.secret.as_deref();
        Ok(values
            .into_iter()
            .zip(&full)
            .map(|(v, key)| {
                let v = match v {
                    Fetched::Value(v) => v,
                    Fetched::Missing => {
                        self.stats.misses[index(kind)].inc();
                        return None;
                    }
                    Fetched::TooLarge { bytes } => {
                        self.reject(
                            kind,
                            &format!("it is {bytes} bytes, over {MAX_VALUE_BYTES}"),
                        );
                        return None;
                    }
                };
                match seal::open(secret, key, &v) {
                    Some(body) => {
                        self.stats.hits[index(kind)].inc();
                        Some(body.to_vec())
                    }
                    None => {
                        self.reject(kind, "its seal does not match");
                        None
                    }
                }
            })
            .collect())
    }

    /// Counts a value of `kind` that failed its verification (it is then not used).
    pub fn reject(&self, kind: Kind, why: &str) {
        self.stats.rejected[index(kind)].inc();
        tracing::warn!(
            kind = kind.name(),
            why,
            "a value from the shared store was refused"
        );
    }

    /// Stores `body` under `key` of `kind`, sealed, with the store's time to live.
    pub async fn put(&self, kind: Kind, key: &str, body: &[u8]) -> Result<(), StoreError> {
        let full = Self::full_key(kind, key);
        let value = seal::seal(self.settings.secret.as_deref(), &full, body);
        self.call(self.backend.put(&full, &value, self.settings.ttl))
            .await?;
        self.stats.puts.inc();
        Ok(())
    }

    /// [`put`](Self::put) in the background: the caller does not wait. The outcome is counted,
    /// and `written` (when given) is set once the write succeeded, so that a caller can write
    /// again what a store that was away never received.
    pub fn put_later(
        self: &Arc<Self>,
        kind: Kind,
        key: String,
        body: Vec<u8>,
        written: Option<Arc<AtomicBool>>,
    ) {
        if self.state() == StoreState::Down {
            self.stats.skipped.inc();
            return;
        }
        let store = self.clone();
        self.runtime.spawn(async move {
            if store.put(kind, &key, &body).await.is_ok() {
                if let Some(w) = written {
                    w.store(true, Ordering::Release);
                }
            }
        });
    }

    /// Takes the solve lock of `key` of `kind` for `ttl`: `Ok(Some(token))` when this caller
    /// now holds it, `Ok(None)` when another holds it.
    pub async fn lock(
        &self,
        kind: Kind,
        key: &str,
        ttl: Duration,
    ) -> Result<Option<String>, StoreError> {
        let full = format!("{PREFIX}lock:{}:{key}", kind.name());
        let token = lock_token();
        if self.call(self.backend.lock(&full, &token, ttl)).await? {
            self.stats.locks_taken.inc();
            Ok(Some(token))
        } else {
            self.stats.locks_waited.inc();
            Ok(None)
        }
    }

    /// Releases a lock taken with [`lock`](Self::lock), in the background.
    pub fn unlock_later(self: &Arc<Self>, kind: Kind, key: &str, token: String) {
        let full = format!("{PREFIX}lock:{}:{key}", kind.name());
        let store = self.clone();
        self.runtime.spawn(async move {
            let _ = store.call(store.backend.unlock(&full, &token)).await;
        });
    }

    /// Pings the store every `every` for as long as `store` lives, so that the breaker (and
    /// `/readyz`) learns that the store went away, or came back, without waiting for traffic.
    pub fn monitor(store: &Arc<SharedStore>, every: Duration) {
        let weak = Arc::downgrade(store);
        store.runtime.spawn(async move {
            loop {
                tokio::time::sleep(every).await;
                let Some(store) = weak.upgrade() else {
                    return;
                };
                let _ = store.call(store.backend.ping()).await;
            }
        });
    }

    /// Runs `fut` to completion from a worker thread, which is not on the runtime; `None` on a
    /// runtime thread (where blocking is not allowed: the caller goes on without the store).
    pub fn block_on<T>(&self, fut: impl Future<Output = T>) -> Option<T> {
        if tokio::runtime::Handle::try_current().is_ok() {
            return None;
        }
        Some(self.runtime.block_on(fut))
    }

    /// Registers the store's series in `registry`, once.
    pub fn register_metrics(self: &Arc<Self>, registry: &mut Registry) {
        let s = &self.stats;
        registry.register(
            "splinetrack_store_reads",
            "Values asked of the shared store, by kind and outcome (hit: found with an intact seal)",
            s.reads.clone(),
        );
        registry.register(
            "splinetrack_store_rejected",
            "Values from the shared store refused by their seal or their verification (not used; the work was done again)",
            s.rejected_family.clone(),
        );
        registry.register(
            "splinetrack_store_calls",
            "Shared store calls by outcome: error and timeout count toward the breaker; skipped: not made, the breaker being open",
            s.calls.clone(),
        );
        registry.register(
            "splinetrack_store_writes",
            "Values written to the shared store",
            s.puts.clone(),
        );
        registry.register(
            "splinetrack_store_locks",
            "Solve locks asked of the shared store: taken (this replica solves), or held by another replica (this one waits for its result)",
            s.locks.clone(),
        );
        registry.register(
            "splinetrack_store_call_duration_seconds",
            "Wall time of one shared store call (bounded by the store timeout)",
            s.seconds.clone(),
        );
        registry.register(
            "splinetrack_store_breaker_opened",
            "Times the store's breaker opened",
            self.breaker.opened.clone(),
        );
        registry.register_collector(Box::new(BreakerGauge(Arc::downgrade(self))));
    }
}

/// `splinetrack_store_breaker_open`, read at scrape time.
struct BreakerGauge(std::sync::Weak<SharedStore>);

impl std::fmt::Debug for BreakerGauge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BreakerGauge")
    }
}

impl Collector for BreakerGauge {
    fn encode(&self, mut encoder: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        let Some(store) = self.0.upgrade() else {
            return Ok(());
        };
        gauges::one(
            &mut encoder,
            "splinetrack_store_breaker_open",
            "1 while the store's breaker is open (the replica works alone), else 0.",
            u64::from(store.state() == StoreState::Down),
        )
    }
}

/// A lock's token: unique to one holder (process, time and a counter).
fn lock_token() -> String {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    format!(
        "{}-{nanos}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    )
}

#[cfg(test)]
mod tests {
    use super::memory::MemoryBackend;
    use super::*;

    fn store(backend: Arc<MemoryBackend>, secret: Option<&[u8]>) -> SharedStore {
        SharedStore::new(
            backend,
            StoreSettings {
                secret: secret.map(<[u8]>::to_vec),
                cooldown: Duration::from_millis(200),
                ..StoreSettings::default()
            },
        )
    }

    #[tokio::test]
    async fn values_come_back_sealed_and_tampered_ones_do_not() {
        let backend = Arc::new(MemoryBackend::new());
        let s = Arc::new(store(backend.clone(), Some(b"k")));
        let mut registry = Registry::default();
        s.register_metrics(&mut registry);
        s.put(Kind::Scenario, "abc", b"doc").await.unwrap();
        let got = s.get_many(Kind::Scenario, &["abc", "nope"]).await.unwrap();
        assert_eq!(got, vec![Some(b"doc".to_vec()), None]);
        // the same key of the other kind is another key
        assert_eq!(s.get_many(Kind::Cell, &["abc"]).await.unwrap(), vec![None]);
        for key in backend.keys() {
            backend.overwrite(&key, b"st1:0000\nforged".to_vec());
        }
        assert_eq!(
            s.get_many(Kind::Scenario, &["abc"]).await.unwrap(),
            vec![None]
        );
        let mut text = String::new();
        crate::service::metrics::encode(&registry, &mut text);
        assert!(
            text.contains("splinetrack_store_rejected_total{kind=\"scenario\"} 1\n"),
            "{text}"
        );
        assert!(
            text.contains("splinetrack_store_breaker_open 0\n"),
            "{text}"
        );
    }

    #[tokio::test]
    async fn a_failing_store_opens_the_breaker_and_a_probe_closes_it() {
        let backend = Arc::new(MemoryBackend::new());
        let s = store(backend.clone(), None);
        backend.set_down(true);
        for _ in 0..BREAKER_THRESHOLD {
            assert!(matches!(
                s.get_many(Kind::Cell, &["a"]).await,
                Err(StoreError::Failed(_))
            ));
        }
        assert_eq!(s.state(), StoreState::Down);
        // open: not even tried
        assert_eq!(
            s.get_many(Kind::Cell, &["a"]).await,
            Err(StoreError::Unavailable)
        );
        backend.set_down(false);
        tokio::time::sleep(Duration::from_millis(250)).await;
        assert_eq!(s.get_many(Kind::Cell, &["a"]).await, Ok(vec![None]));
        assert_eq!(s.state(), StoreState::Up);
    }

    #[tokio::test]
    async fn a_lock_is_held_once_until_released() {
        let backend = Arc::new(MemoryBackend::new());
        let s = Arc::new(store(backend, None));
        let ttl = Duration::from_secs(5);
        let token = s.lock(Kind::Cell, "c", ttl).await.unwrap().expect("free");
        assert_eq!(s.lock(Kind::Cell, "c", ttl).await, Ok(None));
        s.unlock_later(Kind::Cell, "c", token);
        for _ in 0..100 {
            if let Ok(Some(t)) = s.lock(Kind::Cell, "c", ttl).await {
                assert!(!t.is_empty());
                return;
            }
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        panic!("the released lock was never free again");
    }
}
