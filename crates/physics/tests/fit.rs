//! The fit recovers known constants from play it did not see the rules of.

use flappy::{Action, Env, Limits, Preset, Rules};
use physics::{Ceiling, EffectKind, Observer};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Plays `frames` frames with `controller` feeding an observer; restarts the game after a
/// crash, as a bot would.
fn observe_with(
    rules: Rules,
    frames: usize,
    seed: u64,
    controller: impl FnMut(&flappy::Observation) -> Action,
) -> Observer {
    observe_listed_with(rules, frames, seed, controller, |o| *o)
}

/// [`observe_with`] through a game that lists pipes differently: `listed(obs)` is what the
/// observer is shown of each frame.
fn observe_listed_with(
    rules: Rules,
    frames: usize,
    seed: u64,
    mut controller: impl FnMut(&flappy::Observation) -> Action,
    listed: impl Fn(&flappy::Observation) -> flappy::Observation,
) -> Observer {
    let mut env = Env::new(rules, Limits::default());
    let (mut obs, _) = env.reset(seed);
    let mut observer = Observer::new();
    observer.new_game(&listed(&obs));
    for t in 0..frames {
        let action = controller(&obs);
        let step = env.step(action);
        observer.observe(action.index(), &listed(&step.obs));
        obs = step.obs;
        if step.terminated || step.truncated {
            (obs, _) = env.reset(seed + t as u64);
            observer.new_game(&listed(&obs));
        }
    }
    observer
}

/// A controller that keeps the bird mid-screen, flapping at random when low.
fn observe(rules: Rules, frames: usize, seed: u64) -> Observer {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    observe_with(rules, frames, seed, |obs| {
        if obs.bird.y > 200.0 && rng.random_bool(0.4) {
            Action::Flap
        } else {
            Action::Idle
        }
    })
}

fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: fitted {got}, true {want}"
    );
}

#[test]
fn recovers_the_dqn_constants_exactly() {
    let obs = observe(Preset::Dqn.rules(), 600, 1);
    let m = obs.model();
    assert!(m.defaults_in_use.is_empty(), "{:?}", m.defaults_in_use);
    close("gravity", m.idle.gamma.mean, 1.0, 1e-9);
    assert_eq!(m.flap.kind, EffectKind::Set);
    close("flap", m.flap.gamma.mean, -9.0, 1e-9);
    assert!(m.flap.residual_add > 1.0, "add hypothesis should fit badly");
    assert_eq!(m.max_fall, Some(10.0));
    assert_eq!(m.fastest_fall, 10.0);
    close("pipe speed", m.pipe_speed.mean, 4.0, 1e-9);
    assert!((144.0..=152.0).contains(&m.pipe_spacing.mean));
    assert_eq!((m.gap_size, m.pipe_width), (100.0, 52.0));
    assert!(
        m.gap_tops
            .iter()
            .all(|g| (100.0..=170.0).contains(g) && g % 10.0 == 0.0)
    );
}

#[test]
fn recovers_changed_physics_with_noise() {
    let rules = Rules {
        gravity: 0.7,
        flap_velocity: -7.5,
        max_fall_velocity: 8.0,
        pipe_speed: 3.0,
        pipe_gap: 130.0,
        flap_noise_std: 0.4,
        ..Preset::Dqn.rules()
    };
    rules.validate().unwrap();
    let obs = observe(rules, 3000, 2);
    let m = obs.model();
    close("gravity", m.idle.gamma.mean, 0.7, 0.02);
    assert_eq!(m.flap.kind, EffectKind::Set);
    close("flap", m.flap.gamma.mean, -7.5, 0.1);
    close("flap noise", m.flap.gamma.std, 0.4, 0.1);
    close("max fall", m.max_fall.unwrap(), 8.0, 1e-9);
    close("pipe speed", m.pipe_speed.mean, 3.0, 1e-9);
    assert_eq!(m.gap_size, 130.0);
}

