//! The checks every rule set passes before a game runs: finite, in range, consistent (a gap
//! the bird fits through, pipes that fit on screen), so a hostile physics file gets one clear
//! error instead of a game that cannot be played.

use super::{
    FlapMode, MAX_EXTENT, MAX_FLAP_PATH, MAX_FRAMES_PER_PIPE, MAX_PIPES, PipeSpawn, Rules,
    RulesError, invalid,
};
use crate::game::longest_wait_for_a_pipe;

impl Rules {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), RulesError> {
        let fields: [(&'static str, f64); 27] = [
            ("screen_width", self.screen_width),
            ("screen_height", self.screen_height),
            ("ground_y", self.ground_y),
            ("bird_x", self.bird_x),
            ("bird_width", self.bird_width),
            ("bird_height", self.bird_height),
            ("bird_start_y", self.bird_start_y),
            ("bird_start_velocity", self.bird_start_velocity),
            ("gravity", self.gravity),
            ("flap_velocity", self.flap_velocity),
            ("max_fall_velocity", self.max_fall_velocity),
            ("flap_min_y", self.flap_min_y),
            ("flap_noise_std", self.flap_noise_std),
            ("gravity_noise_std", self.gravity_noise_std),
            ("pipe_width", self.pipe_width),
            ("pipe_height", self.pipe_height),
            ("pipe_gap", self.pipe_gap),
            ("pipe_speed", self.pipe_speed),
            ("pipe_spacing", self.pipe_spacing),
            ("first_pipe_x", self.first_pipe_x),
            ("spawn_x", self.spawn_x),
            ("gap_top_min", self.gap_top_min),
            ("gap_top_max", self.gap_top_max),
            ("gap_top_step", self.gap_top_step),
            ("reward_alive", self.reward_alive),
            ("reward_pipe", self.reward_pipe),
            ("reward_crash", self.reward_crash),
        ];
        for (name, value) in fields {
            if !value.is_finite() {
                return Err(invalid(
                    name,
                    format!("must be a finite number, got {value}"),
                ));
            }
        }
        let positive = [
            ("screen_width", self.screen_width),
            ("screen_height", self.screen_height),
            ("bird_width", self.bird_width),
            ("bird_height", self.bird_height),
            ("gravity", self.gravity),
            ("max_fall_velocity", self.max_fall_velocity),
            ("pipe_width", self.pipe_width),
            ("pipe_height", self.pipe_height),
            ("pipe_gap", self.pipe_gap),
            ("pipe_speed", self.pipe_speed),
            ("pipe_spacing", self.pipe_spacing),
            ("gap_top_step", self.gap_top_step),
        ];
        for (name, value) in positive {
            if value <= 0.0 {
                return Err(invalid(
                    name,
                    format!("must be > 0, got {}", shown_number(value)),
                ));
            }
        }
        // Every length and speed within a screen of a sane size (renderers allocate by it).
        for (name, value) in fields {
            if value.abs() > MAX_EXTENT {
                return Err(invalid(
                    name,
                    format!("must be within ±{MAX_EXTENT}, got {}", shown_number(value)),
                ));
            }
        }
        for (name, value) in [
            ("flap_noise_std", self.flap_noise_std),
            ("gravity_noise_std", self.gravity_noise_std),
        ] {
            if value < 0.0 {
                return Err(invalid(
                    name,
                    format!("must be >= 0, got {}", shown_number(value)),
                ));
            }
        }
        if self.ground_y <= 0.0 || self.ground_y > self.screen_height {
            return Err(invalid("ground_y", "must lie inside the screen"));
        }
        if self.flap_mode == FlapMode::Path {
            if self.flap_path.is_empty() || self.flap_path.len() > MAX_FLAP_PATH {
                return Err(invalid(
                    "flap_path",
                    format!("a path flap needs 1..={MAX_FLAP_PATH} moves"),
                ));
            }
            if let Some(bad) = self
                .flap_path
                .iter()
                .find(|d| !(d.is_finite() && d.abs() <= MAX_EXTENT))
            {
                return Err(invalid(
                    "flap_path",
                    format!(
                        "moves must be finite numbers within ±{MAX_EXTENT}, got {}",
                        shown_number(*bad)
                    ),
                ));
            }
            if self.flap_path[0] >= 0.0 {
                return Err(invalid(
                    "flap_path",
                    "the first move must be upwards (negative) so a flap can lift the bird",
                ));
            }
        }
        if self.flap_velocity >= 0.0 {
            return Err(invalid(
                "flap_velocity",
                format!(
                    "must be negative (upwards) so a flap can lift the bird, got {}",
                    self.flap_velocity
                ),
            ));
        }
        if self.pipe_gap <= self.bird_height {
            return Err(invalid(
                "pipe_gap",
                format!(
                    "must be taller than the bird ({}), got {}",
                    self.bird_height, self.pipe_gap
                ),
            ));
        }
        if self.gap_top_min < 0.0 {
            return Err(invalid("gap_top_min", "must be >= 0"));
        }
        if self.gap_top_max < self.gap_top_min {
            return Err(invalid("gap_top_max", "must be >= gap_top_min"));
        }
        if self.gap_top_max + self.pipe_gap > self.ground_y {
            return Err(invalid(
                "pipe_gap",
                format!(
                    "gap_top_max + pipe_gap = {} reaches the ground at {}: the gap must fit on screen",
                    self.gap_top_max + self.pipe_gap,
                    self.ground_y
                ),
            ));
        }
        if self.bird_start_y + self.bird_height >= self.ground_y - 1.0 || self.bird_start_y < 0.0 {
            return Err(invalid(
                "bird_start_y",
                "the bird must start on screen above the ground",
            ));
        }
        if self.pipe_spacing < self.pipe_width {
            return Err(invalid("pipe_spacing", "must be at least pipe_width"));
        }
        if self.initial_pipes == 0 || self.initial_pipes as usize > MAX_PIPES {
            return Err(invalid(
                "initial_pipes",
                format!("must be in 1..={MAX_PIPES}"),
            ));
        }
        let on_screen = (((self.spawn_x.max(self.screen_width) + self.pipe_width)
            / self.pipe_spacing)
            .ceil() as usize)
            .saturating_add(2);
        if on_screen > MAX_PIPES {
            return Err(invalid(
                "pipe_spacing",
                format!("too small: more than {MAX_PIPES} pipes would be on screen"),
            ));
        }
        // The bird must be able to climb from the lowest gap to the highest one between two
        // pipes: flapping every frame rises |flap_velocity| px per frame (a thrust at least
        // that). A path restarts at each flap, so its fastest climb is flapping every j
        // frames, for the j ≤ its length whose first j moves rise most per frame (a path that
        // starts gently climbs faster left to run than cut short); waiting past its end only
        // adds a fall.
        let frames_between = (self.pipe_spacing - self.pipe_width) / self.pipe_speed;
        let (per_frame, field, how) = match self.flap_mode {
            FlapMode::Path => (
                fastest_path_climb(&self.flap_path),
                "flap_path",
                "as often as it can",
            ),
            _ => (-self.flap_velocity, "flap_velocity", "every frame"),
        };
        let climb = per_frame * frames_between;
        if climb < self.gap_top_max - self.gap_top_min {
            return Err(invalid(
                field,
                format!(
                    "a bird flapping {how} climbs only {climb:.1} px between pipes, less than the gap range {}",
                    self.gap_top_max - self.gap_top_min
                ),
            ));
        }
        // A spawn needs the first pipe inside (screen_width − 2·pipe_spacing, … + pipe_speed]
        // before it is removed at x < −pipe_width; beyond this no pipe comes after the first ones.
        let widest = (self.screen_width + self.pipe_width + self.pipe_speed) / 2.0;
        if self.pipe_spawn == PipeSpawn::Spawn && self.pipe_spacing >= widest {
            return Err(invalid(
                "pipe_spacing",
                format!(
                    "with pipe_spawn = \"spawn\" a new pipe comes when the first reaches screen_width - 2 * pipe_spacing, which must lie right of -pipe_width, where it is removed: here pipe_spacing < {} (pipe_spawn = \"recycle\" has no such limit), got {}",
                    shown_number(widest),
                    shown_number(self.pipe_spacing)
                ),
            ));
        }
        if self.pipe_spawn == PipeSpawn::Recycle && self.spawn_x < self.screen_width {
            return Err(invalid(
                "spawn_x",
                "recycled pipes must reappear off screen (>= screen_width)",
            ));
        }
        // Last, as it runs the pipes, which needs every check above. Enough passes for the
        // initial pipes to go and the spawning to settle into its cycle.
        let passes = self.initial_pipes + 2 * MAX_PIPES as u32;
        if let Err(passed) = longest_wait_for_a_pipe(self, passes, MAX_FRAMES_PER_PIPE) {
            return Err(invalid(
                "pipe_speed, pipe_spacing, first_pipe_x, spawn_x",
                format!(
                    "after {passed} pipes the bird would wait more than {MAX_FRAMES_PER_PIPE} frames for the next one: pipes must keep coming and reach the bird"
                ),
            ));
        }
        Ok(())
    }
}

