//! Tables, charts and `report.md`: the paper's claims beside our numbers.

use crate::charts::{self, Series, SurvivalCurve, XAxis};
use crate::error::{invalid, io_error};
use crate::grid::{Settings, Stage};
use crate::oracle::{self, OracleFile};
use crate::run::read_stage;
use crate::summary::{SettingSummary, summarise};
use crate::survival::Lifetime;
use crate::worth::{self, Worth};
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

/// What each stage cost to play: games, frames and the planner's own time, summed over games.
fn cost_text(r: &mut String, rows: &[SettingSummary]) {
    let mut stages: Vec<(Stage, usize, u64, f64)> = Vec::new();
    for row in rows {
        match stages.iter_mut().find(|s| s.0 == row.stage) {
            Some(s) => {
                s.1 += row.games;
                s.2 += row.frames;
                s.3 += row.planning_s;
            }
            None => stages.push((row.stage, row.games, row.frames, row.planning_s)),
        }
    }
    if stages.iter().all(|s| s.2 == 0) {
        return;
    }
    let parts: Vec<String> = stages
        .iter()
        .map(|(stage, games, frames, planning)| {
            format!(
                "{} {games} games, {frames} frames, {:.2} h",
                stage.name(),
                planning / 3600.0
            )
        })
        .collect();
    let _ = writeln!(
        r,
        "Cost on this machine (planning time summed over games, one core each; the prior's CNN, \
         the online fit and the env come on top): {}.\n",
        parts.join("; ")
    );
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

/// Whether `a` outlives every one of `others`, from the survival tests (log-rank and paired
/// sign test at 5%; capped games censored), never from comparing capped means.
fn verdict(a: Option<&SettingSummary>, others: &[Option<&SettingSummary>]) -> String {
    let Some(a) = a else { return "not run".into() };
    let others: Option<Vec<&SettingSummary>> = others.iter().copied().collect();
    let Some(others) = others else {
        return "not run".into();
    };
    let tests: Vec<(u32, survival::Comparison)> = others
        .iter()
        .map(|o| {
            let cap = a.cap.min(o.cap);
            (
                cap,
                survival::compare(&a.lifetimes, &o.lifetimes, f64::from(cap)),
            )
        })
        .collect();
    let ps = tests
        .iter()
        .map(|(cap, c)| {
            format!(
                "at cap {cap}: log-rank p = {:.3}, paired p = {:.3}",
                c.log_rank_p, c.paired_p
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let word = if tests
        .iter()
        .all(|(_, c)| c.outcome == survival::Outcome::Better)
    {
        "holds"
    } else if tests
        .iter()
        .any(|(_, c)| c.outcome == survival::Outcome::Worse)
    {
        "does not hold"
    } else {
        "cannot tell at this cap"
    };
    format!("{word} ({ps})")
}

fn fmt(r: Option<&SettingSummary>) -> String {
    r.map_or("not run".into(), |r| {
        format!(
            "{:.2} ± {:.2} (n = {}, {} at the cap of {})",
            r.mean, r.ci95, r.games, r.capped, r.cap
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

    let n_ticks: Vec<f64> = settings.sample_budgets.iter().map(|&n| n as f64).collect();
    let eps: Vec<&SettingSummary> = rows.iter().filter(|r| r.stage == Stage::Fig3a).collect();
    written.push(write(&out.join("fig3a.csv"), &csv_of(&eps))?);
    written.extend(charts::line_chart(
        &out.join("fig3a"),
        &format!(
            "Fig. 3(a): score vs ε ({} games; caps {})",
            settings.games,
            eps_caps(settings)
        ),
        "ε (ms per decision, log scale)",
        "mean score ± 95% CI",
        &series(&eps),
        XAxis::Log(&settings.epsilons_ms),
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
        XAxis::Log(&n_ticks),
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
        XAxis::Linear,
    )?);

    // Fig. 3(c): the comparison.
    let a3c = rows
        .iter()
        .find(|r| r.stage == Stage::A3cEval && r.agent == "a3c");
    let a3c_sampling = rows
        .iter()
        .find(|r| r.stage == Stage::A3cEval && r.agent == "a3c-sampling");
    let mut bars: Vec<charts::Bar> = Vec::new();
    let mut bar = |label: String, r: Option<&SettingSummary>| {
        if let Some(r) = r {
            bars.push((format!("{label} [cap {}]", r.cap), r.mean, r.ci95));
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
    for (mode, agent, n, eps) in python_rows(settings) {
        bar(
            format!("{agent} N={n} (≈ {eps} ms in Python; {mode})"),
            find(rows, Stage::Fig3aSamples, agent, mode, n),
        );
    }
    bar("A3C (features, greedy)".into(), a3c);
    bar("A3C (features, sampling)".into(), a3c_sampling);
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
        &format!("Fig. 3(c): mean score ({} games)", settings.games),
        "mean score ± 95% CI",
        &bars,
    )?);
    written.extend(survival_charts(settings, rows, out)?);
    let worth_rows = worth_table(settings, rows);
    written.push(write(&out.join("worth.csv"), &worth_csv(&worth_rows))?);
    let oracle = oracle::load(out)?;
    if let Some(o) = &oracle {
        written.extend(oracle_outputs(o, out)?);
    }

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

    let report = report_text(
        settings,
        rows,
        &curve,
        &fig2,
        hover,
        &worth_rows,
        oracle.as_ref(),
    );
    written.push(write(&out.join("report.md"), &report)?);
    Ok(written)
}

fn report_text(
    settings: &Settings,
    rows: &[SettingSummary],
    curve: &[(f64, f64, f64)],
    fig2: &[(String, f64, f64)],
    hover: Option<f64>,
    worth_rows: &[Worth],
    oracle: Option<&OracleFile>,
) -> String {
    let mut r = String::new();
    let _ = writeln!(r, "# The paper's results on pbbot\n");
    let _ = writeln!(
        r,
        "Written by `pbbot experiment`. Machine: {}. Git revision: `{}`. Rules: `{}`. Run seed {}, \
         {} games per setting (game k has seed `game_seed({}, k)` in every setting, so settings are \
         paired), games end after {} pipes (the ε rows: {}). A game is a survival time: one \
         stopped at its cap is censored there, not scored as dead, and every verdict below \
         comes from survival tests at the lower cap of the two settings compared. Games run one \
         per core in parallel; ε is wall-clock time per decision on this machine, N (Fig. 3(a′)) \
         is machine-independent. Every row of the last table names the `pbbot eval` line that \
         plays its games again (the N rows exactly).\n",
        machine(),
        files::git_revision(),
        settings.preset,
        settings.seed,
        settings.games,
        settings.seed,
        settings.max_score,
        eps_caps(settings),
    );
    cost_text(&mut r, rows);
    let _ = writeln!(r, "## Claims\n");
    let _ = writeln!(r, "| Paper | Ours |\n|---|---|");
    for mode in ["paper", "improved"] {
        let cnn = find(rows, Stage::Fig3a, "pb-cnn", mode, 1.5);
        let u30 = find(rows, Stage::Fig3a, "pb-uniform", mode, 30.0);
        let u40 = find(rows, Stage::Fig3a, "pb-uniform", mode, 40.0);
        let verdict = verdict(cnn, &[u30, u40]);
        let _ = writeln!(
            r,
            "| PB-CNN at ε = 1.5 ms beats PB-Uniform at ε = 30 and 40 ms | {mode} planner: PB-CNN {}; PB-Uniform 30 ms {}, 40 ms {} — **{verdict}** |",
            fmt(cnn),
            fmt(u30),
            fmt(u40)
        );
    }
    if let Some(py) = python_plans(&settings.python_rollout) {
        let ns: Vec<f64> = settings.sample_budgets.iter().map(|&n| n as f64).collect();
        let at = |eps: f64| -> Option<(f64, f64)> {
            let plans = py.iter().find(|(e, _)| (*e - eps).abs() < 1e-9)?.1;
            Some((plans, nearest_n(&ns, plans)?))
        };
        if let (Some(c), Some(u30), Some(u40)) = (at(1.5), at(30.0), at(40.0)) {
            let axis = |(plans, n): (f64, f64)| {
                if plans > n * 1.5 {
                    format!("{plans:.0} plans, beyond the axis: N = {n}")
                } else {
                    format!("{plans:.0} plans ≈ N = {n}")
                }
            };
            for mode in ["paper", "improved"] {
                let cnn = find(rows, Stage::Fig3aSamples, "pb-cnn", mode, c.1);
                let a = find(rows, Stage::Fig3aSamples, "pb-uniform", mode, u30.1);
                let b = find(rows, Stage::Fig3aSamples, "pb-uniform", mode, u40.1);
                let verdict = verdict(cnn, &[a, b]);
                let _ = writeln!(
                    r,
                    "| the same on the N axis: ε as the plans plain Python draws in it here (`{}`; 1.5 ms: {}; 30 ms: {}; 40 ms: {}) | {mode} planner: PB-CNN {}; PB-Uniform {}, {} — **{verdict}** |",
                    settings.python_rollout.display(),
                    axis(c),
                    axis(u30),
                    axis(u40),
                    fmt(cnn),
                    fmt(a),
                    fmt(b)
                );
            }
        }
    }
    let a3c = rows
        .iter()
        .find(|r| r.stage == Stage::A3cEval && r.agent == "a3c");
    for mode in ["paper", "improved"] {
        let cnn = find(rows, Stage::Fig3a, "pb-cnn", mode, 1.5);
        let verdict = verdict(cnn, &[a3c]);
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
    worth_text(&mut r, worth_rows, settings);
    let _ = writeln!(r, "\n## Figures\n");
    for (f, caption) in [
        ("fig3a_samples", "Fig. 3(a′): mean score against N"),
        (
            "survival_samples_paper",
            "Survival against N, Algorithm 1 as printed",
        ),
        ("survival_samples_improved", "Survival against N, improved"),
        ("fig3a", "Fig. 3(a): mean score against ε"),
        ("survival_eps_paper", "Survival against ε, as printed"),
        ("survival_eps_improved", "Survival against ε, improved"),
        ("fig3b", "Fig. 3(b): A3C learning curve"),
        ("fig3c", "Fig. 3(c): comparison"),
        ("survival_fig3c", "Fig. 3(c) as survival curves"),
        ("fig2", "Fig. 2: the prior's Beta densities"),
    ] {
        let _ = writeln!(r, "![{caption}]({f}.png)\n");
    }
    if let Some(o) = oracle {
        oracle_text(&mut r, o);
    }
    let _ = writeln!(r, "## All settings\n");
    let _ = writeln!(
        r,
        "| stage | agent | mode | budget | games | cap | mean ± 95% CI | median | KM median (95% CI) | RMST | at cap | ms/decision | plans/decision | reproduce |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for x in rows {
        let budget = match x.budget_kind.as_str() {
            "eps" => format!("ε = {} ms", x.budget),
            "samples" => format!("N = {}", x.budget),
            _ if x.agent == "a3c-sampling" => "a ~ π".into(),
            _ => "greedy".into(),
        };
        let km = match x.median_survival {
            None => format!("> {} (beyond the cap)", x.cap),
            Some(m) => format!(
                "{m} ({}–{})",
                x.median_low.map_or("?".into(), |v| v.to_string()),
                x.median_high.map_or("cap".into(), |v| v.to_string())
            ),
        };
        let _ = writeln!(
            r,
            "| {} | {} | {} | {budget} | {} | {} | {:.2} ± {:.2} | {} | {km} | {:.1} | {} | {:.3} | {:.0} | `{}` |",
            x.stage.name(),
            x.agent,
            x.mode,
            x.games,
            x.cap,
            x.mean,
            x.ci95,
            x.median,
            x.rmst,
            x.capped,
            x.decision_ms,
            x.samples_per_decision,
            eval_line(settings, x)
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
        summaries.extend(summarise(settings, &file.cells));
    }
    write_all(settings, &summaries, out)
}

/// The ε rows' caps as "ε ms: cap" pairs.
fn eps_caps(settings: &Settings) -> String {
    settings
        .epsilons_ms
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let cap = settings
                .epsilon_caps
                .get(i)
                .copied()
                .unwrap_or(settings.max_score);
            format!("{e} ms: {cap}")
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The `pbbot eval` line that plays a setting's games again.
fn eval_line(settings: &Settings, x: &SettingSummary) -> String {
    let mut line = String::from("pbbot eval");
    let agent = if x.agent == "a3c-sampling" {
        "a3c"
    } else {
        x.agent.as_str()
    };
    let _ = write!(line, " --agent {agent}");
    if !x.mode.is_empty() {
        let _ = write!(line, " --mode {}", x.mode);
    }
    match x.budget_kind.as_str() {
        "eps" => {
            let _ = write!(line, " --budget-ms {}", x.budget);
        }
        "samples" => {
            let _ = write!(line, " --budget-samples {}", x.budget);
        }
        _ => {}
    }
    if x.agent == "a3c-sampling" {
        line.push_str(" --sample");
    }
    if x.agent.starts_with("a3c") {
        let _ = write!(line, " --model {}", settings.a3c_model.display());
    }
    if x.agent == "pb-cnn" {
        let _ = write!(line, " --prior {}", settings.prior.display());
    }
    if settings.preset != "dqn" {
        let _ = write!(line, " --preset {}", settings.preset);
    }
    let _ = write!(
        line,
        " --games {} --seed {} --max-score {}",
        x.games, settings.seed, x.cap
    );
    line
}

fn km_steps(lives: &[Lifetime]) -> Vec<(f64, f64)> {
    survival::kaplan_meier(lives)
        .iter()
        .map(|s| (s.time, s.survival))
        .collect()
}

/// At most `k` of `values`, spread evenly (first and last kept).
fn spread(values: &[f64], k: usize) -> Vec<f64> {
    if values.len() <= k || k < 2 {
        return values.to_vec();
    }
    (0..k)
        .map(|i| values[i * (values.len() - 1) / (k - 1)])
        .collect()
}

/// Kaplan–Meier charts: against N and against ε per mode, and Fig. 3(c)'s players.
fn survival_charts(
    settings: &Settings,
    rows: &[SettingSummary],
    out: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let mut written = Vec::new();
    let curve =
        |r: &SettingSummary, label: String| -> SurvivalCurve { (label, km_steps(&r.lifetimes)) };
    let ns: Vec<f64> = settings.sample_budgets.iter().map(|&n| n as f64).collect();
    for mode in ["paper", "improved"] {
        let mut curves = Vec::new();
        for agent in ["pb-cnn", "pb-uniform"] {
            for n in spread(&ns, 4) {
                if let Some(r) = find(rows, Stage::Fig3aSamples, agent, mode, n) {
                    curves.push(curve(r, format!("{agent} N = {n}")));
                }
            }
        }
        written.extend(charts::survival_chart(
            &out.join(format!("survival_samples_{mode}")),
            &format!(
                "Survival against N ({mode} planner, cap {})",
                settings.max_score
            ),
            &curves,
            f64::from(settings.max_score),
        )?);
        let mut curves = Vec::new();
        let mut cap = 1u32;
        for agent in ["pb-cnn", "pb-uniform"] {
            for e in spread(&settings.epsilons_ms, 3) {
                if let Some(r) = find(rows, Stage::Fig3a, agent, mode, e) {
                    cap = cap.max(r.cap);
                    curves.push(curve(r, format!("{agent} ε = {e} ms (cap {})", r.cap)));
                }
            }
        }
        written.extend(charts::survival_chart(
            &out.join(format!("survival_eps_{mode}")),
            &format!("Survival against ε ({mode} planner)"),
            &curves,
            f64::from(cap),
        )?);
    }
    let mut curves = Vec::new();
    let mut cap = 1u32;
    for r in rows.iter().filter(|r| r.stage == Stage::A3cEval) {
        cap = cap.max(r.cap);
        curves.push(curve(r, format!("{} (cap {})", r.agent, r.cap)));
    }
    for mode in ["paper", "improved"] {
        for (agent, e) in [("pb-cnn", 1.5), ("pb-uniform", 40.0)] {
            if let Some(r) = find(rows, Stage::Fig3a, agent, mode, e) {
                cap = cap.max(r.cap);
                curves.push(curve(
                    r,
                    format!("{agent} ε = {e} ms, {mode} (cap {})", r.cap),
                ));
            }
        }
    }
    for (mode, agent, n, eps) in python_rows(settings) {
        if let Some(r) = find(rows, Stage::Fig3aSamples, agent, mode, n) {
            cap = cap.max(r.cap);
            curves.push(curve(
                r,
                format!("{agent} N = {n} (≈ {eps} ms in Python), {mode}"),
            ));
        }
    }
    written.extend(charts::survival_chart(
        &out.join("survival_fig3c"),
        "Fig. 3(c) players as survival curves",
        &curves,
        f64::from(cap),
    )?);
    Ok(written)
}

/// Bootstrap resamples of the worth intervals.
const WORTH_RESAMPLES: usize = 1000;

/// PB-CNN's worth in PB-Uniform samples, per mode, from the N stage.
fn worth_table(settings: &Settings, rows: &[SettingSummary]) -> Vec<Worth> {
    let mut out = Vec::new();
    for mode in ["paper", "improved"] {
        let of = |agent: &str| -> Vec<(f64, Vec<Lifetime>)> {
            let mut v: Vec<(f64, Vec<Lifetime>)> = rows
                .iter()
                .filter(|r| r.stage == Stage::Fig3aSamples && r.agent == agent && r.mode == mode)
                .map(|r| (r.budget, r.lifetimes.clone()))
                .collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v
        };
        let (cnn, uniform) = (of("pb-cnn"), of("pb-uniform"));
        if cnn.is_empty() || uniform.is_empty() {
            continue;
        }
        out.extend(worth::worth(
            mode,
            &cnn,
            &uniform,
            f64::from(settings.max_score),
            WORTH_RESAMPLES,
            settings.seed,
        ));
    }
    out
}

fn worth_csv(rows: &[Worth]) -> String {
    let mut s = String::from("mode,cnn_n,cnn_rmst,uniform_n,relation,low,high,ratio\n");
    for w in rows {
        let relation = match w.uniform_n {
            worth::Equivalent::At(_) => "at",
            worth::Equivalent::Below(_) => "at_most",
            worth::Equivalent::Beyond(_) => "beyond",
        };
        let _ = writeln!(
            s,
            "{},{},{:.3},{:.3},{relation},{:.3},{:.3},{:.3}",
            w.mode,
            w.cnn_n,
            w.cnn_rmst,
            w.uniform_n.value(),
            w.low,
            w.high,
            w.ratio()
        );
    }
    s
}

fn worth_text(r: &mut String, rows: &[Worth], settings: &Settings) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        r,
        "\n## The CNN's worth in samples\n\nFor each N of PB-CNN, the N at which PB-Uniform \
         survives as long (restricted mean survival up to the cap of {}, interpolated on log N \
         over PB-Uniform's running best; 95% interval from {WORTH_RESAMPLES} paired bootstrap \
         resamples of the {} games). \"≤ 1\": PB-Uniform does as well at its smallest N; \
         \"> N\": not even at its largest.\n",
        settings.max_score, settings.games
    );
    let _ = writeln!(
        r,
        "| mode | PB-CNN N | PB-CNN RMST | PB-Uniform N with that survival | 95% interval | worth |\n|---|---|---|---|---|---|"
    );
    for w in rows {
        let worth = match w.uniform_n {
            worth::Equivalent::At(_) => format!("×{:.1}", w.ratio()),
            worth::Equivalent::Below(_) => format!("≤ ×{:.1}", w.ratio()),
            worth::Equivalent::Beyond(_) => format!("> ×{:.1}", w.ratio()),
        };
        let _ = writeln!(
            r,
            "| {} | {} | {:.1} | {} | {:.1}–{:.1} | {worth} |",
            w.mode,
            w.cnn_n,
            w.cnn_rmst,
            w.uniform_n.describe(),
            w.low,
            w.high
        );
    }
    let _ = writeln!(r);
}

/// Variants drawn in the oracle chart (the rest are in the table and CSV).
const ORACLE_CHART: [&str; 8] = [
    "paper",
    "paper + longest fallback",
    "paper + common random numbers",
    "paper + c = 60",
    "paper, CNN α",
    "improved",
    "improved − common random numbers",
    "improved − pilot",
];

/// Writes the oracle study's table (CSV), chart and its report section (`oracle.md`) into
/// `out`; [`finish`] also puts the section into `report.md`.
pub fn write_oracle(o: &OracleFile, out: &Path) -> Result<Vec<PathBuf>, Error> {
    let mut written = oracle_outputs(o, out)?;
    let mut text = format!(
        "# Decision accuracy against an exact oracle\n\nWritten by `pbbot experiment oracle` \
         (seed {}, {} states, horizon {}). Machine: {}. Git revision: `{}`.\n\n",
        o.settings.seed,
        o.settings.states,
        o.settings.horizon,
        machine(),
        files::git_revision()
    );
    oracle_text(&mut text, o);
    written.push(write(&out.join("oracle.md"), &text)?);
    Ok(written)
}

fn oracle_outputs(o: &OracleFile, out: &Path) -> Result<Vec<PathBuf>, Error> {
    let mut csv = String::from(
        "variant,states_of,samples,states,decisive,wrong,fatal,wrong_idle,fell_back,wrong_fell_back,flaps,wrong_rate,fatal_rate\n",
    );
    for x in &o.rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{:.5},{:.5}",
            x.variant,
            x.states_of,
            x.samples,
            x.states,
            x.decisive,
            x.wrong,
            x.fatal,
            x.wrong_idle,
            x.fell_back,
            x.wrong_fell_back,
            x.flaps,
            x.wrong_rate(),
            x.fatal_rate()
        );
    }
    let mut written = vec![write(&out.join("oracle.csv"), &csv)?];
    let series: Vec<Series> = ORACLE_CHART
        .iter()
        .map(|v| Series {
            name: (*v).to_string(),
            points: o
                .rows
                .iter()
                .filter(|x| x.variant == *v && x.states_of == "all")
                .map(|x| (x.samples as f64, 100.0 * x.wrong_rate(), 0.0))
                .collect(),
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    let ticks: Vec<f64> = o
        .settings
        .sample_budgets
        .iter()
        .map(|&n| n as f64)
        .collect();
    written.extend(charts::line_chart(
        &out.join("oracle"),
        &format!(
            "Wrong decisions against an exact oracle ({} decisive of {} states)",
            o.decisive, o.states
        ),
        "N (plans per decision, log scale)",
        "% of decisive states decided wrong",
        &series,
        XAxis::Log(&ticks),
    )?);
    Ok(written)
}

fn oracle_text(r: &mut String, o: &OracleFile) {
    let _ = writeln!(
        r,
        "## Why Algorithm 1 as printed fails: decisions against an exact oracle\n\n\
         `pbbot experiment oracle`: {} mid-game decision states from {} seeded games (recorders: {}; \
         an equal share each), {} of them decisive (one action can survive longer than the \
         other within {} frames; in {} of those only a flap can). For each state the oracle \
         searched every future of each first action under the true `{}` rules with the real \
         future pipes; each variant then decided once per state at each N, from the model the \
         recording bot had fitted there and with no plans carried over. A decision is wrong \
         when its action survives less long than the other, fatal when its action cannot last \
         the {} frames and the other can. Cells: % of decisive states decided wrong (fatal), \
         all states.\n",
        o.states,
        o.games,
        o.settings
            .recorders
            .iter()
            .map(|x| x.name())
            .collect::<Vec<_>>()
            .join(", "),
        o.decisive,
        o.settings.horizon,
        o.flap_needed,
        o.settings.preset,
        o.settings.horizon
    );
    let ns: Vec<u64> = o.settings.sample_budgets.clone();
    let _ = write!(r, "| variant |");
    for n in &ns {
        let _ = write!(r, " N = {n} |");
    }
    let _ = writeln!(r, "\n|---|{}", "---|".repeat(ns.len()));
    let mut names: Vec<&str> = Vec::new();
    for x in &o.rows {
        if !names.contains(&x.variant.as_str()) {
            names.push(&x.variant);
        }
    }
    for v in &names {
        let _ = write!(r, "| {v} |");
        for n in &ns {
            match o
                .rows
                .iter()
                .find(|x| x.variant == *v && x.samples == *n && x.states_of == "all")
            {
                Some(x) => {
                    let _ = write!(
                        r,
                        " {:.1} ({:.1}) |",
                        100.0 * x.wrong_rate(),
                        100.0 * x.fatal_rate()
                    );
                }
                None => r.push_str(" – |"),
            }
        }
        let _ = writeln!(r);
    }
    // The mechanism, in the study's own numbers.
    let paper: Vec<_> = o
        .rows
        .iter()
        .filter(|x| x.variant == "paper" && x.states_of == "all")
        .collect();
    let wrong: usize = paper.iter().map(|x| x.wrong).sum();
    let in_fallback: usize = paper.iter().map(|x| x.wrong_fell_back).sum();
    let idles: usize = paper.iter().map(|x| x.wrong_idle).sum();
    let pct = |a: usize, b: usize| {
        if b == 0 {
            0.0
        } else {
            100.0 * a as f64 / b as f64
        }
    };
    let _ = writeln!(
        r,
        "\nOver every N, the printed algorithm made {wrong} wrong decisions; {:.0}% of them were \
         made by its fallback (no sampled plan survived the horizon, so it did nothing) and \
         {:.0}% were idles where only a flap lasted. The fallback's share of all its decisions \
         by N: {}.\n",
        pct(in_fallback, wrong),
        pct(idles, wrong),
        paper
            .iter()
            .map(|x| format!("N = {}: {:.0}%", x.samples, pct(x.fell_back, x.states)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(r, "![wrong decisions against N](oracle.png)\n");
}

/// (ε ms, median plans) from `bench/python_rollout.py`'s JSON (None if absent or unreadable).
fn python_plans(path: &Path) -> Option<Vec<(f64, f64)>> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).ok()?).ok()?;
    let out: Vec<(f64, f64)> = [(1.5, "1.5"), (30.0, "30"), (40.0, "40")]
        .into_iter()
        .filter_map(|(e, key)| {
            let plans = v.get(format!("plans_eps{key}_median"))?.as_f64()?;
            (plans.is_finite() && plans > 0.0).then_some((e, plans))
        })
        .collect();
    (!out.is_empty()).then_some(out)
}

/// The N of the axis closest to `plans` on a log scale.
fn nearest_n(ns: &[f64], plans: f64) -> Option<f64> {
    ns.iter().copied().filter(|n| *n > 0.0).min_by(|a, b| {
        (a.ln() - plans.ln())
            .abs()
            .total_cmp(&(b.ln() - plans.ln()).abs())
    })
}

/// Fig. 3(c)'s planners on the N axis: (mode, agent, N, ε it stands for) with ε placed by the
/// plain-Python plan rate (PB-CNN at 1.5 ms, PB-Uniform at 40 ms); empty without that file.
fn python_rows(settings: &Settings) -> Vec<(&'static str, &'static str, f64, f64)> {
    let Some(py) = python_plans(&settings.python_rollout) else {
        return Vec::new();
    };
    let ns: Vec<f64> = settings.sample_budgets.iter().map(|&n| n as f64).collect();
    let mut out = Vec::new();
    for mode in ["paper", "improved"] {
        for (agent, eps) in [("pb-cnn", 1.5), ("pb-uniform", 40.0)] {
            if let Some(n) = py
                .iter()
                .find(|(e, _)| (*e - eps).abs() < 1e-9)
                .and_then(|(_, plans)| nearest_n(&ns, *plans))
            {
                out.push((mode, agent, n, eps));
            }
        }
    }
    out
}
