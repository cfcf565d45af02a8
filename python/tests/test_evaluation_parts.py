"""``ipgsim.Evaluation`` and its ``RecordsFolder``: ``ipgsim eval`` taken apart for drivers
that run episodes elsewhere. Checked and refused before anything runs; a bundle rebuilt in
another process (another working folder, the scene's files gone) runs the same episodes;
the folder appends each (variant, seed) once and writes the CLI's summaries."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import ipgsim
from ipgsim import _ipgsim

SCENE = """name: parts
dt: 0.1
max_steps: 60
seed: 0
on_collision: stop
boundary: {min: [-6.0, -3.0], max: [6.0, 3.0]}
zones:
  west: {min: [-6.0, -3.0], max: [-3.0, 3.0]}
  east: {min: [3.0, -3.0], max: [6.0, 3.0]}
agents:
  - {name: a, profile: stroller, start: {position: [-5.0, 0.0]}, goal: {position: [5.0, 0.0]}}
  - {name: b, profile: blind, start: {position: [5.0, 0.5]}, goal: {position: [-5.0, 0.5]}}
"""

STROLLER = "radius: 0.3\nlimits: {v_max: 0.7}\nplanner: {type: blind}\n"


@pytest.fixture
def scene_dir(tmp_path: Path) -> Path:
    d = tmp_path / "scene"
    (d / "agents").mkdir(parents=True)
    (d / "scene.yaml").write_text(SCENE)
    (d / "agents" / "stroller.yaml").write_text(STROLLER)
    return d


def make(scene_dir: Path, out: Path, **kw) -> _ipgsim.Evaluation:
    args = dict(mixes=[[], "stroller,orca"], seeds=(0, 4), solo=False)
    args.update(kw)
    return _ipgsim.Evaluation(str(scene_dir / "scene.yaml"), str(out), **args)


def test_bad_input_is_refused_before_anything_is_written(scene_dir, tmp_path):
    out = tmp_path / "out"
    (scene_dir / "bad.yaml").write_text(SCENE.replace("max_steps: 60", "max_stepz: 60"))
    with pytest.raises(ipgsim.SceneError, match=r"bad\.yaml:3:1"):
        _ipgsim.Evaluation(str(scene_dir / "bad.yaml"), str(out))
    with pytest.raises(ipgsim.SceneError, match="no_such_profile"):
        make(scene_dir, out, mixes=["no_such_profile"])
    assert not out.exists()


def test_a_bundle_runs_the_same_episodes_in_another_process(scene_dir, tmp_path):
    ev = make(scene_dir, tmp_path / "out")
    home = ev.run(ev.pairs())
    assert len(home) == 8
    bundle = tmp_path / "bundle.json"
    bundle.write_bytes(ev.bundle())
    # The other side has neither the scene nor its profile.
    (scene_dir / "agents" / "stroller.yaml").unlink()
    (scene_dir / "scene.yaml").unlink()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = (
        "import json, sys; from ipgsim import _ipgsim\n"
        "ev = _ipgsim.Evaluation.from_bundle(open(sys.argv[1], 'rb').read())\n"
        "print(ev.fingerprint); print(json.dumps(ev.run(ev.pairs()[::-1], threads=1)))\n"
    )
    r = subprocess.run([sys.executable, "-c", code, str(bundle)], cwd=elsewhere,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    fp, lines = r.stdout.splitlines()
    assert fp == ev.fingerprint
    assert sorted(json.loads(lines)) == sorted(home)


def test_a_foreign_bundle_is_refused(scene_dir, tmp_path):
    ev = make(scene_dir, tmp_path / "out")
    b = json.loads(ev.bundle())
    b["version"] = "0.0.1"
    with pytest.raises(ipgsim.EvalError, match="made by ipgsim 0.0.1"):
        _ipgsim.Evaluation.from_bundle(json.dumps(b).encode())
    with pytest.raises(ipgsim.EvalError, match="not an evaluation bundle"):
        _ipgsim.Evaluation.from_bundle(b"{}")


def test_the_folder_appends_once_and_writes_the_clis_summaries(scene_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ev = make(scene_dir, Path("parts"))
    folder = ev.open()
    with pytest.raises(ipgsim.EvalError, match="another `ipgsim eval` is writing"):
        ev.open()
    pending = folder.pending()
    assert pending == ev.pairs()
    lines = ev.run(pending[:3])
    assert folder.append(lines) == 3
    assert folder.append(lines[:1]) == 0  # a task that ran twice
    assert folder.pending() == pending[3:]
    other = make(scene_dir, Path("x"), seeds=(0, 1), mixes=["blind"])
    with pytest.raises(ipgsim.EvalError, match="another evaluation"):
        folder.append(other.run([(0, 0)]))
    folder.append(ev.run(folder.pending()))
    report = folder.finish()
    assert (report["ran"], report["resumed"]) == (8, 0)
    assert len((tmp_path / "parts" / "episodes.jsonl").read_text().splitlines()) == 8

    # ipgsim.evaluate into the same relative folder from another working folder: the same
    # summaries byte for byte.
    other_cwd = tmp_path / "again"
    other_cwd.mkdir()
    monkeypatch.chdir(other_cwd)
    again = ipgsim.evaluate(str(scene_dir / "scene.yaml"), "parts", mixes=[[], "stroller,orca"],
                            seeds=(0, 4), solo=False)
    assert again["markdown"] == report["markdown"]
    for name in ("summary.md", "summary.csv", "summary.svg"):
        assert (other_cwd / "parts" / name).read_bytes() == (tmp_path / "parts" / name).read_bytes()


def test_python_m_ipgsim_eval_is_the_cli(run_cli, tmp_path):
    """``python -m ipgsim.eval`` without ``--ray``: the CLI's arguments, files and output."""
    args = ["hallway_wide", "--mix", "blind,orca", "--mix", "orca", "--agents", "2",
            "--seeds", "3..=5", "--steps", "50", "--out", "out"]
    (tmp_path / "cli").mkdir()
    (tmp_path / "py").mkdir()
    run_cli("eval", *args, cwd=tmp_path / "cli")
    r = subprocess.run([sys.executable, "-m", "ipgsim.eval", *args], cwd=tmp_path / "py",
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    for name in ("summary.md", "summary.csv", "summary.svg"):
        assert (tmp_path / "py" / "out" / name).read_bytes() == (tmp_path / "cli" / "out" / name).read_bytes()
    assert r.stdout == (tmp_path / "py" / "out" / "summary.md").read_text()
    # Bad arguments: a usage error; a bad scene: its location, exit 2.
    bad = subprocess.run([sys.executable, "-m", "ipgsim.eval", "hallway_wide", "--seeds", "5..5",
                          "--out", "o"], cwd=tmp_path, capture_output=True, text=True)
    assert bad.returncode == 2 and "holds no seed" in bad.stderr
    bad = subprocess.run([sys.executable, "-m", "ipgsim.eval", "no_such_scene", "--out", "o"],
                         cwd=tmp_path, capture_output=True, text=True)
    assert bad.returncode == 2 and "no such scene file" in bad.stderr and not (tmp_path / "o").exists()
