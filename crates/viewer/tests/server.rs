//! The viewer server on an ephemeral port: page, stream, controls, human results, bad input.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

fn start(humans: PathBuf) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let server = viewer::Server::new(
        viewer::Config {
            preset: "dqn".into(),
            humans_file: humans,
            default_agent: "pb-uniform".into(),
            log: false,
        },
        viewer::session::Players::default(),
    );
    let s = Arc::clone(&server);
    std::thread::spawn(move || s.serve(listener));
    addr
}

/// `raw` with a `Host` header naming the server, as a browser would send (`Host: x` stands
/// for it; a request that names another host keeps it).
fn with_host(raw: &str, addr: &str) -> String {
    if raw.contains("\r\nHost: x\r\n") {
        return raw.replace("\r\nHost: x\r\n", &format!("\r\nHost: {addr}\r\n"));
    }
    match raw.split_once("\r\n") {
        Some((first, rest)) if !raw.contains("\r\nHost:") => {
            format!("{first}\r\nHost: {addr}\r\n{rest}")
        }
        _ => raw.to_string(),
    }
}

fn request(addr: &str, raw: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(with_host(raw, addr).as_bytes()).unwrap();
    let mut out = String::new();
    let _ = s.read_to_string(&mut out);
    let code = out
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = out.split_once("\r\n\r\n").map_or("", |b| b.1).to_string();
    (code, body)
}

