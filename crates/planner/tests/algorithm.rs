//! Algorithm 1's invariants on toy worlds, the samplers' moments, determinism, and a tight gap.

use flappy::agents::{Agent, Idle, RandomAgent};
use flappy::arena::{play_game, play_games};
use flappy::{Limits, Pipe, Preset, Rules, Scenario};
use planner::agent::{PbAgent, Prior, Rescaled, UniformPrior};
use planner::sampling::{
    FastRng, MAX_ACTIONS, categorical, cumulative, dirichlet, gaussian, sample_rng,
};
use planner::{
    AlphaUpdate, Budget, Contact, Decision, DecisionRule, Fallback, Options, Simulator, Viability,
    argmax, contact, decide,
};

/// A toy world: `dies_if_first` kills plans starting with that action at step 1; `all_die`
/// kills every plan at step 1.
struct Toy {
    k: usize,
    dies_if_first: Option<usize>,
    all_die: bool,
}

impl Simulator for Toy {
    type State = ();
    fn num_actions(&self) -> usize {
        self.k
    }
    fn start(&self, _rng: &mut FastRng) {}
    fn step(&self, _s: &mut (), t: usize, action: usize, _rng: &mut FastRng) -> Contact {
        contact(self.all_die || (t == 1 && Some(action) == self.dies_if_first))
    }
}

fn mean_var(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    (
        m,
        xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0),
    )
}

