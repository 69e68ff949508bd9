//! The game itself: a Gymnasium-style environment (`reset(seed)`, `step(action)`), headless
//! and allocation-free per step.

use crate::rules::{Ceiling, FlapMode, MAX_PIPES, PipeSpawn, Rules};
use rand::{Rng, RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// What the player can do on a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Action {
    /// Do nothing: gravity acts.
    Idle = 0,
    /// Flap: the velocity is set to `flap_velocity`.
    Flap = 1,
}

impl Action {
    /// Number of actions (the CNN's output width).
    pub const COUNT: usize = 2;

    /// The action with index `i` (0 = idle, anything else = flap).
    pub fn from_index(i: usize) -> Action {
        if i == 0 { Action::Idle } else { Action::Flap }
    }

    /// The action's index: 0 idle, 1 flap.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// An axis-aligned box in screen coordinates (y down).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BirdBox {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

/// A pipe pair as a player sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PipeView {
    /// Left edge.
    pub x: f64,
    /// Width.
    pub width: f64,
    /// y of the upper pipe's bottom edge.
    pub gap_top: f64,
    /// y of the lower pipe's top edge.
    pub gap_bottom: f64,
}

/// What a player sees on one frame: positions and extents only. Velocity and every constant
/// of [`Rules`] are left out on purpose: a bot has to infer them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// The bird's box.
    pub bird: BirdBox,
    pipes: [PipeView; MAX_PIPES],
    pipe_count: usize,
    /// y of the ground's top edge.
    pub ground_y: f64,
    /// Screen width.
    pub screen_width: f64,
    /// Screen height.
    pub screen_height: f64,
}

impl Observation {
    /// Builds an observation from its parts (for bridges to other games and for tests).
    /// Pipes beyond [`MAX_PIPES`] are dropped.
    pub fn new(
        bird: BirdBox,
        pipes: &[PipeView],
        ground_y: f64,
        screen_width: f64,
        screen_height: f64,
    ) -> Observation {
        let mut obs = Observation {
            bird,
            pipes: [PipeView::default(); MAX_PIPES],
            pipe_count: pipes.len().min(MAX_PIPES),
            ground_y,
            screen_width,
            screen_height,
        };
        obs.pipes[..obs.pipe_count].copy_from_slice(&pipes[..obs.pipe_count]);
        obs
    }

    /// The pipes on screen, left to right.
    pub fn pipes(&self) -> &[PipeView] {
        &self.pipes[..self.pipe_count]
    }
}

/// Why a game ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Crash {
    /// The bird's bottom reached the ground.
    Ground,
    /// The bird's box overlapped an upper pipe (it was too high).
    PipeTop,
    /// The bird's box overlapped a lower pipe (it was too low).
    PipeBottom,
    /// The bird left the top of a screen whose ceiling kills.
    Ceiling,
}

/// Bookkeeping that is not part of the observation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Info {
    /// Pipes passed so far.
    pub score: u32,
    /// `step` calls so far in this game.
    pub frames: u64,
    /// Set on the frame the bird crashed.
    pub crash: Option<Crash>,
}

/// The result of one `step`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// What the player sees after the step.
    pub obs: Observation,
    /// DQN replica rewards: 0.1 alive, 1 on a pipe, −1 on a crash.
    pub reward: f64,
    /// The bird crashed: the game is over.
    pub terminated: bool,
    /// A `max_score` / `max_frames` limit was reached (and the bird did not crash).
    pub truncated: bool,
    /// Score, frames, crash kind.
    pub info: Info,
}

/// Optional limits that end a game early (`truncated`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Limits {
    /// Stop once this many pipes are passed.
    pub max_score: Option<u32>,
    /// Stop after this many steps.
    pub max_frames: Option<u64>,
}

/// The hidden state of one pipe pair.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pipe {
    /// Left edge.
    pub x: f64,
    /// y of the gap's top edge.
    pub gap_top: f64,
}

/// A scripted start for tests and demonstrations: place the bird and the pipes exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Bird's top edge.
    pub bird_y: f64,
    /// Bird's velocity.
    pub bird_velocity: f64,
    /// The pipes, left to right.
    pub pipes: Vec<Pipe>,
}

/// Derives the seed of game `index` in a run seeded with `run_seed` (SplitMix64 of both), so
/// any game of a run can be replayed alone and no global RNG is involved.
pub fn game_seed(run_seed: u64, index: u64) -> u64 {
    splitmix64(splitmix64(run_seed) ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03))
}

