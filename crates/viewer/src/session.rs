//! One viewer session: a game played by a bot or a person, streamed frame by frame.

use crate::error::{Error, refused};
use crate::humans::{self, HumanGame};
use agents::{AgentKind, AgentSpec, Models};
use flappy::agents::Agent;
use flappy::render::{FRAME_LEN, Frame80, FrameStack, render80};
use flappy::{Action, Env, Limits, Observation, Preset, Rules, Step};
use planner::agent::PbAgent;
use planner::{Budget, Mode};
use serde_json::{Value, json};
use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Recorded plans per decision sent to the page.
const PLANS_SHOWN: usize = 24;
/// The game's frame rate.
const FPS: f64 = 30.0;

/// The models sessions can use, loaded once.
#[derive(Clone, Default)]
pub struct Players {
    /// The networks that loaded (a missing one removes its agent from the menu).
    pub models: Models,
}

impl Players {
    /// Agent names that can be chosen.
    pub fn available(&self) -> Vec<&'static str> {
        let mut v = vec!["pb-uniform"];
        if self.models.cnn.is_some() {
            v.insert(0, "pb-cnn");
        }
        if self.models.a3c.is_some() {
            v.push("a3c");
        }
        v.push("human");
        v
    }
}

/// What a `/stream` request asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionSpec {
    /// The client's session id (names it in `/control`).
    pub session: String,
    /// pb-cnn, pb-uniform, a3c or human.
    pub agent: String,
    /// Planner mode.
    pub mode: Mode,
    /// Planner budget.
    pub budget: Budget,
    /// First game's seed (later games count up).
    pub seed: u64,
    /// Initial speed factor.
    pub speed: f64,
}

impl SessionSpec {
    /// Reads and checks the query of `/stream`.
    pub fn from_query(q: &HashMap<String, String>, default_agent: &str) -> Result<Self, Error> {
        let session = q.get("session").cloned().unwrap_or_default();
        if session.is_empty()
            || session.len() > 64
            || !session
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(refused!("`session` must be 1–64 letters, digits, - or _"));
        }
        let agent = q
            .get("agent")
            .cloned()
            .unwrap_or_else(|| default_agent.to_string());
        if !["pb-cnn", "pb-uniform", "a3c", "human"].contains(&agent.as_str()) {
            return Err(refused!(
                "unknown agent `{agent}` (pb-cnn, pb-uniform, a3c, human)"
            ));
        }
        let mode = match q.get("mode").map(String::as_str) {
            None | Some("improved") => Mode::Improved,
            Some("paper") => Mode::Paper,
            Some(m) => return Err(refused!("unknown mode `{m}` (paper, improved)")),
        };
        let value = |default: f64| -> Result<f64, Error> {
            match q.get("value") {
                None => Ok(default),
                Some(v) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| refused!("`value` must be a positive number, got `{v}`")),
            }
        };
        let budget = match q.get("budget").map(String::as_str) {
            None | Some("eps") => {
                let ms = value(1.5)?;
                if ms > 1000.0 {
                    return Err(refused!("ε must be at most 1000 ms"));
                }
                Budget::Millis(ms)
            }
            Some("samples") => {
                let n = value(256.0)?.round() as u64;
                if !(1..=1_000_000).contains(&n) {
                    return Err(refused!("N must be in 1..=1000000"));
                }
                Budget::Samples(n)
            }
            Some(b) => return Err(refused!("unknown budget `{b}` (eps, samples)")),
        };
        let seed = match q.get("seed") {
            None => 0,
            Some(s) => s
                .parse()
                .map_err(|_| refused!("`seed` must be a whole number, got `{s}`"))?,
        };
        let speed = match q.get("speed") {
            None => 1.0,
            Some(s) => parse_speed(s)?,
        };
        Ok(SessionSpec {
            session,
            agent,
            mode,
            budget,
            seed,
            speed,
        })
    }
}

fn parse_speed(s: &str) -> Result<f64, Error> {
    s.parse::<f64>()
        .ok()
        .filter(|x| (0.25..=8.0).contains(x))
        .ok_or_else(|| refused!("speed must be between 0.25 and 8, got `{s}`"))
}

/// What the page can change while a session runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    /// Frozen (single steps still advance).
    pub paused: bool,
    /// Frames to advance while paused.
    pub steps: u32,
    /// Speed factor (bots only; people always play at 30 fps).
    pub speed: f64,
    /// A flap is pending (human) / start the next game (after a game over).
    pub flap: bool,
}

impl Controls {
    /// Applies one control message: `{"cmd": "flap" | "pause" | "resume" | "step" |
    /// "speed", "value": …}`.
    pub fn apply(&mut self, msg: &Value) -> Result<(), Error> {
        match msg.get("cmd").and_then(Value::as_str) {
            Some("flap") => self.flap = true,
            Some("pause") => self.paused = true,
            Some("resume") => self.paused = false,
            Some("step") => {
                self.paused = true;
                self.steps = self.steps.saturating_add(1).min(1000);
            }
            Some("speed") => {
                let v = msg
                    .get("value")
                    .and_then(Value::as_f64)
                    .ok_or_else(|| refused!("speed needs a numeric \"value\""))?;
                self.speed = parse_speed(&v.to_string())?;
            }
            Some(other) => {
                return Err(refused!(
                    "unknown cmd `{other}` (flap, pause, resume, step, speed)"
                ));
            }
            None => return Err(refused!("missing \"cmd\"")),
        }
        Ok(())
    }
}

