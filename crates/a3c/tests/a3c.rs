//! A3C: return arithmetic, gradients, the update's direction, checkpoints, determinism.

use a3c::checkpoint::{self, Loaded};
use a3c::conv::PixelNet;
use a3c::features::{FEATURES_LEN, PIXELS_LEN};
use a3c::mlp::Mlp;
use a3c::train::{Learner, NoHooks, Schedule, advantages, n_step_returns, train};
use a3c::{Batch, Config, LossCoefs, Network, ObsKind, OptimizerKind, softmax};
use flappy::Preset;

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn n_step_returns_and_advantages_by_hand() {
    // Three steps, cut by t_max, bootstrapped from V = 2: R₂ = 1 + 0.9·2 = 2.8,
    // R₁ = 0.1 + 0.9·2.8 = 2.62, R₀ = 0.1 + 0.9·2.62 = 2.458.
    let r = n_step_returns(&[0.1, 0.1, 1.0], 2.0, 0.9);
    for (got, want) in r.iter().zip([2.458, 2.62, 2.8]) {
        assert!(close(*got, want, 1e-6), "{r:?}");
    }
    // A crash: no bootstrap. R₁ = −1, R₀ = 0.1 − 0.9 = −0.8.
    let r = n_step_returns(&[0.1, -1.0], 0.0, 0.9);
    assert!(close(r[0], -0.8, 1e-6) && close(r[1], -1.0, 1e-6), "{r:?}");
    let a = advantages(&[2.458, 2.62, 2.8], &[2.0, 3.0, 2.8]);
    for (got, want) in a.iter().zip([0.458, -0.38, 0.0]) {
        assert!(close(*got, want, 1e-6), "{a:?}");
    }
    assert!(n_step_returns(&[], 5.0, 0.99).is_empty());
}

fn toy_batch(n: usize) -> Batch {
    let mut b = Batch::default();
    for k in 0..n {
        for i in 0..FEATURES_LEN {
            b.obs.push(((k * 7 + i * 3) % 11) as f32 / 11.0 - 0.4);
        }
        b.actions.push(k % 2);
        b.returns.push(0.5 + k as f32 * 0.3);
    }
    b
}

/// The loss the gradient is of, with the advantages held at their values under `fixed`.
fn loss(net: &Mlp, fixed: &Mlp, b: &Batch, c: LossCoefs) -> f64 {
    let mut total = 0.0;
    for k in 0..b.len() {
        let x = &b.obs[k * FEATURES_LEN..(k + 1) * FEATURES_LEN];
        let (logits, v) = net.forward(x);
        let (_, v_fixed) = fixed.forward(x);
        let p = softmax(&logits);
        let adv = f64::from(b.returns[k] - v_fixed);
        let h: f64 = -p
            .iter()
            .map(|&q| f64::from(q) * f64::from(q).ln())
            .sum::<f64>();
        let r_minus_v = f64::from(b.returns[k] - v);
        total += -f64::from(p[b.actions[k]]).ln() * adv
            + c.value_coef * 0.5 * r_minus_v * r_minus_v
            - c.entropy_beta * h;
    }
    total
}

#[test]
fn mlp_gradient_matches_finite_differences() {
    let net = Mlp::new(FEATURES_LEN, 8, 0.3, 7);
    let b = toy_batch(4);
    let c = LossCoefs {
        entropy_beta: 0.05,
        value_coef: 0.5,
    };
    let (grads, terms) = net.gradients(&b, c);
    assert_eq!(terms.steps, 4);
    assert!(terms.entropy > 0.0 && terms.value > 0.0);
    let eps = 1e-3f32;
    let mut checked = 0;
    for i in (0..net.params().len()).step_by(3) {
        let mut plus = net.params().to_vec();
        plus[i] += eps;
        let mut minus = net.params().to_vec();
        minus[i] -= eps;
        let up = Mlp::from_params(FEATURES_LEN, 8, plus).unwrap();
        let down = Mlp::from_params(FEATURES_LEN, 8, minus).unwrap();
        let numeric = (loss(&up, &net, &b, c) - loss(&down, &net, &b, c)) / (2.0 * f64::from(eps));
        assert!(
            (numeric - f64::from(grads[i])).abs() < 2e-3 * (1.0 + numeric.abs()),
            "weight {i}: numeric {numeric}, analytic {}",
            grads[i]
        );
        checked += 1;
    }
    assert!(checked > 50);
}

fn flap_probability(net: &impl Network, obs: &[f32]) -> f32 {
    softmax(&net.forward(obs).0)[1]
}

