"""``NavigationVectorEnv``: N environments stepped in one call in Rust, across cores.

Registered as the vector entry point of ``ipgsim/Navigation-v0``, so that
``gymnasium.make_vec("ipgsim/Navigation-v0", num_envs=16,
vectorization_mode="vector_entry_point", ...)`` returns it. No Python process or object
per environment: actions go to Rust as one array, results come back in preallocated
arrays, with the GIL released while the environments step.
"""

from __future__ import annotations

from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .. import _ipgsim
from . import _config

_MODES = {
    AutoresetMode.NEXT_STEP: "next_step",
    AutoresetMode.SAME_STEP: "same_step",
    AutoresetMode.DISABLED: "disabled",
}


_BY_NAME = {name: mode for mode, name in _MODES.items()}


class NavigationVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`ipgsim.envs.NavigationEnv` stepped together.

    Environment ``i`` reset with ``seed`` is the single environment reset with ``seed +
    i``, step for step (tests check this bit for bit). Extra arguments: ``autoreset_mode``
    (``NEXT_STEP``, Gymnasium's default, ``SAME_STEP`` or ``DISABLED``, or their names
    ``"next_step"``, ``"same_step"``, ``"disabled"``), ``threads``
    (default: all cores) and ``copy`` (return fresh arrays, default True; False returns
    the internal buffers, overwritten by the next step).
    """

    def __init__(
        self,
        num_envs: int = 16,
        scene: str = "t_intersection",
        others=("ipg",),
        *,
        observation: str = "flat",
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        threads: Optional[int] = None,
        copy: bool = True,
        render_mode: Optional[str] = None,
        render_size: tuple = (600, 400),
        max_episode_steps: Optional[int] = None,
        **kwargs: Any,
    ):
        if kwargs.get("learners", 1) != 1:
            raise ValueError("NavigationVectorEnv has one learner per environment")
        if max_episode_steps is not None and kwargs.get("max_steps") is None:
            kwargs["max_steps"] = max_episode_steps
        if isinstance(autoreset_mode, str) and autoreset_mode.lower() in _BY_NAME:
            autoreset_mode = _BY_NAME[autoreset_mode.lower()]
        mode = AutoresetMode(autoreset_mode)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: `{render_mode}` is not one of rgb_array (or None)")
        self._core = _ipgsim.BatchCore(
            _config.env_config(scene=scene, others=others, **kwargs),
            int(num_envs),
            _MODES[mode],
            threads,
        )
        self.num_envs = int(num_envs)
        self.metadata = {"autoreset_mode": mode, "render_modes": ["rgb_array"], "render_fps": 10}
        self.render_mode = render_mode
        self._render_size = tuple(render_size)
        self._layout = self._core.layout
        self._kind = observation
        self._copy = copy
        self.single_observation_space = _config.observation_space(self._layout, observation)
        self.single_action_space = _config.action_space(self._core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._buf = _config.StepBuffers(self._core, self.num_envs, 1)
        self._seeded = False
        self._ready = False

    def _observations(self, buf: np.ndarray):
        flat = buf.reshape(self.num_envs, -1)
        if self._kind == "flat":
            return flat.copy() if self._copy else flat
        return _config.split(self._layout, flat)

    def reset(self, *, seed=None, options: Optional[dict] = None):
        """Resets every environment (or those of ``options["reset_mask"]``); environment
        ``i`` with ``seed + i`` when ``seed`` is an int, or ``seed[i]`` for a list."""
        listed = isinstance(seed, (list, tuple, np.ndarray))
        super().reset(seed=None if listed else seed)
        mask = None
        if options and "reset_mask" in options:
            mask = np.ascontiguousarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask: expected shape ({self.num_envs},), got {mask.shape}")
        seeds = None
        if listed:
            seeds = [None if s is None else int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
        elif seed is None and not self._seeded:
            seed = int(self.np_random.integers(0, 2**62))
        self._seeded = True
        if seeds is None:
            episode_seeds = self._core.reset(self._buf.obs, seed=None if seed is None else int(seed), mask=mask)
        else:
            episode_seeds = [None] * self.num_envs
            for i, s in enumerate(seeds):
                if mask is not None and not mask[i]:
                    continue
                one = np.zeros(self.num_envs, dtype=bool)
                one[i] = True
                # Seed s for environment i: base s - i, so that i gets base + i.
                if s is None:
                    episode_seeds[i] = self._core.reset(self._buf.obs, seed=None, mask=one)[i]
                else:
                    episode_seeds[i] = self._core.reset(self._buf.obs, seed=(s - i) % 2**64, mask=one)[i]
        self._ready = True
        info: dict = {}
        seeds_arr = np.array([-1 if s is None else s for s in episode_seeds], dtype=np.int64)
        info["episode_seed"] = seeds_arr
        info["_episode_seed"] = np.array([s is not None for s in episode_seeds])
        return self._observations(self._buf.obs), info

    def step(self, actions):
        if not self._ready:
            raise gym.error.ResetNeeded("step before reset: call reset first")
        a = _config.as_actions(actions, (self.num_envs, 1, 2), "actions")
        b = self._buf
        b.step(self._core, a)
        infos: dict = {}
        terms = b.terms[:, 0, :]
        infos["reward_terms"] = {name: terms[:, k].copy() for k, name in enumerate(_config.TERM_NAMES)}
        infos["_reward_terms"] = np.ones(self.num_envs, dtype=bool)
        infos["distance"] = terms[:, 5].copy()
        infos["_distance"] = np.ones(self.num_envs, dtype=bool)
        if b.ended.any():
            summaries = self._core.take_summaries()
            for i in np.flatnonzero(b.ended):
                s = summaries[i]
                if s is None:
                    continue
                extra = {
                    "episode": s,
                    "outcome": s["learners"][0],
                    "is_success": s["learners"][0] == "reached",
                }
                if self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP:
                    row = b.final_obs[i, 0].copy()
                    extra["final_obs"] = row if self._kind == "flat" else _config.split(self._layout, row)
                infos = self._add_info(infos, extra, int(i))
        obs = self._observations(b.obs)
        return (
            obs,
            b.reward[:, 0].copy(),
            b.terminated[:, 0].copy(),
            b.truncated[:, 0].copy(),
            infos,
        )

    def episode(self, i: int) -> dict:
        """Environment ``i``'s running episode (seed, agents, states, goals)."""
        return self._core.episode(i)

    def render(self):
        if self.render_mode != "rgb_array":
            gym.logger.warn("render() needs render_mode='rgb_array'")
            return None
        w, h = self._render_size
        return tuple(self._core.render(i, w, h) for i in range(self.num_envs))

    def close_extras(self, **kwargs):
        pass