/// One round of SplitMix64: a fast, well-mixed hash of a 64-bit value.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The longest the bird waits, in frames, for each of the first `passes` pipes to reach it
/// (the first counted from a reset), found by moving the pipes alone: where they go does not
/// depend on the bird. `Err(k)` where the wait for the pipe after the first `k` exceeds `limit`
/// frames, as under rules whose pipes stop coming or never reach the bird: a score cap would end
/// such a game only after that long, or never, so [`Rules::validate`] refuses them.
pub(crate) fn longest_wait_for_a_pipe(rules: &Rules, passes: u32, limit: u64) -> Result<u64, u32> {
    let mut env = Env::unchecked(rules.clone(), Limits::default());
    let (mut passed, mut waited, mut longest) = (0, 0u64, 0u64);
    while passed < passes {
        waited += 1;
        if waited > limit {
            return Err(passed);
        }
        let now = env.pipes_passing();
        env.move_pipes();
        if now > 0 {
            passed += now;
            longest = longest.max(waited);
            waited = 0;
        }
    }
    Ok(longest)
}

/// The smallest distance, px, between the left edges of two consecutive pipes among the first
/// `passes` pipes to reach the bird, found by moving the pipes alone: the world's spacing as
/// its spawn rule makes it, even where only one pipe is ever on screen. Each pipe's x is read on
/// the frame it passes the bird, so the distance is exact. None if fewer than two pipes pass
/// within [`MAX_FRAMES_SCANNED`] frames.
pub(crate) fn tightest_pipe_spacing(rules: &Rules, passes: u32) -> Option<f64> {
    let mut env = Env::unchecked(rules.clone(), Limits::default());
    let (mut passed, mut last, mut tightest) = (0, None::<(u32, f64)>, None::<f64>);
    for frame in 0..MAX_FRAMES_SCANNED {
        for pipe in &env.pipes[..env.pipe_count] {
            if passes_bird(rules, pipe) {
                if let Some((f, x)) = last {
                    let d = pipe.x - x + rules.pipe_speed * f64::from(frame - f);
                    tightest = Some(tightest.map_or(d, |t: f64| t.min(d)));
                }
                last = Some((frame, pipe.x));
                passed += 1;
            }
        }
        if passed >= passes {
            break;
        }
        env.move_pipes();
    }
    tightest
}

/// How long [`tightest_pipe_spacing`] watches the pipes at most.
const MAX_FRAMES_SCANNED: u32 = 100_000;

/// The Flappy Bird environment.
#[derive(Clone, Debug)]
pub struct Env {
    rules: Rules,
    limits: Limits,
    rng: Xoshiro256PlusPlus,
    bird_y: f64,
    bird_velocity: f64,
    /// With a path flap: the index of the next move of the path under way (None: no path).
    path_step: Option<usize>,
    pipes: [Pipe; MAX_PIPES],
    pipe_count: usize,
    info: Info,
    done: bool,
}

impl Env {
    /// A new environment; call [`Env::reset`] before stepping. `rules` must be valid
    /// ([`Rules::validate`]); the presets are.
    pub fn new(rules: Rules, limits: Limits) -> Env {
        debug_assert!(
            rules.validate().is_ok(),
            "invalid rules: {:?}",
            rules.validate()
        );
        Env::unchecked(rules, limits)
    }

    /// [`Env::new`] without the check, for the check itself ([`longest_wait_for_a_pipe`]).
    fn unchecked(rules: Rules, limits: Limits) -> Env {
        let mut env = Env {
            rules,
            limits,
            rng: Xoshiro256PlusPlus::seed_from_u64(0),
            bird_y: 0.0,
            bird_velocity: 0.0,
            path_step: None,
            pipes: [Pipe::default(); MAX_PIPES],
            pipe_count: 0,
            info: Info::default(),
            done: false,
        };
        env.reset(0);
        env
    }

    /// The rules this environment plays by.
    pub fn rules(&self) -> &Rules {
        &self.rules
    }

    /// Starts a new game whose every random draw follows from `seed`.
    pub fn reset(&mut self, seed: u64) -> (Observation, Info) {
        self.rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        self.bird_y = self.rules.bird_start_y;
        self.bird_velocity = self.rules.bird_start_velocity;
        self.path_step = None;
        self.pipe_count = 0;
        for i in 0..self.rules.initial_pipes {
            let x = self.rules.first_pipe_x + f64::from(i) * self.rules.pipe_spacing;
            let gap_top = self.random_gap_top();
            self.push_pipe(Pipe { x, gap_top });
        }
        self.info = Info::default();
        self.done = false;
        (self.observation(), self.info)
    }