#[test]
fn gravity_noise_shows_in_the_spread() {
    let rules = Rules {
        gravity_noise_std: 0.2,
        ..Preset::Dqn.rules()
    };
    let m = observe(rules, 3000, 3).model().clone();
    close("gravity", m.idle.gamma.mean, 1.0, 0.03);
    close("gravity sd", m.idle.gamma.std, 0.2, 0.05);
}

#[test]
fn ceiling_clamp_is_detected_only_where_it_exists() {
    // Flap every frame from the start: the bird reaches the top quickly.
    let run = |rules: Rules| {
        let mut env = Env::new(rules, Limits::default());
        let (obs, _) = env.reset(0);
        let mut o = Observer::new();
        o.new_game(&obs);
        for t in 0..60 {
            let a = if t % 3 == 0 {
                Action::Flap
            } else {
                Action::Idle
            };
            let s = env.step(a);
            o.observe(a.index(), &s.obs);
        }
        o.model().ceiling
    };
    assert_eq!(run(Preset::Dqn.rules()), Ceiling::Clamp);
    assert_eq!(run(Preset::FlappyClassic.rules()), Ceiling::PassThrough);
}

#[test]
fn a_bird_that_only_touches_a_deadly_top_learns_nothing_about_it() {
    // Flapping every frame from y = 243 with a −9 flap lands exactly on y = 0 (alive: the top
    // kills at y < 0), then dies above it. Touching the top is no evidence that it lets the
    // bird through.
    let rules = Rules {
        ceiling: flappy::Ceiling::Kills,
        bird_start_y: 243.0,
        flap_min_y: -1000.0,
        ..Preset::Dqn.rules()
    };
    let mut env = Env::new(rules, Limits::default());
    let (obs, _) = env.reset(0);
    let mut o = Observer::new();
    o.new_game(&obs);
    let mut touched = false;
    loop {
        let s = env.step(Action::Flap);
        if s.terminated {
            break;
        }
        touched |= s.obs.bird.y == 0.0;
        o.observe(Action::Flap.index(), &s.obs);
    }
    assert!(touched, "the test must put the bird at y = 0");
    assert_eq!(o.model().ceiling, Ceiling::Unknown);
    assert!(o.model().ceiling.is_deadly());
}

#[test]
fn the_ceiling_is_deadly_until_seen_and_a_death_there_says_kills() {
    let mut o = observe(Preset::Dqn.rules(), 300, 7);
    assert_eq!(
        o.model().ceiling,
        Ceiling::Unknown,
        "the controller never goes up there"
    );
    assert!(o.model().ceiling.is_deadly());
    o.game_over(false);
    assert_eq!(o.model().ceiling, Ceiling::Unknown);
    o.game_over(true);
    assert_eq!(o.model().ceiling, Ceiling::Kills);
    let env = Env::new(Preset::Dqn.rules(), Limits::default());
    o.new_game(&env.observation());
    assert_eq!(o.model().ceiling, Ceiling::Kills, "kept across games");
}

/// Plays `frames` frames of the hover rule (it passes pipes, so pipe dynamics can be seen),
/// feeding an observer.
fn observe_hovering(rules: Rules, frames: usize, seed: u64) -> Observer {
    observe_with(rules, frames, seed, flappy::agents::hover)
}

#[test]
fn a_stereotyped_flap_is_fitted_as_its_path() {
    let rules = Preset::PathFlap.rules();
    let o = observe_hovering(rules.clone(), 3000, 8);
    let m = o.model();
    assert_eq!(m.flap.kind, EffectKind::Path, "{m}");
    // The path's six moves, then the first frame of the fall from rest (gravity 1 from 0,
    // which gravity acting on the last move would not give).
    let mut want = rules.flap_path.clone();
    want.push(rules.gravity);
    assert_eq!(m.flap.path.len(), want.len(), "{m}");
    for (got, want) in m.flap.path.iter().zip(&want) {
        close("path move", *got, *want, 1e-9);
    }
    close("gravity", m.idle.gamma.mean, 1.0, 1e-9);
    assert!(
        m.flap.residual_path < 1e-6 && m.flap.residual_gravity_in_path > 1.0,
        "{m}"
    );
    assert!(
        format!("{m}").contains("flap path              7 frames"),
        "{m}"
    );
}

