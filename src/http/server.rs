//! The HTTP/1.1 server: the accept loop with the connection cap and its reserve, each connection
//! served by hyper under the connection limits ([`super::conn`]), and the graceful shutdown.
//!
//! **The cap.** At most `max_connections` connections are served. At the cap, a new connection
//! takes the place of the connection that has waited longest without a request in flight (idle
//! kept-alive, or still sending its head, as a slow-headers client does): that one is closed. Only
//! when every connection has a request in flight does a new one go to the *reserve*: a few more
//! connections (`reserve_connections`) that answer `/healthz` and `/readyz` and give anything
//! else 503 `overloaded`, one request each. A reserve connection without a request in flight
//! gives way to a new one the same way. Beyond both, a connection is closed as soon as it is
//! accepted, which keeps the listen backlog moving.
//!
//! **Descriptors.** The cap is lowered at start so that the cap, the reserve and the connections
//! being evicted fit in the process's descriptor limit with room to spare: connections alone can
//! never exhaust descriptors, so the reserve always has some. Should `accept` fail anyway (out of
//! descriptors or memory), the loop backs off, from 5 ms doubling to 1 s, instead of spinning.

use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use hyper::server::conn::http1;
use hyper_util::rt::TokioIo;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::watch;
use tokio::task::JoinSet;

use super::conn::{
    hyper_head_cap, ConnIo, ConnService, ConnShared, IoTimeouts, ServiceContext, Timeout,
};
use super::error::{ApiError, PROBLEM_JSON};

/// Connections being evicted at once, per pool: the most the pool can exceed its size by until
/// their tasks end.
const MAX_EVICTING: usize = 16;
/// Descriptors kept free of connections (standard streams, the listener, the runtime's own).
const DESCRIPTOR_HEADROOM: usize = 32;
/// After closing a connection whose request was not read to its end, how long its remaining
/// bytes are read and discarded, so that the client reads the answer before the close (a close
/// with unread bytes resets the connection, and the reset can destroy the answer in flight).
const LINGER: Duration = Duration::from_secs(2);
const ACCEPT_BACKOFF_MIN: Duration = Duration::from_millis(5);
const ACCEPT_BACKOFF_MAX: Duration = Duration::from_secs(1);

/// How the server stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stopped {
    /// Every request in flight was answered within the grace period.
    Drained,
    /// The grace period ran out with `in_flight` requests unanswered; their connections were cut.
    GraceExpired { in_flight: usize },
}

/// The server's parts, shared by the accept loop and the connection tasks.
pub struct Server {
    ctx: Arc<ServiceContext>,
    builder: http1::Builder,
    reserve_builder: http1::Builder,
    registry: Arc<Registry>,
    timeouts: IoTimeouts,
}

impl Server {
    pub fn new(ctx: ServiceContext) -> Self {
        let limits = ctx.limits;
        let cap = fit_descriptors(limits.max_connections, limits.reserve_connections);
        let mut builder = http1::Builder::new();
        builder
            // the head and idle timeouts are ConnIo's, which tells them apart (see conn's docs)
            .header_read_timeout(None)
            // above the header limit, so that the service answers heads over it (see conn's
            // docs); the head size too, or one read that brings a whole longer head would pass
            .max_header_size(hyper_head_cap(limits.header_limit))
            .max_buf_size(hyper_head_cap(limits.header_limit));
        let mut reserve_builder = builder.clone();
        reserve_builder.keep_alive(false);
        let metrics = ctx.metrics.clone();
        Server {
            timeouts: IoTimeouts::from(&limits),
            ctx: Arc::new(ctx),
            builder,
            reserve_builder,
            registry: Arc::new(Registry {
                pools: Mutex::new(Pools::default()),
                cap,
                reserve: limits.reserve_connections,
                metrics,
            }),
        }
    }

    /// The cap in force (lowered to fit the descriptor limit).
    pub fn max_connections(&self) -> usize {
        self.registry.cap
    }

