//! Decision accuracy against an exact oracle: why Algorithm 1 as printed fails.
//!
//! Games of a good player are recorded, and from them mid-game decision states: the game itself
//! (with its real future pipes) and what the bot knew there (its fitted model, the CNN's α).
//! For each state the oracle searches every future exactly: under noiseless rules the pipes do
//! not depend on the bird, and what an action changes is the bird's height, velocity and path
//! step, so a breadth-first search over those, one frame at a time, finds for each first
//! action the longest survival reachable after it (up to a horizon). Each planner variant then
//! decides once in each state at each N, and a decision is **wrong** when the action it chose
//! can survive less long than the other, **fatal** when no future of its action lasts the
//! horizon while one of the other's does.
//!
//! The planner decides from the fitted model and the prior the recording bot had at that
//! frame, with no plans carried over from a previous decision (each state is decided fresh).

use crate::Error;
use crate::error::{invalid, io_error};
use crate::run::Reporter;
use flappy::render::{Frame80, FrameStack, render80};
use flappy::{Action, Env, Limits, Observation, Rules, game_seed, splitmix64};
use physics::Observer;
use planner::agent::{PbAgent, UniformPrior};
use planner::flappy_sim::FlappySim;
use planner::{AlphaUpdate, Budget, DecisionRule, Fallback, Options, decide};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// What decides the oracle study's numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OracleSettings {
    /// Decision states to record.
    pub states: usize,
    /// Run seed: game k is `game_seed(seed, k)`.
    pub seed: u64,
    /// Rule preset; it must be noiseless (the oracle is exact only then).
    pub preset: String,
    /// Frames the oracle and the verdicts look ahead (the printed algorithm's horizon cap).
    pub horizon: usize,
    /// N values every variant decides with.
    pub sample_budgets: Vec<u64>,
    /// The players whose games the states come from (PB-Uniform; game k is played by
    /// recorder k mod len): a good player's states, and the printed algorithm's own, which
    /// are the states it dies in.
    pub recorders: Vec<Recorder>,
    /// PB-CNN's prior (the variants with the CNN's α).
    pub prior: PathBuf,
}

impl OracleSettings {
    /// The full study's defaults: 1000 states, N = 1 … 1024.
    pub fn paper() -> OracleSettings {
        OracleSettings {
            states: 1000,
            seed: 0,
            preset: "dqn".into(),
            horizon: 90,
            sample_budgets: (0..=10).map(|k| 1u64 << k).collect(),
            recorders: vec![
                Recorder {
                    mode: planner::Mode::Improved,
                    samples: 64,
                    every: 8,
                    per_game: 20,
                },
                Recorder {
                    mode: planner::Mode::Paper,
                    samples: 256,
                    every: 1,
                    per_game: 200,
                },
            ],
            prior: "models/prior-default.safetensors".into(),
        }
    }

    /// A pipeline check in seconds.
    pub fn quick() -> OracleSettings {
        OracleSettings {
            states: 24,
            sample_budgets: vec![4, 64],
            ..OracleSettings::paper()
        }
    }

    fn validate(&self) -> Result<Rules, Error> {
        if self.states == 0 {
            return Err(invalid!("--states must be at least 1"));
        }
        if !(1..=1000).contains(&self.horizon) {
            return Err(invalid!(
                "--horizon must be 1 to 1000 frames, got {}",
                self.horizon
            ));
        }
        if self.recorders.is_empty()
            || self
                .recorders
                .iter()
                .any(|r| r.samples == 0 || r.every == 0 || r.per_game == 0)
        {
            return Err(invalid!(
                "the oracle needs at least one recorder, each with N, every and per_game ≥ 1"
            ));
        }
        if self.sample_budgets.is_empty() || self.sample_budgets.contains(&0) {
            return Err(invalid!("every sample budget must be at least 1"));
        }
        let rules = flappy::Preset::from_name(&self.preset)
            .map_err(|e| invalid!("{e}"))?
            .rules();
        if rules.flap_noise_std > 0.0 || rules.gravity_noise_std > 0.0 {
            return Err(invalid!(
                "the oracle needs noiseless rules; `{}` has noise",
                self.preset
            ));
        }
        Ok(rules)
    }
}

