//! One connection: its socket under the head, idle and write timeouts, the hyper service that
//! hands its requests to the router, and what is done with a body the handler did not read.
//!
//! **Design.** hyper parses and answers; this module only times the socket and sees parsed
//! requests. Nothing here reads the content of the bytes that pass the socket, in either
//! direction: [`ConnIo`] counts time and whether bytes came, and every answer of the service is
//! made from a request as hyper parsed it.
//!
//! A connection is *quiet* when no request is in flight on it: waiting for the first byte of a
//! request (idle) or reading a request's head. A request is in flight from the moment hyper hands
//! it to [`ConnService`] until its response has been handed to the socket (the response body is
//! done and a flush completed). [`ConnIo`] enforces the timeouts where hyper waits:
//!
//! - quiet, reading: a head must be complete within the header timeout (on a new connection from
//!   the accept, on a kept-alive one from the head's first byte); a kept-alive connection waits
//!   at most the idle timeout for that first byte;
//! - writing: a write that makes no progress for the write timeout fails (a client that does not
//!   read is dropped, and the response it pinned in memory with it).
//!
//! hyper's own `header_read_timeout` is not used: it starts when hyper begins to wait for a head,
//! which on a kept-alive connection is the end of the previous response, so it would close idle
//! connections at the header timeout and could not time a head from its first byte.
//!
//! **Limits on heads.** The service answers a target over the URI limit (414) and a head over the
//! header limit (431, then close) with problem documents, from the parsed request: hyper's buffer
//! ([`hyper_head_cap`]) is set above the header limit so that such heads reach it. What hyper
//! cannot parse (a head over its buffer, more than 100 header fields, bytes that are not an HTTP
//! request) hyper answers itself, with its status (431, 414 or 400) and an empty body, and the
//! connection closes; the server counts these from hyper's error, and does not rewrite them.
//!
//! A body's own read timeout is the extractor's ([`super::extract::read_body`]).

use std::convert::Infallible;
use std::future::Future;
use std::io;
use std::pin::Pin;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, MutexGuard};
use std::task::{Context, Poll};
use std::time::Duration;

use axum::body::{Body, Bytes};
use axum::http::request::Parts;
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

/// The largest head hyper reads (its `max_header_size` and `max_buf_size`): twice the header
/// limit and at least 64 KiB, so that a head somewhat over the limit still reaches the service,
/// which answers it with a problem document; past this, hyper answers 431 itself. (hyper answers
/// 414 itself only to a target over 64 KiB, which at this size fits only past a 32 KiB limit.)
pub fn hyper_head_cap(header_limit: usize) -> usize {
    header_limit.saturating_mul(2).max(64 * 1024)
}