#[test]
fn a_path_is_learned_from_the_first_flaps_when_the_start_falls_by_another_law() {
    // flappy-bird-env's bird: each frame it moves v·t + 1.5 t² px (minus 2 when rising, at
    // most 16), t counted from the last flap (v = −10.5) or from the start (v = 0). So the
    // fall from rest at the start (1.5, 6, 13.5, …) follows another law than the falls after
    // a flap (0, 12, 16, …). The flaps are those of a game that died at the top when the fit,
    // after eight flaps, still took the rise for −11, −17 and then gravity.
    use flappy::{BirdBox, Observation};
    let frame = |y: f64| {
        let bird = BirdBox {
            x: 222.0,
            y,
            w: 68.0,
            h: 48.0,
        };
        Observation::new(bird, &[], 731.0, 576.0, 800.0)
    };
    let (mut y, mut v, mut t) = (376.0, 0.0, 0.0);
    let mut o = Observer::new();
    o.new_game(&frame(y));
    for step in 0..27 {
        let flap = [2, 10, 11, 12, 13, 15, 24, 26].contains(&step);
        if flap {
            (v, t) = (-10.5, 0.0);
        }
        t += 1.0;
        let mut d: f64 = v * t + 1.5 * t * t;
        d = d.min(16.0);
        if d < 0.0 {
            d -= 2.0;
        }
        y += d;
        o.observe(usize::from(flap), &frame(y));
    }
    let m = o.model();
    assert_eq!(m.flap.kind, EffectKind::Path, "{:?}", m.flap);
    assert!(
        m.flap.path.len() >= 6 && m.flap.path[..6] == [-11.0, -17.0, -20.0, -20.0, -17.0, -11.0],
        "the whole rise, not its first moves: {:?}",
        m.flap.path
    );
}

#[test]
fn a_noisy_path_is_still_a_path_and_noisy_impulses_are_not() {
    let noisy_path = Rules {
        flap_noise_std: 0.3,
        ..Preset::PathFlap.rules()
    };
    let m = observe_hovering(noisy_path, 4000, 9).model().clone();
    assert_eq!(m.flap.kind, EffectKind::Path, "{m}");
    close("first move", m.flap.path[0], -5.5, 0.15);
    close("path noise", m.flap.gamma.std, 0.3, 0.1);
    for rules in [
        Rules {
            flap_noise_std: 0.3,
            ..Preset::Dqn.rules()
        },
        Rules {
            gravity_noise_std: 0.1,
            ..Preset::Dqn.rules()
        },
    ] {
        let m = observe_hovering(rules, 4000, 10).model().clone();
        assert_eq!(m.flap.kind, EffectKind::Set, "{m}");
        assert!(m.flap.path.is_empty());
    }
}

/// `variant-5-2` (bench/random_physics.py --seed 5 --kinds variants, file 2): a 60 fps path of
/// 16 moves rising 54 px as a smooth bump, a flap sd of 0.15 on each move, gravity 0.205
/// without noise.
fn smooth_path_world() -> Rules {
    bump_path(
        &[-0.46, -1.36, -2.21, -2.97, -3.62, -4.13, -4.48, -4.66],
        Rules {
            gravity: 0.205,
            max_fall_velocity: 6.295,
            pipe_speed: 1.24,
            pipe_gap: 130.0,
            flap_noise_std: 0.15,
            ..Preset::Dqn.rules()
        },
    )
}

/// `rules` with a flap that is a path rising by `rise` and falling back by the same moves
/// reversed (the smooth bump bench/random_physics.py draws).
fn bump_path(rise: &[f64], rules: Rules) -> Rules {
    Rules {
        flap_mode: flappy::FlapMode::Path,
        flap_path: rise.iter().chain(rise.iter().rev()).copied().collect(),
        ..rules
    }
}

