//! `pbbot watch` (the web viewer) and `pbbot humans` (the human baseline it records).

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use std::net::TcpListener;
use std::path::PathBuf;

/// Where human games go by default.
pub const DEFAULT_HUMANS: &str = "results/humans.jsonl";

#[derive(Args)]
pub struct WatchArgs {
    /// The agent the page starts with: pb-cnn, pb-uniform, a3c or human.
    #[arg(long, default_value = "pb-cnn")]
    pub agent: String,
    /// Address to bind (127.0.0.1 keeps it local; 0.0.0.0 shares it on the network).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// Port (0 picks a free one).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Rule preset.
    #[arg(long, default_value = "dqn")]
    pub preset: String,
    /// PB-CNN's prior.
    #[arg(long, default_value = crate::cli::DEFAULT_PRIOR)]
    pub prior: PathBuf,
    /// The A3C model.
    #[arg(long, default_value = crate::cli::DEFAULT_A3C)]
    pub model: PathBuf,
    /// Human games are appended here (JSON lines).
    #[arg(long, default_value = DEFAULT_HUMANS)]
    pub humans: PathBuf,
    /// Log every request.
    #[arg(long)]
    pub verbose: bool,
}

pub fn watch(a: WatchArgs) -> Result<()> {
    if !["pb-cnn", "pb-uniform", "a3c", "human"].contains(&a.agent.as_str()) {
        bail!(
            "unknown agent `{}` (pb-cnn, pb-uniform, a3c, human)",
            a.agent
        );
    }
    flappy::Preset::from_name(&a.preset)?;
    // Missing models only remove their agents from the menu.
    let cnn = match prior::CnnPrior::load(&a.prior) {
        Ok(c) => Some(c),
        Err(e) => {
            eprintln!("note: pb-cnn unavailable: {e}");
            None
        }
    };
    let a3c = match a3c::agent::Policy::load(&a.model) {
        Ok(p) => Some(p),
        Err(e) => {
            eprintln!("note: a3c unavailable: {e}");
            None
        }
    };
    let players = viewer::session::Players { cnn, a3c };
    if !players.available().contains(&a.agent.as_str()) {
        bail!("agent `{}` is unavailable: its model did not load", a.agent);
    }
    let listener = TcpListener::bind((a.host.as_str(), a.port))
        .with_context(|| format!("cannot listen on {}:{}", a.host, a.port))?;
    let addr = listener.local_addr()?;
    println!("pbbot watch: open http://{addr}/ (Ctrl-C to stop)");
    let server = viewer::Server::new(
        viewer::Config {
            preset: a.preset,
            humans_file: a.humans,
            default_agent: a.agent,
            log: a.verbose,
        },
        players,
    );
    server.serve(listener);
    Ok(())
}

#[derive(Args)]
pub struct HumansArgs {
    #[command(subcommand)]
    pub command: HumansCommand,
}

#[derive(Subcommand)]
pub enum HumansCommand {
    /// Mean ± 95% CI, median and best of the recorded human games.
    Summary(HumansSummaryArgs),
}

#[derive(Args)]
pub struct HumansSummaryArgs {
    /// The results file `pbbot watch` writes.
    #[arg(long, default_value = DEFAULT_HUMANS)]
    pub file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn humans(a: HumansArgs) -> Result<()> {
    let HumansCommand::Summary(s) = a.command;
    let (games, bad) = viewer::humans::read(&s.file)
        .with_context(|| format!("cannot read {}", s.file.display()))?;
    if games.is_empty() {
        bail!(
            "{} holds no human games yet (play some with pbbot watch --agent human)",
            s.file.display()
        );
    }
    let scores: Vec<f64> = games.iter().map(|g| f64::from(g.score)).collect();
    let (mean, ci) = experiment::stats::mean_ci(&scores);
    let median = experiment::stats::median(&scores);
    let best = games.iter().map(|g| g.score).max().unwrap_or(0);
    if s.json {
        let v = serde_json::json!({"games": games.len(), "mean": mean, "ci95": ci, "median": median, "max": best, "unreadable_lines": bad});
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{} human games in {}: mean {mean:.2} ± {ci:.2} (95% CI), median {median}, best {best}{}",
            games.len(),
            s.file.display(),
            if bad > 0 {
                format!(" ({bad} unreadable lines skipped)")
            } else {
                String::new()
            }
        );
    }
    Ok(())
}
