//! Plays seeded games and prints the decisions before each crash (for diagnosing the planner).
//! `cargo run --release -p planner --example crashes -- PHYSICS.toml GAMES SAMPLES [CAP]`
//! The planner runs improved mode, with any fields of `planner::Options` given as a JSON
//! object in the environment variable `OPTS` (e.g. `OPTS='{"pilot":0.0}'`).

use flappy::agents::Agent;
use flappy::{Env, Limits, Preset, Rules};
use planner::agent::{PbAgent, UniformPrior};
use planner::{Budget, Decision, Options};
use std::sync::{Arc, Mutex};

/// Improved mode patched by `$OPTS`.
fn options() -> Options {
    let mut value = serde_json::to_value(Options::improved()).unwrap();
    if let Ok(patch) = std::env::var("OPTS") {
        let patch: serde_json::Value = serde_json::from_str(&patch).expect("OPTS: a JSON object");
        for (k, v) in patch.as_object().expect("OPTS: a JSON object") {
            value[k] = v.clone();
        }
    }
    serde_json::from_value(value).expect("OPTS: fields of planner::Options")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rules = match args.get(1).map(String::as_str) {
        None | Some("none") => Preset::Dqn.rules(),
        Some(path) => Rules::overlay_file(&Preset::Dqn.rules(), path.as_ref()).unwrap(),
    };
    let games: u64 = args.get(2).map_or(6, |s| s.parse().unwrap());
    let samples: u64 = args.get(3).map_or(256, |s| s.parse().unwrap());
    let cap: u32 = args.get(4).map_or(100, |s| s.parse().unwrap());
    for k in 0..games {
        let seed = flappy::game_seed(5, k);
        let log: Arc<Mutex<Vec<(Decision, f64)>>> = Arc::default();
        let sink_log = log.clone();
        let mut agent = PbAgent::new(
            "pb-uniform",
            Box::new(UniformPrior { alpha0: 1.0 }),
            options(),
            Budget::Samples(samples),
        )
        .with_sink(Box::new(move |d, o| {
            sink_log.lock().unwrap().push((d.clone(), o.velocity()))
        }));
        let mut env = Env::new(
            rules.clone(),
            Limits {
                max_score: Some(cap),
                max_frames: None,
            },
        );
        let (mut obs, _) = env.reset(seed);
        agent.reset(seed, &obs);
        let mut history = Vec::new();
        loop {
            let a = agent.act(&obs, None);
            let true_v = env.bird_velocity();
            let s = env.step(a);
            history.push((obs, a, true_v));
            if s.terminated || s.truncated {
                println!(
                    "game {k}: score {} frames {} crash {:?}",
                    s.info.score, s.info.frames, s.info.crash
                );
                if s.terminated {
                    let log = log.lock().unwrap();
                    let n = history.len();
                    println!("{}", agent.observer().model());
                    let last: usize =
                        std::env::var("LAST").map_or(22, |s| s.parse().expect("LAST: a number"));
                    for i in n.saturating_sub(last)..n {
                        let (o, a, v) = &history[i];
                        let (d, ov) = &log[i];
                        let pipe = o.pipes().iter().find(|p| p.x + p.width > o.bird.x);
                        println!(
                            "  t{i:5} y {:7.2} v {:6.2} (seen {:6.2}) a {} | next pipe x {:6.1} gap {:5.1}..{:5.1} | h {:2} surv {:?}/{:?} fb {} best {} kept {}",
                            o.bird.y,
                            v,
                            ov,
                            a.index(),
                            pipe.map_or(f64::NAN, |p| p.x),
                            pipe.map_or(f64::NAN, |p| p.gap_top),
                            pipe.map_or(f64::NAN, |p| p.gap_bottom),
                            d.horizon,
                            d.survivors_by_first,
                            d.trials_by_first,
                            d.fell_back as u8,
                            d.plan.len(),
                            d.kept.len(),
                        );
                    }
                    let last = s.obs;
                    println!("  final y {:.2}", last.bird.y);
                }
                break;
            }
            obs = s.obs;
        }
    }
}