    /// Accepts and serves until `stop` turns true; then stops accepting, lets the connections
    /// finish their requests for up to `grace`, and cuts those still open.
    pub async fn run(
        self: Arc<Self>,
        listener: TcpListener,
        mut stop: watch::Receiver<bool>,
        grace: Duration,
    ) -> Stopped {
        let mut tasks = JoinSet::new();
        let mut backoff = Duration::ZERO;
        loop {
            tokio::select! {
                biased;
                () = stopped(&mut stop) => break,
                Some(joined) = tasks.join_next(), if !tasks.is_empty() => {
                    if let Err(e) = joined {
                        if e.is_panic() {
                            tracing::error!("a connection's task panicked");
                        }
                    }
                }
                accepted = listener.accept() => match accepted {
                    Ok((tcp, _peer)) => {
                        backoff = Duration::ZERO;
                        self.admit(tcp, &mut tasks, &stop);
                    }
                    Err(e) if is_connection_error(&e) => {}
                    Err(e) => {
                        self.ctx.metrics.connections.accept_errors.inc();
                        backoff = (backoff * 2).clamp(ACCEPT_BACKOFF_MIN, ACCEPT_BACKOFF_MAX);
                        tracing::warn!(
                            error = %e,
                            retry_in_ms = backoff.as_millis() as u64,
                            "accept failed; backing off"
                        );
                        tokio::select! {
                            () = tokio::time::sleep(backoff) => {}
                            () = stopped(&mut stop) => break,
                        }
                    }
                },
            }
        }
        drop(listener);
        tracing::info!(
            connections = tasks.len(),
            grace_ms = grace.as_millis() as u64,
            "not accepting connections; in-flight requests have the grace period"
        );
        let closed =
            tokio::time::timeout(grace, async { while tasks.join_next().await.is_some() {} })
                .await
                .is_ok();
        if closed {
            return Stopped::Drained;
        }
        let in_flight = self.registry.in_flight();
        tasks.shutdown().await;
        if in_flight == 0 {
            Stopped::Drained
        } else {
            Stopped::GraceExpired { in_flight }
        }
    }

    fn admit(
        self: &Arc<Self>,
        tcp: TcpStream,
        tasks: &mut JoinSet<()>,
        stop: &watch::Receiver<bool>,
    ) {
        match self.registry.admit() {
            None => {
                self.ctx.metrics.connections.refused.inc();
                tracing::debug!("connection refused: the cap and the reserve are full");
            }
            Some(reg) => {
                let _ = tcp.set_nodelay(true);
                tasks.spawn(self.clone().serve_connection(tcp, reg, stop.clone()));
            }
        }
    }

    async fn serve_connection(
        self: Arc<Self>,
        tcp: TcpStream,
        reg: Registration,
        mut stop: watch::Receiver<bool>,
    ) {
        let shared = reg.shared.clone();
        let io = TokioIo::new(ConnIo::new(tcp, shared.clone(), self.timeouts));
        let service = ConnService {
            ctx: self.ctx.clone(),
            shared: shared.clone(),
        };
        let builder = if shared.reserve {
            &self.reserve_builder
        } else {
            &self.builder
        };
        let mut conn = builder.serve_connection(io, service);
        let mut stopping = false;
        let result = loop {
            tokio::select! {
                r = std::future::poll_fn(|cx| conn.poll_without_shutdown(cx)) => break r,
                () = stopped(&mut stop), if !stopping => {
                    stopping = true;
                    Pin::new(&mut conn).graceful_shutdown();
                }
                () = shared.kill.notified() => {
                    // a request may have begun since it was chosen: then it is spared
                    if shared.state().in_flight() == 0 {
                        self.ctx.metrics.connections.evicted.inc();
                        tracing::debug!("connection closed at the cap for a new one");
                        return;
                    }
                    reg.spare();
                }
            }
        };
        if let Err(e) = &result {
            tracing::debug!(error = %e, "connection ended with an error");
        }
        let tcp = conn.into_parts().io.into_inner().into_inner();
        if let Ending::Close { answer, linger } = self.after_hyper(&shared, result.err().as_ref()) {
            close(tcp, answer.as_ref(), linger, self.ctx.limits.write_timeout).await;
        }
        drop(reg);
    }

