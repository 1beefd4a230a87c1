//! The local web server of `host-sim view`: the embedded page, a WebSocket
//! (`/ws`) that streams JSON messages to every open page, and the control
//! endpoints (`POST /api/start`, `/api/stop`, `/api/estop`).
//!
//! It listens on 127.0.0.1 only and refuses a request from a peer that is
//! not a loopback address, with a `Host` header other than
//! `127.0.0.1:PORT` / `localhost:PORT` (DNS rebinding), or with an `Origin`
//! from another site (a web page elsewhere opening our WebSocket or posting
//! to the controls).

use std::collections::VecDeque;
use std::io::Read as _;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};

use tiny_http::{Header, Method, Request, Response, StatusCode};
use tungstenite::protocol::Role;
use tungstenite::{Message, Utf8Bytes, WebSocket};

/// The page's files, embedded in the binary.
const INDEX_HTML: &str = include_str!("../../assets/view/index.html");
const VIEWER_JS: &str = include_str!("../../assets/view/viewer.js");
const LIVE_JS: &str = include_str!("../../assets/view/live.js");
const VIEW_CSS: &str = include_str!("../../assets/view/view.css");

/// Messages a page can have queued before it counts as too slow and loses
/// frames (about two minutes of frames).
const CLIENT_QUEUE: usize = 8192;

/// Most messages of the current run replayed to a page that connects late:
/// the run's first message, then the latest minute of frames.
const BACKLOG: usize = 3600;

/// Fans messages out to every connected page. A page that connects gets the
/// current `setup`, the latest `status` and the messages of the current run
/// so far, then everything broadcast after.
#[derive(Debug, Default)]
pub struct Hub {
    inner: Mutex<HubInner>,
}

#[derive(Debug, Default)]
struct HubInner {
    clients: Vec<SyncSender<Utf8Bytes>>,
    setup: Option<Utf8Bytes>,
    status: Option<Utf8Bytes>,
    run_start: Option<Utf8Bytes>,
    backlog: VecDeque<Utf8Bytes>,
    dropped: u64,
    viewers_ever: u64,
}

impl HubInner {
    fn send_all(&mut self, msg: &Utf8Bytes) {
        let mut dropped = 0;
        self.clients.retain(|c| match c.try_send(msg.clone()) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                dropped += 1;
                true
            }
            Err(TrySendError::Disconnected(_)) => false,
        });
        self.dropped += dropped;
    }
}

impl Hub {
    fn lock(&self) -> MutexGuard<'_, HubInner> {
        // A panicking writer cannot leave the lists inconsistent: recover.
        self.inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Starts a new run: replaces the setup, clears the run's backlog, and
    /// sends the setup and `first` to every page.
    pub fn begin(&self, setup: String, first: String) {
        let mut h = self.lock();
        let setup = Utf8Bytes::from(setup);
        let first = Utf8Bytes::from(first);
        h.backlog.clear();
        h.send_all(&setup);
        h.setup = Some(setup);
        h.send_all(&first);
        h.run_start = Some(first);
    }

    /// Sends a message of the current run (a frame, its end) to every page.
    pub fn broadcast(&self, msg: String) {
        let mut h = self.lock();
        let msg = Utf8Bytes::from(msg);
        h.send_all(&msg);
        if h.backlog.len() == BACKLOG {
            h.backlog.pop_front();
        }
        h.backlog.push_back(msg);
    }

    /// Replaces the status (not part of a run) and sends it to every page.
    pub fn status(&self, msg: String) {
        let mut h = self.lock();
        let msg = Utf8Bytes::from(msg);
        h.send_all(&msg);
        h.status = Some(msg);
    }