/// Waits a moment while nothing is played; once a second sends an SSE comment line, which
/// keeps proxies happy and notices closed tabs.
fn idle(out: &mut dyn Write, last_sent: &mut Instant, what: &str) -> std::io::Result<()> {
    std::thread::sleep(Duration::from_millis(30));
    if last_sent.elapsed() > Duration::from_secs(1) {
        out.write_all(format!(": {what}\n\n").as_bytes())?;
        out.flush()?;
        *last_sent = Instant::now();
    }
    Ok(())
}

enum Player {
    Planner(Box<PbAgent>),
    Other(Box<dyn Agent>),
    Human,
}

/// A running session.
pub struct Session {
    spec: SessionSpec,
    rules: Rules,
    preset: String,
    player: Player,
    controls: Arc<Mutex<Controls>>,
    humans_file: PathBuf,
    env: Env,
    obs: Observation,
    stack: FrameStack,
    frame: Frame80,
    actions: String,
    seed: u64,
    games: u64,
}

impl Session {
    /// Sets up the player and the first game.
    pub fn new(
        spec: &SessionSpec,
        players: &Players,
        preset: &str,
        humans_file: PathBuf,
    ) -> Result<Session, Error> {
        let rules = Preset::from_name(preset)?.rules();
        let player = match spec.agent.as_str() {
            "human" => Player::Human,
            name => {
                let kind: AgentKind = name.parse()?;
                let agent = AgentSpec::new(kind)
                    .with_mode(spec.mode)
                    .with_budget(spec.budget);
                let models = &players.models;
                if kind.is_planner() {
                    let planner = agent.planner(models)?;
                    Player::Planner(Box::new(planner.with_plan_recording(PLANS_SHOWN)))
                } else {
                    Player::Other(agent.build(models)?)
                }
            }
        };
        let mut env = Env::new(rules.clone(), Limits::default());
        let (obs, _) = env.reset(spec.seed);
        let mut s = Session {
            controls: Arc::new(Mutex::new(Controls {
                paused: false,
                steps: 0,
                speed: spec.speed,
                flap: false,
            })),
            spec: spec.clone(),
            rules,
            preset: preset.to_string(),
            player,
            humans_file,
            env,
            obs,
            stack: FrameStack::default(),
            frame: [0; FRAME_LEN],
            actions: String::new(),
            seed: spec.seed,
            games: 0,
        };
        s.new_game(spec.seed);
        Ok(s)
    }

    /// The handle `/control` writes to.
    pub fn controls(&self) -> Arc<Mutex<Controls>> {
        Arc::clone(&self.controls)
    }

    fn needs_frames(&self) -> bool {
        match &self.player {
            Player::Planner(a) => a.needs_frames(),
            Player::Other(a) => a.needs_frames(),
            Player::Human => false,
        }
    }

    fn new_game(&mut self, seed: u64) {
        self.seed = seed;
        let (obs, _) = self.env.reset(seed);
        self.obs = obs;
        self.actions.clear();
        render80(&self.env, &mut self.frame);
        self.stack.reset(&self.frame);
        match &mut self.player {
            Player::Planner(a) => a.reset(seed, &obs),
            Player::Other(a) => a.reset(seed, &obs),
            Player::Human => {}
        }
    }

    fn take_controls(&self) -> Controls {
        let mut c = self.controls.lock().unwrap_or_else(|e| e.into_inner());
        let now = c.clone();
        c.flap = false;
        if c.paused && c.steps > 0 {
            c.steps -= 1;
        }
        now
    }