/// A player whose games the states are recorded from: PB-Uniform in `mode` with N plans.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recorder {
    /// Planner mode.
    pub mode: planner::Mode,
    /// N.
    pub samples: u64,
    /// Keep each frame with probability 1/every (1: every frame, so the decision that lost a
    /// game is among them).
    pub every: u64,
    /// States kept per game at most, so they come from many games.
    pub per_game: usize,
}

impl Recorder {
    /// "paper N=256".
    pub fn name(&self) -> String {
        format!("{} N={}", agents::mode_name(self.mode), self.samples)
    }
}

/// A planner variant of the study: a name, its options, and whether α comes from the CNN.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Row name.
    pub name: &'static str,
    /// Planner options.
    pub options: Options,
    /// α from the CNN prior (else α = 1: PB-Uniform).
    pub cnn: bool,
}

/// The variants: the printed algorithm with each change of the ablation added alone, the
/// improved planner with the decisive ones removed, and both modes with the CNN's α.
pub fn variants() -> Vec<Variant> {
    let paper = Options::paper();
    let improved = Options::improved();
    let v = |name, options, cnn| Variant { name, options, cnn };
    vec![
        v("paper", paper, false),
        v(
            "paper + normalised α",
            Options {
                alpha_update: AlphaUpdate::Normalized,
                ..paper
            },
            false,
        ),
        v(
            "paper + rate decision",
            Options {
                decision: DecisionRule::Rate,
                ..paper
            },
            false,
        ),
        v(
            "paper + longest fallback",
            Options {
                fallback: Fallback::Longest,
                ..paper
            },
            false,
        ),
        v(
            "paper + longest decision",
            Options {
                decision: DecisionRule::Longest,
                fallback: Fallback::Longest,
                ..paper
            },
            false,
        ),
        v(
            "paper + common random numbers",
            Options {
                paired_first_action: true,
                ..paper
            },
            false,
        ),
        v(
            "paper + c = 60",
            Options {
                initial_horizon: 60,
                ..paper
            },
            false,
        ),
        v("paper, CNN α", paper, true),
        v("improved", improved, false),
        v(
            "improved − common random numbers",
            Options {
                paired_first_action: false,
                ..improved
            },
            false,
        ),
        v(
            "improved − pilot",
            Options {
                pilot: 0.0,
                ..improved
            },
            false,
        ),
        v("improved, CNN α", improved, true),
    ]
}

/// For each first action (idle, flap), the most frames the bird can survive after taking it,
/// the frame of the action itself counting as 1, at most `horizon`: an exact search over
/// every action sequence, merging futures whose bird is in the same state. `env` must have no
/// limits (a truncated game would count as survived) and noiseless rules.
pub fn best_survival(env: &Env, horizon: usize) -> [usize; Action::COUNT] {
    let mut best = [0; Action::COUNT];
    for (first, out) in best.iter_mut().enumerate() {
        let mut start = env.clone();
        if start.step(Action::from_index(first)).terminated {
            continue;
        }
        let mut frontier = vec![start];
        let mut survived = 1;
        let mut seen = HashSet::new();
        while survived < horizon {
            seen.clear();
            let mut next = Vec::with_capacity(frontier.len() * 2);
            for node in &frontier {
                for a in 0..Action::COUNT {
                    let mut child = node.clone();
                    if child.step(Action::from_index(a)).terminated {
                        continue;
                    }
                    let key = (
                        child.bird_y().to_bits(),
                        child.bird_velocity().to_bits(),
                        child.path_step(),
                    );
                    if seen.insert(key) {
                        next.push(child);
                    }
                }
            }
            if next.is_empty() {
                break;
            }
            frontier = next;
            survived += 1;
        }
        *out = survived;
    }
    best
}

