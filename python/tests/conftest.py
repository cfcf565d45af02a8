"""Shared fixtures of the Python test suite.

Episodes are kept short (``max_steps`` 20-60) and the reactive agents cheap (``blind``,
``orca``) so that the whole suite runs in well under three minutes on two cores; the few
tests where IPG is the point say so.
"""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import pytest

import ipgsim

# python/tests/conftest.py -> the repository root (where Cargo.toml and target/ live).
REPO_ROOT = Path(__file__).resolve().parents[2]

# A cheap configuration used by most environment tests: one learner and one blind agent
# in the wide hallway, short episodes so that they end (and autoreset) often.
SMALL = dict(scene="hallway_wide", others=["blind"], max_steps=30)


@pytest.fixture
def small_kwargs() -> dict:
    """Keyword arguments of a cheap, short environment (a fresh dict per test)."""
    return {k: (list(v) if isinstance(v, list) else v) for k, v in SMALL.items()}


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def goal_action(episode: dict, learner: int = 0) -> np.ndarray:
    """A proportional controller driving a unicycle learner to its goal: turn toward it,
    then accelerate to a speed that falls off near the goal. Physical units ``(a, w)``."""
    i = episode["learners"][learner]
    x, y, theta, v = episode["states"][i]
    gx, gy = episode["goals"][i]
    d = math.hypot(gx - x, gy - y)
    err = _wrap(math.atan2(gy - y, gx - x) - theta)
    v_des = min(1.0, 0.8 * d) if abs(err) < 0.5 else 0.0
    return np.array([2.0 * (v_des - v), 3.0 * err])


@pytest.fixture
def goal_controller() -> Callable[[dict, int], np.ndarray]:
    """``goal_controller(env.episode())`` -> an action toward the learner's goal."""
    return goal_action


def _sources():
    """The files the CLI's ``sample`` and ``eval`` are built from (``src/learn`` is only
    for the learning environments)."""
    for folder in ("src", "scenarios", "agents"):
        root = REPO_ROOT / folder
        if root.is_dir():
            for p in root.rglob("*"):
                if p.is_file() and "learn" not in p.relative_to(REPO_ROOT).parts[1:2]:
                    yield p


def _built_from_the_same_sources(binary: Path) -> bool:
    """Whether no source changed between the build of ``binary`` and that of the
    extension module (either order): otherwise one of them is stale and the
    CLI-versus-Python comparisons would fail for no fault of the package."""
    ext = Path(ipgsim._ipgsim.__file__)
    lo, hi = sorted((binary.stat().st_mtime, ext.stat().st_mtime))
    return not any(lo < p.stat().st_mtime <= hi for p in _sources())


def find_cli() -> Optional[Path]:
    """The ``ipgsim`` command-line program: ``$IPGSIM_BIN`` if set (trusted as it is), else
    the newest of ``target/release/ipgsim`` and ``target/debug/ipgsim`` of this repository
    when it was built from the same sources as the extension; None otherwise."""
    env = os.environ.get("IPGSIM_BIN")
    if env:
        p = Path(env)
        return p if p.is_file() and os.access(p, os.X_OK) else None
    candidates = [
        p
        for p in (REPO_ROOT / "target" / "release" / "ipgsim", REPO_ROOT / "target" / "debug" / "ipgsim")
        if p.is_file() and os.access(p, os.X_OK)
    ]
    if not candidates:
        return None
    newest = max(candidates, key=lambda p: p.stat().st_mtime)
    return newest if _built_from_the_same_sources(newest) else None


@pytest.fixture(scope="session")
def ipgsim_cli() -> Path:
    """The CLI binary, or the test is skipped (build it with ``cargo build --release``)."""
    p = find_cli()
    if p is None:
        pytest.skip(
            "no ipgsim binary built from the extension's sources: set IPGSIM_BIN, or run "
            "`cargo build --release` in the repository root (and rebuild the extension)"
        )
    return p


@pytest.fixture(scope="session")
def run_cli(ipgsim_cli: Path) -> Callable[..., subprocess.CompletedProcess]:
    """``run_cli("sample", "hallway_wide", "--seed", "3")`` -> the completed process
    (stdout as text); fails the test on a non-zero exit."""

    def run(*args: str, cwd: Optional[Path] = None) -> subprocess.CompletedProcess:
        r = subprocess.run(
            [str(ipgsim_cli), *args], capture_output=True, text=True, cwd=cwd, timeout=120
        )
        assert r.returncode == 0, f"ipgsim {' '.join(args)} exited {r.returncode}: {r.stderr}"
        return r

    return run


@pytest.fixture(scope="session")
def hallway_wide() -> ipgsim.Scene:
    return ipgsim.Scene.load("hallway_wide")
