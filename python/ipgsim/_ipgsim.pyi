"""Type stubs for ``ipgsim._ipgsim``, the Rust extension module of the ipgsim package.

Thin wrappers: scenes, simulations, sampling and evaluation as in the CLI, and the batched
learning environments of ``ipgsim::learn`` (stepped with the GIL released, writing into
numpy arrays). The Gymnasium and PettingZoo environments in ``ipgsim.envs`` build on
``BatchCore``.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, List, Literal, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "BatchCore",
    "EvalError",
    "Evaluation",
    "RecordsFolder",
    "Scene",
    "SceneError",
    "Simulation",
    "__version__",
    "builtin_profiles",
    "builtin_scenes",
    "evaluate",
    "sample",
]

__version__: str
"""The package version (the Rust crate's ``CARGO_PKG_VERSION``)."""

_Box = Tuple[float, float, float, float]
_PathLike = Union[str, "os.PathLike[str]"]

class SceneError(ValueError):
    """A scene, profile or sampled configuration is wrong; the message gives
    file:line:column, the field and what is allowed."""

class EvalError(RuntimeError):
    """An evaluation could not run or write its results."""

@final
class Scene:
    """A scene: map, zones, agents and settings, checked on loading."""

    @staticmethod
    def load(
        path_or_builtin: str, *, plugins: Sequence[str] = ..., steps: Optional[int] = None
    ) -> Scene:
        """Loads a scene file or a built-in scene by name. ``plugins``: plugin libraries to
        load first; ``steps``: override ``max_steps``. Raises ``SceneError`` with
        file:line:column on any problem."""
    @staticmethod
    def from_yaml(text: str, *, origin: str = "<string>", dir: Optional[_PathLike] = None) -> Scene:
        """A scene from YAML text; ``origin`` names it in error messages, ``dir`` is where
        its relative paths (profiles, plugins) are looked up."""
    @property
    def name(self) -> str:
        """Its name."""
    @property
    def description(self) -> Optional[str]:
        """Its description, if any."""
    @property
    def source(self) -> str:
        """Where it came from (a path or ``builtin:NAME``)."""
    @property
    def dt(self) -> float:
        """Step length (s)."""
    @property
    def max_steps(self) -> int:
        """Episode length (steps)."""
    @property
    def seed(self) -> int:
        """The episode seed."""
    @property
    def boundary(self) -> _Box:
        """The boundary as ``(x_min, y_min, x_max, y_max)`` (m)."""
    @property
    def obstacles(self) -> List[Dict[str, Any]]:
        """The obstacles, as dicts (``shape``, and ``center``/``radius``,
        ``center``/``size``/``angle`` or ``vertices``; ``name`` when named)."""
    @property
    def zones(self) -> Dict[str, _Box]:
        """The zones: name -> ``(x_min, y_min, x_max, y_max)``."""
    @property
    def agents(self) -> List[Dict[str, Any]]:
        """The agents, as dicts: ``name``, ``planner``, ``profile``, ``radius``,
        ``dynamics``, ``limits``, ``start`` ``(x, y, theta, v)``, ``goal`` ``(x, y)``,
        ``goal_tolerance``."""
    def sample(
        self,
        seed: int,
        *,
        mix: Sequence[str] = ...,
        agents: Optional[int] = None,
        ablate: Sequence[str] = ...,
    ) -> Scene:
        """A random interactive configuration of this scene (see ``ipgsim.sample``)."""
    def to_yaml(self) -> str:
        """The scene as YAML (what ``ipgsim sample`` writes)."""
    def simulation(self) -> Simulation:
        """Starts an episode."""

_Outcome = Literal["reached", "collided", "timeout"]
_EndReason = Literal["all_done", "collision", "planner_error", "max_steps"]

@final
class Simulation:
    """A running episode of a scene. States and velocities come out as numpy arrays; the
    GIL is released while it steps."""

    def __new__(cls, scene: Scene) -> Simulation:
        """Starts an episode of ``scene`` (an ``ipgsim.Scene``)."""
    def step(self, n: int = 1) -> int:
        """Advances ``n`` steps (fewer if the episode ends). Returns how many were taken."""
    def run(self) -> _EndReason:
        """Steps until the episode ends; returns why it ended (``all_done``,
        ``collision``, ``planner_error``, ``max_steps``)."""
    def __len__(self) -> int:
        """Number of agents."""
    @property
    def names(self) -> List[str]:
        """The agents' names, by index."""
    @property
    def planners(self) -> List[str]:
        """The agents' planner types, by index."""
    @property
    def steps(self) -> int:
        """Steps taken."""
    @property
    def time(self) -> float:
        """Simulated time (s)."""
    @property
    def done(self) -> bool:
        """Whether the episode has ended."""
    @property
    def end_reason(self) -> Optional[_EndReason]:
        """Why the episode ended, or None while it runs."""
    @property
    def states(self) -> npt.NDArray[np.float64]:
        """States, ``(n, 4)`` float64: ``x, y`` (m), ``theta`` (rad), ``v`` (m/s)."""
    @property
    def velocities(self) -> npt.NDArray[np.float64]:
        """Velocities, ``(n, 2)`` float64 (m/s)."""
    @property
    def radii(self) -> npt.NDArray[np.float64]:
        """Radii, ``(n,)`` float64 (m)."""
    @property
    def goals(self) -> npt.NDArray[np.float64]:
        """Goals, ``(n, 2)`` float64 (m)."""
    @property
    def status(self) -> List[Literal["active", "reached", "frozen", "removed", "waiting"]]:
        """Each agent's status: ``active``, ``reached``, ``frozen``, ``removed`` or ``waiting`` (to enter)."""
    def outcomes(self) -> List[_Outcome]:
        """Each agent's outcome so far: ``reached``, ``collided`` or ``timeout``."""
    def outcome(self, i: int) -> _Outcome:
        """Agent ``i``'s outcome so far (IndexError for no such agent)."""
    @property
    def events(self) -> List[Dict[str, Any]]:
        """Every event so far, as dicts (``step``, ``kind``, ``agents``, ``position``, ...)."""
    @property
    def metrics(self) -> List[Dict[str, Any]]:
        """Each agent's measurements so far (``path_length``, ``min_agent_clearance``,
        ``min_obstacle_clearance``, ``reached_step``, ``collided_step``,
        ``planner_errors``), as dicts."""
    def set_control(self, i: int, u0: float, u1: float) -> None:
        """Sets the control an ``external`` agent applies in the next step: ``(a, w)`` for
        a unicycle (m/s^2, rad/s), ``(vx, vy)`` for a holonomic agent (m/s). Refuses NaN
        and non-external agents (ValueError)."""
    def observed(self, i: int) -> Tuple[List[int], npt.NDArray[np.float64]]:
        """What agent ``i`` perceives of the others now (its range, line of sight and rear
        occlusion), nearest first: ``(ids, states)`` with ``states`` ``(m, 4)`` as
        ``states``."""
    def observation(
        self,
        i: int,
        *,
        max_agents: Optional[int] = None,
        frame: str = "world",
        boundary: bool = True,
        obstacles: bool = True,
    ) -> npt.NDArray[np.float32]:
        """Agent ``i``'s observation as the learning environments encode it (the paper's
        Appendix C): a flat float32 row of ``ego``, ``agents``, ``agents_mask``,
        ``boundary`` and ``obstacles``. ``frame``: ``"world"`` or ``"ego"``."""
    def last_plan(self, i: int) -> Optional[Dict[str, Any]]:
        """Agent ``i``'s last plan: ``control``, planned ``trajectory`` ``(T, 4)``,
        ``predictions`` (agent id -> ``(T, 4)``), ``diagnostics`` and ``status``; None
        before the first step."""

@final
class BatchCore:
    """``num_envs`` learning environments of one configuration (the Rust half of
    ``ipgsim.envs.NavigationVectorEnv``, ``NavigationEnv`` and ``NavigationParallelEnv``)."""

    def __new__(
        cls,
        config: str,
        num_envs: int,
        autoreset: Literal["next_step", "same_step", "disabled"] = "next_step",
        threads: Optional[int] = None,
    ) -> BatchCore:
        """``config``: the environment configuration as JSON (fields of
        ``ipgsim::learn::EnvConfig``; unknown fields are errors). ``autoreset``:
        ``next_step``, ``same_step`` or ``disabled``."""
    @property
    def num_envs(self) -> int:
        """Number of environments."""
    @property
    def learners(self) -> int:
        """Learners per environment."""
    @property
    def obs_dim(self) -> int:
        """Length of one learner's observation row."""
    @property
    def layout(self) -> List[Tuple[str, int, List[int]]]:
        """The observation's parts: ``(name, offset, shape)`` in order."""
    @property
    def action_bounds(self) -> Tuple[List[float], List[float]]:
        """``(low, high)`` of one learner's action."""
    @property
    def dynamics(self) -> Literal["unicycle", "holonomic"]:
        """The learners' motion model: ``unicycle`` (actions ``(a, w)``) or ``holonomic``
        (``(vx, vy)``)."""
    @property
    def terms(self) -> List[str]:
        """The names of the reward terms written by ``step`` (``goal``, ``energy``,
        ``shaped``, ``terminal``, ``collision``, ``distance``)."""
    @property
    def config_json(self) -> str:
        """The configuration, as JSON (every default filled in)."""
    @property
    def dt(self) -> float:
        """Step length (s)."""
    @property
    def max_steps(self) -> int:
        """Episode length (steps)."""
    def reset(
        self,
        obs: npt.NDArray[np.float32],
        seed: Optional[int] = None,
        mask: Optional[npt.NDArray[np.bool_]] = None,
    ) -> List[Optional[int]]:
        """Resets the environments where ``mask`` is true (all without a mask), environment
        ``i`` with seed ``seed + i`` when given; writes observations into ``obs``
        (``num_envs x learners x obs_dim`` float32, C-contiguous). Returns each
        environment's sampling seed (None where not reset)."""
    def step(
        self,
        actions: npt.NDArray[np.float64],
        obs: npt.NDArray[np.float32],
        reward: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        truncated: npt.NDArray[np.bool_],
        terms: npt.NDArray[np.float64],
        final_obs: npt.NDArray[np.float32],
        ended: npt.NDArray[np.bool_],
    ) -> None:
        """Steps every environment: ``actions`` ``(n, l, 2)`` float64; writes ``obs`` and
        ``final_obs`` ``(n, l, dim)`` float32, ``reward`` ``(n, l)`` float64,
        ``terminated``/``truncated`` ``(n, l)`` bool, ``terms`` ``(n, l, 6)`` float64 and
        ``ended`` ``(n,)`` bool (all C-contiguous)."""
    def take_summaries(self) -> List[Optional[Dict[str, Any]]]:
        """The summaries (outcomes, returns, every agent's ``ipgsim eval`` metrics) of the
        episodes that ended since the last call, by environment (None where none ended)."""
    def episode(self, i: int) -> Dict[str, Any]:
        """Environment ``i``'s running episode: ``seed``, ``scene`` (name), ``names``,
        ``planners``, ``learners`` (agent indices), ``learners_done``, ``states``
        ``(n, 4)``, ``radii``, ``goals``, ``steps``, ``done``, ``status``, ``outcomes``."""
    def render(self, i: int, width: int = 600, height: int = 400) -> npt.NDArray[np.uint8]:
        """Environment ``i`` drawn as an RGB image ``(height, width, 3)`` uint8."""

def sample(
    scene: str,
    seed: int,
    *,
    mix: Sequence[str] = ...,
    agents: Optional[int] = None,
    ablate: Sequence[str] = ...,
    steps: Optional[int] = None,
    out: Optional[_PathLike] = None,
    plugins: Sequence[str] = ...,
) -> str:
    """``ipgsim sample``: a random interactive configuration of ``scene`` (a built-in name
    or a file) as scene YAML, written to ``out`` too when given. ``mix``: agent profiles
    given to the sampled agents in order, cycling; ``agents``: how many; ``ablate``:
    strategies switched off; ``steps``: override ``max_steps``."""

def builtin_scenes() -> List[str]:
    """The built-in scenes' names."""

def builtin_profiles() -> List[str]:
    """The built-in agent profiles' names."""

def evaluate(
    scene: str,
    out: _PathLike,
    *,
    mixes: Sequence[Union[str, Sequence[str]]] = ...,
    agents: Optional[int] = None,
    seeds: Optional[Union[Tuple[int, int], range]] = None,
    ablate: Sequence[str] = ...,
    steps: Optional[int] = None,
    solo: bool = True,
    threads: Optional[int] = None,
    plugins: Sequence[str] = ...,
    progress: Optional[Callable[[int, int], Any]] = None,
    recording: Optional[_PathLike] = None,
    replays: Optional[Literal["none", "failures", "all"]] = None,
) -> Dict[str, Any]:
    """``ipgsim eval``: runs every mix (and each ablation) on every seed of ``seeds``
    (a step-1 ``range`` or ``(start, stop)``; default ``(0, 20)``), appending to ``out/episodes.jsonl`` (episodes already there are
    skipped, as the CLI resumes) and writing ``summary.md``, ``summary.csv`` and
    ``summary.svg``. ``mixes``: one entry per variant, each a comma-separated string or a
    list of profiles (empty: the scene's own agents); ``progress``: called as
    ``progress(done, total)`` after each episode. ``recording``: replay this
    recording instead of sampling (``--recording``; agents also scored by ADE/FDE).
    ``replays``: ``"failures"`` or ``"all"`` keeps replays of those episodes in
    ``out/replays/`` (``--replays``). Returns ``ran``, ``resumed``, ``summary`` (one dict
    per variant), ``markdown`` and, with replays, ``replays`` (the index page)."""

@final
class Evaluation:
    """``ipgsim eval`` taken apart, for drivers that run the episodes elsewhere
    (``ipgsim.ray``): the scene read and every variant checked (raising ``SceneError``
    before anything runs), a self-contained ``bundle()`` that ``from_bundle`` turns back
    into the same evaluation on another machine, ``run`` of (variant, seed) pairs, and
    ``open`` of the output folder."""

    def __new__(
        cls,
        scene: str,
        out: _PathLike,
        *,
        mixes: Sequence[Union[str, Sequence[str]]] = ...,
        agents: Optional[int] = None,
        seeds: Optional[Union[Tuple[int, int], range]] = None,
        ablate: Sequence[str] = ...,
        steps: Optional[int] = None,
        solo: bool = True,
        plugins: Sequence[str] = ...,
        recording: Optional[_PathLike] = None,
    ) -> Evaluation:
        """Arguments as ``evaluate``."""
    @staticmethod
    def from_bundle(data: bytes, plugins: Sequence[str] = ...) -> Evaluation:
        """Rebuilds an evaluation from ``bundle()``'s bytes (plugins must exist at the same
        paths here; ``plugins``: more to load first). Raises ``EvalError`` when this
        ipgsim differs from the sender's, a plugin cannot be loaded, or the scene read
        here is not the one sent."""
    def bundle(self) -> bytes:
        """The evaluation as JSON bytes: the texts of the scene, of every profile it
        uses and of the recording; plugin paths; options; fingerprint."""
    @property
    def fingerprint(self) -> str:
        """Identifies the evaluation in every record it writes."""
    @property
    def labels(self) -> List[str]:
        """The variants' labels, in summary order."""
    @property
    def out(self) -> "os.PathLike[str]":
        """The output folder (a ``pathlib.Path``)."""
    def pairs(self) -> List[Tuple[int, int]]:
        """Every (variant index, seed), in variant then seed order."""
    def command_line(self) -> str:
        """The ``ipgsim eval`` command that gives the same results."""
    def run(self, pairs: Sequence[Tuple[int, int]], threads: Optional[int] = None) -> List[str]:
        """Runs the pairs (GIL released; ``threads`` threads, default all cores): their
        records as JSON lines, in the order given."""
    def open(self) -> RecordsFolder:
        """Opens the output folder: its lock (``EvalError`` when another evaluation writes
        into it), the records there to resume, a refusal of another evaluation's."""

@final
class RecordsFolder:
    """An evaluation's open output folder (``Evaluation.open()``), locked until
    ``finish`` or ``close``."""

    def pending(self) -> List[Tuple[int, int]]:
        """The (variant index, seed) pairs not recorded yet."""
    def append(self, lines: Sequence[str]) -> int:
        """Appends records (as ``Evaluation.run`` returns them), one flushed line each;
        skips pairs already recorded; ``EvalError`` for another evaluation's. Returns how
        many were written."""
    @property
    def appended(self) -> int:
        """Records appended since the folder was opened."""
    def finish(self, replays: Optional[Literal["none", "failures", "all"]] = None) -> Dict[str, Any]:
        """Writes the summaries as the CLI does and releases the folder; ``replays`` as
        ``evaluate``'s (simulated again here). Returns what ``evaluate`` returns."""
    def close(self) -> None:
        """Releases the folder without summaries (what was appended stays)."""
