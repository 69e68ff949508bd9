//! Config overlay and validation; the renderer and frame stacker.

use flappy::render::{
    FRAME_LEN, FrameStack, GRAY_BIRD, GRAY_GROUND, GRAY_PIPE, GRAY_SKY, SIDE, render_rgb, render80,
};
use flappy::{Ceiling, Env, FlapMode, Limits, Pipe, Preset, Rules, RulesError, Scenario};

fn overlay(text: &str) -> Result<Rules, RulesError> {
    Rules::overlay_toml(&Preset::Dqn.rules(), text, "test.toml")
}

fn error_of(text: &str) -> String {
    overlay(text).expect_err(text).to_string()
}

#[test]
fn overlay_changes_only_named_fields() {
    let r = overlay("gravity = 0.5\nflap_velocity = -7\npipe_gap = 120").unwrap();
    let base = Preset::Dqn.rules();
    assert_eq!(r.gravity, 0.5);
    assert_eq!(
        r.flap_velocity, -7.0,
        "integers are widened for float fields"
    );
    assert_eq!(r.pipe_gap, 120.0);
    assert_eq!(
        Rules {
            gravity: 1.0,
            flap_velocity: -9.0,
            pipe_gap: 100.0,
            ..r
        },
        base
    );
}

#[test]
fn overlay_can_start_from_another_preset() {
    let r = overlay("preset = \"flappy-classic\"\npipe_speed = 3").unwrap();
    assert_eq!(
        r,
        Rules {
            pipe_speed: 3.0,
            ..Preset::FlappyClassic.rules()
        }
    );
    assert!(error_of("preset = \"nope\"").contains("unknown preset `nope`"));
}

#[test]
fn presets_are_valid_and_round_trip_through_toml() {
    for p in Preset::ALL {
        let rules = p.rules();
        rules.validate().unwrap();
        assert_eq!(
            Rules::overlay_toml(&Preset::Dqn.rules(), &rules.to_toml(), "x").unwrap(),
            rules
        );
        assert_eq!(Preset::from_name(p.name()).unwrap(), p);
    }
}

#[test]
fn the_older_ceiling_spelling_still_reads() {
    assert_eq!(
        overlay("ceiling_clamp = false").unwrap().ceiling,
        Ceiling::None
    );
    assert_eq!(
        overlay("ceiling_clamp = true").unwrap().ceiling,
        Ceiling::Clamp
    );
    assert_eq!(
        overlay("ceiling = \"kills\"").unwrap().ceiling,
        Ceiling::Kills
    );
    let r = overlay("flap_mode = \"path\"\nflap_path = [-6, -4.5, -2]").unwrap();
    assert_eq!(
        (r.flap_mode, r.flap_path),
        (FlapMode::Path, vec![-6.0, -4.5, -2.0])
    );
}

#[test]
fn bad_configs_name_the_field() {
    let cases = [
        ("gravty = 1", "unknown field `gravty`"),
        ("gravity = nan", "`gravity`"),
        ("pipe_gap = -5", "`pipe_gap`"),
        ("pipe_gap = 20", "taller than the bird"),
        ("pipe_gap = 600", "`pipe_gap`"),
        ("pipe_speed = 0", "`pipe_speed`"),
        ("flap_velocity = 3", "`flap_velocity`"),
        ("flap_velocity = -0.1", "climbs only"),
        ("flap_noise_std = -1", "`flap_noise_std`"),
        ("gravity = \"strong\"", "invalid physics file test.toml"),
        ("gravity = ", "invalid physics file test.toml"),
        ("pipe_spacing = 10", "`pipe_spacing`"),
        ("gap_top_max = 50", "`gap_top_max`"),
        ("ceiling = \"sticky\"", "invalid physics file test.toml"),
        ("screen_height = 1e12", "`screen_height`"),
        (
            "gravity = 1e300",
            "`gravity`: must be within ±10000, got 1e300",
        ),
        ("flap_mode = \"path\"\nflap_path = [-1e300]", "got -1e300"),
        ("pipe_speed = -1e300", "must be > 0, got -1e300"),
        ("flap_noise_std = -1e-300", "must be >= 0, got -1e-300"),
        ("flap_mode = \"path\"", "`flap_path`"),
        ("flap_mode = \"path\"\nflap_path = [3, -1]", "`flap_path`"),
        ("flap_mode = \"path\"\nflap_path = [-1, -1]", "climbs only"),
    ];
    for (text, want) in cases {
        let err = error_of(text);
        assert!(err.contains(want), "{text:?} gave {err:?}, wanted {want:?}");
        assert!(!err.contains('\n'), "error must be one line: {err:?}");
        assert!(err.len() < 300, "a far-out number is shown short: {err:?}");
    }
}

