//! The rules frame by frame: physics laws, pipes, score, collisions, determinism.

use flappy::agents::{Agent, Idle};
use flappy::arena::{play_game, play_games};
use flappy::{Action, Ceiling, Crash, Env, Limits, Observation, Pipe, Preset, Rules, Scenario};

fn dqn() -> Env {
    Env::new(Preset::Dqn.rules(), Limits::default())
}

use flappy::agents::hover;

#[test]
fn flap_sets_velocity_and_skips_gravity() {
    let mut env = dqn();
    let (obs, _) = env.reset(1);
    assert_eq!(obs.bird.y, 244.0);
    let s = env.step(Action::Flap);
    assert_eq!(env.bird_velocity(), -9.0);
    assert_eq!(s.obs.bird.y, 235.0);
    let s = env.step(Action::Idle);
    assert_eq!(env.bird_velocity(), -8.0);
    assert_eq!(s.obs.bird.y, 227.0);
    // A second flap sets, not adds: the velocity is −9 again, not −17.
    let s = env.step(Action::Flap);
    assert_eq!(env.bird_velocity(), -9.0);
    assert_eq!(s.obs.bird.y, 218.0);
}

#[test]
fn gravity_adds_one_per_frame_up_to_ten() {
    let mut env = dqn();
    env.reset(2);
    let mut y = 244.0;
    for expected_v in [
        1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 10.0, 10.0,
    ] {
        let s = env.step(Action::Idle);
        y += expected_v;
        assert_eq!(env.bird_velocity(), expected_v);
        assert_eq!(s.obs.bird.y, y);
    }
}

#[test]
fn ground_clamps_the_last_move_and_kills() {
    let mut env = dqn();
    let scenario = Scenario {
        bird_y: 375.0,
        bird_velocity: 9.0,
        pipes: vec![],
    };
    env.reset_to(&scenario, 0);
    let s = env.step(Action::Idle);
    // y += min(10, 404.48 − 375 − 24 = 5.48)
    assert!((s.obs.bird.y - 380.48).abs() < 1e-9);
    assert!(s.terminated);
    assert_eq!(s.info.crash, Some(Crash::Ground));
    assert_eq!(s.reward, -1.0);
}

#[test]
fn ground_edge_one_pixel_above_and_at() {
    for (y, dies) in [(379.47, false), (379.48, true)] {
        let mut env = dqn();
        // velocity −1 plus gravity 1 leaves the bird in place
        env.reset_to(
            &Scenario {
                bird_y: y,
                bird_velocity: -1.0,
                pipes: vec![],
            },
            0,
        );
        let s = env.step(Action::Idle);
        assert_eq!(s.obs.bird.y, y);
        assert_eq!(s.terminated, dies, "bird bottom at {}", y + 24.0);
    }
}

#[test]
fn ceiling_clamp_only_in_dqn() {
    let scenario = Scenario {
        bird_y: 3.0,
        bird_velocity: 0.0,
        pipes: vec![],
    };
    let mut env = dqn();
    env.reset_to(&scenario, 0);
    assert_eq!(env.step(Action::Flap).obs.bird.y, 0.0);
    let mut env = Env::new(Preset::FlappyClassic.rules(), Limits::default());
    env.reset_to(&scenario, 0);
    assert_eq!(env.step(Action::Flap).obs.bird.y, -6.0);
}

#[test]
fn a_killing_ceiling_ends_the_game_when_the_bird_leaves_the_screen() {
    let rules = Rules {
        ceiling: Ceiling::Kills,
        ..Preset::Dqn.rules()
    };
    let mut env = Env::new(rules, Limits::default());
    env.reset_to(
        &Scenario {
            bird_y: 9.0,
            bird_velocity: 0.0,
            pipes: vec![],
        },
        0,
    );
    let s = env.step(Action::Flap);
    assert_eq!(s.obs.bird.y, 0.0, "y = 0 is still on screen");
    assert!(!s.terminated);
    let s = env.step(Action::Flap);
    assert!(s.terminated);
    assert_eq!(s.info.crash, Some(Crash::Ceiling));
}

