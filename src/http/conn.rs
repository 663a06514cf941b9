//! One connection: its socket under the head, idle and write timeouts, the hyper service that
//! hands its requests to the router, and what is done with a body the handler did not read.
//!
//! A connection is *quiet* when no request is in flight on it: waiting for the first byte of a
//! request (idle) or reading a request's head. A request is in flight from the moment hyper has
//! its head until its response has been handed to the socket (the response body is done and a
//! flush completed). The socket wrapper [`ConnIo`] enforces the timeouts where hyper waits:
//!
//! - quiet, reading: a head must be complete within the header timeout (on a new connection from
//!   the accept, on a kept-alive one from the head's first byte); a kept-alive connection waits
//!   at most the idle timeout for that first byte;
//! - writing: a write that makes no progress for the write timeout fails (a client that does not
//!   read is dropped, and the response it pinned in memory with it).
//!
//! A body's own read timeout is the extractor's ([`super::extract::read_body`]).
//!
//! hyper answers a head it cannot parse (400, 414 over 64 KiB, 431) itself, with an empty body.
//! Any write while the connection is quiet can only be that answer: [`ConnIo`] swallows it and
//! records its status, and the server writes a problem document in its place once hyper is done.

use std::convert::Infallible;
use std::future::Future;
use std::io;
use std::pin::Pin;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, MutexGuard};
use std::task::{Context, Poll};
use std::time::Duration;

use axum::body::{Body, Bytes};
use axum::http::{header, HeaderValue, Request, Response, StatusCode, Uri};
use axum::response::IntoResponse;
use axum::Router;
use http_body::{Body as HttpBody, Frame, SizeHint};
use http_body_util::BodyExt;
use hyper::body::Incoming;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::TcpStream;
use tokio::sync::Notify;
use tokio::time::{Instant, Sleep};
use tower::ServiceExt;

use super::error::ApiError;
use super::metrics::HttpMetrics;
use crate::config::ConnectionLimits;

/// At most this much of a body the handler did not read is read and discarded to keep the
/// connection alive (Go's net/http does the same with 256 KiB); a larger rest closes it.
pub const DRAIN_LIMIT: u64 = 256 * 1024;

/// Why the socket wrapper failed a read or a write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timeout {
    Header,
    Idle,
    Write,
}

/// The request-line scan of the head being read: the length of its target.
#[derive(Debug, Clone, Copy, Default)]
pub struct HeadScan {
    /// 0: method, 1: target, 2: done.
    part: u8,
    pub target_len: usize,
}

impl HeadScan {
    fn scan(&mut self, bytes: &[u8]) {
        for &b in bytes {
            match (self.part, b) {
                (2, _) => return,
                // hyper skips empty lines before a request
                (0, b'\r' | b'\n') => {}
                (0, b' ') => self.part = 1,
                (0, _) => {}
                (1, b' ' | b'\r' | b'\n') => self.part = 2,
                (1, _) => self.target_len += 1,
                _ => {}
            }
        }
    }
}

/// The state a connection's socket, service and bodies share (all in the connection's task;
/// the accept loop reads it to pick a connection to evict).
#[derive(Debug)]
pub struct ConnState {
    /// Requests whose response body is not done.
    busy: u32,
    /// Responses done but not flushed to the socket yet.
    unflushed: u32,
    /// Since when the connection is quiet (accepted, last response flushed, or the current
    /// head's first byte on a kept-alive connection).
    pub quiet_since: Instant,
    /// No request yet.
    first: bool,
    /// Part of a head has come.
    pub head: Option<HeadScan>,
    /// Why the socket failed, if a timeout did.
    pub timed_out: Option<Timeout>,
    /// The status of the answer hyper wrote itself, swallowed.
    pub hyper_status: Option<u16>,
    /// Closed with part of a request body possibly unread: the server lingers before closing.
    pub unread_body: bool,
}

impl ConnState {
    pub fn in_flight(&self) -> u32 {
        self.busy + self.unflushed
    }
}

