"""Bot: the same games as the CLI, frame for frame; protocol observations; diagnostics;
flappy-bird-gymnasium in-process; errors."""

import json
import os
import pathlib
import pickle
import subprocess
import sys
import threading

import numpy as np
import pbbot
import pytest

BRIDGE = pathlib.Path(__file__).resolve().parents[3] / "bridges" / "gymnasium"


def play(bot, env, seed=None, limit=5000):
    """One game: (info, actions)."""
    obs, info = env.reset(seed=seed) if seed is not None else env.reset()
    bot.reset(info["seed"])
    actions = []
    for _ in range(limit):
        a = bot.act(obs)
        actions.append(a)
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            bot.game_over(info.get("crash"))
            return info, actions
    raise AssertionError("game did not end")


def cli(binary, *args):
    subprocess.run([binary, *args], check=True, capture_output=True)


def test_a_game_equals_pbbot_play_decision_for_decision(pbbot_binary, tmp_path):
    env = pbbot.FlappyBirdEnv(obs="positions", max_score=4)
    info, actions = play(pbbot.Bot(budget_samples=32), env, seed=5)
    trace = tmp_path / "trace.jsonl"
    cli(pbbot_binary, "play", "--agent", "pb-uniform", "--budget-samples", "32", "--seed", str(info["seed"]),
        "--max-score", "4", "--trace", str(trace))
    cli_actions = [json.loads(line)["decision"]["action"] for line in trace.read_text().splitlines()]
    assert actions == cli_actions


@pytest.mark.parametrize(
    "agent, extra",
    [
        ("pb-uniform", ["--budget-samples", "32"]),
        ("pb-uniform", ["--budget-samples", "32", "--mode", "paper"]),
        ("pb-cnn", ["--budget-samples", "16"]),
        ("a3c", []),
    ],
)
def test_three_seeded_games_equal_pbbot_eval(pbbot_binary, shipped_models, tmp_path, agent, extra):
    out = tmp_path / "eval.json"
    cli(pbbot_binary, "eval", "--agent", agent, *extra, "--games", "3", "--seed", "9", "--max-score", "3",
        "--threads", "1", "--prior", shipped_models["prior"], "--model", shipped_models["a3c"],
        "--json", "--out", str(out))
    expected = [(g["seed"], g["score"], g["frames"]) for g in json.loads(out.read_text())["games"]]
    kwargs = {"agent": agent, "prior": shipped_models["prior"], "model": shipped_models["a3c"]}
    if "--budget-samples" in extra:
        kwargs["budget_samples"] = int(extra[extra.index("--budget-samples") + 1])
    if "--mode" in extra:
        kwargs["mode"] = "paper"
    bot = pbbot.Bot(**kwargs)
    env = pbbot.FlappyBirdEnv(obs="positions", max_score=3)
    got = []
    for k in range(3):
        info, _ = play(bot, env, seed=9 if k == 0 else None)
        got.append((info["seed"], info["score"], info["frames"]))
        # eval gives each game a fresh agent; so does this test.
        bot = pbbot.Bot(**kwargs)
    assert got == expected


def as_message(positions):
    """A positions observation as the agent protocol's observation dict."""
    p = positions
    pipes = [
        {"x": p[8 + 4 * i], "width": p[9 + 4 * i], "gap_top": p[10 + 4 * i], "gap_bottom": p[11 + 4 * i]}
        for i in range(int(p[7]))
    ]
    return {
        "bird": {"x": p[0], "y": p[1], "w": p[2], "h": p[3]},
        "pipes": pipes,
        "ground_y": p[4],
        "screen": {"w": p[5], "h": p[6]},
    }


def test_protocol_dicts_and_positions_give_the_same_decisions():
    env = pbbot.FlappyBirdEnv(obs="positions", max_score=3)
    a, b = pbbot.Bot(budget_samples=24), pbbot.Bot(budget_samples=24)
    obs, info = env.reset(seed=2)
    a.reset(info["seed"])
    b.reset(info["seed"])
    while True:
        x, y = a.act(obs), b.act(as_message(obs.tolist()))
        assert x == y
        obs, _, term, trunc, _ = env.step(x)
        if term or trunc:
            break