#[test]
fn dirichlet_matches_its_moments() {
    let alpha = [2.0, 5.0, 0.5];
    let a0: f64 = alpha.iter().sum();
    let mut rng = sample_rng(1, 0);
    let mut draws = vec![vec![]; 3];
    let mut theta = [0.0; 3];
    for _ in 0..100_000 {
        dirichlet(&mut rng, &alpha, &mut theta);
        assert!((theta.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for i in 0..3 {
            draws[i].push(theta[i]);
        }
    }
    for i in 0..3 {
        let (m, v) = mean_var(&draws[i]);
        let want_m = alpha[i] / a0;
        let want_v = alpha[i] * (a0 - alpha[i]) / (a0 * a0 * (a0 + 1.0));
        assert!((m - want_m).abs() < 0.005, "mean θ{i}: {m} vs {want_m}");
        assert!(
            (v - want_v).abs() / want_v < 0.05,
            "var θ{i}: {v} vs {want_v}"
        );
    }
}

#[test]
fn categorical_matches_theta() {
    let theta = [0.1, 0.6, 0.3];
    let mut thr = [0u64; MAX_ACTIONS];
    cumulative(&theta, &mut thr);
    let mut rng = sample_rng(2, 0);
    let mut counts = [0usize; 3];
    let n = 200_000;
    for _ in 0..n {
        counts[categorical(&mut rng, &thr, 3)] += 1;
    }
    for i in 0..3 {
        let f = counts[i] as f64 / n as f64;
        assert!((f - theta[i]).abs() < 0.005, "action {i}: {f}");
    }
    // Degenerate θ never draws an impossible action.
    cumulative(&[0.0, 1.0], &mut thr);
    assert!((0..1000).all(|_| categorical(&mut rng, &thr, 2) == 1));
    cumulative(&[1.0, 0.0], &mut thr);
    assert!((0..1000).all(|_| categorical(&mut rng, &thr, 2) == 0));
}

#[test]
fn gaussian_matches_its_moments_and_zero_sd_is_exact() {
    let mut rng = sample_rng(3, 0);
    let xs: Vec<f64> = (0..100_000)
        .map(|_| gaussian(&mut rng, -9.0, 0.5))
        .collect();
    let (m, v) = mean_var(&xs);
    assert!((m + 9.0).abs() < 0.01, "mean {m}");
    assert!((v.sqrt() - 0.5).abs() < 0.01, "sd {}", v.sqrt());
    assert_eq!(gaussian(&mut rng, 1.25, 0.0), 1.25);
}

fn paper(c: usize, delta: usize, cap: usize) -> Options {
    Options {
        initial_horizon: c,
        horizon_step: delta,
        horizon_cap: cap,
        ..Options::paper()
    }
}

/// A prior with fixed, uneven α (like a trained CNN's, Σα ≈ Δ).
struct Fixed([f64; 2]);

impl Prior for Fixed {
    fn name(&self) -> String {
        "fixed".into()
    }
    fn needs_frames(&self) -> bool {
        false
    }
    fn alpha(
        &mut self,
        _obs: &flappy::Observation,
        _frames: Option<&flappy::render::FrameStack>,
        alpha: &mut [f64],
    ) {
        alpha.copy_from_slice(&self.0);
    }
}

#[test]
fn rescaled_prior_keeps_the_proportions_and_sets_the_sum() {
    let (obs, _) = flappy::Env::new(Preset::Dqn.rules(), Limits::default()).reset(0);
    let mut rescaled = Rescaled {
        inner: Box::new(Fixed([17.0, 3.0])),
        total: 2.0,
    };
    let mut alpha = [0.0; 2];
    rescaled.alpha(&obs, None, &mut alpha);
    // The proportions are the prior's; how tightly θ gathers around them is Σα's (see
    // `dirichlet_matches_its_moments`).
    assert!((alpha[0] - 1.7).abs() < 1e-12 && (alpha[1] - 0.3).abs() < 1e-12);
    assert_eq!(rescaled.name(), "fixed-sum2");
    assert!(!rescaled.needs_frames());
}

#[test]
fn raw_alpha_update_adds_each_survivors_counts_and_horizon_grows_by_delta() {
    let toy = Toy {
        k: 2,
        dies_if_first: None,
        all_die: false,
    };
    let (c, delta, cap, n) = (5, 2, 30, 40u64);
    let d = decide(
        &toy,
        &[1.0, 1.0],
        Budget::Samples(n),
        &paper(c, delta, cap),
        9,
        &[],
    );
    assert_eq!((d.samples, d.survivors), (n, n));
    // Survivor i ran with horizon min(c + iδ, cap) and added exactly that many counts.
    let added: usize = (0..n as usize).map(|i| (c + i * delta).min(cap)).sum();
    let total: f64 = d.alpha.iter().sum();
    assert_eq!(total, 2.0 + added as f64);
    assert_eq!(d.horizon, (c + n as usize * delta).min(cap));
    assert!(
        d.alpha.iter().all(|a| a.fract() == 0.0),
        "raw counts are integers"
    );
}

#[test]
fn normalized_update_adds_one_per_survivor_and_frozen_adds_nothing() {
    let toy = Toy {
        k: 3,
        dies_if_first: None,
        all_die: false,
    };
    let mut opts = Options {
        alpha_update: AlphaUpdate::Normalized,
        ..paper(4, 1, 50)
    };
    let d = decide(&toy, &[1.0, 2.0, 3.0], Budget::Samples(25), &opts, 1, &[]);
    assert!((d.alpha.iter().sum::<f64>() - (6.0 + 25.0)).abs() < 1e-9);
    opts.alpha_update = AlphaUpdate::Frozen;
    let d = decide(&toy, &[1.0, 2.0, 3.0], Budget::Samples(25), &opts, 1, &[]);
    assert_eq!(d.alpha, vec![1.0, 2.0, 3.0]);
}

#[test]
fn nothing_survives_nothing_changes() {
    let toy = Toy {
        k: 2,
        dies_if_first: None,
        all_die: true,
    };
    let d = decide(
        &toy,
        &[1.0, 1.0],
        Budget::Samples(50),
        &paper(7, 3, 40),
        2,
        &[],
    );
    assert_eq!(
        (d.survivors, d.horizon, d.alpha.clone()),
        (0, 7, vec![1.0, 1.0])
    );
    assert!(d.fell_back);
    assert_eq!(d.action, 0, "paper fallback: do nothing");
}

#[test]
fn argmax_picks_the_first_action_of_survivors() {
    for (dies, want) in [(0, 1), (1, 0)] {
        let toy = Toy {
            k: 2,
            dies_if_first: Some(dies),
            all_die: false,
        };
        for opts in [Options::paper(), Options::improved()] {
            let d = decide(&toy, &[1.0, 1.0], Budget::Samples(200), &opts, 4, &[]);
            assert_eq!(d.action, want, "{opts:?}");
            assert_eq!(d.survivors_by_first[dies], 0);
            assert_eq!(d.survivors, d.survivors_by_first[want]);
        }
    }
    assert_eq!(argmax(&[3.0, 3.0]), 0, "ties go to action 0");
    assert_eq!(argmax(&[1.0, 4.0, 2.0]), 1);
}

#[test]
fn rate_rule_corrects_a_biased_prior_where_count_does_not() {
    // Action 1 survives half the time, action 0 a quarter of the time, but the prior
    // proposes action 0 nine times as often as action 1.
    struct Biased;
    impl Simulator for Biased {
        type State = ();
        fn num_actions(&self) -> usize {
            2
        }
        fn start(&self, _rng: &mut FastRng) {}
        fn step(&self, _s: &mut (), t: usize, a: usize, rng: &mut FastRng) -> Contact {
            let u = planner::sampling::uniform(rng);
            contact(t == 1 && if a == 0 { u < 0.75 } else { u < 0.5 })
        }
    }
    let base = Options {
        alpha_update: AlphaUpdate::Frozen,
        initial_horizon: 1,
        ..Options::paper()
    };
    let count = decide(&Biased, &[90.0, 10.0], Budget::Samples(4000), &base, 5, &[]);
    let rate = decide(
        &Biased,
        &[90.0, 10.0],
        Budget::Samples(4000),
        &Options {
            decision: DecisionRule::Rate,
            ..base
        },
        5,
        &[],
    );
    assert_eq!(count.action, 0, "raw counts follow the prior");
    assert_eq!(rate.action, 1, "survival rates follow the physics");
}

#[test]
fn longest_fallback_uses_the_plan_that_lived_longest() {
    // Everything dies, but plans starting with action 1 live three steps instead of one.
    struct Late;
    impl Simulator for Late {
        type State = usize;
        fn num_actions(&self) -> usize {
            2
        }
        fn start(&self, _rng: &mut FastRng) -> usize {
            9
        }
        fn step(&self, first: &mut usize, t: usize, a: usize, _rng: &mut FastRng) -> Contact {
            if t == 1 {
                *first = a;
            }
            contact(t >= if *first == 1 { 4 } else { 2 })
        }
    }
    let opts = Options {
        fallback: Fallback::Longest,
        ..Options::paper()
    };
    let d = decide(&Late, &[1.0, 1.0], Budget::Samples(64), &opts, 3, &[]);
    assert!(d.fell_back);
    assert_eq!(d.action, 1);
    let d = decide(
        &Late,
        &[1.0, 1.0],
        Budget::Samples(64),
        &Options::paper(),
        3,
        &[],
    );
    assert_eq!(d.action, 0);
}

/// Only actions 1, 0, 0, 1, 0, 0, … survive; with `pilot` the world's pilot knows it.
struct Narrow {
    pilot: bool,
}

impl Simulator for Narrow {
    type State = ();
    fn num_actions(&self) -> usize {
        2
    }
    fn start(&self, _rng: &mut FastRng) {}
    fn step(&self, _s: &mut (), t: usize, a: usize, _rng: &mut FastRng) -> Contact {
        contact(a != usize::from(t % 3 == 1))
    }
    fn pilot(&self, _s: &(), t: usize) -> Option<usize> {
        self.pilot.then_some(usize::from(t % 3 == 1))
    }
}

#[test]
fn carried_plans_keep_a_plan_that_sampling_would_not_find() {
    // Only the exact plan 1, 0, 0, 1, 0, … survives: sampling almost never finds it.
    let narrow = Narrow { pilot: false };
    let plan: Vec<u8> = (1..=30).map(|t| u8::from(t % 3 == 1)).collect();
    let opts = Options {
        initial_horizon: 30,
        refine: 0.0,
        ..Options::improved()
    };
    let carried = vec![plan.clone()];
    let cold = decide(&narrow, &[1.0, 1.0], Budget::Samples(16), &opts, 8, &[]);
    assert_eq!(cold.survivors, 0);
    let warm = decide(
        &narrow,
        &[1.0, 1.0],
        Budget::Samples(16),
        &opts,
        8,
        &carried,
    );
    assert_eq!((warm.survivors, warm.action), (1, 1));
    assert_eq!(
        warm.plan, plan,
        "the best plan is recovered exactly by replay"
    );
    assert_eq!(warm.kept[0], plan, "and kept for the next decision");
    let off = Options { carry: 0, ..opts };
    assert_eq!(
        decide(&narrow, &[1.0, 1.0], Budget::Samples(16), &off, 8, &carried).survivors,
        0
    );
}

/// The pilot idles throughout, and a plan dies at step 40 unless it flapped at step 8: past
/// any sampled prefix, so only a refinement that changes an action long before the crash
/// saves it.
struct Sealed;

impl Simulator for Sealed {
    type State = bool;
    fn num_actions(&self) -> usize {
        2
    }
    fn start(&self, _rng: &mut FastRng) -> bool {
        false
    }
    fn step(&self, flapped_at_8: &mut bool, t: usize, a: usize, _rng: &mut FastRng) -> Contact {
        if t == 8 {
            *flapped_at_8 = a == 1;
        }
        contact(t >= 40 && !*flapped_at_8)
    }
    fn pilot(&self, _s: &bool, _t: usize) -> Option<usize> {
        Some(0)
    }
}

#[test]
fn refinement_reaches_an_action_long_before_the_crash_it_sealed() {
    let opts = Options {
        initial_horizon: 45,
        ..Options::improved()
    };
    let d = decide(&Sealed, &[1.0, 1.0], Budget::Samples(256), &opts, 3, &[]);
    assert!(d.survivors > 0, "{d:?}");
    assert_eq!(
        d.plan.get(7),
        Some(&1),
        "the surviving plan flaps at step 8"
    );
    let unrefined = Options {
        refine: 0.0,
        ..opts
    };
    let d = decide(
        &Sealed,
        &[1.0, 1.0],
        Budget::Samples(256),
        &unrefined,
        3,
        &[],
    );
    assert_eq!(d.survivors, 0, "no sampled plan flaps there");
}

#[test]
fn best_plan_replays_to_the_longest_rollout() {
    let toy = Toy {
        k: 2,
        dies_if_first: Some(1),
        all_die: false,
    };
    let d = decide(
        &toy,
        &[1.0, 1.0],
        Budget::Samples(10),
        &Options::paper(),
        3,
        &[],
    );
    // The longest survivor ran at the largest horizon reached before the last growth.
    assert_eq!(d.plan.len(), d.horizon - 1);
    assert_eq!(d.plan[0], 0);
}

#[test]
fn paired_samples_try_every_first_action_equally() {
    let toy = Toy {
        k: 2,
        dies_if_first: None,
        all_die: false,
    };
    let d = decide(
        &toy,
        &[5.0, 1.0],
        Budget::Samples(100),
        &Options::improved(),
        6,
        &[],
    );
    assert_eq!(d.trials_by_first, vec![100, 100]);
    assert_eq!(d.samples, 200);
}

fn strip_time(mut d: Decision) -> Decision {
    d.elapsed_ns = 0;
    d
}

#[test]
fn sample_budget_is_deterministic_on_any_thread_count() {
    let rules = Preset::Dqn.rules();
    let mut env = flappy::Env::new(rules.clone(), Limits::default());
    let (mut obs, _) = env.reset(3);
    let mut observer = physics::Observer::new();
    observer.new_game(&obs);
    for t in 0..20 {
        let a = if t % 6 == 0 {
            flappy::Action::Flap
        } else {
            flappy::Action::Idle
        };
        obs = env.step(a).obs;
        observer.observe(a.index(), &obs);
    }
    let opts = Options {
        parallel: true,
        round: 16,
        ..Options::improved()
    };
    let sim = planner::flappy_sim::FlappySim::new(&observer, &obs, &opts);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            strip_time(decide(
                &sim,
                &[1.0, 1.0],
                Budget::Samples(500),
                &opts,
                77,
                &[],
            ))
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(4));
    let serial = Options {
        parallel: false,
        ..opts
    };
    assert_eq!(
        one,
        strip_time(decide(
            &sim,
            &[1.0, 1.0],
            Budget::Samples(500),
            &serial,
            77,
            &[]
        ))
    );
    assert!(one.survivors > 0);

    // Whole games, with games spread over threads.
    let make = || {
        Box::new(PbAgent::new(
            "pb-uniform",
            Box::new(UniformPrior { alpha0: 1.0 }),
            Options::improved(),
            Budget::Samples(64),
        )) as Box<dyn Agent>
    };
    let limits = Limits {
        max_score: Some(5),
        max_frames: None,
    };
    let games = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| play_games(&make, &rules, limits, 11, 0..4, &|_| {}))
    };
    let g1 = games(1);
    let pairs: Vec<_> = g1.iter().map(|g| (g.seed, g.score, g.frames)).collect();
    let g2: Vec<_> = games(2)
        .iter()
        .map(|g| (g.seed, g.score, g.frames))
        .collect();
    assert_eq!(pairs, g2);
}

