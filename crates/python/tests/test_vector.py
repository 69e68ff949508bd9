"""FlappyBirdVectorEnv: shapes, next-step autoreset, equality with single envs, bad input."""

import gymnasium
import numpy as np
import pbbot
import pytest
from gymnasium.vector import AutoresetMode


def test_declares_next_step_autoreset_and_batched_spaces():
    env = pbbot.FlappyBirdVectorEnv(8)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, infos = env.reset(seed=0)
    assert obs.shape == (8, pbbot.FEATURES_LEN) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    obs, rewards, term, trunc, infos = env.step(np.zeros(8, dtype=np.int64))
    assert rewards.shape == (8,) and rewards.dtype == np.float64
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_
    assert infos["score"].shape == (8,) and infos["_score"].all()


def test_make_vec_uses_the_native_vector_env():
    env = gymnasium.make_vec("pbbot/FlappyBird-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(env, pbbot.FlappyBirdVectorEnv)
    assert env.reset(seed=1)[0].shape == (3, pbbot.FEATURES_LEN)


@pytest.mark.parametrize("n", [5, 300])
def test_each_env_plays_the_single_envs_game_and_autoresets_on_the_next_step(n):
    """Env i of a vector seeded s plays what FlappyBirdEnv plays seeded s + i, one game after
    another; the step after a game ends returns the next game's first observation, reward 0."""
    vec = pbbot.FlappyBirdVectorEnv(n, obs="positions")
    singles = [pbbot.FlappyBirdEnv(obs="positions") for _ in range(n)]
    obs, _ = vec.reset(seed=100)
    firsts = [e.reset(seed=100 + i)[0] for i, e in enumerate(singles)]
    assert np.array_equal(obs, np.array(firsts))
    rng = np.random.default_rng(0)
    ended = np.zeros(n, dtype=bool)
    resets = 0
    for _ in range(300):
        actions = (rng.random(n) < 0.09).astype(np.int64)
        obs, rewards, term, trunc, _ = vec.step(actions)
        for i, e in enumerate(singles):
            if ended[i]:
                expect, r = e.reset()[0], 0.0
                assert not term[i] and not trunc[i]
                resets += 1
            else:
                expect, r, t1, t2, _ = e.step(int(actions[i]))
                assert (term[i], trunc[i]) == (t1, t2)
            assert np.array_equal(obs[i], expect) and rewards[i] == r
        ended = term | trunc
    assert resets > 0, "the test must see games end"


def test_threads_do_not_change_the_games():
    def run(n):
        vec = pbbot.FlappyBirdVectorEnv(n)
        vec.reset(seed=7)
        out = []
        for k in range(200):
            out.append(vec.step(np.full(n, k % 7 == 0, dtype=np.int64))[0][:5].copy())
        return np.array(out)

    # 5 envs step serially, 1000 in chunks on the thread pool: envs 0..4 must agree.
    assert np.array_equal(run(5), run(1000))


def test_actions_are_checked():
    vec = pbbot.FlappyBirdVectorEnv(4)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="one per env"):
        vec.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match="action"):
        vec.step(np.array([0, 1, 2, 0]))
    obs = vec.step([0, 1, 0, 1])[0]  # lists and other integer types are converted
    assert obs.shape == (4, pbbot.FEATURES_LEN)
    with pytest.raises(ValueError, match="num_envs"):
        pbbot.FlappyBirdVectorEnv(0)
    with pytest.raises(ValueError, match="one seed per env"):
        vec.reset(seed=[1, 2])