/// `frames` of `rules` from a bird that flaps again `short` frames after each flap, except
/// that every `every`-th flap it lets run for `long` frames: the path's late moves are seen
/// on few flaps.
fn observe_letting_some_run(
    rules: Rules,
    frames: usize,
    seed: u64,
    short: usize,
    every: usize,
    long: usize,
) -> Observer {
    let (mut wait, mut flaps) = (0, 0);
    observe_with(rules, frames, seed, move |_| {
        if wait == 0 {
            flaps += 1;
            wait = if flaps % every == 0 { long } else { short };
            Action::Flap
        } else {
            wait -= 1;
            Action::Idle
        }
    })
}

#[test]
fn a_smooth_path_is_not_cut_where_its_rise_slows_by_about_gravity() {
    // Drawn by bench/random_physics.py --seed 5 --kinds variants (file 2): a 60 fps path of 16
    // moves, a smooth bump, with a flap sd of 0.15 on each. Its moves 8-10 change by 0.00,
    // 0.18 and 0.35 px a frame, about gravity's 0.205, and the fit used to end the path there:
    // the last six moves of the rise (14.7 px) then counted as gravity, which came out 0.30
    // with an sd of 0.25 in a world without gravity noise, and three of five games hit an
    // upper pipe.
    let rules = smooth_path_world();
    for seed in 0..4 {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        // A bird that flaps every 6-25 frames (the planner flapped every 7 on average there), so
        // the frames late in the path are seen less often than its first ones.
        let mut wait = 0;
        let m = observe_with(rules.clone(), 3000, seed, |_| {
            if wait == 0 {
                wait = rng.random_range(5..25);
                Action::Flap
            } else {
                wait -= 1;
                Action::Idle
            }
        })
        .model()
        .clone();
        assert_eq!(m.flap.kind, EffectKind::Path, "{m}");
        // The 16 moves, then the first frame of the fall from rest.
        assert_eq!(m.flap.path.len(), 17, "seed {seed}: {m}");
        close("gravity", m.idle.gamma.mean, 0.205, 1e-6);
        assert!(m.idle.gamma.std < 1e-6, "seed {seed}: {m}");
    }
}

#[test]
fn a_path_cut_short_by_every_flap_leaves_its_end_open() {
    // A bird that flaps again on every path's third frame never sees the moves after it:
    // its fit must not claim gravity takes over there. Once it lets paths run, it sees
    // where the path ends and the end is decided.
    let rules = Preset::PathFlap.rules();
    let mut frame = 0;
    // (The bird rises all the way and the top of the screen kills it: the game restarts.)
    let cut = observe_with(rules.clone(), 120, 3, |_| {
        frame += 1;
        if frame % 3 == 1 {
            Action::Flap
        } else {
            Action::Idle
        }
    });
    let m = cut.model();
    assert_eq!(m.flap.kind, EffectKind::Path, "{m}");
    assert!(m.flap.path_end_open, "{m}");
    assert_eq!(m.flap.path.len(), 3, "{m}");
    // Past the moves seen, the model's mean takes half the last move before gravity.
    let last = m.flap.path[2];
    let g = m.idle.gamma.mean;
    close(
        "velocity past the path",
        m.next_velocity(last, Some(2), 0),
        0.5 * last + g,
        1e-9,
    );
    assert!(format!("{m}").contains("its end not yet seen"), "{m}");
    let run = observe_hovering(rules, 3000, 8);
    assert!(!run.model().flap.path_end_open, "{}", run.model());
}