#[test]
fn improved_planner_threads_a_tight_gap_that_idle_and_random_cannot() {
    // One flap lifts the bird 45 px and it falls back over 19 frames, so holding altitude
    // through a pipe needs 24 + 45 = 69 px: a 76 px gap leaves 7 px of slack, and it lies
    // above the bird's path, so the bird must climb first.
    let rules = Rules {
        pipe_gap: 72.0,
        ..Preset::Dqn.rules()
    };
    rules.validate().unwrap();
    let scenario = Scenario {
        bird_y: 300.0,
        bird_velocity: 0.0,
        pipes: vec![Pipe {
            x: 200.0,
            gap_top: 210.0,
        }],
    };
    let limits = Limits {
        max_score: Some(1),
        max_frames: Some(200),
    };
    let play = |agent: &mut dyn Agent, seed: u64| {
        // A bot that has played this game before (an agent keeps its fitted model across
        // games): the test is of planning, not of learning the physics from nothing.
        play_game(
            agent,
            &rules,
            Limits {
                max_score: Some(2),
                max_frames: Some(300),
            },
            seed,
            |_, _, _| {},
        );
        let mut env = flappy::Env::new(rules.clone(), limits);
        let (mut obs, _) = env.reset_to(&scenario, seed);
        agent.reset(seed, &obs);
        loop {
            let s = env.step(agent.act(&obs, None));
            if s.terminated {
                return false;
            }
            if s.truncated {
                return s.info.score == 1;
            }
            obs = s.obs;
        }
    };
    // The scene has one pipe; a 60-frame horizon would also imagine a second, equally tight
    // one at the default spacing that the scene does not have, so plan 30 frames ahead here.
    let opts = Options {
        initial_horizon: 30,
        // Open-loop plans: with piloted ones (the default) the planner passes 4 of these 5
        // (README, "The planner"): 3 px of slack is finer than the pilot's aim.
        pilot: 0.0,
        ..Options::improved()
    };
    let mut wins = 0;
    for seed in 0..5 {
        let mut pb = PbAgent::new(
            "pb-uniform",
            Box::new(UniformPrior { alpha0: 1.0 }),
            opts,
            Budget::Samples(512),
        );
        wins += usize::from(play(&mut pb, seed));
    }
    assert_eq!(wins, 5, "the planner must pass the tight gap every time");
    assert!(!play(&mut Idle, 0));
    let mut random_wins = 0;
    for seed in 0..20 {
        for p in [0.05, 0.1, 0.2] {
            random_wins += usize::from(play(&mut RandomAgent::new(p), seed));
        }
    }
    assert!(
        random_wins <= 3,
        "random agents passed {random_wins} of 60 times"
    );
    // And the ordinary game is beaten for many pipes.
    let mut pb = PbAgent::new(
        "pb-uniform",
        Box::new(UniformPrior { alpha0: 1.0 }),
        Options::improved(),
        Budget::Samples(256),
    );
    let r = play_game(
        &mut pb,
        &Preset::Dqn.rules(),
        Limits {
            max_score: Some(30),
            max_frames: None,
        },
        1,
        |_, _, _| {},
    );
    assert_eq!(r.score, 30);
}

#[test]
fn recording_plans_changes_no_decision() {
    use flappy::agents::Agent;
    use planner::agent::{PbAgent, UniformPrior};
    let rules = flappy::Preset::Dqn.rules();
    let limits = flappy::Limits {
        max_score: Some(3),
        max_frames: Some(400),
    };
    let make = || {
        PbAgent::new(
            "pb-uniform",
            Box::new(UniformPrior { alpha0: 1.0 }),
            planner::Options::improved(),
            planner::Budget::Samples(64),
        )
    };
    let mut plain = make();
    let mut recording = make().with_plan_recording(8);
    let a = flappy::arena::play_game(&mut plain, &rules, limits, 5, |_, _, _| {});
    let mut seen = 0;
    let mut log = Vec::new();
    let b = flappy::arena::play_game(&mut recording, &rules, limits, 5, |_, act, _| log.push(act));
    assert_eq!((a.score, a.frames), (b.score, b.frames));
    // The last decision's plans: 8 recorded, each as long as it survived, crashes flagged.
    let plans = recording.last_plans();
    assert_eq!(plans.len(), 8);
    for p in plans {
        assert!(!p.ys.is_empty() && p.first_action < 2);
        seen += usize::from(p.crashed);
    }
    assert!(seen <= 8);
    assert_eq!(recording.name(), "pb-uniform");
}