#[test]
fn a_path_flap_moves_by_its_path_then_falls_from_rest() {
    let rules = Preset::PathFlap.rules();
    let path = rules.flap_path.clone();
    let mut env = Env::new(rules, Limits::default());
    env.reset_to(
        &Scenario {
            bird_y: 200.0,
            // A path ignores the velocity the bird had.
            bird_velocity: 7.0,
            pipes: vec![],
        },
        0,
    );
    let mut y = 200.0;
    for (j, mv) in path.iter().enumerate() {
        let a = if j == 0 { Action::Flap } else { Action::Idle };
        let s = env.step(a);
        y += mv;
        assert_eq!(s.obs.bird.y, y, "move {j} of the path");
    }
    for fall in [1.0, 2.0, 3.0] {
        y += fall;
        assert_eq!(env.step(Action::Idle).obs.bird.y, y, "gravity from rest");
    }
    // A flap during a path starts it again.
    env.step(Action::Flap);
    env.step(Action::Idle);
    y += path[0] + path[1];
    assert_eq!(env.step(Action::Flap).obs.bird.y, y + path[0]);
}

#[test]
fn an_adding_flap_adds_to_the_velocity() {
    let mut env = Env::new(Preset::Thrust.rules(), Limits::default());
    env.reset_to(
        &Scenario {
            bird_y: 200.0,
            bird_velocity: 5.0,
            pipes: vec![],
        },
        0,
    );
    assert_eq!(env.step(Action::Flap).obs.bird.y, 198.0, "5 − 7 = −2");
    assert_eq!(env.step(Action::Flap).obs.bird.y, 189.0, "−2 − 7 = −9");
    assert_eq!(env.step(Action::Idle).obs.bird.y, 181.0, "then gravity");
}

#[test]
fn slow_wide_shows_one_pipe_at_a_time_and_keeps_its_spacing() {
    let rules = Preset::SlowWide.rules();
    let mut env = Env::new(rules.clone(), Limits::default());
    let (mut obs, _) = env.reset(4);
    let mut firsts = Vec::new();
    for _ in 0..3000 {
        assert!(obs.pipes().len() <= 1, "{:?}", obs.pipes());
        let before = env.pipes().iter().map(|p| p.x).fold(f64::MIN, f64::max);
        obs = env.step(hover(&obs)).obs;
        let after = env.pipes().iter().map(|p| p.x).fold(f64::MIN, f64::max);
        if after > before {
            firsts.push(after);
        }
        if env.is_over() {
            break;
        }
    }
    assert!(!env.is_over(), "the hover controller crashed");
    assert!(firsts.len() >= 6, "{firsts:?}");
    let xs: Vec<f64> = env.pipes().iter().map(|p| p.x).collect();
    assert!(
        (xs[1] - xs[0] - rules.pipe_spacing).abs() <= rules.pipe_speed,
        "{xs:?}"
    );
}

#[test]
fn flap_is_ignored_above_minus_48() {
    let mut env = Env::new(Preset::FlappyClassic.rules(), Limits::default());
    env.reset_to(
        &Scenario {
            bird_y: -48.0,
            bird_velocity: -3.0,
            pipes: vec![],
        },
        0,
    );
    env.step(Action::Flap);
    assert_eq!(env.bird_velocity(), -2.0, "flap at y = −48 must not act");
}

#[test]
fn classic_starts_with_upward_velocity() {
    let mut env = Env::new(Preset::FlappyClassic.rules(), Limits::default());
    let (obs, _) = env.reset(3);
    assert_eq!(
        obs.pipes().len(),
        0,
        "classic pipes start off screen at 488/632"
    );
    assert_eq!(env.pipes()[0].x, 488.0);
    assert_eq!(env.step(Action::Idle).obs.bird.y, 236.0);
}

/// x positions at which every pipe was first seen, with the control keeping the bird alive.
fn spawn_positions(rules: Rules, frames: usize) -> (Vec<f64>, Vec<f64>) {
    let mut env = Env::new(rules, Limits::default());
    let (mut obs, _) = env.reset(11);
    let mut seen: Vec<(f64, f64)> = Vec::new(); // (x at first sight, frame)
    let mut newest_x = env.pipes().last().unwrap().x;
    let mut spacings = Vec::new();
    for t in 0..frames {
        let s = env.step(hover(&obs));
        assert!(!s.terminated, "controller crashed at frame {t}");
        let pipes = env.pipes();
        let new = pipes.last().unwrap();
        if new.x > newest_x {
            seen.push((new.x, t as f64));
            spacings.push(new.x - pipes[pipes.len() - 2].x);
        }
        newest_x = new.x;
        obs = s.obs;
    }
    (seen.iter().map(|s| s.0).collect(), spacings)
}