#[test]
fn gravity_is_measured_from_rises_before_the_bird_ever_falls() {
    // Weak gravity (a 60 fps world): a flap rises for about 30 frames, so a bot that flaps
    // every 8 frames never falls. Judged by the default gravity, five times the true pull,
    // every rise looked like a path; the rises slow down alike, and that is gravity.
    let rules = Rules {
        gravity: 0.18,
        flap_velocity: -5.3,
        max_fall_velocity: 4.9,
        pipe_speed: 1.9,
        ..Preset::Dqn.rules()
    };
    let mut frame = 0;
    let o = observe_with(rules, 24, 1, |_| {
        frame += 1;
        if frame % 8 == 1 {
            Action::Flap
        } else {
            Action::Idle
        }
    });
    let m = o.model();
    assert!(o.velocity() < 0.0, "the bird is still rising");
    close("gravity", m.idle.gamma.mean, 0.18, 1e-9);
    assert_eq!(m.flap.kind, EffectKind::Set, "{m}");
    close("flap", m.flap.gamma.mean, -5.3, 1e-9);
}

#[test]
fn a_path_seen_too_few_times_to_bridge_keeps_the_falls_gravity() {
    // variant-5-2's smooth path again, from a bird that mostly flaps again after 10 moves and
    // lets the path run only every fifth flap: enough flaps to judge move 9 (gravity explains
    // it) and too few past it to bridge to the path's later moves. The fit used to end the
    // path at 9, count moves 9-15 of the rise as gravity's (0.3 with an sd of 0.25, in a world
    // without gravity noise), and stay there.
    let rules = smooth_path_world();
    for seed in 0..3 {
        let o = observe_letting_some_run(rules.clone(), 700, seed, 9, 5, 60);
        let m = o.model();
        assert_eq!(m.flap.kind, EffectKind::Path, "{m}");
        close("gravity", m.idle.gamma.mean, 0.205, 1e-6);
        assert!(m.idle.gamma.std < 1e-6, "seed {seed}: {m}");
        assert!(
            m.flap.path.len() == 17 || m.flap.path_end_open,
            "seed {seed}: the path is whole or its end open: {m}"
        );
    }
}

#[test]
fn a_path_whose_top_looks_like_gravity_goes_on_where_a_few_flaps_saw_it_go_on() {
    // Drawn by bench/random_physics.py --seed 6 --kinds variants (file 0): a 60 fps path of 12
    // moves whose top is flat (-5.54 twice), so its 8th move slows by 0.38 px a frame, about
    // gravity's 0.31. A bot that flaps again within 7 frames and lets a path run only now
    // and then has seen the moves after it a few times, each far from what gravity would
    // give; the fit used to end the path at the 7th move with its end open, and gravity on
    // -5.5 imagined a 46 px rise past it where the path rises 16 px more: no plan that let
    // a flap run survived.
    let rules = bump_path(
        &[-0.73, -2.14, -3.4, -4.43, -5.16, -5.54],
        Rules {
            gravity: 0.3075,
            max_fall_velocity: 5.455,
            pipe_speed: 1.39,
            pipe_gap: 90.0,
            flap_noise_std: 0.15,
            gravity_noise_std: 0.025,
            ..Preset::Dqn.rules()
        },
    );
    for seed in 0..3 {
        let o = observe_letting_some_run(rules.clone(), 500, seed, 6, 12, 30);
        let m = o.model();
        assert_eq!(m.flap.kind, EffectKind::Path, "seed {seed}: {m}");
        assert!(
            (12..=13).contains(&m.flap.path.len()),
            "seed {seed}: the whole path: {m}"
        );
        for (j, want) in [(8, -4.43), (9, -3.4), (10, -2.14)] {
            close(&format!("seed {seed}: move {j}"), m.flap.path[j], want, 0.3);
        }
        close("gravity", m.idle.gamma.mean, 0.3075, 0.02);
    }
}

