"""``NavigationParallelEnv``: several learners among reactive agents, as a PettingZoo
``ParallelEnv``."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from pettingzoo import ParallelEnv

from .. import _ipgsim
from . import _config


class NavigationParallelEnv(ParallelEnv):
    """``learners`` learners (``learner_0``, ``learner_1``, ...) and reactive agents
    (``others``) in one scene; each learner observes and is rewarded as the single
    environment's learner. A learner leaves ``agents`` when it reaches its goal, collides
    or the episode is cut short. Other arguments as :class:`NavigationEnv`.
    """

    metadata = {"name": "ipgsim_navigation_v0", "render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scene: str = "t_intersection",
        learners: int = 2,
        others=(),
        *,
        observation: str = "flat",
        render_mode: Optional[str] = None,
        render_size: tuple = (600, 400),
        **kwargs: Any,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: `{render_mode}` is not one of rgb_array (or None)")
        self._core = _ipgsim.BatchCore(
            _config.env_config(scene=scene, others=others, learners=learners, **kwargs),
            1,
            "disabled",
        )
        self._l = self._core.learners
        self._layout = self._core.layout
        self._kind = observation
        self._dim = self._core.obs_dim
        self._buf = _config.StepBuffers(self._core, 1, self._l)
        self.render_mode = render_mode
        self._render_size = tuple(render_size)
        self.possible_agents = [f"learner_{j}" for j in range(self._l)]
        self.agents: list = []
        self._obs_space = _config.observation_space(self._layout, observation)
        self._act_space = _config.action_space(self._core)
        self._rng: Optional[np.random.Generator] = None

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def _obs(self, rows: np.ndarray, j: int):
        row = rows[0, j].copy()
        return row if self._kind == "flat" else _config.split(self._layout, row)

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is None:
            if self._rng is None:
                self._rng = np.random.default_rng()
                seed = int(self._rng.integers(0, 2**62))
        else:
            seed = int(seed)
            if seed < 0:
                raise ValueError(f"seed must be >= 0 (got {seed})")
            self._rng = np.random.default_rng(seed)
        obs = np.empty((1, self._l, self._dim), dtype=np.float32)
        (episode_seed,) = self._core.reset(obs, seed=seed)
        self.agents = list(self.possible_agents)
        observations = {a: self._obs(obs, j) for j, a in enumerate(self.possible_agents)}
        infos = {a: {"episode_seed": episode_seed} for a in self.agents}
        return observations, infos

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode is over: call reset before stepping again")
        a = np.zeros((1, self._l, 2))
        for j, name in enumerate(self.possible_agents):
            if name in self.agents:
                if name not in actions:
                    raise ValueError(f"bad action: no action for live agent `{name}`")
                a[0, j] = _config.as_actions(actions[name], (2,), f"action of {name}")
        unknown = set(actions) - set(self.possible_agents)
        if unknown:
            raise ValueError(f"bad action: unknown agents {sorted(unknown)}")
        b = self._buf
        # A fresh observation array every step (Gymnasium's checker rejects reused
        # buffers); the other arrays are copied out below.
        b.obs = np.empty_like(b.obs)
        b.step(self._core, a)
        obs, reward, terminated, truncated, terms, ended = (
            b.obs, b.reward, b.terminated, b.truncated, b.terms, b.ended)
        summary = self._core.take_summaries()[0] if ended[0] else None
        live = list(self.agents)
        observations, rewards, terms_out, truncs, infos = {}, {}, {}, {}, {}
        for j, name in enumerate(self.possible_agents):
            if name not in live:
                continue
            observations[name] = self._obs(obs, j)
            rewards[name] = float(reward[0, j])
            terms_out[name] = bool(terminated[0, j])
            truncs[name] = bool(truncated[0, j])
            t = terms[0, j]
            infos[name] = {
                "reward_terms": {k: float(t[m]) for m, k in enumerate(_config.TERM_NAMES)},
                "distance": float(t[5]),
            }
            if terms_out[name] or truncs[name]:
                # Its own outcome on the step it leaves, whether or not others go on.
                ep = self._core.episode(0)
                infos[name]["outcome"] = ep["outcomes"][ep["learners"][j]]
            if summary is not None:
                infos[name]["episode"] = summary
        self.agents = [a for a in live if not (terms_out[a] or truncs[a])]
        return observations, rewards, terms_out, truncs, infos

    def episode(self) -> dict:
        """The running episode (seed, agents, states, goals)."""
        return self._core.episode(0)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        w, h = self._render_size
        return self._core.render(0, w, h)

    def close(self):
        pass
