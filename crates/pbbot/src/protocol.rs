//! `pbbot serve`: the agent protocol (JSON lines over stdio or TCP; see docs/protocol.md).
//!
//! Each connection is one session: `hello`, then `reset` and one `obs` per frame, answered by
//! an `action`. The bot fits the game's physics online from the observations, so it can play
//! Flappy Bird variants it has never seen.

use anyhow::Result;
use flappy::agents::Agent;
use flappy::message::ObservationMessage;
use physics::Ceiling;
use planner::agent::PbAgent;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};

/// The newest protocol version this server speaks (it also speaks every older one).
pub(crate) const PROTOCOL_VERSION: u64 = 2;
/// Longest accepted message, in bytes.
pub(crate) const MAX_LINE: usize = 1 << 20;
/// Most TCP sessions served at once; a client beyond them gets one error line.
pub(crate) const MAX_SESSIONS: usize = 16;
/// A TCP session that sends nothing for this long is closed.
pub(crate) const SESSION_IDLE: std::time::Duration = std::time::Duration::from_secs(60);
const ACTIONS: [&str; 2] = ["idle", "flap"];

/// What a v2 client may tell about its game (`hello` or `reset`).
#[derive(Clone, Copy, Default)]
struct Hints {
    ceiling: Option<Ceiling>,
    death_y: Option<f64>,
}

impl Hints {
    /// Reads the hint fields of `msg` over these.
    fn update(&mut self, msg: &Value) -> Result<(), String> {
        if let Some(c) = msg.get("ceiling") {
            self.ceiling = Some(match c.as_str() {
                Some("clamp") => Ceiling::Clamp,
                Some("none") => Ceiling::PassThrough,
                Some("kills") => Ceiling::Kills,
                _ => return Err("ceiling must be \"clamp\", \"none\" or \"kills\"".into()),
            });
        }
        if let Some(d) = msg.get("death_y") {
            let bound = flappy::message::MAX_COORDINATE;
            match d.as_f64().filter(|d| d.is_finite() && d.abs() <= bound) {
                Some(d) => self.death_y = Some(d),
                None => return Err(format!("death_y must be a number within ±{bound} px")),
            }
        }
        Ok(())
    }
}

/// One session's state.
struct Session<'a> {
    make: &'a (dyn Fn() -> PbAgent + Sync),
    agent: Option<PbAgent>,
    greeted: bool,
    /// Set by `reset`; the first `obs` after it starts the game.
    pending_seed: Option<u64>,
    in_game: bool,
    /// Games ended so far.
    games: u64,
    /// The version the client asked for in `hello`.
    version: u64,
    hints: Hints,
}

/// An `error` reply.
pub(crate) fn error(message: impl Into<String>) -> Value {
    json!({"type": "error", "message": message.into()})
}