    /// A new page: its queue, already holding setup, status and backlog.
    /// Also returns how many pages had connected before.
    fn subscribe(&self) -> (Receiver<Utf8Bytes>, u64) {
        let mut h = self.lock();
        let (tx, rx) = sync_channel(CLIENT_QUEUE);
        let first = h
            .setup
            .iter()
            .chain(&h.status)
            .chain(&h.run_start)
            .chain(&h.backlog);
        for m in first {
            // The queue is larger than the backlog: this cannot fill it.
            let _ = tx.try_send(m.clone());
        }
        h.clients.push(tx);
        let before = h.viewers_ever;
        h.viewers_ever += 1;
        (rx, before)
    }

    /// (Pages connected now, messages dropped for pages that fell behind.)
    pub fn counts(&self) -> (usize, u64) {
        let h = self.lock();
        (h.clients.len(), h.dropped)
    }
}

/// What the control endpoints drive (the live session; none in replay).
pub trait Controls: Send + Sync {
    /// Starts a run with this strategy (the current one when `None`).
    fn start(&self, strategy: Option<&str>) -> Result<(), ControlError>;
    /// Stops the current run (its samples are kept and written).
    fn stop(&self) -> Result<(), ControlError>;
    /// Emergency stop of the device of the current run; returns once the
    /// link delivered it (a device confirmed it).
    fn estop(&self) -> Result<(), ControlError>;
    /// The first page connected (the live session starts its first run then).
    fn first_viewer(&self);
    /// The `/api/status` object.
    fn status(&self) -> serde_json::Value;
}

/// Binds 127.0.0.1:`port` (0: any free port); returns the server and its port.
pub fn bind(port: u16) -> Result<(tiny_http::Server, u16), super::ViewError> {
    let bind_error = |source| super::ViewError::Bind { port, source };
    let server = tiny_http::Server::http(("127.0.0.1", port)).map_err(bind_error)?;
    let port = server
        .server_addr()
        .to_ip()
        .map(|a| a.port())
        .ok_or_else(|| bind_error("the server has no IP address".into()))?;
    Ok((server, port))
}

/// Why a control request was refused.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ControlError {
    /// A run is in progress (start).
    RunInProgress,
    /// No run is in progress (stop, emergency stop).
    NoRun,
    /// The strategy name is unknown; the message lists the known ones.
    UnknownStrategy(String),
    /// The body is not JSON.
    BadBody(String),
    /// The link did not deliver the emergency stop (or the device refused it).
    NotConfirmed(String),
}

impl std::fmt::Display for ControlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::RunInProgress => f.write_str("a run is in progress: stop it first"),
            Self::NoRun => f.write_str("no run in progress"),
            Self::UnknownStrategy(m) => f.write_str(m),
            Self::BadBody(m) => write!(f, "the body is not JSON: {m}"),
            Self::NotConfirmed(m) => write!(f, "emergency stop not confirmed: {m}"),
        }
    }
}

impl std::error::Error for ControlError {}

fn header<'a>(req: &'a Request, name: &str) -> Option<&'a str> {
    req.headers()
        .iter()
        .find(|h| h.field.as_str().as_str().eq_ignore_ascii_case(name))
        .map(|h| h.value.as_str())
}

fn h(name: &str, value: &str) -> Header {
    // Our names and values are ASCII: this cannot fail.
    Header::from_bytes(name.as_bytes(), value.as_bytes()).unwrap_or_else(|()| unreachable!("ASCII header"))
}

fn text(status: u16, body: &str) -> Response<std::io::Cursor<Vec<u8>>> {
    Response::from_string(body)
        .with_status_code(StatusCode(status))
        .with_header(h("Content-Type", "text/plain; charset=utf-8"))
}

