//! What the commands show and write: progress bars, the results table, atomic file writes.

use crate::summary::Summary;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;

/// Writes `bytes` to `path` atomically ([`files::atomic_write`]), with the path in the error.
pub(crate) fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    files::atomic_write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// Checks that each of `paths` can be written ([`files::check_writable`]) before the work
/// whose results go there, with the path in the error.
pub(crate) fn check_writable<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Result<()> {
    for path in paths {
        files::check_writable(path).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// A progress bar of `len` steps drawn with `template` (indicatif's syntax).
pub(crate) fn bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

/// A progress bar over `len` games, labelled `what`.
pub(crate) fn games_bar(len: u64, what: &str) -> ProgressBar {
    let bar = bar(
        len,
        "{msg:>12} [{bar:30}] {pos}/{len} games, {elapsed} (eta {eta})",
    );
    bar.set_message(what.to_string());
    bar
}

/// The human-readable table for one or more summaries.
pub(crate) fn print_table(rows: &[Summary]) {
    println!(
        "{:<14} {:<9} {:<12} {:>6} {:>16} {:>7} {:>6} {:>10} {:>9} {:>10} {:>9}",
        "agent",
        "mode",
        "budget",
        "games",
        "mean ± 95% CI",
        "median",
        "max",
        "ms/dec",
        "prior ms",
        "samples",
        "survive"
    );
    for s in rows {
        println!(
            "{:<14} {:<9} {:<12} {:>6} {:>16} {:>7.1} {:>6} {:>10.3} {:>9.3} {:>10.1} {:>8.1}%",
            s.agent,
            s.mode.as_deref().unwrap_or("-"),
            s.budget.as_deref().unwrap_or("-"),
            s.games.len(),
            format!("{:.1} ± {:.1}", s.mean_score, s.ci95),
            s.median_score,
            s.max_score,
            s.mean_decision_ms,
            s.mean_prior_ms,
            s.mean_samples_per_decision,
            100.0 * s.mean_survivor_rate
        );
    }
}
