"""A Stable-Baselines3 ``VecEnv`` on the batched Rust environments (``pip install
'ipgsim[train]'``): SB3's own conventions (same-step autoreset, ``terminal_observation``
and ``TimeLimit.truncated`` in the infos), with the same environments as
``NavigationVectorEnv``."""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .. import _ipgsim
from . import _config


class NavigationSB3VecEnv(VecEnv):
    """``num_envs`` navigation environments for Stable-Baselines3, stepped in Rust.

    Flat observations only (SB3's ``MlpPolicy``). ``seed(s)`` makes the next ``reset``
    give environment ``i`` seed ``s + i``; episodes then continue seeded streams, so a run
    is reproducible. Each finished episode's info has ``episode`` (``r``, ``l``, as
    SB3's ``Monitor``), ``outcome`` and ``is_success``.
    """

    def __init__(
        self,
        num_envs: int = 16,
        scene: str = "t_intersection",
        others=("ipg",),
        *,
        threads: Optional[int] = None,
        render_size: tuple = (600, 400),
        **kwargs: Any,
    ):
        self._core = _ipgsim.BatchCore(
            _config.env_config(scene=scene, others=others, **kwargs), int(num_envs), "same_step", threads
        )
        obs_space = _config.observation_space(self._core.layout, "flat")
        super().__init__(int(num_envs), obs_space, _config.action_space(self._core))
        n = self.num_envs
        self._buf = _config.StepBuffers(self._core, n, 1)
        self._actions: Optional[np.ndarray] = None
        self._seed: Optional[int] = None
        self._returns = np.zeros(n)
        self._lengths = np.zeros(n, dtype=np.int64)
        self._render_size = tuple(render_size)
        self.render_mode = "rgb_array"

    def reset(self):
        seed = self._seed
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**62))
        self._seed = None
        self._core.reset(self._buf.obs, seed=seed)
        self._returns[:] = 0
        self._lengths[:] = 0
        return self._buf.obs[:, 0].copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = _config.as_actions(actions, (self.num_envs, 1, 2), "actions")

    def step_wait(self):
        b = self._buf
        b.step(self._core, self._actions)
        rewards = b.reward[:, 0]
        self._returns += rewards
        self._lengths += 1
        dones = b.ended.copy()
        infos: list = [{} for _ in range(self.num_envs)]
        if dones.any():
            summaries = self._core.take_summaries()
            for i in np.flatnonzero(dones):
                s = summaries[i]
                outcome = s["learners"][0] if s else "timeout"
                infos[i] = {
                    "terminal_observation": b.final_obs[i, 0].copy(),
                    "TimeLimit.truncated": bool(b.truncated[i, 0] and not b.terminated[i, 0]),
                    "episode": {"r": float(self._returns[i]), "l": int(self._lengths[i])},
                    "outcome": outcome,
                    "is_success": outcome == "reached",
                }
                self._returns[i] = 0
                self._lengths[i] = 0
        return b.obs[:, 0].copy(), rewards.astype(np.float32), dones, infos

    def seed(self, seed: Optional[int] = None) -> Sequence[Optional[int]]:
        self._seed = None if seed is None else int(seed)
        return [None if seed is None else int(seed) + i for i in range(self.num_envs)]

    def close(self) -> None:
        pass

    def get_images(self) -> Sequence[np.ndarray]:
        w, h = self._render_size
        return [self._core.render(i, w, h) for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices=None) -> list:
        if attr_name == "render_mode":
            return ["rgb_array" for _ in self._indices(indices)]
        raise AttributeError(f"NavigationSB3VecEnv has no per-environment attribute `{attr_name}`")

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"NavigationSB3VecEnv cannot set `{attr_name}`")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        if method_name == "episode":
            return [self._core.episode(i) for i in self._indices(indices)]
        raise AttributeError(f"NavigationSB3VecEnv has no per-environment method `{method_name}`")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list:
        return [False for _ in self._indices(indices)]

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