    /// Once hyper gave the connection up (with `error`, if it failed): the answer still owed to
    /// the client, and whether to linger before the close. Counts why the connection closed.
    fn after_hyper(&self, shared: &ConnShared, error: Option<&hyper::Error>) -> Ending {
        let (timed_out, head, unread_body) = {
            let st = shared.state();
            (st.timed_out, st.head, st.unread_body)
        };
        let m = &self.ctx.metrics.connections;
        match timed_out {
            Some(Timeout::Write) => {
                m.write_timeout.inc();
                tracing::debug!("connection dropped: the client does not read its response");
                Ending::Drop
            }
            Some(Timeout::Header) => {
                m.header_timeout.inc();
                // an answer only to a client that began a request
                let answer = head.then_some(ApiError::RequestTimeout {
                    part: "head",
                    after: self.ctx.limits.header_timeout,
                });
                let linger = answer.is_some();
                Ending::Close { answer, linger }
            }
            Some(Timeout::Idle) => {
                m.idle_timeout.inc();
                Ending::Close {
                    answer: None,
                    linger: false,
                }
            }
            None => {
                // hyper answered a head it could not parse itself (431, 414 or 400): the rest
                // of that head may still come
                let linger = match error {
                    Some(e) if e.is_parse_too_large() => {
                        m.headers_too_large.inc();
                        true
                    }
                    Some(e) if e.is_parse() => {
                        m.bad_request.inc();
                        true
                    }
                    _ => unread_body,
                };
                Ending::Close {
                    answer: None,
                    linger,
                }
            }
        }
    }
}

/// What is left to do with a connection once hyper gave it up.
enum Ending {
    /// Drop the socket at once (its client does not read).
    Drop,
    /// Write `answer`, if any, half-close, and with `linger` read what still comes for a while.
    Close {
        answer: Option<ApiError>,
        linger: bool,
    },
}

/// Resolves once `stop` is true (or its sender is gone).
async fn stopped(stop: &mut watch::Receiver<bool>) {
    let _ = stop.wait_for(|s| *s).await;
}

/// Writes `answer` (if any) as the last response, half-closes, and, with `linger`, reads and
/// discards what the client still sends for up to [`LINGER`]. No byte from hyper is written
/// here: the answer is the server's own, made after hyper gave the connection up.
async fn close(
    mut tcp: TcpStream,
    answer: Option<&ApiError>,
    linger: bool,
    write_timeout: Duration,
) {
    if let Some(answer) = answer {
        let bytes = raw_response(answer);
        match tokio::time::timeout(write_timeout, tcp.write_all(&bytes)).await {
            Ok(Ok(())) => {}
            _ => return,
        }
    }
    let _ = tcp.shutdown().await;
    if linger {
        let mut sink = [0u8; 4096];
        let _ = tokio::time::timeout(LINGER, async {
            while let Ok(n) = tcp.read(&mut sink).await {
                if n == 0 {
                    break;
                }
            }
        })
        .await;
    }
}

/// A problem document as a whole response that closes the connection, for an answer made after
/// hyper gave the connection up (a head's timeout, which hyper does not answer).
fn raw_response(err: &ApiError) -> Vec<u8> {
    let status = err.status();
    // a problem holds strings and integers only: it always serializes
    let body = serde_json::to_vec(&err.problem()).unwrap_or_default();
    let mut out = format!(
        "HTTP/1.1 {} {}\r\ncontent-type: {PROBLEM_JSON}\r\ncontent-length: {}\r\n\
         connection: close\r\ndate: {}\r\n\r\n",
        status.as_u16(),
        status.canonical_reason().unwrap_or("Error"),
        body.len(),
        httpdate::fmt_http_date(std::time::SystemTime::now()),
    )
    .into_bytes();
    out.extend_from_slice(&body);
    out
}

/// Errors of one connection that `accept` reports (the next accept works): no back-off.
fn is_connection_error(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::*;
    matches!(
        e.kind(),
        ConnectionRefused | ConnectionAborted | ConnectionReset | Interrupted
    )
}

/// `max_connections`, lowered so that it, the reserve, the connections being evicted and some
/// headroom fit in the soft descriptor limit (read where the system tells it).
fn fit_descriptors(max_connections: usize, reserve: usize) -> usize {
    let Some(limit) = descriptor_limit() else {
        return max_connections;
    };
    let usable = limit
        .saturating_sub(DESCRIPTOR_HEADROOM + 2 * MAX_EVICTING)
        .saturating_sub(reserve)
        .max(1);
    if max_connections > usable {
        tracing::warn!(
            max_connections,
            lowered_to = usable,
            descriptor_limit = limit,
            "max_connections lowered to fit the descriptor limit (raise it with `ulimit -n`)"
        );
        usable
    } else {
        max_connections
    }
}