/// A recorded decision state.
#[derive(Clone, Debug)]
pub struct DecisionState {
    /// Game index (seed `game_seed(settings.seed, game)`).
    pub game: u64,
    /// Index of the recorder that played it.
    pub recorder: usize,
    /// Frame of the game at which the decision is due.
    pub frame: u64,
    /// The game there (the oracle reads its future).
    pub env: Env,
    /// What the recording bot had fitted by then (this frame's observation included).
    pub observer: Observer,
    /// What the bot sees.
    pub obs: Observation,
    /// The CNN's α on this frame's stack.
    pub alpha_cnn: [f64; Action::COUNT],
    /// [`best_survival`] per first action.
    pub oracle: [usize; Action::COUNT],
}

impl DecisionState {
    /// Whether the actions differ under the oracle (only then can a decision be wrong).
    pub fn decisive(&self) -> bool {
        self.oracle[0] != self.oracle[1]
    }
}

/// Plays games with the recorders (game k by recorder k mod their number) and keeps decision
/// states from frame 10 on (once the bird has been seen to move), each frame with the
/// recorder's probability and up to its count per game, until each recorder has given an
/// equal share of `states`.
pub fn record_states(
    settings: &OracleSettings,
    cnn: &mut prior::CnnPrior,
) -> Result<Vec<DecisionState>, Error> {
    let rules = settings.validate()?;
    let mut states = Vec::with_capacity(settings.states);
    let mut frame80: Frame80 = [0; flappy::render::FRAME_LEN];
    let max_games = settings.states as u64 * 100;
    // Each recorder contributes an equal share of the states.
    let players = settings.recorders.len();
    let quota = |r: usize| settings.states / players + usize::from(r < settings.states % players);
    let mut taken = vec![0usize; players];
    for game in 0..max_games {
        if states.len() >= settings.states {
            break;
        }
        let seed = game_seed(settings.seed, game);
        let recorder = (game % players as u64) as usize;
        if taken[recorder] >= quota(recorder) {
            continue;
        }
        let player = settings.recorders[recorder];
        let mut env = Env::new(rules.clone(), Limits::default());
        let (mut obs, _) = env.reset(seed);
        let mut bot = PbAgent::new(
            "recorder",
            Box::new(UniformPrior { alpha0: 1.0 }),
            Options::for_mode(player.mode),
            Budget::Samples(player.samples),
        );
        flappy::agents::Agent::reset(&mut bot, seed, &obs);
        render80(&env, &mut frame80);
        let mut stack = FrameStack::default();
        stack.reset(&frame80);
        let mut last: Option<Action> = None;
        let mut kept = 0;
        // A game the recorder never loses would never end; 20,000 frames is ~550 pipes.
        for frame in 0..20_000u64 {
            let pick = splitmix64(seed ^ splitmix64(frame.wrapping_add(0x5eed)))
                .is_multiple_of(player.every);
            if frame >= 10 && pick && kept < player.per_game {
                let mut observer = bot.observer().clone();
                if let Some(a) = last {
                    observer.observe(a.index(), &obs);
                }
                let a = cnn.alpha_of(&stack);
                let alpha = |i: usize| {
                    a.get(i)
                        .map(|&v| f64::from(v))
                        .filter(|v| v.is_finite() && *v > 0.0)
                        .unwrap_or(1.0)
                };
                states.push(DecisionState {
                    game,
                    recorder,
                    frame,
                    env: env.clone(),
                    observer,
                    obs,
                    alpha_cnn: [alpha(0), alpha(1)],
                    oracle: [0, 0],
                });
                kept += 1;
                taken[recorder] += 1;
                if taken[recorder] >= quota(recorder) {
                    break;
                }
            }
            let action = flappy::agents::Agent::act(&mut bot, &obs, None);
            let step = env.step(action);
            if step.terminated {
                break;
            }
            obs = step.obs;
            last = Some(action);
            render80(&env, &mut frame80);
            stack.push(&frame80);
        }
    }
    let horizon = settings.horizon;
    states
        .par_iter_mut()
        .for_each(|s| s.oracle = best_survival(&s.env, horizon));
    Ok(states)
}

