//! The pipeline: CI arithmetic, shard + merge = unsharded, stage skipping, charts.

use experiment::stats::{mean_ci, median, t95};
use experiment::{Reporter, Settings, Shard, Stage, finish, grid, merge, read_stage, run};
use std::path::{Path, PathBuf};

struct Quiet;
impl Reporter for Quiet {
    fn stage(&self, _: &str, _: u64, _: bool) {}
    fn cell(&self) {}
    fn stage_done(&self) {}
    fn say(&self, _: &str) {}
}

/// Counts how many stages were skipped.
struct Counting(std::sync::Mutex<Vec<(String, bool)>>);
impl Reporter for Counting {
    fn stage(&self, s: &str, _: u64, skipped: bool) {
        self.0.lock().unwrap().push((s.to_string(), skipped));
    }
    fn cell(&self) {}
    fn stage_done(&self) {}
    fn say(&self, _: &str) {}
}

#[test]
fn confidence_interval_matches_hand_computation() {
    // {2, 4, 6, 8}: mean 5, s² = (9+1+1+9)/3 = 20/3, s/√n = √(20/3)/2 = 1.29099,
    // t₀.₉₇₅(3) = 3.182 → ±4.10794.
    let (m, ci) = mean_ci(&[2.0, 4.0, 6.0, 8.0]);
    assert!((m - 5.0).abs() < 1e-12);
    assert!(
        (ci - 3.182 * (20.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-9,
        "{ci}"
    );
    assert!((ci - 4.10794).abs() < 1e-4, "{ci}");
    // Ten values 0..9: mean 4.5, s = 3.02765, t(9) = 2.262 → ±2.16571.
    let xs: Vec<f64> = (0..10).map(f64::from).collect();
    let (m, ci) = mean_ci(&xs);
    assert!(
        (m - 4.5).abs() < 1e-12 && (ci - 2.16571).abs() < 1e-4,
        "{ci}"
    );
    assert_eq!(mean_ci(&[7.0]), (7.0, 0.0));
    assert_eq!(mean_ci(&[]), (0.0, 0.0));
    assert_eq!(t95(1), 12.706);
    assert_eq!(t95(1000), 1.96);
    assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
    assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
}

/// What a game's outcome is, without its timing (ms per decision varies run to run).
fn outcomes(cells: &[experiment::CellResult]) -> Vec<(String, u64, u32, u64, bool, u64)> {
    cells
        .iter()
        .map(|c| {
            let samples = c.samples_per_decision.to_bits();
            (c.cell.key(), c.seed, c.score, c.frames, c.crashed, samples)
        })
        .collect()
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pbbot-exp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Deterministic settings: sample budgets only (ε cells depend on the clock), a tiny A3C
/// trained into `dir` so the "train if missing" path runs too.
fn tiny(dir: &Path) -> Settings {
    Settings {
        games: 3,
        max_score: 1,
        epsilons_ms: vec![],
        epsilon_caps: vec![],
        sample_budgets: vec![8, 16],
        seed: 9,
        preset: "dqn".into(),
        prior: root().join("models/prior-default.safetensors"),
        a3c_model: dir.join("a3c.safetensors"),
        a3c_frames: 3_000,
        humans: dir.join("humans.jsonl"),
        python_rollout: dir.join("python-rollout.json"),
    }
}

#[test]
fn shards_merged_equal_the_unsharded_run_and_stages_are_skipped_until_settings_change() {
    let base = temp("shards");
    let whole = base.join("whole");
    let mut settings = tiny(&base);
    // A3C is trained once, before any sharding (sharded runs refuse to train it).
    let used = run(&settings, &whole, Shard::all(), &Quiet).unwrap();
    assert!(
        used.a3c_model.exists(),
        "A3C was trained into the output folder"
    );
    settings.a3c_model = used.a3c_model.clone();

    let shards: Vec<PathBuf> = (0..3).map(|i| base.join(format!("s{i}"))).collect();
    for (i, d) in shards.iter().enumerate() {
        run(
            &settings,
            d,
            Shard {
                index: i as u64,
                count: 3,
            },
            &Quiet,
        )
        .unwrap();
    }
    // A shard folder alone cannot be reported.
    let e = finish(&settings, &shards[0]).unwrap_err();
    assert!(matches!(e, experiment::Error::Invalid(_)), "{e:?}");
    assert!(e.to_string().contains("merge"));
    let merged = base.join("merged");
    merge(&shards, &merged).unwrap();
    let whole_again = base.join("whole2");
    run(&settings, &whole_again, Shard::all(), &Quiet).unwrap();
    for stage in Stage::ALL {
        let a = read_stage(&whole_again, stage).unwrap().unwrap();
        let b = read_stage(&merged, stage).unwrap().unwrap();
        assert_eq!(a.fingerprint, b.fingerprint);
        assert_eq!(outcomes(&a.cells), outcomes(&b.cells), "{stage:?}");
        let expected = grid(&settings).iter().filter(|c| c.stage == stage).count();
        assert_eq!(a.cells.len(), expected);
    }
    // Merging an incomplete set of shards is refused.
    assert!(
        merge(&shards[..2], &base.join("partial"))
            .unwrap_err()
            .to_string()
            .contains("missing")
    );

    // Running again skips every stage; changing one setting re-runs only what it touches.
    let log = Counting(Default::default());
    run(&settings, &whole_again, Shard::all(), &log).unwrap();
    assert!(log.0.lock().unwrap().iter().all(|(_, skipped)| *skipped));
    let log = Counting(Default::default());
    let changed = Settings {
        sample_budgets: vec![8, 32],
        ..settings.clone()
    };
    run(&changed, &whole_again, Shard::all(), &log).unwrap();
    let ran: Vec<(String, bool)> = log.0.lock().unwrap().clone();
    assert!(ran.contains(&("fig3a_samples".into(), false)), "{ran:?}");
    assert!(ran.contains(&("a3c_eval".into(), true)), "{ran:?}");

    // The report, tables and charts are written and non-empty.
    let written = finish(&changed, &whole_again).unwrap();
    for ext in ["png", "svg"] {
        for fig in ["fig3a", "fig3a_samples", "fig3b", "fig3c", "fig2"] {
            let p = whole_again.join(format!("{fig}.{ext}"));
            assert!(written.contains(&p), "{p:?} not reported");
            assert!(std::fs::metadata(&p).unwrap().len() > 1000, "{p:?} is tiny");
        }
    }
    let png = std::fs::read(whole_again.join("fig3c.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let report = std::fs::read_to_string(whole_again.join("report.md")).unwrap();
    assert!(report.contains("| Paper | Ours |") && report.contains("θ*"));
    assert!(report.contains("N = 32"));
    // What each stage cost: every game's frames are counted.
    let summary: Vec<experiment::SettingSummary> =
        serde_json::from_str(&std::fs::read_to_string(whole_again.join("summary.json")).unwrap())
            .unwrap();
    assert!(summary.iter().all(|s| s.frames > 0 && s.planning_s >= 0.0));
    assert!(report.contains("Cost on this machine") && report.contains("fig3a_samples"));
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn an_interrupted_stage_resumes_from_its_partial_log() {
    let base = temp("resume");
    let out = base.join("out");
    let settings = tiny(&base);
    let used = run(&settings, &out, Shard::all(), &Quiet).unwrap();
    let stage = read_stage(&out, Stage::Fig3aSamples).unwrap().unwrap();
    // Simulate a crash: the stage file is gone, its first two games are in the log (plus a
    // torn line), so only the rest is played and the result is the same.
    std::fs::remove_file(out.join("fig3a_samples.json")).unwrap();
    let mut log = String::new();
    for c in &stage.cells[..2] {
        log.push_str(&format!(
            "{}\t{}\n",
            stage.fingerprint,
            serde_json::to_string(c).unwrap()
        ));
    }
    log.push_str(&format!("{}\t{{\"cell\":", stage.fingerprint));
    std::fs::write(out.join("fig3a_samples.partial.jsonl"), log).unwrap();
    let played = std::sync::atomic::AtomicUsize::new(0);
    struct Count<'a>(&'a std::sync::atomic::AtomicUsize);
    impl Reporter for Count<'_> {
        fn stage(&self, _: &str, _: u64, _: bool) {}
        fn cell(&self) {
            self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        fn stage_done(&self) {}
        fn say(&self, _: &str) {}
    }
    run(&used, &out, Shard::all(), &Count(&played)).unwrap();
    assert_eq!(played.into_inner(), stage.cells.len() - 2);
    let again = read_stage(&out, Stage::Fig3aSamples).unwrap().unwrap();
    assert_eq!(
        again.cells[..2],
        stage.cells[..2],
        "logged games are kept as they were"
    );
    assert_eq!(outcomes(&again.cells), outcomes(&stage.cells));
    assert!(!out.join("fig3a_samples.partial.jsonl").exists());
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn shard_specs_are_validated() {
    assert_eq!(Shard::parse("1/4").unwrap(), Shard { index: 1, count: 4 });
    for bad in ["4/4", "1", "a/b", "0/0", "-1/3"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
}

#[test]
fn beta_density_integrates_to_one_and_gamma_is_exact_on_integers() {
    use experiment::charts::{beta_pdf, ln_gamma};
    assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-10);
    assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-10);
    for (a, b) in [(2.81, 17.04), (1.0, 1.0), (3.6, 16.8)] {
        let n = 20_000;
        let integral: f64 = (0..n)
            .map(|i| beta_pdf((i as f64 + 0.5) / n as f64, a, b) / n as f64)
            .sum();
        assert!((integral - 1.0).abs() < 1e-3, "Beta({a},{b}): {integral}");
    }
}

#[test]
fn cells_are_written_as_before_and_a_mistyped_mode_is_an_error() {
    let settings = Settings::quick();
    let cells = grid(&settings);
    let planner = serde_json::to_value(&cells[0]).unwrap();
    assert_eq!(planner["mode"], "paper");
    // The machine-independent N stage comes first.
    assert_eq!(planner["budget_kind"], "samples");
    let a3c = serde_json::to_value(cells.last().unwrap()).unwrap();
    assert_eq!(
        (&a3c["mode"], &a3c["budget_kind"]),
        (&"".into(), &"".into())
    );
    for cell in &cells {
        let text = serde_json::to_string(cell).unwrap();
        assert_eq!(
            &serde_json::from_str::<experiment::Cell>(&text).unwrap(),
            cell
        );
    }
    // A typo in a shard file used to play the improved planner; now it does not parse.
    let typo = serde_json::to_string(&cells[0])
        .unwrap()
        .replace("\"paper\"", "\"papr\"");
    assert!(serde_json::from_str::<experiment::Cell>(&typo).is_err());
}

#[test]
fn each_epsilon_row_has_its_own_cap_and_bad_caps_are_refused() {
    let base = temp("caps");
    let settings = Settings {
        epsilons_ms: vec![1.5, 5.0],
        epsilon_caps: vec![3, 7],
        ..tiny(&base)
    };
    let cells = grid(&settings);
    let caps: Vec<(String, u32)> = cells
        .iter()
        .filter(|c| c.game == 0 && c.agent == experiment::AgentKind::PbUniform)
        .map(|c| (c.setting(), settings.cap(c)))
        .collect();
    for (setting, cap) in &caps {
        let expected = if setting.ends_with("eps1.5") {
            3
        } else if setting.ends_with("eps5") {
            7
        } else {
            settings.max_score
        };
        assert_eq!(*cap, expected, "{setting}");
    }
    assert!(caps.iter().any(|(s, _)| s.ends_with("eps5")));
    // Both A3C players are in the grid.
    let a3c: Vec<_> = cells.iter().filter(|c| c.stage == Stage::A3cEval).collect();
    assert_eq!(a3c.len() as u64, 2 * settings.games);
    // The caps decide the numbers, so they are in the stage's fingerprint.
    let other = Settings {
        epsilon_caps: vec![3, 8],
        ..settings.clone()
    };
    assert_ne!(
        experiment::stage_fingerprint(Stage::Fig3a, &settings),
        experiment::stage_fingerprint(Stage::Fig3a, &other)
    );
    assert_eq!(
        experiment::stage_fingerprint(Stage::Fig3aSamples, &settings),
        experiment::stage_fingerprint(Stage::Fig3aSamples, &other)
    );
    for bad in [vec![3], vec![3, 0]] {
        let s = Settings {
            epsilon_caps: bad,
            ..settings.clone()
        };
        let e = run(&s, &base.join("bad"), Shard::all(), &Quiet).unwrap_err();
        assert!(e.to_string().contains("cap"), "{e}");
    }
}
