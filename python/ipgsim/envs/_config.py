"""Keyword arguments of the environments -> the JSON of ``ipgsim::learn::EnvConfig``."""

from __future__ import annotations

import json
import math
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from gymnasium import spaces

OBSERVATION_KINDS = ("flat", "dict")


def env_config(
    *,
    scene: str = "t_intersection",
    others: Sequence[str] = ("ipg",),
    learners: int = 1,
    learner: str = "external",
    sample: bool = True,
    ablate: Sequence[str] = (),
    plugins: Sequence[str] = (),
    max_steps: Optional[int] = None,
    normalize_actions: bool = False,
    max_agents: Optional[int] = None,
    frame: str = "world",
    boundary: bool = True,
    obstacles: bool = True,
    reward: Optional[Mapping[str, Any]] = None,
) -> str:
    """The configuration as JSON; the Rust side checks it and names bad fields."""
    if isinstance(others, str):
        others = [others]
    if isinstance(ablate, str):
        ablate = [ablate]
    if isinstance(plugins, str):
        plugins = [plugins]
    if not isinstance(scene, str):
        scene = str(scene)
    if frame not in ("world", "ego"):
        raise ValueError(f"frame: `{frame}` is not one of world, ego")
    reward = dict(reward or {})
    for key, value in reward.items():
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"reward.{key}: must be a number (got {value!r})")
        if not np.isfinite(value):
            raise ValueError(f"reward.{key}: must be a finite number (got {value!r})")
        reward[key] = float(value)
    if max_steps is not None and int(max_steps) < 1:
        raise ValueError(f"max_steps: must be at least 1 (got {max_steps})")
    cfg = {
        "scene": scene,
        "sample": bool(sample),
        "learners": int(learners),
        "learner": str(learner),
        "others": [str(o) for o in others],
        "ablate": [str(a) for a in ablate],
        "plugins": [str(p) for p in plugins],
        "max_steps": None if max_steps is None else int(max_steps),
        "normalize_actions": bool(normalize_actions),
        "observation": {
            "max_agents": None if max_agents is None else int(max_agents),
            "frame": frame,
            "boundary": bool(boundary),
            "obstacles": bool(obstacles),
        },
        "reward": reward,
    }
    return json.dumps(cfg)


def observation_space(layout, kind: str) -> spaces.Space:
    """The observation space of one learner: a flat ``Box`` or a ``Dict`` of its parts."""
    if kind not in OBSERVATION_KINDS:
        raise ValueError(f"observation: `{kind}` is not one of {', '.join(OBSERVATION_KINDS)}")
    if kind == "flat":
        dim = sum(int(np.prod(shape)) for _, _, shape in layout)
        return spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
    parts = {}
    for name, _, shape in layout:
        if name == "agents_mask":
            parts[name] = spaces.Box(0.0, 1.0, shape=tuple(shape), dtype=np.float32)
        else:
            parts[name] = spaces.Box(-np.inf, np.inf, shape=tuple(shape), dtype=np.float32)
    return spaces.Dict(parts)


def split(layout, rows: np.ndarray) -> dict:
    """Flat rows ``(..., dim)`` as a dict of fresh arrays ``(..., *shape)``."""
    lead = rows.shape[:-1]
    return {
        name: np.array(rows[..., off : off + int(np.prod(shape))].reshape(*lead, *shape))
        for name, off, shape in layout
    }


def action_space(core) -> spaces.Box:
    low, high = core.action_bounds
    return spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32)


def as_actions(action, shape: tuple, what: str = "action") -> np.ndarray:
    """Actions as a C-contiguous float64 array of ``shape``, or a clear ValueError. (NaN
    and infinite entries are refused by the Rust side, before anything moves.)"""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"bad {what}: {e}") from None
    if a.size != math.prod(shape):
        raise ValueError(f"bad {what}: expected shape {shape}, got shape {a.shape}")
    return np.ascontiguousarray(a.reshape(shape))


TERM_NAMES = ("goal", "energy", "shaped", "terminal", "collision")


class StepBuffers:
    """The arrays one batched step writes: ``n`` environments of ``l`` learners."""

    def __init__(self, core, n: int, l: int):
        d, t = core.obs_dim, len(core.terms)
        self.obs = np.zeros((n, l, d), dtype=np.float32)
        self.final_obs = np.zeros((n, l, d), dtype=np.float32)
        self.reward = np.zeros((n, l))
        self.terminated = np.zeros((n, l), dtype=bool)
        self.truncated = np.zeros((n, l), dtype=bool)
        self.terms = np.zeros((n, l, t))
        self.ended = np.zeros(n, dtype=bool)

    def step(self, core, actions: np.ndarray) -> None:
        """One step of every environment of ``core`` into these arrays."""
        core.step(
            actions,
            self.obs,
            self.reward,
            self.terminated,
            self.truncated,
            self.terms,
            self.final_obs,
            self.ended,
        )