/// A connection as the accept loop and its task share it.
#[derive(Debug)]
pub struct ConnShared {
    /// Accepted into the reserve: only health checks are served, one request per connection.
    pub reserve: bool,
    /// Chosen for eviction: its task drops the connection.
    pub evicting: AtomicBool,
    pub kill: Notify,
    state: Mutex<ConnState>,
}

impl ConnShared {
    pub fn new(reserve: bool) -> Self {
        ConnShared {
            reserve,
            evicting: AtomicBool::new(false),
            kill: Notify::new(),
            state: Mutex::new(ConnState {
                busy: 0,
                unflushed: 0,
                quiet_since: Instant::now(),
                first: true,
                head: None,
                timed_out: None,
                hyper_status: None,
                unread_body: false,
            }),
        }
    }

    pub fn state(&self) -> MutexGuard<'_, ConnState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The timeouts [`ConnIo`] enforces.
#[derive(Debug, Clone, Copy)]
pub struct IoTimeouts {
    pub header: Duration,
    pub idle: Duration,
    pub write: Duration,
}

impl From<&ConnectionLimits> for IoTimeouts {
    fn from(l: &ConnectionLimits) -> Self {
        IoTimeouts {
            header: l.header_timeout,
            idle: l.idle_timeout,
            write: l.write_timeout,
        }
    }
}

/// The socket as hyper sees it: reads and writes under the connection's timeouts.
pub struct ConnIo {
    tcp: TcpStream,
    shared: Arc<ConnShared>,
    timeouts: IoTimeouts,
    read_sleep: Option<Pin<Box<Sleep>>>,
    write_sleep: Option<Pin<Box<Sleep>>>,
    /// Since when writes make no progress.
    write_blocked_since: Option<Instant>,
    /// hyper's own error answer is being written: drop its bytes.
    swallowing: bool,
}

impl ConnIo {
    pub fn new(tcp: TcpStream, shared: Arc<ConnShared>, timeouts: IoTimeouts) -> Self {
        ConnIo {
            tcp,
            shared,
            timeouts,
            read_sleep: None,
            write_sleep: None,
            write_blocked_since: None,
            swallowing: false,
        }
    }

    pub fn into_inner(self) -> TcpStream {
        self.tcp
    }

    /// When a pending read must give up, and why; none while a request is in flight.
    fn read_deadline(&self) -> Option<(Instant, Timeout)> {
        let st = self.shared.state();
        if st.in_flight() > 0 {
            return None;
        }
        Some(if st.first || st.head.is_some() {
            (st.quiet_since + self.timeouts.header, Timeout::Header)
        } else {
            (st.quiet_since + self.timeouts.idle, Timeout::Idle)
        })
    }

    fn on_read(&self, bytes: &[u8]) {
        let mut st = self.shared.state();
        if st.in_flight() > 0 {
            return;
        }
        let head = match st.head {
            Some(h) => h,
            None => {
                // a kept-alive connection's head is timed from its first byte
                if !st.first {
                    st.quiet_since = Instant::now();
                }
                HeadScan::default()
            }
        };
        let mut head = head;
        head.scan(bytes);
        st.head = Some(head);
    }

    fn timed_out(&self, why: Timeout) -> io::Error {
        self.shared.state().timed_out = Some(why);
        io::Error::new(io::ErrorKind::TimedOut, format!("{why:?} timeout"))
    }

    /// Whether these bytes, written now, are hyper's own answer to a head it could not parse:
    /// the connection is quiet, and they start with a status line.
    fn is_hyper_answer(&mut self, first: &[u8]) -> bool {
        let mut st = self.shared.state();
        if st.in_flight() > 0 {
            return false;
        }
        let status = first
            .strip_prefix(b"HTTP/1.")
            .and_then(|rest| rest.get(2..5))
            .and_then(|code| std::str::from_utf8(code).ok())
            .and_then(|code| code.parse::<u16>().ok());
        match status {
            Some(code) => {
                st.hyper_status = Some(code);
                self.swallowing = true;
                true
            }
            None => false,
        }
    }

