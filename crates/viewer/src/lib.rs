//! `pbbot watch`: a local web page that shows the game live with the plans the bot imagined,
//! and lets people play.
//!
//! Plain HTTP/1.1 on std threads, one thread per connection: the page and its script are
//! compiled into the binary (no CDN, works offline); `GET /stream?…` is a Server-Sent Events
//! stream that plays one game session at 30 fps × speed and sends each frame as JSON;
//! `POST /control` steers a session (flap, pause, step, speed). A slow or closed client only
//! blocks or ends its own thread; bad requests get a 400 with a reason and a log line.
//!
//! Bounds: at most [`MAX_CONNECTIONS`] connections at once (more get a 503), a request head
//! must arrive whole within [`HEAD_DEADLINE`], accept errors back off instead of spinning, and
//! a request whose `Host` is not an address of this server (a DNS-rebinding page) or whose
//! `Origin` is another site's (any page the user visits) is refused with a 403: only the page
//! this server sends may start games or flap.

// Library code reports errors; the few `expect`s left state an invariant in their message.
#![cfg_attr(not(test), deny(clippy::unwrap_used))]

mod error;
pub mod humans;
pub mod session;

pub use error::Error;
use error::refused;

use session::{Controls, Players, SessionSpec};
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The page.
pub const INDEX_HTML: &str = include_str!("../assets/index.html");

/// Largest request head and body we read.
const MAX_HEAD: usize = 16 * 1024;
const MAX_BODY: usize = 64 * 1024;
/// Most connections served at once (each holds a thread; a game stream holds one for as long
/// as it plays).
pub const MAX_CONNECTIONS: usize = 64;
/// Time a client has to send a whole request head and body.
pub const HEAD_DEADLINE: Duration = Duration::from_secs(10);

/// Server settings.
#[derive(Clone, Debug)]
pub struct Config {
    /// Rule preset name.
    pub preset: String,
    /// Where human games are appended.
    pub humans_file: PathBuf,
    /// The agent the page starts with.
    pub default_agent: String,
    /// Log each request to stderr.
    pub log: bool,
}

/// Shared server state.
pub struct Server {
    config: Config,
    players: Players,
    sessions: Mutex<HashMap<String, Arc<Mutex<Controls>>>>,
    /// Connections being served now.
    open: AtomicUsize,
}

/// Counts a connection while it is served.
struct Slot<'a>(&'a AtomicUsize);

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

impl Server {
    /// A server with the given models (see [`Players`]).
    pub fn new(config: Config, players: Players) -> Arc<Server> {
        Arc::new(Server {
            config,
            players,
            sessions: Mutex::new(HashMap::new()),
            open: AtomicUsize::new(0),
        })
    }

    fn log(&self, line: &str) {
        if self.config.log {
            // Not `eprintln!`, which panics when stderr cannot be written (a full disk): the
            // server goes on serving its clients.
            let _ = writeln!(std::io::stderr(), "watch: {line}");
        }
    }