    /// Starts a scripted game: the bird and pipes exactly as given. `seed` drives later pipes
    /// and noise.
    pub fn reset_to(&mut self, scenario: &Scenario, seed: u64) -> (Observation, Info) {
        self.reset(seed);
        self.bird_y = scenario.bird_y;
        self.bird_velocity = scenario.bird_velocity;
        self.pipe_count = 0;
        for pipe in scenario.pipes.iter().take(MAX_PIPES) {
            self.push_pipe(*pipe);
        }
        (self.observation(), self.info)
    }

    /// Advances one frame (1/30 s). After the game has ended the state no longer changes and
    /// each call returns the final observation with reward 0.
    pub fn step(&mut self, action: Action) -> Step {
        if self.done {
            return Step {
                obs: self.observation(),
                reward: 0.0,
                terminated: self.info.crash.is_some(),
                truncated: self.info.crash.is_none(),
                info: self.info,
            };
        }
        let r = &self.rules;
        let mut reward = r.reward_alive;
        self.info.frames += 1;

        // The order of the DQN replica's frame_step: flap, score, gravity, move bird, move
        // pipes, spawn, remove, then the crash test on the moved positions. The score reads
        // only the pipes, so it is counted before the bird's part of the frame.
        let passed = self.pipes_passing();
        if passed > 0 {
            self.info.score += passed;
            reward = r.reward_pipe;
        }

        let mut bird = Bird {
            y: self.bird_y,
            velocity: self.bird_velocity,
            path_step: self.path_step,
        };
        let rng = &mut self.rng;
        bird.advance(r, action == Action::Flap, |std| noise(rng, std));
        (self.bird_y, self.bird_velocity, self.path_step) = (bird.y, bird.velocity, bird.path_step);

        self.move_pipes();

        let crash = self.crash();
        self.info.crash = crash;
        let terminated = crash.is_some();
        if terminated {
            reward = self.rules.reward_crash;
        }
        let truncated = !terminated
            && (self.limits.max_score.is_some_and(|m| self.info.score >= m)
                || self
                    .limits
                    .max_frames
                    .is_some_and(|m| self.info.frames >= m));
        self.done = terminated || truncated;
        Step {
            obs: self.observation(),
            reward,
            terminated,
            truncated,
            info: self.info,
        }
    }

    /// The current observation.
    pub fn observation(&self) -> Observation {
        let r = &self.rules;
        let mut obs = Observation {
            bird: BirdBox {
                x: r.bird_x,
                y: self.bird_y,
                w: r.bird_width,
                h: r.bird_height,
            },
            pipes: [PipeView::default(); MAX_PIPES],
            pipe_count: 0,
            ground_y: r.ground_y,
            screen_width: r.screen_width,
            screen_height: r.screen_height,
        };
        for pipe in &self.pipes[..self.pipe_count] {
            if pipe.x < r.screen_width && pipe.x + r.pipe_width > 0.0 {
                obs.pipes[obs.pipe_count] = PipeView {
                    x: pipe.x,
                    width: r.pipe_width,
                    gap_top: pipe.gap_top,
                    gap_bottom: pipe.gap_top + r.pipe_gap,
                };
                obs.pipe_count += 1;
            }
        }
        obs
    }

    /// Score, frames, crash.
    pub fn info(&self) -> Info {
        self.info
    }

    /// Every pipe in the game, on screen or not yet (the renderer and tests use this).
    pub fn pipes(&self) -> &[Pipe] {
        &self.pipes[..self.pipe_count]
    }

    /// The bird's top edge.
    pub fn bird_y(&self) -> f64 {
        self.bird_y
    }

    /// The bird's hidden velocity (for tests and diagnostics; bots must not read it).
    pub fn bird_velocity(&self) -> f64 {
        self.bird_velocity
    }

    /// With a path flap: the index of the next move of the path under way (None: no path under
    /// way). With the bird's height and velocity it is all an action changes, so an exact
    /// search over futures (the experiment's oracle) keys states by the three.
    pub fn path_step(&self) -> Option<usize> {
        self.path_step
    }

    /// True once the game has terminated or been truncated.
    pub fn is_over(&self) -> bool {
        self.done
    }

