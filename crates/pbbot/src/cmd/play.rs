//! `pbbot play`: one game, with an optional decision trace, fitted model and GIF.

use crate::args::PlayArgs;
use crate::ui::{atomic_write, check_writable};
use anyhow::{Result, bail};
use flappy::agents::Agent;
use flappy::arena::play_game;
use planner::agent::PbAgent;
use std::io::Write;
use std::sync::{Arc, Mutex};

/// Plans shown per frame in `play --gif`.
const GIF_PLANS: usize = 16;

/// Each decision's recorded plans and the fitted pipe speed (px per frame) to draw them with.
type PlanLog = Arc<Mutex<Vec<(Vec<planner::record::Trajectory>, f64)>>>;

/// A PB agent that keeps each decision's recorded plans (for the GIF overlay), for the first
/// `frames` decisions only: the GIF shows no more, and a 1000-pipe game has 37,000.
struct PlanLogger {
    inner: PbAgent,
    log: PlanLog,
    frames: usize,
}

impl Agent for PlanLogger {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn needs_frames(&self) -> bool {
        self.inner.needs_frames()
    }
    fn reset(&mut self, seed: u64, first: &flappy::Observation) {
        self.inner.reset(seed, first);
    }
    fn act(
        &mut self,
        obs: &flappy::Observation,
        frames: Option<&flappy::render::FrameStack>,
    ) -> flappy::Action {
        let a = self.inner.act(obs, frames);
        let dx = self.inner.observer().model().pipe_speed.mean;
        let mut log = self.log.lock().unwrap_or_else(|e| e.into_inner());
        if log.len() < self.frames {
            log.push((self.inner.last_plans().to_vec(), dx));
        }
        a
    }
    fn stats(&self) -> flappy::agents::AgentStats {
        self.inner.stats()
    }
}

pub(crate) fn run(a: PlayArgs) -> Result<()> {
    let rules = a.game.rules()?;
    if a.gif_every == 0 {
        bail!("--gif-every must be at least 1");
    }
    if !(a.gif_seconds.is_finite() && a.gif_seconds > 0.0 && a.gif_seconds <= 600.0) {
        bail!("--gif-seconds must be a positive number of seconds up to 600");
    }
    let gif_frames = (a.gif_seconds * 30.0).round() as usize;
    check_writable(a.trace.iter().chain(&a.gif).map(|p| p.as_path()))?;
    let plan_log: PlanLog = Arc::default();
    let trace: Arc<Mutex<Vec<u8>>> = Arc::default();
    let model_text: Arc<Mutex<String>> = Arc::default();
    let mut agent: Box<dyn Agent> = if let Some(make) = a.agent.pb_maker()? {
        let sink_trace = trace.clone();
        let sink_model = model_text.clone();
        let want_trace = a.trace.is_some();
        let mut frame = 0u64;
        let agent = make().with_sink(Box::new(move |d, observer| {
            if want_trace {
                // What the bot saw when it decided, so a crash can be read from the trace alone.
                let seen = observer.last_observation();
                let line = serde_json::json!({
                    "frame": frame,
                    "decision": d,
                    "bird": seen.map(|o| o.bird),
                    "pipes": seen.map(|o| o.pipes()),
                    "velocity": observer.velocity(),
                    "model": observer.model(),
                });
                let mut t = sink_trace.lock().expect("trace lock");
                serde_json::to_writer(&mut *t, &line).expect("JSON to memory");
                t.push(b'\n');
            }
            frame += 1;
            *sink_model.lock().expect("model lock") = observer.model().to_string();
        }));
        if a.gif.is_some() {
            Box::new(PlanLogger {
                inner: agent.with_plan_recording(GIF_PLANS),
                log: plan_log.clone(),
                frames: gif_frames,
            })
        } else {
            Box::new(agent)
        }
    } else {
        a.agent.factory()?()
    };
    let mut flaps = 0u64;
    let mut actions = Vec::new();
    let result = play_game(
        agent.as_mut(),
        &rules,
        a.game.limits(),
        a.seed,
        |_, action, _| {
            flaps += action.index() as u64;
            actions.push(action);
        },
    );
    if let Some(path) = &a.gif {
        let plans = plan_log.lock().unwrap_or_else(|e| e.into_inner());
        let overlay = |frame: usize, env: &flappy::Env, img: &mut flappy::render::RgbImage| {
            if let Some((p, dx)) = plans.get(frame) {
                let r = env.rules();
                let bird = (
                    r.bird_x + r.bird_width / 2.0,
                    env.bird_y() + r.bird_height / 2.0,
                );
                let shifted: Vec<planner::record::Trajectory> = p
                    .iter()
                    .map(|t| planner::record::Trajectory {
                        ys: t
                            .ys
                            .iter()
                            .map(|y| y + (r.bird_height / 2.0) as f32)
                            .collect(),
                        ..t.clone()
                    })
                    .collect();
                experiment::gif::draw_plans(img, bird, *dx, &shifted);
            }
        };
        let options = experiment::gif::GifOptions {
            every: a.gif_every,
            max_frames: gif_frames,
            ..Default::default()
        };
        let n = experiment::gif::write_replay_with(
            &rules,
            a.seed,
            &actions,
            path,
            options,
            Some(&overlay),
        )?;
        println!("GIF: {} ({n} frames)", path.display());
    }
    if let Some(path) = &a.trace {
        atomic_write(path, &trace.lock().expect("trace lock"))?;
    }
    let s = result.stats;
    println!(
        "{}: score {} in {} frames ({} flaps), {}",
        agent.name(),
        result.score,
        result.frames,
        flaps,
        if result.crashed {
            "crashed"
        } else {
            "stopped by a limit"
        }
    );
    if s.decisions > 0 {
        println!(
            "decisions {}: {:.3} ms each, {:.1} samples, {:.1}% survived",
            s.decisions,
            s.mean_decision_ms(),
            s.mean_samples(),
            100.0 * s.survivor_rate()
        );
    }
    if a.show_model {
        println!("fitted model:\n{}", model_text.lock().expect("model lock"));
    }
    std::io::stdout().flush()?;
    Ok(())
}