    /// Accepts connections forever, one thread each, at most [`MAX_CONNECTIONS`] at once.
    pub fn serve(self: &Arc<Self>, listener: TcpListener) {
        let bound = listener.local_addr().ok();
        for stream in listener.incoming() {
            let mut stream = match stream {
                Ok(s) => s,
                Err(e) => {
                    // Out of file descriptors, say: wait for some to close instead of spinning.
                    self.log(&format!("accept failed: {e}"));
                    std::thread::sleep(Duration::from_millis(50));
                    continue;
                }
            };
            if self.open.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
                self.open.fetch_sub(1, Ordering::SeqCst);
                self.log("refused a connection: too many open");
                let _ = stream.set_write_timeout(Some(Duration::from_secs(1)));
                let _ = respond(
                    &mut stream,
                    503,
                    "application/json",
                    &error_json("too many connections; try again"),
                );
                continue;
            }
            let server = Arc::clone(self);
            let spawned = std::thread::Builder::new().spawn(move || {
                let _slot = Slot(&server.open);
                server.handle(stream, bound);
            });
            if let Err(e) = spawned {
                // The closure (and its slot) was dropped with the failed spawn.
                self.log(&format!("cannot start a thread: {e}"));
            }
        }
    }

    fn handle(&self, mut stream: TcpStream, bound: Option<std::net::SocketAddr>) {
        let request = match read_request(&mut stream) {
            Ok(r) => r,
            Err(e) => {
                self.log(&format!("bad request: {e}"));
                let _ = respond(&mut stream, 400, "application/json", &error_json(&e));
                return;
            }
        };
        self.log(&format!("{} {}", request.method, request.path));
        if let Err(e) = check_sender(&request, bound) {
            self.log(&format!("refused {} {}: {e}", request.method, request.path));
            let _ = respond(&mut stream, 403, "application/json", &error_json(&e));
            return;
        }
        let result = match (request.method.as_str(), request.path.as_str()) {
            ("GET", "/") | ("GET", "/index.html") => {
                respond(&mut stream, 200, "text/html; charset=utf-8", INDEX_HTML)
            }
            ("GET", "/config") => {
                let body = serde_json::json!({
                    "preset": self.config.preset,
                    "default_agent": self.config.default_agent,
                    "agents": self.players.available(),
                });
                respond(&mut stream, 200, "application/json", &body.to_string())
            }
            ("GET", "/stream") => {
                self.stream(stream, &request.query);
                return;
            }
            ("POST", "/control") => {
                let (code, body) = self.control(&request.body);
                respond(&mut stream, code, "application/json", &body)
            }
            ("GET", _) | ("POST", _) => respond(
                &mut stream,
                404,
                "application/json",
                &error_json("no such page"),
            ),
            _ => respond(
                &mut stream,
                405,
                "application/json",
                &error_json("only GET and POST"),
            ),
        };
        if let Err(e) = result {
            self.log(&format!("write failed: {e}"));
        }
    }

    fn control(&self, body: &[u8]) -> (u16, String) {
        let msg: serde_json::Value = match serde_json::from_slice(body) {
            Ok(v) => v,
            Err(e) => {
                self.log(&format!("malformed control message: {e}"));
                return (400, error_json(format!("not JSON: {e}")));
            }
        };
        let Some(id) = msg.get("session").and_then(|s| s.as_str()) else {
            return (400, error_json("missing \"session\""));
        };
        let Some(controls) = self
            .sessions
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(id)
            .cloned()
        else {
            return (404, error_json("no such session (its stream ended?)"));
        };
        let mut c = controls.lock().unwrap_or_else(|e| e.into_inner());
        match c.apply(&msg) {
            Ok(()) => (200, r#"{"ok":true}"#.to_string()),
            Err(e) => {
                self.log(&format!("bad control message: {e}"));
                (400, error_json(&e))
            }
        }
    }

    fn stream(&self, mut stream: TcpStream, query: &HashMap<String, String>) {
        let spec = match SessionSpec::from_query(query, &self.config.default_agent) {
            Ok(s) => s,
            Err(e) => {
                self.log(&format!("bad stream request: {e}"));
                let _ = respond(&mut stream, 400, "application/json", &error_json(&e));
                return;
            }
        };
        let mut session = match session::Session::new(
            &spec,
            &self.players,
            &self.config.preset,
            self.config.humans_file.clone(),
        ) {
            Ok(s) => s,
            Err(e) => {
                let _ = respond(&mut stream, 400, "application/json", &error_json(&e));
                return;
            }
        };
        let head = "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-cache\r\nConnection: keep-alive\r\n\r\n";
        if stream.write_all(head.as_bytes()).is_err() {
            return;
        }
        // A stalled reader must not hold its thread forever.
        let _ = stream.set_write_timeout(Some(Duration::from_secs(10)));
        let controls = session.controls();
        self.sessions
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(spec.session.clone(), controls);
        self.log(&format!(
            "session {} started ({})",
            spec.session, spec.agent
        ));
        let reason = session.run(&mut stream);
        self.sessions
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&spec.session);
        self.log(&format!("session {} ended: {reason}", spec.session));
    }
}