/// One variant at one N over every state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorRow {
    /// Variant name.
    pub variant: String,
    /// Whose states: "all", or a recorder's name.
    pub states_of: String,
    /// Plans per decision.
    pub samples: u64,
    /// States decided.
    pub states: usize,
    /// States where the two actions differ under the oracle.
    pub decisive: usize,
    /// Decisions whose action survives less long than the other's.
    pub wrong: usize,
    /// Decisions whose action cannot last the horizon while the other's can.
    pub fatal: usize,
    /// Wrong decisions that idled where only flapping was better.
    pub wrong_idle: usize,
    /// Decisions where no plan survived (the fallback chose).
    pub fell_back: usize,
    /// Wrong decisions among those.
    pub wrong_fell_back: usize,
    /// Decisions that flapped.
    pub flaps: usize,
}

impl ErrorRow {
    /// Wrong decisions per decisive state.
    pub fn wrong_rate(&self) -> f64 {
        ratio(self.wrong, self.decisive)
    }

    /// Fatal decisions per decisive state.
    pub fn fatal_rate(&self) -> f64 {
        ratio(self.fatal, self.decisive)
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// What one decision of one variant did in one state.
#[derive(Clone, Copy, Debug, Default)]
struct Verdict {
    wrong: bool,
    fatal: bool,
    idle: bool,
    fell_back: bool,
}

fn judge(
    state: &DecisionState,
    variant: &Variant,
    samples: u64,
    seed: u64,
    horizon: usize,
) -> Verdict {
    let model = state.observer.model();
    let options = variant
        .options
        .in_world(model.pipe_spacing.mean, model.pipe_speed.mean);
    let sim = FlappySim::new(&state.observer, &state.obs, &options);
    let alpha = if variant.cnn {
        state.alpha_cnn
    } else {
        [1.0; Action::COUNT]
    };
    let d = decide(&sim, &alpha, Budget::Samples(samples), &options, seed, &[]);
    let chosen = state.oracle[d.action];
    let other = state.oracle[1 - d.action];
    Verdict {
        wrong: chosen < other,
        fatal: chosen < other && other >= horizon,
        idle: d.action == 0,
        fell_back: d.fell_back,
    }
}

/// The study's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OracleFile {
    /// What was run.
    pub settings: OracleSettings,
    /// States recorded, from how many games.
    pub states: usize,
    /// Games they came from.
    pub games: usize,
    /// States where the actions differ under the oracle.
    pub decisive: usize,
    /// Decisive states where only flapping lasts longer.
    pub flap_needed: usize,
    /// One row per variant and N.
    pub rows: Vec<ErrorRow>,
}

/// Runs the study: records the states, decides in each with every variant and N, and counts
/// wrong and fatal decisions. Same settings, same numbers, on any thread count.
pub fn study(settings: &OracleSettings, reporter: &dyn Reporter) -> Result<OracleFile, Error> {
    settings.validate()?;
    let mut cnn = prior::CnnPrior::load(&settings.prior)
        .map_err(|e| invalid!("cannot load the prior {}: {e}", settings.prior.display()))?;
    reporter.say(&format!(
        "oracle: recording {} decision states",
        settings.states
    ));
    let states = record_states(settings, &mut cnn)?;
    let variants = variants();
    reporter.stage(
        "oracle",
        (variants.len() * settings.sample_budgets.len()) as u64,
        false,
    );
    let mut groups: Vec<(String, Option<usize>)> = vec![("all".into(), None)];
    if settings.recorders.len() > 1 {
        groups.extend(
            settings
                .recorders
                .iter()
                .enumerate()
                .map(|(i, r)| (r.name(), Some(i))),
        );
    }
    let mut rows = Vec::new();
    for v in &variants {
        for &n in &settings.sample_budgets {
            let verdicts: Vec<Verdict> = states
                .par_iter()
                .enumerate()
                .map(|(i, s)| {
                    let seed = splitmix64(settings.seed ^ splitmix64(i as u64 ^ (n << 32)));
                    judge(s, v, n, seed, settings.horizon)
                })
                .collect();
            for (name, only) in &groups {
                let mine: Vec<(&DecisionState, &Verdict)> = states
                    .iter()
                    .zip(&verdicts)
                    .filter(|(s, _)| only.is_none_or(|r| s.recorder == r))
                    .collect();
                let count =
                    |f: &dyn Fn(&Verdict) -> bool| mine.iter().filter(|(_, x)| f(x)).count();
                rows.push(ErrorRow {
                    variant: v.name.into(),
                    states_of: name.clone(),
                    samples: n,
                    states: mine.len(),
                    decisive: mine.iter().filter(|(s, _)| s.decisive()).count(),
                    wrong: count(&|x| x.wrong),
                    fatal: count(&|x| x.fatal),
                    wrong_idle: count(&|x| x.wrong && x.idle),
                    fell_back: count(&|x| x.fell_back),
                    wrong_fell_back: count(&|x| x.wrong && x.fell_back),
                    flaps: count(&|x| !x.idle),
                });
            }
            reporter.cell();
        }
    }
    reporter.stage_done();
    let games: HashSet<u64> = states.iter().map(|s| s.game).collect();
    Ok(OracleFile {
        settings: settings.clone(),
        states: states.len(),
        games: games.len(),
        decisive: states.iter().filter(|s| s.decisive()).count(),
        flap_needed: states.iter().filter(|s| s.oracle[1] > s.oracle[0]).count(),
        rows,
    })
}

/// The file name of the study's results in an experiment folder.
pub const ORACLE_FILE: &str = "oracle.json";

/// Writes the study's JSON atomically into `out`.
pub fn save(file: &OracleFile, out: &Path) -> Result<PathBuf, Error> {
    std::fs::create_dir_all(out).map_err(|e| io_error!("cannot create {}: {e}", out.display()))?;
    let path = out.join(ORACLE_FILE);
    let bytes = serde_json::to_vec_pretty(file).map_err(|e| invalid!("{e}"))?;
    files::atomic_write(&path, &bytes)
        .map_err(|e| io_error!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

/// Reads `out/oracle.json` (None if absent).
pub fn load(out: &Path) -> Result<Option<OracleFile>, Error> {
    let path = out.join(ORACLE_FILE);
    match files::read_bounded(&path, files::TEXT_LIMIT) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io_error!("cannot read {}: {e}", path.display())),
        Ok(bytes) => serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|e| invalid!("{} is not an oracle file: {e}", path.display())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flappy::{Pipe, Preset, Scenario};

    /// The longest prefix of `actions` that survives, from `env`.
    fn survives(env: &Env, actions: &[usize]) -> usize {
        let mut e = env.clone();
        for (t, &a) in actions.iter().enumerate() {
            if e.step(Action::from_index(a)).terminated {
                return t;
            }
        }
        actions.len()
    }

    /// Every sequence of `h` actions starting with `first`: the best survival by enumeration.
    fn brute_force(env: &Env, first: usize, h: usize) -> usize {
        (0..1u32 << (h - 1))
            .map(|bits| {
                let mut seq = vec![first];
                seq.extend((0..h - 1).map(|i| ((bits >> i) & 1) as usize));
                survives(env, &seq)
            })
            .max()
            .unwrap_or(0)
    }

    fn scenario(y: f64, v: f64, pipe_x: f64, gap_top: f64) -> Env {
        let rules = Preset::Dqn.rules();
        let mut env = Env::new(rules, Limits::default());
        env.reset_to(
            &Scenario {
                bird_y: y,
                bird_velocity: v,
                pipes: vec![
                    Pipe { x: pipe_x, gap_top },
                    Pipe {
                        x: pipe_x + 144.0,
                        gap_top: gap_top + 40.0,
                    },
                ],
            },
            7,
        );
        env
    }

    #[test]
    fn oracle_equals_brute_force_on_short_horizons() {
        let h = 11;
        let mut decisive = 0;
        let mut cases = 0;
        for y in (0..16).map(|k| f64::from(k) * 25.0) {
            for v in [-9.0, 0.0, 10.0] {
                for (pipe_x, gap_top) in [(30.0, 60.0), (60.0, 130.0), (90.0, 200.0)] {
                    let env = scenario(y, v, pipe_x, gap_top);
                    let oracle = best_survival(&env, h);
                    let exact = [brute_force(&env, 0, h), brute_force(&env, 1, h)];
                    assert_eq!(oracle, exact, "y {y} v {v} pipe {pipe_x} gap {gap_top}");
                    assert!(oracle.iter().all(|&s| s <= h));
                    decisive += usize::from(exact[0] != exact[1]);
                    cases += 1;
                }
            }
        }
        // The scenarios must exercise the comparison: some where one action dies sooner.
        assert!(
            decisive >= 10 && decisive < cases,
            "{decisive} of {cases} decisive"
        );
    }

    #[test]
    fn oracle_survival_is_bounded_and_monotone_in_horizon() {
        let env = scenario(200.0, 0.0, 120.0, 150.0);
        let short = best_survival(&env, 20);
        let long = best_survival(&env, 60);
        for a in 0..2 {
            assert!(short[a] <= 20 && long[a] <= 60);
            // A longer look can only find what the shorter one found, or more.
            assert!(long[a] >= short[a], "{short:?} {long:?}");
            if short[a] < 20 {
                assert_eq!(long[a], short[a], "a death before 20 frames is a death");
            }
        }
        // A bird resting on the ground dies whatever it does next frame unless it flaps.
        let rules = Preset::Dqn.rules();
        let low = scenario(rules.ground_y - rules.bird_height - 1.0, 10.0, 200.0, 150.0);
        let b = best_survival(&low, 30);
        assert_eq!(b[0], 0, "idling into the ground is death: {b:?}");
        assert!(b[1] > 0, "{b:?}");
    }

    #[test]
    fn study_is_deterministic_and_independent_of_thread_count() {
        struct Quiet;
        impl Reporter for Quiet {
            fn stage(&self, _: &str, _: u64, _: bool) {}
            fn cell(&self) {}
            fn stage_done(&self) {}
            fn say(&self, _: &str) {}
        }
        let dir = std::env::temp_dir().join(format!("pbbot-oracle-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let prior_path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/prior-default.safetensors");
        let settings = OracleSettings {
            states: 8,
            sample_budgets: vec![2, 8],
            recorders: vec![
                Recorder {
                    mode: planner::Mode::Improved,
                    samples: 8,
                    every: 4,
                    per_game: 4,
                },
                Recorder {
                    mode: planner::Mode::Paper,
                    samples: 16,
                    every: 1,
                    per_game: 4,
                },
            ],
            prior: prior_path,
            ..OracleSettings::paper()
        };
        let pool = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
        };
        let one = pool(1).install(|| study(&settings, &Quiet)).unwrap();
        let two = pool(2).install(|| study(&settings, &Quiet)).unwrap();
        assert_eq!(one, two);
        assert_eq!(one.states, 8);
        assert!(one.games >= 2, "states come from several games");
        // One row per variant, N and group (all + each recorder).
        assert_eq!(one.rows.len(), variants().len() * 2 * 3);
        for r in &one.rows {
            assert!(r.wrong <= r.decisive && r.fatal <= r.wrong && r.wrong_idle <= r.wrong);
            assert!(r.wrong_fell_back <= r.fell_back && r.flaps <= r.states);
        }
        let saved = save(&one, &dir).unwrap();
        assert_eq!(load(&dir).unwrap().as_ref(), Some(&one));
        std::fs::write(&saved, b"{not json").unwrap();
        assert!(load(&dir).is_err());
        let _ = std::fs::remove_dir_all(&dir);
        for bad in [
            OracleSettings {
                horizon: 0,
                ..settings.clone()
            },
            OracleSettings {
                recorders: Vec::new(),
                ..settings.clone()
            },
            OracleSettings {
                preset: "no-such-rules".into(),
                ..settings.clone()
            },
        ] {
            assert!(study(&bad, &Quiet).is_err());
        }
    }
}
