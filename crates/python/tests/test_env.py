"""FlappyBirdEnv: Gymnasium's API contract, seeding, the game's laws, bad arguments, pickling."""

import pickle

import gymnasium
import numpy as np
import pbbot
import pytest
from gymnasium.utils.env_checker import check_env

MODES = ["positions", "features", "pixels"]


@pytest.mark.parametrize("obs", MODES)
def test_passes_gymnasiums_env_checker(obs):
    env = gymnasium.make("pbbot/FlappyBird-v0", obs=obs, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("obs", MODES)
def test_observations_have_the_declared_shape_and_type(obs):
    env = pbbot.FlappyBirdEnv(obs=obs)
    first, info = env.reset(seed=3)
    assert env.observation_space.contains(first)
    assert first.dtype == env.observation_space.dtype and first.shape == env.observation_space.shape
    assert set(info) >= {"score", "frames", "seed"}
    o, r, terminated, truncated, info = env.step(1)
    assert env.observation_space.contains(o)
    assert isinstance(r, float) and isinstance(terminated, bool) and isinstance(truncated, bool)


def test_render_is_the_screen_in_colour():
    env = pbbot.FlappyBirdEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (512, 288, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3
    assert pbbot.FlappyBirdEnv().render() is None


def play(env, seed=None, actions=None):
    obs, info = env.reset(seed=seed) if seed is not None else env.reset()
    trace = [obs.copy()]
    for k in range(2000):
        a = actions[k % len(actions)] if actions else 0
        obs, r, term, trunc, info = env.step(a)
        trace.append(obs.copy())
        if term or trunc:
            break
    return info, np.array(trace)


def test_a_seed_replays_the_game_and_later_resets_play_the_runs_next_games():
    env = pbbot.FlappyBirdEnv()
    flaps = [1] + [0] * 8
    first = [play(env, seed=11, actions=flaps)] + [play(env, actions=flaps) for _ in range(2)]
    again = [play(env, seed=11, actions=flaps)] + [play(env, actions=flaps) for _ in range(2)]
    for (info_a, trace_a), (info_b, trace_b) in zip(first, again):
        assert info_a == info_b and np.array_equal(trace_a, trace_b)
    seeds = [info["seed"] for info, _ in first]
    assert len(set(seeds)) == 3, "each reset() plays a new game"


def test_an_unseeded_env_draws_its_run_from_entropy():
    a, b = pbbot.FlappyBirdEnv(), pbbot.FlappyBirdEnv()
    assert a.reset()[1]["seed"] != b.reset()[1]["seed"]


def test_the_bird_falls_by_gravity_and_a_flap_sets_its_velocity():
    env = pbbot.FlappyBirdEnv()
    obs, _ = env.reset(seed=0)
    ys = [obs[1]]
    for _ in range(4):
        ys.append(env.step(0)[0][1])
    v = np.diff(ys)
    assert np.allclose(np.diff(v), 1.0), "dqn gravity is 1 px/frame²"
    y_before = ys[-1]
    y_after = env.step(1)[0][1]
    assert y_after - y_before == pytest.approx(-9.0), "dqn flap sets the velocity to −9"


def test_physics_as_dict_and_file_change_the_rules(tmp_path):
    env = pbbot.FlappyBirdEnv(physics={"gravity": 0.5})
    obs, _ = env.reset(seed=0)
    y = [obs[1]] + [env.step(0)[0][1] for _ in range(3)]
    assert np.allclose(np.diff(np.diff(y)), 0.5)
    f = tmp_path / "p.toml"
    f.write_text("gravity = 2.0\n")
    env = pbbot.FlappyBirdEnv(physics=f)
    obs, _ = env.reset(seed=0)
    y = [obs[1]] + [env.step(0)[0][1] for _ in range(3)]
    assert np.allclose(np.diff(np.diff(y)), 2.0)
    assert "gravity = 2.0" in env.physics_toml


def test_max_score_truncates():
    env = pbbot.FlappyBirdEnv(max_score=1, obs="positions")
    bot = pbbot.Bot(budget_samples=64)
    obs, info = env.reset(seed=1)
    bot.reset(info["seed"])
    while True:
        obs, _, term, trunc, info = env.step(bot.act(obs))
        if term or trunc:
            break
    assert trunc and not term and info["score"] == 1


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"obs": "rgb"}, "obs"),
        ({"preset": "nope"}, "preset"),
        ({"render_mode": "human"}, "render_mode"),
        ({"max_score": 0}, "max_score"),
        ({"physics": {"gravity": "heavy"}}, "gravity"),
        ({"physics": {"no_such_rule": 1}}, "no_such_rule"),
        ({"physics": {"pipe_gap": -5}}, "pipe_gap"),
    ],
)
def test_bad_arguments_raise_value_errors_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        pbbot.FlappyBirdEnv(**kwargs)


def test_a_missing_physics_file_is_an_os_error(tmp_path):
    with pytest.raises(OSError, match="cannot read physics file"):
        pbbot.FlappyBirdEnv(physics=tmp_path / "missing.toml")
    with pytest.raises(TypeError):
        pbbot.FlappyBirdEnv(physics=42)


def test_bad_actions_raise():
    env = pbbot.FlappyBirdEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(2)
    with pytest.raises(TypeError):
        env.step("flap")


def test_pickling_is_refused_with_a_clear_error():
    with pytest.raises(TypeError, match="cannot be pickled"):
        pickle.dumps(pbbot.FlappyBirdEnv())


def test_the_native_module_is_built_for_the_stable_abi():
    # One wheel serves every CPython from 3.9 on (pyproject: pyo3's abi3-py39); a build for one
    # interpreter only would be named _native.cpython-3XX-....so.
    from pbbot import _native

    assert ".abi3." in _native.__file__, _native.__file__
