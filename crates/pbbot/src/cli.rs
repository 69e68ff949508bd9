//! Flags and the subcommands that use them.

use crate::output::{Summary, atomic_write, print_table, summarise};
use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand, ValueEnum};
use flappy::agents::{Agent, FlapEvery, Idle, RandomAgent};
use flappy::arena::{play_game, play_games};
use flappy::{Limits, Preset, Rules};
use indicatif::{ProgressBar, ProgressStyle};
use planner::agent::{PbAgent, Prior, UniformPrior};
use planner::{AlphaUpdate, Budget, DecisionRule, Fallback, Impulses, Mode, Options, UnseenPipes};
use std::io::Write;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// The shipped prior, relative to the repository root.
pub const DEFAULT_PRIOR: &str = "models/prior-default.safetensors";
/// The shipped A3C model, relative to the repository root.
pub const DEFAULT_A3C: &str = "models/a3c-features.safetensors";

/// Longest ε a decision may think (a minute; the paper's are 1.5–40 ms).
pub const MAX_BUDGET_MS: f64 = 60_000.0;
/// Most plans a decision may sample.
pub const MAX_BUDGET_SAMPLES: u64 = 10_000_000;
/// Most games one command may play.
pub const MAX_GAMES: u64 = 1_000_000;
/// Most worker threads (`--threads`).
pub const MAX_THREADS: usize = 1024;

/// Checks a count flag against its bounds (an error naming the flag otherwise).
pub fn check_count(flag: &str, n: u64, max: u64) -> Result<()> {
    if n == 0 || n > max {
        bail!("{flag} must be between 1 and {max}, got {n}");
    }
    Ok(())
}

/// Where a shipped model is: `path` as given if it exists (or is not one of the shipped
/// defaults); otherwise, for a default path, the copy in the repository the running binary
/// was built in (`target/<profile>/pbbot` → the repository root), so the defaults work from
/// any directory.
pub fn shipped(path: &std::path::Path) -> PathBuf {
    let is_default =
        path == std::path::Path::new(DEFAULT_PRIOR) || path == std::path::Path::new(DEFAULT_A3C);
    if path.exists() || !is_default {
        return path.to_path_buf();
    }
    let beside_binary = std::env::current_exe().ok().and_then(|exe| {
        exe.ancestors()
            .skip(1)
            .take(4)
            .map(|dir| dir.join(path))
            .find(|candidate| candidate.exists())
    });
    beside_binary.unwrap_or_else(|| path.to_path_buf())
}

/// Bots that think about physics: probabilistic-programming agents for Flappy Bird.
#[derive(Parser)]
#[command(name = "pbbot", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// The demo: PB-CNN and PB-Uniform in both planner modes at ε = 1.5 ms, as a table.
    Demo(DemoArgs),
    /// Play one game and print what happened.
    Play(PlayArgs),
    /// Play many seeded games in parallel and summarise the scores.
    Eval(EvalArgs),
    /// Watch an agent play and print the physics model fitted from what it saw.
    Fit(FitArgs),
    /// Print a preset's rules as TOML (a starting point for `--physics FILE`).
    Rules(RulesArgs),
    /// Measure env, renderer, rollout and prior throughput.
    Bench(BenchArgs),
    /// Record play for training the CNN prior.
    Collect(crate::learn::CollectArgs),
    /// Train the CNN prior on a recording (MSE on next-Δ action counts).
    TrainPrior(crate::learn::TrainArgs),
    /// Show the prior's α on a must-climb and a must-fall frame (the paper's Figure 2).
    Prior(crate::learn::PriorArgs),
    /// Train the A3C baseline (features: an MLP on positions; pixels: the prior's CNN trunk).
    TrainA3c(crate::rl::TrainA3cArgs),
    /// Reproduce the paper's experiments: tables, charts and report.md.
    Experiment(crate::paper::ExperimentArgs),
    /// Watch the bot think in your browser, or play yourself (a local web page).
    Watch(crate::watch::WatchArgs),
    /// The human baseline recorded by `pbbot watch`.
    Humans(crate::watch::HumansArgs),
    /// Play games nobody here wrote: the JSON-lines agent protocol (docs/protocol.md).
    Serve(crate::serve::ServeArgs),
}