#[test]
fn piloted_plans_follow_the_worlds_pilot_after_their_prefix() {
    // Only actions 1, 0, 0, 1, 0, 0, … survive, and the world's pilot knows it: open-loop
    // sampling almost never finds a 30-step plan, piloted plans always.
    let run = |pilot, prefix| {
        let opts = Options {
            initial_horizon: 30,
            pilot,
            prefix,
            refine: 0.0,
            carry: 0,
            ..Options::improved()
        };
        decide(
            &Narrow { pilot: true },
            &[1.0, 1.0],
            Budget::Samples(64),
            &opts,
            3,
            &[],
        )
    };
    let open = run(0.0, 0);
    assert_eq!(open.survivors, 0);
    // Every plan piloted, prefix 0: step 1 is the paired first action, every later step the
    // pilot's.
    let piloted = run(1.0, 0);
    assert_eq!(piloted.survivors_by_first, vec![0, 64]);
    assert_eq!(piloted.action, 1);
    // A sampled prefix of up to 3 steps: the survivors are the plans whose sampled steps
    // happened to be right, some but not all.
    let prefixed = run(1.0, 3);
    assert_eq!(prefixed.survivors_by_first[0], 0);
    assert!((1..64).contains(&prefixed.survivors_by_first[1]));
    // A world without a pilot: piloted plans are open-loop ones.
    let plain = Options {
        pilot: 1.0,
        ..Options::improved()
    };
    let toy = Toy {
        k: 2,
        dies_if_first: Some(0),
        all_die: false,
    };
    let a = decide(&toy, &[1.0, 1.0], Budget::Samples(32), &plain, 9, &[]);
    assert_eq!(a.action, 1);
}

#[test]
fn the_flappy_pilot_alone_flies_a_mid_game_horizon_at_every_aim() {
    use physics::Observer;
    use planner::flappy_sim::FlappySim;
    // Fit the model from a little play, as a decision mid-game would.
    let mut env = flappy::Env::new(Preset::Dqn.rules(), Limits::default());
    let (mut obs, _) = env.reset(5);
    let mut observer = Observer::new();
    observer.new_game(&obs);
    let mut pb = PbAgent::new(
        "pb-uniform",
        Box::new(UniformPrior { alpha0: 1.0 }),
        Options::improved(),
        Budget::Samples(64),
    );
    pb.reset(5, &obs);
    for _ in 0..150 {
        let a = pb.act(&obs, None);
        let s = env.step(a);
        assert!(!s.terminated);
        obs = s.obs;
        observer.observe(a.index(), &obs);
    }
    let opts = Options::improved();
    let sim = FlappySim::new(&observer, &obs, &opts);
    for seed in 0..64 {
        let mut rng = sample_rng(11, seed);
        let mut state = sim.start(&mut rng);
        for t in 1..=opts.horizon_cap {
            let a = sim.pilot(&state, t).expect("the Flappy world has a pilot");
            let contact = sim.step(&mut state, t, a, &mut rng);
            assert!(contact >= 0.0, "aim {seed}: the pilot crashed at step {t}");
        }
    }
    // Without piloted plans there is no pilot.
    let open = Options { pilot: 0.0, ..opts };
    let sim = FlappySim::new(&observer, &obs, &open);
    let state = sim.start(&mut sample_rng(11, 0));
    assert_eq!(sim.pilot(&state, 1), None);
}

#[test]
fn the_improved_planner_passes_100_pipes_in_every_variant_world() {
    // Worlds unlike the replicas, told to the bot only through what it sees: a flap that is a
    // six-frame path and a ceiling that kills; a flap that adds to the velocity; a 60-fps-like
    // scale with one pipe on screen at a time, where a pipe takes 200 frames, so 25 of them
    // are as many frames as 135 default pipes (the variant table of docs/results.md plays 1000). One
    // thread per world.
    let worlds = [
        (Preset::PathFlap, 100),
        (Preset::Thrust, 100),
        (Preset::SlowWide, 25),
    ];
    std::thread::scope(|scope| {
        let games: Vec<_> = worlds
            .iter()
            .map(|&(preset, pipes)| {
                scope.spawn(move || {
                    let mut agent = PbAgent::new(
                        "pb-uniform",
                        Box::new(UniformPrior { alpha0: 1.0 }),
                        Options::improved(),
                        Budget::Samples(1024),
                    );
                    let limits = Limits {
                        max_score: Some(pipes),
                        max_frames: None,
                    };
                    let r = play_game(&mut agent, &preset.rules(), limits, 3, |_, _, _| {});
                    (preset, pipes, r, agent.observer().model().to_string())
                })
            })
            .collect();
        for game in games {
            let (preset, pipes, r, model) = game.join().unwrap();
            assert_eq!((r.score, r.crash), (pipes, None), "{preset}: {model}");
        }
    });
}

#[test]
fn a_path_whose_end_was_never_seen_does_not_carry_the_bird_out_of_the_screen() {
    // Drawn by bench/random_physics.py --seed 5 --kinds variants (file 8): a six-frame path
    // rising 66 px. A bird that flaps on the path's third frame sees only its first moves;
    // taking gravity to act on the last one seen (-16.4 px a frame) imagined a rise of ~140 px
    // after any idle frame, no plan survived, and the fallback flapped on until the bird left
    // the screen: four of five games ended at frame 42. With the path's end open, plans let it
    // run and the bird sees where it ends.
    let rules = Rules {
        gravity: 1.36,
        max_fall_velocity: 12.53,
        pipe_speed: 4.79,
        pipe_gap: 137.0,
        gravity_noise_std: 0.1,
        flap_mode: flappy::FlapMode::Path,
        flap_path: vec![-4.4, -12.03, -16.43, -16.43, -12.03, -4.4],
        ceiling: flappy::Ceiling::None,
        ..Preset::Dqn.rules()
    };
    let limits = Limits {
        max_score: Some(3),
        max_frames: None,
    };
    for seed in [
        12035550249420947055,
        17393240832000593394,
        1608702970740390539,
    ] {
        let mut agent = PbAgent::new(
            "pb-uniform",
            Box::new(UniformPrior { alpha0: 1.0 }),
            Options::improved(),
            Budget::Samples(1024),
        );
        let r = play_game(&mut agent, &rules, limits, seed, |_, _, _| {});
        let model = agent.observer().model();
        assert_eq!((r.score, r.crash), (3, None), "seed {seed}: {model}");
        assert_eq!(model.flap.path.len(), 7, "the whole path is seen: {model}");
    }
}

#[test]
fn a_strong_flap_seen_once_does_not_throw_the_bird_over_the_first_gap() {
    // Drawn by bench/random_physics.py --seed 4 (file 11), a world with 20 px of room
    // (`pbbot room`): a flap that sets -10.69 under gravity 0.68 rises 84 px, and the first
    // pipe comes at 4.3 px a frame before a second flap is seen. Taking the one flap seen for
    // the default's weak "adds -8", every game flapped a falling bird into the first upper
    // pipe; judged as the kind that would rise further now, they pass.
    let rules = Rules {
        gravity: 0.68,
        flap_velocity: -10.69,
        max_fall_velocity: 9.37,
        pipe_speed: 4.3,
        pipe_gap: 121.0,
        flap_noise_std: 0.3,
        ..Preset::Dqn.rules()
    };
    let limits = Limits {
        max_score: Some(5),
        max_frames: None,
    };
    let passed: Vec<u32> = (1..4)
        .map(|seed| {
            let mut agent = PbAgent::new(
                "pb-uniform",
                Box::new(UniformPrior { alpha0: 1.0 }),
                Options::improved(),
                Budget::Samples(256),
            );
            play_game(
                &mut agent,
                &rules,
                limits,
                flappy::game_seed(0, seed),
                |_, _, _| {},
            )
            .score
        })
        .collect();
    assert_eq!(passed, [5, 5, 5]);
}