    fn after_write(
        &mut self,
        r: Poll<io::Result<usize>>,
        cx: &mut Context<'_>,
    ) -> Poll<io::Result<usize>> {
        match r {
            Poll::Ready(Ok(n)) => {
                self.write_blocked_since = None;
                Poll::Ready(Ok(n))
            }
            Poll::Ready(Err(e)) => Poll::Ready(Err(e)),
            Poll::Pending => {
                let since = *self.write_blocked_since.get_or_insert_with(Instant::now);
                if poll_deadline(&mut self.write_sleep, since + self.timeouts.write, cx).is_ready()
                {
                    Poll::Ready(Err(self.timed_out(Timeout::Write)))
                } else {
                    Poll::Pending
                }
            }
        }
    }
}

/// Polls a timer set to `deadline` (made or moved as needed).
fn poll_deadline(
    slot: &mut Option<Pin<Box<Sleep>>>,
    deadline: Instant,
    cx: &mut Context<'_>,
) -> Poll<()> {
    let sleep = slot.get_or_insert_with(|| Box::pin(tokio::time::sleep_until(deadline)));
    if sleep.deadline() != deadline {
        sleep.as_mut().reset(deadline);
    }
    sleep.as_mut().poll(cx)
}

impl AsyncRead for ConnIo {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let before = buf.filled().len();
        match Pin::new(&mut this.tcp).poll_read(cx, buf) {
            Poll::Ready(Ok(())) => {
                let new = &buf.filled()[before..];
                if !new.is_empty() {
                    this.on_read(new);
                }
                Poll::Ready(Ok(()))
            }
            Poll::Ready(Err(e)) => Poll::Ready(Err(e)),
            Poll::Pending => match this.read_deadline() {
                Some((deadline, why)) => {
                    if poll_deadline(&mut this.read_sleep, deadline, cx).is_ready() {
                        Poll::Ready(Err(this.timed_out(why)))
                    } else {
                        Poll::Pending
                    }
                }
                None => Poll::Pending,
            },
        }
    }
}

impl AsyncWrite for ConnIo {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        if this.swallowing || this.is_hyper_answer(buf) {
            return Poll::Ready(Ok(buf.len()));
        }
        let r = Pin::new(&mut this.tcp).poll_write(cx, buf);
        this.after_write(r, cx)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let first = bufs
            .iter()
            .find(|b| !b.is_empty())
            .map_or(&[][..], |b| &b[..]);
        if this.swallowing || this.is_hyper_answer(first) {
            return Poll::Ready(Ok(bufs.iter().map(|b| b.len()).sum()));
        }
        let r = Pin::new(&mut this.tcp).poll_write_vectored(cx, bufs);
        this.after_write(r, cx)
    }

    fn is_write_vectored(&self) -> bool {
        self.tcp.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let r = Pin::new(&mut this.tcp).poll_flush(cx);
        if let Poll::Ready(Ok(())) = r {
            // hyper flushes once all its buffered bytes are written: a finished response is out
            let mut st = this.shared.state();
            if st.unflushed > 0 {
                st.unflushed = 0;
                if st.busy == 0 {
                    st.quiet_since = Instant::now();
                    // hyper read before this flush, while the request was in flight, so no read
                    // deadline is armed: poll again to arm the idle timeout
                    cx.waker().wake_by_ref();
                }
            }
        }
        r
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().tcp).poll_shutdown(cx)
    }
}

/// A request in flight, from hyper's call to the end of its response body.
struct RequestGuard(Arc<ConnShared>);

impl RequestGuard {
    fn begin(shared: Arc<ConnShared>) -> Self {
        {
            let mut st = shared.state();
            st.busy += 1;
            st.first = false;
            st.head = None;
        }
        RequestGuard(shared)
    }
}

impl Drop for RequestGuard {
    fn drop(&mut self) {
        let mut st = self.0.state();
        st.busy = st.busy.saturating_sub(1);
        st.unflushed += 1;
    }
}

