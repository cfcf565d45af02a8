"""Learning environments: Gymnasium ``NavigationEnv`` (``ipgsim/Navigation-v0``), the
batched ``NavigationVectorEnv`` (its vector entry point), the PettingZoo
``NavigationParallelEnv``, and a Stable-Baselines3 ``VecEnv`` adapter in
``ipgsim.envs.sb3``."""

from .navigation import NavigationEnv
from .parallel import NavigationParallelEnv
from .vector import NavigationVectorEnv

ENV_ID = "ipgsim/Navigation-v0"

__all__ = ["ENV_ID", "NavigationEnv", "NavigationParallelEnv", "NavigationVectorEnv", "register_envs"]


def register_envs() -> None:
    """Registers ``ipgsim/Navigation-v0`` with Gymnasium (done on ``import ipgsim``)."""
    import gymnasium

    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=ENV_ID,
        entry_point="ipgsim.envs.navigation:NavigationEnv",
        vector_entry_point="ipgsim.envs.vector:NavigationVectorEnv",
        disable_env_checker=False,
    )