    /// One frame: the action, the step, and the JSON the page draws.
    fn advance(&mut self, human_flap: bool) -> (Step, Value) {
        let frames = self.needs_frames().then_some(&self.stack);
        let mut planner = Value::Null;
        let mut plans = Value::Null;
        let mut physics = Value::Null;
        let action = match &mut self.player {
            Player::Human => {
                if human_flap {
                    Action::Flap
                } else {
                    Action::Idle
                }
            }
            Player::Other(a) => a.act(&self.obs, frames),
            Player::Planner(a) => {
                let started = Instant::now();
                let action = a.act(&self.obs, frames);
                let ms = started.elapsed().as_secs_f64() * 1e3;
                plans = json!(
                    a.last_plans()
                        .iter()
                        .map(|p| json!({
                            "first": p.first_action,
                            "crashed": p.crashed,
                            "ys": p.ys.iter().map(|&y| (f64::from(y) * 10.0).round() / 10.0).collect::<Vec<_>>(),
                        }))
                        .collect::<Vec<_>>()
                );
                let model = a.observer().model();
                physics = json!({
                    "text": model.to_string(),
                    "pipe_speed": model.pipe_speed.mean,
                });
                planner = json!({ "decision_ms": ms });
                action
            }
        };
        if let (Player::Planner(a), Value::Object(map)) = (&self.player, &mut planner)
            && let Some(d) = a.last_decision()
        {
            let total: f64 = d.alpha.iter().sum();
            map.insert("alpha_prior".into(), json!(d.alpha_prior));
            map.insert("alpha".into(), json!(d.alpha));
            map.insert("theta_flap".into(), json!(d.alpha[1] / total.max(1e-12)));
            map.insert("horizon".into(), json!(d.horizon));
            map.insert("samples".into(), json!(d.samples));
            map.insert("survivors".into(), json!(d.survivors));
            map.insert(
                "survivor_rate".into(),
                json!(d.survivors as f64 / d.samples.max(1) as f64),
            );
            map.insert("fell_back".into(), json!(d.fell_back));
            map.insert("action".into(), json!(d.action));
        }
        let step = self.env.step(action);
        self.actions
            .push(if action == Action::Flap { '1' } else { '0' });
        self.obs = step.obs;
        if self.needs_frames() {
            render80(&self.env, &mut self.frame);
            self.stack.push(&self.frame);
        }
        let r = &self.rules;
        let pipes: Vec<Value> = self
            .env
            .pipes()
            .iter()
            .map(|p| json!({"x": p.x, "top": p.gap_top, "bottom": p.gap_top + r.pipe_gap, "w": r.pipe_width}))
            .collect();
        let state = json!({
            "type": "frame",
            "agent": self.spec.agent,
            "seed": self.seed,
            "game": self.games,
            "frame": step.info.frames,
            "score": step.info.score,
            "over": step.terminated || step.truncated,
            "crash": step.info.crash,
            "action": action.index(),
            "bird": {"x": r.bird_x, "y": self.env.bird_y(), "w": r.bird_width, "h": r.bird_height},
            "pipes": pipes,
            "screen": {"w": r.screen_width, "h": r.screen_height, "ground": r.ground_y},
            "planner": planner,
            "plans": plans,
            "physics": physics,
        });
        (step, state)
    }

    fn record_human(&self, step: &Step) {
        if !matches!(self.player, Player::Human) {
            return;
        }
        let game = HumanGame {
            time: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
            preset: self.preset.clone(),
            seed: self.seed,
            score: step.info.score,
            frames: step.info.frames,
            actions: self.actions.clone(),
        };
        if let Err(e) = humans::append(&self.humans_file, &game) {
            // A log that cannot be written must not panic the viewer's thread.
            let _ = writeln!(
                std::io::stderr(),
                "watch: cannot record the human game in {}: {e}",
                self.humans_file.display()
            );
        }
    }

    /// Plays until the client goes away; returns why it stopped.
    pub fn run(&mut self, out: &mut dyn Write) -> String {
        let mut next = Instant::now();
        let mut last_sent = Instant::now();
        let mut over_since: Option<Instant> = None;
        let mut was_paused = false;
        let send = |out: &mut dyn Write, v: &Value| -> std::io::Result<()> {
            out.write_all(format!("data: {v}\n\n").as_bytes())?;
            out.flush()
        };
        if send(
            out,
            &json!({"type": "hello", "agent": self.spec.agent, "seed": self.seed}),
        )
        .is_err()
        {
            return "client closed".into();
        }
        loop {
            let c = self.take_controls();
            if let Some(since) = over_since {
                let human = matches!(self.player, Player::Human);
                let restart = if human {
                    c.flap
                } else {
                    since.elapsed() > Duration::from_millis(1500) && !c.paused
                };
                if restart {
                    self.games += 1;
                    self.new_game(self.seed.wrapping_add(1));
                    over_since = None;
                    next = Instant::now();
                } else {
                    if idle(out, &mut last_sent, "waiting").is_err() {
                        return "client closed".into();
                    }
                    continue;
                }
            }
            if c.paused != was_paused {
                was_paused = c.paused;
                if send(out, &json!({"type": "status", "paused": c.paused})).is_err() {
                    return "client closed".into();
                }
            }
            if c.paused && c.steps == 0 {
                if idle(out, &mut last_sent, "paused").is_err() {
                    return "client closed".into();
                }
                next = Instant::now();
                continue;
            }
            let (step, mut state) = self.advance(c.flap);
            if let Value::Object(m) = &mut state {
                m.insert("paused".into(), json!(c.paused));
                m.insert("speed".into(), json!(c.speed));
            }
            if send(out, &state).is_err() {
                return "client closed".into();
            }
            last_sent = Instant::now();
            if step.terminated || step.truncated {
                self.record_human(&step);
                over_since = Some(Instant::now());
            }
            let speed = if matches!(self.player, Player::Human) {
                1.0
            } else {
                c.speed
            };
            next += Duration::from_secs_f64(1.0 / (FPS * speed));
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else {
                // Behind (a slow decision): do not burst to catch up.
                next = now;
            }
        }
    }
}
