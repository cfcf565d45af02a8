"""``NavigationEnv``: one learner among reactive agents, as a ``gymnasium.Env``."""

from __future__ import annotations

import importlib.util
from typing import Any, Optional

import gymnasium as gym
import numpy as np

from .. import _ipgsim
from . import _config
from ._render import HumanWindow


class NavigationEnv(gym.Env):
    """One learner (an ``external`` agent) among reactive agents in an ipgsim scene.

    Every ``reset`` draws a random interactive configuration from the scene's zones (the
    same seed, the same episode: ``reset(seed=s)`` is ``ipgsim sample SCENE --seed s --mix
    external,OTHERS...``). Observation, action and reward follow the paper's Appendix C;
    see ``docs/learning.md`` for every parameter.

    Args:
        scene: a built-in scene's name or a scene file.
        others: the reactive agents' profiles (``ipg``, ``orca``, ``blind``, a file...).
        learner: the learner's profile (its planner must be ``external``).
        sample: draw configurations from the zones (True) or run the scene as it is, its
            ``external`` agent being the learner (False).
        observation: ``"flat"`` (one ``Box``) or ``"dict"``.
        max_agents: observed-agent slots (default: every other agent).
        frame: ``"world"`` (the paper's offsets) or ``"ego"`` (rotated into the learner's
            heading).
        boundary, obstacles: include the boundary's and obstacles' offsets.
        normalize_actions: actions in ``[-1, 1]`` instead of the learner's limits.
        reward: reward parameters (``goal_weight``, ``energy_weight``, ``hierarchy_floor``,
            ``survival_floor``, ``goal_reward``, ``collision_penalty``).
        max_steps: episode length (default: the scene's).
        ablate, plugins: as ``ipgsim eval``.
        render_mode: ``"rgb_array"`` or ``"human"``.
    """

    # "human" draws with matplotlib, so it is offered only where matplotlib is installed.
    metadata = {
        "render_modes": ["rgb_array"] + (["human"] if importlib.util.find_spec("matplotlib") else []),
        "render_fps": 10,
    }

    def __init__(
        self,
        scene: str = "t_intersection",
        others=("ipg",),
        *,
        observation: str = "flat",
        render_mode: Optional[str] = None,
        render_size: tuple = (600, 400),
        **kwargs: Any,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode: `{render_mode}` is not one of {', '.join(self.metadata['render_modes'])}"
            )
        if kwargs.get("learners", 1) != 1:
            raise ValueError("NavigationEnv has one learner; use NavigationParallelEnv for several")
        self._core = _ipgsim.BatchCore(
            _config.env_config(scene=scene, others=others, **kwargs), 1, "disabled"
        )
        self._layout = self._core.layout
        self._kind = observation
        self.observation_space = _config.observation_space(self._layout, observation)
        self.action_space = _config.action_space(self._core)
        self.render_mode = render_mode
        self._render_size = tuple(render_size)
        self._window: Optional[HumanWindow] = None
        self._dim = self._core.obs_dim
        self._buf = _config.StepBuffers(self._core, 1, 1)
        self._seeded = False
        self._ready = False
        self._over = False
        self._steps = 0
        self._return = 0.0
        self._episode_seed: Optional[int] = None

    @property
    def dt(self) -> float:
        """Step length (s)."""
        return self._core.dt

    @property
    def max_steps(self) -> int:
        """Episode length (steps)."""
        return self._core.max_steps

    def _observation(self, rows: np.ndarray):
        row = rows.reshape(self._dim)
        if self._kind == "flat":
            return row
        return _config.split(self._layout, row)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(0, 2**62))
        if seed is not None:
            seed = int(seed)
            if seed < 0:
                raise ValueError(f"seed must be >= 0 (got {seed})")
        self._seeded = True
        obs = np.empty((1, 1, self._dim), dtype=np.float32)
        (episode_seed,) = self._core.reset(obs, seed=seed)
        self._episode_seed = episode_seed
        self._ready, self._over, self._steps, self._return = True, False, 0, 0.0
        if self.render_mode == "human":
            self.render()
        return self._observation(obs), {"episode_seed": episode_seed}

    def step(self, action):
        if not self._ready:
            raise gym.error.ResetNeeded("step before reset: call reset first")
        if self._over:
            raise gym.error.ResetNeeded("the episode is over: call reset before stepping again")
        a = _config.as_actions(action, (1, 1, 2))
        b = self._buf
        # A fresh observation array every step (Gymnasium's checker rejects reused
        # buffers); the other arrays are copied out below.
        b.obs = np.empty_like(b.obs)
        b.step(self._core, a)
        obs, reward, terminated, truncated, terms, ended = (
            b.obs, b.reward, b.terminated, b.truncated, b.terms, b.ended)
        self._steps += 1
        r = float(reward[0, 0])
        self._return += r
        t = terms[0, 0].tolist()
        info = {
            "reward_terms": dict(zip(_config.TERM_NAMES, t)),
            "distance": t[5],
            "episode_seed": self._episode_seed,
        }
        if ended[0]:
            self._over = True
            (summary,) = self._core.take_summaries()
            if summary is not None:
                info["episode"] = summary
                info["outcome"] = summary["learners"][0]
                info["is_success"] = summary["learners"][0] == "reached"
        if self.render_mode == "human":
            self.render()
        return self._observation(obs), r, bool(terminated[0, 0]), bool(truncated[0, 0]), info

    def episode(self) -> dict:
        """The running episode: its seed, agents' names, planners, states, goals."""
        return self._core.episode(0)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: pass render_mode='rgb_array' or 'human'")
            return None
        w, h = self._render_size
        frame = self._core.render(0, w, h)
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            self._window = HumanWindow("ipgsim", self.metadata["render_fps"])
        self._window.show(frame)
        return None

    def close(self):
        if self._window is not None:
            self._window.close()
            self._window = None
