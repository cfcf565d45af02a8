"""``ipgsim.ray.evaluate`` and ``python -m ipgsim.eval --ray`` on a local Ray cluster of two
CPUs (loopback only): the summaries equal the CLI's byte for byte, a worker killed
mid-chunk loses and duplicates nothing, a killed driver resumes, bad input is refused at
the driver before any task, a plugin missing on a worker names the worker.

Marked ``ray``: skipped without Ray installed, unless ``IPGSIM_REQUIRE_RAY=1`` (as in CI),
which makes a missing Ray a failure.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import ipgsim

pytestmark = pytest.mark.ray

if os.environ.get("IPGSIM_REQUIRE_RAY") == "1":
    import ray  # noqa: F401 - fail, not skip, when CI promised Ray
else:
    ray = pytest.importorskip("ray")

import ipgsim.ray as ipgsim_ray  # noqa: E402

# A cheap evaluation with a profile of its own, two mixes and an ablation: what the CLI
# and Ray must agree on.
ARGS = dict(mixes=["ipg,blind", "orca"], seeds=(0, 6), agents=2, ablate=["deadlock"], steps=80)
CLI_ARGS = ["--mix", "ipg,blind", "--mix", "orca", "--seeds", "0..6", "--agents", "2",
            "--ablate", "deadlock", "--steps", "80"]


@pytest.fixture(scope="module")
def cluster():
    ctx = ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                   configure_logging=False)
    yield ctx.address_info["address"]
    ray.shutdown()


def files(out: Path) -> dict:
    return {n: (out / n).read_bytes() for n in ("summary.md", "summary.csv", "summary.svg")}


def records(out: Path) -> list:
    return sorted((out / "episodes.jsonl").read_text().splitlines())


@pytest.fixture(scope="module")
def cli_out(tmp_path_factory, ipgsim_cli):
    """The CLI's evaluation, written to `out` in a working folder of its own."""
    cwd = tmp_path_factory.mktemp("cli")
    r = subprocess.run([str(ipgsim_cli), "eval", "hallway_standard", *CLI_ARGS, "--out", "out"],
                       cwd=cwd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return cwd / "out"


def test_the_summaries_equal_the_clis(cluster, cli_out, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    seen = []
    report = ipgsim_ray.evaluate("hallway_standard", out="out", chunk=4, progress=lambda d, t: seen.append((d, t)),
                                 **ARGS)
    assert (report["ran"], report["resumed"]) == (24, 0)
    assert seen[-1] == (24, 24) and [d for d, _ in seen] == sorted(d for d, _ in seen)
    assert files(tmp_path / "out") == files(cli_out)
    assert records(tmp_path / "out") == records(cli_out)
    # Run again: everything resumes, nothing is appended.
    again = ipgsim_ray.evaluate("hallway_standard", out="out", progress=False, **ARGS)
    assert (again["ran"], again["resumed"]) == (0, 24)
    assert len(records(tmp_path / "out")) == 24


def chunk_workers() -> list:
    """PIDs of Ray workers running an evaluation chunk now (Ray titles them by task)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if (d / "cmdline").read_bytes().startswith(b"ray::ipgsim_eval_chunk"):
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


def test_a_killed_worker_loses_and_duplicates_nothing(cluster, cli_out, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result, killed = {}, []

    def drive():
        result["report"] = ipgsim_ray.evaluate("hallway_standard", out="out", chunk=6,
                                               progress=False, max_retries=3, **ARGS)

    t = threading.Thread(target=drive)
    t.start()
    deadline = time.monotonic() + 120
    while not killed and t.is_alive() and time.monotonic() < deadline:
        pids = chunk_workers()
        if pids:
            time.sleep(0.2)  # into the chunk
            try:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])
            except ProcessLookupError:
                pass
        time.sleep(0.05)
    t.join(timeout=300)
    assert killed, "no chunk was running to be killed"
    assert result["report"]["ran"] == 24
    lines = records(tmp_path / "out")
    assert len(lines) == 24 and len({(json.loads(x)["variant"], json.loads(x)["seed"]) for x in lines}) == 24
    assert files(tmp_path / "out") == files(cli_out)


def test_a_killed_driver_resumes(cluster, cli_out, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cmd = [sys.executable, "-m", "ipgsim.eval", "hallway_standard", *CLI_ARGS, "--out", "out",
           "--ray", "--address", cluster, "--chunk", "1"]
    driver = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    jsonl = tmp_path / "out" / "episodes.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and driver.poll() is None:
        if jsonl.exists() and len(jsonl.read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    assert driver.poll() is None, driver.stderr.read().decode()
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    driver.stderr.close()
    before = len(jsonl.read_text().splitlines())
    assert 3 <= before < 24
    report = ipgsim_ray.evaluate("hallway_standard", out="out", progress=False, **ARGS)
    assert report["resumed"] >= before and report["ran"] + report["resumed"] == 24
    assert len(records(tmp_path / "out")) == 24
    assert files(tmp_path / "out") == files(cli_out)


def test_bad_input_is_refused_at_the_driver(cluster, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\ndt: 0.1\nmax_stepz: 3\n")
    with pytest.raises(ipgsim.SceneError, match=r"bad\.yaml:3:1"):
        ipgsim_ray.evaluate(str(bad), out=tmp_path / "out", progress=False)
    with pytest.raises(ipgsim.SceneError, match="nobody_profile"):
        ipgsim_ray.evaluate("hallway_standard", mixes=["nobody_profile"], out=tmp_path / "out",
                            progress=False)
    assert not (tmp_path / "out").exists()


def test_a_plugin_missing_on_a_worker_names_the_worker(cluster, tmp_path):
    ev = ipgsim._ipgsim.Evaluation("hallway_standard", str(tmp_path / "out"), mixes=["blind"],
                                   seeds=(0, 1))
    b = json.loads(ev.bundle())
    b["plugins"] = ["/no/such/dir/libsocial_force.so"]
    task = ray.remote(ipgsim_ray._run_chunk)
    with pytest.raises(ray.exceptions.RayTaskError) as e:
        ray.get(task.remote(json.dumps(b).encode(), "another", [[0, 0]], 1))
    m = str(e.value)
    assert f"worker {socket.gethostname()}" in m
    assert "/no/such/dir/libsocial_force.so" in m and "cannot be loaded here" in m


def test_workers_kept_from_an_earlier_evaluation_run_the_new_one(cluster, tmp_path):
    """Evaluations of the same scene and profiles share a fingerprint whatever their mixes
    and ablations; workers that served one must run the next one's variants."""
    kw = dict(seeds=(0, 4), agents=2, steps=40, progress=False, solo=False)
    a = ipgsim_ray.evaluate("hallway_wide", ["orca,blind"], out=tmp_path / "a", **kw)
    b = ipgsim_ray.evaluate("hallway_wide", ["blind", "orca"], out=tmp_path / "b",
                            ablate=["deadlock"], **kw)
    assert [r["variant"] for r in a["summary"]] == ["orca,blind"]
    assert [r["variant"] for r in b["summary"]] == ["blind", "blind -deadlock", "orca", "orca -deadlock"]
    # Planners without the strategy are unchanged by ablating it: the same episodes.
    by = {(r["variant"], r["seed"]): r["agents"] for r in map(json.loads, records(tmp_path / "b"))}
    for v in ("blind", "orca"):
        for seed in range(4):
            assert by[(v, seed)] == by[(f"{v} -deadlock", seed)]
    assert b["ran"] == 16


def test_replays_as_the_cli(cluster, ipgsim_cli, tmp_path):
    """``replays="failures"``: the CLI's replay pages, index and summary section."""
    args = ["hallway_wide", "--mix", "blind", "--agents", "2", "--seeds", "0..4", "--steps", "60",
            "--replays", "failures", "--out", "out"]
    (tmp_path / "cli").mkdir()
    (tmp_path / "ray").mkdir()
    r = subprocess.run([str(ipgsim_cli), "eval", *args], cwd=tmp_path / "cli", capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "ipgsim.eval", *args, "--ray", "--address", cluster],
                       cwd=tmp_path / "ray", capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    cli, on_ray = tmp_path / "cli" / "out", tmp_path / "ray" / "out"
    pages = sorted(p.name for p in (cli / "replays").iterdir())
    assert "index.html" in pages and len(pages) >= 2, pages  # blind agents collide
    assert sorted(p.name for p in (on_ray / "replays").iterdir()) == pages
    for name in pages:
        assert (on_ray / "replays" / name).read_bytes() == (cli / "replays" / name).read_bytes(), name
    assert files(on_ray) == files(cli)
    assert "## Replays" in (on_ray / "summary.md").read_text()