#[test]
fn dqn_pipes_spawn_at_298_and_alternate_spacing() {
    let (xs, spacings) = spawn_positions(Preset::Dqn.rules(), 600);
    assert!(xs.len() >= 10, "only {} pipes spawned", xs.len());
    assert!(xs.iter().all(|&x| x == 298.0), "spawned at {xs:?}");
    // The replica's rule gives 150 once, then 144 and 152 alternately.
    assert_eq!(spacings[0], 150.0);
    for s in &spacings[1..] {
        assert!(*s == 144.0 || *s == 152.0, "spacing {s}");
    }
}

#[test]
fn first_pipe_spawns_when_it_reaches_four() {
    let mut env = dqn();
    let (mut obs, _) = env.reset(5);
    assert_eq!(
        env.pipes().iter().map(|p| p.x).collect::<Vec<_>>(),
        vec![288.0, 432.0]
    );
    for _ in 0..70 {
        obs = env.step(hover(&obs)).obs;
    }
    assert_eq!(env.pipes().len(), 2);
    assert_eq!(env.pipes()[0].x, 8.0);
    obs = env.step(hover(&obs)).obs;
    assert_eq!(env.pipes()[0].x, 4.0);
    assert_eq!(env.pipes().len(), 3);
    assert_eq!(env.pipes()[2].x, 298.0);
    // Removed once x < −52: 4 → −56 takes 15 more frames.
    for _ in 0..14 {
        obs = env.step(hover(&obs)).obs;
    }
    assert_eq!(env.pipes()[0].x, -52.0);
    env.step(hover(&obs));
    assert_eq!(env.pipes().len(), 2);
    assert_eq!(env.pipes()[0].x, 88.0);
}

#[test]
fn gymnasium_recycles_three_pipes() {
    let rules = Preset::Gymnasium.rules();
    let mut env = Env::new(rules, Limits::default());
    let (mut obs, _) = env.reset(4);
    assert_eq!(
        env.pipes().iter().map(|p| p.x).collect::<Vec<_>>(),
        vec![288.0, 432.0, 576.0]
    );
    let mut recycled = false;
    for _ in 0..400 {
        obs = env.step(hover(&obs)).obs;
        assert_eq!(env.pipes().len(), 3);
        recycled |= env.pipes()[2].x == 397.6 - 0.0 && env.info().frames == 86;
    }
    assert!(recycled, "the first pipe is recycled to 397.6 at frame 86");
}

#[test]
fn score_counts_each_pipe_exactly_once_for_several_speeds() {
    for speed in [3.0, 4.0, 5.0] {
        // A narrower gap range keeps the simple controller alive at the faster speeds.
        let rules = Rules {
            pipe_speed: speed,
            gap_top_min: 120.0,
            gap_top_max: 150.0,
            ..Preset::Dqn.rules()
        };
        rules.validate().unwrap();
        let mut env = Env::new(rules.clone(), Limits::default());
        let (mut obs, _) = env.reset(9);
        let bird_mid = rules.bird_x + rules.bird_width / 2.0;
        let mut passed = 0;
        let mut pipe_rewards = 0;
        for _ in 0..900 {
            let before: Vec<f64> = env
                .pipes()
                .iter()
                .map(|p| p.x + rules.pipe_width / 2.0)
                .collect();
            let s = env.step(hover(&obs));
            assert!(
                !s.terminated,
                "controller crashed at speed {speed}: {:?} {:?}",
                s.obs.bird,
                s.obs.pipes()
            );
            // a pipe's middle crossed the bird's middle during this step
            passed += before
                .iter()
                .filter(|&&m| m <= bird_mid && m > bird_mid - speed)
                .count();
            pipe_rewards += usize::from(s.reward == 1.0);
            assert_eq!(s.info.score as usize, passed, "speed {speed}");
            obs = s.obs;
        }
        assert!(passed >= 5);
        assert_eq!(pipe_rewards, passed);
    }
}