/// Which game: a preset and an optional TOML overlay.
#[derive(Args, Clone)]
pub struct GameArgs {
    /// Rule preset: dqn (default), flappy-classic, gymnasium; test beds path-flap, slow-wide, thrust.
    #[arg(long, default_value = "dqn")]
    pub preset: String,
    /// TOML file overriding single fields of the preset (see `pbbot rules`).
    #[arg(long, value_name = "FILE")]
    pub physics: Option<PathBuf>,
    /// End a game once this many pipes are passed (truncated).
    #[arg(long)]
    pub max_score: Option<u32>,
    /// End a game after this many frames (truncated).
    #[arg(long)]
    pub max_frames: Option<u64>,
}

impl GameArgs {
    pub fn rules(&self) -> Result<Rules> {
        let base = Preset::from_name(&self.preset)?.rules();
        Ok(match &self.physics {
            Some(path) => Rules::overlay_file(&base, path)?,
            None => base,
        })
    }

    pub fn limits(&self) -> Limits {
        Limits {
            max_score: self.max_score,
            max_frames: self.max_frames,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum ModeArg {
    Paper,
    Improved,
}

/// Which agent and, for PB agents, how it plans.
#[derive(Args, Clone)]
pub struct AgentArgs {
    /// idle | random[:P] | flap-every-N | pb-uniform | pb-cnn | a3c
    #[arg(long, default_value = "pb-uniform")]
    pub agent: String,
    /// The trained network of `a3c` (from `pbbot train-a3c`).
    #[arg(long, value_name = "FILE", default_value = DEFAULT_A3C)]
    pub model: PathBuf,
    /// `a3c`: sample actions from π instead of playing greedily.
    #[arg(long)]
    pub sample: bool,
    /// The CNN prior of `pb-cnn` (safetensors checkpoint).
    #[arg(long, value_name = "FILE", default_value = DEFAULT_PRIOR)]
    pub prior: PathBuf,
    /// Planner mode: `paper` is Algorithm 1 as printed; `improved` adds our changes.
    #[arg(long, value_enum, default_value = "improved")]
    pub mode: ModeArg,
    /// ε: wall-clock budget per decision in milliseconds (the paper's mode) [default: 1.5].
    #[arg(long, conflicts_with = "budget_samples")]
    pub budget_ms: Option<f64>,
    /// N: plans sampled per decision (deterministic for a seed on any machine).
    #[arg(long)]
    pub budget_samples: Option<u64>,
    /// c: initial simulation horizon in frames [paper: 20, improved: 60].
    #[arg(long)]
    pub horizon: Option<usize>,
    /// δ: horizon growth per surviving plan [mode default: 1].
    #[arg(long)]
    pub horizon_step: Option<usize>,
    /// Horizon cap in frames [mode default: 90].
    #[arg(long)]
    pub horizon_cap: Option<usize>,
    /// α₀ of the uniform prior.
    #[arg(long, default_value_t = 1.0)]
    pub alpha0: f64,
    /// Override: α update rule.
    #[arg(long, value_enum)]
    pub alpha_update: Option<AlphaUpdate>,
    /// Override: decision rule.
    #[arg(long, value_enum)]
    pub decision: Option<DecisionRule>,
    /// Override: fallback when no plan survives (count, rate and longest rules).
    #[arg(long, value_enum)]
    pub fallback: Option<Fallback>,
    /// Override: K of the quantile rule (H* is the horizon at least K plans reached).
    #[arg(long)]
    pub quantile: Option<usize>,
    /// Override: common random numbers across first actions (true/false).
    #[arg(long)]
    pub paired: Option<bool>,
    /// Override: plans carried over from the previous decision (0 = none).
    #[arg(long)]
    pub carry: Option<usize>,
    /// Override: impulses imagined as one Gaussian draw per step (sampled) or at their mean
    /// with a clearance margin (mean).
    #[arg(long, value_enum)]
    pub impulses: Option<Impulses>,
    /// Override: z of the clearance margin (z · the fitted noise's spread over a flap's rise).
    #[arg(long)]
    pub clearance: Option<f64>,
    /// Override: pipes not yet on screen drawn per rollout from the gaps seen (draw) or as the
    /// span of every gap seen (span).
    #[arg(long, value_enum)]
    pub unseen: Option<UnseenPipes>,
    /// Override: fraction of samples that refine the best plans so far (0..1).
    #[arg(long)]
    pub refine: Option<f64>,
    /// Override: fraction of sampled plans handed to a closed-loop pilot after a short sampled
    /// prefix; the rest stay open-loop (0..1; 0 = none, the paper).
    #[arg(long)]
    pub pilot: Option<f64>,
    /// Override: longest sampled prefix of a piloted plan after its first action (frames).
    #[arg(long)]
    pub prefix: Option<usize>,
    /// Override: a horizon in world terms: the cap grows to the frames the fitted pipes take
    /// to move this many spacings, where that is longer (0 = frames as given, the paper).
    #[arg(long, value_name = "PIPES")]
    pub horizon_pipes: Option<f64>,
    /// Samples per synchronous round (α and h update between rounds).
    #[arg(long)]
    pub round: Option<usize>,
    /// Spread each round's samples over all cores.
    #[arg(long)]
    pub parallel_samples: bool,
}

impl AgentArgs {
    pub fn is_planner(&self) -> bool {
        self.agent.starts_with("pb-")
    }

    pub fn mode(&self) -> Mode {
        match self.mode {
            ModeArg::Paper => Mode::Paper,
            ModeArg::Improved => Mode::Improved,
        }
    }

    pub fn budget(&self) -> Result<Budget> {
        Ok(match (self.budget_ms, self.budget_samples) {
            (Some(ms), _) => {
                if !(ms.is_finite() && ms > 0.0 && ms <= MAX_BUDGET_MS) {
                    bail!(
                        "--budget-ms must be a positive number of milliseconds up to {MAX_BUDGET_MS}, got {ms}"
                    );
                }
                Budget::Millis(ms)
            }
            (None, Some(n)) => {
                check_count("--budget-samples", n, MAX_BUDGET_SAMPLES)?;
                Budget::Samples(n)
            }
            (None, None) => Budget::Millis(1.5),
        })
    }

    pub fn budget_label(&self) -> Result<String> {
        Ok(match self.budget()? {
            Budget::Millis(ms) => format!("{ms}ms"),
            Budget::Samples(n) => format!("N={n}"),
        })
    }

    pub fn options(&self) -> Result<Options> {
        let mut o = Options::for_mode(self.mode());
        if let Some(c) = self.horizon {
            o.initial_horizon = c;
        }
        if let Some(d) = self.horizon_step {
            o.horizon_step = d;
        }
        if let Some(cap) = self.horizon_cap {
            o.horizon_cap = cap;
        }
        if o.initial_horizon == 0 || o.horizon_cap == 0 {
            bail!("--horizon and --horizon-cap must be at least 1");
        }
        if o.horizon_cap > 10_000 {
            bail!("--horizon-cap must be at most 10000 frames");
        }
        o.alpha_update = self.alpha_update.unwrap_or(o.alpha_update);
        o.decision = self.decision.unwrap_or(o.decision);
        o.fallback = self.fallback.unwrap_or(o.fallback);
        o.paired_first_action = self.paired.unwrap_or(o.paired_first_action);
        o.carry = self.carry.unwrap_or(o.carry);
        o.impulses = self.impulses.unwrap_or(o.impulses);
        o.unseen = self.unseen.unwrap_or(o.unseen);
        if let Some(f) = self.pilot {
            if !(0.0..=1.0).contains(&f) {
                bail!("--pilot must be a fraction in [0, 1], got {f}");
            }
            o.pilot = f;
        }
        if let Some(p) = self.prefix {
            if p > o.horizon_cap {
                bail!(
                    "--prefix must be at most the horizon cap ({}), got {p}",
                    o.horizon_cap
                );
            }
            o.prefix = p;
        }
        if let Some(p) = self.horizon_pipes {
            if !(p.is_finite() && (0.0..=100.0).contains(&p)) {
                bail!("--horizon-pipes must be a number of pipes in [0, 100], got {p}");
            }
            o.horizon_pipes = p;
        }
        if let Some(r) = self.refine {
            if !(0.0..=1.0).contains(&r) {
                bail!("--refine must be a fraction in [0, 1], got {r}");
            }
            o.refine = r;
        }
        if let Some(k) = self.quantile {
            if k == 0 {
                bail!("--quantile must be at least 1");
            }
            o.quantile = k;
        }
        if let Some(z) = self.clearance {
            if !(z.is_finite() && (0.0..=10.0).contains(&z)) {
                bail!("--clearance must be a number in [0, 10], got {z}");
            }
            o.clearance = z;
        }
        if o.carry > 64 {
            bail!("--carry must be at most 64 plans");
        }
        if let Some(r) = self.round {
            if r == 0 {
                bail!("--round must be at least 1");
            }
            o.round = r;
        }
        o.parallel = self.parallel_samples;
        Ok(o)
    }

    /// A factory of fresh agents (one per game), validating every flag up front.
    pub fn factory(&self) -> Result<Box<dyn Fn() -> Box<dyn Agent> + Sync>> {
        let name = self.agent.clone();
        if let Some(rest) = name.strip_prefix("flap-every-") {
            let n: u64 =
                rest.parse().ok().filter(|n| *n >= 1).with_context(|| {
                    format!("bad agent `{name}`: expected flap-every-N with N ≥ 1")
                })?;
            return Ok(Box::new(move || Box::new(FlapEvery::new(n))));
        }
        if name == "random" || name.starts_with("random:") {
            let p = match name.strip_prefix("random:") {
                Some(p) => p
                    .parse::<f64>()
                    .ok()
                    .filter(|p| (0.0..=1.0).contains(p))
                    .with_context(|| {
                        format!("bad agent `{name}`: expected random:P with 0 ≤ P ≤ 1")
                    })?,
                None => 0.1,
            };
            return Ok(Box::new(move || Box::new(RandomAgent::new(p))));
        }
        if name == "a3c" {
            let policy =
                a3c::agent::Policy::load(&shipped(&self.model)).map_err(anyhow::Error::msg)?;
            let sample = self.sample;
            return Ok(Box::new(move || policy.agent(sample)));
        }
        if let Some(make) = self.pb_maker()? {
            return Ok(Box::new(move || Box::new(make()) as Box<dyn Agent>));
        }
        match name.as_str() {
            "idle" => Ok(Box::new(|| Box::new(Idle))),
            other => bail!(
                "unknown agent `{other}` (expected idle, random[:P], flap-every-N, pb-uniform, pb-cnn, a3c)"
            ),
        }
    }

    /// A factory of PB agents for `pb-uniform` / `pb-cnn` (None for other agents). The CNN is
    /// loaded once here, so a bad model file fails before any game starts.
    pub fn pb_maker(&self) -> Result<Option<Box<dyn Fn() -> PbAgent + Sync>>> {
        let prior: Box<dyn Fn() -> Box<dyn Prior> + Sync> = match self.agent.as_str() {
            "pb-uniform" => {
                let alpha0 = self.alpha0;
                if !(alpha0.is_finite() && alpha0 > 0.0) {
                    bail!("--alpha0 must be a positive number, got {alpha0}");
                }
                Box::new(move || Box::new(UniformPrior { alpha0 }))
            }
            "pb-cnn" => {
                let cnn = prior::CnnPrior::load(&shipped(&self.prior))?;
                Box::new(move || Box::new(cnn.clone()))
            }
            _ => return Ok(None),
        };
        let (opts, budget, name) = (self.options()?, self.budget()?, self.agent.clone());
        Ok(Some(Box::new(move || {
            PbAgent::new(&name, prior(), opts, budget)
        })))
    }

    fn labels(&self) -> Result<(Option<String>, Option<String>)> {
        if self.is_planner() {
            let mode = match self.mode {
                ModeArg::Paper => "paper",
                ModeArg::Improved => "improved",
            };
            Ok((Some(mode.to_string()), Some(self.budget_label()?)))
        } else {
            Ok((None, None))
        }
    }
}

#[derive(Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub game: GameArgs,
    #[command(flatten)]
    pub agent: AgentArgs,
    /// Number of games.
    #[arg(long, default_value_t = 20)]
    pub games: u64,
    /// Run seed; game k uses a seed derived from it.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Index of the first game: plays games k..k+games of the run seed's sequence, so long
    /// runs can be split into shards that together equal one run.
    #[arg(long, default_value_t = 0, value_name = "K")]
    pub first_game: u64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON summary to this file (atomically).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Worker threads for games (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
}

fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(
            "{msg:>12} [{bar:30}] {pos}/{len} games, {elapsed} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// Runs `games` games of one agent configuration; the building block of eval and demo.
pub fn evaluate(
    game: &GameArgs,
    agent: &AgentArgs,
    games: std::ops::Range<u64>,
    seed: u64,
    quiet: bool,
) -> Result<Summary> {
    check_count("--games", games.end - games.start, MAX_GAMES)?;
    let rules = game.rules()?;
    let factory = agent.factory()?;
    let name = factory().name();
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        progress(games.end - games.start, &name)
    };
    let results = play_games(&*factory, &rules, game.limits(), seed, games, &|_| {
        bar.inc(1)
    });
    bar.finish_and_clear();
    let (mode, budget) = agent.labels()?;
    Ok(summarise(name, mode, budget, &results))
}

fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    match threads {
        None => Ok(f()),
        Some(n) if n == 0 || n > MAX_THREADS => {
            bail!("--threads must be between 1 and {MAX_THREADS}, got {n}")
        }
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
            Ok(pool.install(f))
        }
    }
}

pub fn eval(a: EvalArgs) -> Result<()> {
    let summary = with_threads(a.threads, || {
        let Some(end) = a.first_game.checked_add(a.games) else {
            bail!("--first-game plus --games must fit in 64 bits");
        };
        evaluate(&a.game, &a.agent, a.first_game..end, a.seed, a.json)
    })??;
    let json = serde_json::to_string_pretty(&summary)?;
    if let Some(out) = &a.out {
        atomic_write(out, json.as_bytes())?;
    }
    if a.json {
        println!("{json}");
    } else {
        print_table(&[summary]);
    }
    Ok(())
}

#[derive(Args)]
pub struct DemoArgs {
    /// Games per row.
    #[arg(long, default_value_t = 5)]
    pub games: u64,
    /// Score cap per game, to keep the demo short.
    #[arg(long, default_value_t = 100)]
    pub max_score: u32,
    /// ε in milliseconds.
    #[arg(long, default_value_t = 1.5)]
    pub budget_ms: f64,
    /// Where the chart and the GIF go.
    #[arg(long, default_value = "results/demo")]
    pub out: PathBuf,
    /// Seconds of the best game the GIF shows.
    #[arg(long, default_value_t = 20.0)]
    pub gif_seconds: f64,
}

/// One row's games with every game's action log (for replays).
fn play_logged(
    game: &GameArgs,
    agent: &AgentArgs,
    games: u64,
    seed: u64,
) -> Result<(Summary, Vec<Vec<flappy::Action>>)> {
    use rayon::prelude::*;
    let rules = game.rules()?;
    let factory = agent.factory()?;
    let name = factory().name();
    let bar = progress(games, &name);
    let played: Vec<(flappy::arena::GameResult, Vec<flappy::Action>)> = (0..games)
        .into_par_iter()
        .map(|k| {
            let mut actions = Vec::new();
            let mut a = factory();
            let r = play_game(
                a.as_mut(),
                &rules,
                game.limits(),
                flappy::game_seed(seed, k),
                |_, action, _| actions.push(action),
            );
            bar.inc(1);
            (r, actions)
        })
        .collect();
    bar.finish_and_clear();
    let (results, logs): (Vec<_>, Vec<_>) = played.into_iter().unzip();
    let (mode, budget) = agent.labels()?;
    Ok((summarise(name, mode, budget, &results), logs))
}

pub fn demo(a: DemoArgs) -> Result<()> {
    if !(a.gif_seconds.is_finite() && a.gif_seconds > 0.0 && a.gif_seconds <= 600.0) {
        bail!("--gif-seconds must be a positive number of seconds up to 600");
    }
    check_count("--games", a.games, 1000)?;
    if !(a.budget_ms.is_finite() && a.budget_ms > 0.0 && a.budget_ms <= MAX_BUDGET_MS) {
        bail!(
            "--budget-ms must be a positive number of milliseconds up to {MAX_BUDGET_MS}, got {}",
            a.budget_ms
        );
    }
    let game = GameArgs {
        preset: "dqn".into(),
        physics: None,
        max_score: Some(a.max_score),
        max_frames: None,
    };
    println!(
        "pbbot demo: {} seeded games per row on the dqn rules, score cap {}, ε = {} ms per decision",
        a.games, a.max_score, a.budget_ms
    );
    let mut rows = Vec::new();
    let mut best: Option<(u32, u64, Vec<flappy::Action>, String)> = None;
    for (agent, mode) in [
        ("random:0.1", ModeArg::Improved),
        ("pb-uniform", ModeArg::Paper),
        ("pb-cnn", ModeArg::Paper),
        ("pb-uniform", ModeArg::Improved),
        ("pb-cnn", ModeArg::Improved),
    ] {
        let args = AgentArgs::parse_agent(agent, mode, a.budget_ms);
        let (summary, logs) = play_logged(&game, &args, a.games, 0)?;
        for (g, log) in summary.games.iter().zip(logs) {
            if best.as_ref().is_none_or(|b| g.score > b.0) {
                let label = format!(
                    "{} ({})",
                    summary.agent,
                    summary.mode.clone().unwrap_or_default()
                );
                best = Some((g.score, g.seed, log, label));
            }
        }
        rows.push(summary);
    }
    print_table(&rows);
    let bars: Vec<experiment::charts::Bar> = rows
        .iter()
        .map(|r| {
            let label = match &r.mode {
                Some(m) => format!("{} ({m})", r.agent),
                None => r.agent.clone(),
            };
            (label, r.mean_score, r.ci95)
        })
        .collect();
    let charts = experiment::charts::bar_chart(
        &a.out.join("demo"),
        &format!(
            "pbbot demo: mean score, {} games, ε = {} ms, cap {}",
            a.games, a.budget_ms, a.max_score
        ),
        "mean score ± 95% CI",
        &bars,
    )
    .map_err(anyhow::Error::msg)?;
    println!("chart: {}", charts[0].display());
    if let Some((score, seed, log, label)) = best {
        let path = a.out.join("best-game.gif");
        let options = experiment::gif::GifOptions {
            max_frames: (a.gif_seconds * 30.0).round() as usize,
            ..Default::default()
        };
        experiment::gif::write_replay(&game.rules()?, seed, &log, &path, options)
            .map_err(anyhow::Error::msg)?;
        println!(
            "GIF of the best game ({label}, score {score}, seed {seed}; first {} s): {}",
            a.gif_seconds,
            path.display()
        );
    }
    Ok(())
}

impl AgentArgs {
    /// Flags for `agent` with every other option at its default.
    pub fn parse_agent(agent: &str, mode: ModeArg, budget_ms: f64) -> AgentArgs {
        AgentArgs {
            agent: agent.to_string(),
            prior: PathBuf::from(DEFAULT_PRIOR),
            model: PathBuf::from(DEFAULT_A3C),
            sample: false,
            mode,
            budget_ms: Some(budget_ms),
            budget_samples: None,
            horizon: None,
            horizon_step: None,
            horizon_cap: None,
            alpha0: 1.0,
            alpha_update: None,
            decision: None,
            fallback: None,
            quantile: None,
            paired: None,
            carry: None,
            impulses: None,
            clearance: None,
            unseen: None,
            refine: None,
            pilot: None,
            prefix: None,
            horizon_pipes: None,
            round: None,
            parallel_samples: false,
        }
    }
}

#[derive(Args)]
pub struct PlayArgs {
    #[command(flatten)]
    pub game: GameArgs,
    #[command(flatten)]
    pub agent: AgentArgs,
    /// The game's seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write every decision as a JSON line to this file (planner agents).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Print the fitted physics model at the end (planner agents).
    #[arg(long)]
    pub show_model: bool,
    /// Record the game as an animated GIF, with the plans a planner imagined drawn on it.
    #[arg(long, value_name = "FILE")]
    pub gif: Option<PathBuf>,
    /// Keep every K-th frame in the GIF (the game runs at 30 fps).
    #[arg(long, default_value_t = 2)]
    pub gif_every: usize,
    /// Longest stretch of the game the GIF shows, in seconds from the start.
    #[arg(long, default_value_t = 20.0)]
    pub gif_seconds: f64,
}

/// Plans shown per frame in `play --gif`.
const GIF_PLANS: usize = 16;

/// Each decision's recorded plans and the fitted pipe speed (px per frame) to draw them with.
type PlanLog = Arc<Mutex<Vec<(Vec<planner::record::Trajectory>, f64)>>>;

/// A PB agent that keeps each decision's recorded plans (for the GIF overlay).
struct PlanLogger {
    inner: PbAgent,
    log: PlanLog,
}

impl Agent for PlanLogger {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn needs_frames(&self) -> bool {
        self.inner.needs_frames()
    }
    fn reset(&mut self, seed: u64, first: &flappy::Observation) {
        self.inner.reset(seed, first);
    }
    fn act(
        &mut self,
        obs: &flappy::Observation,
        frames: Option<&flappy::render::FrameStack>,
    ) -> flappy::Action {
        let a = self.inner.act(obs, frames);
        let dx = self.inner.observer().model().pipe_speed.mean;
        self.log
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push((self.inner.last_plans().to_vec(), dx));
        a
    }
    fn stats(&self) -> flappy::agents::AgentStats {
        self.inner.stats()
    }
}

pub fn play(a: PlayArgs) -> Result<()> {
    let rules = a.game.rules()?;
    if a.gif_every == 0 {
        bail!("--gif-every must be at least 1");
    }
    if !(a.gif_seconds.is_finite() && a.gif_seconds > 0.0) {
        bail!("--gif-seconds must be a positive number");
    }
    let plan_log: PlanLog = Arc::default();
    let trace: Arc<Mutex<Vec<u8>>> = Arc::default();
    let model_text: Arc<Mutex<String>> = Arc::default();
    let mut agent: Box<dyn Agent> = if let Some(make) = a.agent.pb_maker()? {
        let sink_trace = trace.clone();
        let sink_model = model_text.clone();
        let want_trace = a.trace.is_some();
        let mut frame = 0u64;
        let agent = make().with_sink(Box::new(move |d, observer| {
            if want_trace {
                let line = serde_json::json!({
                    "frame": frame,
                    "decision": d,
                    "velocity": observer.velocity(),
                    "defaults_in_use": observer.model().defaults_in_use,
                });
                let mut t = sink_trace.lock().expect("trace lock");
                serde_json::to_writer(&mut *t, &line).expect("JSON to memory");
                t.push(b'\n');
            }
            frame += 1;
            *sink_model.lock().expect("model lock") = observer.model().to_string();
        }));
        if a.gif.is_some() {
            Box::new(PlanLogger {
                inner: agent.with_plan_recording(GIF_PLANS),
                log: plan_log.clone(),
            })
        } else {
            Box::new(agent)
        }
    } else {
        a.agent.factory()?()
    };
    let mut flaps = 0u64;
    let mut actions = Vec::new();
    let result = play_game(
        agent.as_mut(),
        &rules,
        a.game.limits(),
        a.seed,
        |_, action, _| {
            flaps += action.index() as u64;
            actions.push(action);
        },
    );
    if let Some(path) = &a.gif {
        let plans = plan_log.lock().unwrap_or_else(|e| e.into_inner());
        let overlay = |frame: usize, env: &flappy::Env, img: &mut flappy::render::RgbImage| {
            if let Some((p, dx)) = plans.get(frame) {
                let r = env.rules();
                let bird = (
                    r.bird_x + r.bird_width / 2.0,
                    env.bird_y() + r.bird_height / 2.0,
                );
                let shifted: Vec<planner::record::Trajectory> = p
                    .iter()
                    .map(|t| planner::record::Trajectory {
                        ys: t
                            .ys
                            .iter()
                            .map(|y| y + (r.bird_height / 2.0) as f32)
                            .collect(),
                        ..t.clone()
                    })
                    .collect();
                experiment::gif::draw_plans(img, bird, *dx, &shifted);
            }
        };
        let options = experiment::gif::GifOptions {
            every: a.gif_every,
            max_frames: (a.gif_seconds * 30.0).round() as usize,
            ..Default::default()
        };
        let n = experiment::gif::write_replay_with(
            &rules,
            a.seed,
            &actions,
            path,
            options,
            Some(&overlay),
        )
        .map_err(anyhow::Error::msg)?;
        println!("GIF: {} ({n} frames)", path.display());
    }
    if let Some(path) = &a.trace {
        atomic_write(path, &trace.lock().expect("trace lock"))?;
    }
    let s = result.stats;
    println!(
        "{}: score {} in {} frames ({} flaps), {}",
        agent.name(),
        result.score,
        result.frames,
        flaps,
        if result.crashed {
            "crashed"
        } else {
            "stopped by a limit"
        }
    );
    if s.decisions > 0 {
        println!(
            "decisions {}: {:.3} ms each, {:.1} samples, {:.1}% survived",
            s.decisions,
            s.mean_decision_ms(),
            s.mean_samples(),
            100.0 * s.survivor_rate()
        );
    }
    if a.show_model {
        println!("fitted model:\n{}", model_text.lock().expect("model lock"));
    }
    std::io::stdout().flush()?;
    Ok(())
}

#[derive(Args)]
pub struct FitArgs {
    #[command(flatten)]
    pub game: GameArgs,
    /// Frames to watch.
    #[arg(long, default_value_t = 300)]
    pub frames: u64,
    /// The game's seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn fit(a: FitArgs) -> Result<()> {
    let rules = a.game.rules()?;
    let mut agent = PbAgent::new(
        "pb-uniform",
        Box::new(UniformPrior { alpha0: 1.0 }),
        Options::improved(),
        Budget::Samples(256),
    );
    let limits = Limits {
        max_frames: Some(a.frames),
        ..a.game.limits()
    };
    let r = play_game(&mut agent, &rules, limits, a.seed, |_, _, _| {});
    println!(
        "watched {} frames of pb-uniform play (score {}); fitted model:",
        r.frames, r.score
    );
    println!("{}", agent.observer().model());
    let flap = match rules.flap_mode {
        flappy::FlapMode::Set => format!("sets {}", rules.flap_velocity),
        flappy::FlapMode::Add => format!("adds {}", rules.flap_velocity),
        flappy::FlapMode::Path => format!("path {:?} then falls from rest", rules.flap_path),
    };
    println!(
        "true rules (never read by the bot): gravity {}, flap {flap}, max fall {}, ceiling {:?}, pipe speed {}, gap {}, flap noise sd {}, gravity noise sd {}",
        rules.gravity,
        rules.max_fall_velocity,
        rules.ceiling,
        rules.pipe_speed,
        rules.pipe_gap,
        rules.flap_noise_std,
        rules.gravity_noise_std
    );
    Ok(())
}

#[derive(Args)]
pub struct RulesArgs {
    /// Preset to print.
    #[arg(long, default_value = "dqn")]
    pub preset: String,
}

pub fn rules(a: RulesArgs) -> Result<()> {
    print!("{}", Preset::from_name(&a.preset)?.rules().to_toml());
    Ok(())
}

#[derive(Args)]
pub struct BenchArgs {
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Repetitions per measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Scale of each measurement (1 ≈ 0.2 s per repetition).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
}
