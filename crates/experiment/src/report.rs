//! Tables, charts and `report.md`: the paper's claims beside our numbers.

use crate::charts::{self, Series};
use crate::error::{invalid, io_error};
use crate::grid::{Settings, Stage};
use crate::run::read_stage;
use crate::summary::{SettingSummary, summarise};
use crate::{Error, survival};
use prior::figure2::{PAPER_CLIMB, PAPER_FALL, PAPER_HOVER_RATE};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The flappybird.io human average the paper quotes.
pub const HUMAN_AVERAGE: f64 = 11.27;

fn write(path: &Path, text: &str) -> Result<PathBuf, Error> {
    files::atomic_write(path, text.as_bytes())
        .map_err(|e| io_error!("cannot write {}: {e}", path.display()))?;
    Ok(path.to_path_buf())
}

/// A value that may lie beyond the cap: empty in CSV when it does.
fn optional(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| v.to_string())
}

fn csv_of(rows: &[&SettingSummary]) -> String {
    let mut s = String::from(
        "stage,agent,mode,budget_kind,budget,games,mean,ci95,median,max,capped,decision_ms,samples_per_decision,rmst,median_survival,median_low,median_high\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{:.4},{:.4},{},{},{},{:.4},{:.1},{:.4},{},{},{}",
            r.stage.name(),
            r.agent,
            r.mode,
            r.budget_kind,
            r.budget,
            r.games,
            r.mean,
            r.ci95,
            r.median,
            r.max,
            r.capped,
            r.decision_ms,
            r.samples_per_decision,
            r.rmst,
            optional(r.median_survival),
            optional(r.median_low),
            optional(r.median_high),
        );
    }
    s
}

fn series(rows: &[&SettingSummary]) -> Vec<Series> {
    let mut out: Vec<Series> = Vec::new();
    for r in rows {
        let name = format!("{} ({})", r.agent, r.mode);
        let point = (r.budget, r.mean, r.ci95);
        match out.iter_mut().find(|s| s.name == name) {
            Some(s) => s.points.push(point),
            None => out.push(Series {
                name,
                points: vec![point],
            }),
        }
    }
    for s in &mut out {
        s.points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

fn find<'a>(
    rows: &'a [SettingSummary],
    stage: Stage,
    agent: &str,
    mode: &str,
    budget: f64,
) -> Option<&'a SettingSummary> {
    rows.iter().find(|r| {
        r.stage == stage && r.agent == agent && r.mode == mode && (r.budget - budget).abs() < 1e-9
    })
}

/// One curve point of the A3C CSV: (frames, wall_s, mean score of the last 100).
fn a3c_curve(path: &Path) -> Vec<(f64, f64, f64)> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let frames = f.first()?.parse::<f64>().ok()?;
            let wall = f.get(1)?.parse::<f64>().ok()?;
            let mean = f.get(3)?.parse::<f64>().ok()?;
            mean.is_finite().then_some((frames, wall, mean))
        })
        .collect()
}

/// Scores of the human games in a `pbbot watch` results file (unreadable lines skipped).
fn human_scores(path: &Path) -> Vec<f64> {
    std::fs::read_to_string(path)
        .map(|t| {
            t.lines()
                .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
                .filter_map(|v| v.get("score").and_then(|s| s.as_f64()))
                .collect()
        })
        .unwrap_or_default()
}

fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{cores} cores, {cpu}")
}

