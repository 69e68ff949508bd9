//! `pbbot demo`: PB-CNN and PB-Uniform in both planner modes, a table, a chart and a GIF.

use crate::args::{AgentArgs, DemoArgs, GameArgs, MAX_BUDGET_MS, WorldArgs, check_count};
use crate::games::play_logged;
use crate::ui::print_table;
use anyhow::{Result, bail};
use planner::Mode;

pub(crate) fn run(a: DemoArgs) -> Result<()> {
    if !(a.gif_seconds.is_finite() && a.gif_seconds > 0.0 && a.gif_seconds <= 600.0) {
        bail!("--gif-seconds must be a positive number of seconds up to 600");
    }
    check_count("--games", a.games, 1000)?;
    if !(a.budget_ms.is_finite() && a.budget_ms > 0.0 && a.budget_ms <= MAX_BUDGET_MS) {
        bail!(
            "--budget-ms must be a positive number of milliseconds up to {MAX_BUDGET_MS}, got {}",
            flappy::shown_number(a.budget_ms)
        );
    }
    let game = GameArgs {
        world: WorldArgs {
            preset: "dqn".into(),
            physics: None,
        },
        max_score: Some(a.max_score),
        max_frames: None,
    };
    println!(
        "pbbot demo: {} seeded games per row on the dqn rules, score cap {}, ε = {} ms per decision",
        a.games, a.max_score, a.budget_ms
    );
    let mut rows = Vec::new();
    let mut best: Option<(u32, u64, Vec<flappy::Action>, String)> = None;
    for (agent, mode) in [
        ("random:0.1", Mode::Improved),
        ("pb-uniform", Mode::Paper),
        ("pb-cnn", Mode::Paper),
        ("pb-uniform", Mode::Improved),
        ("pb-cnn", Mode::Improved),
    ] {
        let args = AgentArgs::parse_agent(agent, mode, a.budget_ms);
        let (summary, logs) = play_logged(&game, &args, a.games, 0)?;
        for (g, log) in summary.games.iter().zip(logs) {
            if best.as_ref().is_none_or(|b| g.score > b.0) {
                let label = format!(
                    "{} ({})",
                    summary.agent,
                    summary.mode.clone().unwrap_or_default()
                );
                best = Some((g.score, g.seed, log, label));
            }
        }
        rows.push(summary);
    }
    print_table(&rows);
    let bars: Vec<experiment::charts::Bar> = rows
        .iter()
        .map(|r| {
            let label = match &r.mode {
                Some(m) => format!("{} ({m})", r.agent),
                None => r.agent.clone(),
            };
            (label, r.mean_score, r.ci95)
        })
        .collect();
    let charts = experiment::charts::bar_chart(
        &a.out.join("demo"),
        &format!(
            "pbbot demo: mean score, {} games, ε = {} ms, cap {}",
            a.games, a.budget_ms, a.max_score
        ),
        "mean score ± 95% CI",
        &bars,
    )?;
    println!("chart: {}", charts[0].display());
    if let Some((score, seed, log, label)) = best {
        let path = a.out.join("best-game.gif");
        let options = experiment::gif::GifOptions {
            max_frames: (a.gif_seconds * 30.0).round() as usize,
            ..Default::default()
        };
        experiment::gif::write_replay(&game.rules()?, seed, &log, &path, options)?;
        println!(
            "GIF of the best game ({label}, score {score}, seed {seed}; first {} s): {}",
            a.gif_seconds,
            path.display()
        );
    }
    Ok(())
}