/// The fastest a bird can climb with a path flap, px per frame: flapping every `j` frames
/// repeats the path's first `j` moves, so the best `j` rises `max_j −(p_0 + … + p_{j−1}) / j`.
fn fastest_path_climb(path: &[f64]) -> f64 {
    let mut rise = 0.0;
    let mut fastest = f64::NEG_INFINITY;
    for (j, step) in path.iter().enumerate() {
        rise -= step;
        fastest = fastest.max(rise / (j + 1) as f64);
    }
    fastest
}

/// A number as an error shows it: as written where it is short, in scientific notation where
/// it is far from 1 (a 1e308 in a physics file or a flag is 309 digits as `{}` prints it, and
/// a 1e-300 is 301).
pub fn shown_number(x: f64) -> String {
    let far = x.abs() >= 1e9 || (x != 0.0 && x.abs() < 1e-6);
    if x.is_finite() && far {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Preset;

    #[test]
    fn a_path_climbs_fastest_when_flapped_at_its_best_rate() {
        // A gentle start: flapping every frame repeats the 1 px move, every third frame the
        // first three moves, 9 px in 3 frames.
        assert_eq!(fastest_path_climb(&[-1.0, -3.0, -5.0, -2.0]), 3.0);
        assert_eq!(
            fastest_path_climb(&[-5.5, -8.5, -10.0, -10.0, -8.5, -5.5]),
            8.5
        );
        assert_eq!(fastest_path_climb(&[-4.0, 1.0]), 4.0);
        // A 60 fps path that starts at 0.46 px a frame climbs 34 px flapped every frame, but
        // is a playable world flapped at its best rate.
        let moves = [-0.46, -1.36, -2.21, -2.97, -3.62, -4.13, -4.48, -4.66];
        let rules = Rules {
            flap_mode: crate::FlapMode::Path,
            flap_path: moves.iter().chain(moves.iter().rev()).copied().collect(),
            pipe_speed: 1.24,
            ..Preset::Dqn.rules()
        };
        if let Err(error) = rules.validate() {
            panic!("refused: {error}");
        }
    }

    #[test]
    fn the_wait_for_a_pipe_is_its_distance_over_the_speed() {
        // dqn: the first pipe's middle (288 + 26) meets the bird's (57 + 17) after 240 px at
        // 4 px a frame, on frame 61; later ones every 144 / 4 = 36. slow-wide: on frame 121 at
        // 2 px a frame, then every 400 / 2 = 200.
        let cases = [(Preset::Dqn, 61, Err(0)), (Preset::SlowWide, 200, Err(1))];
        for (preset, longest, one_short) in cases {
            let rules = preset.rules();
            assert_eq!(
                longest_wait_for_a_pipe(&rules, 20, 1000),
                Ok(longest),
                "{preset}"
            );
            assert_eq!(
                longest_wait_for_a_pipe(&rules, 20, longest - 1),
                one_short,
                "{preset}"
            );
        }
    }
}