#[test]
fn rules_whose_pipes_stop_coming_are_refused_and_slow_ones_are_not() {
    // Each passes every other check; a game of them capped by score would never end.
    let stop = [
        // New pipes appear left of the bird.
        ("spawn_x = 0", "after 2 pipes"),
        // The initial pipes start left of the bird, past the spawn window.
        ("first_pipe_x = -200", "after 0 pipes"),
        // A pipe a quarter of a million frames away.
        ("pipe_speed = 0.001", "after 0 pipes"),
    ];
    for (text, want) in stop {
        let err = error_of(text);
        assert!(err.contains(want), "{text:?} gave {err:?}, wanted {want:?}");
        assert!(err.contains("more than 10000 frames"), "{err}");
        assert!(!err.contains('\n'), "error must be one line: {err:?}");
    }
    // Slow pipes, long spacing and one pipe on screen are games, just long ones.
    for text in [
        "pipe_speed = 0.05",
        "pipe_spacing = 171",
        "pipe_spawn = \"recycle\"\npipe_spacing = 400\nspawn_x = 746",
    ] {
        overlay(text).unwrap_or_else(|e| panic!("{text:?}: {e}"));
    }
}

#[test]
fn a_spawn_window_the_first_pipe_never_reaches_is_refused_with_the_bound() {
    // The spawn rule fires when the first pipe reaches 288 − 2·spacing; past −52 it is gone.
    for text in ["pipe_spacing = 172", "pipe_spacing = 9999"] {
        let err = error_of(text);
        assert!(
            err.starts_with("invalid value for `pipe_spacing`")
                && err.contains("pipe_spacing < 172"),
            "{text:?} gave {err:?}"
        );
    }
}

#[test]
fn numbers_far_from_one_are_shown_short_and_others_as_written() {
    let shown = flappy::shown_number;
    assert_eq!(shown(1.5), "1.5");
    assert_eq!(shown(-0.25), "-0.25");
    assert_eq!(shown(0.0), "0");
    assert_eq!(shown(123456.0), "123456");
    assert_eq!(shown(1e300), "1e300");
    assert_eq!(shown(-1e-300), "-1e-300");
    assert_eq!(shown(f64::NAN), "NaN");
    assert_eq!(shown(f64::INFINITY), "inf");
}

