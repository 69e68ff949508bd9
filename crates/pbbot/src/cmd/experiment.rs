//! `pbbot experiment`: the paper's figures, sharded and resumable (see the experiment crate).

use crate::args::{
    ExperimentArgs, ExperimentCommand, MAX_BUDGET_MS, MAX_BUDGET_SAMPLES, MergeArgs, OracleArgs,
    PaperArgs, check_count, shipped,
};
use crate::ui::bar;
use anyhow::{Result, bail};
use experiment::{Reporter, Settings, Shard};
use indicatif::ProgressBar;
use std::path::PathBuf;
use std::sync::Mutex;

fn settings(a: &PaperArgs) -> Settings {
    let mut s = if a.quick {
        Settings::quick()
    } else {
        Settings::paper()
    };
    if let Some(g) = a.games {
        s.games = g;
    }
    // The default caps belong to the default ε values and cap.
    if let Some(m) = a.max_score {
        s.max_score = m;
        s.epsilon_caps.clear();
    }
    if let Some(e) = &a.epsilons {
        s.epsilons_ms = e.clone();
        s.epsilon_caps.clear();
    }
    if let Some(c) = &a.epsilon_caps {
        s.epsilon_caps = c.clone();
    }
    if let Some(n) = &a.samples {
        s.sample_budgets = n.clone();
    }
    if let Some(f) = a.a3c_frames {
        s.a3c_frames = f;
    }
    s.seed = a.seed;
    s.prior = shipped(&a.prior);
    s.a3c_model = shipped(&a.a3c_model);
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
    check_count("--games", s.games, 10_000)?;
    if let Some(f) = a.a3c_frames {
        check_count("--a3c-frames", f, 1_000_000_000)?;
    }
    for &ms in &s.epsilons_ms {
        if !(ms.is_finite() && ms > 0.0 && ms <= MAX_BUDGET_MS) {
            bail!(
                "--epsilons must be positive milliseconds up to {}, got {}",
                MAX_BUDGET_MS,
                flappy::shown_number(ms)
            );
        }
    }
    for &n in &s.sample_budgets {
        check_count("--samples", n, MAX_BUDGET_SAMPLES)?;
    }
    let shard = match &a.shard {
        Some(x) => Shard::parse(x)?,
        None => Shard::all(),
    };
    let bars = Bars::new(a.quiet);
    let start = std::time::Instant::now();
    let run = || experiment::run(&s, &a.out, shard, &bars);
    let used = crate::games::with_threads(a.threads, run)??;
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
    let written = experiment::finish(&used, &a.out)?;
    print_written(&written, &a.out);
    Ok(())
}

fn merge(a: MergeArgs) -> Result<()> {
    let s = experiment::merge(&a.dirs, &a.out)?;
    let written = experiment::finish(&s, &a.out)?;
    print_written(&written, &a.out);
    Ok(())
}

fn oracle(a: OracleArgs) -> Result<()> {
    let mut s = if a.quick {
        experiment::oracle::OracleSettings::quick()
    } else {
        experiment::oracle::OracleSettings::paper()
    };
    if let Some(n) = a.states {
        check_count("--states", n as u64, 100_000)?;
        s.states = n;
    }
    if let Some(n) = &a.samples {
        for &x in n {
            check_count("--samples", x, MAX_BUDGET_SAMPLES)?;
        }
        s.sample_budgets = n.clone();
    }
    s.horizon = a.horizon;
    s.seed = a.seed;
    s.prior = shipped(&a.prior);
    let bars = Bars::new(a.quiet);
    let start = std::time::Instant::now();
    let file = crate::games::with_threads(a.threads, || experiment::oracle::study(&s, &bars))??;
    let path = experiment::oracle::save(&file, &a.out)?;
    let written = experiment::write_oracle(&file, &a.out)?;
    println!(
        "{} states from {} games ({} decisive) in {:.0} s: wrote {} and {}",
        file.states,
        file.games,
        file.decisive,
        start.elapsed().as_secs_f64(),
        path.display(),
        written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "{:<34} {:>6} {:>8} {:>8} {:>10}  (all states)",
        "variant", "N", "wrong", "fatal", "fell back"
    );
    for r in file.rows.iter().filter(|r| r.states_of == "all") {
        println!(
            "{:<34} {:>6} {:>7.1}% {:>7.1}% {:>9.1}%",
            r.variant,
            r.samples,
            100.0 * r.wrong_rate(),
            100.0 * r.fatal_rate(),
            100.0 * r.fell_back as f64 / r.states.max(1) as f64
        );
    }
    Ok(())
}

pub(crate) fn run(a: ExperimentArgs) -> Result<()> {
    match a.command {
        ExperimentCommand::Paper(p) => paper(p),
        ExperimentCommand::Merge(m) => merge(m),
        ExperimentCommand::Oracle(o) => oracle(o),
    }
}

/// The experiment's progress on stderr: one bar per stage.
struct Bars {
    bar: Mutex<ProgressBar>,
    quiet: bool,
}

impl Bars {
    /// Visible bars unless `quiet`.
    fn new(quiet: bool) -> Bars {
        Bars {
            bar: Mutex::new(ProgressBar::hidden()),
            quiet,
        }
    }

    fn current(&self) -> std::sync::MutexGuard<'_, ProgressBar> {
        self.bar.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Reporter for Bars {
    fn stage(&self, stage: &str, todo: u64, skipped: bool) {
        if skipped {
            self.say(&format!("{stage}: up to date, skipped"));
            return;
        }
        let bar = if self.quiet {
            ProgressBar::hidden()
        } else {
            bar(
                todo,
                "{msg:>14} [{bar:30}] {pos}/{len} games {elapsed} (eta {eta})",
            )
        };
        bar.set_message(stage.to_string());
        *self.current() = bar;
    }
    fn cell(&self) {
        self.current().inc(1);
    }
    fn stage_done(&self) {
        self.current().finish_and_clear();
    }
    fn say(&self, line: &str) {
        if !self.quiet {
            eprintln!("{line}");
        }
    }
}