    /// How many pipes the bird passes on this frame, before the pipes move.
    fn pipes_passing(&self) -> u32 {
        let pipes = &self.pipes[..self.pipe_count];
        pipes.iter().filter(|p| passes_bird(&self.rules, p)).count() as u32
    }

    /// One frame of pipe motion: move, spawn, remove.
    fn move_pipes(&mut self) {
        for pipe in &mut self.pipes[..self.pipe_count] {
            pipe.x -= self.rules.pipe_speed;
        }
        self.spawn_and_remove_pipes();
    }

    fn push_pipe(&mut self, pipe: Pipe) {
        if self.pipe_count < MAX_PIPES {
            self.pipes[self.pipe_count] = pipe;
            self.pipe_count += 1;
        }
    }

    fn random_gap_top(&mut self) -> f64 {
        let r = &self.rules;
        let k = self.rng.random_range(0..r.gap_top_choices());
        r.gap_top_min + k as f64 * r.gap_top_step
    }

    fn spawn_and_remove_pipes(&mut self) {
        if self.pipe_count == 0 {
            return;
        }
        let (width, spawn_x) = (self.rules.pipe_width, self.rules.spawn_x);
        match self.rules.pipe_spawn {
            PipeSpawn::Spawn => {
                let low = self.rules.screen_width - 2.0 * self.rules.pipe_spacing;
                // The replicas test `0 < x < 5`; for their integer positions moving 4 px a
                // frame that is `0 < x <= 4`, which generalises to a window one frame of motion
                // wide: exactly one spawn per pipe for any speed.
                let first = self.pipes[0].x;
                if low < first && first <= low + self.rules.pipe_speed {
                    let gap_top = self.random_gap_top();
                    self.push_pipe(Pipe {
                        x: spawn_x,
                        gap_top,
                    });
                }
                if self.pipes[0].x < -width {
                    self.pipes.copy_within(1..self.pipe_count, 0);
                    self.pipe_count -= 1;
                }
            }
            PipeSpawn::Recycle => {
                for i in 0..self.pipe_count {
                    if self.pipes[i].x < -width {
                        let gap_top = self.random_gap_top();
                        self.pipes[i] = Pipe {
                            x: spawn_x,
                            gap_top,
                        };
                    }
                }
                // Keep left-to-right order for observers.
                self.pipes[..self.pipe_count].sort_by(|a, b| a.x.total_cmp(&b.x));
            }
        }
    }

    fn crash(&self) -> Option<Crash> {
        let r = &self.rules;
        if let Some(crash) = edge_crash(r, self.bird_y) {
            return Some(crash);
        }
        for pipe in &self.pipes[..self.pipe_count] {
            let Some((above, below)) = pipe_clearance(r, pipe, self.bird_y) else {
                continue;
            };
            if above < 0.0 {
                return Some(Crash::PipeTop);
            }
            if below < 0.0 {
                return Some(Crash::PipeBottom);
            }
        }
        None
    }
}

/// The bird's part of the state: what one frame of its motion reads and writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Bird {
    /// Top edge.
    pub(crate) y: f64,
    /// Velocity, px per frame (down is positive).
    pub(crate) velocity: f64,
    /// With a path flap: the index of the next move of the path under way.
    pub(crate) path_step: Option<usize>,
}

impl Bird {
    /// One frame of the bird's motion: the flap if `flap` and the bird is low enough, then the
    /// path's next move or gravity (a set or added flap skips gravity), then the move, which
    /// stops at the ground and, under a clamping ceiling, at the top. `noise(std)` draws each
    /// Gaussian the frame needs, in the order the env has always drawn them.
    pub(crate) fn advance(&mut self, r: &Rules, flap: bool, mut noise: impl FnMut(f64) -> f64) {
        let mut flapped = false;
        if flap && self.y > r.flap_min_y {
            match r.flap_mode {
                FlapMode::Set => self.velocity = r.flap_velocity + noise(r.flap_noise_std),
                FlapMode::Add => self.velocity += r.flap_velocity + noise(r.flap_noise_std),
                FlapMode::Path => self.path_step = Some(0),
            }
            flapped = true;
        }
        if let Some(j) = self.path_step {
            // A path flap moves the bird by its next step; after the last one it falls from
            // rest.
            self.velocity = r.flap_path[j] + noise(r.flap_noise_std);
            self.path_step = (j + 1 < r.flap_path.len()).then_some(j + 1);
        } else if !flapped {
            let g = r.gravity + noise(r.gravity_noise_std);
            self.velocity = (self.velocity + g).min(r.max_fall_velocity);
        }
        self.y += self.velocity.min(r.ground_y - self.y - r.bird_height);
        if r.flap_mode == FlapMode::Path && self.path_step.is_none() && self.velocity < 0.0 {
            self.velocity = 0.0;
        }
        if r.ceiling == Ceiling::Clamp && self.y < 0.0 {
            self.y = 0.0;
        }
    }
}

