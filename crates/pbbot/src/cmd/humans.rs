//! `pbbot humans`: the human baseline recorded by `pbbot watch`.

use crate::args::{HumansArgs, HumansCommand};
use anyhow::{Context, Result, bail};

pub(crate) fn run(a: HumansArgs) -> Result<()> {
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