/// A response body that keeps its request in flight until hyper is done with it.
pub struct TrackedBody {
    body: Body,
    _guard: RequestGuard,
}

impl HttpBody for TrackedBody {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, axum::Error>>> {
        Pin::new(&mut self.get_mut().body).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.body.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.body.size_hint()
    }
}

/// What became of a request body once the handler let go of it.
#[derive(Default)]
struct TapState {
    /// Read to its end.
    ended: bool,
    /// First polled (a `100 Continue` was sent if one was expected).
    polled: bool,
    /// Bytes read.
    read: u64,
    /// The unread rest, given back when the handler dropped the body.
    rest: Option<Incoming>,
    dropped: bool,
}

/// A request body that, dropped before its end, hands its rest back to the connection.
struct TappedBody {
    inner: Option<Incoming>,
    tap: Arc<Mutex<TapState>>,
    polled: bool,
    ended: bool,
    read: u64,
}

impl HttpBody for TappedBody {
    type Data = Bytes;
    type Error = hyper::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, hyper::Error>>> {
        let this = self.get_mut();
        this.polled = true;
        let Some(inner) = this.inner.as_mut() else {
            return Poll::Ready(None);
        };
        let r = Pin::new(inner).poll_frame(cx);
        match &r {
            Poll::Ready(Some(Ok(frame))) => {
                if let Some(d) = frame.data_ref() {
                    this.read += d.len() as u64;
                }
            }
            Poll::Ready(None) => this.ended = true,
            _ => {}
        }
        r
    }

    fn is_end_stream(&self) -> bool {
        self.inner.as_ref().is_none_or(HttpBody::is_end_stream)
    }

    fn size_hint(&self) -> SizeHint {
        self.inner
            .as_ref()
            .map_or_else(|| SizeHint::with_exact(0), HttpBody::size_hint)
    }
}

impl Drop for TappedBody {
    fn drop(&mut self) {
        let mut tap = self.tap.lock().unwrap_or_else(|p| p.into_inner());
        tap.polled = self.polled;
        tap.read = self.read;
        tap.dropped = true;
        let ended = self.ended || self.inner.as_ref().is_some_and(HttpBody::is_end_stream);
        tap.ended = ended;
        if !ended {
            tap.rest = self.inner.take();
        }
    }
}

/// What a connection's service needs.
pub struct ServiceContext {
    pub router: Router,
    pub limits: ConnectionLimits,
    pub metrics: Arc<HttpMetrics>,
}

/// The hyper service of one connection: the router, with the checks that come before it and the
/// handling of unread bodies after it.
#[derive(Clone)]
pub struct ConnService {
    pub ctx: Arc<ServiceContext>,
    pub shared: Arc<ConnShared>,
}

type ResponseFuture =
    Pin<Box<dyn Future<Output = Result<Response<TrackedBody>, Infallible>> + Send>>;

impl hyper::service::Service<Request<Incoming>> for ConnService {
    type Response = Response<TrackedBody>;
    type Error = Infallible;
    type Future = ResponseFuture;

    fn call(&self, req: Request<Incoming>) -> Self::Future {
        let guard = RequestGuard::begin(self.shared.clone());
        let ctx = self.ctx.clone();
        let shared = self.shared.clone();
        Box::pin(async move {
            let resp = handle(&ctx, &shared, req).await;
            Ok(resp.map(|body| TrackedBody {
                body,
                _guard: guard,
            }))
        })
    }
}

fn is_health_check(path: &str) -> bool {
    matches!(path, "/healthz" | "/readyz")
}

/// The length of the request target as sent (origin form: path and query).
fn target_len(uri: &Uri) -> usize {
    let pq = uri.path_and_query().map_or(0, |p| p.as_str().len());
    match (uri.scheme_str(), uri.authority()) {
        (Some(s), Some(a)) => s.len() + 3 + a.as_str().len() + pq,
        (None, Some(a)) => a.as_str().len() + pq,
        _ => pq,
    }
}