/// Why the socket wrapper failed a read or a write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timeout {
    Header,
    Idle,
    Write,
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
    /// Bytes of a head have come (since the connection became quiet).
    pub head: bool,
    /// Why the socket failed, if a timeout did.
    pub timed_out: Option<Timeout>,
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
                head: false,
                timed_out: None,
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
        Some(if st.first || st.head {
            (st.quiet_since + self.timeouts.header, Timeout::Header)
        } else {
            (st.quiet_since + self.timeouts.idle, Timeout::Idle)
        })
    }

    /// Bytes came: while quiet, they are a head's (a kept-alive connection's head is timed from
    /// its first byte).
    fn on_read(&self) {
        let mut st = self.shared.state();
        if st.in_flight() > 0 || st.head {
            return;
        }
        if !st.first {
            st.quiet_since = Instant::now();
        }
        st.head = true;
    }

    fn timed_out(&self, why: Timeout) -> io::Error {
        self.shared.state().timed_out = Some(why);
        io::Error::new(io::ErrorKind::TimedOut, format!("{why:?} timeout"))
    }

    /// A write's outcome: a write pending for longer than the write timeout fails.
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
                if buf.filled().len() > before {
                    this.on_read();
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
        let r = Pin::new(&mut this.tcp).poll_write(cx, buf);
        this.after_write(r, cx)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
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
            st.head = false;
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

/// The length of the head as hyper parsed it: the request line and every header line, each
/// ended by CRLF, and the blank line. A lower bound of the bytes sent (hyper drops the spaces
/// around a header's value).
fn head_len(parts: &Parts) -> usize {
    // method, space, target, space, the version's eight bytes, CRLF
    let line = parts.method.as_str().len() + 1 + target_len(&parts.uri) + 1 + 8 + 2;
    let fields: usize = parts
        .headers
        .iter()
        .map(|(name, value)| name.as_str().len() + 2 + value.len() + 2)
        .sum();
    line + fields + 2
}

/// The answer given without calling the router, if any: a target or a head over its limit, or
/// anything but a health check on a reserve connection.
fn early_answer(ctx: &ServiceContext, reserve: bool, parts: &Parts) -> Option<Response<Body>> {
    let m = &ctx.metrics.connections;
    let limits = &ctx.limits;
    if target_len(&parts.uri) > limits.uri_limit {
        m.uri_too_long.inc();
        let err = ApiError::UriTooLong {
            limit: limits.uri_limit,
        };
        return Some(err.into_response());
    }
    if head_len(parts) > limits.header_limit {
        m.headers_too_large.inc();
        let err = ApiError::HeadersTooLarge {
            limit: limits.header_limit,
        };
        return Some(closing(err.into_response()));
    }
    if reserve && !is_health_check(parts.uri.path()) {
        m.reserve_refused.inc();
        let err = ApiError::Overloaded {
            retry_after: Duration::from_secs(1),
            detail: "every connection is busy; the one this request came on is kept for \
                     /healthz and /readyz"
                .into(),
        };
        return Some(closing(err.into_response()));
    }
    None
}

/// `resp`, closing its connection once written.
fn closing(mut resp: Response<Body>) -> Response<Body> {
    resp.headers_mut()
        .insert(header::CONNECTION, HeaderValue::from_static("close"));
    resp
}

/// Whether `resp` closes its connection (or refuses a body for its size: it is not read for
/// nothing).
fn closes(resp: &Response<Body>) -> bool {
    resp.status() == StatusCode::PAYLOAD_TOO_LARGE
        || resp
            .headers()
            .get(header::CONNECTION)
            .is_some_and(|v| v.as_bytes().eq_ignore_ascii_case(b"close"))
}

/// Serves one request: its early answer or the router's, then what becomes of a body left unread.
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
    let resp = match early_answer(ctx, shared.reserve, &parts) {
        Some(resp) => {
            leave_unread(&tap, incoming, has_body);
            resp
        }
        None => route(ctx, parts, incoming, has_body, &tap).await,
    };
    if !has_body {
        return resp;
    }
    let keep = settle_unread_body(
        &tap,
        closes(&resp),
        expects_continue,
        declared,
        ctx.limits.body_timeout,
    )
    .await;
    if keep {
        return resp;
    }
    shared.state().unread_body = true;
    closing(resp)
}

/// Records a body the service never handed to a handler: its rest is the connection's to settle.
fn leave_unread(tap: &Mutex<TapState>, incoming: Incoming, has_body: bool) {
    let mut t = tap.lock().unwrap_or_else(|p| p.into_inner());
    t.dropped = true;
    t.ended = !has_body;
    if has_body {
        t.rest = Some(incoming);
    }
}

/// The router's answer, its body tapped so that a rest left unread comes back to the connection.
async fn route(
    ctx: &ServiceContext,
    parts: Parts,
    incoming: Incoming,
    has_body: bool,
    tap: &Arc<Mutex<TapState>>,
) -> Response<Body> {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn parts(req: Request<()>) -> Parts {
        req.into_parts().0
    }

    #[test]
    fn a_head_is_measured_as_it_was_sent() {
        // "GET /healthz?q=1 HTTP/1.1\r\n" + "host: x\r\n" + "x-big: abc\r\n" + "\r\n"
        let req = Request::get("/healthz?q=1")
            .header("host", "x")
            .header("x-big", "abc")
            .body(())
            .unwrap();
        let sent = "GET /healthz?q=1 HTTP/1.1\r\nhost: x\r\nx-big: abc\r\n\r\n";
        assert_eq!(head_len(&parts(req)), sent.len());
    }

    #[test]
    fn hyper_reads_heads_past_the_header_limit() {
        assert_eq!(hyper_head_cap(8 * 1024), 64 * 1024);
        assert_eq!(hyper_head_cap(32 * 1024), 64 * 1024);
        assert_eq!(hyper_head_cap(48 * 1024), 96 * 1024);
        assert_eq!(hyper_head_cap(usize::MAX), usize::MAX);
    }
}
