//! The binary: JSON output, bad input → one-line error and a non-zero exit.

use std::process::Command;

fn pbbot(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_pbbot"))
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `args`, checks that it fails with a one-line error containing `want`, and returns it.
fn fails_with(args: &[&str], want: &str) -> String {
    let (code, _, err) = pbbot(args);
    assert_ne!(code, 0, "{args:?} must fail");
    assert!(
        err.contains(want),
        "{args:?}: stderr {err:?} lacks {want:?}"
    );
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert_eq!(
        err.trim().lines().count(),
        1,
        "{args:?}: error must be one line: {err:?}"
    );
    err
}

#[test]
fn eval_json_has_the_documented_fields() {
    let (code, out, err) = pbbot(&[
        "eval",
        "--agent",
        "pb-uniform",
        "--budget-samples",
        "32",
        "--games",
        "3",
        "--seed",
        "4",
        "--max-score",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "agent",
        "games",
        "mean_score",
        "median_score",
        "max_score",
        "mean_decision_ms",
        "mean_samples_per_decision",
        "mean_survivor_rate",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let games = v["games"].as_array().unwrap();
    assert_eq!(games.len(), 3);
    for g in games {
        assert!(g["frames"].as_u64().unwrap() > 0);
        assert!(g["score"].as_u64().unwrap() <= 3);
    }
    // improved mode with a paired sample budget: 2 plans per sample, plus the carried plan
    // on decisions that have one
    let per = v["mean_samples_per_decision"].as_f64().unwrap();
    assert!((64.0..=65.0).contains(&per), "{per}");
    // Same seed, same games.
    let (_, again, _) = pbbot(&[
        "eval",
        "--agent",
        "pb-uniform",
        "--budget-samples",
        "32",
        "--games",
        "3",
        "--seed",
        "4",
        "--max-score",
        "3",
        "--json",
        "--threads",
        "1",
    ]);
    let w: serde_json::Value = serde_json::from_str(&again).unwrap();
    assert_eq!(v["games"], w["games"]);
}

#[test]
fn idle_agent_table() {
    let (code, out, _) = pbbot(&["eval", "--agent", "idle", "--games", "2"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("idle") && out.contains("mean ± 95% CI"),
        "{out}"
    );
}

#[test]
fn bad_flags_and_files_are_one_line_errors() {
    fails_with(&["eval", "--agent", "nope"], "unknown agent `nope`");
    fails_with(&["eval", "--agent", "flap-every-0"], "flap-every-N");
    fails_with(&["eval", "--agent", "random:2"], "random:P");
    fails_with(&["eval", "--budget-ms=-1"], "--budget-ms");
    fails_with(&["eval", "--budget-ms=nan"], "--budget-ms");
    fails_with(&["eval", "--budget-samples", "0"], "--budget-samples");
    fails_with(&["eval", "--games", "0"], "--games");
    fails_with(&["eval", "--prior-sum", "0"], "--prior-sum");
    fails_with(&["eval", "--prior-sum=-inf"], "--prior-sum");
    // Numbers that pass as numbers but would panic, never end or exhaust memory.
    fails_with(&["eval", "--budget-ms", "1e300"], "--budget-ms");
    fails_with(
        &["eval", "--budget-samples", "18446744073709551615"],
        "--budget-samples",
    );
    fails_with(&["eval", "--games", "1000000000000"], "--games");
    fails_with(&["eval", "--noise-draws", "1000000000"], "--noise-draws");
    fails_with(&["eval", "--survival-margin", "1.5"], "--survival-margin");
    fails_with(&["eval", "--survival-margin=-0.1"], "--survival-margin");
    fails_with(&["eval", "--survival-margin", "nan"], "--survival-margin");
    // What clap refuses is one line too (its usage block and pointer to --help folded).
    fails_with(
        &["eval", "--margin-from-first-flap", "maybe"],
        "possible values",
    );
    fails_with(&["eval", "--games", "abc"], "--games");
    // A cap of nothing is no game.
    fails_with(&["eval", "--max-score", "0"], "--max-score");
    fails_with(&["play", "--max-frames", "0"], "--max-frames");
    fails_with(&["demo", "--max-score", "0"], "--max-score");
    fails_with(&["experiment", "paper", "--max-score", "0"], "--max-score");
    fails_with(&["eval", "--no-such-flag"], "--no-such-flag");
    fails_with(&["no-such-command"], "no-such-command");
    fails_with(
        &[
            "eval",
            "--games",
            "2",
            "--first-game",
            "18446744073709551615",
        ],
        "--first-game",
    );
    fails_with(&["demo", "--games", "0"], "--games");
    fails_with(&["eval", "--threads", "100000"], "--threads");
    fails_with(&["experiment", "paper", "--threads", "100000"], "--threads");
    fails_with(
        &["experiment", "paper", "--epsilon-caps", "5,6"],
        "2 ε caps for 6 ε values",
    );
    fails_with(
        &["experiment", "paper", "--epsilon-caps", "1,1,1,1,1,0"],
        "every ε cap must be at least 1",
    );
    fails_with(&["experiment", "oracle", "--horizon", "0"], "--horizon");
    fails_with(&["experiment", "oracle", "--samples", "0"], "--samples");
    fails_with(&["experiment", "oracle", "--states", "0"], "--states");
    fails_with(
        &["serve", "--stdio", "--agent", "pb-cnn"],
        "cannot run pb-cnn",
    );
    fails_with(&["demo", "--budget-ms", "1e300"], "--budget-ms");
    fails_with(
        &[
            "collect",
            "--out",
            "/tmp/never.bin",
            "--frames",
            "1000000000000",
        ],
        "--frames",
    );
    fails_with(
        &["experiment", "paper", "--games", "100000000000"],
        "--games",
    );
    fails_with(&["eval", "--preset", "mario"], "unknown preset `mario`");
    // An output path that cannot be written fails before the games, not after them.
    fails_with(
        &["collect", "--frames", "100000", "--out", "/dev/null/d.json"],
        "cannot write /dev/null/d.json",
    );
    fails_with(
        &["eval", "--games", "1000", "--out", "/dev/null/e.json"],
        "cannot write /dev/null/e.json",
    );
    fails_with(
        &["play", "--trace", "/dev/null/t.jsonl"],
        "cannot write /dev/null/t.jsonl",
    );
    fails_with(
        &["fit", "--frames", "99999999999"],
        "--frames must be between 1",
    );
    fails_with(
        &[
            "play",
            "--gif",
            "/tmp/pbbot-never.gif",
            "--gif-seconds",
            "1e300",
        ],
        "--gif-seconds must be a positive number of seconds up to 600",
    );
    // A bench of days is refused, and a number far out of range is shown short.
    fails_with(&["bench", "--scale", "1e9"], "got 5 and 1e9");
    fails_with(
        &["bench", "--repeats", "100000"],
        "--repeats must be 1 to 1000",
    );
    let err = fails_with(&["eval", "--horizon-pipes", "1e300"], "got 1e300");
    assert!(err.len() < 200, "a long number is not printed whole: {err}");
    let err = fails_with(
        &[
            "train-a3c",
            "--out",
            "/tmp/pbbot-never.safetensors",
            "--gamma",
            "1e300",
        ],
        "got 1e300",
    );
    assert!(err.len() < 200, "a long number is not printed whole: {err}");
    // An --out of its own: were the check to pass, nothing lands in results/paper.
    let out = std::env::temp_dir().join(format!("pbbot-eps-{}", std::process::id()));
    let err = fails_with(
        &[
            "experiment",
            "paper",
            "--epsilons",
            "1e300",
            "--out",
            out.to_str().unwrap(),
        ],
        "got 1e300",
    );
    assert!(err.len() < 200, "a long number is not printed whole: {err}");
    let err = fails_with(
        &["eval", "--physics", "/no/such/file.toml"],
        "cannot read physics file",
    );
    assert_eq!(
        err.matches("os error").count(),
        1,
        "the OS's reason once: {err}"
    );
    let dir = std::env::temp_dir().join(format!("pbbot-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "pipe_gap = 10\n").unwrap();
    fails_with(&["eval", "--physics", bad.to_str().unwrap()], "`pipe_gap`");
    std::fs::write(&bad, "gravty = 2\n").unwrap();
    fails_with(
        &["eval", "--physics", bad.to_str().unwrap()],
        "unknown field `gravty`",
    );
    std::fs::write(&bad, "[[[").unwrap();
    fails_with(
        &["eval", "--physics", bad.to_str().unwrap()],
        "invalid physics file",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_stream_named_as_an_input_file_is_an_error_not_a_hang() {
    // /dev/zero never ends: each input is read up to its kind's bound, then refused.
    for (args, want) in [
        (
            &["eval", "--games", "1", "--physics", "/dev/zero"][..],
            "cannot read physics file /dev/zero: larger than 64 MiB",
        ),
        (
            &[
                "eval",
                "--games",
                "1",
                "--agent",
                "pb-cnn",
                "--prior",
                "/dev/zero",
            ][..],
            "/dev/zero: larger than 256 MiB",
        ),
        (
            &[
                "eval",
                "--games",
                "1",
                "--agent",
                "a3c",
                "--model",
                "/dev/zero",
            ][..],
            "/dev/zero: larger than 256 MiB",
        ),
    ] {
        fails_with(args, want);
    }
}

#[test]
fn rules_output_is_a_valid_physics_file() {
    let (code, out, _) = pbbot(&["rules", "--preset", "flappy-classic"]);
    assert_eq!(code, 0);
    let dir = std::env::temp_dir().join(format!("pbbot-rules-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("classic.toml");
    std::fs::write(&file, out).unwrap();
    let (code, _, err) = pbbot(&[
        "eval",
        "--agent",
        "idle",
        "--games",
        "1",
        "--physics",
        file.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn room_tells_a_world_no_player_can_pass() {
    let (code, out, err) = pbbot(&["room"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("room: at most 15.00 px"), "{out}");
    let dir = std::env::temp_dir().join(format!("pbbot-room-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("impossible.toml");
    // A flap that rises 75 px in a 93 px gap, and a pipe that takes 35 frames to cross.
    std::fs::write(
        &file,
        "gravity = 0.79\nflap_velocity = -10.48\nmax_fall_velocity = 10.38\n\
         pipe_speed = 2.46\npipe_gap = 93\nflap_noise_std = 0.3\n",
    )
    .unwrap();
    let (code, out, err) = pbbot(&["room", "--json", "--physics", file.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let room: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(room["margin"].is_null(), "{out}");
    assert_eq!(room["frames_in_a_pipe"], 34);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn eval_out_is_written_and_fit_prints_the_model() {
    let dir = std::env::temp_dir().join(format!("pbbot-out-{}", std::process::id()));
    let file = dir.join("sub").join("summary.json");
    let (code, _, err) = pbbot(&[
        "eval",
        "--agent",
        "idle",
        "--games",
        "2",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let summary = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap()
    };
    let v = summary();
    assert_eq!(v["agent"], "idle");
    assert!(v.get("options").is_none(), "no planner, no planner options");
    // A planner's summary names every option it played with, flags included.
    let (code, _, err) = pbbot(&[
        "eval",
        "--games",
        "1",
        "--budget-samples",
        "16",
        "--max-score",
        "1",
        "--margin-from-first-flap",
        "false",
        "--terminal-spread",
        "true",
        "--clearance",
        "3",
        "--survival-margin",
        "0",
        "--expect-unseen-gap",
        "true",
        "--exact-first-move",
        "true",
        "--measured-noise-check",
        "false",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v = summary();
    assert_eq!(v["options"]["margin_from_first_flap"], false);
    assert_eq!(v["options"]["terminal_spread"], true);
    assert_eq!(v["options"]["clearance"], 3.0);
    assert_eq!(v["options"]["survival_margin"], 0.0);
    assert_eq!(v["options"]["expect_unseen_gap"], true);
    assert_eq!(v["options"]["exact_first_move"], true);
    assert_eq!(v["options"]["measured_noise_check"], false);
    assert_eq!(v["options"]["pilot"], 1.0, "the improved mode's");
    let (code, out, _) = pbbot(&["fit", "--frames", "200"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("gravity") && out.contains("fit converged"),
        "{out}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The binary, run on `args` in a shell that forbids it to write any byte to a regular file
/// (`ulimit -f 0`, with SIGXFSZ ignored so that a write fails with EFBIG, as a full disk's
/// would fail, rather than killing the process).
fn pbbot_on_a_full_disk(args: &[&str]) -> Command {
    let mut shell = Command::new("sh");
    shell
        .arg("-c")
        .arg(r#"trap "" XFSZ; ulimit -f 0 && exec "$0" "$@""#)
        .arg(env!("CARGO_BIN_EXE_pbbot"))
        .args(args);
    shell
}

/// Runs [`pbbot_on_a_full_disk`] with its stdout going to `stdout`; its exit code and stderr.
fn pbbot_unable_to_write(args: &[&str], stdout: std::process::Stdio) -> (i32, String) {
    let out = pbbot_on_a_full_disk(args)
        .stdout(stdout)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_write_that_fails_midway_keeps_the_saved_file_and_leaves_no_temporary() {
    let dir = std::env::temp_dir().join(format!("pbbot-full-{}", std::process::id()));
    let summary = dir.join("summary.json");
    let dataset = dir.join("data.json");
    let saved = |args: &[&str]| {
        let (code, _, err) = pbbot(args);
        assert_eq!(code, 0, "{err}");
    };
    let idle_eval = |games: &'static str| {
        let out = summary.to_str().unwrap();
        ["eval", "--agent", "idle", "--games", games, "--out", out]
    };
    saved(&idle_eval("2"));
    let collect = |frames: &'static str| {
        [
            "collect",
            "--agent",
            "random:0.12",
            "--frames",
            frames,
            "--max-frames",
            "50",
            "--out",
            dataset.to_str().unwrap(),
        ]
    };
    saved(&collect("60"));
    let before = [&summary, &dataset].map(|f| std::fs::read(f).unwrap());
    // The same writes again, each of a different file's worth, into a disk that takes nothing;
    // then a table printed into a file on it.
    let table = dir.join("table.txt");
    let piped = std::process::Stdio::piped;
    let into_table = || std::fs::File::create(&table).unwrap().into();
    for (args, stdout, want) in [
        (
            &idle_eval("3")[..],
            piped(),
            format!("cannot write {}", summary.display()),
        ),
        (
            &collect("90")[..],
            piped(),
            format!("cannot write {}", dataset.display()),
        ),
        (
            &["eval", "--agent", "idle", "--games", "2"][..],
            into_table(),
            "error: cannot write to stdout: ".into(),
        ),
    ] {
        let (code, err) = pbbot_unable_to_write(args, stdout);
        assert_ne!(code, 0, "{args:?} must fail: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.contains(&want), "{args:?}: {err:?} lacks {want:?}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err:?}");
    }
    std::fs::remove_file(&table).unwrap();
    let after = [&summary, &dataset].map(|f| std::fs::read(f).unwrap());
    assert_eq!(after, before, "what was saved is kept byte for byte");
    let mut left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["data.json", "summary.json"], "no temporary is left");
    std::fs::remove_dir_all(&dir).ok();
}

fn shipped_prior() -> String {
    format!(
        "{}/../../models/prior-default.safetensors",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn pb_cnn_plays_with_the_shipped_prior_and_reports_prior_time() {
    let prior = shipped_prior();
    let (code, out, err) = pbbot(&[
        "eval",
        "--agent",
        "pb-cnn",
        "--prior",
        &prior,
        "--budget-samples",
        "16",
        "--games",
        "2",
        "--max-score",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["agent"], "pb-cnn");
    assert!(v["mean_prior_ms"].as_f64().unwrap() > 0.0);
    let (code, out, _) = pbbot(&["prior", "--prior", &prior]);
    assert_eq!(code, 0);
    assert!(
        out.contains("must climb") && out.contains("must fall"),
        "{out}"
    );
}

#[test]
fn bad_prior_and_dataset_files_are_one_line_errors() {
    let dir = std::env::temp_dir().join(format!("pbbot-badprior-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let junk = dir.join("junk.safetensors");
    std::fs::write(&junk, b"\x10\x00\x00\x00\x00\x00\x00\x00{not json}").unwrap();
    fails_with(
        &[
            "eval",
            "--agent",
            "pb-cnn",
            "--prior",
            junk.to_str().unwrap(),
        ],
        "corrupt",
    );
    fails_with(
        &[
            "eval",
            "--agent",
            "pb-cnn",
            "--prior",
            "/no/model.safetensors",
        ],
        "cannot access model file",
    );
    let data = dir.join("data.json");
    std::fs::write(&data, b"{\"format\": \"pbbot-dataset\"").unwrap();
    fails_with(
        &train_prior(&data, &dir.join("m.safetensors"), &[]),
        "corrupt or truncated",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn collect_then_train_a_tiny_prior() {
    let dir = std::env::temp_dir().join(format!("pbbot-collect-{}", std::process::id()));
    let data = dir.join("d.json");
    let model = dir.join("m.safetensors");
    let (code, out, err) = pbbot(&[
        "collect",
        "--agent",
        "random:0.12",
        "--frames",
        "150",
        "--max-frames",
        "50",
        "--out",
        data.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("wrote"), "{out}");
    let short = ["--delta", "5", "--heldout", "0.2"];
    let (code, _, err) = pbbot(&train_prior(
        &data,
        &model,
        &[&["--epochs", "1"], &short[..]].concat(),
    ));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("epoch   1"), "{err}");
    let csv = std::fs::read_to_string(model.with_extension("loss.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2, "{csv}");
    assert!(model.with_extension("json").exists());
    // Resuming beside a loss curve it cannot read fails and leaves that file as it was.
    let bad = dir.join("bad.loss.csv");
    std::fs::write(&bad, [0xff, 0xfe]).unwrap();
    let resume = [
        "--epochs",
        "2",
        "--resume",
        "--loss-csv",
        bad.to_str().unwrap(),
    ];
    fails_with(
        &train_prior(&data, &model, &[&short[..], &resume[..]].concat()),
        "cannot resume the loss curve",
    );
    assert_eq!(std::fs::read(&bad).unwrap(), [0xff, 0xfe]);
    // No held-out set, no model: what this program writes must load.
    let none = dir.join("none.safetensors");
    fails_with(&train_prior(&data, &none, &["--heldout", "0"]), "--heldout");
    assert!(!none.exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// The arguments of `pbbot train-prior --data DATA --out OUT`, then `extra`.
fn train_prior<'a>(
    data: &'a std::path::Path,
    out: &'a std::path::Path,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let paths = [data, out].map(|p| p.to_str().expect("a UTF-8 temporary path"));
    let mut args = vec!["train-prior", "--data", paths[0], "--out", paths[1]];
    args.extend_from_slice(extra);
    args
}

/// Runs `pbbot serve --stdio` on `input` lines and returns the reply lines.
fn serve(input: &str, extra: &[&str]) -> Vec<serde_json::Value> {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_pbbot"))
        .args([
            "serve",
            "--stdio",
            "--agent",
            "pb-uniform",
            "--budget-samples",
            "64",
        ])
        .args(extra)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("every reply is one JSON line"))
        .collect()
}

#[test]
fn protocol_survives_bad_messages_and_plays_a_game() {
    let mut input = String::new();
    input.push_str("{\"type\":\"obs\",\"bird\":{\"x\":57,\"y\":200},\"ground_y\":404.48}\n"); // before hello
    input.push_str("{\"type\":\"hello\",\"version\":1}\n");
    input.push_str("not json\n");
    input.push_str("{\"type\":\"obs\",\"bird\":{\"x\":57,\"y\":200},\"ground_y\":404.48}\n"); // before reset
    input.push_str("{\"type\":\"jump\"}\n");
    input.push_str(&format!(
        "{{\"type\":\"obs\",\"pad\":\"{}\"}}\n",
        "x".repeat(1 << 21)
    )); // oversized
    input.push_str("{\"type\":\"reset\",\"seed\":3}\n");
    input.push_str("{\"type\":\"obs\",\"bird\":{\"x\":57,\"y\":\"high\"},\"ground_y\":404.48}\n");
    // A real game from our env, fed frame by frame through the protocol.
    let mut env = flappy_env();
    let (mut obs, _) = env.reset(3);
    let n_frames = 40;
    for _ in 0..n_frames {
        input.push_str(&obs_line(&obs));
        let a = if obs.bird.y > 250.0 {
            flappy::Action::Flap
        } else {
            flappy::Action::Idle
        };
        obs = env.step(a).obs;
    }
    input.push_str("{\"type\":\"end\",\"score\":0}\n");
    let replies = serve(&input, &[]);
    let kinds: Vec<&str> = replies
        .iter()
        .map(|r| r["type"].as_str().unwrap())
        .collect();
    assert_eq!(
        &kinds[..8],
        &[
            "error", "hello", "error", "error", "error", "error", "ready", "error"
        ]
    );
    assert!(
        replies[0]["message"]
            .as_str()
            .unwrap()
            .contains("hello first")
    );
    assert!(replies[3]["message"].as_str().unwrap().contains("reset"));
    assert!(
        replies[5]["message"]
            .as_str()
            .unwrap()
            .contains("longer than")
    );
    assert_eq!(replies[1]["actions"], serde_json::json!(["idle", "flap"]));
    let actions = &replies[8..8 + n_frames];
    assert!(
        actions
            .iter()
            .all(|r| r["type"] == "action" && r["action"].as_u64().unwrap() <= 1)
    );
    assert_eq!(replies.last().unwrap()["type"], "ok");
    // By the end the bot has fitted gravity from what it was shown.
    let last = &actions[n_frames - 1];
    assert!(
        !last["defaults_in_use"]
            .as_array()
            .unwrap()
            .iter()
            .any(|d| d == "gravity"),
        "{last}"
    );
}

#[test]
fn protocol_v2_takes_hints_reports_the_model_and_refuses_what_v1_let_through() {
    let mut input = String::new();
    for bad in [
        r#"{"type":"hello","version":"2"}"#,
        r#"{"type":"hello","version":3}"#,
        r#"{"type":"hello","version":2,"ceiling":"sticky"}"#,
    ] {
        input.push_str(bad);
        input.push('\n');
    }
    input.push_str("{\"type\":\"hello\",\"version\":2,\"ceiling\":\"kills\"}\n");
    for bad in [
        r#"{"type":"reset","seed":-3}"#,
        r#"{"type":"reset","seed":"abc"}"#,
        r#"{"type":"model"}"#,
    ] {
        input.push_str(bad);
        input.push('\n');
    }
    input.push_str("{\"type\":\"reset\",\"seed\":4}\n");
    for bad in [
        r#"{"type":"obs","bird":{"x":57,"y":200},"ground_y":404.48,"screen":{"w":-288,"h":512}}"#,
        r#"{"type":"obs","bird":{"polygon":[[57,200],[91,200]]},"ground_y":404.48}"#,
        r#"{"type":"obs","bird":{"x":57,"y":200},"pipes":[{"x":100}],"ground_y":404.48}"#,
    ] {
        input.push_str(bad);
        input.push('\n');
    }
    // One-sided pipes and a rotated bird (its corners) are observations.
    input.push_str(r#"{"type":"obs","bird":{"polygon":[[60,200],[90,195],[93,219],[62,225]]},"pipes":[{"x":200,"gap_bottom":300},{"x":260,"gap_top":100}],"ground_y":404.48}"#);
    input.push('\n');
    input.push_str("{\"type\":\"end\",\"cause\":\"lava\"}\n");
    input.push_str("{\"type\":\"end\",\"cause\":\"pipe\"}\n");
    input.push_str("{\"type\":\"model\"}\n");
    let replies = serve(&input, &[]);
    let kinds: Vec<&str> = replies
        .iter()
        .map(|r| r["type"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds,
        [
            "error", "error", "error", "hello", "error", "error", "error", "ready", "error",
            "error", "error", "action", "error", "ok", "model"
        ],
        "{replies:?}"
    );
    assert_eq!(replies[3]["version"], 2);
    assert!(
        replies[0]["message"]
            .as_str()
            .unwrap()
            .contains("as an integer")
    );
    assert!(
        replies[4]["message"]
            .as_str()
            .unwrap()
            .contains("seed must be an integer")
    );
    assert!(replies[8]["message"].as_str().unwrap().contains("screen"));
    assert_eq!(replies[14]["model"]["ceiling"], "kills", "told, not seen");
}

#[test]
fn a_game_played_through_the_protocol_teaches_the_server_its_physics() {
    use std::io::{BufRead, BufReader, Write};
    let mut child = Command::new(env!("CARGO_BIN_EXE_pbbot"))
        .args(["serve", "--stdio", "--budget-samples", "64"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut to_server = child.stdin.take().unwrap();
    let mut from_server = BufReader::new(child.stdout.take().unwrap());
    let mut ask = |line: &str| -> serde_json::Value {
        to_server.write_all(line.as_bytes()).unwrap();
        to_server.flush().unwrap();
        let mut reply = String::new();
        from_server.read_line(&mut reply).unwrap();
        serde_json::from_str(&reply).unwrap()
    };
    assert_eq!(ask("{\"type\":\"hello\",\"version\":2}\n")["type"], "hello");
    assert_eq!(ask("{\"type\":\"reset\",\"seed\":4}\n")["type"], "ready");
    // A path-flap game of our env, stepped with the server's actions.
    let mut env = flappy::Env::new(flappy::Preset::PathFlap.rules(), flappy::Limits::default());
    let (mut obs, _) = env.reset(4);
    for _ in 0..600 {
        let reply = ask(&obs_line(&obs));
        let action = flappy::Action::from_index(reply["action"].as_u64().unwrap() as usize);
        let step = env.step(action);
        assert!(!step.terminated, "the bot crashed: {:?}", step.info);
        obs = step.obs;
    }
    let model = ask("{\"type\":\"model\"}\n");
    assert_eq!(model["model"]["flap"]["kind"], "path", "{model}");
    assert_eq!(
        model["model"]["flap"]["path"].as_array().unwrap().len(),
        7,
        "{model}"
    );
    assert_eq!(
        ask("{\"type\":\"end\",\"cause\":\"ceiling\"}\n")["type"],
        "ok"
    );
    assert_eq!(
        ask("{\"type\":\"model\"}\n")["model"]["ceiling"],
        "kills",
        "learned from the end"
    );
    drop(to_server);
    assert!(child.wait().unwrap().success());
}

fn flappy_env() -> flappy::Env {
    flappy::Env::new(flappy::Preset::Dqn.rules(), flappy::Limits::default())
}

fn obs_line(obs: &flappy::Observation) -> String {
    let pipes: Vec<serde_json::Value> = obs
        .pipes()
        .iter()
        .map(|p| serde_json::json!({"x": p.x, "gap_top": p.gap_top, "gap_bottom": p.gap_bottom, "width": p.width}))
        .collect();
    let msg = serde_json::json!({"type": "obs", "bird": {"x": obs.bird.x, "y": obs.bird.y, "w": obs.bird.w, "h": obs.bird.h},
        "pipes": pipes, "ground_y": obs.ground_y, "screen": {"w": obs.screen_width, "h": obs.screen_height}});
    format!("{msg}\n")
}

#[test]
fn train_a3c_writes_model_and_curve_resumes_and_evaluates() {
    let dir = std::env::temp_dir().join(format!("pbbot-a3c-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("a.safetensors");
    let model_s = model.to_str().unwrap();
    let base = [
        "train-a3c",
        "--workers",
        "1",
        "--hidden",
        "8",
        "--log-every",
        "2000",
        "--checkpoint-every",
        "4000",
        "--quiet",
        "--out",
        model_s,
    ];
    let (code, out, err) = pbbot(&[&base[..], &["--frames", "6000"]].concat());
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("wrote"), "{out}");
    let curve = std::fs::read_to_string(dir.join("a.curve.csv")).unwrap();
    assert!(curve.starts_with("frames,wall_s,episodes,mean_score_100"));
    let rows = curve.lines().count() - 1;
    assert!(rows >= 3, "{curve}");
    // Resuming continues from the saved frames and keeps the old rows.
    let (code, _, err) = pbbot(&[&base[..], &["--frames", "10000", "--resume"]].concat());
    assert_eq!(code, 0, "{err}");
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("a.json")).unwrap()).unwrap();
    let frames = meta["state"]["frames"].as_u64().unwrap();
    assert!((10_000..10_100).contains(&frames), "{frames}");
    let curve2 = std::fs::read_to_string(dir.join("a.curve.csv")).unwrap();
    assert!(curve2.starts_with(curve[..curve.len() - 1].rsplit_once('\n').unwrap().0));
    assert!(curve2.lines().count() > curve.lines().count());
    // Nothing left to do, another kind of network, or a bad flag: one-line errors.
    fails_with(
        &[&base[..], &["--frames", "5000", "--resume"]].concat(),
        "raise --frames",
    );
    fails_with(
        &[
            &base[..],
            &["--frames", "20000", "--resume", "--obs", "pixels"],
        ]
        .concat(),
        "cannot resume",
    );
    // A curve it cannot read is not replaced by a fresh one: that would lose its rows.
    let bad_curve = dir.join("bad.curve.csv");
    std::fs::write(&bad_curve, [0xff, 0xfe, b'\n']).unwrap();
    fails_with(
        &[
            &base[..],
            &[
                "--frames",
                "20000",
                "--resume",
                "--curve",
                bad_curve.to_str().unwrap(),
            ],
        ]
        .concat(),
        "cannot resume the curve",
    );
    assert_eq!(std::fs::read(&bad_curve).unwrap(), [0xff, 0xfe, b'\n']);
    fails_with(&["train-a3c", "--out", model_s, "--gamma", "2"], "--gamma");
    for sample in [false, true] {
        let mut args = vec![
            "eval",
            "--agent",
            "a3c",
            "--model",
            model_s,
            "--games",
            "3",
            "--max-score",
            "5",
            "--json",
        ];
        if sample {
            args.push("--sample");
        }
        let (code, out, err) = pbbot(&args);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["agent"], "a3c-features");
    }
    let junk = dir.join("junk.safetensors");
    std::fs::write(&junk, b"junk").unwrap();
    fails_with(
        &["eval", "--agent", "a3c", "--model", junk.to_str().unwrap()],
        "not a pbbot A3C model",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_silent_tcp_client_does_not_block_the_others() {
    use std::io::{BufRead, BufReader, Write};
    let mut server = Command::new(env!("CARGO_BIN_EXE_pbbot"))
        .args(["serve", "--tcp", "127.0.0.1:0", "--budget-samples", "16"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut log = BufReader::new(server.stderr.take().unwrap());
    let mut line = String::new();
    log.read_line(&mut line).unwrap();
    let addr = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap()
        .to_string();
    // One client that says nothing, one that stops half-way through a line.
    let _silent = std::net::TcpStream::connect(&addr).unwrap();
    let mut half = std::net::TcpStream::connect(&addr).unwrap();
    half.write_all(b"{\"type\":\"hel").unwrap();
    let working = std::net::TcpStream::connect(&addr).unwrap();
    working
        .set_read_timeout(Some(std::time::Duration::from_secs(10)))
        .unwrap();
    let mut to = working.try_clone().unwrap();
    let mut from = BufReader::new(working);
    to.write_all(b"{\"type\":\"hello\",\"version\":2}\n")
        .unwrap();
    let mut reply = String::new();
    from.read_line(&mut reply)
        .expect("served while others hang");
    assert!(reply.contains("\"hello\""), "{reply}");
    server.kill().unwrap();
    let _ = server.wait();
}

#[test]
fn a_server_whose_log_cannot_be_written_goes_on_serving() {
    use std::io::{BufRead, BufReader, Write};
    // The log is a file on a full disk, so the server's address cannot be read from it: take
    // a free port first.
    let free = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = free.local_addr().unwrap().to_string();
    drop(free);
    let log = std::env::temp_dir().join(format!("pbbot-full-log-{}", std::process::id()));
    let mut server = pbbot_on_a_full_disk(&["serve", "--tcp", &addr, "--budget-samples", "16"])
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let connect = || {
        for _ in 0..200 {
            if let Ok(s) = std::net::TcpStream::connect(&addr) {
                return s;
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        panic!("the server never listened on {addr}");
    };
    // Each session's end is logged, and each log line fails; the next client is still served.
    for client in 0..3 {
        let stream = connect();
        stream
            .set_read_timeout(Some(std::time::Duration::from_secs(10)))
            .unwrap();
        let mut to = stream.try_clone().unwrap();
        to.write_all(b"{\"type\":\"hello\",\"version\":2}\n")
            .unwrap();
        let mut reply = String::new();
        BufReader::new(stream).read_line(&mut reply).unwrap();
        assert!(reply.contains("\"hello\""), "client {client}: {reply:?}");
        drop((to, reply));
        // Time for the server to see the session end and fail to log it.
        std::thread::sleep(std::time::Duration::from_millis(300));
    }
    assert!(server.try_wait().unwrap().is_none(), "the server is up");
    server.kill().unwrap();
    let _ = server.wait();
    assert_eq!(
        std::fs::metadata(&log).unwrap().len(),
        0,
        "nothing was logged"
    );
    std::fs::remove_file(&log).ok();
}

#[test]
fn the_default_models_resolve_from_any_working_directory() {
    // The shipped defaults are paths relative to the repository root; from elsewhere they are
    // found beside the binary, in every command that takes them.
    let elsewhere = std::env::temp_dir().join(format!("pbbot-cwd-{}", std::process::id()));
    std::fs::create_dir_all(&elsewhere).unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_pbbot"))
            .args(args)
            .current_dir(&elsewhere)
            .output()
            .expect("runs")
    };
    let out = run(&[
        "eval",
        "--agent",
        "pb-cnn",
        "--budget-samples",
        "4",
        "--games",
        "1",
        "--max-score",
        "1",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let oracle = elsewhere.join("oracle");
    let out = run(&[
        "experiment",
        "oracle",
        "--quick",
        "--states",
        "2",
        "--samples",
        "4",
        "--quiet",
        "--out",
        oracle.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A copy of the binary outside the repository (as `cargo install` makes) still finds
    // them, in the checkout it was built from.
    let copy = elsewhere.join("bin/pbbot");
    std::fs::create_dir_all(copy.parent().unwrap()).unwrap();
    if std::fs::hard_link(env!("CARGO_BIN_EXE_pbbot"), &copy).is_err() {
        std::fs::copy(env!("CARGO_BIN_EXE_pbbot"), &copy).unwrap();
    }
    let out = Command::new(&copy)
        .args(["prior"])
        .current_dir(&elsewhere)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&elsewhere).ok();
}

#[test]
fn a_trace_has_one_line_per_decision_with_what_the_bot_saw() {
    let dir = std::env::temp_dir().join(format!("pbbot-trace-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("trace.jsonl");
    let (code, out, err) = pbbot(&[
        "play",
        "--budget-samples",
        "16",
        "--seed",
        "3",
        "--max-score",
        "1",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let frames: usize = out
        .split(" in ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no frame count in {out:?}"));
    let text = std::fs::read_to_string(&trace).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), frames, "one decision per frame");
    let mut last_y = None;
    for (k, line) in lines.iter().enumerate() {
        assert_eq!(line["frame"].as_u64(), Some(k as u64));
        assert!(line["decision"]["samples"].as_u64().unwrap() > 0);
        let y = line["bird"]["y"].as_f64().expect("bird box");
        assert!(line["bird"]["h"].as_f64().unwrap() > 0.0);
        assert!(
            line["model"]["defaults_in_use"].is_array(),
            "the fitted model"
        );
        let pipes = line["pipes"].as_array().expect("pipes");
        for p in pipes {
            assert!(p["gap_top"].as_f64().unwrap() < p["gap_bottom"].as_f64().unwrap());
        }
        // Away from the top, the velocity estimate is the change in height the bot saw.
        if let Some(prev) = last_y.filter(|p: &f64| *p > 0.0 && y > 0.0) {
            let v = line["velocity"].as_f64().unwrap();
            assert!(
                (y - prev - v).abs() < 1e-9,
                "frame {k}: {y} - {prev} vs {v}"
            );
        }
        last_y = Some(y);
    }
    std::fs::remove_dir_all(&dir).ok();
}