/// PB-Uniform with `options` and `samples` plans a decision, in game `seed` of `rules` capped
/// at 3 pipes: its score and crash.
fn three_pipes(
    options: Options,
    rules: &Rules,
    samples: u64,
    seed: u64,
) -> (u32, Option<flappy::Crash>) {
    let mut agent = PbAgent::new(
        "pb-uniform",
        Box::new(UniformPrior { alpha0: 1.0 }),
        options,
        Budget::Samples(samples),
    );
    let limits = Limits {
        max_score: Some(3),
        max_frames: None,
    };
    let r = play_game(&mut agent, rules, limits, seed, |_, _, _| {});
    (r.score, r.crash)
}

#[test]
fn two_flaps_seen_do_not_let_the_noise_bound_overrule_a_flap_every_plan_survives() {
    // Drawn by bench/random_physics.py --seed 4 (file 6). Its first two flaps came out 0.45
    // apart, so the flap's sd at its 99% bound was 26 (80 times the 0.32 measured): by that
    // pass every action's chance was about 5%, and 30 frames in it took idling, 0.0007
    // likelier, over a flap that every sampled plan survived; the bird, falling at 13 px a
    // frame below the first gap, could no longer reach it. Weighed with a pass on the noise
    // as measured, the flap stands. (Since the fit measures gravity from the first rises, the
    // game no longer comes to that state: without the check it passes too, as do 40 games
    // of `pbbot eval --seed 0` at N = 256 with and without it.)
    let rules = Rules {
        gravity: 1.33,
        flap_velocity: -8.14,
        max_fall_velocity: 13.29,
        pipe_speed: 4.54,
        pipe_gap: 115.0,
        flap_noise_std: 0.3,
        gravity_noise_std: 0.1,
        ..Preset::Dqn.rules()
    };
    let play = |measured_noise_check: bool| {
        let options = Options {
            measured_noise_check,
            ..Options::improved()
        };
        three_pipes(options, &rules, 256, 3_385_502_555_577_140_607)
    };
    assert_eq!(play(true), (3, None));
    assert_eq!(play(false), (3, None));
}

#[test]
fn a_flap_that_adds_is_judged_by_the_survival_pass_once_the_fit_finds_no_noise() {
    // `thrust` (a flap adds -7), game 15 of `pbbot eval --preset thrust --seed 0`: two flaps
    // at the start cannot tell sets from adds, so the bird falls towards the first gap
    // trusting a flap that sets; the one it then takes adds, and from there no sampled plan
    // of 2048 survived in 26 decisions while a course through the two pipes on screen was
    // open. The fit is noiseless, and the viability pass needs a flap that sets.
    let play = |survival_without_noise: bool| {
        let options = Options {
            survival_without_noise,
            ..Options::improved()
        };
        three_pipes(
            options,
            &Preset::Thrust.rules(),
            1024,
            639_582_969_967_738_371,
        )
    };
    assert_eq!(play(true), (3, None));
    assert_eq!(play(false), (0, Some(flappy::Crash::PipeTop)));
}

#[test]
fn the_viability_pass_takes_the_pilot_from_high_gaps_into_a_low_one() {
    use flappy::{BirdBox, Observation, PipeView};
    use physics::Observer;
    use planner::flappy_sim::FlappySim;
    // A state from a PB-CNN game that crashed (dqn rules, 10,000-pipe row, game 14): the bird
    // rising at 2 px a frame, a gap with top 100 ahead and, 36 frames behind it, one with top
    // 170. Only courses that climb to the high gap's top and fall ~30 frames survive.
    let mut env = flappy::Env::new(Preset::Dqn.rules(), Limits::default());
    let (mut obs, _) = env.reset(5);
    let mut observer = Observer::new();
    observer.new_game(&obs);
    for _ in 0..150 {
        let a = flappy::agents::hover(&obs);
        obs = env.step(a).obs;
        observer.observe(a.index(), &obs);
    }
    let at = |y: f64, dx: f64| {
        let pipe = |x: f64, top: f64| PipeView {
            x: x + dx,
            width: 52.0,
            gap_top: top,
            gap_bottom: top + 100.0,
        };
        Observation::new(
            BirdBox { y, ..obs.bird },
            &[pipe(142.0, 100.0), pipe(286.0, 170.0)],
            obs.ground_y,
            obs.screen_width,
            obs.screen_height,
        )
    };
    // The model keeps what it fitted across games; two frames give the bird's velocity.
    observer.new_game(&at(115.0, 4.0));
    observer.observe(0, &at(113.0, 0.0));
    assert_eq!(observer.velocity(), -2.0);
    let survivors = |viability| {
        let opts = Options {
            viability,
            ..Options::improved()
        };
        let sim = FlappySim::new(&observer, &at(113.0, 0.0), &opts);
        (0..32)
            .filter(|&seed| {
                let mut rng = sample_rng(13, seed);
                let mut state = sim.start(&mut rng);
                (1..=opts.horizon_cap).all(|t| {
                    let a = sim.pilot(&state, t).expect("a pilot");
                    sim.step(&mut state, t, a, &mut rng) >= 0.0
                })
            })
            .count()
    };
    // The rule alone, at every aim, flaps last at the high gap's bottom and meets the low
    // pipe's top; overruled where the pass sees no course, it dives in time.
    assert_eq!(survivors(Viability::Off), 0);
    assert_eq!(survivors(Viability::On), 32);
    // The default turns it on here: the fit of the dqn rules has measured no noise.
    assert_eq!(survivors(Viability::Auto), 32);
}

#[test]
fn a_decision_shows_what_each_first_action_was_weighed_by() {
    let toy = Toy {
        k: 2,
        dies_if_first: Some(0),
        all_die: false,
    };
    let d = decide(
        &toy,
        &[1.0, 1.0],
        Budget::Samples(50),
        &Options::improved(),
        4,
        &[],
    );
    assert_eq!(d.best_by_first.len(), 2);
    for (a, plan) in d.best_by_first.iter().enumerate() {
        assert_eq!(usize::from(plan[0]), a, "{:?}", d.best_by_first);
    }
    // Action 0 first dies at once: no step survived, none clear, no margin ever entered.
    assert_eq!(d.best_by_first[0], vec![0]);
    assert_eq!(d.value_by_first[0], 0.5);
    // The other survives its whole horizon clear of every margin: 2h + 1/2, and is chosen.
    let h = d.best_by_first[1].len() as f64;
    assert_eq!(d.value_by_first[1], 2.0 * h + 0.5);
    assert_eq!(d.action, 1);
}

/// Both first actions have plans clear of every margin; after action 1 every step is clear
/// with a contact of 5, after action 0 of 2, but more plans survive after action 0 (after
/// action 1, a flap at step 2 or 3 crashes).
struct Roomy;

impl Simulator for Roomy {
    type State = usize;
    fn num_actions(&self) -> usize {
        2
    }
    fn start(&self, _rng: &mut FastRng) -> usize {
        0
    }
    fn step(&self, first: &mut usize, t: usize, a: usize, _rng: &mut FastRng) -> Contact {
        if t == 1 {
            *first = a;
        }
        match *first {
            1 if (2..=3).contains(&t) && a == 1 => -1.0,
            1 => 5.0,
            _ => 2.0,
        }
    }
}

