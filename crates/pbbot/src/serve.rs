//! `pbbot serve`: the agent protocol (JSON lines over stdio or TCP; see docs/protocol.md).
//!
//! Each connection is one session: `hello`, then `reset` and one `obs` per frame, answered by
//! an `action`. The bot fits the game's physics online from the observations, so it can play
//! Flappy Bird variants it has never seen.

use crate::cli::AgentArgs;
use anyhow::{Context, Result, bail};
use clap::Args;
use flappy::agents::Agent;
use flappy::{BirdBox, Observation, PipeView};
use planner::agent::PbAgent;
use serde::Deserialize;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;

/// The protocol version this server speaks.
pub const PROTOCOL_VERSION: u64 = 1;
/// Longest accepted message, in bytes.
pub const MAX_LINE: usize = 1 << 20;
const ACTIONS: [&str; 2] = ["idle", "flap"];

#[derive(Args)]
pub struct ServeArgs {
    #[command(flatten)]
    pub agent: AgentArgs,
    /// Serve one session on standard input / output.
    #[arg(long, conflicts_with = "tcp")]
    pub stdio: bool,
    /// Listen on this address (e.g. 127.0.0.1:7878); sessions are served one at a time.
    #[arg(long, value_name = "ADDR")]
    pub tcp: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BirdMsg {
    x: f64,
    y: f64,
    #[serde(default = "default_bird_w")]
    w: f64,
    #[serde(default = "default_bird_h")]
    h: f64,
}

fn default_bird_w() -> f64 {
    34.0
}
fn default_bird_h() -> f64 {
    24.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PipeMsg {
    x: f64,
    gap_top: f64,
    gap_bottom: f64,
    #[serde(default = "default_pipe_w")]
    width: f64,
}

fn default_pipe_w() -> f64 {
    52.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScreenMsg {
    w: f64,
    h: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObsMsg {
    bird: BirdMsg,
    #[serde(default)]
    pipes: Vec<PipeMsg>,
    ground_y: f64,
    #[serde(default)]
    screen: Option<ScreenMsg>,
    /// Optional pixels; accepted for compatibility, not used by the physics bot.
    #[serde(default)]
    #[allow(dead_code)]
    frame: Option<Value>,
}

impl ObsMsg {
    fn to_observation(&self) -> Result<Observation, String> {
        let screen = self.screen.as_ref().map_or((288.0, 512.0), |s| (s.w, s.h));
        let nums = [
            self.bird.x,
            self.bird.y,
            self.bird.w,
            self.bird.h,
            self.ground_y,
            screen.0,
            screen.1,
        ];
        if nums.iter().any(|v| !v.is_finite()) || self.bird.w <= 0.0 || self.bird.h <= 0.0 {
            return Err("bird, ground_y and screen must be finite, sizes positive".into());
        }
        if self.pipes.len() > flappy::MAX_PIPES {
            return Err(format!("at most {} pipes", flappy::MAX_PIPES));
        }
        let mut pipes = Vec::with_capacity(self.pipes.len());
        for p in &self.pipes {
            if ![p.x, p.gap_top, p.gap_bottom, p.width]
                .iter()
                .all(|v| v.is_finite())
                || p.gap_bottom <= p.gap_top
                || p.width <= 0.0
            {
                return Err("each pipe needs finite x, width > 0 and gap_bottom > gap_top".into());
            }
            pipes.push(PipeView {
                x: p.x,
                width: p.width,
                gap_top: p.gap_top,
                gap_bottom: p.gap_bottom,
            });
        }
        pipes.sort_by(|a, b| a.x.total_cmp(&b.x));
        let bird = BirdBox {
            x: self.bird.x,
            y: self.bird.y,
            w: self.bird.w,
            h: self.bird.h,
        };
        Ok(Observation::new(
            bird,
            &pipes,
            self.ground_y,
            screen.0,
            screen.1,
        ))
    }
}

/// One session's state.
struct Session {
    make: Box<dyn Fn() -> PbAgent + Sync>,
    agent: Option<PbAgent>,
    greeted: bool,
    /// Set by `reset`; the first `obs` after it starts the game.
    pending_seed: Option<u64>,
    in_game: bool,
    games: Vec<Value>,
}

impl Session {
    fn error(message: impl Into<String>) -> Value {
        json!({"type": "error", "message": message.into()})
    }

    /// Answers one message line.
    fn handle(&mut self, line: &str) -> Value {
        let msg: Value = match serde_json::from_str(line) {
            Ok(v) => v,
            Err(e) => return Session::error(format!("malformed JSON: {e}")),
        };
        let kind = msg.get("type").and_then(Value::as_str).unwrap_or("");
        match kind {
            "hello" => {
                let version = msg
                    .get("version")
                    .and_then(Value::as_u64)
                    .unwrap_or(PROTOCOL_VERSION);
                if version != PROTOCOL_VERSION {
                    return Session::error(format!(
                        "protocol version {version} is not supported (this server speaks {PROTOCOL_VERSION})"
                    ));
                }
                self.greeted = true;
                json!({"type": "hello", "version": PROTOCOL_VERSION, "actions": ACTIONS,
                       "server": format!("pbbot {}", env!("CARGO_PKG_VERSION"))})
            }
            _ if !self.greeted => Session::error("send hello first"),
            "reset" => {
                let seed = msg
                    .get("seed")
                    .and_then(Value::as_u64)
                    .unwrap_or(self.games.len() as u64);
                self.pending_seed = Some(seed);
                self.in_game = false;
                json!({"type": "ready", "seed": seed})
            }
            "obs" => self.observe(msg),
            "end" => {
                let score = msg.get("score").and_then(Value::as_u64);
                let frames = self.agent.as_ref().map_or(0, |a| a.stats().decisions);
                self.games.push(json!({"score": score, "frames": frames}));
                self.in_game = false;
                json!({"type": "ok"})
            }
            "" => Session::error("message has no \"type\""),
            other => Session::error(format!("unknown message type `{other}`")),
        }
    }

    fn observe(&mut self, mut msg: Value) -> Value {
        if let Some(obj) = msg.as_object_mut() {
            obj.remove("type");
        }
        let parsed: ObsMsg = match serde_json::from_value(msg) {
            Ok(o) => o,
            Err(e) => return Session::error(format!("bad obs: {e}")),
        };
        let obs = match parsed.to_observation() {
            Ok(o) => o,
            Err(e) => return Session::error(format!("bad obs: {e}")),
        };
        if let Some(seed) = self.pending_seed.take() {
            // The world's physics carries over between games of one session.
            let agent = self.agent.get_or_insert_with(|| (self.make)());
            agent.reset(seed, &obs);
            self.in_game = true;
        }
        if !self.in_game {
            return Session::error("send reset before the first obs of a game");
        }
        let agent = self.agent.as_mut().expect("a game has an agent");
        let action = agent.act(&obs, None);
        let s = agent.stats();
        json!({"type": "action", "action": action.index(),
               "decisions": s.decisions, "mean_decision_ms": s.mean_decision_ms(),
               "defaults_in_use": agent.observer().model().defaults_in_use})
    }
}

/// Serves one session from `input` to `output` until EOF.
pub fn session(
    make: Box<dyn Fn() -> PbAgent + Sync>,
    input: impl Read,
    mut output: impl Write,
) -> Result<Vec<Value>> {
    let mut s = Session {
        make,
        agent: None,
        greeted: false,
        pending_seed: None,
        in_game: false,
        games: Vec::new(),
    };
    let mut reader = BufReader::new(input);
    let mut buf = Vec::new();
    loop {
        buf.clear();
        // Read at most MAX_LINE + 1 bytes of a line, so a huge message cannot exhaust memory.
        let n = (&mut reader)
            .take(MAX_LINE as u64 + 1)
            .read_until(b'\n', &mut buf)?;
        if n == 0 {
            break;
        }
        let reply = if buf.len() > MAX_LINE && buf.last() != Some(&b'\n') {
            // Skip the rest of the oversized line.
            let mut rest = Vec::new();
            loop {
                rest.clear();
                let m = (&mut reader)
                    .take(MAX_LINE as u64)
                    .read_until(b'\n', &mut rest)?;
                if m == 0 || rest.last() == Some(&b'\n') {
                    break;
                }
            }
            Session::error(format!("message longer than {MAX_LINE} bytes"))
        } else {
            match std::str::from_utf8(&buf) {
                Ok(line) if line.trim().is_empty() => continue,
                Ok(line) => s.handle(line.trim()),
                Err(_) => Session::error("message is not UTF-8"),
            }
        };
        serde_json::to_writer(&mut output, &reply)?;
        output.write_all(b"\n")?;
        output.flush()?;
    }
    Ok(s.games)
}

pub fn serve(a: ServeArgs) -> Result<()> {
    let make = || -> Result<Box<dyn Fn() -> PbAgent + Sync>> {
        a.agent
            .pb_maker()?
            .context("serve needs a planner agent: --agent pb-uniform or pb-cnn")
    };
    if a.stdio {
        let games = session(make()?, std::io::stdin().lock(), std::io::stdout().lock())?;
        eprintln!("session ended after {} games", games.len());
        return Ok(());
    }
    let Some(addr) = &a.tcp else {
        bail!("choose --stdio or --tcp ADDR");
    };
    let listener = TcpListener::bind(addr).with_context(|| format!("cannot listen on {addr}"))?;
    eprintln!("listening on {}", listener.local_addr()?);
    for stream in listener.incoming() {
        let stream = match stream {
            Ok(s) => s,
            Err(e) => {
                eprintln!("connection failed: {e}");
                continue;
            }
        };
        let peer = stream
            .peer_addr()
            .map(|p| p.to_string())
            .unwrap_or_default();
        let reader = stream.try_clone()?;
        match session(make()?, reader, stream) {
            Ok(games) => eprintln!("{peer}: session ended after {} games", games.len()),
            Err(e) => eprintln!("{peer}: session ended: {e}"),
        }
    }
    Ok(())
}
