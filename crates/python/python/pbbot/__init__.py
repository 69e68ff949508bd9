"""pbbot: Flappy Bird as fast Gymnasium envs, and bots that think about physics.

* ``FlappyBirdEnv`` -- one seeded game (``gymnasium.make("pbbot/FlappyBird-v0")``).
* ``FlappyBirdVectorEnv`` -- many games stepped in one Rust call, GIL released
  (``gymnasium.make_vec("pbbot/FlappyBird-v0", num_envs=..., vectorization_mode="vector_entry_point")``).
* ``Bot`` -- PB-Uniform, PB-CNN or A3C deciding on positions: a ``FlappyBirdEnv``
  ``positions`` observation or the agent protocol's observation dict (docs/protocol.md).

Seeding follows Gymnasium: ``reset(seed=s)`` starts run ``s``; each later ``reset()`` plays
the run's next game. Game ``k`` of run ``s`` is game ``k`` of ``pbbot eval --seed s``, so a
seeded Python game equals the CLI's frame for frame.
"""

from __future__ import annotations

import json
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native
from ._native import (
    FEATURES_LEN,
    FRAME_SIDE,
    FRAME_STACK,
    MAX_PIPES,
    POSITIONS_LEN,
    ModelFileError,
    __version__,
)

__all__ = [
    "Bot",
    "FlappyBirdEnv",
    "FlappyBirdVectorEnv",
    "ModelFileError",
    "POSITIONS",
    "__version__",
]

#: Names of the values of a ``positions`` observation; pipe ``i`` fills slot ``i`` (``pipe{i}_x``,
#: ``pipe{i}_width``, ``pipe{i}_gap_top``, ``pipe{i}_gap_bottom``), unused slots are 0.
POSITIONS = [
    "bird_x",
    "bird_y",
    "bird_w",
    "bird_h",
    "ground_y",
    "screen_w",
    "screen_h",
    "pipe_count",
] + [f"pipe{i}_{f}" for i in range(MAX_PIPES) for f in ("x", "width", "gap_top", "gap_bottom")]
assert len(POSITIONS) == POSITIONS_LEN


def _observation_space(obs: str) -> spaces.Space:
    if obs == "positions":
        return spaces.Box(-np.inf, np.inf, (POSITIONS_LEN,), np.float64)
    if obs == "features":
        return spaces.Box(-np.inf, np.inf, (FEATURES_LEN,), np.float32)
    if obs == "pixels":
        return spaces.Box(0, 255, (FRAME_STACK, FRAME_SIDE, FRAME_SIDE), np.uint8)
    raise ValueError(f'obs must be "positions", "features" or "pixels", got {obs!r}')


