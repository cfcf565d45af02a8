"""``ipgsim eval`` on a Ray cluster: the same episodes, files and summaries, more machines.

The driver reads and checks the scene (a bad scene raises ``SceneError`` with its
file:line:column before any task is sent), opens the output folder as the CLI does (its
lock, resuming from ``episodes.jsonl``), and splits the (variant, seed) pairs still to run
into chunks. Each chunk is one Ray task that rebuilds the evaluation from a
self-contained bundle (the scene's, profiles' and recording's texts; plugins must exist
at the same path on every worker) and runs the Rust evaluator on its pairs with the GIL
released. The driver appends each chunk's records as it arrives and, at the end, writes
the summaries ``ipgsim eval`` writes, byte for byte.

A worker killed mid-chunk loses only that chunk's unfinished work: Ray runs the task
again (``max_retries``) and the records arrive once. A driver killed mid-run leaves whole
lines in ``episodes.jsonl``; running it again runs only what is missing.
"""

from __future__ import annotations

import collections
import hashlib
import json
import math
import os
import socket
import sys
import time
from typing import Any, Callable, Iterable, Optional, Sequence, Union

from . import _ipgsim
from ._ipgsim import EvalError, SceneError

try:
    import ray as _ray
except ImportError:  # pragma: no cover - exercised only without Ray
    _ray = None

__all__ = ["evaluate"]

# Workers keep the few evaluations they rebuilt last, by the bundle's digest (not the
# fingerprint: two evaluations of the same scene and profiles with other mixes share
# one): a worker process serves many chunks of one evaluation and reads its scene once.
_WORKER_EVALS: "collections.OrderedDict[str, Any]" = collections.OrderedDict()
_WORKER_EVALS_KEPT = 4


def _worker_name() -> str:
    node = ""
    if _ray is not None and _ray.is_initialized():
        try:
            node = f", node {_ray.get_runtime_context().get_node_id()[:12]}"
        except Exception:  # noqa: BLE001 - a name for a message only
            node = ""
    return f"worker {socket.gethostname()} (pid {os.getpid()}{node})"


def _run_chunk(bundle: bytes, digest: str, pairs: list, threads: Optional[int]) -> list:
    """One task: the records of ``pairs`` as JSON lines. ``digest`` identifies ``bundle``."""
    ev = _WORKER_EVALS.get(digest)
    if ev is None:
        try:
            ev = _ipgsim.Evaluation.from_bundle(bundle)
        except (SceneError, EvalError) as e:
            raise EvalError(f"{_worker_name()}: {e}") from None
        _WORKER_EVALS[digest] = ev
        while len(_WORKER_EVALS) > _WORKER_EVALS_KEPT:
            _WORKER_EVALS.popitem(last=False)
    else:
        _WORKER_EVALS.move_to_end(digest)
    try:
        return ev.run([tuple(p) for p in pairs], threads=threads)
    except SceneError as e:
        raise EvalError(f"{_worker_name()}: {e}") from None


class _Progress:
    """Episodes done / total, rate and ETA on stderr: redrawn in place on a terminal,
    a line every few seconds otherwise."""

    def __init__(self, total: int, resumed: int, enabled: bool) -> None:
        self.total, self.resumed, self.enabled = total, resumed, enabled
        self.done = 0
        self.start = time.monotonic()
        self.last = 0.0
        self.tty = enabled and sys.stderr.isatty()
        self._draw(force=True)

    def update(self, n: int) -> None:
        self.done += n
        self._draw(force=self.done == self.total)

    def _draw(self, force: bool) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self.last < (0.2 if self.tty else 5.0):
            return
        self.last = now
        elapsed = now - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        eta_s = "?" if math.isinf(eta) else f"{int(eta) // 60}:{int(eta) % 60:02d}"
        resumed = f" ({self.resumed} resumed)" if self.resumed else ""
        msg = (
            f"ipgsim eval --ray: {self.done}/{self.total} episodes{resumed}, "
            f"{rate:.1f}/s, ETA {eta_s}"
        )
        if self.tty:
            end = "\n" if self.done == self.total else ""
            sys.stderr.write("\r" + msg + end)
        else:
            sys.stderr.write(msg + "\n")
        sys.stderr.flush()


def _chunks(pairs: list, size: Optional[int], cpus: int) -> list:
    """Chunks of ``size`` pairs; without a size, guided: each chunk a quarter of what is
    left per CPU (at most 32, at least 1), so that chunks shrink toward the end and no
    CPU waits long on a big last chunk."""
    if size is not None:
        return [pairs[i : i + size] for i in range(0, len(pairs), size)]
    out, i = [], 0
    while i < len(pairs):
        n = max(1, min(32, math.ceil((len(pairs) - i) / (4 * cpus))))
        out.append(pairs[i : i + n])
        i += n
    return out


def _cause(e: BaseException) -> BaseException:
    cause = getattr(e, "cause", None)
    return cause if isinstance(cause, BaseException) else e