def test_last_decision_reports_the_search_and_the_fitted_physics():
    env = pbbot.FlappyBirdEnv(obs="positions")
    bot = pbbot.Bot(budget_samples=64)
    assert bot.last_decision is None
    obs, info = env.reset(seed=0)
    bot.reset(info["seed"])
    for _ in range(30):
        obs = env.step(bot.act(obs))[0]
    d = bot.last_decision
    assert d["samples"] >= 64 and 0 <= d["survivors"] <= d["samples"]
    assert d["horizon"] >= 1 and len(d["alpha"]) == 2 and d["alpha_prior"] == [1.0, 1.0]
    assert 0 < d["decision_ms"] <= d["act_ms"]
    # After 30 frames the fit has seen gravity (1 px/frame²) and flaps that set the velocity.
    assert d["physics"]["idle"]["gamma"]["mean"] == pytest.approx(1.0, abs=0.05)
    assert d["physics"]["flap"]["kind"] == "set"


def test_bots_in_threads_play_the_games_they_play_alone():
    def game(seed):
        env = pbbot.FlappyBirdEnv(obs="positions", max_score=3)
        return play(pbbot.Bot(budget_samples=64), env, seed=seed)

    alone = [game(s) for s in range(4)]
    together = [None] * 4

    def run(i):
        together[i] = game(i)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert together == alone


def test_plays_flappy_bird_gymnasium_in_process():
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    sys.path.insert(0, str(BRIDGE))
    import pbbot_bridge

    saved = []
    summary = pbbot_bridge.run(
        pbbot_bridge.InProcessBot(budget_samples=128), games=3, seed=0, max_score=10, save=saved.append
    )
    assert len(summary["games"]) == 3 and all(g["frames"] > 0 for g in summary["games"])
    # After each game but the last, the games so far: a session stopped early keeps them.
    assert [len(s["games"]) for s in saved] == [1, 2]
    assert all(s["games_requested"] == 3 for s in saved) and "games_requested" not in summary
    assert saved[1]["games"] == summary["games"][:2]
    # The bot fits that game's physics online; it must pass pipes in it.
    assert summary["max_score"] >= 1, summary


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"agent": "dqn"}, "agent"),
        ({"mode": "fast"}, "mode"),
        ({"budget_ms": 0}, "budget_ms"),
        ({"budget_ms": float("nan")}, "budget_ms"),
        ({"budget_samples": 0}, "budget_samples"),
        ({"budget_ms": 1, "budget_samples": 8}, "budget_samples"),
        ({"alpha0": -1}, "alpha0"),
        ({"prior_sum": 0}, "prior_sum"),
        ({"agent": "pb-cnn"}, "prior"),
        ({"agent": "a3c"}, "model"),
    ],
)
def test_bad_arguments_raise_value_errors_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        pbbot.Bot(**kwargs)


def test_model_files_that_are_missing_or_corrupt_raise_model_file_errors(tmp_path):
    with pytest.raises(pbbot.ModelFileError):
        pbbot.Bot(agent="pb-cnn", prior=tmp_path / "missing.safetensors")
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"\x08\x00\x00\x00\x00\x00\x00\x00{}garbage")
    for kwargs in ({"agent": "pb-cnn", "prior": bad}, {"agent": "a3c", "model": bad}):
        with pytest.raises(pbbot.ModelFileError):
            pbbot.Bot(**kwargs)
    assert issubclass(pbbot.ModelFileError, OSError)


def test_bad_observations_raise_value_errors():
    bot = pbbot.Bot(budget_samples=8)
    with pytest.raises(ValueError, match="40 values"):
        bot.act(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        bot.act(np.full(pbbot.POSITIONS_LEN, np.nan))
    with pytest.raises(ValueError, match="observation"):
        bot.act({"bird": {"x": 1}})
    with pytest.raises(ValueError, match="observation"):
        bot.act({"bird": {"x": 57, "y": 200}, "ground_y": 400, "pipes": [{"x": 1, "gap_top": 300, "gap_bottom": 100}]})
    with pytest.raises(ValueError, match="cause"):
        bot.game_over("lava")


def test_pickling_a_bot_is_refused_with_a_clear_error():
    with pytest.raises(TypeError, match="cannot be pickled"):
        pickle.dumps(pbbot.Bot())
