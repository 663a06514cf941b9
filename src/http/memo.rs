//! The request-body memo: exact bodies of scenario POSTs already validated, mapped to their id.
//!
//! Validation is a pure function of the body (and of the server's fixed limits), so a body equal,
//! byte for byte, to one validated before has the same id. A repeated POST is then answered from the
//! scenario cache without parsing, validating or hashing the document again. Entries are checked by
//! comparing the whole body (the 64-bit hash only finds the candidate), so a collision is a miss.
//!
//! Bounded: at most [`MEMO_ENTRIES`] bodies of at most [`MEMO_MAX_BODY`] bytes each (16 MiB).

use std::hash::{Hash, Hasher};
use std::sync::Arc;

use axum::body::Bytes;

use crate::service::cache::ClockCache;
use crate::service::metrics::Registry;

pub const MEMO_MAX_BODY: usize = 16 * 1024;
pub const MEMO_ENTRIES: usize = 1024;

#[derive(Clone)]
struct Entry {
    body: Bytes,
    id: Arc<str>,
}

pub struct BodyMemo {
    cache: ClockCache<Entry>,
}

impl BodyMemo {
    /// A memo of at most `entries` bodies (capped at [`MEMO_ENTRIES`]; zero: off).
    pub fn new(entries: usize) -> Self {
        BodyMemo {
            cache: ClockCache::new(entries.min(MEMO_ENTRIES)),
        }
    }

    fn key(body: &[u8]) -> String {
        // SipHash with fixed keys: deterministic; an engineered collision only costs a miss.
        let mut h = std::collections::hash_map::DefaultHasher::new();
        body.hash(&mut h);
        format!("{:016x}", h.finish())
    }

    /// The id of a body validated before, if this exact body is remembered.
    pub fn id_of(&self, body: &[u8]) -> Option<Arc<str>> {
        if body.len() > MEMO_MAX_BODY || self.cache.capacity() == 0 {
            return None;
        }
        self.cache
            .get(&Self::key(body))
            .filter(|e| e.body == body)
            .map(|e| e.id)
    }

    /// Remembers that `body` validated into the scenario `id`. The memo keeps a copy: a request's
    /// own bytes hold their room in the body budget, which a remembered body must not.
    pub fn remember(&self, body: Bytes, id: &str) {
        if body.len() > MEMO_MAX_BODY || self.cache.capacity() == 0 {
            return;
        }
        self.cache.insert(
            Self::key(&body),
            Entry {
                body: Bytes::copy_from_slice(&body),
                id: Arc::from(id),
            },
        );
    }

    /// Registers `splinetrack_body_memo_hits_total` in `registry`, once.
    pub fn register_metrics(&self, registry: &mut Registry) {
        registry.register(
            "splinetrack_body_memo_hits",
            "Scenario POSTs answered from the exact-body memo (no parse, no validation)",
            self.cache.hits.clone(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_exact_body_is_found() {
        let m = BodyMemo::new(8);
        m.remember(Bytes::from_static(b"{\"a\": 1}"), "id-1");
        assert_eq!(m.id_of(b"{\"a\": 1}").as_deref(), Some("id-1"));
        assert_eq!(m.id_of(b"{\"a\":1}"), None);
        let big = vec![b' '; MEMO_MAX_BODY + 1];
        m.remember(Bytes::from(big.clone()), "id-2");
        assert_eq!(m.id_of(&big), None);
    }
}
