//! `collect`, `train-prior` and `prior`: the PB-CNN pipeline.

use crate::cli::{AgentArgs, GameArgs};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use prior::dataset::Dataset;
use prior::train::{LossPoint, OptimizerKind, Progress, TrainConfig, train};
use prior::{CnnPrior, atomic_write};
use std::path::PathBuf;

#[derive(Args)]
pub struct CollectArgs {
    #[command(flatten)]
    pub game: GameArgs,
    #[command(flatten)]
    pub agent: AgentArgs,
    /// Frames to record (whole games are kept, so slightly more may be written).
    #[arg(long, default_value_t = 10_000)]
    pub frames: usize,
    /// Output dataset (JSON, see `prior::dataset`).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

pub fn collect(a: CollectArgs) -> Result<()> {
    // 6.4 kB a frame: a million frames is 6.4 GB of dataset.
    crate::cli::check_count("--frames", a.frames as u64, 1_000_000)?;
    let rules = a.game.rules()?;
    let make = a.agent.factory()?;
    let progress = bar(
        a.frames as u64,
        "collect [{bar:30}] {pos}/{len} frames, {elapsed} (eta {eta})",
    );
    let ds = Dataset::collect(&*make, &rules, a.game.limits(), a.frames, a.seed, |n| {
        progress.set_position(n as u64)
    });
    progress.finish_and_clear();
    ds.save(&a.out)
        .with_context(|| format!("cannot write {}", a.out.display()))?;
    let games = ds.frames.last().map_or(0, |f| f.game + 1);
    let crashes = ds.frames.iter().filter(|f| f.crashed).count();
    println!(
        "wrote {} frames from {games} games ({crashes} crashes) by {} to {}",
        ds.frames.len(),
        ds.agent,
        a.out.display()
    );
    Ok(())
}

#[derive(Clone, Copy, ValueEnum)]
pub enum OptimizerArg {
    Sgd,
    Adam,
}

#[derive(Args)]
pub struct TrainArgs {
    /// Dataset from `pbbot collect`.
    #[arg(long, value_name = "FILE")]
    pub data: PathBuf,
    /// Checkpoint to write (safetensors; a `.json` sidecar is written beside it).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Δ: α counts the actions of the next Δ frames.
    #[arg(long, default_value_t = 20)]
    pub delta: usize,
    /// Epochs.
    #[arg(long, default_value_t = 8)]
    pub epochs: usize,
    /// Mini-batch size.
    #[arg(long, default_value_t = 32)]
    pub batch_size: usize,
    /// Learning rate.
    #[arg(long, default_value_t = 3e-4)]
    pub lr: f64,
    /// sgd (the paper) or adam.
    #[arg(long, value_enum, default_value = "adam")]
    pub optimizer: OptimizerArg,
    /// Fraction of games held out.
    #[arg(long, default_value_t = 0.1)]
    pub heldout: f64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Continue from the checkpoint at --out.
    #[arg(long)]
    pub resume: bool,
    /// Loss curve CSV [default: OUT with extension .loss.csv].
    #[arg(long, value_name = "FILE")]
    pub loss_csv: Option<PathBuf>,
}

struct Bars {
    bar: ProgressBar,
    csv: String,
    path: PathBuf,
}

impl Progress for Bars {
    fn batch(&mut self, epoch: usize, batch: usize, batches: usize, loss: f64) {
        self.bar.set_length(batches as u64);
        self.bar.set_position(batch as u64);
        self.bar
            .set_message(format!("epoch {epoch} loss {loss:.3}"));
    }
    fn epoch(&mut self, p: &LossPoint) {
        let line = format!(
            "epoch {:>3}: train loss {:.4}, held-out loss {:.4}, {:.0} s",
            p.epoch, p.train_loss, p.heldout_loss, p.wall_s
        );
        if self.bar.is_hidden() {
            eprintln!("{line}");
        } else {
            self.bar.println(line);
        }
        self.csv.push_str(&format!(
            "{},{},{},{},{:.3}\n",
            p.epoch, p.samples, p.train_loss, p.heldout_loss, p.wall_s
        ));
        if let Err(e) = atomic_write(&self.path, self.csv.as_bytes()) {
            self.bar.println(format!(
                "warning: cannot write {}: {e}",
                self.path.display()
            ));
        }
    }
}

pub fn train_prior(a: TrainArgs) -> Result<()> {
    if !(a.heldout > 0.0 && a.heldout < 1.0) {
        bail!(
            "--heldout must be a fraction in (0, 1), got {}: the held-out loss is how a prior is judged",
            a.heldout
        );
    }
    // Δ frames of future actions per target: beyond a minute of play it means nothing.
    crate::cli::check_count("--delta", a.delta as u64, 1800)?;
    let ds = Dataset::load(&a.data)?;
    let config = TrainConfig {
        delta: a.delta,
        epochs: a.epochs,
        batch_size: a.batch_size,
        learning_rate: a.lr,
        optimizer: match a.optimizer {
            OptimizerArg::Sgd => OptimizerKind::Sgd,
            OptimizerArg::Adam => OptimizerKind::Adam,
        },
        heldout_fraction: a.heldout,
        seed: a.seed,
    };
    let path = a
        .loss_csv
        .clone()
        .unwrap_or_else(|| a.out.with_extension("loss.csv"));
    let csv = match (a.resume, std::fs::read_to_string(&path)) {
        (true, Ok(old)) => old,
        _ => "epoch,samples,train_loss,heldout_loss,wall_s\n".to_string(),
    };
    let mut bars = Bars {
        bar: bar(1, "train  [{bar:30}] {pos}/{len} batches {msg} {elapsed}"),
        csv,
        path,
    };
    let pairs = ds.targets(a.delta).len();
    println!(
        "training on {} frames ({pairs} pairs with Δ = {}) from {}",
        ds.frames.len(),
        a.delta,
        a.data.display()
    );
    let start = std::time::Instant::now();
    let (_net, meta) = train(&ds, &config, &a.out, a.resume, &mut bars)?;
    bars.bar.finish_and_clear();
    println!(
        "wrote {} after {} epochs in {:.0} s: train loss {:.4}, held-out loss {:.4}; loss curve in {}",
        a.out.display(),
        meta.epochs_done,
        start.elapsed().as_secs_f64(),
        meta.train_loss,
        meta.heldout_loss,
        bars.path.display()
    );
    Ok(())
}

#[derive(Args)]
pub struct PriorArgs {
    /// The checkpoint.
    #[arg(long, value_name = "FILE", default_value = crate::cli::DEFAULT_PRIOR)]
    pub prior: PathBuf,
}

/// The paper's Figure 2 check: α on a frame where the bird must climb and one where it must
/// fall.
pub fn explain(a: PriorArgs) -> Result<()> {
    let mut cnn = CnnPrior::load(&a.prior)?;
    println!(
        "α = (flap, idle) from {} (paper: climb ≈ (3.6, 16.8), fall ≈ (0.7, 19.7))",
        a.prior.display()
    );
    for (label, stack) in prior::figure2::scenes() {
        let alpha = cnn.alpha_of(&stack);
        let (idle, flap) = (alpha[0], alpha[1]);
        println!(
            "{label}: α = ({flap:.2}, {idle:.2}), mean flap rate θ = {:.3}",
            flap / (flap + idle)
        );
    }
    Ok(())
}
