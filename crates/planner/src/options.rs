//! The options of a decision: the mode, every named change of the improved planner, and the
//! budget.

use serde::{Deserialize, Serialize};

/// Which variant of the algorithm to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Mode {
    /// Algorithm 1 as printed.
    Paper,
    /// Our improvements (see [`Options::improved`]).
    Improved,
}

/// How a surviving plan updates α.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum AlphaUpdate {
    /// α_i += count of action i in the plan (the paper).
    Raw,
    /// α_i += count / h: each survivor adds a total weight of one, so α does not collapse
    /// after one long plan.
    Normalized,
    /// α stays at the prior.
    Frozen,
}

/// How the first action is chosen from the samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum DecisionRule {
    /// argmax of survivor counts per first action (the paper).
    Count,
    /// argmax of survivors / trials per first action: unbiased by how often the prior
    /// proposes each action.
    Rate,
    /// argmax of the best plan per first action (ties: the survival rate): "how long can I
    /// last if I do this and then play well", which still ranks actions when few or no plans
    /// reach the horizon. A plan's value is the steps it survived plus the steps it kept
    /// clear of every obstacle's margin, plus its closest approach as a fraction: with mean
    /// impulses the rollouts are deterministic, so the best plan is not a lucky noise draw.
    Longest,
    /// argmax of the rate at which plans reach a score of H*, the score that at least
    /// [`Options::quantile`] plans reached (ties: the mean score), where a plan's score is
    /// the steps it survived plus the steps it kept clear of every obstacle's margin. Clear
    /// survivors score 2h, so with enough of them this is [`DecisionRule::Rate`]; with none
    /// it still ranks actions, like [`DecisionRule::Longest`], but on several plans instead
    /// of the single luckiest one, and preferring room for noise. It needs no fallback.
    Quantile,
}

/// What to do when no plan survived (not used by [`DecisionRule::Quantile`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Fallback {
    /// Action 0 ("do nothing").
    Idle,
    /// The first action of the plan that survived longest (ties: the longer mean survival).
    Longest,
}

/// How a rollout imagines each action's impulse γ ~ N(μ_a, σ_a).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Impulses {
    /// One draw per step (the paper): a plan's survival is then one noise realisation, and
    /// choosing the plan that survived is choosing the luckiest draw.
    Sampled,
    /// γ = μ_a, and σ_a becomes a clearance margin (see [`Options::clearance`]): plans are
    /// judged on how the mean bird fares with room for the noise around it.
    Mean,
}

/// How a rollout imagines the pipes not yet on screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum UnseenPipes {
    /// Each rollout draws their gaps from the gaps seen so far: a plan that survives has then
    /// also met convenient gaps, and choosing it is betting on them.
    Draw,
    /// The bird must stay within the span of every gap seen so far: no bet on an unseen gap,
    /// which is seen (and planned for) long before it arrives.
    Span,
}

/// When the pilot defers to the backward pass of [`Options::viability`].
///
/// Read from a bool as well (options saved when the knob was one: `true` is
/// [`Viability::On`], `false` [`Viability::Off`]), and `--viability true|false` still works.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Viability {
    /// Never: the pilot's rule of thumb alone.
    #[cfg_attr(feature = "clap", value(alias = "false"))]
    Off,
    /// Wherever the pass can run (mean impulses, a flap that sets the velocity).
    #[cfg_attr(feature = "clap", value(alias = "true"))]
    On,
    /// Where the fit has measured its noise and found none, so the pass's mean course is the
    /// course: there it had no game lost (PB-CNN N = 32 over 10,000 pipes 20/20 where the
    /// rule alone had 11/20; docs/results.md), while on noisy worlds, whose margins it does
    /// not weigh as the survival pass does, a screen lost games with it. Off before the noise
    /// is measured.
    Auto,
}

impl Viability {
    /// Whether the pass steers the pilot in a world whose fit `is_noiseless` (has measured its
    /// noise and found none).
    pub fn steers(self, is_noiseless: bool) -> bool {
        match self {
            Viability::Off => false,
            Viability::On => true,
            Viability::Auto => is_noiseless,
        }
    }
}

