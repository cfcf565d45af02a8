#!/usr/bin/env python3
"""The paper's reinforcement-learning experiment: Stable-Baselines3 PPO in one scene.

One learner (an ``external`` agent) among reactive agents of one type (``ipg``,
``blind``...) in one built-in scene, every episode a random interactive configuration
drawn from the scene's zones. Observation and reward are the environments' defaults,
the paper's Appendix C. The script

1. trains ``PPO("MlpPolicy", env)`` with SB3's default hyperparameters on
   ``NavigationSB3VecEnv`` (``--envs`` environments stepped in Rust), logging every
   finished training episode (return, length, outcome) against environment steps and
   wall time;
2. saves the model (``model.zip``);
3. evaluates the trained policy deterministically on ``--eval-episodes`` fresh
   configurations, ``NavigationEnv.reset(seed=k)`` for ``k`` in ``--eval-seed-start``,
   ``--eval-seed-start + 1``, ...: seeds no training episode uses (training episodes
   after the first ``--envs`` draw 63-bit seeds from a seeded stream), and a uniformly
   random policy on the same seeds as a baseline. Outcomes are counted exactly as the
   environment's ``info["outcome"]`` says: ``reached`` (success), ``collided``,
   ``timeout``;
4. writes ``results.json``, ``learning_curve.png`` and ``episodes.csv`` into ``--out``.

PPO collects whole rollouts of ``n_steps * envs`` steps (2048 * 16 = 32768 by default)
before each update, so the steps trained are ``--steps`` rounded up to a whole number of
rollouts; ``results.json`` gives the number actually trained.

Requires ``pip install 'ipgsim[train]'`` (stable-baselines3, matplotlib). Example::

    python examples/train_ppo.py --scene t_intersection --others ipg \\
        --steps 1000000 --out examples/results/t_intersection_ipg

The paper (Table "RL training results") reports learning in Hallway standard with IPG
agents, not with blind ones, and in T-intersection standard with both, after 1,000,000
steps with 16 environments.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import sys
import time
from collections import Counter, deque
from typing import Callable

import numpy as np

OUTCOMES = ("reached", "collided", "timeout")


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description="Train SB3 PPO (default settings) in an ipgsim scene and evaluate it on fresh seeds.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--scene", default="t_intersection", help="built-in scene or scene file")
    p.add_argument("--others", default="ipg", help="reactive agents' profiles, comma-separated (ipg, blind, orca...)")
    p.add_argument("--steps", type=int, default=1_000_000, help="total training timesteps (rounded up to whole rollouts)")
    p.add_argument("--envs", type=int, default=16, help="parallel training environments")
    p.add_argument("--seed", type=int, default=0, help="seed of PPO and of the training environments")
    p.add_argument("--eval-episodes", type=int, default=100, help="evaluation episodes (fresh seeds)")
    p.add_argument("--eval-seed-start", type=int, default=1_000_000, help="first evaluation seed")
    p.add_argument("--window", type=int, default=100, help="moving window (episodes) of the training curves")
    p.add_argument("--threads", type=int, default=1, help="threads of the Rust environments and of torch")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--fixed",
        type=int,
        default=None,
        metavar="SEED",
        help="train and evaluate on one fixed configuration, sample SEED of the scene (the paper's "
        "Appendix C example: fixed starts and goals); default: a new random configuration every episode",
    )
    p.add_argument(
        "--reward",
        default="{}",
        help='reward parameters as JSON, e.g. \'{"survival_floor": null}\' (default: the environment\'s, the paper\'s)',
    )
    args = p.parse_args(argv)
    args.others = [o.strip() for o in args.others.split(",") if o.strip()]
    try:
        args.reward = json.loads(args.reward)
    except json.JSONDecodeError as e:
        p.error(f"--reward: not JSON: {e}")
    if not isinstance(args.reward, dict):
        p.error("--reward: give a JSON object of reward parameters")
    for name in ("steps", "envs", "eval_episodes", "window", "threads"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1")
    if args.eval_seed_start < 0 or args.seed < 0:
        p.error("seeds must be >= 0")
    return args


class CurveLogger:
    """An SB3 callback recording every finished episode and printing progress per rollout."""

    def __init__(self, window: int, start: float):
        from stable_baselines3.common.callbacks import BaseCallback

        logger = self

        class _Callback(BaseCallback):
            def _on_step(self) -> bool:
                infos = self.locals["infos"]
                for i in np.flatnonzero(self.locals["dones"]):
                    info = infos[i]
                    ep = info.get("episode", {})
                    logger.episodes.append(
                        {
                            "timesteps": int(self.num_timesteps),
                            "wall_s": time.perf_counter() - logger.start,
                            "return": float(ep.get("r", float("nan"))),
                            "length": int(ep.get("l", 0)),
                            "outcome": str(info.get("outcome", "unknown")),
                        }
                    )
                return True

            def _on_rollout_end(self) -> None:
                logger.report(int(self.num_timesteps))

        self.callback = _Callback()
        self.window = window
        self.start = start
        self.episodes: list = []

    def window_rates(self) -> dict:
        last = self.episodes[-self.window :]
        n = len(last)
        counts = Counter(e["outcome"] for e in last)
        return {
            "episodes": n,
            **{f"{o}_rate": (counts[o] / n if n else None) for o in OUTCOMES},
            "mean_return": float(np.mean([e["return"] for e in last])) if n else None,
            "mean_length": float(np.mean([e["length"] for e in last])) if n else None,
        }

    def report(self, timesteps: int) -> None:
        wall = time.perf_counter() - self.start
        w = self.window_rates()

        def fmt(key: str) -> str:
            return "-" if w[key] is None else f"{w[key]:.2f}"

        print(
            f"[train] steps={timesteps} wall={wall:.0f}s steps/s={timesteps / max(wall, 1e-9):.0f} "
            f"episodes={len(self.episodes)} success(last {w['episodes']})={fmt('reached_rate')} "
            f"collided={fmt('collided_rate')} timeout={fmt('timeout_rate')} return={fmt('mean_return')}",
            flush=True,
        )


def evaluate(make_env: Callable, act: Callable, seeds, label: str) -> dict:
    """Runs one episode per seed with ``act(obs) -> action``; counts ``info["outcome"]``."""
    env = make_env()
    counts: Counter = Counter()
    returns, lengths, per_seed = [], [], []
    start = time.perf_counter()
    for k in seeds:
        obs, _ = env.reset(seed=int(k))
        total, steps, done, info = 0.0, 0, False, {}
        while not done:
            obs, r, terminated, truncated, info = env.step(act(obs))
            total += r
            steps += 1
            done = terminated or truncated
        outcome = str(info.get("outcome", "unknown"))
        counts[outcome] += 1
        returns.append(total)
        lengths.append(steps)
        per_seed.append({"seed": int(k), "outcome": outcome, "steps": steps, "return": total})
    env.close()
    n = len(per_seed)
    result = {
        "episodes": n,
        **{o: counts.get(o, 0) for o in OUTCOMES},
        "unknown": counts.get("unknown", 0),
        "success_rate": counts.get("reached", 0) / n if n else None,
        "mean_return": float(np.mean(returns)) if n else None,
        "mean_length": float(np.mean(lengths)) if n else None,
        "wall_s": time.perf_counter() - start,
        "per_seed": per_seed,
    }
    print(
        f"[eval:{label}] reached={result['reached']} collided={result['collided']} "
        f"timeout={result['timeout']} of {n} (mean return {result['mean_return']:.2f}, "
        f"{result['wall_s']:.1f}s)",
        flush=True,
    )
    return result


def moving(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average over at most ``window`` values."""
    c = np.cumsum(np.insert(values.astype(float), 0, 0.0))
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def plot_curve(episodes: list, window: int, title: str, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    if episodes:
        x = np.array([e["timesteps"] for e in episodes])
        ret = np.array([e["return"] for e in episodes])
        ax_r.plot(x, ret, ".", ms=2, alpha=0.25, color="tab:gray", label="episode return")
        ax_r.plot(x, moving(ret, window), color="tab:blue", label=f"mean of last {window}")
        for outcome, color in (("reached", "tab:green"), ("collided", "tab:red"), ("timeout", "tab:orange")):
            hits = np.array([e["outcome"] == outcome for e in episodes])
            ax_s.plot(x, moving(hits, window), color=color, label=outcome)
    ax_r.set_ylabel("training episode return")
    ax_r.legend(loc="lower right", fontsize=8)
    ax_r.grid(alpha=0.3)
    ax_s.set_ylabel(f"rate (last {window} episodes)")
    ax_s.set_xlabel("environment steps")
    ax_s.set_ylim(-0.02, 1.02)
    ax_s.legend(loc="upper left", fontsize=8)
    ax_s.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)

    import torch
    from stable_baselines3 import PPO

    import ipgsim
    from ipgsim.envs import NavigationEnv
    from ipgsim.envs.sb3 import NavigationSB3VecEnv

    torch.set_num_threads(args.threads)
    scene, sample = args.scene, True
    if args.fixed is not None:
        # The configuration as a scene file whose external agent is the learner; episodes
        # then differ only in the agents' randomised parameters (the episode seed).
        scene = os.path.join(args.out, "scene.yaml")
        ipgsim.sample(args.scene, args.fixed, mix=["external", *args.others], out=scene)
        sample = False
    env = NavigationSB3VecEnv(
        num_envs=args.envs,
        scene=scene,
        others=args.others,
        threads=args.threads,
        reward=args.reward,
        sample=sample,
    )
    model = PPO("MlpPolicy", env, seed=args.seed, verbose=0)
    rollout = model.n_steps * env.num_envs
    print(
        f"[setup] scene={args.scene} others={args.others} envs={args.envs} steps={args.steps} "
        f"(rollout {rollout} steps) seed={args.seed} threads={args.threads} obs={env.observation_space.shape}",
        flush=True,
    )

    start = time.perf_counter()
    curve = CurveLogger(args.window, start)
    model.learn(total_timesteps=args.steps, callback=curve.callback)
    train_wall = time.perf_counter() - start
    trained = int(model.num_timesteps)
    model.save(os.path.join(args.out, "model.zip"))
    env.close()
    print(f"[train] done: {trained} steps in {train_wall:.0f}s ({trained / train_wall:.0f} steps/s)", flush=True)

    seeds = range(args.eval_seed_start, args.eval_seed_start + args.eval_episodes)

    def make_env():
        return NavigationEnv(scene=scene, others=args.others, reward=args.reward, sample=sample)

    trained_eval = evaluate(make_env, lambda obs: model.predict(obs, deterministic=True)[0], seeds, "ppo")
    space = make_env().action_space
    space.seed(args.eval_seed_start)
    random_eval = evaluate(make_env, lambda obs: space.sample(), seeds, "random")

    with open(os.path.join(args.out, "episodes.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["timesteps", "wall_s", "return", "length", "outcome"])
        w.writeheader()
        w.writerows(curve.episodes)
    plot_curve(
        curve.episodes,
        args.window,
        f"PPO, {args.scene}, others={','.join(args.others)}: {trained} steps, "
        f"eval success {trained_eval['reached']}/{trained_eval['episodes']}",
        os.path.join(args.out, "learning_curve.png"),
    )

    import stable_baselines3

    results = {
        "config": {
            "scene": args.scene,
            "others": args.others,
            "reward": args.reward,
            "fixed_configuration": args.fixed,
            "envs": args.envs,
            "steps_requested": args.steps,
            "seed": args.seed,
            "threads": args.threads,
            "eval_episodes": args.eval_episodes,
            "eval_seeds": [seeds.start, seeds.stop - 1],
            "window": args.window,
            "algorithm": "PPO MlpPolicy, SB3 defaults",
            "ppo": {
                "n_steps": model.n_steps,
                "batch_size": model.batch_size,
                "n_epochs": model.n_epochs,
                "learning_rate": float(model.learning_rate) if not callable(model.learning_rate) else "schedule",
                "gamma": model.gamma,
                "gae_lambda": model.gae_lambda,
                "ent_coef": model.ent_coef,
            },
            "versions": {
                "python": platform.python_version(),
                "torch": torch.__version__,
                "stable_baselines3": stable_baselines3.__version__,
                "ipgsim": getattr(ipgsim, "__version__", None),
            },
            "command": " ".join([os.path.basename(sys.executable)] + sys.argv),
        },
        "steps_trained": trained,
        "train_wall_s": train_wall,
        "train_steps_per_s": trained / train_wall,
        "train_episodes": len(curve.episodes),
        "train_final_window": curve.window_rates(),
        "eval": trained_eval,
        "random_baseline": random_eval,
    }
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump(results, f, indent=2)
    print(f"[done] wrote {args.out}/results.json, learning_curve.png, episodes.csv, model.zip", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
