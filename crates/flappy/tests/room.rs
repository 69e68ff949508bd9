//! `flappy::room`: the room a world leaves a perfect player, by search in the game's own rules.

use flappy::{Preset, Rules, room};

fn dqn_with(edit: impl FnOnce(&mut Rules)) -> Rules {
    let mut r = Preset::Dqn.rules();
    edit(&mut r);
    r
}

#[test]
fn the_default_rules_leave_the_room_a_flap_leaves_in_the_gap() {
    // A flap rises 9 + 8 + ... + 1 = 45 px, and a pipe takes 21 frames to pass, longer than a
    // rise and a fall, so the bird's path in a pipe spans at least the rise: of the gap's 100 px
    // the bird's 24 and the rise leave 31, at most 15.5 on each side.
    let found = room(&Preset::Dqn.rules()).unwrap();
    let margin = found.margin.expect("the default rules can be played");
    assert!((14.5..=15.5).contains(&margin), "{found:?}");
    assert_eq!(found.pipe_spacing, Some(144.0));
    assert_eq!(found.gap_tops, (100.0, 170.0));
    assert_eq!(found.gap_choices, 8);
    assert_eq!(found.frames_in_a_pipe, 21);
}

#[test]
fn a_flap_that_rises_more_than_the_gap_leaves_no_room() {
    // Drawn from the robustness issue's ranges: a flap of -10.48 under gravity 0.79 rises 75 px
    // in a 93 px gap with a 24 px bird, and at 2.46 px a frame the bird needs 34 frames to
    // cross a pipe, longer than one rise and fall: whatever it does in a pipe, it hits one side.
    let impossible = dqn_with(|r| {
        r.gravity = 0.79;
        r.flap_velocity = -10.48;
        r.max_fall_velocity = 10.38;
        r.pipe_speed = 2.46;
        r.pipe_gap = 93.0;
    });
    assert_eq!(room(&impossible).unwrap().margin, None);
    // The same world with a gap the rise fits in can be passed.
    let wider = Rules {
        pipe_gap: 140.0,
        ..impossible
    };
    assert!(room(&wider).unwrap().margin.is_some_and(|m| m > 0.0));
}

#[test]
fn a_taller_gap_adds_half_its_growth_to_each_side() {
    let base = room(&Preset::Dqn.rules()).unwrap().margin.unwrap();
    let taller = room(&dqn_with(|r| r.pipe_gap += 20.0))
        .unwrap()
        .margin
        .unwrap();
    // Every path moves down by 10 px and keeps 10 px more from both pipes (to within the
    // search's quarter-px cells).
    assert!((taller - base - 10.0).abs() <= 0.3, "{base} -> {taller}");
}

#[test]
fn the_room_is_that_of_the_noiseless_rules() {
    let noisy = dqn_with(|r| {
        r.flap_noise_std = 0.3;
        r.gravity_noise_std = 0.1;
    });
    assert_eq!(room(&noisy).unwrap(), room(&Preset::Dqn.rules()).unwrap());
}

#[test]
fn the_room_is_the_same_on_any_number_of_threads() {
    let rules = Preset::PathFlap.rules();
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| room(&rules).unwrap())
    };
    assert_eq!(on(1), on(3));
}

#[test]
fn invalid_rules_are_an_error() {
    assert!(room(&dqn_with(|r| r.pipe_gap = -1.0)).is_err());
}