impl<'de> Deserialize<'de> for Viability {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Viability, D::Error> {
        struct Named;
        impl serde::de::Visitor<'_> for Named {
            type Value = Viability;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"off\", \"on\", \"auto\" or a bool")
            }
            fn visit_bool<E: serde::de::Error>(self, on: bool) -> Result<Viability, E> {
                Ok(if on { Viability::On } else { Viability::Off })
            }
            fn visit_str<E: serde::de::Error>(self, name: &str) -> Result<Viability, E> {
                match name {
                    "off" => Ok(Viability::Off),
                    "on" => Ok(Viability::On),
                    "auto" => Ok(Viability::Auto),
                    _ => Err(E::unknown_variant(name, &["off", "on", "auto"])),
                }
            }
        }
        d.deserialize_any(Named)
    }
}

/// Every knob of the planner, with the paper's names.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Options {
    /// c: the initial simulation horizon in frames.
    pub initial_horizon: usize,
    /// δ: frames added to the horizon after each surviving plan.
    pub horizon_step: usize,
    /// Upper bound on the horizon (the paper has none; without it h grows without limit).
    pub horizon_cap: usize,
    /// α update rule.
    pub alpha_update: AlphaUpdate,
    /// Decision rule.
    pub decision: DecisionRule,
    /// No-survivor fallback.
    pub fallback: Fallback,
    /// Common random numbers: each sampled plan is simulated once per first action, with the
    /// same θ, later actions and impulses, so first actions are compared on equal futures.
    pub paired_first_action: bool,
    /// Samples per synchronous round; α and h are updated after each round, in sample
    /// order. 1 = the paper's fully sequential loop. Any value gives the same decisions on
    /// any thread count.
    pub round: usize,
    /// Run each round's samples on rayon's pool.
    pub parallel: bool,
    /// Plans carried over: the longest-lived plans of the previous decision that began with
    /// the action taken are simulated again (shifted by one frame) before sampling, so good
    /// plans once found are not lost to sampling noise. 0 = none (the paper).
    pub carry: usize,
    /// K of [`DecisionRule::Quantile`]: H* is the horizon that at least K plans reached.
    pub quantile: usize,
    /// How impulses are imagined.
    pub impulses: Impulses,
    /// z: imagined obstacles are widened by z times the spread the fitted noise gives the
    /// bird's height since its last flap (0 = none; deterministic physics has no spread).
    /// Used with [`Impulses::Mean`].
    pub clearance: f64,
    /// How pipes not yet on screen are imagined.
    pub unseen: UnseenPipes,
    /// Fraction of samples that refine one of the best plans found so far (one action changed
    /// before it crashed, half the time among the 12 before the crash) instead of drawing a
    /// new θ; 0 = none (the paper).
    pub refine: f64,
    /// Fraction of sampled plans handed to the world's closed-loop pilot
    /// ([`Simulator::pilot`](crate::Simulator::pilot)) after a prefix of 1 + U{0..=prefix}
    /// actions ~ Categorical(θ); the rest stay open-loop (every action sampled, the paper).
    /// A piloted plan answers "this start, then sensible play", which noise does not fool and
    /// which survives where blind sequences rarely do; the open-loop ones still find the odd
    /// manoeuvre the pilot would not fly. 0 = none.
    pub pilot: f64,
    /// Longest sampled prefix (after the first action) of a piloted plan.
    pub prefix: usize,
    /// A horizon in world terms: where the fitted pipes take more than `horizon_cap` frames to
    /// move this many pipe spacings, the cap (and the initial horizon, in proportion) grows
    /// to that many frames, so slow or sparse pipes are planned as far ahead in pipes as the
    /// default ones (at most [`MAX_WORLD_HORIZON`]). 0 = frames as given (the paper).
    #[serde(default)]
    pub horizon_pipes: f64,
    /// The pilot looks past the next gap: a backward pass over the whole horizon marks, per
    /// future step and velocity, the heights from which some course at the mean impulses
    /// survives, and where the pilot's action leads outside them and the other action does
    /// not, the pilot takes the other (so a low gap close behind high ones is met by leaving
    /// the high one early). [`Viability::Off`] = the rule of thumb alone. Options saved before
    /// [`Viability::Auto`] existed held a bool, and read as it.
    #[serde(default = "viability_off")]
    pub viability: Viability,
    /// Clear plans are told apart by their room: a plan's value also counts what its
    /// closest step had to spare beyond the margins (a [`Contact`](crate::Contact) above
    /// one), so of two first actions whose best plans both keep clear of every margin, the
    /// one that keeps more room wins (and is carried and refined), rather than the one with
    /// more survivors. false = every clear plan of a length ties. Only worlds with clearance
    /// margins (fitted noise) tell plans apart so.
    #[serde(default)]
    pub prefer_room: bool,
    /// The cap on the clearance margin above (a quarter of a gap's room) is soft: a step
    /// beyond the capped margin but short of the uncapped z · spread is clear, yet valued by
    /// the px it keeps beyond the cap, so where a long fall must cut into the margin (a low
    /// gap behind a high one) the first action whose best plan keeps more room wins; where
    /// clear plans keep the uncapped margin, they tie as before and the survivor count
    /// decides. false = the cap is hard.
    #[serde(default)]
    pub soft_cap: bool,
    /// The margin below counts on a correcting flap only where one would help: where a flap
    /// at that step leads where no course survives (the backward pass of
    /// [`Options::viability`], at mean impulses), as at a drop, where flapping early to save
    /// the high gap's bottom carries the bird over the low gap's top, the margin below grows
    /// since the last flap like the one above. false = one frame's spread below everywhere.
    /// Only worlds with a set flap and clearance margins (fitted noise) are changed.
    #[serde(default)]
    pub checked_correction: bool,
    /// Each first action's best plans ([`NOISE_CHECKED_PLANS`] of them) are flown again this
    /// many times in the fitted world with its noise drawn per step (at each sd's 99% bound,
    /// no margins), the pilot reacting to where the noise takes the bird; where the best
    /// plans of two first actions tie on value (both clear of every margin, say), the one
    /// whose plans survive more draws wins, before the survival rate. The same draws for
    /// every plan, so plans are compared on equal luck. A clear plan says the mean bird keeps
    /// room; this asks whether the room is where the noise needs it, as at a drop, where the
    /// course must fall far with no flap to correct it. (As the first criterion, ahead of the
    /// value, it lost far more games: the pilot alone under noise is a poorer judge than the
    /// value; docs/results.md.) Only with [`DecisionRule::Longest`] and [`Impulses::Mean`], in a world
    /// with fitted noise; 0 = off.
    #[serde(default)]
    pub noise_draws: usize,
    /// A course that has not flapped yet carries only gravity's spread from now (and what the
    /// fit is unsure of in gravity's mean), since the bird's velocity now is seen: the flap's
    /// noise enters a course's margin at its first flap. Of two first actions that lead the
    /// mean bird to the same place, idling then keeps more room than a flap that adds only
    /// its noise. false = every course's margin counts the flap's spread from now. Only worlds
    /// with clearance margins and a noisy flap that sets or adds a velocity are changed (a path
    /// flap's noise goes on through its moves after the flap). Options saved before it existed
    /// read as false, the planner they were saved from.
    #[serde(default)]
    pub margin_from_first_flap: bool,
    /// A margin's height spread follows the mean course where its start is known (after a
    /// flap that sets the velocity, or, with [`Options::margin_from_first_flap`], from now)
    /// and stops growing where the fitted terminal speed caps the fall: a capped velocity has
    /// no deviation left, so a bird falling at its terminal speed keeps the spread it has.
    /// false = the spread grows with the frames since the flap (or now) as if nothing capped
    /// the fall. Only worlds with clearance margins and a fitted terminal speed are changed.
    /// Options saved before it existed read as false, the planner they were saved from.
    #[serde(default)]
    pub terminal_spread: bool,
    /// A backward pass over a grid of heights and velocities ([`crate::survival`]) gives
    /// each first action's chance to survive the horizon under the fitted noise, playing its
    /// best from then on; where the sampled choice's chance is more than
    /// [`Options::survival_margin`] below the other action's, the other is taken. false = the
    /// sampled choice stands. Only worlds with fitted noise and a flap that sets or adds a
    /// velocity are changed (and with [`Options::survival_without_noise`], noiseless worlds
    /// whose flap adds). Options saved before it existed read as false.
    #[serde(default)]
    pub survival_grid: bool,
    /// How much more likely (in chance to survive) the other first action must be, by the
    /// survival pass (with [`Options::measured_noise_check`], by its mean over the two
    /// passes), to overrule the sampled choice ([`Options::survival_grid`]); in [0, 1].
    /// A margin below [`crate::survival::CHANCE_TIE`] acts as that: the pass's rounding is no
    /// edge. Options saved before it existed read as [`SURVIVAL_MARGIN`], the planner they
    /// were saved from.
    #[serde(default = "default_survival_margin")]
    pub survival_margin: f64,
    /// The survival pass ([`Options::survival_grid`]) takes the chance over where the next
    /// pipe not yet on screen will have its gap (the gaps seen, as often as they were seen),
    /// known from the frame the game lists that pipe (where the fit saw new pipes appear:
    /// `FittedModel::pipe_reveal_x`), so a bird is judged by how well it can meet any of
    /// them once seen. false = the pass lets the bird anywhere in the span of the gaps seen
    /// there, which is optimistic: a height inside one gap and outside another counts as
    /// safe. Options saved before it existed read as false.
    #[serde(default)]
    pub expect_unseen_gap: bool,
    /// The survival pass ([`Options::survival_grid`]) judges the first move of each action by
    /// the noise's exact chance to keep the bird inside the next frame's band
    /// ([`crate::survival::SurvivalGrid::exact_chances`]). false = by the pass's rules'
    /// nodes, whose outermost for gravity is 1.73σ out: a lip 2.5σ away is judged certain to
    /// be passed. While the fit has not confirmed a terminal speed, an idle first move is
    /// judged by the worse of the fall held at the fastest seen and the free fall. Options
    /// saved before it existed read as false.
    #[serde(default)]
    pub exact_first_move: bool,
    /// The survival pass ([`Options::survival_grid`]) steps the noise at its 99% bounds,
    /// which from few samples lie far beyond what was seen (80 times the sd measured from
    /// two flaps): there every action's chance is small and the bound's ranking of them is
    /// noise. With this, where the bound's pass would overrule the sampled choice, a second
    /// pass steps the noise as measured, and the other action is taken only where its mean
    /// chance over the two passes is higher by more than [`Options::survival_margin`].
    /// false = the bound's pass alone decides. Options saved before it existed read as false.
    #[serde(default)]
    pub measured_noise_check: bool,
    /// The survival pass ([`Options::survival_grid`]) also runs where the fit has measured
    /// gravity's and the flap's noise and found none, if the flap adds to the velocity: there
    /// the viability pass cannot run (its velocities are the chain after a flap that sets
    /// them), so without this only the sampled plans judge, and where few of them survive the
    /// bird is flown by the longest survivor. With no noise the pass is a search for a course
    /// that survives. false = no pass where the fit is noiseless. Options saved before it
    /// existed read as false.
    #[serde(default)]
    pub survival_without_noise: bool,
}

