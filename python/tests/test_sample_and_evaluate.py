"""``ipgsim.sample`` and ``ipgsim.evaluate`` are the CLI's ``ipgsim sample`` and ``ipgsim
eval``: the same YAML, the same files and summaries, the same resume."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import ipgsim
from ipgsim.envs import NavigationEnv


@pytest.mark.parametrize(
    "scene,seed,mix,extra",
    [
        ("hallway_standard", 5, ["external", "blind"], {}),
        ("t_intersection", 11, ["ipg", "orca", "blind"], {"agents": 3}),
        ("hallway_wide", 0, ["blind"], {"steps": 50}),
    ],
)
def test_sample_matches_cli(run_cli, scene, seed, mix, extra):
    text = ipgsim.sample(scene, seed, mix=mix, **extra)
    args = ["sample", scene, "--seed", str(seed), "--mix", ",".join(mix)]
    if "agents" in extra:
        args += ["--agents", str(extra["agents"])]
    if "steps" in extra:
        args += ["--steps", str(extra["steps"])]
    assert text == run_cli(*args).stdout


def test_sample_text(tmp_path):
    text = ipgsim.sample("hallway_standard", 5, mix=["external", "blind"])
    first, rest = text.split("\n", 1)
    assert first.startswith("# Sampled by ipgsim") and "--seed 5" in first
    assert "name: hallway_standard_seed5" in rest
    # The same as the sampled Scene's YAML, below the comment line.
    assert ipgsim.Scene.load("hallway_standard").sample(5, mix=["external", "blind"]).to_yaml() == rest
    # Loading the text gives that scene back.
    s = ipgsim.Scene.from_yaml(text, origin="sampled.yaml")
    assert s.seed == 5 and [a["profile"] for a in s.agents] == ["external", "blind"]
    assert s.to_yaml() == rest
    # Same seed same text; another seed another configuration.
    assert ipgsim.sample("hallway_standard", 5, mix=["external", "blind"]) == text
    assert ipgsim.sample("hallway_standard", 6, mix=["external", "blind"]) != text
    # `out` writes the same text.
    out = tmp_path / "s.yaml"
    assert ipgsim.sample("hallway_standard", 5, mix=["external", "blind"], out=out) == text
    assert out.read_text() == text
    # steps overrides max_steps.
    assert "max_steps: 33" in ipgsim.sample("hallway_standard", 5, steps=33)


def test_env_reset_is_the_sampled_scene(small_kwargs):
    """``reset(seed=s)`` is ``ipgsim sample SCENE --seed s --mix external,OTHERS``."""
    env = NavigationEnv(**small_kwargs)
    env.reset(seed=9)
    ep = env.episode()
    scene = ipgsim.Scene.from_yaml(ipgsim.sample("hallway_wide", 9, mix=["external", "blind"]))
    sim = scene.simulation()
    np.testing.assert_array_equal(ep["states"], sim.states)
    np.testing.assert_array_equal(np.array(ep["goals"]), sim.goals)
    assert ep["names"] == sim.names


EVAL = dict(mixes=["blind"], agents=2, seeds=(0, 4), solo=False)


def test_evaluate_writes_files_and_resumes(tmp_path):
    out = tmp_path / "ev"
    progress = []
    r = ipgsim.evaluate("hallway_wide", out, progress=lambda d, t: progress.append((d, t)), **EVAL)
    assert (r["ran"], r["resumed"]) == (4, 0)
    for f in ("episodes.jsonl", "summary.md", "summary.csv", "summary.svg"):
        assert (out / f).is_file(), f
    assert progress[-1] == (4, 4) and all(t == 4 for _, t in progress)
    episodes = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert sorted(e["seed"] for e in episodes) == [0, 1, 2, 3]
    assert all(e["variant"] == "blind" for e in episodes)
    assert r["markdown"] == (out / "summary.md").read_text()
    (row,) = r["summary"]
    assert row["variant"] == "blind" and row["episodes"] == 4
    assert row["success"] + row["collision"] + row["timeout"] == 4
    assert row["agents"] == 8
    assert row["success_rate"] == pytest.approx(row["success"] / 4)
    lo, hi = row["success_interval"]
    assert 0.0 <= lo <= row["success_rate"] <= hi <= 1.0
    assert row["metrics"]["path_length"]["n"] == 8 and row["metrics"]["path_length"]["unit"] == "m"
    outcomes = [e["outcome"] for e in episodes]
    assert outcomes.count("success") == row["success"]
    assert outcomes.count("collision") == row["collision"]
    with open(out / "summary.csv", newline="") as f:
        (csv_row,) = list(csv.DictReader(f))
    assert int(csv_row["episodes"]) == 4 and int(csv_row["success"]) == row["success"]

    lines_before = (out / "episodes.jsonl").read_text()
    again = ipgsim.evaluate("hallway_wide", out, **EVAL)
    assert (again["ran"], again["resumed"]) == (0, 4)
    assert (out / "episodes.jsonl").read_text() == lines_before  # nothing appended
    assert again["summary"][0]["success"] == row["success"]

    # A wider range runs only the new seeds.
    more = ipgsim.evaluate("hallway_wide", out, **{**EVAL, "seeds": (0, 6)})
    assert (more["ran"], more["resumed"]) == (2, 4)


def test_evaluate_matches_cli(tmp_path, run_cli):
    py_out, cli_out = tmp_path / "py", tmp_path / "cli"
    r = ipgsim.evaluate("hallway_wide", py_out, **EVAL)
    run_cli(
        "eval", "hallway_wide", "--out", str(cli_out), "--mix", "blind", "--agents", "2",
        "--seeds", "0..4", "--no-solo",
    )
    assert (py_out / "summary.csv").read_bytes() == (cli_out / "summary.csv").read_bytes()
    # Episodes are appended as they finish (in parallel), so compare them in order of seed.
    def episodes(folder):
        return sorted((folder / "episodes.jsonl").read_text().splitlines())

    assert episodes(py_out) == episodes(cli_out)
    # summary.md names the command, with its --out: the same apart from that folder.
    md_py = (py_out / "summary.md").read_text().replace(str(py_out), "OUT")
    md_cli = (cli_out / "summary.md").read_text().replace(str(cli_out), "OUT")
    assert md_py == md_cli
    assert r["markdown"] == (py_out / "summary.md").read_text()
    # The CLI resumes what Python wrote.
    resumed = run_cli(
        "eval", "hallway_wide", "--out", str(py_out), "--mix", "blind", "--agents", "2",
        "--seeds", "0..4", "--no-solo",
    )
    assert "0 episodes run, 4 resumed" in resumed.stdout + resumed.stderr


def test_evaluate_with_two_mixes_and_solo(tmp_path, run_cli):
    """Mixes as a comma-separated string and as a list; solo runs for time_alone."""
    py_out, cli_out = tmp_path / "py", tmp_path / "cli"
    r = ipgsim.evaluate(
        "hallway_standard", py_out, mixes=["blind,orca", ["orca"]], agents=2, seeds=(0, 3), steps=60
    )
    assert [row["variant"] for row in r["summary"]] == ["blind,orca", "orca"]
    run_cli(
        "eval", "hallway_standard", "--out", str(cli_out), "--mix", "blind,orca", "--mix", "orca",
        "--agents", "2", "--seeds", "0..3", "--steps", "60",
    )
    assert (py_out / "summary.csv").read_bytes() == (cli_out / "summary.csv").read_bytes()


def test_evaluate_bad_scene_is_a_scene_error(tmp_path):
    with pytest.raises(ipgsim.SceneError, match="no_such_scene"):
        ipgsim.evaluate("no_such_scene", tmp_path, mixes=["blind"], seeds=(0, 1))
    with pytest.raises(ipgsim.SceneError, match="nope"):
        ipgsim.evaluate("hallway_wide", tmp_path, mixes=["nope"], seeds=(0, 1))


def test_evaluate_replaying_a_recording_matches_cli(tmp_path, run_cli):
    # python/tests/this file -> the repository root, which ships the recording.
    rec = Path(__file__).resolve().parents[2] / "recordings" / "hallway_meeting"
    scene = str(rec / "ipg.yaml")
    mixes = [str(rec / "agents" / "pedestrian_blind.yaml")]
    py_out, cli_out = tmp_path / "py", tmp_path / "cli"
    r = ipgsim.evaluate(
        scene, py_out, mixes=mixes, seeds=(0, 2), solo=False, recording=rec / "recording.csv"
    )
    run_cli(
        "eval", scene, "--out", str(cli_out), "--mix", mixes[0], "--seeds", "0..2", "--no-solo",
        "--recording", str(rec / "recording.csv"),
    )
    assert (py_out / "summary.csv").read_bytes() == (cli_out / "summary.csv").read_bytes()
    lines = [json.loads(x) for x in (py_out / "episodes.jsonl").read_text().splitlines()]
    assert len(lines) == 2 and r["ran"] == 2
    for episode in lines:
        for agent in episode["agents"]:
            # Blind walkers cannot give way: far from the recorded meeting.
            assert agent["ade"] > 0.5 and "fde" in agent