async fn handle(
    ctx: &ServiceContext,
    shared: &ConnShared,
    req: Request<Incoming>,
) -> Response<Body> {
    let (parts, incoming) = req.into_parts();
    let has_body = !incoming.is_end_stream();
    let expects_continue = parts
        .headers
        .get(header::EXPECT)
        .is_some_and(|v| v.as_bytes().eq_ignore_ascii_case(b"100-continue"));
    let declared = parts
        .headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    let tap = Arc::new(Mutex::new(TapState::default()));
    let early = if target_len(&parts.uri) > ctx.limits.uri_limit {
        ctx.metrics.connections.uri_too_long.inc();
        Some(
            ApiError::UriTooLong {
                limit: ctx.limits.uri_limit,
            }
            .into_response(),
        )
    } else if shared.reserve && !is_health_check(parts.uri.path()) {
        ctx.metrics.connections.reserve_refused.inc();
        let mut resp = ApiError::Overloaded {
            retry_after: Duration::from_secs(1),
            detail: "every connection is busy; the one this request came on is kept for \
                     /healthz and /readyz"
                .into(),
        }
        .into_response();
        resp.headers_mut()
            .insert(header::CONNECTION, HeaderValue::from_static("close"));
        Some(resp)
    } else {
        None
    };
    let mut resp = match early {
        Some(resp) => {
            let mut t = tap.lock().unwrap_or_else(|p| p.into_inner());
            t.dropped = true;
            t.ended = !has_body;
            if has_body {
                t.rest = Some(incoming);
            }
            drop(t);
            resp
        }
        None => {
            let body = if has_body {
                Body::new(TappedBody {
                    inner: Some(incoming),
                    tap: tap.clone(),
                    polled: false,
                    ended: false,
                    read: 0,
                })
            } else {
                Body::new(incoming)
            };
            let req = Request::from_parts(parts, body);
            match ctx.router.clone().oneshot(req).await {
                Ok(resp) => resp,
                Err(never) => match never {},
            }
        }
    };
    if has_body {
        // a body refused for its size is not read for nothing
        let closes = resp.status() == StatusCode::PAYLOAD_TOO_LARGE
            || resp
                .headers()
                .get(header::CONNECTION)
                .is_some_and(|v| v.as_bytes().eq_ignore_ascii_case(b"close"));
        let keep = settle_unread_body(
            &tap,
            closes,
            expects_continue,
            declared,
            ctx.limits.body_timeout,
        )
        .await;
        if !keep {
            shared.state().unread_body = true;
            resp.headers_mut()
                .insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
    }
    resp
}

/// After the handler answered: whether the connection can stay open, reading and discarding at
/// most [`DRAIN_LIMIT`] bytes of a body the handler did not read (within the body timeout).
///
/// Not when the answer already closes it (or is a 413), when the client waits for a `100 Continue` that was
/// never sent (it may or may not send its body: the next bytes cannot be told apart), when the
/// handler kept the body, or when more than the limit is left.
async fn settle_unread_body(
    tap: &Mutex<TapState>,
    closes: bool,
    expects_continue: bool,
    declared: Option<u64>,
    timeout: Duration,
) -> bool {
    let (rest, polled, read) = {
        let mut t = tap.lock().unwrap_or_else(|p| p.into_inner());
        if t.ended {
            return true;
        }
        if !t.dropped {
            return false;
        }
        (t.rest.take(), t.polled, t.read)
    };
    let Some(mut rest) = rest else {
        return false;
    };
    if closes || (expects_continue && !polled) {
        return false;
    }
    if declared.is_some_and(|n| n.saturating_sub(read) > DRAIN_LIMIT) {
        return false;
    }
    let drain = async {
        let mut left = DRAIN_LIMIT;
        while let Some(frame) = rest.frame().await {
            let Ok(frame) = frame else {
                return false;
            };
            if let Some(d) = frame.data_ref() {
                let n = d.len() as u64;
                if n > left {
                    return false;
                }
                left -= n;
            }
        }
        true
    };
    tokio::time::timeout(timeout, drain).await.unwrap_or(false)
}
