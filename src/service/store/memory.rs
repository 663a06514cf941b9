//! The store in this process's memory: the engine behind the shared store's own tests, and a
//! stand-in that can be made to fail (as a store that went away does) or to hold any bytes (as a
//! store someone else wrote to does).

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use super::{Backend, Fetched, StoreError, StoreFuture};

#[derive(Debug, Default)]
pub struct MemoryBackend {
    entries: Mutex<HashMap<String, (Vec<u8>, Instant)>>,
    down: AtomicBool,
}

impl MemoryBackend {
    pub fn new() -> MemoryBackend {
        MemoryBackend::default()
    }

    /// From now on every call fails (`true`) or works again (`false`).
    pub fn set_down(&self, down: bool) {
        self.down.store(down, Ordering::Release);
    }

    /// Every live key.
    pub fn keys(&self) -> Vec<String> {
        let now = Instant::now();
        let map = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        map.iter()
            .filter(|(_, (_, until))| *until > now)
            .map(|(k, _)| k.clone())
            .collect()
    }

    /// Writes `value` under `key` as another process could.
    pub fn overwrite(&self, key: &str, value: Vec<u8>) {
        let until = Instant::now() + Duration::from_secs(3600);
        let mut map = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        map.insert(key.to_string(), (value, until));
    }

    fn check(&self) -> Result<(), StoreError> {
        if self.down.load(Ordering::Acquire) {
            Err(StoreError::Failed("the memory store is set down".into()))
        } else {
            Ok(())
        }
    }
}

impl Backend for MemoryBackend {
    fn get_many<'a>(
        &'a self,
        keys: &'a [String],
        max_bytes: usize,
    ) -> StoreFuture<'a, Vec<Fetched>> {
        Box::pin(async move {
            self.check()?;
            let now = Instant::now();
            let map = self.entries.lock().unwrap_or_else(|p| p.into_inner());
            Ok(keys
                .iter()
                .map(|k| match map.get(k).filter(|(_, until)| *until > now) {
                    None => Fetched::Missing,
                    Some((v, _)) if v.len() > max_bytes => Fetched::TooLarge {
                        bytes: v.len() as u64,
                    },
                    Some((v, _)) => Fetched::Value(v.clone()),
                })
                .collect())
        })
    }

    fn put<'a>(&'a self, key: &'a str, value: &'a [u8], ttl: Duration) -> StoreFuture<'a, ()> {
        Box::pin(async move {
            self.check()?;
            let mut map = self.entries.lock().unwrap_or_else(|p| p.into_inner());
            map.insert(key.to_string(), (value.to_vec(), Instant::now() + ttl));
            Ok(())
        })
    }

    fn lock<'a>(&'a self, key: &'a str, token: &'a str, ttl: Duration) -> StoreFuture<'a, bool> {
        Box::pin(async move {
            self.check()?;
            let now = Instant::now();
            let mut map = self.entries.lock().unwrap_or_else(|p| p.into_inner());
            if map.get(key).is_some_and(|(_, until)| *until > now) {
                return Ok(false);
            }
            map.insert(key.to_string(), (token.as_bytes().to_vec(), now + ttl));
            Ok(true)
        })
    }

    fn unlock<'a>(&'a self, key: &'a str, token: &'a str) -> StoreFuture<'a, ()> {
        Box::pin(async move {
            self.check()?;
            let mut map = self.entries.lock().unwrap_or_else(|p| p.into_inner());
            if map.get(key).is_some_and(|(v, _)| v == token.as_bytes()) {
                map.remove(key);
            }
            Ok(())
        })
    }

    fn ping(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move { self.check() })
    }

    fn describe(&self) -> String {
        "memory".into()
    }
}