fn viability_off() -> Viability {
    Viability::Off
}

fn default_survival_margin() -> f64 {
    SURVIVAL_MARGIN
}

/// The [`Options::survival_margin`] of the planners before the default became 0, which
/// options saved without a margin read as: how much more likely the other first action had
/// to be to survive, by the survival pass, to overrule the sampled choice. Small: overruling
/// on the grid's error (about a percent) costs at most that error, while a real difference
/// let through costs all of it (at 0.05, a traced loss on noisy gravity idled where a flap
/// was 4.3% likelier to survive, and crashed 36 frames later). At 0.01 a narrow gap's
/// differences of 10⁻³, which decide games there, were let through.
pub const SURVIVAL_MARGIN: f64 = 0.01;

/// Best plans per first action that [`Options::noise_draws`] flies again.
pub const NOISE_CHECKED_PLANS: usize = 4;

/// Longest horizon [`Options::horizon_pipes`] stretches to, in frames.
pub const MAX_WORLD_HORIZON: usize = 1000;

impl Options {
    /// Algorithm 1 as printed.
    pub fn paper() -> Options {
        Options {
            initial_horizon: 20,
            horizon_step: 1,
            horizon_cap: 90,
            alpha_update: AlphaUpdate::Raw,
            decision: DecisionRule::Count,
            fallback: Fallback::Idle,
            paired_first_action: false,
            round: 1,
            parallel: false,
            carry: 0,
            quantile: 1,
            impulses: Impulses::Sampled,
            clearance: 0.0,
            unseen: UnseenPipes::Draw,
            refine: 0.0,
            pilot: 0.0,
            prefix: 0,
            horizon_pipes: 0.0,
            viability: Viability::Off,
            prefer_room: false,
            soft_cap: false,
            checked_correction: false,
            noise_draws: 0,
            margin_from_first_flap: false,
            terminal_spread: false,
            survival_grid: false,
            survival_margin: SURVIVAL_MARGIN,
            expect_unseen_gap: false,
            exact_first_move: false,
            measured_noise_check: false,
            survival_without_noise: false,
        }
    }

