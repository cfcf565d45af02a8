"""``python -m ipgsim.eval``: ``ipgsim eval`` from Python, on this machine or, with
``--ray``, on a Ray cluster. The arguments are the CLI's; the files and summaries too.

    python -m ipgsim.eval t_intersection --mix ipg --mix orca --agents 2 \\
        --seeds 0..100 --out out/t --ray [--address ray://head:10001] [--chunk 8]
"""

from __future__ import annotations

import argparse
import sys
from typing import Optional, Sequence


def parse_seeds(s: str) -> range:
    """``A..B`` (B excluded), ``A..=B`` or ``N`` (= ``0..N``), as the CLI reads them."""

    def num(t: str) -> int:
        t = t.strip()
        if not t.isdigit():
            raise argparse.ArgumentTypeError(f"`{t}` is not a seed (a whole number >= 0)")
        return int(t)

    if "..=" in s:
        a, b = s.split("..=", 1)
        r = range(num(a), num(b) + 1)
    elif ".." in s:
        a, b = s.split("..", 1)
        r = range(num(a), num(b))
    else:
        r = range(0, num(s))
    if len(r) == 0:
        raise argparse.ArgumentTypeError(
            f"`{s}` holds no seed; write A..B with A < B (B excluded)"
        )
    return r


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m ipgsim.eval",
        description="Run many sampled episodes of a scene for agent mixes and ablations; "
        "writes DIR/episodes.jsonl (resumable) and DIR/summary.{md,csv,svg}, as `ipgsim eval`.",
    )
    p.add_argument("scene", help="scene file or built-in scene name (needs at least two zones)")
    p.add_argument("--mix", action="append", default=[],
                   help="an agent mix: comma-separated profiles, cycling; repeat to compare mixes")
    p.add_argument("--agents", type=int, help="agents per episode (default: the scene's)")
    p.add_argument("--seeds", type=parse_seeds, default=range(0, 20),
                   help="A..B (B excluded), A..=B, or N (= 0..N); default 0..20")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--ablate", action="append", default=[],
                   help="also run every mix with this IPG strategy off (repeatable; a+b: both)")
    p.add_argument("--steps", type=int, help="replace the scene's max_steps")
    p.add_argument("--no-solo", action="store_true",
                   help="skip the solo runs behind the extra_time metric")
    p.add_argument("--recording", help="replay this recording instead of sampling")
    p.add_argument("--replays", choices=["none", "failures", "all"], default="none",
                   help="keep replays (with recorded plans) of these episodes in DIR/replays/")
    p.add_argument("--plugin", action="append", default=[],
                   help="load a planner plugin library (repeatable)")
    p.add_argument("--threads", type=int,
                   help="without --ray: worker threads (default all cores); with --ray: threads per task (default 1)")
    ray = p.add_argument_group("Ray")
    ray.add_argument("--ray", action="store_true", help="run the episodes as Ray tasks")
    ray.add_argument("--address", help="the Ray cluster (default: RAY_ADDRESS, else the one `ray start` started here, else a new local one)")
    ray.add_argument("--chunk", type=int, help="episodes per task (default: guided, shrinking toward the end)")
    ray.add_argument("--max-retries", type=int, default=3,
                     help="times a task whose worker died is run again (default 3)")
    ray.add_argument("--num-cpus", type=int,
                     help="CPUs of a new local cluster (default: all)")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parser().parse_args(argv)
    import ipgsim

    # The CLI splits each --mix at commas and keeps every name.
    mixes = [[p.strip() for p in m.split(",")] for m in args.mix]
    seeds = (args.seeds.start, args.seeds.stop)
    try:
        if args.ray:
            from . import ray as ipgsim_ray

            init = {} if args.num_cpus is None else {"num_cpus": args.num_cpus}
            report = ipgsim_ray.evaluate(
                args.scene, mixes, seeds, args.out, agents=args.agents, ablate=args.ablate,
                address=args.address, chunk=args.chunk, steps=args.steps,
                solo=not args.no_solo, recording=args.recording, replays=args.replays,
                plugins=args.plugin, max_retries=args.max_retries, threads_per_task=args.threads or 1,
                init_kwargs=init,
            )
        else:
            report = ipgsim.evaluate(
                args.scene, args.out, mixes=mixes, agents=args.agents, seeds=seeds,
                ablate=args.ablate, steps=args.steps, solo=not args.no_solo,
                threads=args.threads, plugins=args.plugin, recording=args.recording,
                replays=args.replays,
            )
    except (ipgsim.SceneError, ipgsim.EvalError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(report["markdown"], end="")
    print(f"{report['ran']} episodes run, {report['resumed']} resumed; summaries in {args.out}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