class FlappyBirdEnv(_native.Game, gymnasium.Env):
    """One seeded game of Flappy Bird (the DQN replica's rules unless told otherwise).

    Args:
        preset: the rules to start from: ``dqn`` (default), ``flappy-classic``, ``gymnasium``,
            ``path-flap``, ``slow-wide``, ``thrust``.
        physics: changes to the preset: ``None``, a dict of rule fields
            (``{"gravity": 1.2, "flap_noise_std": 0.3}``) or the path of a TOML physics file.
        obs: ``"positions"`` (float64, see ``POSITIONS``), ``"features"`` (the A3C feature
            vector, float32) or ``"pixels"`` (4 stacked 80x80 grayscale frames, uint8).
        render_mode: ``None`` or ``"rgb_array"`` (``render()`` returns the screen).
        max_score: end the game (``truncated``) once this many pipes are passed.

    Actions: ``0`` idle, ``1`` flap. Rewards: the DQN replica's (0.1 alive, 1 per pipe,
    -1 on a crash). ``info``: ``score``, ``frames``, ``seed`` (the game's own seed) and, on a
    crash, ``crash`` (``ground``, ``pipe-top``, ``pipe-bottom``, ``ceiling``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        preset: str = "dqn",
        physics: Any = None,
        obs: str = "positions",
        render_mode: str | None = None,
        max_score: int | None = None,
    ):
        # The native constructor (``__new__``) has read and checked every argument.
        self.obs_mode = obs
        self.render_mode = render_mode
        self.observation_space = _observation_space(obs)
        self.action_space = spaces.Discrete(2)
        self._seeded = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            # Never seeded: a run from Gymnasium's entropy-seeded generator.
            seed = int(self.np_random.integers(0, 2**63))
        self._seeded = True
        return self._reset(seed)


class FlappyBirdVectorEnv(_native.VecGame, VectorEnv):
    """``num_envs`` seeded games stepped together in Rust, spread over the cores.

    Takes ``FlappyBirdEnv``'s arguments (``render_mode`` must be ``None``); ``obs`` defaults
    to ``"features"``. ``reset(seed=s)`` seeds env ``i`` with ``s + i`` (or ``seed`` may be
    one int per env). Autoreset is Gymnasium's next-step mode: the step after an env's game
    ends starts its next game, ignores its action and returns reward 0.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        preset: str = "dqn",
        physics: Any = None,
        obs: str = "features",
        max_score: int | None = None,
        render_mode: str | None = None,
    ):
        self.num_envs = int(num_envs)
        self.obs_mode = obs
        self.render_mode = None
        self.single_observation_space = _observation_space(obs)
        self.single_action_space = spaces.Discrete(2)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = spaces.MultiDiscrete(np.full(self.num_envs, 2))
        self._seeded = False

    def reset(self, *, seed: Any = None, options: dict | None = None):
        first = seed[0] if isinstance(seed, (list, tuple)) and seed else seed
        super().reset(seed=first)
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(0, 2**63 - self.num_envs))
        self._seeded = True
        if seed is None:
            return self._reset(None)
        if isinstance(seed, (list, tuple, np.ndarray)):
            seeds = [int(s) for s in seed]
        else:
            seeds = [int(seed) + i for i in range(self.num_envs)]
        if any(s < 0 for s in seeds):
            raise ValueError(f"seed must be non-negative, got {seed}")
        return self._reset(seeds)


class Bot(_native.NativeBot):
    """A bot that plays any Flappy-like game from positions.

    Args:
        agent: ``"pb-uniform"`` (Algorithm 1, alpha = all ones), ``"pb-cnn"`` (alpha from the
            CNN prior in ``prior``) or ``"a3c"`` (the network in ``model``).
        mode: ``"improved"`` (default) or ``"paper"`` (Algorithm 1 as printed).
        budget_ms: epsilon, milliseconds per decision (the paper's mode; default 1.5).
        budget_samples: N, plans per decision instead (the same game on any machine).
        prior: path of a PB-CNN checkpoint (``pbbot train-prior``).
        model: path of an A3C checkpoint (``pbbot train-a3c``).
        sample: A3C samples its actions instead of playing greedily.
        alpha0: PB-Uniform's alpha.
        prior_sum: scale the prior's alpha to this sum, keeping its proportions (PB-CNN's sums
            to about 20, alpha = (1, 1) to 2); None leaves it as the prior gives it.

    ``reset(seed)`` starts a game; ``act(observation)`` returns 0 (idle) or 1 (flap). The bot
    fits the game's physics from what it sees and keeps it across games; ``game_over(cause)``
    tells it how a game ended. PB-CNN and pixel A3C draw their frames from the positions.
    """

    def act(self, observation: Any, death_y: float | None = None) -> int:
        """The action for ``observation``: a ``FlappyBirdEnv`` ``positions`` array or a protocol
        observation dict (``bird``, ``pipes``, ``ground_y``, ``screen``). ``death_y`` is the
        bird-bottom y at which the game kills, where that is not the drawn ground."""
        if isinstance(observation, dict):
            return self._act_message(json.dumps(observation), death_y)
        if death_y is not None:
            raise ValueError("death_y: only for protocol observations (dicts)")
        array = np.asarray(observation)
        if array.dtype != np.float64:
            array = array.astype(np.float64)
        return self._act_positions(array)

    @property
    def last_decision(self) -> dict | None:
        """The last decision: ``samples``, ``survivors``, ``horizon``, ``alpha_prior``, ``alpha``,
        ``fell_back``, ``decision_ms`` (the Rust decision), ``act_ms`` (all of ``act``) and the
        fitted ``physics`` (planners), or None before the first."""
        text = self._last_decision_json()
        return None if text is None else json.loads(text)


gymnasium.register(
    id="pbbot/FlappyBird-v0",
    entry_point="pbbot:FlappyBirdEnv",
    vector_entry_point="pbbot:FlappyBirdVectorEnv",
)