#[test]
fn one_update_makes_a_rewarded_action_likelier_and_a_punished_one_rarer() {
    let config = Config {
        optimizer: OptimizerKind::Rmsprop,
        entropy_beta: 0.0,
        ..Config::default()
    };
    let c = LossCoefs {
        entropy_beta: 0.0,
        value_coef: 0.5,
    };
    let obs: Vec<f32> = (0..FEATURES_LEN).map(|i| i as f32 / 20.0).collect();
    for (return_, should_rise) in [(10.0f32, true), (-10.0, false)] {
        let mut net = Mlp::new(FEATURES_LEN, 16, 0.5, 3);
        let mut opt = net.optimizer(&config);
        let before = flap_probability(&net, &obs);
        let batch = Batch {
            obs: obs.clone(),
            actions: vec![1],
            returns: vec![return_],
        };
        let (g, _) = net.gradients(&batch, c);
        net.apply(&mut opt, g, 1e-3);
        let after = flap_probability(&net, &obs);
        assert_eq!(
            after > before,
            should_rise,
            "R = {return_}: {before} → {after}"
        );
    }
}

#[test]
fn initial_policy_flaps_at_the_configured_rate() {
    let net = Mlp::new(FEATURES_LEN, 64, 0.1, 0);
    let obs = vec![0.3; FEATURES_LEN];
    let p = flap_probability(&net, &obs);
    assert!((p - 0.1).abs() < 0.02, "{p}");
}

fn tiny_config(workers: usize, seed: u64) -> Config {
    Config {
        frames: 20_000,
        workers,
        hidden: 16,
        seed,
        ..Config::default()
    }
}

fn run_features(config: &Config) -> Learner<Mlp> {
    let net = Mlp::new(
        FEATURES_LEN,
        config.hidden,
        config.initial_flap_prob,
        config.seed,
    );
    let schedule = Schedule {
        log_every: 5_000,
        checkpoint_every: 10_000,
    };
    train(
        Learner::new(net, config),
        &Preset::Dqn.rules(),
        config,
        schedule,
        &mut NoHooks,
    )
    .unwrap()
}

#[test]
fn a_single_worker_run_is_reproducible_from_its_seed() {
    let a = run_features(&tiny_config(1, 11));
    let b = run_features(&tiny_config(1, 11));
    let c = run_features(&tiny_config(1, 12));
    assert_eq!(a.net, b.net);
    assert_eq!(a.state.frames, b.state.frames);
    assert_eq!(a.state.recent_scores, b.state.recent_scores);
    assert_ne!(a.net, c.net);
    assert!(a.state.frames >= 20_000 && a.state.episodes > 10);
    assert!(a.state.updates > 0);
}

#[test]
fn workers_share_the_frame_budget() {
    let l = run_features(&tiny_config(2, 1));
    // Each worker may finish its last rollout after the budget is reached: at most t_max over.
    assert!(l.state.frames >= 20_000 && l.state.frames <= 20_000 + 2 * 20);
}

#[test]
fn invalid_settings_are_refused_by_name() {
    for (config, flag) in [
        (
            Config {
                t_max: 0,
                ..Config::default()
            },
            "--t-max",
        ),
        (
            Config {
                gamma: 1.5,
                ..Config::default()
            },
            "--gamma",
        ),
        (
            Config {
                learning_rate: f64::NAN,
                ..Config::default()
            },
            "--learning-rate",
        ),
        (
            Config {
                initial_flap_prob: 1.0,
                ..Config::default()
            },
            "--initial-flap-prob",
        ),
    ] {
        let e = config.validate().unwrap_err().to_string();
        assert!(e.contains(flag), "{e}");
    }
}