    /// The default: normalised α updates, the longest-survival decision (with clearance:
    /// see [`DecisionRule::Longest`]), common random numbers across first actions, plans
    /// carried over between decisions and refined within one, mean impulses with a clearance
    /// margin of 4.5σ whose flap spread starts at a course's first flap
    /// ([`Options::margin_from_first_flap`]), unseen pipes as the span of the gaps seen, an
    /// initial horizon of 60 frames, plans handed to the world's pilot after a sampled
    /// prefix of up to 1 + 4 actions, and, in worlds with fitted noise, the survival pass
    /// ([`Options::survival_grid`]) taking the action it finds likelier to survive
    /// ([`Options::survival_margin`] 0, [`Options::expect_unseen_gap`],
    /// [`Options::exact_first_move`], [`Options::measured_noise_check`]), and, in worlds whose fit has measured no noise, the viability pass
    /// ([`Viability::Auto`]) steering the pilot, or where the flap adds, the survival pass
    /// without noise ([`Options::survival_without_noise`]). The pass stays off where the fit has noise: a
    /// screen on noisy worlds lost games with it (docs/results.md), and there the survival pass
    /// judges the first action.
    /// [`Options::prefer_room`] stays off: on noisy flaps it lost 14 games of 20 (docs/results.md).
    /// [`Options::soft_cap`] stays off: on noisy gravity it lost 4 games of 20 where the
    /// default lost 3 (docs/results.md). [`Options::checked_correction`] stays off: on noisy gravity
    /// it lost 3 of 20, as the default (docs/results.md). [`Options::noise_draws`] stays off: it lost
    /// 2 of 20 on noisy gravity and none on noisy flaps, within the noise of the default's 3
    /// and 1, and as the default it would change every noisy row (docs/results.md).
    /// [`Options::terminal_spread`] stays off: on a drawn world with noisy gravity it had
    /// 13/20 where the default had 12/20 (docs/results.md).
    pub fn improved() -> Options {
        Options {
            pilot: 1.0,
            prefix: 4,
            alpha_update: AlphaUpdate::Normalized,
            decision: DecisionRule::Longest,
            fallback: Fallback::Longest,
            paired_first_action: true,
            carry: 1,
            quantile: 4,
            impulses: Impulses::Mean,
            // A flap happens thousands of times a game: at 3σ one in ~700 comes out beyond the
            // margin, at 4.5σ one in ~300,000 (measured in the noise table of docs/results.md).
            clearance: 4.5,
            unseen: UnseenPipes::Span,
            refine: 0.5,
            // Pipes are 86 px of overlap deep (22 frames): shorter horizons commit the bird to
            // approaches it cannot finish (measured in the ablation of docs/results.md).
            initial_horizon: 60,
            // The next gap and the one after it (72 frames with the default pipes: the 90-frame
            // cap stands there).
            horizon_pipes: 2.0,
            // A flap's noise enters a course at its flap (measured in docs/results.md's noise
            // tables: on flaps with twice the goal's noise, 4 crashes in 3,579 pipes against 10
            // in 3,132).
            margin_from_first_flap: true,
            // Chances, not margins, where they differ: on noisy gravity 19/20 at cap 1000
            // against 17/20, on a drawn world with noisy gravity 19/20 at cap 200 against
            // 12/20 (docs/results.md, the noise tables).
            survival_grid: true,
            // The likelier action by the pass, ties aside, the next unseen gap taken as the
            // gaps seen, and the first move judged by the noise's exact tails: on fast
            // pipes with a narrow gap and both noises, 20/20 at cap 1000 where the margin of
            // 0.01 with the span had 10/20 (docs/results.md, the noise tables).
            survival_margin: 0.0,
            expect_unseen_gap: true,
            exact_first_move: true,
            // A world whose first two flaps came out 0.45 apart had a flap sd bounded at 26:
            // both chances near 5%, the pass overruled a flap that every sampled plan survived
            // by 0.0007, and the bird could no longer reach the first gap (docs/results.md).
            measured_noise_check: true,
            // A noiseless `thrust` game lost at its first pipe: after the flap that showed it
            // adds, no sampled plan of 2048 survived in 26 decisions, where a course through
            // both pipes on screen was open (docs/results.md).
            survival_without_noise: true,
            // On every noiseless row played with it, no game lost; without it PB-CNN N = 32
            // lost 9 games of 20 over 10,000 pipes (docs/results.md, the 10,000-pipe table).
            viability: Viability::Auto,
            ..Options::paper()
        }
    }

