"""Ray's overhead on an evaluation: the same episodes by the CLI's own rayon evaluation
and by ``ipgsim.ray.evaluate`` on a local cluster of the same CPUs, interleaved.

    python python/benchmarks/ray_eval.py [--scene hallway_standard] [--mix ipg]
        [--agents 2] [--seeds 40] [--cpus 2] [--rounds 3] [--chunk N] [--cli target/release/ipgsim]

Each round runs the CLI (``ipgsim eval ... --threads CPUS``) and Ray (a cluster started
once, before the rounds, with ``num_cpus=CPUS``), in alternating order, into fresh
folders, and checks that both wrote the same summaries. Prints wall seconds per episode
of each and Ray's overhead over the CLI, per round and over the rounds (median and
fastest); the cluster's start-up is reported apart.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import ray

import ipgsim.ray as ipgsim_ray

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--scene", default="hallway_standard")
    p.add_argument("--mix", action="append", default=None)
    p.add_argument("--agents", type=int, default=2)
    p.add_argument("--seeds", type=int, default=40)
    p.add_argument("--cpus", type=int, default=2)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--chunk", type=int, default=None)
    p.add_argument("--threads-per-task", type=int, default=1, help="0: all cores")
    p.add_argument("--cli", default=str(ROOT / "target" / "release" / "ipgsim"))
    a = p.parse_args()
    mixes = a.mix or ["ipg"]
    episodes = a.seeds * len(mixes)
    work = Path(tempfile.mkdtemp(prefix="ipgsim-ray-bench-"))
    cli_args = [a.scene, "--agents", str(a.agents), "--seeds", f"0..{a.seeds}", "--no-solo"]
    for m in mixes:
        cli_args += ["--mix", m]

    t = time.perf_counter()
    ray.init(num_cpus=a.cpus, include_dashboard=False, log_to_driver=False)
    print(f"ray.init (local cluster, {a.cpus} CPUs): {time.perf_counter() - t:.2f} s")
    print(f"{episodes} episodes per run: {' '.join(cli_args)}")
    times: dict = {"CLI": [], "Ray": []}
    for k in range(a.rounds):
        cli_out, ray_out = work / f"cli{k}", work / f"ray{k}"

        def cli() -> None:
            subprocess.run([a.cli, "eval", *cli_args, "--threads", str(a.cpus), "--out",
                            str(cli_out)], check=True, capture_output=True)

        def on_ray() -> None:
            ipgsim_ray.evaluate(a.scene, mixes, (0, a.seeds), ray_out, agents=a.agents,
                                solo=False, chunk=a.chunk, progress=False,
                                threads_per_task=a.threads_per_task or None)

        # Alternate which goes first, so that a drift of the host falls on both.
        order = [("CLI", cli), ("Ray", on_ray)]
        for name, run in order if k % 2 == 0 else order[::-1]:
            t = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - t)
        same = (cli_out / "summary.csv").read_bytes() == (ray_out / "summary.csv").read_bytes()
        t_cli, t_ray = times["CLI"][-1], times["Ray"][-1]
        print(
            f"round {k + 1}: CLI {t_cli:.2f} s ({1000 * t_cli / episodes:.1f} ms/episode), "
            f"Ray {t_ray:.2f} s ({1000 * t_ray / episodes:.1f} ms/episode), "
            f"overhead {100 * (t_ray / t_cli - 1):+.1f}%, summaries {'equal' if same else 'DIFFER'}"
        )
    med = {n: statistics.median(v) for n, v in times.items()}
    low = {n: min(v) for n, v in times.items()}
    print(
        f"median: CLI {med['CLI']:.2f} s, Ray {med['Ray']:.2f} s, overhead "
        f"{100 * (med['Ray'] / med['CLI'] - 1):+.1f}%; fastest: CLI {low['CLI']:.2f} s, "
        f"Ray {low['Ray']:.2f} s, overhead {100 * (low['Ray'] / low['CLI'] - 1):+.1f}%"
    )
    ray.shutdown()
    shutil.rmtree(work)


if __name__ == "__main__":
    main()
