"""Browser tests of the replay viewer (replay.html) that `ipgsim run` writes.

Every test opens a real replay in headless Chromium and fails on any console error or
warning (see the `viewer` fixture). Run: pytest tests/browser -s (prints screenshot paths).
"""

import math
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def step_text(v):
    return v.page.locator("#step").inner_text()


def first_ipg_plan(rep):
    """(step, agent, record) of the first plan an IPG agent made with at least one prediction."""
    ipg = {a["id"] for a in rep.meta["agents"] if a["planner"] == "ipg"}
    for r, k, a in rep.plan_records():
        if a in ipg and rep.predictions(r) >= 1 and k > 0:
            return k, a, r
    pytest.fail("the hallway replay has no IPG plan with predictions")


# ------------------------------------------------------------------ loading and drawing


def test_loads_and_draws_every_present_agent(viewer, hallway_replay):
    path, rep = hallway_replay
    v = viewer().open(path)
    assert v.hook("error") is None
    assert v.hook("frames()") == rep.F
    assert step_text(v) == "0"
    assert v.page.locator("#overlay").is_hidden(), "the loading overlay still covers the view"
    header = v.page.locator("header").inner_text()
    for word in (rep.meta["scene"], rep.meta["source"], rep.meta["end_reason"]):
        assert word in header
    for k in sorted({0, 1, rep.F // 3, rep.F // 2, rep.F - 1}):
        v.hook(f"seek({k})")
        assert v.hook("frame()") == k
        assert step_text(v) == str(k)
        assert v.hook("agentsDrawn()") == rep.present(k), f"frame {k}"
    # the agent list names every agent
    options = v.page.locator("#agent-select option").all_inner_texts()
    for a in rep.meta["agents"]:
        assert any(a["name"] in o for o in options), a["name"]


def test_playing_advances_the_step_and_moves_agents(png, viewer, hallway_replay):
    path, rep = hallway_replay
    v = viewer().open(path)
    v.hook("seek(0)")
    before = png.read(v.canvas_png())
    v.page.click("#play")
    assert v.hook("playing()")
    v.page.wait_for_function("window.ipgsimReplay.frame() >= 15", timeout=15000)
    v.page.click("#play")
    assert not v.hook("playing()")
    k = v.hook("frame()")
    assert k >= 15 and step_text(v) == str(k)
    moved = [i for i in range(rep.A)
             if math.dist(rep.state(0, i)[:2], rep.state(k, i)[:2]) > 0.05 and rep.status(k, i) != 3]
    assert moved, f"no agent moved between frames 0 and {k} in the data"
    after = png.read(v.canvas_png())
    assert before[3] != after[3], "the canvas did not change while playing"
    # the pixels changed where a moving agent started
    x, y = v.hook(f"seek(0) || ipgsimReplay.toScreen({moved[0]})")
    v.hook(f"seek({k})")
    assert png.changed_in_box(before, after, x, y, 4) > 0


def test_play_stops_at_the_last_frame(viewer, hallway_replay):
    path, rep = hallway_replay
    v = viewer().open(path)
    v.hook(f"seek({rep.F - 4})")
    v.hook("play()")
    v.page.wait_for_function("!window.ipgsimReplay.playing()", timeout=10000)
    assert v.hook("frame()") == rep.F - 1
    assert step_text(v) == str(rep.F - 1)


# ------------------------------------------------------------------ plans


def test_selecting_an_ipg_agent_shows_its_plan(viewer, hallway_replay, shots):
    path, rep = hallway_replay
    assert rep.meta["has_plans"], "--record plans wrote a replay without plans"
    k, agent, r = first_ipg_plan(rep)
    v = viewer().open(path)
    v.hook(f"seek({k})")
    assert not v.hook("planShown()"), "a plan is drawn with nothing selected"
    # select by clicking the agent's body on the canvas
    x, y = v.hook(f"toScreen({agent})")
    box = v.page.locator("#view").bounding_box()
    v.page.mouse.click(box["x"] + x, box["y"] + y)
    assert v.hook("selected()") == agent, "clicking the agent did not select it"
    assert v.hook("planShown()")
    assert v.hook("predictionsShown()") == rep.predictions(r) >= 1
    details = v.page.locator("#details").inner_text()
    name = rep.meta["agents"][agent]["name"]
    for word in (name, "ipg", "cost", "d_safe", "speed", "status"):
        assert word in details, f"{word!r} not in the details panel:\n{details}"
    assert v.page.locator("#agent-select").input_value() == str(agent)
    v.page.screenshot(path=str(shots / "hallway_plan.png"))
    print("screenshot:", shots / "hallway_plan.png")
    # the plots are drawn: clicking the speed plot seeks
    plot = v.page.locator("#plot-speed")
    assert plot.is_visible()
    pb = plot.bounding_box()
    v.page.mouse.click(pb["x"] + pb["width"] - 10, pb["y"] + pb["height"] / 2)
    assert v.hook("frame()") > rep.F // 2, "clicking near the plot's end did not seek there"
    # deselect from the list; then no plan is drawn
    v.page.select_option("#agent-select", "")
    assert v.hook("selected()") is None and not v.hook("planShown()")
    # select from the list
    v.page.select_option("#agent-select", str(agent))
    v.hook(f"seek({k})")
    assert v.hook("selected()") == agent and v.hook("planShown()")


def test_replay_without_plans_says_how_to_record_them(viewer, circle_replay):
    path, rep = circle_replay
    assert not rep.meta["has_plans"]
    v = viewer().open(path)
    v.hook("select(0)")
    v.hook("seek(5)")
    assert not v.hook("planShown()") and v.hook("predictionsShown()") == 0
    details = v.page.locator("#details").inner_text()
    assert "not recorded" in details and "--record plans" in details, details


# ------------------------------------------------------------------ screenshots


def test_screenshots_differ_where_agents_moved_and_repeat_exactly(png, viewer, hallway_replay, shots):
    path, rep = hallway_replay
    v = viewer().open(path)
    k = min(rep.F - 1, 40)
    v.hook("seek(0)")
    p0 = v.canvas_png()
    xy0 = [v.hook(f"toScreen({i})") for i in range(rep.A)]
    v.hook(f"seek({k})")
    pk = v.canvas_png()
    v.hook("seek(0)")
    p0_again = v.canvas_png()
    (shots / "hallway_step0.png").write_bytes(p0)
    (shots / f"hallway_step{k}.png").write_bytes(pk)
    print("screenshots:", shots / "hallway_step0.png", shots / f"hallway_step{k}.png")
    a, b, a2 = png.read(p0), png.read(pk), png.read(p0_again)
    assert a[3] == a2[3], "two screenshots of the same step differ"
    assert a[3] != b[3], f"screenshots of steps 0 and {k} are identical"
    for i in range(rep.A):
        if math.dist(rep.state(0, i)[:2], rep.state(k, i)[:2]) > 0.2:
            assert png.changed_in_box(a, b, *xy0[i], 3) > 0, f"agent {i} moved but its start looks the same"


# ------------------------------------------------------------------ controls


def test_keyboard_and_buttons(viewer, hallway_replay):
    path, rep = hallway_replay
    v = viewer().open(path)
    kb = v.page.keyboard
    v.page.locator("#view").focus()
    kb.press("ArrowRight")
    assert v.hook("frame()") == 1
    kb.press("Shift+ArrowRight")
    assert v.hook("frame()") == 11 and step_text(v) == "11"
    kb.press("Shift+ArrowLeft")
    kb.press("ArrowLeft")
    assert v.hook("frame()") == 0
    kb.press("End")
    assert v.hook("frame()") == rep.F - 1
    kb.press("Home")
    assert v.hook("frame()") == 0
    v.page.click("#step-forward")
    v.page.click("#step-forward")
    v.page.click("#step-back")
    assert v.hook("frame()") == 1
    # space toggles playback, also while a button has the focus (no double toggle)
    v.page.locator("#play").focus()
    kb.press(" ")
    assert v.hook("playing()")
    kb.press(" ")
    assert not v.hook("playing()")
    assert v.page.locator("#speed").input_value() == "1"
    kb.press("+")
    assert v.page.locator("#speed").input_value() == "2"
    kb.press("-")
    kb.press("-")
    assert v.page.locator("#speed").input_value() == "0.5"
    names = v.page.locator("#names").get_attribute("aria-pressed")
    kb.press("n")
    assert v.page.locator("#names").get_attribute("aria-pressed") != names
    # the timeline seeks
    v.page.locator("#timeline").fill(str(rep.F // 2))
    assert v.hook("frame()") == rep.F // 2 and step_text(v) == str(rep.F // 2)
    # the timeline carries a mark per event
    assert v.page.locator("#ticks").is_visible()
    t = v.page.locator("#time").inner_text()
    assert t.endswith(" s") and "/" in t


def test_zoom_pan_and_fit(png, viewer, hallway_replay):
    path, rep = hallway_replay
    v = viewer().open(path)
    fitted = v.canvas_png()
    box = v.page.locator("#view").bounding_box()
    v.page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    v.page.mouse.wheel(0, -400)
    v.page.wait_for_timeout(100)
    zoomed = v.canvas_png()
    assert zoomed != fitted, "the wheel did not zoom"
    v.page.mouse.move(box["x"] + 200, box["y"] + 200)
    v.page.mouse.down()
    v.page.mouse.move(box["x"] + 300, box["y"] + 260, steps=5)
    v.page.mouse.up()
    assert v.hook("selected()") is None, "a drag selected an agent"
    assert v.canvas_png() != zoomed, "dragging did not pan"
    v.page.click("#fit")
    assert png.read(v.canvas_png())[3] == png.read(fitted)[3], "fit did not return to the fitted view"


# ------------------------------------------------------------------ failures


def test_corrupt_data_shows_a_message(viewer, hallway_replay, tmp_path):
    path, _ = hallway_replay
    html = Path(path).read_text()
    start = html.index('id="replay-data">') + len('id="replay-data">')
    end = html.index("</script>", start)
    bad = tmp_path / "corrupt.html"
    bad.write_text(html[:start] + "H4sIAAAAAAAAA0tMSgYAAAD//w==" + html[end:])
    v = viewer().open(bad, wait=False)
    v.page.wait_for_function("window.ipgsimReplay && window.ipgsimReplay.error !== null", timeout=10000)
    assert v.page.locator("#overlay").is_visible()
    text = v.page.locator("#overlay").inner_text()
    assert "Could not load" in text, text
    # the bare template says what it is
    v2 = viewer().open(REPO / "src" / "output" / "replay" / "viewer.html", wait=False)
    v2.page.wait_for_function("window.ipgsimReplay && window.ipgsimReplay.error !== null", timeout=10000)
    assert "template" in v2.page.locator("#overlay").inner_text()


# ------------------------------------------------------------------ performance


def test_orca_circle_plays_at_30_fps(viewer, circle_replay, shots):
    path, rep = circle_replay
    v = viewer()
    t0 = time.monotonic()
    v.open(path)
    load_s = time.monotonic() - t0
    perf = v.hook("perf()")
    assert v.hook("agentsDrawn()") == rep.present(0) == rep.A
    # late in the run: agents crowd together and collision marks have piled up
    late = max(0, rep.F - 140)
    v.hook(f"seek({late})")
    assert v.hook("agentsDrawn()") == rep.present(late)
    v.hook("setSpeed(4)")
    v.hook("play()")
    k0 = v.hook("frame()")
    v.page.wait_for_timeout(4000)
    fps = v.hook("fps()")
    k1 = v.hook("frame()")
    assert v.hook("playing()"), "playback stopped early"
    v.hook("pause()")
    perf = v.hook("perf()")
    v.page.screenshot(path=str(shots / "orca_circle.png"))
    print(f"\norca_circle: {rep.A} agents x {rep.F} frames; page load {load_s:.2f} s "
          f"(viewer ready after {perf['loadMs']:.0f} ms, decode {perf['decodeMs']:.0f} ms); "
          f"{fps:.1f} fps while playing; mean draw {perf['drawMsAvg']:.2f} ms; "
          f"frames {k0}->{k1}; screenshot {shots / 'orca_circle.png'}")
    assert k1 > k0, "playing did not advance"
    assert fps >= 30, f"orca_circle ({rep.A} agents x {rep.F} frames) played at {fps:.1f} fps (< 30)"
    assert load_s < 10, f"loading took {load_s:.1f} s"
