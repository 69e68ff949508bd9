//! Physics files from a hostile or careless user: random and mutated TOML must give a value or
//! an error, never a panic, and rules that pass validation must be playable.

use flappy::{Action, Env, Limits, Preset, Rules};
use proptest::prelude::*;

/// Plays a few hundred frames, flapping now and then: validated rules must not panic or hang.
fn plays(rules: Rules) {
    let mut env = Env::new(
        rules,
        Limits {
            max_score: None,
            max_frames: Some(300),
        },
    );
    for seed in 0..2 {
        env.reset(seed);
        for t in 0..300u32 {
            let step = env.step(if t % 9 == 0 {
                Action::Flap
            } else {
                Action::Idle
            });
            if step.terminated || step.truncated {
                break;
            }
        }
    }
}

fn overlay(text: &str) -> Result<Rules, flappy::RulesError> {
    Rules::overlay_toml(&Preset::Dqn.rules(), text, "fuzz.toml")
}

/// One mutation of a valid file: a byte replaced, a span cut, or text inserted.
fn mutate(text: &str, at: usize, kind: u8, insert: &str) -> String {
    let bytes = text.as_bytes();
    let at = at % bytes.len().max(1);
    let mut out = bytes.to_vec();
    match kind % 3 {
        0 => out[at] = insert.bytes().next().unwrap_or(b'9'),
        1 => out.truncate(at),
        _ => out.splice(at..at, insert.bytes()).for_each(drop),
    }
    String::from_utf8_lossy(&out).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_text_is_a_value_or_an_error(text in ".{0,200}") {
        if let Ok(rules) = overlay(&text) {
            plays(rules);
        }
    }

    #[test]
    fn mutated_physics_files_are_a_value_or_a_one_line_error(
        preset in 0..Preset::ALL.len(),
        at in 0usize..4000,
        kind in 0u8..3,
        insert in prop_oneof![
            Just("-1e308".to_string()),
            Just("nan".to_string()),
            Just("inf".to_string()),
            Just("0".to_string()),
            Just("[]".to_string()),
            Just("\"path\"".to_string()),
            Just("18446744073709551615".to_string()),
            "[ -~]{0,12}",
        ],
    ) {
        let text = Preset::ALL[preset].rules().to_toml();
        match overlay(&mutate(&text, at, kind, &insert)) {
            Ok(rules) => plays(rules),
            Err(e) => prop_assert!(!e.to_string().contains('\n'), "{e}"),
        }
    }

    #[test]
    fn extreme_values_of_every_number_are_a_value_or_an_error(
        field in 0usize..64,
        value in prop_oneof![
            Just(f64::MAX), Just(-f64::MAX), Just(1e-300), Just(-1e-300), Just(0.0),
            Just(1e9), Just(-1e9), -1000.0f64..1000.0,
        ],
    ) {
        let table: toml::Table = Preset::Dqn.rules().to_toml().parse().unwrap();
        let numeric: Vec<&String> = table
            .iter()
            .filter(|(_, v)| v.is_float() || v.is_integer())
            .map(|(k, _)| k)
            .collect();
        let key = numeric[field % numeric.len()];
        let text = if table[key].is_integer() {
            format!("{key} = {}", value as i64)
        } else {
            format!("{key} = {value:e}")
        };
        if let Ok(rules) = overlay(&text) {
            plays(rules);
        }
    }
}
