"""ipgsim: simulate, learn from and evaluate interactive navigation.

Scenes and simulations (``Scene``, ``Simulation``), the CLI's ``sample`` and ``evaluate``
(``Evaluation`` takes it apart for other drivers; ``ipgsim.ray`` runs it on a Ray cluster),
and learning environments in ``ipgsim.envs`` (Gymnasium ``ipgsim/Navigation-v0``, a
batched vector environment, a PettingZoo parallel environment).
"""

from ._ipgsim import (
    EvalError,
    Evaluation,
    RecordsFolder,
    Scene,
    SceneError,
    Simulation,
    __version__,
    builtin_profiles,
    builtin_scenes,
    evaluate,
    sample,
)

__all__ = [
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
    "envs",
]


def _register() -> None:
    try:
        from .envs import register_envs
    except ImportError:  # gymnasium missing: the simulator still works
        return
    register_envs()


_register()