/// The soft limit on open files (Linux: `/proc/self/limits`); none when unknown or unlimited.
fn descriptor_limit() -> Option<usize> {
    let text = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = text.lines().find(|l| l.starts_with("Max open files"))?;
    line["Max open files".len()..]
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// The open connections, by pool.
struct Registry {
    pools: Mutex<Pools>,
    cap: usize,
    reserve: usize,
    metrics: Arc<super::metrics::HttpMetrics>,
}

#[derive(Default)]
struct Pools {
    next_id: u64,
    normal: Pool,
    reserve: Pool,
}

#[derive(Default)]
struct Pool {
    conns: HashMap<u64, Arc<ConnShared>>,
    /// Of `conns`, those told to close.
    evicting: usize,
}

impl Pool {
    fn live(&self) -> usize {
        self.conns.len() - self.evicting
    }

    /// Tells the connection quiet the longest (no request in flight) to close; false if none is.
    fn evict_oldest_quiet(&mut self) -> bool {
        if self.evicting >= MAX_EVICTING {
            return false;
        }
        let victim = self
            .conns
            .values()
            .filter(|c| !c.evicting.load(Ordering::Relaxed))
            .filter_map(|c| {
                let st = c.state();
                (st.in_flight() == 0).then_some((st.quiet_since, c))
            })
            .min_by_key(|(since, _)| *since)
            .map(|(_, c)| c.clone());
        match victim {
            Some(c) => {
                c.evicting.store(true, Ordering::Relaxed);
                self.evicting += 1;
                c.kill.notify_one();
                true
            }
            None => false,
        }
    }
}

impl Registry {
    fn lock(&self) -> MutexGuard<'_, Pools> {
        self.pools.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A place for a new connection (see the module's documentation), or none.
    fn admit(self: &Arc<Self>) -> Option<Registration> {
        let mut p = self.lock();
        let reserve = if p.normal.live() < self.cap || p.normal.evict_oldest_quiet() {
            false
        } else if p.reserve.live() < self.reserve
            || (self.reserve > 0 && p.reserve.evict_oldest_quiet())
        {
            true
        } else {
            return None;
        };
        let id = p.next_id;
        p.next_id += 1;
        let shared = Arc::new(ConnShared::new(reserve));
        let pool = if reserve {
            &mut p.reserve
        } else {
            &mut p.normal
        };
        pool.conns.insert(id, shared.clone());
        self.publish(&p);
        Some(Registration {
            registry: self.clone(),
            id,
            shared,
        })
    }

    fn publish(&self, p: &Pools) {
        let m = &self.metrics.connections;
        m.open_normal.set(p.normal.conns.len() as i64);
        m.open_reserve.set(p.reserve.conns.len() as i64);
    }

    /// Requests in flight on every connection.
    fn in_flight(&self) -> usize {
        let p = self.lock();
        p.normal
            .conns
            .values()
            .chain(p.reserve.conns.values())
            .map(|c| c.state().in_flight() as usize)
            .sum()
    }
}

/// A connection's place in the registry, given back when dropped.
struct Registration {
    registry: Arc<Registry>,
    id: u64,
    shared: Arc<ConnShared>,
}

impl Registration {
    /// Takes back the eviction of this connection.
    fn spare(&self) {
        let mut p = self.registry.lock();
        let pool = if self.shared.reserve {
            &mut p.reserve
        } else {
            &mut p.normal
        };
        if self.shared.evicting.swap(false, Ordering::Relaxed) {
            pool.evicting -= 1;
        }
    }
}

impl Drop for Registration {
    fn drop(&mut self) {
        let mut p = self.registry.lock();
        let pool = if self.shared.reserve {
            &mut p.reserve
        } else {
            &mut p.normal
        };
        if pool.conns.remove(&self.id).is_some() && self.shared.evicting.load(Ordering::Relaxed) {
            pool.evicting -= 1;
        }
        self.registry.publish(&p);
    }
}
