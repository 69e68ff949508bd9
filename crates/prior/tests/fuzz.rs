//! Datasets and checkpoints from a hostile or damaged disk: mutated files must load or give an
//! error, never panic, and a dataset that loads must be usable for training pairs.

use flappy::agents::{Agent, RandomAgent};
use flappy::{Limits, Preset};
use prior::checkpoint;
use prior::dataset::Dataset;
use proptest::prelude::*;
use std::sync::OnceLock;

/// A small valid recording, as JSON.
fn dataset_json() -> &'static [u8] {
    static JSON: OnceLock<Vec<u8>> = OnceLock::new();
    JSON.get_or_init(|| {
        let make = || Box::new(RandomAgent::new(0.1)) as Box<dyn Agent>;
        let limits = Limits {
            max_score: None,
            max_frames: Some(40),
        };
        let ds = Dataset::collect(&make, &Preset::Dqn.rules(), limits, 80, 3, |_| {});
        serde_json::to_vec(&ds).unwrap()
    })
}

/// The shipped checkpoint's first bytes (its header and the start of the weights).
fn checkpoint_head() -> &'static [u8] {
    static HEAD: OnceLock<Vec<u8>> = OnceLock::new();
    HEAD.get_or_init(|| {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/prior-default.safetensors"
        );
        let bytes = std::fs::read(path).unwrap();
        bytes[..bytes.len().min(8192)].to_vec()
    })
}

fn mutate(bytes: &[u8], at: usize, kind: u8, insert: &[u8]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    let at = at % out.len().max(1);
    match kind % 3 {
        0 => out[at] = insert.first().copied().unwrap_or(0xff),
        1 => out.truncate(at),
        _ => out.splice(at..at, insert.iter().copied()).for_each(drop),
    }
    out
}

fn interesting() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        Just(b"4294967295".to_vec()),
        Just(b"-1".to_vec()),
        Just(b"1e400".to_vec()),
        Just(b"null".to_vec()),
        Just(b"\"".to_vec()),
        Just(vec![0xff, 0xfe]),
        proptest::collection::vec(any::<u8>(), 0..8),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn mutated_datasets_load_or_are_refused(
        at in 0usize..100_000, kind in 0u8..3, insert in interesting(),
    ) {
        let dir = std::env::temp_dir().join(format!("pbbot-fuzz-ds-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("d.json");
        std::fs::write(&path, mutate(dataset_json(), at, kind, &insert)).unwrap();
        if let Ok(ds) = Dataset::load(&path) {
            // A dataset that loads is one training can use.
            let _ = ds.targets(5);
            let _ = ds.content_hash();
        }
    }

    #[test]
    fn mutated_checkpoint_headers_are_read_or_refused(
        at in 0usize..8192, kind in 0u8..3, insert in interesting(),
    ) {
        let bytes = mutate(checkpoint_head(), at, kind, &insert);
        let _ = checkpoint::read_meta(&bytes, "fuzz.safetensors");
    }
}

#[test]
fn a_recording_that_starts_at_a_huge_game_number_is_refused_not_allocated() {
    let dir = std::env::temp_dir().join(format!("pbbot-fuzz-game-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("d.json");
    let mut v: serde_json::Value = serde_json::from_slice(dataset_json()).unwrap();
    let frames = v["frames"].as_array_mut().unwrap();
    frames.truncate(1);
    frames[0]["game"] = serde_json::json!(u32::MAX);
    std::fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
    let Err(e) = Dataset::load(&path) else {
        panic!("must be refused");
    };
    assert!(e.to_string().contains("game 0"), "{e}");
}