    /// These options in a world whose pipes are `spacing` px apart and move `speed` px per
    /// frame (see [`Options::horizon_pipes`]).
    pub fn in_world(&self, spacing: f64, speed: f64) -> Options {
        let frames = self.horizon_pipes * spacing / speed;
        if !(frames.is_finite() && frames > self.horizon_cap as f64) || self.horizon_cap == 0 {
            return *self;
        }
        let cap = (frames.ceil() as usize).min(MAX_WORLD_HORIZON);
        Options {
            initial_horizon: self.initial_horizon * cap / self.horizon_cap,
            horizon_cap: cap,
            ..*self
        }
    }

    /// Whether clear plans are told apart by their room ([`Options::prefer_room`],
    /// [`Options::soft_cap`]).
    pub fn ranks_room(&self) -> bool {
        self.prefer_room || self.soft_cap
    }

    /// The options of a mode.
    pub fn for_mode(mode: Mode) -> Options {
        match mode {
            Mode::Paper => Options::paper(),
            Mode::Improved => Options::improved(),
        }
    }
}

impl Default for Options {
    fn default() -> Self {
        Options::improved()
    }
}

/// How long to think.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Budget {
    /// ε: sample until this many milliseconds have passed (the paper's mode).
    Millis(f64),
    /// Draw exactly this many plans (deterministic for a given seed).
    Samples(u64),
}

