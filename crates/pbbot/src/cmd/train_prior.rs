//! `pbbot train-prior`: fit the CNN prior by MSE on next-Δ action counts, with progress and a loss curve.

use crate::args::{OptimizerArg, TrainPriorArgs, check_count};
use crate::ui::{bar, check_writable};
use anyhow::{Result, bail};
use files::atomic_write;
use indicatif::ProgressBar;
use prior::dataset::Dataset;
use prior::train::{LossPoint, OptimizerKind, Progress, TrainConfig, train};
use std::path::PathBuf;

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

pub(crate) fn run(a: TrainPriorArgs) -> Result<()> {
    if !(a.heldout > 0.0 && a.heldout < 1.0) {
        bail!(
            "--heldout must be a fraction in (0, 1), got {}: the held-out loss is how a prior is judged",
            a.heldout
        );
    }
    // Δ frames of future actions per target: beyond a minute of play it means nothing.
    check_count("--delta", a.delta as u64, 1800)?;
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
    check_writable([a.out.as_path(), path.as_path()])?;
    // A resumed run appends to its loss curve; one that cannot be read is an error rather
    // than a fresh curve written over it.
    let old = if a.resume {
        files::read_existing_text(&path, files::TEXT_LIMIT)
            .map_err(|e| anyhow::anyhow!("cannot resume the loss curve {}: {e}", path.display()))?
    } else {
        None
    };
    let csv = old.unwrap_or_else(|| "epoch,samples,train_loss,heldout_loss,wall_s\n".to_string());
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