/// A parsed request.
struct Request {
    method: String,
    path: String,
    query: HashMap<String, String>,
    body: Vec<u8>,
    /// The `Host` and `Origin` headers, if sent.
    host: Option<String>,
    origin: Option<String>,
}

/// Refuses requests from pages that are not ours: a `Host` that names this server by anything
/// but an IP address or `localhost` on its port is DNS rebinding; an `Origin` other than the
/// host asked is another site's page. Requests without `Origin` (curl, tests) pass.
fn check_sender(request: &Request, bound: Option<std::net::SocketAddr>) -> Result<(), Error> {
    let Some(host) = request.host.as_deref() else {
        return Err(refused!("a Host header is required"));
    };
    let (name, port) = match host.rsplit_once(':') {
        Some((n, p)) if !n.ends_with(']') || host.starts_with('[') => (n, p.parse::<u16>().ok()),
        _ => (host, Some(80)),
    };
    let name = name.trim_start_matches('[').trim_end_matches(']');
    let is_ours = (name.eq_ignore_ascii_case("localhost")
        || name.parse::<std::net::IpAddr>().is_ok())
        && bound.is_none_or(|b| port == Some(b.port()));
    if !is_ours {
        return Err(refused!("Host `{host}` is not this server"));
    }
    if let Some(origin) = request.origin.as_deref() {
        let same = origin
            .strip_prefix("http://")
            .is_some_and(|o| o.trim_end_matches('/').eq_ignore_ascii_case(host));
        if !same {
            return Err(refused!("requests from `{origin}` are not accepted"));
        }
    }
    Ok(())
}

/// Reads from a stream until a deadline: every read waits at most the time left, so a client
/// that trickles bytes cannot hold the connection past it.
struct Deadline<'a> {
    stream: &'a TcpStream,
    until: std::time::Instant,
}

impl Read for Deadline<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let left = self
            .until
            .saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::TimedOut,
                "the request took too long to arrive",
            ));
        }
        self.stream.set_read_timeout(Some(left))?;
        (&mut &*self.stream).read(buf)
    }
}

fn error_json(message: impl std::fmt::Display) -> String {
    serde_json::json!({ "error": message.to_string() }).to_string()
}