#[test]
fn a_path_seen_to_go_on_by_a_few_flaps_stays_whole_as_more_come() {
    // Drawn by bench/random_physics.py --seed 6 --kinds variants (file 1): a 60 fps path of 16
    // moves, flat on top (-5.66 twice), a flap sd of 0.15 on each move and no gravity noise.
    // Its moves 10-12 slow by 0.43, 0.62 and 0.78 px a frame, gravity by 0.31: the more
    // flaps have run that far, the likelier one of them came out within 0.25 px of gravity's
    // guess. A bridge that asked every move seen there to be far from it cut the path again
    // at its 10th move, with its end open, once four to seven flaps had, and a bot that lets
    // the path run now and then sees that many in its first few pipes.
    let rules = bump_path(
        &[-0.56, -1.65, -2.68, -3.61, -4.39, -5.01, -5.44, -5.66],
        Rules {
            gravity: 0.31,
            max_fall_velocity: 5.24,
            pipe_speed: 1.805,
            pipe_gap: 124.0,
            flap_noise_std: 0.15,
            ..Preset::Dqn.rules()
        },
    );
    for seed in 0..6 {
        let o = observe_letting_some_run(rules.clone(), 900, seed, 8, 8, 40);
        let m = o.model();
        assert_eq!(m.flap.kind, EffectKind::Path, "seed {seed}: {m}");
        assert!(
            (16..=17).contains(&m.flap.path.len()),
            "seed {seed}: the whole path: {m}"
        );
    }
}

#[test]
fn a_thrust_is_fitted_as_adding() {
    let m = observe_hovering(Preset::Thrust.rules(), 2000, 11)
        .model()
        .clone();
    assert_eq!(m.flap.kind, EffectKind::Add, "{m}");
    close("thrust", m.flap.gamma.mean, -7.0, 1e-9);
}

/// 1500 frames of `rules` seen through `listed`, flapping at random in the lower half.
fn observe_listed(
    rules: Rules,
    listed: impl Fn(&flappy::Observation) -> flappy::Observation,
) -> Observer {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let controller = move |obs: &flappy::Observation| {
        if obs.bird.y > 0.5 * obs.ground_y && rng.random_bool(0.4) {
            Action::Flap
        } else {
            Action::Idle
        }
    };
    observe_listed_with(rules, 1500, 3, controller, listed)
}

#[test]
fn where_new_pipes_are_first_listed_is_learned() {
    let rules = Preset::Dqn.rules();
    let (edge, speed, width) = (rules.screen_width, rules.pipe_speed, rules.pipe_width);
    // Our game lists a pipe once its left edge is on screen: the fit keeps the edge exactly,
    // whatever the pipes' speed, spacing or way of coming back.
    let fast = Rules {
        pipe_speed: 5.0,
        ..Preset::Dqn.rules()
    };
    for rules in Preset::ALL.map(Preset::rules).into_iter().chain([fast]) {
        let m = observe_listed(rules.clone(), |o| *o).model().clone();
        assert!(m.defaults_in_use.iter().all(|d| *d != "pipe_speed"), "{m}");
        assert_eq!(m.pipe_reveal_x, rules.screen_width, "{rules:?}");
    }
    // A game that lists pipes 40 px before the screen (drawn) ends: pipes appear at x < 288
    // on a screen 248 wide.
    let early = observe_listed(rules.clone(), |o| {
        flappy::Observation::new(o.bird, o.pipes(), o.ground_y, edge - 40.0, o.screen_height)
    });
    let r = early.model().pipe_reveal_x;
    assert!(r > edge - speed && r <= edge, "early: {r}");
    // One that lists a pipe only once it is wholly on screen.
    let late = observe_listed(rules, |o| {
        let shown: Vec<_> = o
            .pipes()
            .iter()
            .copied()
            .filter(|p| p.x + p.width < edge)
            .collect();
        flappy::Observation::new(o.bird, &shown, o.ground_y, edge, o.screen_height)
    });
    let r = late.model().pipe_reveal_x;
    assert!(r > edge - width - speed && r <= edge - width, "late: {r}");
}

#[test]
fn spacing_is_learned_when_only_one_pipe_is_ever_on_screen() {
    let rules = Preset::SlowWide.rules();
    let m = observe_hovering(rules.clone(), 3000, 12).model().clone();
    assert!(m.defaults_in_use.is_empty(), "{m}");
    close("spacing", m.pipe_spacing.mean, 400.0, rules.pipe_speed);
    close("gravity", m.idle.gamma.mean, 0.25, 1e-9);
    close("flap", m.flap.gamma.mean, -4.5, 1e-9);
    assert_eq!(m.flap.kind, EffectKind::Set);
}

