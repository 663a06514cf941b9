//! A bounded cache with CLOCK (second-chance) eviction.
//!
//! Why CLOCK and not LRU: an LRU must move an entry to the front on every hit, which needs exclusive
//! access, so every cached request would serialize on one lock. CLOCK's hit only sets the entry's
//! `referenced` bit (an atomic store under a *shared* read lock); eviction sweeps a hand over the
//! slots, clearing bits, and evicts the first entry whose bit is clear. An entry read since the
//! hand last passed survives, so hot entries stay while entries used once go first: new entries
//! start with a clear bit. It approximates LRU closely and is twenty lines, so no crate is needed.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::RwLock;

use super::metrics::Counter;

struct Slot<V> {
    key: String,
    value: V,
    referenced: AtomicBool,
}

struct Inner<V> {
    /// Invariant: `index[slots[i].key] == i` for every slot, and nothing else is in `index`.
    index: HashMap<String, usize>,
    slots: Vec<Slot<V>>,
    hand: usize,
}

/// At most `capacity` entries (zero: caching is off). Values are cloned out (use `Arc`s).
pub struct ClockCache<V> {
    inner: RwLock<Inner<V>>,
    capacity: usize,
    pub hits: Counter,
    pub misses: Counter,
    pub evictions: Counter,
}

/// A cache's counts: handles into metric families, or counters of their own.
#[derive(Debug, Clone, Default)]
pub struct CacheCounters {
    pub hits: Counter,
    pub misses: Counter,
    pub evictions: Counter,
}

impl<V: Clone> ClockCache<V> {
    pub fn new(capacity: usize) -> Self {
        Self::counted(capacity, CacheCounters::default())
    }

    /// A cache that counts its hits, misses and evictions in `counters`.
    pub fn counted(capacity: usize, counters: CacheCounters) -> Self {
        let CacheCounters {
            hits,
            misses,
            evictions,
        } = counters;
        ClockCache {
            inner: RwLock::new(Inner {
                index: HashMap::with_capacity(capacity.min(1 << 16)),
                slots: Vec::with_capacity(capacity.min(1 << 16)),
                hand: 0,
            }),
            capacity,
            hits,
            misses,
            evictions,
        }
    }

    /// The value for `key`, marking it recently used; counts a hit or a miss.
    pub fn get(&self, key: &str) -> Option<V> {
        let found = self.peek(key);
        if found.is_some() {
            self.hits.inc();
        } else {
            self.misses.inc();
        }
        found
    }

    /// Like [`get`](Self::get) without counting (for re-checks of a key just counted).
    pub fn peek(&self, key: &str) -> Option<V> {
        let inner = self.inner.read().unwrap_or_else(|p| p.into_inner());
        let slot = &inner.slots[*inner.index.get(key)?];
        slot.referenced.store(true, Ordering::Relaxed);
        Some(slot.value.clone())
    }

    /// Inserts or replaces; evicts one cold entry when full.
    pub fn insert(&self, key: String, value: V) {
        if self.capacity == 0 {
            return;
        }
        let mut guard = self.inner.write().unwrap_or_else(|p| p.into_inner());
        let inner = &mut *guard;
        if let Some(&i) = inner.index.get(&key) {
            inner.slots[i].value = value;
            inner.slots[i].referenced.store(true, Ordering::Relaxed);
            return;
        }
        let slot = Slot {
            key: key.clone(),
            value,
            referenced: AtomicBool::new(false),
        };
        if inner.slots.len() < self.capacity {
            inner.index.insert(key, inner.slots.len());
            inner.slots.push(slot);
            return;
        }
        // Every bit is cleared on the first pass, so this stops within two passes.
        loop {
            let i = inner.hand;
            inner.hand = (inner.hand + 1) % inner.slots.len();
            if !inner.slots[i].referenced.swap(false, Ordering::Relaxed) {
                let old = std::mem::replace(&mut inner.slots[i], slot);
                inner.index.remove(&old.key);
                inner.index.insert(key, i);
                self.evictions.inc();
                return;
            }
        }
    }

    pub fn len(&self) -> usize {
        self.inner
            .read()
            .unwrap_or_else(|p| p.into_inner())
            .slots
            .len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hot_entry_survives_a_stream_of_cold_ones() {
        let c = ClockCache::new(3);
        c.insert("hot".into(), 0);
        for i in 0..100 {
            assert_eq!(c.get("hot"), Some(0), "evicted at {i}");
            c.insert(format!("cold{i}"), i);
        }
        assert_eq!(c.len(), 3);
        assert_eq!(c.get("cold99"), Some(99));
        assert!(c.get("cold0").is_none());
        assert!(c.evictions.get() >= 97);
    }

    #[test]
    fn replacing_keeps_one_entry_and_zero_capacity_stores_nothing() {
        let c = ClockCache::new(2);
        c.insert("a".into(), 1);
        c.insert("a".into(), 2);
        assert_eq!((c.len(), c.get("a")), (1, Some(2)));
        let off = ClockCache::new(0);
        off.insert("a".into(), 1);
        assert_eq!(off.get("a"), None);
        assert_eq!((off.hits.get(), off.misses.get()), (0, 1));
    }

    #[test]
    fn the_index_stays_consistent_under_churn() {
        let c = ClockCache::new(5);
        for i in 0..1000 {
            c.insert(format!("k{}", i % 17), i);
            if i % 3 == 0 {
                let _ = c.get(&format!("k{}", i % 5));
            }
        }
        let inner = c.inner.read().unwrap();
        assert_eq!(inner.index.len(), inner.slots.len());
        for (k, &i) in &inner.index {
            assert_eq!(&inner.slots[i].key, k);
        }
    }
}