/// One step from a scripted state where the bird hovers at `bird_y` and a single pipe will be at
/// `pipe_x_after` after the step.
fn crashes(bird_y: f64, pipe_x_after: f64, gap_top: f64) -> bool {
    let mut env = dqn();
    env.reset_to(
        &Scenario {
            bird_y,
            bird_velocity: -1.0,
            pipes: vec![Pipe {
                x: pipe_x_after + 4.0,
                gap_top,
            }],
        },
        0,
    );
    let s = env.step(Action::Idle);
    assert_eq!(s.obs.bird.y, bird_y);
    s.terminated
}

#[test]
fn pipe_collision_edges() {
    // bird spans x 57..91, pipe 52 wide; gap 200..300, bird 24 tall.
    let inside = 70.0;
    // left edge of the pipe: touching (x = 91) is not a hit, one pixel in is.
    assert!(!crashes(150.0, 91.0, 200.0));
    assert!(crashes(150.0, 90.0, 200.0));
    // right edge: pipe ends at x + 52; 57 touches, 58 overlaps.
    assert!(!crashes(150.0, 5.0, 200.0));
    assert!(crashes(150.0, 6.0, 200.0));
    // gap top: bird top at 200 is clear, at 199 it hits the upper pipe.
    assert!(!crashes(200.0, inside, 200.0));
    assert!(crashes(199.0, inside, 200.0));
    // gap bottom: bird bottom at 300 is clear, at 301 it hits the lower pipe.
    assert!(!crashes(276.0, inside, 200.0));
    assert!(crashes(277.0, inside, 200.0));
}

#[test]
fn same_seed_same_game_other_seed_other_pipes() {
    let run = |seed: u64| {
        let mut env = dqn();
        let (mut obs, _) = env.reset(seed);
        let mut trace = vec![];
        for _ in 0..500 {
            let s = env.step(hover(&obs));
            trace.push((s.obs.bird.y, s.obs.pipes().to_vec(), s.reward));
            obs = s.obs;
            if s.terminated {
                break;
            }
        }
        (
            trace,
            env.pipes().iter().map(|p| p.gap_top).collect::<Vec<_>>(),
        )
    };
    assert_eq!(run(42), run(42));
    let gaps = |seed| {
        let mut env = dqn();
        env.reset(seed);
        env.pipes().iter().map(|p| p.gap_top).collect::<Vec<_>>()
    };
    let distinct: std::collections::HashSet<_> = (0..20)
        .map(|s| gaps(s).iter().map(|g| *g as i64).collect::<Vec<_>>())
        .collect();
    assert!(distinct.len() > 10, "seeds barely change the pipes");
}

#[test]
fn gap_tops_cover_the_preset_range() {
    let mut env = dqn();
    let mut seen = std::collections::BTreeSet::new();
    for seed in 0..400 {
        env.reset(seed);
        for p in env.pipes() {
            seen.insert(p.gap_top as i64);
        }
    }
    assert_eq!(
        seen.into_iter().collect::<Vec<_>>(),
        vec![100, 110, 120, 130, 140, 150, 160, 170]
    );
}

#[test]
fn noise_changes_flaps_but_stays_seeded() {
    let rules = Rules {
        flap_noise_std: 0.5,
        ..Preset::Dqn.rules()
    };
    let mut a = Env::new(rules.clone(), Limits::default());
    let mut b = Env::new(rules, Limits::default());
    a.reset(8);
    b.reset(8);
    let mut vs = vec![];
    for _ in 0..50 {
        a.step(Action::Flap);
        b.step(Action::Flap);
        assert_eq!(a.bird_velocity(), b.bird_velocity());
        vs.push(a.bird_velocity());
    }
    let mean = vs.iter().sum::<f64>() / vs.len() as f64;
    let sd = (vs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (vs.len() - 1) as f64).sqrt();
    assert!((mean + 9.0).abs() < 0.3, "mean flap {mean}");
    assert!((sd - 0.5).abs() < 0.2, "flap sd {sd}");
}

