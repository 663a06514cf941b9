//! The shared store on Redis, through redis-rs's tokio connection manager: one multiplexed
//! connection per process, re-established by the manager after an error. Every command is bounded
//! by the response timeout given here (the façade bounds each call again, the connection included).

use std::time::Duration;

use redis::aio::{ConnectionManager, ConnectionManagerConfig};
use redis::{Client, IntoConnectionInfo, Script};

use super::{Backend, Fetched, StoreError, StoreFuture};

/// Reads `KEYS`, each only when it is at most `ARGV[1]` bytes: its value, its length (an integer)
/// when it is longer, `false` (nil) when it is missing or not a string. One round trip, and a
/// value over the limit never crosses the connection.
const GET_CAPPED: &str = r#"
local out = {}
for i, k in ipairs(KEYS) do
  local n = redis.pcall('STRLEN', k)
  if type(n) ~= 'number' or n == 0 then
    out[i] = false
  elseif n > tonumber(ARGV[1]) then
    out[i] = n
  else
    out[i] = redis.call('GET', k)
  end
end
return out
"#;

/// Deletes a lock only while it is still the caller's (its token), in one step.
const UNLOCK: &str =
    "if redis.call('get', KEYS[1]) == ARGV[1] then return redis.call('del', KEYS[1]) else return 0 end";

pub struct RedisBackend {
    conn: ConnectionManager,
    get_capped: Script,
    unlock: Script,
    /// The URL without its password, for logs.
    shown: String,
}

impl RedisBackend {
    /// A backend for `url` (`redis://` or `rediss://host:port/db`, a password in the URL or in
    /// `password`). It connects lazily: a store that is down at start is not an error, only
    /// unavailable until it comes up.
    pub fn connect(
        url: &str,
        password: Option<&str>,
        timeout: Duration,
    ) -> Result<RedisBackend, String> {
        let shown = hide_password(url);
        let mut info = url
            .into_connection_info()
            .map_err(|e| format!("the store URL {shown} is not a Redis URL: {e}"))?;
        if let Some(p) = password.filter(|p| !p.is_empty()) {
            let redis = info.redis_settings().clone().set_password(p);
            info = info.set_redis_settings(redis);
        }
        let client = Client::open(info).map_err(|e| format!("the store URL {shown}: {e}"))?;
        let config = ConnectionManagerConfig::new()
            .set_response_timeout(Some(timeout))
            // a connection (TLS included) may take longer than one command
            .set_connection_timeout(Some(timeout.max(Duration::from_millis(250))))
            .set_number_of_retries(1)
            .set_min_delay(Duration::from_millis(50))
            .set_max_delay(Duration::from_millis(500));
        let conn = ConnectionManager::new_lazy_with_config(client, config)
            .map_err(|e| format!("the store at {shown}: {e}"))?;
        Ok(RedisBackend {
            conn,
            get_capped: Script::new(GET_CAPPED),
            unlock: Script::new(UNLOCK),
            shown,
        })
    }
}

/// `redis://user:secret@host` shown as `redis://user:***@host`.
fn hide_password(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    match rest.split_once('@') {
        Some((auth, host)) => match auth.split_once(':') {
            Some((user, _)) => format!("{scheme}://{user}:***@{host}"),
            None => format!("{scheme}://***@{host}"),
        },
        None => url.to_string(),
    }
}

fn failed(e: redis::RedisError) -> StoreError {
    if e.is_timeout() {
        StoreError::Timeout
    } else {
        StoreError::Failed(e.to_string())
    }
}

impl Backend for RedisBackend {
    fn get_many<'a>(
        &'a self,
        keys: &'a [String],
        max_bytes: usize,
    ) -> StoreFuture<'a, Vec<Fetched>> {
        Box::pin(async move {
            if keys.is_empty() {
                return Ok(Vec::new());
            }
            let mut conn = self.conn.clone();
            let mut call = self.get_capped.prepare_invoke();
            for k in keys {
                call.key(k);
            }
            let values: Vec<redis::Value> = call
                .arg(max_bytes)
                .invoke_async(&mut conn)
                .await
                .map_err(failed)?;
            if values.len() != keys.len() {
                return Err(StoreError::Failed(format!(
                    "{} values for {} keys",
                    values.len(),
                    keys.len()
                )));
            }
            Ok(values
                .into_iter()
                .map(|v| match v {
                    redis::Value::BulkString(b) => Fetched::Value(b),
                    redis::Value::Int(n) => Fetched::TooLarge {
                        bytes: n.max(0) as u64,
                    },
                    _ => Fetched::Missing,
                })
                .collect())
        })
    }

    fn put<'a>(&'a self, key: &'a str, value: &'a [u8], ttl: Duration) -> StoreFuture<'a, ()> {
        Box::pin(async move {
            let mut conn = self.conn.clone();
            redis::cmd("SET")
                .arg(key)
                .arg(value)
                .arg("PX")
                .arg(ttl.as_millis().max(1) as u64)
                .query_async::<()>(&mut conn)
                .await
                .map_err(failed)
        })
    }

    fn lock<'a>(&'a self, key: &'a str, token: &'a str, ttl: Duration) -> StoreFuture<'a, bool> {
        Box::pin(async move {
            let mut conn = self.conn.clone();
            let set: Option<String> = redis::cmd("SET")
                .arg(key)
                .arg(token)
                .arg("NX")
                .arg("PX")
                .arg(ttl.as_millis().max(1) as u64)
                .query_async(&mut conn)
                .await
                .map_err(failed)?;
            Ok(set.is_some())
        })
    }

    fn unlock<'a>(&'a self, key: &'a str, token: &'a str) -> StoreFuture<'a, ()> {
        Box::pin(async move {
            let mut conn = self.conn.clone();
            self.unlock
                .key(key)
                .arg(token)
                .invoke_async::<i64>(&mut conn)
                .await
                .map(drop)
                .map_err(failed)
        })
    }

    fn ping(&self) -> StoreFuture<'_, ()> {
        Box::pin(async move {
            let mut conn = self.conn.clone();
            redis::cmd("PING")
                .query_async::<()>(&mut conn)
                .await
                .map_err(failed)
        })
    }

    fn describe(&self) -> String {
        self.shown.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passwords_are_not_shown() {
        assert_eq!(
            hide_password("redis://u:pw@h:6379/0"),
            "redis://u:***@h:6379/0"
        );
        assert_eq!(hide_password("rediss://pw@h"), "rediss://***@h");
        assert_eq!(hide_password("redis://h:6379"), "redis://h:6379");
    }

    #[test]
    fn a_url_that_is_not_redis_is_refused() {
        assert!(RedisBackend::connect("http://h", None, Duration::from_millis(50)).is_err());
    }
}