/// Whether `pipe` passes the bird on this frame: its middle crosses the bird's middle. The
/// replicas' window is 4 px = one frame of pipe motion; scaling it with the speed keeps "exactly
/// once per pipe" true for any pipe_speed.
fn passes_bird(r: &Rules, pipe: &Pipe) -> bool {
    let (bird_mid, pipe_mid) = (r.bird_x + r.bird_width / 2.0, pipe.x + r.pipe_width / 2.0);
    pipe_mid <= bird_mid && bird_mid < pipe_mid + r.pipe_speed
}

/// The crash a bird whose top edge is at `y` meets at the ground or a deadly ceiling.
pub(crate) fn edge_crash(r: &Rules, y: f64) -> Option<Crash> {
    if y + r.bird_height >= r.ground_y - 1.0 {
        Some(Crash::Ground)
    } else if r.ceiling == Ceiling::Kills && y < 0.0 {
        Some(Crash::Ceiling)
    } else {
        None
    }
}

/// How far the bird's box (top edge at `y`) is inside `pipe`'s gap while the two overlap
/// horizontally: (below the upper pipe, above the lower pipe), px, negative where it hits that
/// pipe, infinite where the bird is beyond that pipe's far end. None where they do not overlap.
pub(crate) fn pipe_clearance(r: &Rules, pipe: &Pipe, y: f64) -> Option<(f64, f64)> {
    let bx = r.bird_x;
    if !(bx < pipe.x + r.pipe_width && bx + r.bird_width > pipe.x) {
        return None;
    }
    let lower_top = pipe.gap_top + r.pipe_gap;
    let above = if y + r.bird_height > pipe.gap_top - r.pipe_height {
        y - pipe.gap_top
    } else {
        f64::INFINITY
    };
    let below = if y < lower_top + r.pipe_height {
        lower_top - (y + r.bird_height)
    } else {
        f64::INFINITY
    };
    Some((above, below))
}

fn noise<R: Rng>(rng: &mut R, std: f64) -> f64 {
    if std > 0.0 {
        let z: f64 = StandardNormal.sample(rng);
        z * std
    } else {
        0.0
    }
}

/// θ*: the flap rate that holds altitude under `rules` (the paper's θ*_flap = 0.072 for its
/// game). Flapping every k frames moves the bird by d(k) per period; θ* interpolates the rate
/// 1/k linearly between the last k that climbs and the first that sinks. Measured by playing
/// the env with no pipe in reach, so it follows the rules exactly (order of updates, clamps).
/// None if no period up to 100 frames sinks (or none climbs).
pub fn hover_flap_rate(rules: &Rules) -> Option<f64> {
    let drift = |k: u64| -> Option<f64> {
        let mut env = Env::new(rules.clone(), Limits::default());
        let start = (rules.ground_y - rules.bird_height) / 2.0;
        env.reset_to(
            &Scenario {
                bird_y: start,
                bird_velocity: 0.0,
                // Far beyond the screen: it never arrives and nothing spawns meanwhile.
                pipes: vec![Pipe {
                    x: 1e9,
                    gap_top: 0.0,
                }],
            },
            0,
        );
        // One period to settle into the cycle, then measure the next.
        for period in 0..2 {
            let y0 = env.bird_y();
            for f in 0..k {
                let step = env.step(if f == 0 { Action::Flap } else { Action::Idle });
                if step.terminated {
                    return None;
                }
            }
            if period == 1 {
                return Some(env.bird_y() - y0);
            }
        }
        None
    };
    let mut previous: Option<(f64, f64)> = None;
    for k in 1..=100u64 {
        let Some(d) = drift(k) else { break };
        let rate = 1.0 / k as f64;
        if d == 0.0 {
            return Some(rate);
        }
        if d > 0.0 {
            // y grows downwards: d > 0 sinks.
            let (r0, d0) = previous?;
            return Some(r0 + (rate - r0) * (0.0 - d0) / (d - d0));
        }
        previous = Some((rate, d));
    }
    None
}