#[test]
fn truncation_limits() {
    let mut env = Env::new(
        Preset::Dqn.rules(),
        Limits {
            max_score: None,
            max_frames: Some(10),
        },
    );
    let (mut obs, _) = env.reset(0);
    for t in 1..=10 {
        let s = env.step(hover(&obs));
        assert_eq!(s.truncated, t == 10);
        assert!(!s.terminated);
        obs = s.obs;
    }
    let s = env.step(Action::Flap);
    assert_eq!(
        (s.reward, s.info.frames),
        (0.0, 10),
        "no change after the game ended"
    );

    let mut env = Env::new(
        Preset::Dqn.rules(),
        Limits {
            max_score: Some(2),
            max_frames: None,
        },
    );
    let (mut obs, _) = env.reset(0);
    loop {
        let s = env.step(hover(&obs));
        assert!(!s.terminated);
        if s.truncated {
            assert_eq!(s.info.score, 2);
            break;
        }
        obs = s.obs;
    }
}

#[test]
fn idle_dies_on_the_ground_and_scores_nothing() {
    let r = play_game(
        &mut Idle,
        &Preset::Dqn.rules(),
        Limits::default(),
        0,
        |_, _, _| {},
    );
    assert_eq!(r.score, 0);
    assert!(r.crashed);
    // y = 244 + 1 + 2 + … + 10 = 299 after 10 frames, then 10 a frame: 379 after 18 (bottom
    // 403 < 403.48), and the 19th move is clamped to the ground.
    assert_eq!(r.frames, 19);
}

struct Hover;
impl Agent for Hover {
    fn name(&self) -> String {
        "hover".into()
    }
    fn reset(&mut self, _seed: u64, _first: &Observation) {}
    fn act(&mut self, obs: &Observation, _: Option<&flappy::render::FrameStack>) -> Action {
        hover(obs)
    }
}

#[test]
fn parallel_games_equal_serial_games_on_any_thread_count() {
    let rules = Preset::Dqn.rules();
    let limits = Limits {
        max_score: Some(30),
        max_frames: None,
    };
    let make = || Box::new(Hover) as Box<dyn Agent>;
    let serial: Vec<_> = (0..12)
        .map(|k| {
            play_game(
                &mut Hover,
                &rules,
                limits,
                flappy::game_seed(7, k),
                |_, _, _| {},
            )
        })
        .collect();
    for threads in [1, 2, 4] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let par = pool.install(|| play_games(&make, &rules, limits, 7, 0..12, &|_| {}));
        assert_eq!(par, serial, "{threads} threads");
    }
    assert!(serial.iter().any(|g| g.score > 0));
}

#[test]
fn hover_rate_matches_the_hand_computed_period() {
    // DQN rules: a flap sets v = −9 and gravity adds 1 a frame, so k frames after a flap the
    // bird has moved −9k + k(k−1)/2, which is 0 at k = 19: θ* = 1/19.
    let theta = flappy::hover_flap_rate(&flappy::Preset::Dqn.rules()).unwrap();
    assert!((theta - 1.0 / 19.0).abs() < 1e-12, "{theta}");
    // Stronger gravity needs more flaps.
    let mut heavy = flappy::Preset::Dqn.rules();
    heavy.gravity = 2.0;
    assert!(flappy::hover_flap_rate(&heavy).unwrap() > theta);
}

#[test]
fn a_crash_says_which_pipe_the_bird_hit() {
    // The bird (x 57..91) is inside a pipe at x 50 whose gap spans 200..300.
    let crash_at = |bird_y: f64, action| {
        let mut env = dqn();
        let scenario = Scenario {
            bird_y,
            bird_velocity: 0.0,
            pipes: vec![Pipe {
                x: 50.0,
                gap_top: 200.0,
            }],
        };
        env.reset_to(&scenario, 0);
        env.step(action).info.crash
    };
    assert_eq!(crash_at(201.0, Action::Flap), Some(Crash::PipeTop));
    assert_eq!(crash_at(280.0, Action::Idle), Some(Crash::PipeBottom));
    assert_eq!(crash_at(240.0, Action::Idle), None);
}