#[test]
fn missing_file_is_a_clear_error() {
    let err = Rules::overlay_file(&Preset::Dqn.rules(), std::path::Path::new("/no/such.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("cannot read physics file /no/such.toml"),
        "{err}"
    );
}

fn scripted(bird_y: f64, pipes: Vec<Pipe>) -> Env {
    let mut env = Env::new(Preset::Dqn.rules(), Limits::default());
    env.reset_to(
        &Scenario {
            bird_y,
            bird_velocity: 0.0,
            pipes,
        },
        0,
    );
    env
}

#[test]
fn frame80_draws_bird_pipes_and_ground_where_they_are() {
    let env = scripted(
        256.0,
        vec![Pipe {
            x: 144.0,
            gap_top: 128.0,
        }],
    );
    let mut f = [0u8; FRAME_LEN];
    render80(&env, &mut f);
    let at = |x: f64, y: f64| {
        f[(y * SIDE as f64 / 512.0) as usize * SIDE + (x * SIDE as f64 / 288.0) as usize]
    };
    assert!(
        f.iter()
            .all(|v| [GRAY_SKY, GRAY_PIPE, GRAY_GROUND, GRAY_BIRD].contains(v))
    );
    assert_eq!(at(70.0, 265.0), GRAY_BIRD, "bird centre");
    assert_eq!(at(170.0, 60.0), GRAY_PIPE, "upper pipe");
    assert_eq!(at(170.0, 180.0), GRAY_SKY, "inside the gap");
    assert_eq!(at(170.0, 300.0), GRAY_PIPE, "lower pipe");
    assert_eq!(at(250.0, 100.0), GRAY_SKY, "right of the pipe");
    assert_eq!(at(20.0, 480.0), GRAY_GROUND);
    // The bird is 34×24 px, so 80/288·34 ≈ 9 by 80/512·24 ≈ 4 pixels.
    let bird_px = f.iter().filter(|&&v| v == GRAY_BIRD).count();
    assert!((30..=50).contains(&bird_px), "bird covers {bird_px} px");
}

#[test]
fn frame80_bird_moves_with_the_state() {
    let mut hi = [0u8; FRAME_LEN];
    let mut lo = [0u8; FRAME_LEN];
    render80(&scripted(100.0, vec![]), &mut hi);
    render80(&scripted(300.0, vec![]), &mut lo);
    let top_row = |f: &[u8]| f.iter().position(|&v| v == GRAY_BIRD).unwrap() / SIDE;
    assert_eq!(top_row(&hi), (100.0f64 * 80.0 / 512.0).round() as usize);
    assert_eq!(top_row(&lo), (300.0f64 * 80.0 / 512.0).round() as usize);
}

#[test]
fn rgb_frame_has_screen_size_and_a_yellow_bird() {
    let img = render_rgb(&scripted(
        200.0,
        vec![Pipe {
            x: 150.0,
            gap_top: 150.0,
        }],
    ));
    assert_eq!(
        (img.width, img.height, img.pixels.len()),
        (288, 512, 288 * 512 * 3)
    );
    let px = |x: usize, y: usize| &img.pixels[(y * 288 + x) * 3..(y * 288 + x) * 3 + 3];
    assert_eq!(px(65, 212), &[250, 200, 40]);
    assert_eq!(px(10, 10), &[78, 192, 202]);
}

#[test]
fn stack_is_oldest_to_newest() {
    let frame = |v: u8| [v; FRAME_LEN];
    let mut stack = FrameStack::default();
    stack.reset(&frame(1));
    let mut out = vec![0u8; 4 * FRAME_LEN];
    stack.write_to(&mut out);
    assert!(out.iter().all(|&v| v == 1));
    for v in 2..=6 {
        stack.push(&frame(v));
    }
    stack.write_to(&mut out);
    for (i, want) in [3u8, 4, 5, 6].into_iter().enumerate() {
        assert!(
            out[i * FRAME_LEN..(i + 1) * FRAME_LEN]
                .iter()
                .all(|&v| v == want)
        );
    }
}

#[test]
fn a_frame_drawn_from_positions_equals_the_frame_drawn_from_the_state() {
    use flappy::render::{Frame80, render80, render80_view};
    for preset in Preset::ALL {
        let mut env = Env::new(preset.rules(), Limits::default());
        let (mut obs, _) = env.reset(3);
        let (mut from_state, mut from_view): (Frame80, Frame80) = ([0; 6400], [0; 6400]);
        for frame in 0..400 {
            render80(&env, &mut from_state);
            render80_view(&obs, &mut from_view);
            assert!(from_state == from_view, "{preset:?}, frame {frame}");
            let step = env.step(flappy::agents::hover(&obs));
            if step.terminated {
                break;
            }
            obs = step.obs;
        }
    }
}

#[test]
fn a_value_of_the_wrong_type_names_its_field() {
    let e = error_of("gravity = \"heavy\"");
    assert!(
        e.contains("`gravity` must be of type float, not string"),
        "{e}"
    );
    let e = error_of("ceiling = 3");
    assert!(
        e.contains("`ceiling` must be of type string, not integer"),
        "{e}"
    );
}
