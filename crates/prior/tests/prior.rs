//! Dataset targets, the network, training, checkpoints.

use burn::prelude::*;
use flappy::agents::{Agent, FlapEvery, RandomAgent};
use flappy::render::{FRAME_LEN, FrameStack, STACK, render80};
use flappy::{Env, Limits, Preset};
use prior::CnnPrior;
use prior::checkpoint;
use prior::dataset::{Dataset, FrameRecord};
use prior::model::{PriorNet, input_tensor};
use prior::train::{LossPoint, OptimizerKind, Progress, TrainConfig, train};

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pbbot-prior-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn record(game: u32, t: u32, action: u8, crashed: bool) -> FrameRecord {
    FrameRecord {
        game,
        t,
        bird_y: 200.0,
        pipes: vec![[288.0, 120.0]],
        action,
        reward: 0.1,
        crashed,
    }
}

fn hand_made() -> Dataset {
    // game 0: actions 1 0 0 1 0 then a crash on the 6th step; game 1: 0 1 1 0 (no crash).
    let mut frames = vec![];
    for (t, a) in [1, 0, 0, 1, 0, 0].iter().enumerate() {
        frames.push(record(0, t as u32, *a, t == 5));
    }
    for (t, a) in [0, 1, 1, 0].iter().enumerate() {
        frames.push(record(1, t as u32, *a, false));
    }
    Dataset {
        format: prior::dataset::FORMAT.into(),
        version: prior::dataset::VERSION,
        preprocessing: prior::dataset::PREPROCESSING.into(),
        rules: Preset::Dqn.rules(),
        agent: "hand".into(),
        frames,
    }
}

#[test]
fn targets_count_the_next_delta_actions_and_skip_crashes() {
    let ds = hand_made();
    let t = ds.targets(3);
    // Game 0: windows starting at 0..=3 exist, but those containing the crashing frame 5
    // (starts 3) are left out: starts 0, 1, 2 remain. Game 1: starts 0 and 1.
    let got: Vec<(usize, [f32; 2])> = t.iter().map(|t| (t.frame, t.alpha)).collect();
    assert_eq!(
        got,
        vec![
            (0, [2.0, 1.0]),
            (1, [2.0, 1.0]),
            (2, [2.0, 1.0]),
            (6, [1.0, 2.0]),
            (7, [1.0, 2.0])
        ]
    );
    assert!(ds.targets(7).is_empty());
}

#[test]
fn stacks_match_play_time_framestack() {
    let rules = Preset::Dqn.rules();
    let make = || Box::new(FlapEvery::new(7)) as Box<dyn Agent>;
    let ds = Dataset::collect(&make, &rules, Limits::default(), 30, 3, |_| {});
    // Replay the first game and compare the stacks.
    let mut env = Env::new(rules.clone(), Limits::default());
    env.reset(flappy::game_seed(3, 0));
    let mut frame = [0u8; FRAME_LEN];
    render80(&env, &mut frame);
    let mut stack = FrameStack::default();
    stack.reset(&frame);
    let mut agent = FlapEvery::new(7);
    let mut scratch = Env::new(rules, Limits::default());
    for i in 0..10 {
        let mut want = vec![0u8; STACK * FRAME_LEN];
        stack.write_to(&mut want);
        let mut got = vec![0u8; STACK * FRAME_LEN];
        ds.stack(i, &mut scratch, &mut got);
        assert_eq!(got, want, "stack of frame {i}");
        let a = agent.act(&env.observation(), None);
        env.step(a);
        render80(&env, &mut frame);
        stack.push(&frame);
    }
}

#[test]
fn network_shapes_and_positive_alpha() {
    let device = Device::flex();
    let net = PriorNet::new(2, &device);
    let x = input_tensor(&vec![128u8; 3 * STACK * FRAME_LEN], 3, &device);
    let y = net.forward(x);
    assert_eq!(y.dims(), [3, 2]);
    let v: Vec<f32> = y.into_data().try_to_vec::<f32>().unwrap();
    assert!(v.iter().all(|a| *a > 0.0 && a.is_finite()), "{v:?}");
}

struct Quiet(Vec<LossPoint>);
impl Progress for Quiet {
    fn batch(&mut self, _: usize, _: usize, _: usize, _: f64) {}
    fn epoch(&mut self, p: &LossPoint) {
        self.0.push(p.clone());
    }
}

fn small_dataset() -> Dataset {
    let make = || Box::new(RandomAgent::new(0.15)) as Box<dyn Agent>;
    let rules = Preset::Dqn.rules();
    Dataset::collect(
        &make,
        &rules,
        Limits {
            max_score: None,
            max_frames: Some(60),
        },
        400,
        1,
        |_| {},
    )
}

