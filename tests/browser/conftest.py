"""Fixtures for the replay viewer's browser tests.

The tests drive Debian's Chromium (or $IPGSIM_CHROMIUM) through Python playwright and
open replays written by the real binary ($IPGSIM_BIN, default target/debug/ipgsim).
A missing binary, browser or playwright skips the tests, unless IPGSIM_REQUIRE_BROWSER
is set, when it fails them.

Screenshots go to $IPGSIM_SCREENSHOT_DIR if set, else to a pytest temporary folder;
their paths are printed (run pytest with -s to see them).
"""

import base64
import gzip
import json
import os
import re
import struct
import subprocess
import sys
import zlib
from array import array
from pathlib import Path
from types import SimpleNamespace

import pytest

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("IPGSIM_CHROMIUM", "/usr/bin/chromium")
BIN = os.environ.get("IPGSIM_BIN", str(REPO / "target" / "debug" / "ipgsim"))
REQUIRE = bool(os.environ.get("IPGSIM_REQUIRE_BROWSER"))
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1400, "height": 820}


def _missing(reason):
    if REQUIRE:
        pytest.fail(reason + " (IPGSIM_REQUIRE_BROWSER is set)", pytrace=False)
    pytest.skip(reason)


# ---------------------------------------------------------------- replays


@pytest.fixture(scope="session")
def ipgsim_bin():
    if not (os.path.isfile(BIN) and os.access(BIN, os.X_OK)):
        _missing(f"ipgsim binary not found at {BIN} (build it, or set IPGSIM_BIN)")
    return BIN


def run_ipgsim(binary, out_dir, *args):
    cmd = [binary, "run", *args, "--out", str(out_dir)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    page = Path(out_dir) / "replay.html"
    assert page.is_file(), f"{' '.join(cmd)} wrote no replay.html; it wrote {sorted(os.listdir(out_dir))}"
    return page


@pytest.fixture(scope="session")
def hallway_replay(ipgsim_bin, tmp_path_factory):
    """ipg_hallway with plans recorded: (path, decoded replay)."""
    page = run_ipgsim(ipgsim_bin, tmp_path_factory.mktemp("hallway"), "ipg_hallway", "--record", "plans")
    return page, read_replay(page)


@pytest.fixture(scope="session")
def circle_replay(ipgsim_bin, tmp_path_factory):
    """orca_circle (250 agents), 600 steps, no plans: (path, decoded replay)."""
    page = run_ipgsim(ipgsim_bin, tmp_path_factory.mktemp("circle"), "orca_circle", "--steps", "600")
    return page, read_replay(page)


class Replay:
    """A replay decoded in pure Python, independently of the viewer."""

    def __init__(self, meta, tensors):
        self.meta, self.t = meta, tensors
        self.A = len(meta["agents"])
        self.F = meta["steps"] + 1

    def state(self, k, i):
        """(x, y, theta, v) of agent i at frame k: running sums of states_delta / scale."""
        if not hasattr(self, "_cols"):
            d, A, F = self.t["states_delta"], self.A, self.F
            scale = self.meta["state_scale"]
            cols = []
            for c in range(4):
                per_agent = []
                for a in range(A):
                    q, acc = 0, []
                    for f in range(F):
                        q += d[(c * A + a) * F + f]
                        acc.append(q / scale[c])
                    per_agent.append(acc)
                cols.append(per_agent)
            self._cols = cols
        return tuple(self._cols[c][i][k] for c in range(4))

    def status(self, k, i):
        return self.t["status"][k * self.A + i]

    def present(self, k):
        return sum(1 for i in range(self.A) if self.status(k, i) != 3)

    def plan_records(self):
        """(record index, step, agent) of every plan record."""
        if "plan_step" not in self.t:
            return []
        return list(zip(range(len(self.t["plan_step"])), self.t["plan_step"], self.t["plan_agent"]))

    def predictions(self, r):
        off = self.t["plan_pred_offsets"]
        return off[r + 1] - off[r]


_TYPECODES = {"F32": "f", "U8": "B", "U16": "H", "U32": "I", "I32": "i"}


def read_replay(page_path):
    html = Path(page_path).read_text()
    m = re.search(r'<script type="application/octet-stream" id="replay-data">([^<]*)</script>', html)
    assert m, "replay.html has no replay-data script"
    raw = gzip.decompress(base64.b64decode(m.group(1).strip(), validate=True))
    n = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8:8 + n])
    meta = json.loads(header["__metadata__"]["replay"])
    tensors = {}
    for name, t in header.items():
        if name == "__metadata__":
            continue
        b, e = t["data_offsets"]
        a = array(_TYPECODES[t["dtype"]])
        assert a.itemsize == {"f": 4, "B": 1, "H": 2, "I": 4, "i": 4}[a.typecode]
        a.frombytes(raw[8 + n + b:8 + n + e])
        if sys.byteorder != "little":
            a.byteswap()
        tensors[name] = a
    return Replay(meta, tensors)