/// "holds" if `a` scored more than every one of `others`; a tie where all reached the score
/// cap is called what it is.
/// Whether `a` outlives every one of `others`, from the survival tests (log-rank and paired
/// sign test at 5%; capped games censored), never from comparing capped means.
fn verdict(a: Option<&SettingSummary>, others: &[Option<&SettingSummary>], cap: u32) -> String {
    let Some(a) = a else { return "not run".into() };
    let others: Option<Vec<&SettingSummary>> = others.iter().copied().collect();
    let Some(others) = others else {
        return "not run".into();
    };
    let tests: Vec<survival::Comparison> = others
        .iter()
        .map(|o| survival::compare(&a.lifetimes, &o.lifetimes, f64::from(cap)))
        .collect();
    let ps = tests
        .iter()
        .map(|c| {
            format!(
                "log-rank p = {:.3}, paired p = {:.3}",
                c.log_rank_p, c.paired_p
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let word = if tests.iter().all(|c| c.outcome == survival::Outcome::Better) {
        "holds"
    } else if tests.iter().any(|c| c.outcome == survival::Outcome::Worse) {
        "does not hold"
    } else {
        "cannot tell at this cap"
    };
    format!("{word} ({ps})")
}

fn fmt(r: Option<&SettingSummary>) -> String {
    r.map_or("not run".into(), |r| {
        format!(
            "{:.2} ± {:.2} (n = {}, {} capped)",
            r.mean, r.ci95, r.games, r.capped
        )
    })
}

/// Writes every table, chart and the report; returns the paths.
pub fn write_all(
    settings: &Settings,
    rows: &[SettingSummary],
    out: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let mut written = Vec::new();
    let all: Vec<&SettingSummary> = rows.iter().collect();
    written.push(write(&out.join("summary.csv"), &csv_of(&all))?);
    let json = serde_json::to_string_pretty(rows).map_err(|e| invalid!("{e}"))?;
    written.push(write(&out.join("summary.json"), &json)?);

    let eps: Vec<&SettingSummary> = rows.iter().filter(|r| r.stage == Stage::Fig3a).collect();
    written.push(write(&out.join("fig3a.csv"), &csv_of(&eps))?);
    written.extend(charts::line_chart(
        &out.join("fig3a"),
        &format!(
            "Fig. 3(a): score vs ε ({} games, cap {})",
            settings.games, settings.max_score
        ),
        "ε (ms per decision, log scale)",
        "mean score ± 95% CI",
        &series(&eps),
        true,
    )?);
    let ns: Vec<&SettingSummary> = rows
        .iter()
        .filter(|r| r.stage == Stage::Fig3aSamples)
        .collect();
    written.push(write(&out.join("fig3a_samples.csv"), &csv_of(&ns))?);
    written.extend(charts::line_chart(
        &out.join("fig3a_samples"),
        &format!(
            "Fig. 3(a′): score vs N ({} games, cap {})",
            settings.games, settings.max_score
        ),
        "N (plans per decision, log scale)",
        "mean score ± 95% CI",
        &series(&ns),
        true,
    )?);

    // Fig. 3(b): the A3C learning curve from its training CSV.
    let curve_path = settings.a3c_model.with_extension("curve.csv");
    let curve = a3c_curve(&curve_path);
    let mut csv = String::from("frames,wall_s,mean_score_100\n");
    for (f, w, m) in &curve {
        let _ = writeln!(csv, "{f},{w},{m}");
    }
    written.push(write(&out.join("fig3b.csv"), &csv)?);
    written.extend(charts::line_chart(
        &out.join("fig3b"),
        "Fig. 3(b): A3C (features) training, mean score of the last 100 games",
        "frames (millions)",
        "mean score",
        &[Series {
            name: "A3C, sampled actions during training".into(),
            points: curve.iter().map(|(f, _, m)| (f / 1e6, *m, 0.0)).collect(),
        }],
        false,
    )?);

    // Fig. 3(c): the comparison.
    let a3c = rows.iter().find(|r| r.stage == Stage::A3cEval);
    let mut bars: Vec<charts::Bar> = Vec::new();
    let mut bar = |label: String, r: Option<&SettingSummary>| {
        if let Some(r) = r {
            bars.push((label, r.mean, r.ci95));
        }
    };
    for mode in ["paper", "improved"] {
        bar(
            format!("PB-CNN ε=1.5 ms ({mode})"),
            find(rows, Stage::Fig3a, "pb-cnn", mode, 1.5),
        );
        for e in [30.0, 40.0] {
            bar(
                format!("PB-Uniform ε={e} ms ({mode})"),
                find(rows, Stage::Fig3a, "pb-uniform", mode, e),
            );
        }
    }
    bar("A3C (features, greedy)".into(), a3c);
    bars.push(("Humans (flappybird.io, quoted)".into(), HUMAN_AVERAGE, 0.0));
    let ours = human_scores(&settings.humans);
    if !ours.is_empty() {
        let (m, ci) = crate::stats::mean_ci(&ours);
        bars.push((format!("Humans (ours, n = {})", ours.len()), m, ci));
    }
    let mut csv = String::from("label,mean,ci95\n");
    for (l, m, c) in &bars {
        let _ = writeln!(csv, "{l},{m:.4},{c:.4}");
    }
    written.push(write(&out.join("fig3c.csv"), &csv)?);
    written.extend(charts::bar_chart(
        &out.join("fig3c"),
        &format!(
            "Fig. 3(c): mean score ({} games, cap {})",
            settings.games, settings.max_score
        ),
        "mean score ± 95% CI",
        &bars,
    )?);

    // Fig. 2: α on the climb and fall frames, θ* for our rules.
    let mut cnn = agents::load_prior(&settings.prior)?;
    let rules = settings.rules();
    let hover = flappy::hover_flap_rate(&rules);
    let mut fig2 = Vec::new();
    for (label, stack) in prior::figure2::scenes() {
        let a = cnn.alpha_of(&stack);
        fig2.push((label.to_string(), f64::from(a[1]), f64::from(a[0])));
    }
    let fig2_json = serde_json::json!({
        "scenes": fig2.iter().map(|(l, f, i)| serde_json::json!({"scene": l, "alpha_flap": f, "alpha_idle": i, "mean_theta_flap": f / (f + i)})).collect::<Vec<_>>(),
        "paper": {"climb": PAPER_CLIMB, "fall": PAPER_FALL, "hover_rate": PAPER_HOVER_RATE},
        "hover_rate": hover,
        "preset": settings.preset,
    });
    written.push(write(
        &out.join("fig2.json"),
        &serde_json::to_string_pretty(&fig2_json).map_err(|e| invalid!("{e}"))?,
    )?);
    let curves: Vec<(String, f64, f64)> = fig2
        .iter()
        .map(|(l, f, i)| {
            let short = l.split(':').next().unwrap_or(l);
            (format!("{short}: Beta({f:.2}, {i:.2})"), *f, *i)
        })
        .collect();
    let mut markers = vec![(format!("paper θ* = {PAPER_HOVER_RATE}"), PAPER_HOVER_RATE)];
    if let Some(h) = hover {
        markers.push((format!("our θ* = {h:.4} ({} rules)", settings.preset), h));
    }
    written.extend(charts::beta_chart(
        &out.join("fig2"),
        "Fig. 2: the CNN prior's Beta(α_flap, α_idle) on two frames",
        &curves,
        &markers,
    )?);

    let report = report_text(settings, rows, &curve, &fig2, hover);
    written.push(write(&out.join("report.md"), &report)?);
    Ok(written)
}

fn report_text(
    settings: &Settings,
    rows: &[SettingSummary],
    curve: &[(f64, f64, f64)],
    fig2: &[(String, f64, f64)],
    hover: Option<f64>,
) -> String {
    let mut r = String::new();
    let _ = writeln!(r, "# The paper's results on pbbot\n");
    let _ = writeln!(
        r,
        "Written by `pbbot experiment`. Machine: {}. Git revision: `{}`. Rules: `{}`. Run seed {}, \
         {} games per setting (game k has seed `game_seed({}, k)` in every setting, so settings are \
         paired), games end after {} pipes. Games run one per core in parallel; ε is wall-clock time \
         per decision on this machine, N (Fig. 3(a′)) is machine-independent.\n",
        machine(),
        files::git_revision(),
        settings.preset,
        settings.seed,
        settings.games,
        settings.seed,
        settings.max_score,
    );
    let _ = writeln!(r, "## Claims\n");
    let _ = writeln!(r, "| Paper | Ours |\n|---|---|");
    for mode in ["paper", "improved"] {
        let cnn = find(rows, Stage::Fig3a, "pb-cnn", mode, 1.5);
        let u30 = find(rows, Stage::Fig3a, "pb-uniform", mode, 30.0);
        let u40 = find(rows, Stage::Fig3a, "pb-uniform", mode, 40.0);
        let verdict = verdict(cnn, &[u30, u40], settings.max_score);
        let _ = writeln!(
            r,
            "| PB-CNN at ε = 1.5 ms beats PB-Uniform at ε = 30 and 40 ms | {mode} planner: PB-CNN {}; PB-Uniform 30 ms {}, 40 ms {} — **{verdict}** |",
            fmt(cnn),
            fmt(u30),
            fmt(u40)
        );
    }
    let a3c = rows.iter().find(|r| r.stage == Stage::A3cEval);
    for mode in ["paper", "improved"] {
        let cnn = find(rows, Stage::Fig3a, "pb-cnn", mode, 1.5);
        let verdict = verdict(cnn, &[a3c], settings.max_score);
        let _ = writeln!(
            r,
            "| PB-CNN (ε = 1.5 ms) beats A3C | {mode} planner: PB-CNN {}; A3C (features, greedy) {} — **{verdict}** |",
            fmt(cnn),
            fmt(a3c)
        );
        let verdict = match cnn {
            Some(c) if c.mean > HUMAN_AVERAGE => "holds",
            Some(_) => "does not hold",
            None => "not run",
        };
        let humans = human_scores(&settings.humans);
        let ours = if humans.is_empty() {
            format!(
                "no human games recorded here yet (play with `pbbot watch --agent human`; they go to {})",
                settings.humans.display()
            )
        } else {
            let (m, ci) = crate::stats::mean_ci(&humans);
            format!(
                "our {} recorded human games: {m:.2} ± {ci:.2}",
                humans.len()
            )
        };
        let _ = writeln!(
            r,
            "| PB-CNN (ε = 1.5 ms) beats humans (flappybird.io average {HUMAN_AVERAGE}) | {mode} planner: {} — **{verdict}** against the quoted figure; {ours} |",
            fmt(cnn)
        );
    }
    for mode in ["paper", "improved"] {
        let mut pts: Vec<&SettingSummary> = rows
            .iter()
            .filter(|x| x.stage == Stage::Fig3a && x.agent == "pb-uniform" && x.mode == mode)
            .collect();
        pts.sort_by(|a, b| a.budget.total_cmp(&b.budget));
        let trend = pts
            .iter()
            .map(|p| format!("{} ms: {:.1}", p.budget, p.mean))
            .collect::<Vec<_>>()
            .join(", ");
        let _ = writeln!(
            r,
            "| PB-Uniform's score grows with ε (Fig. 3(a)) | {mode} planner: {trend} |"
        );
    }
    if let Some(last) = curve.last() {
        let best = curve.iter().map(|c| c.2).fold(f64::NAN, f64::max);
        let _ = writeln!(
            r,
            "| A3C learns (Fig. 3(b)) | training mean of the last 100 games reached {best:.1} (last row {:.1} after {:.1} M frames, {:.0} s) |",
            last.2,
            last.0 / 1e6,
            last.1
        );
    }
    if fig2.len() == 2 {
        let _ = writeln!(
            r,
            "| Fig. 2: climb frame α = (3.6, 16.8), fall frame α = (0.7, 19.7) | climb α = ({:.2}, {:.2}), fall α = ({:.2}, {:.2}) |",
            fig2[0].1, fig2[0].2, fig2[1].1, fig2[1].2
        );
    }
    let _ = writeln!(
        r,
        "| θ*_flap = {PAPER_HOVER_RATE} (the flap rate that holds altitude) | {} for our `{}` rules (their physics differ from the paper's game) |",
        hover.map_or("none".into(), |h| format!("{h:.4}")),
        settings.preset
    );
    let _ = writeln!(r, "\n## Figures\n");
    for (f, caption) in [
        ("fig3a", "Fig. 3(a): mean score against ε"),
        ("fig3a_samples", "Fig. 3(a′): mean score against N"),
        ("fig3b", "Fig. 3(b): A3C learning curve"),
        ("fig3c", "Fig. 3(c): comparison"),
        ("fig2", "Fig. 2: the prior's Beta densities"),
    ] {
        let _ = writeln!(r, "![{caption}]({f}.png)\n");
    }
    let _ = writeln!(r, "## All settings\n");
    let _ = writeln!(
        r,
        "| stage | agent | mode | budget | games | mean ± 95% CI | median | max | capped | ms/decision | plans/decision |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for x in rows {
        let budget = match x.budget_kind.as_str() {
            "eps" => format!("ε = {} ms", x.budget),
            "samples" => format!("N = {}", x.budget),
            _ => "greedy".into(),
        };
        let _ = writeln!(
            r,
            "| {} | {} | {} | {budget} | {} | {:.2} ± {:.2} | {} | {} | {} | {:.3} | {:.0} |",
            x.stage.name(),
            x.agent,
            x.mode,
            x.games,
            x.mean,
            x.ci95,
            x.median,
            x.max,
            x.capped,
            x.decision_ms,
            x.samples_per_decision
        );
    }
    r
}

/// Writes tables, charts and `report.md` from the complete stages in `out`. Returns the
/// paths written.
pub fn finish(settings: &Settings, out: &Path) -> Result<Vec<PathBuf>, Error> {
    let mut summaries = Vec::new();
    for stage in Stage::ALL {
        let file = read_stage(out, stage)?
            .ok_or_else(|| invalid!("{} has no {} stage", out.display(), stage.name()))?;
        if file.shard.is_some() {
            return Err(invalid!(
                "{} holds shard {}/{} only: merge the shards first (pbbot experiment merge)",
                out.display(),
                file.shard.map_or(0, |s| s.index),
                file.shard.map_or(1, |s| s.count)
            ));
        }
        summaries.extend(summarise(&file.cells));
    }
    write_all(settings, &summaries, out)
}