#[test]
fn training_lowers_the_loss_and_checkpoints_round_trip() {
    let ds = small_dataset();
    let dir = tmp("train");
    let out = dir.join("p.safetensors");
    let config = TrainConfig {
        delta: 10,
        epochs: 3,
        batch_size: 16,
        learning_rate: 1e-3,
        optimizer: OptimizerKind::Adam,
        heldout_fraction: 0.2,
        seed: 5,
    };
    let mut log = Quiet(vec![]);
    let (_net, meta) = train(&ds, &config, &out, false, &mut log).unwrap();
    assert_eq!(meta.epochs_done, 3);
    assert_eq!(log.0.len(), 3);
    let first = log.0[0].train_loss;
    let last = log.0[2].train_loss;
    assert!(last < first * 0.8, "loss {first} → {last}");
    assert!(checkpoint::sidecar_path(&out).exists());

    // save → load gives bit-identical outputs
    let device = Device::flex();
    let (a, _) = checkpoint::load(&out, &device).unwrap();
    let (b, _) = checkpoint::load(&out, &device).unwrap();
    let x = || input_tensor(&vec![77u8; STACK * FRAME_LEN], 1, &device);
    let ya: Vec<f32> = a.forward(x()).into_data().try_to_vec().unwrap();
    let yb: Vec<f32> = b.forward(x()).into_data().try_to_vec().unwrap();
    assert_eq!(ya, yb);
    // A checkpoint with nothing held out (NaN loss, stored as null) loads too.
    let nan = dir.join("nan.safetensors");
    let nan_meta = checkpoint::Meta {
        heldout_loss: f64::NAN,
        ..meta.clone()
    };
    checkpoint::save(&a, &nan_meta, &nan).unwrap();
    assert!(
        checkpoint::load(&nan, &device)
            .unwrap()
            .1
            .heldout_loss
            .is_nan()
    );
    let dir2 = tmp("resave");
    let out2 = dir2.join("q.safetensors");
    checkpoint::save(&a, &meta, &out2).unwrap();
    let (c, meta2) = checkpoint::load(&out2, &device).unwrap();
    let yc: Vec<f32> = c.forward(x()).into_data().try_to_vec().unwrap();
    assert_eq!(ya, yc);
    // JSON carries the losses to within an ulp (serde_json's default float parsing).
    assert!((meta.heldout_loss - meta2.heldout_loss).abs() <= 1e-12 * meta.heldout_loss.abs());
    assert!((meta.train_loss - meta2.train_loss).abs() <= 1e-12 * meta.train_loss.abs());
    let no_losses = |m: &checkpoint::Meta| checkpoint::Meta {
        train_loss: 0.0,
        heldout_loss: 0.0,
        ..m.clone()
    };
    assert_eq!(no_losses(&meta), no_losses(&meta2));

    // The prior wrapper gives the same α.
    let mut p = CnnPrior::load(&out).unwrap();
    let mut stack = FrameStack::default();
    stack.reset(&[77u8; FRAME_LEN]);
    assert_eq!(p.alpha_of(&stack), ya);

    // Resuming a finished run trains no more.
    let (_n, m) = train(&ds, &config, &out, true, &mut Quiet(vec![])).unwrap();
    assert_eq!(m.epochs_done, 3);
}

#[test]
fn bad_model_files_are_rejected() {
    let dir = tmp("bad");
    let device = Device::flex();
    let missing = checkpoint::load(&dir.join("none.safetensors"), &device).unwrap_err();
    assert!(missing.to_string().contains("cannot access"), "{missing}");
    let junk = dir.join("junk.safetensors");
    std::fs::write(&junk, b"not a model at all").unwrap();
    assert!(
        checkpoint::load(&junk, &device)
            .unwrap_err()
            .to_string()
            .contains("corrupt")
    );

    // A real checkpoint, then truncated and with a wrong preprocessing tag.
    let good = dir.join("good.safetensors");
    let net = PriorNet::new(2, &device);
    let meta = checkpoint::Meta {
        format: checkpoint::FORMAT.into(),
        version: checkpoint::VERSION,
        architecture: prior::model::ARCHITECTURE.into(),
        preprocessing: prior::dataset::PREPROCESSING.into(),
        actions: 2,
        delta: 20,
        data_hash: "x".into(),
        training: serde_json::Value::Null,
        epochs_done: 0,
        train_loss: 0.0,
        heldout_loss: 0.0,
        git_revision: "test".into(),
    };
    checkpoint::save(&net, &meta, &good).unwrap();
    checkpoint::load(&good, &device).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let err = checkpoint::load(&cut, &device).unwrap_err().to_string();
    assert!(err.contains("corrupt"), "{err}");
    let other = dir.join("other.safetensors");
    checkpoint::save(
        &net,
        &checkpoint::Meta {
            preprocessing: "rgb84-v9".into(),
            ..meta.clone()
        },
        &other,
    )
    .unwrap();
    let err = checkpoint::load(&other, &device).unwrap_err().to_string();
    assert!(err.contains("preprocessing"), "{err}");

    // Wrong shapes: a network with 3 outputs saved under a 2-action header.
    let wide = dir.join("wide.safetensors");
    checkpoint::save(&PriorNet::new(3, &device), &meta, &wide).unwrap();
    let err = checkpoint::load(&wide, &device).unwrap_err().to_string();
    assert!(
        err.contains("does not match") || err.contains("corrupt"),
        "{err}"
    );
}

#[test]
fn bad_datasets_are_rejected() {
    let dir = tmp("ds");
    let ds = hand_made();
    let path = dir.join("d.json");
    ds.save(&path).unwrap();
    assert_eq!(Dataset::load(&path).unwrap(), ds);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 20]).unwrap();
    assert!(
        Dataset::load(&path)
            .unwrap_err()
            .to_string()
            .contains("corrupt or truncated")
    );
    let mut v = ds.clone();
    v.version = 99;
    v.save(&path).unwrap();
    assert!(
        Dataset::load(&path)
            .unwrap_err()
            .to_string()
            .contains("version 99")
    );
    let mut gap = ds.clone();
    gap.frames.remove(2);
    gap.save(&path).unwrap();
    assert!(
        Dataset::load(&path)
            .unwrap_err()
            .to_string()
            .contains("does not follow")
    );
}
