"""``ipgsim/_ipgsim.pyi`` describes the extension module as it is: the same names, the
same classes with the same members, the same parameters; and ``ipgsim/__init__.py``
re-exports only what the stub declares."""

from __future__ import annotations

import ast
import importlib.util
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import ipgsim
from ipgsim import _ipgsim

STUB = Path(ipgsim.__file__).with_name("_ipgsim.pyi")


def _stub_tree() -> ast.Module:
    return ast.parse(STUB.read_text(), filename=str(STUB))


def _stub_top_level() -> dict:
    """Top-level public names of the stub -> their AST node."""
    names = {}
    for node in _stub_tree().body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            names[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names[node.target.id] = node
        elif isinstance(node, ast.Assign):
            for t in node.targets:
                if isinstance(t, ast.Name):
                    names[t.id] = node
    return {k: v for k, v in names.items() if not k.startswith("_") or k == "__version__"}


def _runtime_public(obj) -> set:
    return {n for n in dir(obj) if not n.startswith("_")}


def test_stub_parses_and_declares_every_runtime_name():
    stub = _stub_top_level()
    runtime = _runtime_public(_ipgsim) | {"__version__"}
    assert runtime - set(stub) == set(), "names of the extension missing from the stub"
    assert set(stub) - runtime - {"__all__"} == set(), "names in the stub the extension lacks"


def test_stub_all_matches_runtime_all():
    for node in _stub_tree().body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            declared = set(ast.literal_eval(node.value))
            break
    else:
        pytest.fail("the stub has no __all__")
    assert declared == set(_ipgsim.__all__)


def test_package_reexports_are_in_the_stub():
    stub = _stub_top_level()
    for name in ipgsim.__all__:
        if name == "envs":
            continue
        assert name in stub, f"ipgsim.{name} is re-exported but not declared in the stub"
        assert getattr(ipgsim, name) is getattr(_ipgsim, name)


@pytest.mark.parametrize("cls", ["Scene", "Simulation", "BatchCore", "Evaluation", "RecordsFolder"])
def test_stub_class_members_match_runtime(cls):
    node = _stub_top_level()[cls]
    assert isinstance(node, ast.ClassDef)
    declared = {
        n.name
        for n in node.body
        if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")
    }
    runtime = _runtime_public(getattr(_ipgsim, cls))
    assert declared == runtime


def _stub_params(fn: ast.FunctionDef) -> list:
    a = fn.args
    names = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
    return [n for n in names if n not in ("self", "cls")]


@pytest.mark.parametrize(
    "owner,name",
    [
        (None, "sample"),
        (None, "evaluate"),
        (None, "builtin_scenes"),
        (None, "builtin_profiles"),
        ("Scene", "load"),
        ("Scene", "from_yaml"),
        ("Scene", "sample"),
        ("Simulation", "step"),
        ("Simulation", "set_control"),
        ("Simulation", "observed"),
        ("Simulation", "last_plan"),
        ("BatchCore", "reset"),
        ("BatchCore", "step"),
        ("BatchCore", "render"),
        ("BatchCore", "__new__"),
        ("Simulation", "__new__"),
        ("Evaluation", "__new__"),
        ("Evaluation", "from_bundle"),
        ("Evaluation", "run"),
        ("RecordsFolder", "append"),
    ],
)
def test_stub_signatures_match_runtime(owner, name):
    top = _stub_top_level()
    if owner is None:
        fn = top[name]
        runtime = getattr(_ipgsim, name)
    else:
        fn = next(
            n for n in top[owner].body if isinstance(n, ast.FunctionDef) and n.name == name
        )
        runtime = getattr(_ipgsim, owner)
        if name != "__new__":  # a class's own signature is its constructor's
            runtime = getattr(runtime, name)
    sig = inspect.signature(runtime)
    runtime_params = [p for p in sig.parameters if p not in ("self", "cls", "py")]
    assert _stub_params(fn) == runtime_params
    kwonly_stub = [p.arg for p in fn.args.kwonlyargs]
    kwonly_runtime = [
        n for n, p in sig.parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY
    ]
    assert kwonly_stub == kwonly_runtime


def test_every_stub_entry_has_a_docstring():
    missing = []
    for node in ast.walk(_stub_tree()):
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)) and not node.name.startswith("_"):
            if ast.get_docstring(node) is None:
                missing.append(node.name)
    assert missing == []


def test_mypy_stubtest_passes(tmp_path):
    """The authoritative check, where mypy is installed."""
    if importlib.util.find_spec("mypy") is None:
        pytest.skip("mypy is not installed")
    (tmp_path / "none.ini").write_text("[mypy]\n")  # not the user's configuration
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "--mypy-config-file", str(tmp_path / "none.ini"), "ipgsim._ipgsim"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,  # mypy's cache goes there, not into the source tree
    )
    assert r.returncode == 0, r.stdout + r.stderr