#[test]
fn an_adding_action_is_recognised_as_adding() {
    // A synthetic world where the "flap" adds −3 to the velocity: the fit must say "adds".
    let mut o = Observer::new();
    let (mut y, mut v) = (200.0, 0.0);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let mk = |y: f64| {
        flappy::Observation::new(
            flappy::BirdBox {
                x: 57.0,
                y,
                w: 34.0,
                h: 24.0,
            },
            &[],
            404.48,
            288.0,
            512.0,
        )
    };
    o.new_game(&mk(y));
    for _ in 0..300 {
        let flap = y > 200.0 && rng.random_bool(0.5);
        v = if flap { v - 3.0 } else { (v + 0.5f64).min(6.0) };
        y += v;
        o.observe(usize::from(flap), &mk(y));
    }
    let m = o.model();
    assert_eq!(m.flap.kind, EffectKind::Add, "{m}");
    close("thrust", m.flap.gamma.mean, -3.0, 1e-9);
    close("gravity", m.idle.gamma.mean, 0.5, 1e-9);
}

#[test]
fn defaults_are_reported_until_data_arrives() {
    let env = Env::new(Preset::Dqn.rules(), Limits::default());
    let mut o = Observer::new();
    o.new_game(&env.observation());
    let d = &o.model().defaults_in_use;
    assert!(d.contains(&"gravity") && d.contains(&"flap"), "{d:?}");
    // Before the cap is seen, the fastest fall seen so far stands in for it.
    let mut env = Env::new(Preset::Dqn.rules(), Limits::default());
    let (obs, _) = env.reset(0);
    let mut o = Observer::new();
    o.new_game(&obs);
    for _ in 0..6 {
        o.observe(0, &env.step(Action::Idle).obs);
    }
    assert_eq!((o.model().max_fall, o.model().fastest_fall), (None, 6.0));
    // Converges within the first seconds (here: 3 s of the controller's play).
    let o = observe(Preset::Dqn.rules(), 90, 5);
    assert!(
        o.model().defaults_in_use.is_empty(),
        "{:?}",
        o.model().defaults_in_use
    );
}

#[test]
fn a_fast_fall_is_remembered_after_the_window_lets_it_go() {
    // A cap far above anything a hovering bird reaches: one early fall of 13 px a frame is
    // the only evidence of how fast it can fall, and its move leaves the window of the latest
    // HISTORY moves long before the end. Capping the imagined fall at the window's fastest
    // (9 here, from the falls after restarts) would let plans count on a fall slower than
    // one the bird was seen to make.
    let rules = Rules {
        max_fall_velocity: 30.0,
        ..Preset::Dqn.rules()
    };
    let (mut frame, mut last_y) = (0usize, None::<f64>);
    let o = observe_with(rules, 3 * physics::HISTORY, 2, |obs| {
        let falling = last_y.is_some_and(|y| obs.bird.y - y > 2.0);
        last_y = Some(obs.bird.y);
        frame += 1;
        if frame > 13 && obs.bird.y > 200.0 && falling {
            Action::Flap
        } else {
            Action::Idle
        }
    });
    let m = o.model();
    assert_eq!(m.max_fall, None);
    close("fastest fall", m.fastest_fall, 13.0, 1e-9);
    assert!(
        m.to_string().contains("the fastest fall seen, 13.000"),
        "{m}"
    );
}

/// Flaps on frames 0 and `second` (idle between) and returns the observer.
fn flap_at_start_and(rules: Rules, second: usize) -> Observer {
    let mut frame = 0;
    observe_with(rules, second + 1, 3, |_| {
        frame += 1;
        if frame == 1 || frame == second + 1 {
            Action::Flap
        } else {
            Action::Idle
        }
    })
}