impl Budget {
    /// Longest ε a decision may think (a minute; the paper's are 1.5–40 ms).
    pub const MAX_MILLIS: f64 = 60_000.0;
    /// Most plans a decision may sample.
    pub const MAX_SAMPLES: u64 = 10_000_000;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_saved_before_the_survival_pass_options_read_as_the_planner_they_came_from() {
        let mut saved = serde_json::to_value(Options::improved()).unwrap();
        let fields = saved.as_object_mut().unwrap();
        assert!(fields.remove("survival_margin").is_some());
        assert!(fields.remove("expect_unseen_gap").is_some());
        assert!(fields.remove("exact_first_move").is_some());
        assert!(fields.remove("measured_noise_check").is_some());
        assert!(fields.remove("survival_without_noise").is_some());
        let read: Options = serde_json::from_value(saved).unwrap();
        let before = Options {
            survival_margin: SURVIVAL_MARGIN,
            expect_unseen_gap: false,
            exact_first_move: false,
            measured_noise_check: false,
            survival_without_noise: false,
            ..Options::improved()
        };
        assert_eq!(read, before);
    }

    #[test]
    fn viability_reads_from_the_bool_it_was_saved_as_and_from_its_names() {
        let read = |value: serde_json::Value| {
            let mut saved = serde_json::to_value(Options::improved()).unwrap();
            saved["viability"] = value;
            serde_json::from_value::<Options>(saved).map(|o| o.viability)
        };
        assert_eq!(read(serde_json::json!(true)).unwrap(), Viability::On);
        assert_eq!(read(serde_json::json!(false)).unwrap(), Viability::Off);
        for (name, v) in [
            ("off", Viability::Off),
            ("on", Viability::On),
            ("auto", Viability::Auto),
        ] {
            assert_eq!(read(serde_json::json!(name)).unwrap(), v);
            assert_eq!(serde_json::to_value(v).unwrap(), serde_json::json!(name));
        }
        let bad = read(serde_json::json!("sometimes"))
            .unwrap_err()
            .to_string();
        assert!(bad.contains("unknown variant `sometimes`"), "{bad}");
        assert!(read(serde_json::json!(3)).is_err());
        let mut saved = serde_json::to_value(Options::improved()).unwrap();
        saved.as_object_mut().unwrap().remove("viability");
        let read: Options = serde_json::from_value(saved).unwrap();
        assert_eq!(read.viability, Viability::Off);
    }

    #[test]
    fn auto_viability_steers_only_where_the_fit_is_noiseless() {
        assert!(Viability::Auto.steers(true));
        assert!(!Viability::Auto.steers(false));
        assert!(Viability::On.steers(false));
        assert!(!Viability::Off.steers(true));
    }
}
