"""Replay viewer figures: page size, time to the first drawn frame, and frames per second
while playing, in headless Chromium (Debian's /usr/bin/chromium), for a run folder's
replay.html.

    python benches/browser/replay_viewer.py DIR [--seconds 5] [--speed 8] [--at 0.4]

Make DIR with `ipgsim run orca_circle --out DIR` (250 agents, 4058 frames). Needs
playwright (`pip install playwright`; no `playwright install`: it drives Debian's
Chromium).
"""

import argparse
import os
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", type=Path)
    ap.add_argument("--seconds", type=float, default=5.0, help="how long to play")
    ap.add_argument("--speed", type=float, default=8.0, help="playback speed")
    ap.add_argument("--at", type=float, default=0.4, help="start at this fraction of the episode")
    a = ap.parse_args()
    page_path = (a.dir / "replay.html") if a.dir.is_dir() else a.dir
    size = page_path.stat().st_size
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=os.environ.get("IPGSIM_CHROMIUM", "/usr/bin/chromium"),
                              headless=True, args=ARGS)
        page = b.new_page(viewport={"width": 1400, "height": 820})
        t0 = time.perf_counter()
        page.goto(page_path.resolve().as_uri())
        page.wait_for_function("window.ipgsimReplay && (window.ipgsimReplay.error || window.ipgsimReplay.frames() > 0)")
        page.evaluate("window.ipgsimReplay.ready")
        ready = time.perf_counter() - t0
        err = page.evaluate("window.ipgsimReplay.error")
        if err:
            raise SystemExit(f"the page failed: {err}")
        frames = page.evaluate("window.ipgsimReplay.frames()")
        page.evaluate(f"window.ipgsimReplay.seek(Math.floor({a.at} * window.ipgsimReplay.frames()))")
        page.evaluate(f"window.ipgsimReplay.setSpeed({a.speed})")
        page.evaluate("window.ipgsimReplay.play()")
        samples = []
        end = time.perf_counter() + a.seconds
        while time.perf_counter() < end:
            time.sleep(0.5)
            samples.append(page.evaluate("window.ipgsimReplay.fps()"))
        perf = page.evaluate("window.ipgsimReplay.perf()")
        b.close()
    fps = sorted(samples[1:] or samples)
    print(f"{page_path}: {size / 1e6:.2f} MB, {frames} frames x {perf['agents']} agents")
    print(f"ready (navigation to first frame drawn): {ready:.2f} s; decode {perf['decodeMs']:.0f} ms, parse {perf['parseMs']:.0f} ms")
    print(f"playing at {a.speed}x from {a.at:.0%}: {fps[0]:.1f}-{fps[-1]:.1f} fps (median {fps[len(fps) // 2]:.1f}); "
          f"draw {perf['drawMsAvg']:.2f} ms mean, {perf['drawMsMax']:.2f} ms max")


if __name__ == "__main__":
    main()