#[test]
fn preferring_room_picks_the_first_action_whose_best_plan_keeps_more_room() {
    let decide_with = |prefer_room| {
        let opts = Options {
            prefer_room,
            ..Options::improved()
        };
        decide(&Roomy, &[1.0, 1.0], Budget::Samples(200), &opts, 7, &[])
    };
    let tied = decide_with(false);
    assert!(tied.survivors_by_first[0] > tied.survivors_by_first[1]);
    // Without it every clear plan of a length ties, and the survival rate decides.
    assert_eq!(tied.value_by_first[0], tied.value_by_first[1]);
    assert_eq!(tied.action, 0);
    let roomy = decide_with(true);
    // A clear contact c adds ½ + 0.49 · (1 − 1/c) to the score 2h.
    let h = roomy.best_by_first[1].len() as f64;
    assert!((roomy.value_by_first[1] - (2.0 * h + 0.5 + 0.49 * 0.8)).abs() < 1e-9);
    assert!((roomy.value_by_first[0] - (2.0 * h + 0.5 + 0.49 * 0.5)).abs() < 1e-9);
    assert_eq!(roomy.action, 1);
    // Room changes how plans rank, not how they fare.
    assert_eq!(roomy.survivors_by_first[0], roomy.trials_by_first[0]);
}

/// An observer that fitted a noisy flap (σ = 0.3) from hovering play, and its last frame.
fn noisy_observer() -> (physics::Observer, flappy::Observation) {
    let rules = Rules {
        flap_noise_std: 0.3,
        ..Preset::Dqn.rules()
    };
    let mut env = flappy::Env::new(rules, Limits::default());
    let (mut obs, _) = env.reset(3);
    let mut observer = physics::Observer::new();
    observer.new_game(&obs);
    for _ in 0..150 {
        let a = flappy::agents::hover(&obs);
        obs = env.step(a).obs;
        observer.observe(a.index(), &obs);
    }
    (observer, obs)
}

/// `obs` with the bird resting at `y` (two frames there) and only `pipes` on screen.
fn resting_at(
    observer: &mut physics::Observer,
    obs: &flappy::Observation,
    y: f64,
    pipes: &[flappy::PipeView],
) -> flappy::Observation {
    let at = flappy::Observation::new(
        flappy::BirdBox { y, ..obs.bird },
        pipes,
        obs.ground_y,
        obs.screen_width,
        obs.screen_height,
    );
    observer.new_game(&at);
    observer.observe(0, &at);
    assert_eq!(observer.velocity(), 0.0);
    at
}

/// The contacts of `steps` idle frames from `obs` under `opts`.
fn idle_contacts(
    observer: &physics::Observer,
    obs: &flappy::Observation,
    opts: &Options,
    steps: usize,
) -> Vec<Contact> {
    let sim = planner::flappy_sim::FlappySim::new(observer, obs, opts);
    assert!(sim.margin(1) > 0.0, "a noisy fit has margins");
    let mut rng = sample_rng(1, 1);
    let mut state = sim.start(&mut rng);
    (1..=steps)
        .map(|t| sim.step(&mut state, t, 0, &mut rng))
        .collect()
}

#[test]
fn a_clear_step_reports_the_px_it_spares_beyond_the_margin() {
    let (mut observer, obs) = noisy_observer();
    // The bird at rest 80 px above the ground, no pipe in sight: the ground is the nearest
    // obstacle, below, where the margin is one frame's spread.
    let y0 = obs.ground_y - obs.bird.h - 80.0;
    let at = resting_at(&mut observer, &obs, y0, &[]);
    let roomy = Options {
        prefer_room: true,
        ..Options::improved()
    };
    let contacts = idle_contacts(&observer, &at, &roomy, 6);
    assert!(contacts[0] > 1.0 && contacts[0] < 80.0, "{contacts:?}");
    let model = observer.model();
    let (mut v, mut since) = (0.0, observer.frames_since_flap());
    for t in 1..6 {
        v = model.next_velocity(v, since, 0);
        since = since.map(|s| s + 1);
        // Each idle frame the bird falls by its (mean) velocity: that much less to spare.
        let fell = model.next_velocity(v, since, 0);
        assert!(fell > 0.0);
        let spared = contacts[t - 1] - contacts[t];
        assert!(
            (spared - fell).abs() < 1e-9,
            "step {t}: {contacts:?}, fell {fell}"
        );
    }
    // Without the option a clear step is just clear.
    let plain = idle_contacts(&observer, &at, &Options::improved(), 6);
    assert!(plain.iter().all(|c| *c == planner::CLEAR), "{plain:?}");
}

/// The default, but with every course's margin counting the flap's spread from now: these
/// worlds' only noise is the flap's, so under the default a course that idles from now has no
/// margin at all, and the options below act on the margins of idle steps.
fn margins_from_now() -> Options {
    Options {
        margin_from_first_flap: false,
        ..Options::improved()
    }
}

#[test]
fn a_soft_cap_ranks_the_steps_between_the_capped_and_the_uncapped_margin() {
    let (mut observer, obs) = noisy_observer();
    let with = |soft_cap, prefer_room| Options {
        soft_cap,
        prefer_room,
        ..margins_from_now()
    };
    // Where a resting bird will be after each of 20 idle frames, from the room it keeps
    // above the ground with nothing else in sight.
    // (A probe: the rest itself is a frame the fit learns from, so the test's observer sees
    // it once, as the probe does.)
    let y0 = 100.0;
    let mut probe = observer.clone();
    let open = resting_at(&mut probe, &obs, y0, &[]);
    let sim = planner::flappy_sim::FlappySim::new(&probe, &open, &with(false, true));
    let ground_hi = obs.ground_y - 1.0 - obs.bird.h - 1e-6;
    let contacts = idle_contacts(&probe, &open, &with(false, true), 20);
    let y20 = ground_hi - sim.margin(1) - (contacts[19] - 1.0);
    // After 20 frames of falling the uncapped margin above is past the cap (a quarter of
    // the 76 px of room). A pipe reaching the bird on frame 20 with its upper edge 22 px
    // above it: beyond the cap's 19 px, short of the uncapped margin.
    let speed = observer.model().pipe_speed.mean;
    let pipe = flappy::PipeView {
        x: obs.bird.x + obs.bird.w - 1.0 + 20.0 * speed,
        width: 52.0,
        gap_top: y20 - 22.0,
        gap_bottom: y20 + 78.0,
    };
    let at = resting_at(&mut observer, &obs, y0, &[pipe]);
    let sim = planner::flappy_sim::FlappySim::new(&observer, &at, &with(true, false));
    assert!((sim.margin(20) - 19.0).abs() < 1e-9, "{}", sim.margin(20));
    let soft = idle_contacts(&observer, &at, &with(true, false), 20);
    // Until the pipe arrives nothing is above, and every step is just clear.
    assert!(soft[..19].iter().all(|c| *c == planner::CLEAR), "{soft:?}");
    // Then 1 + the px beyond the cap.
    assert!((soft[19] - 4.0).abs() < 1e-6, "{soft:?}");
    // Near the upper edge that is all the room beyond the margins there is.
    assert_eq!(
        soft[19],
        idle_contacts(&observer, &at, &with(false, true), 20)[19]
    );
    // A hard cap calls the step clear, no more.
    let hard = idle_contacts(&observer, &at, &with(false, false), 20);
    assert!(hard.iter().all(|c| *c == planner::CLEAR), "{hard:?}");
}

