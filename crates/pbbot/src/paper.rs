//! `pbbot experiment`: the paper's figures, sharded and resumable (see the experiment crate).

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use experiment::{Bars, Reporter, Settings, Shard};
use std::path::PathBuf;

#[derive(Args)]
pub struct ExperimentArgs {
    #[command(subcommand)]
    pub command: ExperimentCommand,
}

#[derive(Subcommand)]
pub enum ExperimentCommand {
    /// Run the paper's experiments (Fig. 2, 3(a), 3(a′), 3(b), 3(c)) and write report.md.
    Paper(PaperArgs),
    /// Combine the folders of `--shard` runs and write the tables, charts and report.
    Merge(MergeArgs),
}

#[derive(Args)]
pub struct PaperArgs {
    /// A pipeline check in a few minutes: 2 games per setting, games capped at 2 pipes.
    #[arg(long)]
    pub quick: bool,
    /// Output folder.
    #[arg(long, default_value = "results/paper")]
    pub out: PathBuf,
    /// Games per setting [default: 20, quick: 2].
    #[arg(long)]
    pub games: Option<u64>,
    /// Games end after this many pipes [default: 20, quick: 2].
    #[arg(long)]
    pub max_score: Option<u32>,
    /// ε values in ms, comma-separated [default: 1.5,5,10,20,30,40].
    #[arg(long, value_delimiter = ',')]
    pub epsilons: Option<Vec<f64>>,
    /// N values, comma-separated [default: 16,64,256,1024; quick: 16,64].
    #[arg(long, value_delimiter = ',')]
    pub samples: Option<Vec<u64>>,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// PB-CNN's prior.
    #[arg(long, default_value = crate::cli::DEFAULT_PRIOR)]
    pub prior: PathBuf,
    /// The A3C model (trained into the output folder if missing).
    #[arg(long, default_value = crate::cli::DEFAULT_A3C)]
    pub a3c_model: PathBuf,
    /// Frames to train A3C for if its model is missing [default: 120M, quick: 200k].
    #[arg(long)]
    pub a3c_frames: Option<u64>,
    /// Play only slice i of n of the (setting, game) grid, e.g. 0/4; merge the folders after.
    #[arg(long)]
    pub shard: Option<String>,
    /// Worker threads (default: all cores; each plays one game at a time).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Args)]
pub struct MergeArgs {
    /// Shard output folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the merged results, charts and report go.
    #[arg(long, default_value = "results/paper")]
    pub out: PathBuf,
}

fn settings(a: &PaperArgs) -> Settings {
    let mut s = if a.quick {
        Settings::quick()
    } else {
        Settings::paper()
    };
    if let Some(g) = a.games {
        s.games = g;
    }
    if let Some(m) = a.max_score {
        s.max_score = m;
    }
    if let Some(e) = &a.epsilons {
        s.epsilons_ms = e.clone();
    }
    if let Some(n) = &a.samples {
        s.sample_budgets = n.clone();
    }
    if let Some(f) = a.a3c_frames {
        s.a3c_frames = f;
    }
    s.seed = a.seed;
    s.prior = a.prior.clone();
    s.a3c_model = a.a3c_model.clone();
    s
}

fn print_written(paths: &[PathBuf], out: &std::path::Path) {
    println!(
        "wrote {} files; the report is {}",
        paths.len(),
        out.join("report.md").display()
    );
    for p in paths
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
    {
        println!("  chart: {}", p.display());
    }
}

fn paper(a: PaperArgs) -> Result<()> {
    let s = settings(&a);
    crate::cli::check_count("--games", s.games, 10_000)?;
    if let Some(f) = a.a3c_frames {
        crate::cli::check_count("--a3c-frames", f, 1_000_000_000)?;
    }
    for &ms in &s.epsilons_ms {
        if !(ms.is_finite() && ms > 0.0 && ms <= crate::cli::MAX_BUDGET_MS) {
            bail!(
                "--epsilons must be positive milliseconds up to {}, got {ms}",
                crate::cli::MAX_BUDGET_MS
            );
        }
    }
    for &n in &s.sample_budgets {
        crate::cli::check_count("--samples", n, crate::cli::MAX_BUDGET_SAMPLES)?;
    }
    let shard = match &a.shard {
        Some(x) => Shard::parse(x).map_err(anyhow::Error::msg)?,
        None => Shard::all(),
    };
    let bars = Bars::new(a.quiet);
    let start = std::time::Instant::now();
    let run = || experiment::run(&s, &a.out, shard, &bars);
    let used = match a.threads {
        None => run(),
        Some(n) if n == 0 || n > crate::cli::MAX_THREADS => bail!(
            "--threads must be between 1 and {}, got {n}",
            crate::cli::MAX_THREADS
        ),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(run),
    }
    .map_err(anyhow::Error::msg)?;
    bars.say(&format!("played in {:.0} s", start.elapsed().as_secs_f64()));
    if shard.count > 1 {
        println!(
            "shard {}/{} done in {}; combine all shards with: pbbot experiment merge DIR... --out DIR",
            shard.index,
            shard.count,
            a.out.display()
        );
        return Ok(());
    }
    let written = experiment::finish(&used, &a.out).map_err(anyhow::Error::msg)?;
    print_written(&written, &a.out);
    Ok(())
}

fn merge(a: MergeArgs) -> Result<()> {
    let s = experiment::merge(&a.dirs, &a.out).map_err(anyhow::Error::msg)?;
    let written = experiment::finish(&s, &a.out).map_err(anyhow::Error::msg)?;
    print_written(&written, &a.out);
    Ok(())
}

pub fn experiment(a: ExperimentArgs) -> Result<()> {
    match a.command {
        ExperimentCommand::Paper(p) => paper(p),
        ExperimentCommand::Merge(m) => merge(m),
    }
}