/// Why a request is refused, if it is: the peer, `Host` and `Origin` checks.
pub fn refusal(
    peer_loopback: bool,
    host: Option<&str>,
    origin: Option<&str>,
    port: u16,
) -> Option<&'static str> {
    if !peer_loopback {
        return Some("only local connections are served");
    }
    let hosts = [format!("127.0.0.1:{port}"), format!("localhost:{port}")];
    match host {
        Some(hv) if hosts.iter().any(|a| a.eq_ignore_ascii_case(hv.trim())) => {}
        _ => return Some("Host header must be 127.0.0.1:PORT or localhost:PORT"),
    }
    if let Some(o) = origin {
        let ok = hosts
            .iter()
            .any(|a| format!("http://{a}").eq_ignore_ascii_case(o.trim()));
        if !ok {
            return Some("requests from other sites are refused");
        }
    }
    None
}

fn asset(req: Request, body: &'static str, mime: &str, port: u16) {
    let csp = format!(
        "default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'; \
         connect-src 'self' ws://127.0.0.1:{port} ws://localhost:{port}"
    );
    let resp = Response::from_data(body.as_bytes())
        .with_header(h("Content-Type", mime))
        .with_header(h("Cache-Control", "no-store"))
        .with_header(h("X-Content-Type-Options", "nosniff"))
        .with_header(h("Content-Security-Policy", &csp));
    let _ = req.respond(resp);
}

fn websocket(req: Request, hub: &Arc<Hub>, controls: Option<&Arc<dyn Controls>>) {
    let Some(key) = header(&req, "Sec-WebSocket-Key").map(str::to_owned) else {
        let _ = req.respond(text(400, "missing Sec-WebSocket-Key"));
        return;
    };
    let resp = Response::empty(StatusCode(101)).with_header(h(
        "Sec-WebSocket-Accept",
        &tungstenite::handshake::derive_accept_key(key.as_bytes()),
    ));
    let stream = req.upgrade("websocket", resp);
    let (rx, before) = hub.subscribe();
    if before == 0 {
        if let Some(c) = controls {
            c.first_viewer();
        }
    }
    std::thread::spawn(move || {
        let mut ws = WebSocket::from_raw_socket(stream, Role::Server, None);
        // The page only listens; a closed page makes a send fail, which ends
        // this thread and drops its queue (the run goes on).
        while let Ok(msg) = rx.recv() {
            if ws.send(Message::Text(msg)).is_err() {
                break;
            }
        }
    });
}

fn control(mut req: Request, controls: Option<&Arc<dyn Controls>>) {
    let Some(c) = controls else {
        let _ = req.respond(text(409, "this is a replay: there is no run to control"));
        return;
    };
    let path = req.url().split('?').next().unwrap_or("").to_string();
    let mut body = String::new();
    if req.as_reader().take(4096).read_to_string(&mut body).is_err() {
        let _ = req.respond(text(400, "the body is not UTF-8 text"));
        return;
    }
    let result = match path.as_str() {
        "/api/start" => {
            let strategy = if body.trim().is_empty() {
                Ok(None)
            } else {
                serde_json::from_str::<serde_json::Value>(&body)
                    .map_err(|e| ControlError::BadBody(e.to_string()))
                    .map(|v| v.get("strategy").and_then(|s| s.as_str()).map(str::to_owned))
            };
            strategy.and_then(|s| c.start(s.as_deref()))
        }
        "/api/stop" => c.stop(),
        "/api/estop" => c.estop(),
        _ => {
            let _ = req.respond(text(404, "no such endpoint"));
            return;
        }
    };
    let (code, json) = match result {
        Ok(()) => (200, serde_json::json!({ "ok": true })),
        Err(e) => (409, serde_json::json!({ "ok": false, "error": e.to_string() })),
    };
    let _ = req.respond(
        Response::from_string(json.to_string())
            .with_status_code(StatusCode(code))
            .with_header(h("Content-Type", "application/json")),
    );
}