#[test]
fn a_checked_correction_widens_the_margin_below_where_a_flap_would_not_save_the_bird() {
    let (mut observer, obs) = noisy_observer();
    let checked = Options {
        checked_correction: true,
        ..margins_from_now()
    };
    // Where a resting bird is after each of 5 idle frames (a probe: the rest is a frame the
    // fit learns from, so the test's observer sees it once, as the probe does).
    let y0 = 150.0;
    let mut probe = observer.clone();
    resting_at(&mut probe, &obs, y0, &[]);
    let model = probe.model();
    let (mut y, mut v, mut since) = (y0, 0.0, probe.frames_since_flap());
    for _ in 0..5 {
        v = model.next_velocity(v, since, 0);
        since = since.map(|s| s + 1);
        y += v;
    }
    // A pipe around the bird now whose lower edge passes 5 px under it on frame 5: more than
    // one frame's spread, less than five frames'.
    let (bird, speed) = (obs.bird, observer.model().pipe_speed.mean);
    let high = flappy::PipeView {
        x: bird.x - 10.0,
        width: 52.0,
        gap_top: y + bird.h + 5.0 - 100.0,
        gap_bottom: y + bird.h + 5.0,
    };
    // Then, just after it, a low gap whose top is under the bird: after a flap on frame 5
    // the bird is still rising when it arrives, so that flap saves nothing.
    let low = flappy::PipeView {
        x: bird.x + bird.w + 11.0 * speed,
        width: 52.0,
        gap_top: y + 5.0,
        gap_bottom: y + 105.0,
    };
    let at = resting_at(&mut observer, &obs, y0, &[high]);
    let sim = planner::flappy_sim::FlappySim::new(&observer, &at, &checked);
    assert!(
        sim.margin(1) < 5.0 && 5.0 < sim.margin(5),
        "{} {}",
        sim.margin(1),
        sim.margin(5)
    );
    // With the high pipe alone a flap on frame 5 leaves a way on: the margin below stays
    // one frame's spread, and frame 5 is clear either way.
    let alone = idle_contacts(&observer, &at, &checked, 5);
    assert_eq!(alone, idle_contacts(&observer, &at, &margins_from_now(), 5));
    assert_eq!(alone[4], planner::CLEAR, "{alone:?}");
    // With the low gap behind it, that flap is no correction: frame 5 is inside the margin.
    let at = resting_at(&mut observer, &obs, y0, &[high, low]);
    let plain = idle_contacts(&observer, &at, &margins_from_now(), 5);
    assert_eq!(plain[4], planner::CLEAR, "{plain:?}");
    let guarded = idle_contacts(&observer, &at, &checked, 5);
    let spread5 = planner::flappy_sim::FlappySim::new(&observer, &at, &checked).margin(5);
    assert!(
        (guarded[4] - 5.0 / spread5).abs() < 1e-6,
        "{guarded:?}, margin {spread5}"
    );
}

/// Every plan survives, except that in the noisy version (`noisy`) a plan that begins with
/// action 0 crashes on its first step for half of the noise draws.
struct Fragile {
    noisy: bool,
}

impl Simulator for Fragile {
    type State = ();
    fn num_actions(&self) -> usize {
        2
    }
    fn start(&self, _rng: &mut FastRng) {}
    fn step(&self, _s: &mut (), t: usize, action: usize, rng: &mut FastRng) -> Contact {
        contact(self.noisy && t == 1 && action == 0 && planner::sampling::uniform(rng) < 0.5)
    }
}

#[test]
fn the_noise_check_prefers_the_first_action_whose_plans_the_noise_spares() {
    let (mean, noisy) = (Fragile { noisy: false }, Fragile { noisy: true });
    let opts = |noise_draws| Options {
        noise_draws,
        ..Options::improved()
    };
    let budget = Budget::Samples(64);
    // At mean impulses both first actions' plans all survive: the tie goes to action 0.
    let plain = planner::decide_checked(&mean, Some(&noisy), &[1.0; 2], budget, &opts(0), 7, &[]);
    assert_eq!(plain.action, 0);
    assert!(plain.noisy_by_first.is_empty());
    assert_eq!(plain.value_by_first[0], plain.value_by_first[1]);
    // Flown again in the noise, action 0's plans survive about half the draws, action 1's all.
    let checked =
        planner::decide_checked(&mean, Some(&noisy), &[1.0; 2], budget, &opts(32), 7, &[]);
    assert_eq!(checked.action, 1, "{:?}", checked.noisy_by_first);
    assert_eq!(checked.noisy_by_first[1], 32);
    assert!(
        (8..=24).contains(&checked.noisy_by_first[0]),
        "{:?}",
        checked.noisy_by_first
    );
    // The check changes the choice only: the search drew and tallied the same plans.
    assert_eq!(
        (
            checked.samples,
            checked.survivors,
            &checked.survivors_by_first
        ),
        (plain.samples, plain.survivors, &plain.survivors_by_first)
    );
    // Without a noisy world to fly in there is nothing to check.
    let unchecked = planner::decide_checked(&mean, None, &[1.0; 2], budget, &opts(32), 7, &[]);
    assert_eq!(strip_time(unchecked), strip_time(plain.clone()));
    // Seeded: the same decision again.
    let again = planner::decide_checked(&mean, Some(&noisy), &[1.0; 2], budget, &opts(32), 7, &[]);
    assert_eq!(strip_time(again), strip_time(checked));
}

/// Every decision of a PB-Uniform game under `opts` (N = 64) on `rules`, seed 7, to 5 pipes.
fn decisions_of(rules: &Rules, opts: Options) -> Vec<Decision> {
    use std::sync::{Arc, Mutex};
    let log = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&log);
    let mut pb = PbAgent::new(
        "pb-uniform",
        Box::new(UniformPrior { alpha0: 1.0 }),
        opts,
        Budget::Samples(64),
    )
    .with_sink(Box::new(move |d: &Decision, _| {
        sink.lock().unwrap().push(d.clone())
    }));
    let limits = Limits {
        max_score: Some(5),
        max_frames: Some(700),
    };
    play_game(&mut pb, rules, limits, 7, |_, _, _| {});
    log.lock().unwrap().clone()
}

/// The decisions of a noisy game that carry the survival pass's chances, checking that once
/// the fit has measured the noise (all but the first frames) every decision is judged.
fn judged_by_the_pass(decisions: &[Decision]) -> Vec<&Decision> {
    let judged: Vec<&Decision> = decisions.iter().filter(|d| !d.chances.is_empty()).collect();
    assert!(
        judged.len() * 10 > decisions.len() * 8,
        "{} of {}",
        judged.len(),
        decisions.len()
    );
    judged
}