fn respond(stream: &mut TcpStream, code: u16, kind: &str, body: &str) -> std::io::Result<()> {
    let reason = match code {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        503 => "Service Unavailable",
        _ => "Error",
    };
    let head = format!(
        "HTTP/1.1 {code} {reason}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    stream.write_all(body.as_bytes())?;
    stream.flush()
}

/// Decodes `%xx` and `+` in a query component (a malformed escape is kept as is).
fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (bytes[i], hex) {
            (b'+', _) => out.push(b' '),
            (b'%', Some(b)) => {
                out.push(b);
                i += 2;
            }
            (b, _) => out.push(b),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Parses `a=1&b=2`.
pub fn parse_query(q: &str) -> HashMap<String, String> {
    q.split('&')
        .filter(|p| !p.is_empty())
        .map(|p| match p.split_once('=') {
            Some((k, v)) => (percent_decode(k), percent_decode(v)),
            None => (percent_decode(p), String::new()),
        })
        .collect()
}

fn read_request(stream: &mut TcpStream) -> Result<Request, Error> {
    let mut reader = BufReader::new(Deadline {
        stream,
        until: std::time::Instant::now() + HEAD_DEADLINE,
    });
    parse_request(&mut reader)
}

/// Parses one request (head and body) from `reader`.
fn parse_request(reader: &mut impl BufRead) -> Result<Request, Error> {
    let mut head = Vec::new();
    loop {
        let mut line = Vec::new();
        let n = (&mut *reader)
            .take((MAX_HEAD - head.len()) as u64 + 1)
            .read_until(b'\n', &mut line)
            .map_err(|e| refused!("{e}"))?;
        if n == 0 {
            return Err(refused!("connection closed before the request ended"));
        }
        head.extend_from_slice(&line);
        if head.len() > MAX_HEAD {
            return Err(refused!("request head too large"));
        }
        if line == b"\r\n" || line == b"\n" {
            break;
        }
    }
    let head = String::from_utf8(head).map_err(|_| refused!("request head is not UTF-8"))?;
    let mut lines = head.lines();
    let first = lines.next().unwrap_or("");
    let mut parts = first.split_whitespace();
    let (method, target) = match (parts.next(), parts.next(), parts.next()) {
        (Some(m), Some(t), Some(v)) if v.starts_with("HTTP/1.") => (m.to_string(), t),
        _ => return Err(refused!("malformed request line `{first}`")),
    };
    let mut length = 0usize;
    let (mut host, mut origin) = (None, None);
    for l in lines {
        if let Some((k, v)) = l.split_once(':') {
            let k = k.trim();
            if k.eq_ignore_ascii_case("content-length") {
                length = v
                    .trim()
                    .parse()
                    .map_err(|_| refused!("bad Content-Length"))?;
            } else if k.eq_ignore_ascii_case("host") {
                host = Some(v.trim().to_string());
            } else if k.eq_ignore_ascii_case("origin") {
                origin = Some(v.trim().to_string());
            }
        }
    }
    if length > MAX_BODY {
        return Err(refused!(
            "body of {length} bytes is over the {MAX_BODY}-byte limit"
        ));
    }
    let mut body = vec![0; length];
    reader
        .read_exact(&mut body)
        .map_err(|e| refused!("body: {e}"))?;
    let (path, query) = match target.split_once('?') {
        Some((p, q)) => (p.to_string(), parse_query(q)),
        None => (target.to_string(), HashMap::new()),
    };
    Ok(Request {
        method,
        path,
        query,
        body,
        host,
        origin,
    })
}

#[cfg(test)]
mod fuzz {
    //! Request bytes from a hostile client: a request or an error, never a panic.

    use super::*;
    use proptest::prelude::*;

    const GOOD: &[u8] = b"POST /control?x=%41+b&y HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nOrigin: http://127.0.0.1:8080\r\nContent-Length: 28\r\n\r\n{\"session\":\"s\",\"cmd\":\"flap\"}";

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        #[test]
        fn random_bytes_are_a_request_or_an_error(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            let _ = parse_request(&mut &bytes[..]);
        }

        #[test]
        fn mutated_requests_are_a_request_or_an_error(
            at in 0usize..200, kind in 0u8..3,
            insert in prop_oneof![
                Just(b"99999999999999999999".to_vec()), Just(b"%".to_vec()), Just(b"%zz".to_vec()),
                Just(b"\r\n".to_vec()), Just(b":".to_vec()), Just(vec![0xff]),
                proptest::collection::vec(any::<u8>(), 0..6),
            ],
        ) {
            let mut b = GOOD.to_vec();
            let at = at % b.len();
            match kind {
                0 => b[at] = insert.first().copied().unwrap_or(b'x'),
                1 => b.truncate(at),
                _ => b.splice(at..at, insert.iter().copied()).for_each(drop),
            }
            if let Ok(r) = parse_request(&mut &b[..]) {
                let _ = check_sender(&r, None);
            }
        }
    }

    #[test]
    fn the_good_request_parses() {
        let r = parse_request(&mut &GOOD[..]).unwrap();
        assert_eq!((r.method.as_str(), r.path.as_str()), ("POST", "/control"));
        assert_eq!(r.query["x"], "A b");
        assert!(check_sender(&r, None).is_ok());
    }
}