/// Serves requests until the process ends.
pub fn serve(server: &tiny_http::Server, port: u16, hub: &Arc<Hub>, controls: Option<&Arc<dyn Controls>>) {
    for req in server.incoming_requests() {
        let peer_loopback = req.remote_addr().is_some_and(|a| a.ip().is_loopback());
        if let Some(why) = refusal(peer_loopback, header(&req, "Host"), header(&req, "Origin"), port) {
            let _ = req.respond(text(403, why));
            continue;
        }
        let path = req.url().split('?').next().unwrap_or("").to_string();
        match (req.method(), path.as_str()) {
            (Method::Get, "/" | "/index.html") => asset(req, INDEX_HTML, "text/html; charset=utf-8", port),
            (Method::Get, "/viewer.js") => asset(req, VIEWER_JS, "text/javascript; charset=utf-8", port),
            (Method::Get, "/live.js") => asset(req, LIVE_JS, "text/javascript; charset=utf-8", port),
            (Method::Get, "/view.css") => asset(req, VIEW_CSS, "text/css; charset=utf-8", port),
            (Method::Get, "/favicon.ico") => {
                let _ = req.respond(Response::empty(StatusCode(204)));
            }
            (Method::Get, "/ws") => {
                let upgrade = header(&req, "Upgrade").is_some_and(|u| u.eq_ignore_ascii_case("websocket"));
                if upgrade {
                    websocket(req, hub, controls);
                } else {
                    let _ = req.respond(text(400, "expected a WebSocket upgrade"));
                }
            }
            (Method::Get, "/api/status") => {
                let (viewers, dropped) = hub.counts();
                let mut s = controls.map_or_else(|| serde_json::json!({ "mode": "replay" }), |c| c.status());
                s["viewers"] = serde_json::json!(viewers);
                s["dropped_messages"] = serde_json::json!(dropped);
                let _ = req.respond(
                    Response::from_string(s.to_string()).with_header(h("Content-Type", "application/json")),
                );
            }
            (Method::Post, _) if path.starts_with("/api/") => control(req, controls),
            _ => {
                let _ = req.respond(text(404, "not found"));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_other_peers_hosts_and_origins() {
        let p = 8765;
        assert_eq!(refusal(true, Some("127.0.0.1:8765"), None, p), None);
        assert_eq!(
            refusal(true, Some("LOCALHOST:8765"), Some("http://localhost:8765"), p),
            None
        );
        assert!(refusal(false, Some("127.0.0.1:8765"), None, p).is_some());
        assert!(refusal(true, None, None, p).is_some());
        assert!(refusal(true, Some("evil.example:8765"), None, p).is_some());
        assert!(refusal(true, Some("127.0.0.1:8766"), None, p).is_some());
        assert!(refusal(true, Some("127.0.0.1:8765"), Some("http://evil.example"), p).is_some());
        assert!(refusal(true, Some("127.0.0.1:8765"), Some("null"), p).is_some());
    }

    #[test]
    fn late_pages_get_setup_status_and_the_run_so_far() {
        let hub = Hub::default();
        let (early, before) = hub.subscribe();
        assert_eq!(before, 0);
        hub.status("s".into());
        hub.begin("setup".into(), "start".into());
        hub.broadcast("f1".into());
        let (late, before) = hub.subscribe();
        assert_eq!(before, 1);
        hub.broadcast("f2".into());
        let got = |rx: &Receiver<Utf8Bytes>| rx.try_iter().map(|m| m.as_str().to_owned()).collect::<Vec<_>>();
        assert_eq!(got(&early), ["s", "setup", "start", "f1", "f2"]);
        assert_eq!(got(&late), ["setup", "s", "start", "f1", "f2"]);
        drop(early);
        hub.broadcast("f3".into());
        assert_eq!(hub.counts(), (1, 0));
        // A long run: late pages get its start and the latest BACKLOG messages.
        for k in 0..BACKLOG + 5 {
            hub.broadcast(format!("g{k}"));
        }
        let (later, _) = hub.subscribe();
        let got = got(&later);
        assert_eq!(got.len(), 3 + BACKLOG);
        assert_eq!(&got[..4], ["setup", "s", "start", "g5"]);
    }
}