#[test]
fn the_survival_pass_judges_noisy_decisions_and_leaves_exact_worlds_alone() {
    let with = Options {
        survival_grid: true,
        ..Options::improved()
    };
    let noisy = Rules {
        gravity_noise_std: 0.1,
        ..Preset::Dqn.rules()
    };
    let judged = decisions_of(&noisy, with);
    let with_chances = judged_by_the_pass(&judged);
    for d in &with_chances {
        assert!(
            d.chances.iter().all(|c| (-1e-6..=1.0 + 1e-6).contains(c)),
            "{:?}",
            d.chances
        );
        // The action taken is never clearly less likely to survive than the other.
        let margin = with.survival_margin.max(planner::survival::CHANCE_TIE);
        assert!(d.chances[d.action] + margin >= d.chances[1 - d.action]);
        // What the next decision carries begins with what was done.
        assert!(
            d.kept.iter().all(|p| usize::from(p[0]) == d.action),
            "{d:?}"
        );
    }
    // The same seed plays the same game.
    let again = decisions_of(&noisy, with);
    let actions = |ds: &[Decision]| ds.iter().map(|d| d.action).collect::<Vec<_>>();
    assert_eq!(actions(&judged), actions(&again));
    // A fit without noise has nothing to judge: the game is the default's, frame for frame.
    let exact = Preset::Dqn.rules();
    let without = Options {
        survival_grid: false,
        ..Options::improved()
    };
    let plain = decisions_of(&exact, without);
    let passed = decisions_of(&exact, with);
    assert_eq!(actions(&plain), actions(&passed));
    assert!(passed.iter().all(|d| d.chances.is_empty() && !d.overruled));
}

#[test]
fn with_no_survival_margin_rounding_is_a_tie_and_only_a_real_edge_overrules() {
    // Far from pipes both first actions' chances are 1, but the pass's f32 sums leave them a
    // few steps of 6e-8 apart; with a margin of 0 that rounding must not decide.
    let noisy = Rules {
        gravity_noise_std: 0.1,
        ..Preset::Dqn.rules()
    };
    let eager = Options {
        survival_margin: 0.0,
        ..Options::improved()
    };
    let decisions = decisions_of(&noisy, eager);
    let judged = judged_by_the_pass(&decisions);
    let near_ties = judged
        .iter()
        .filter(|d| (d.chances[0] - d.chances[1]).abs() < planner::survival::CHANCE_TIE)
        .count();
    assert!(near_ties > 0, "no tied chances to test on");
    for d in &judged {
        let edge = d.chances[d.action] - d.chances[1 - d.action];
        if d.overruled {
            assert!(edge > planner::survival::CHANCE_TIE, "{:?}", d.chances);
        } else {
            // Not overruled: the sampled choice was not beaten by more than a tie.
            assert!(edge >= -planner::survival::CHANCE_TIE, "{:?}", d.chances);
        }
    }
}

#[test]
fn a_new_pipe_calls_for_a_new_survival_pass_even_where_it_shows_where_the_last_one_did() {
    // On the dqn rules pipes are 144 px apart and move 4 px a frame, so every new pipe first
    // shows at the x its predecessor first showed at, 36 frames earlier. A pass must still be
    // run for it: until then the pass knows only an imagined pipe where the real one is.
    use std::sync::{Arc, Mutex};
    let noisy = Rules {
        gravity_noise_std: 0.1,
        ..Preset::Dqn.rules()
    };
    let log = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&log);
    let mut pb = PbAgent::new(
        "pb-uniform",
        Box::new(UniformPrior { alpha0: 1.0 }),
        Options::improved(),
        Budget::Samples(64),
    )
    .with_sink(Box::new(move |d: &Decision, _| {
        sink.lock().unwrap().push(d.pass_age)
    }));
    let newest = |pipes: &[flappy::PipeView]| pipes.last().map_or(f64::NEG_INFINITY, |p| p.x);
    let mut env = flappy::Env::new(noisy.clone(), Limits::default());
    let (first, _) = env.reset(7);
    // The newest pipe's x in the observation each decision saw.
    let mut seen = vec![newest(first.pipes())];
    let limits = Limits {
        max_score: Some(6),
        max_frames: Some(800),
    };
    play_game(&mut pb, &noisy, limits, 7, |env, _, _| {
        seen.push(newest(env.observation().pipes()))
    });
    let ages = log.lock().unwrap().clone();
    let mut new_pipes = 0;
    let mut since_new = usize::MAX;
    for (i, age) in ages.iter().enumerate().skip(1) {
        let appeared = seen[i] > seen[i - 1];
        since_new = if appeared {
            0
        } else {
            since_new.saturating_add(1)
        };
        let Some(age) = *age else { continue };
        if appeared {
            new_pipes += 1;
            assert_eq!(
                age, 0,
                "decision {i}: a new pipe is judged by a pass {age} frames old"
            );
        }
        assert!(
            age <= since_new,
            "decision {i}: pass {age} frames old, new pipe {since_new} ago"
        );
        assert!(age < planner::survival::REPASS_FRAMES);
    }
    assert!(new_pipes >= 4, "{new_pipes} new pipes judged");
}

#[test]
fn with_the_expected_gap_and_no_margin_the_action_taken_is_the_likelier_one_up_to_rounding() {
    let strict = Options {
        expect_unseen_gap: true,
        survival_margin: 0.0,
        ..Options::improved()
    };
    let noisy = Rules {
        gravity_noise_std: 0.1,
        flap_noise_std: 0.3,
        ..Preset::Dqn.rules()
    };
    let judged = decisions_of(&noisy, strict);
    let with_chances = judged_by_the_pass(&judged);
    for d in &with_chances {
        assert!(
            d.chances[d.action] + planner::survival::CHANCE_TIE >= d.chances[1 - d.action],
            "{:?}",
            d.chances
        );
    }
    // Seeded: the same game again.
    let actions = |ds: &[Decision]| ds.iter().map(|d| d.action).collect::<Vec<_>>();
    assert_eq!(actions(&judged), actions(&decisions_of(&noisy, strict)));
    // A fit without noise runs no pass: the default's game, frame for frame.
    let exact = Preset::Dqn.rules();
    assert_eq!(
        actions(&decisions_of(&exact, Options::improved())),
        actions(&decisions_of(&exact, strict))
    );
}

#[test]
fn the_exact_first_move_keeps_chances_in_range_and_the_likelier_action_and_changes_verdicts() {
    let by_nodes = Options {
        expect_unseen_gap: true,
        survival_margin: 0.0,
        exact_first_move: false,
        ..Options::improved()
    };
    let exact = Options {
        exact_first_move: true,
        ..by_nodes
    };
    let noisy = Rules {
        gravity_noise_std: 0.1,
        flap_noise_std: 0.3,
        ..Preset::Dqn.rules()
    };
    let judged = decisions_of(&noisy, exact);
    for d in judged_by_the_pass(&judged) {
        assert!(
            d.chances.iter().all(|c| (0.0..=1.0 + 1e-6).contains(c)),
            "{:?}",
            d.chances
        );
        assert!(
            d.chances[d.action] + planner::survival::CHANCE_TIE >= d.chances[1 - d.action],
            "{:?}",
            d.chances
        );
    }
    // The same frames judged by the nodes: some verdict differs before the two games part
    // (the option is in use), and the game is seeded.
    let nodes_judged = decisions_of(&noisy, by_nodes);
    let differs = judged
        .iter()
        .zip(&nodes_judged)
        .take_while(|(a, b)| a.action == b.action)
        .any(|(a, b)| a.chances != b.chances);
    assert!(differs, "no verdict changed");
    let actions = |ds: &[Decision]| ds.iter().map(|d| d.action).collect::<Vec<_>>();
    assert_eq!(actions(&judged), actions(&decisions_of(&noisy, exact)));
}