fn post(addr: &str, body: &str) -> (u16, String) {
    request(
        addr,
        &format!(
            "POST /control HTTP/1.1\r\nHost: x\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        ),
    )
}

/// Opens a stream and returns a reader positioned after the headers.
fn stream(addr: &str, query: &str) -> BufReader<TcpStream> {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(s, "GET /stream?{query} HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut r = BufReader::new(s);
    let mut line = String::new();
    r.read_line(&mut line).unwrap();
    assert!(line.starts_with("HTTP/1.1 200"), "{line}");
    loop {
        line.clear();
        r.read_line(&mut line).unwrap();
        if line == "\r\n" {
            break;
        }
    }
    r
}

fn next_event(r: &mut BufReader<TcpStream>) -> serde_json::Value {
    let mut line = String::new();
    loop {
        line.clear();
        assert!(r.read_line(&mut line).unwrap() > 0, "stream ended");
        if let Some(json) = line.strip_prefix("data: ") {
            return serde_json::from_str(json.trim()).expect("well-formed JSON state");
        }
    }
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("pbbot-viewer-{name}-{}.jsonl", std::process::id()))
}

#[test]
fn page_and_config_are_served_and_bad_requests_get_reasons() {
    let addr = start(temp("page"));
    let (code, body) = request(&addr, "GET / HTTP/1.1\r\nHost: x\r\n\r\n");
    assert_eq!(code, 200);
    assert!(body.contains("<canvas") && body.contains("EventSource"));
    assert!(
        !body.contains("http://") && !body.contains("https://"),
        "no external assets"
    );
    let (code, body) = request(&addr, "GET /config HTTP/1.1\r\n\r\n");
    assert_eq!(code, 200);
    let v: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["agents"], serde_json::json!(["pb-uniform", "human"]));
    for (raw, want) in [
        ("GET /nope HTTP/1.1\r\n\r\n", 404),
        ("DELETE / HTTP/1.1\r\n\r\n", 405),
        ("garbage\r\n\r\n", 400),
        ("GET /stream?session=a%20b HTTP/1.1\r\n\r\n", 400),
        ("GET /stream?session=x&agent=pb-cnn HTTP/1.1\r\n\r\n", 400),
        (
            "GET /stream?session=x&budget=samples&value=-3 HTTP/1.1\r\n\r\n",
            400,
        ),
        (
            "POST /control HTTP/1.1\r\nContent-Length: 999999999\r\n\r\n",
            400,
        ),
    ] {
        let (code, body) = request(&addr, raw);
        assert_eq!(code, want, "{raw:?}: {body}");
        if want == 400 {
            assert!(body.contains("error"), "{body}");
        }
    }
    assert_eq!(post(&addr, "{not json").0, 400);
    assert_eq!(post(&addr, r#"{"session":"none","cmd":"flap"}"#).0, 404);
    // The server is still up after all that.
    assert_eq!(request(&addr, "GET /config HTTP/1.1\r\n\r\n").0, 200);
}

#[test]
fn a_bot_stream_carries_states_with_plans_and_obeys_pause() {
    let addr = start(temp("bot"));
    let mut r = stream(
        &addr,
        "session=bot1&agent=pb-uniform&budget=samples&value=32&seed=3&speed=8",
    );
    assert_eq!(next_event(&mut r)["type"], "hello");
    let mut last_frame = 0;
    for _ in 0..5 {
        let s = next_event(&mut r);
        assert_eq!(s["type"], "frame");
        assert_eq!(s["seed"], 3);
        let frame = s["frame"].as_u64().unwrap();
        assert_eq!(frame, last_frame + 1);
        last_frame = frame;
        assert!(s["bird"]["y"].as_f64().unwrap().is_finite());
        assert!(!s["pipes"].as_array().unwrap().is_empty());
        let plans = s["plans"].as_array().unwrap();
        assert!(!plans.is_empty() && plans.len() <= 24);
        assert!(s["planner"]["samples"].as_u64().unwrap() >= 32);
        assert!(s["physics"]["text"].as_str().unwrap().contains("gravity"));
    }
    // A second tab at the same time gets its own game.
    let mut other = stream(
        &addr,
        "session=bot2&agent=pb-uniform&budget=samples&value=16",
    );
    assert_eq!(next_event(&mut other)["type"], "hello");
    assert_eq!(next_event(&mut other)["frame"], 1);
    drop(other);
    // Malformed and unknown commands are refused; known ones are applied.
    assert_eq!(post(&addr, r#"{"session":"bot1","cmd":"dance"}"#).0, 400);
    assert_eq!(
        post(&addr, r#"{"session":"bot1","cmd":"speed","value":99}"#).0,
        400
    );
    assert_eq!(post(&addr, r#"{"session":"bot1","cmd":"pause"}"#).0, 200);
    // Frames in flight drain, then the stream says it is paused and sends no more frames.
    loop {
        let s = next_event(&mut r);
        if s["type"] == "status" {
            assert_eq!(s["paused"], true);
            break;
        }
    }
    // Each step advances exactly one frame.
    assert_eq!(post(&addr, r#"{"session":"bot1","cmd":"step"}"#).0, 200);
    let first = next_event(&mut r);
    assert_eq!(first["paused"], true);
    assert_eq!(post(&addr, r#"{"session":"bot1","cmd":"step"}"#).0, 200);
    let second = next_event(&mut r);
    assert_eq!(
        second["frame"].as_u64().unwrap(),
        first["frame"].as_u64().unwrap() + 1
    );
    assert!(first["frame"].as_u64().unwrap() > last_frame);
}

#[test]
fn a_human_game_through_the_protocol_records_a_result_line() {
    let file = temp("human");
    let _ = std::fs::remove_file(&file);
    let addr = start(file.clone());
    let mut r = stream(&addr, "session=h1&agent=human&seed=11");
    assert_eq!(next_event(&mut r)["type"], "hello");
    // Flap once, then let the bird fall to the ground.
    assert_eq!(post(&addr, r#"{"session":"h1","cmd":"flap"}"#).0, 200);
    let mut flapped = false;
    let over = loop {
        let s = next_event(&mut r);
        flapped |= s["action"] == 1;
        if s["over"] == true {
            break s;
        }
    };
    assert!(flapped, "the flap reached the game");
    assert_eq!(over["crash"], "ground");
    // The line is written when the game ends.
    std::thread::sleep(Duration::from_millis(200));
    let (games, bad) = viewer::humans::read(&file).unwrap();
    assert_eq!((games.len(), bad), (1, 0));
    let g = &games[0];
    assert_eq!(g.seed, 11);
    assert_eq!(g.frames, over["frame"].as_u64().unwrap());
    assert_eq!(g.actions.len() as u64, g.frames);
    assert!(g.actions.contains('1'));
    // Replaying the recorded actions gives the recorded game.
    let mut env = flappy::Env::new(flappy::Preset::Dqn.rules(), flappy::Limits::default());
    env.reset(g.seed);
    let mut last = None;
    for c in g.actions.chars() {
        last = Some(env.step(if c == '1' {
            flappy::Action::Flap
        } else {
            flappy::Action::Idle
        }));
    }
    let last = last.unwrap();
    assert!(last.terminated);
    assert_eq!(last.info.score, g.score);
    // A flap starts the next game with the next seed.
    assert_eq!(post(&addr, r#"{"session":"h1","cmd":"flap"}"#).0, 200);
    let s = next_event(&mut r);
    assert_eq!(
        (s["seed"].as_u64(), s["frame"].as_u64()),
        (Some(12), Some(1))
    );
    let _ = std::fs::remove_file(&file);
}

#[test]
fn pages_of_other_sites_and_rebound_names_are_refused() {
    let addr = start(temp("origin"));
    let port = addr.rsplit_once(':').unwrap().1;
    let control = r#"{"session":"none","cmd":"flap"}"#;
    for (headers, want) in [
        (format!("Host: {addr}"), 404),
        (format!("Host: localhost:{port}"), 404),
        (format!("Host: {addr}\r\nOrigin: http://{addr}"), 404),
        (format!("Host: evil.example:{port}"), 403),
        (format!("Host: {addr}\r\nOrigin: http://evil.example"), 403),
        ("Host: 127.0.0.1:1".to_string(), 403),
    ] {
        let raw = format!(
            "POST /control HTTP/1.1\r\n{headers}\r\nContent-Length: {}\r\n\r\n{control}",
            control.len()
        );
        let (code, body) = request(&addr, &raw);
        assert_eq!(code, want, "{headers}: {body}");
    }
    let (code, _) = request(
        &addr,
        &format!(
            "GET /stream?session=h&agent=human HTTP/1.1\r\nHost: {addr}\r\nOrigin: http://evil.example\r\n\r\n"
        ),
    );
    assert_eq!(code, 403, "a foreign page cannot start a human game");
}

#[test]
fn a_trickling_client_is_cut_off_and_others_are_served_meanwhile() {
    let addr = start(temp("slow"));
    let mut slow = TcpStream::connect(&addr).unwrap();
    slow.set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let started = std::time::Instant::now();
    // One byte a second, never finishing the head.
    let mut cut = false;
    for b in "GET / HTTP/1.1\r\nX-Slow: aaaaaaaaaaaaaaaaaaaaaaaaaa".bytes() {
        if slow.write_all(&[b]).is_err() {
            cut = true;
            break;
        }
        assert_eq!(request(&addr, "GET /config HTTP/1.1\r\n\r\n").0, 200);
        std::thread::sleep(Duration::from_millis(500));
        if started.elapsed() > viewer::HEAD_DEADLINE + Duration::from_secs(3) {
            break;
        }
    }
    let mut reply = String::new();
    let _ = slow.read_to_string(&mut reply);
    assert!(
        cut || reply.contains("400"),
        "the server waited on a trickling head: {reply:?}"
    );
    assert!(started.elapsed() < viewer::HEAD_DEADLINE + Duration::from_secs(5));
}

#[test]
fn connections_beyond_the_cap_get_503_and_the_server_stays_up() {
    let addr = start(temp("cap"));
    // Idle connections that never send a byte hold their slots.
    let idle: Vec<TcpStream> = (0..viewer::MAX_CONNECTIONS)
        .map(|_| TcpStream::connect(&addr).unwrap())
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    let (code, _) = request(&addr, "GET /config HTTP/1.1\r\n\r\n");
    assert_eq!(code, 503);
    drop(idle);
    // Their threads notice the close and free the slots.
    let mut code = 0;
    for _ in 0..50 {
        code = request(&addr, "GET /config HTTP/1.1\r\n\r\n").0;
        if code == 200 {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert_eq!(code, 200);
}