impl Session<'_> {
    /// Answers one message line.
    fn handle(&mut self, line: &str) -> Value {
        let msg: Value = match serde_json::from_str(line) {
            Ok(v) => v,
            Err(e) => return error(format!("malformed JSON: {e}")),
        };
        let kind = msg.get("type").and_then(Value::as_str).unwrap_or("");
        match kind {
            "hello" => {
                let version = match msg.get("version") {
                    None => 1,
                    Some(v) => match v.as_u64() {
                        Some(v @ 1..=PROTOCOL_VERSION) => v,
                        _ => {
                            return error(format!(
                                "protocol version {v} is not supported (this server speaks 1 to {PROTOCOL_VERSION}, as an integer)"
                            ));
                        }
                    },
                };
                if version >= 2
                    && let Err(e) = self.hints.update(&msg)
                {
                    return error(e);
                }
                self.greeted = true;
                self.version = version;
                self.apply_hints();
                json!({"type": "hello", "version": version, "actions": ACTIONS,
                       "server": format!("pbbot {}", env!("CARGO_PKG_VERSION"))})
            }
            _ if !self.greeted => error("send hello first"),
            "reset" => {
                let seed = match msg.get("seed") {
                    None => self.games,
                    Some(v) => match v.as_u64() {
                        Some(seed) => seed,
                        None => {
                            return error(format!(
                                "seed must be an integer from 0 to 2^64 − 1, got {v}"
                            ));
                        }
                    },
                };
                if self.version >= 2
                    && let Err(e) = self.hints.update(&msg)
                {
                    return error(e);
                }
                self.apply_hints();
                self.pending_seed = Some(seed);
                self.in_game = false;
                json!({"type": "ready", "seed": seed})
            }
            "obs" => self.observe(msg),
            "end" => {
                let at_top = match msg.get("cause").map(Value::as_str) {
                    None => false,
                    Some(Some("ceiling")) => true,
                    Some(Some("pipe" | "ground")) => false,
                    Some(_) => {
                        return error("cause must be \"pipe\", \"ground\" or \"ceiling\"");
                    }
                };
                if let Some(agent) = self.agent.as_mut() {
                    agent.observer_mut().game_over(at_top);
                }
                self.games += 1;
                self.in_game = false;
                json!({"type": "ok"})
            }
            "model" if self.version >= 2 => match &self.agent {
                Some(agent) => json!({"type": "model", "model": agent.observer().model()}),
                None => error("no model yet: send reset and an obs first"),
            },
            "" => error("message has no \"type\""),
            other => error(format!("unknown message type `{other}`")),
        }
    }

    /// Tells the agent (if there is one yet) what the client said about its game.
    fn apply_hints(&mut self) {
        if let (Some(agent), Some(c)) = (self.agent.as_mut(), self.hints.ceiling) {
            agent.observer_mut().tell_ceiling(c);
        }
    }

    fn observe(&mut self, mut msg: Value) -> Value {
        if let Some(obj) = msg.as_object_mut() {
            obj.remove("type");
        }
        let parsed: ObservationMessage = match serde_json::from_value(msg) {
            Ok(o) => o,
            Err(e) => return error(format!("bad obs: {e}")),
        };
        let obs = match parsed.to_observation(self.hints.death_y) {
            Ok(o) => o,
            Err(e) => return error(format!("bad obs: {e}")),
        };
        if let Some(seed) = self.pending_seed.take() {
            // The world's physics carries over between games of one session.
            let fresh = self.agent.is_none();
            let agent = self.agent.get_or_insert_with(|| (self.make)());
            agent.reset(seed, &obs);
            if fresh {
                self.apply_hints();
            }
            self.in_game = true;
        }
        if !self.in_game {
            return error("send reset before the first obs of a game");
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
pub(crate) fn session(
    make: &(dyn Fn() -> PbAgent + Sync),
    input: impl Read,
    mut output: impl Write,
) -> Result<u64> {
    let mut s = Session {
        make,
        agent: None,
        greeted: false,
        pending_seed: None,
        in_game: false,
        games: 0,
        version: 1,
        hints: Hints::default(),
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
            error(format!("message longer than {MAX_LINE} bytes"))
        } else {
            match std::str::from_utf8(&buf) {
                Ok(line) if line.trim().is_empty() => continue,
                Ok(line) => s.handle(line.trim()),
                Err(_) => error("message is not UTF-8"),
            }
        };
        serde_json::to_writer(&mut output, &reply)?;
        output.write_all(b"\n")?;
        output.flush()?;
    }
    Ok(s.games)
}

#[cfg(test)]
mod fuzz {
    //! Protocol lines from a hostile client: every line gets exactly one JSON reply, and the
    //! session goes on serving.

    use super::*;
    use planner::agent::UniformPrior;
    use planner::{Budget, Options};
    use proptest::prelude::*;

    fn agent() -> PbAgent {
        PbAgent::new(
            "pb-uniform",
            Box::new(UniformPrior { alpha0: 1.0 }),
            Options::improved(),
            Budget::Samples(4),
        )
    }

    /// Feeds `lines` and returns the replies; a well-formed game line must still work after.
    fn replies(lines: &[String]) -> Vec<Value> {
        let make = || agent();
        let mut input = String::from("{\"type\":\"hello\",\"version\":2}\n");
        for l in lines {
            input.push_str(&l.replace('\n', " "));
            input.push('\n');
        }
        input.push_str("{\"type\":\"reset\",\"seed\":1}\n");
        input.push_str("{\"type\":\"obs\",\"bird\":{\"x\":57,\"y\":200},\"ground_y\":404.48}\n");
        let mut out = Vec::new();
        session(&make, input.as_bytes(), &mut out).unwrap();
        String::from_utf8(out)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    }

    /// A valid message of each kind, to mutate.
    const SEEDS: [&str; 6] = [
        r#"{"type":"hello","version":2,"ceiling":"kills","death_y":390}"#,
        r#"{"type":"reset","seed":7}"#,
        r#"{"type":"obs","bird":{"x":57,"y":244,"w":34,"h":24},"pipes":[{"x":288,"gap_top":130,"gap_bottom":230,"width":52}],"ground_y":404.48,"screen":{"w":288,"h":512}}"#,
        r#"{"type":"obs","bird":{"polygon":[[60,200],[90,195],[93,219]]},"pipes":[{"x":200,"gap_bottom":300}],"ground_y":404.48}"#,
        r#"{"type":"end","score":3,"cause":"pipe"}"#,
        r#"{"type":"model"}"#,
    ];

    proptest! {
        #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

        #[test]
        fn mutated_messages_get_one_reply_each_and_the_session_goes_on(
            picks in proptest::collection::vec((0usize..6, 0usize..400, 0u8..3, "[ -~]{0,8}"), 1..6),
        ) {
            let lines: Vec<String> = picks
                .iter()
                .map(|(i, at, kind, insert)| {
                    let mut b = SEEDS[*i].as_bytes().to_vec();
                    let at = at % b.len();
                    match kind {
                        0 => b[at] = insert.bytes().next().unwrap_or(b'9'),
                        1 => b.truncate(at),
                        _ => b.splice(at..at, insert.bytes()).for_each(drop),
                    }
                    String::from_utf8_lossy(&b).into_owned()
                })
                .collect();
            let r = replies(&lines);
            // Blank lines are not messages (and get no reply).
            let messages = lines.iter().filter(|l| !l.trim().is_empty()).count();
            prop_assert_eq!(r.len(), messages + 3);
            prop_assert_eq!(&r[r.len() - 1]["type"], "action", "{:?}", r);
        }

        #[test]
        fn numbers_at_the_edges_are_values_or_errors(
            x in prop_oneof![Just(f64::MAX), Just(-f64::MAX), Just(1e308), Just(-0.0), -1e6f64..1e6],
            field in 0usize..8,
        ) {
            let fields = ["x", "y", "w", "h", "ground_y", "gap_top", "gap_bottom", "width"];
            let f = fields[field];
            let mut msg: Value = serde_json::from_str(SEEDS[2]).unwrap();
            match f {
                "x" | "y" | "w" | "h" => msg["bird"][f] = json!(x),
                "ground_y" => msg[f] = json!(x),
                _ => msg["pipes"][0][f] = json!(x),
            }
            let lines = vec![
                r#"{"type":"reset","seed":2}"#.to_string(),
                msg.to_string(),
                msg.to_string(),
            ];
            let r = replies(&lines);
            prop_assert_eq!(r.len(), lines.len() + 3);
            prop_assert!(r[2]["type"] == "action" || r[2]["type"] == "error", "{:?}", r[2]);
            // A number no screen has is refused, not fed to the fit.
            if x.abs() > flappy::message::MAX_COORDINATE {
                prop_assert_eq!(&r[2]["type"], "error", "{:?}", r[2]);
            }
        }
    }
}