# ---------------------------------------------------------------- browser


@pytest.fixture(scope="session")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("python playwright is not installed (pip install playwright)")
    if not os.path.isfile(CHROMIUM):
        _missing(f"chromium not found at {CHROMIUM} (apt-get install chromium, or set IPGSIM_CHROMIUM)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
        yield b
        b.close()


class Viewer:
    """One open replay page; collects console errors/warnings and page errors."""

    def __init__(self, page):
        self.page = page
        self.problems = []
        page.on("console", self._console)
        page.on("pageerror", lambda e: self.problems.append(f"pageerror: {e}"))

    def _console(self, msg):
        if msg.type in ("error", "warning"):
            self.problems.append(f"console {msg.type}: {msg.text}")

    def open(self, path, wait=True):
        self.page.goto(Path(path).resolve().as_uri())
        if wait:
            err = self.page.evaluate("window.ipgsimReplay.ready.then(() => null, e => String(e))")
            assert err is None, f"viewer failed to load: {err}"
        return self

    def js(self, expr, arg=None):
        return self.page.evaluate(expr, arg) if arg is not None else self.page.evaluate(expr)

    def hook(self, call):
        return self.page.evaluate("window.ipgsimReplay." + call)

    def canvas_png(self):
        return self.page.locator("#view").screenshot()


@pytest.fixture
def viewer(browser):
    """Opens pages; at the end asserts none of them logged an error or warning."""
    opened = []

    def make():
        page = browser.new_page(viewport=VIEWPORT)
        v = Viewer(page)
        opened.append(v)
        return v

    yield make
    problems = [p for v in opened for p in v.problems]
    for v in opened:
        v.page.close()
    assert not problems, "console errors/warnings:\n" + "\n".join(problems)


@pytest.fixture(scope="session")
def shots(tmp_path_factory):
    d = os.environ.get("IPGSIM_SCREENSHOT_DIR")
    d = Path(d) if d else tmp_path_factory.mktemp("screenshots")
    d.mkdir(parents=True, exist_ok=True)
    return d


# ---------------------------------------------------------------- PNG


@pytest.fixture(scope="session")
def png():
    """The PNG helpers below, as a fixture (tests import nothing from conftest by name)."""
    return SimpleNamespace(read=read_png, changed_in_box=changed_in_box)



def read_png(data):
    """(width, height, channels, pixel bytes) of an 8-bit RGB/RGBA non-interlaced PNG."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat = 8, []
    while pos < len(data):
        n, = struct.unpack(">I", data[pos:pos + 4])
        typ, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if typ == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0, (depth, ctype, interlace)
            bpp = 3 if ctype == 2 else 4
        elif typ == b"IDAT":
            idat.append(body)
        elif typ == b"IEND":
            break
    raw = zlib.decompress(b"".join(idat))
    stride = w * bpp
    out = bytearray(h * stride)
    prev = bytearray(stride)
    i = 0
    for y in range(h):
        f = raw[i]
        line = bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        if f == 1:
            for x in range(bpp, stride):
                line[x] = (line[x] + line[x - bpp]) & 255
        elif f == 2:
            for x in range(stride):
                line[x] = (line[x] + prev[x]) & 255
        elif f == 3:
            for x in range(stride):
                line[x] = (line[x] + (((line[x - bpp] if x >= bpp else 0) + prev[x]) >> 1)) & 255
        elif f == 4:
            for x in range(stride):
                a = line[x - bpp] if x >= bpp else 0
                b, c = prev[x], (prev[x - bpp] if x >= bpp else 0)
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out[y * stride:(y + 1) * stride] = line
        prev = line
    return w, h, bpp, bytes(out)


def changed_in_box(img_a, img_b, cx, cy, half):
    """Pixels that differ between two decoded PNGs of equal size inside a box around (cx, cy)."""
    w, h, bpp, a = img_a
    w2, h2, bpp2, b = img_b
    assert (w, h, bpp) == (w2, h2, bpp2)
    n = 0
    for y in range(max(0, int(cy - half)), min(h, int(cy + half) + 1)):
        for x in range(max(0, int(cx - half)), min(w, int(cx + half) + 1)):
            o = (y * w + x) * bpp
            if a[o:o + 3] != b[o:o + 3]:
                n += 1
    return n