#[test]
fn a_first_frame_flap_counts_for_setting_only() {
    // The first move's entering velocity is unknown, so it cannot test "adds"; two flaps
    // that set the same velocity are still evidence enough to drop the default.
    let rules = Rules {
        flap_velocity: -10.0,
        ..Preset::Dqn.rules()
    };
    let m = flap_at_start_and(rules, 11).model().clone();
    assert!(!m.defaults_in_use.contains(&"flap"), "{m}");
    assert_eq!(m.flap.kind, EffectKind::Set);
    close("flap", m.flap.gamma.mean, -10.0, 1e-9);
    // A thrust adds: its two first flaps (from rest, then falling) disagree as "sets", so
    // the fit keeps guessing rather than call it a set.
    let m = flap_at_start_and(Preset::Thrust.rules(), 14)
        .model()
        .clone();
    assert!(m.defaults_in_use.contains(&"flap"), "{m}");
}

#[test]
fn one_flap_seen_is_taken_for_the_kind_that_would_rise_further_now() {
    // A strong flap (drawn from the robustness issue's ranges) seen once, at a game's first
    // frame: whether it sets or adds is not known yet. While the bird rises, a flap would rise
    // further if it adds; once it falls, if it sets. The default's weak "adds -8" had a falling
    // bird expect a hop and flap into the upper pipe of the first gap.
    let rules = Rules {
        gravity: 0.68,
        flap_velocity: -10.69,
        ..Preset::Dqn.rules()
    };
    for (frames, falling) in [(5, false), (25, true)] {
        let mut frame = 0;
        let o = observe_with(rules.clone(), frames, 3, |_| {
            frame += 1;
            if frame == 1 {
                Action::Flap
            } else {
                Action::Idle
            }
        });
        let m = o.model();
        let want = if falling {
            EffectKind::Set
        } else {
            EffectKind::Add
        };
        assert_eq!(m.flap.kind, want, "{frames} frames after the flap: {m}");
        close("flap", m.flap.gamma.mean, -10.69, 1e-9);
        // Still a guess: its spread is the default's, and the fit says so.
        assert!(
            m.flap.gamma.std >= 1.0 && m.defaults_in_use.contains(&"flap"),
            "{m}"
        );
    }
}

#[test]
fn flaps_from_one_speed_cannot_tell_adds_from_sets_so_the_fit_keeps_sets() {
    // A bot's first flaps often come at one rhythm (here frames 0, 5 and 10, as a game of
    // the robustness table's `fast-narrow` began), so each leaves the same velocity: "sets
    // −10" and "adds −5 to −5" explain them equally, and which residual is smaller is the
    // noise's pick. A noisy set flap was once fitted as "adds −5", the planner took the
    // flap for a nudge and flew over the first pipe's gap.
    let rules = Rules {
        gravity: 1.2,
        flap_velocity: -10.0,
        max_fall_velocity: 12.0,
        flap_noise_std: 0.3,
        gravity_noise_std: 0.1,
        ..Preset::Dqn.rules()
    };
    let mut added = Vec::new();
    for seed in 0..40 {
        let mut frame = 0;
        let o = observe_with(rules.clone(), 20, seed, |_| {
            frame += 1;
            if matches!(frame, 1 | 6 | 11) {
                Action::Flap
            } else {
                Action::Idle
            }
        });
        if o.model().flap.kind == EffectKind::Add {
            added.push(seed);
        }
    }
    assert!(added.is_empty(), "fitted as adding in games {added:?}");
}

#[test]
fn a_noisy_thrust_is_still_fitted_as_adding() {
    let rules = Rules {
        flap_noise_std: 0.3,
        gravity_noise_std: 0.1,
        ..Preset::Thrust.rules()
    };
    let m = observe_hovering(rules, 2000, 11).model().clone();
    assert_eq!(m.flap.kind, EffectKind::Add, "{m}");
    close("thrust", m.flap.gamma.mean, -7.0, 0.1);
}