def evaluate(
    scene: str,
    mixes: Sequence[Union[str, Sequence[str]]] = (),
    seeds: Union[range, tuple, None] = None,
    out: Union[str, os.PathLike] = "out/eval",
    agents: Optional[int] = None,
    ablate: Iterable[str] = (),
    address: Optional[str] = None,
    chunk: Optional[int] = None,
    *,
    steps: Optional[int] = None,
    solo: bool = True,
    recording: Optional[Union[str, os.PathLike]] = None,
    replays: Optional[str] = None,
    plugins: Iterable[str] = (),
    max_retries: int = 3,
    threads_per_task: Optional[int] = 1,
    cpus_per_task: int = 1,
    progress: Union[bool, Callable[[int, int], Any]] = True,
    init_kwargs: Optional[dict] = None,
) -> dict:
    """Runs ``ipgsim eval`` with its episodes as Ray tasks; returns what
    ``ipgsim.evaluate`` returns (``ran``, ``resumed``, ``summary``, ``markdown``).

    Arguments as ``ipgsim.evaluate`` (``mixes``: comma-separated strings or lists of
    profiles; ``seeds``: a range or ``(start, stop)``, default ``0..20``). ``address``:
    the cluster (``ray.init(address=...)``; default: the one this process is connected
    to, else as ``ray.init()`` finds one: ``RAY_ADDRESS``, the cluster ``ray start``
    started on this machine, else a new local one); ``chunk``: episodes per task
    (default: guided, a quarter of what is left per CPU, at most 32: chunks shrink to
    single episodes toward the end, so that no CPU idles long behind a big last chunk);
    ``max_retries``: how often Ray runs a task again whose worker died;
    ``threads_per_task``: threads each task runs its episodes on (``None``: as many as
    its machine has cores); ``cpus_per_task``: the CPUs a task asks Ray for;
    ``progress``: a bar on stderr (``True``), none (``False``), or a callable
    ``progress(done, total)``; ``replays``: ``"failures"`` or ``"all"`` keeps replays of
    those episodes in ``out/replays/`` (simulated again at the driver, as ``--replays``).
    """
    if chunk is not None and chunk < 1:
        raise ValueError(f"chunk: at least 1 episode per task (got {chunk})")
    if replays not in (None, "none", "failures", "all"):
        raise ValueError(f"replays: `{replays}` is not one of none, failures, all")
    if max_retries < 0:
        raise ValueError(f"max_retries: at least 0 (got {max_retries})")
    if threads_per_task is not None and threads_per_task < 1:
        raise ValueError(f"threads_per_task: at least 1 or None (got {threads_per_task})")
    if cpus_per_task < 1:
        raise ValueError(f"cpus_per_task: at least 1 (got {cpus_per_task})")
    # Read and check everything here, before any task exists.
    ev = _ipgsim.Evaluation(
        str(scene),
        os.fspath(out),
        mixes=list(mixes),
        agents=agents,
        seeds=seeds,
        ablate=list(ablate),
        steps=steps,
        solo=solo,
        plugins=list(plugins),
        recording=None if recording is None else os.fspath(recording),
    )
    if _ray is None:
        raise ImportError(
            "ipgsim.ray needs Ray: pip install 'ipgsim[ray]' (or pip install ray)"
        )
    folder = ev.open()
    try:
        pending = folder.pending()
        resumed = len(ev.pairs()) - len(pending)
        if pending:
            _run(ev, folder, pending, resumed, address, chunk, max_retries,
                 threads_per_task, cpus_per_task, progress, init_kwargs or {})
        return folder.finish(replays=replays)
    finally:
        folder.close()


def _run(ev, folder, pending, resumed, address, chunk, max_retries, threads, task_cpus,
         progress, init_kwargs) -> None:
    started = False
    if not _ray.is_initialized():
        _ray.init(address=address, **init_kwargs)
        started = True
    refs: list = []
    try:
        cpus = max(1, int(_ray.cluster_resources().get("CPU", 1)) // task_cpus)
        task = _ray.remote(_run_chunk).options(
            num_cpus=task_cpus, max_retries=max_retries, name="ipgsim_eval_chunk"
        )
        data = ev.bundle()
        digest = hashlib.sha256(data).hexdigest()
        bundle = _ray.put(data)
        chunks = _chunks(pending, chunk, cpus)
        # The last chunks run when CPUs start to fall idle: those may use every core of
        # their machine (the IPG planner solves its initialisations in parallel), so the
        # run's tail is not one single-threaded episode after another.
        tail = len(chunks) - cpus if chunk is None and threads == 1 else len(chunks)
        refs, asked = [], {}
        for k, c in enumerate(chunks):
            ref = task.remote(bundle, digest, c, threads if k < tail else None)
            refs.append(ref)
            asked[ref] = c
        labels = ev.labels
        bar = _Progress(len(pending), resumed, progress is True)
        done = 0
        while refs:
            ready, refs = _ray.wait(refs, num_returns=1)
            for r in ready:
                try:
                    lines = _ray.get(r)
                except _ray.exceptions.RayTaskError as e:
                    cause = _cause(e)
                    if isinstance(cause, (EvalError, SceneError)):
                        raise type(cause)(str(cause)) from None
                    raise EvalError(f"an evaluation task failed: {cause}") from None
                except _ray.exceptions.RayError as e:
                    raise EvalError(
                        f"an evaluation task was lost after {max_retries} retries: {e}"
                    ) from None
                got = [(rec["variant"], rec["seed"]) for rec in map(json.loads, lines)]
                if got != [(labels[v], seed) for v, seed in asked.pop(r)]:
                    raise EvalError(
                        f"a task returned other episodes than it was given: {got[:3]}..."
                    )
                folder.append(lines)
                done += len(lines)
                bar.update(len(lines))
                if callable(progress):
                    progress(done, len(pending))
    finally:
        for r in refs:
            _ray.cancel(r, force=True)
        if started:
            _ray.shutdown()