#[test]
fn feature_checkpoint_round_trips_weights_optimizer_and_counters() {
    let config = tiny_config(1, 5);
    let learner = run_features(&config);
    let dir = std::env::temp_dir().join(format!("a3c-ckpt-{}", std::process::id()));
    let path = dir.join("f.safetensors");
    checkpoint::save_features(&learner, &config, &path).unwrap();
    assert!(checkpoint::sidecar_path(&path).exists());
    match checkpoint::load(&path).unwrap() {
        Loaded::Features(back, meta) => {
            assert_eq!(back.net, learner.net);
            assert_eq!(back.optimizer, learner.optimizer);
            assert_eq!(back.state, learner.state);
            assert_eq!(meta.config, config);
            assert_eq!(meta.obs, ObsKind::Features);
        }
        Loaded::Pixels(..) => panic!("loaded as pixels"),
    }
    // Truncated and foreign files are refused with a reason, not a panic.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = checkpoint::load(&cut).err().unwrap().to_string();
    assert!(e.contains("corrupt"), "{e}");
    let junk = dir.join("junk.safetensors");
    std::fs::write(&junk, b"not a model").unwrap();
    assert!(checkpoint::load(&junk).is_err());
    assert!(checkpoint::load(&dir.join("missing.safetensors")).is_err());
    // A weight matrix with the right number of elements in the wrong shape (transposed) is
    // refused too: it would load and play nonsense.
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let tensors: Vec<(String, Vec<usize>, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(name, view)| {
            let mut shape = view.shape().to_vec();
            if name == "fc1.weight" {
                shape.reverse();
            }
            (name, shape, view.data().to_vec())
        })
        .collect();
    let views: Vec<(String, safetensors::tensor::TensorView)> = tensors
        .iter()
        .map(|(n, shape, data)| {
            let v =
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), data)
                    .unwrap();
            (n.clone(), v)
        })
        .collect();
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let transposed = safetensors::serialize(views, header.metadata().clone()).unwrap();
    std::fs::write(&path, transposed).unwrap();
    let e = checkpoint::load(&path)
        .err()
        .expect("a transposed tensor must not load")
        .to_string();
    assert!(e.contains("fc1.weight"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn pixel_network_checkpoint_round_trips_its_outputs() {
    let config = Config {
        obs: ObsKind::Pixels,
        ..tiny_config(1, 2)
    };
    let learner = Learner::new(PixelNet::new(0.2, 2), &config);
    let obs: Vec<f32> = (0..PIXELS_LEN).map(|i| (i % 255) as f32 / 255.0).collect();
    let (logits, value) = learner.net.forward(&obs);
    let p = softmax(&logits)[1];
    assert!(p > 0.0 && p < 1.0);
    let dir = std::env::temp_dir().join(format!("a3c-pix-{}", std::process::id()));
    let path = dir.join("p.safetensors");
    checkpoint::save_pixels(&learner, &config, &path).unwrap();
    match checkpoint::load(&path).unwrap() {
        Loaded::Pixels(back, _) => {
            let (l2, v2) = back.net.forward(&obs);
            assert_eq!(logits, l2);
            assert_eq!(value, v2);
        }
        Loaded::Features(..) => panic!("loaded as features"),
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn pixel_gradients_move_the_policy_the_right_way() {
    let config = Config {
        obs: ObsKind::Pixels,
        optimizer: OptimizerKind::Adam,
        ..Config::default()
    };
    let mut net = PixelNet::new(0.5, 1);
    let mut opt = net.optimizer(&config);
    let obs: Vec<f32> = (0..PIXELS_LEN)
        .map(|i| ((i / 80) % 7) as f32 / 7.0)
        .collect();
    let before = flap_probability(&net, &obs);
    let batch = Batch {
        obs: obs.clone(),
        actions: vec![1],
        returns: vec![10.0],
    };
    let c = LossCoefs {
        entropy_beta: 0.0,
        value_coef: 0.5,
    };
    let (g, terms) = net.gradients(&batch, c);
    assert_eq!(terms.steps, 1);
    net.apply(&mut opt, g, 1e-4);
    let after = flap_probability(&net, &obs);
    assert!(after > before, "{before} → {after}");
}

#[test]
fn curve_rows_fall_on_their_frame_boundaries_whatever_the_timing() {
    struct Rows(Vec<a3c::train::CurvePoint>);
    impl a3c::train::Hooks<Mlp> for Rows {
        fn row(&mut self, p: &a3c::train::CurvePoint) {
            self.0.push(p.clone());
        }
    }
    let config = tiny_config(1, 4);
    let net = Mlp::new(
        FEATURES_LEN,
        config.hidden,
        config.initial_flap_prob,
        config.seed,
    );
    let mut rows = Rows(Vec::new());
    let schedule = Schedule {
        log_every: 5_000,
        checkpoint_every: 100_000,
    };
    let l = train(
        Learner::new(net, &config),
        &Preset::Dqn.rules(),
        &config,
        schedule,
        &mut rows,
    )
    .unwrap();
    let frames: Vec<u64> = rows.0.iter().map(|r| r.frames).collect();
    assert!(frames.len() == 4 || frames.len() == 5, "{frames:?}");
    for (k, f) in frames.iter().take(4).enumerate() {
        let boundary = 5_000 * (k as u64 + 1);
        assert!(*f >= boundary && *f < boundary + 20, "{frames:?}");
    }
    assert_eq!(*frames.last().unwrap(), l.state.frames);
    assert!(
        rows.0
            .iter()
            .all(|r| r.entropy > 0.0 && r.value_loss >= 0.0)
    );
}

#[test]
fn the_defaults_are_the_flags_defaults() {
    // One source: `Config::default()` is what `pbbot train-a3c` runs with no flags.
    let c = Config::default();
    assert_eq!(
        (c.t_max, c.frames, c.workers, c.hidden),
        (20, 20_000_000, 0, 64)
    );
    assert_eq!(
        (c.gamma, c.learning_rate, c.entropy_beta),
        (0.99, 2e-4, 0.01)
    );
    assert!(c.validate().is_ok());
}
