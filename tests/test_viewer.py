"""Meshcat viewer: the exported page's commands, a real headless Chromium, and bad result files."""

from __future__ import annotations

import base64
import dataclasses
import hashlib
import io
import json
import math
import os
import re
import subprocess
import sys
import urllib.request
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from pusupu.description.params import load_params
from pusupu.description.robot import Robot
from pusupu.description.urdf import repo_urdf_dir, urdf_text
from pusupu.errors import InputError
from pusupu.visualization import (
    ResultFileError,
    RobotMismatchError,
    animate,
    export_html,
    load_result,
    robot_fingerprint,
    serve,
)
from pusupu.visualization.animation import (
    ARROW_FULL_WIDTH_LENGTH,
    ARROW_MAX_LENGTH,
    COLOR_STOPS,
    DEVIATION_STOPS,
    FORCE_BRANCH,
    FORCES_NODE,
    GRAVITY_NODE,
    ROBOT_NODE,
    TRACE_NODE,
    magnitude_colors,
)
from pusupu.visualization.static_html import COMMANDS_VAR

POS_TOL = 1e-5  # [m] the page stores float32 values
TIME_TOL = 1e-6  # [s]
FPS, TIME_SCALE = 24.0, 0.5
SHAPE_TAGS = {"box": "BoxGeometry", "cylinder": "CylinderGeometry", "sphere": "SphereGeometry"}

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--no-first-run", "--disable-component-update", "--disable-sync",
                  "--disable-quic", "--enable-unsafe-swiftshader", "--window-size=1400,900")
DIFF_LEVEL = 40  # [0-765] summed RGB difference that counts a pixel as changed
MIN_COLOUR_DISTANCE = 0.25  # [-] RGB (0-1) distance of an arrow colour from any robot colour


def synthetic_forces(t: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Seeded smooth slider forces (N, 6) [N]: an 'actual' series and a biased 'theory' one."""
    rng = np.random.default_rng(seed)
    freq, phase = rng.uniform(0.3, 1.5, 6), rng.uniform(0, 2 * np.pi, 6)
    actual = 150.0 + 250.0 * np.sin(2 * np.pi * freq * t[:, None] + phase)
    return actual, 0.8 * actual - 30.0


def decode_page(html: str) -> list[dict]:
    """The meshcat commands embedded in an exported page, msgpack-decoded."""
    import umsgpack

    m = re.search(rf"var {COMMANDS_VAR} = (\[.*?\]);", html, re.S)
    assert m is not None, "the page holds no command array"
    return [umsgpack.unpackb(base64.b64decode(s)) for s in json.loads(m.group(1))]


def urdf_visuals(robot: Robot) -> dict[str, list[str]]:
    """Per link of the URDF, the geometry tag of each of its visuals, in order."""
    root = ET.fromstring(urdf_text(robot))
    return {link.get("name"): [next(iter(v.find("geometry"))).tag for v in link.findall("visual")]
            for link in root.findall("link") if link.findall("visual")}


def expected_frames(t: np.ndarray, fps: float, time_scale: float) -> tuple[int, float]:
    """Frame count and playback duration [s] of a trajectory at ``fps`` and ``time_scale``."""
    duration = (t[-1] - t[0]) / time_scale
    return math.ceil(duration * fps - 1e-9) + 1, duration


def interp_rows(x: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(x, t, y[:, j]) for j in range(y.shape[1])], axis=1)


@pytest.fixture(scope="module")
def forces(reference):
    return synthetic_forces(reference.t, seed=7)


@pytest.fixture(scope="module")
def exported(robot, reference, forces, tmp_path_factory):
    path = tmp_path_factory.mktemp("viewer") / "reference.html"
    info = export_html(robot, reference.t, reference.pose, *forces, fps=FPS,
                       time_scale=TIME_SCALE, path=path)
    return info, path.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def commands(exported):
    return decode_page(exported[1])


# ----------------------------------------------------------------------------- decode (no browser)
def test_page_contains_every_urdf_visual(robot, commands):
    """Every visual of every URDF link is a set_object of the URDF's shape in the page."""
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    for link, tags in urdf_visuals(robot).items():
        for j, tag in enumerate(tags):
            path = f"/meshcat/{ROBOT_NODE}/visuals/{link}_{j}"
            assert path in objects, f"{link} visual {j} missing"
            geometry = objects[path]["object"]["geometries"][0]
            assert geometry["type"] == SHAPE_TAGS[tag], path


def test_animation_frames_and_duration_match_trajectory(robot, reference, exported, commands):
    """The animation has ceil(T fps / scale) + 1 frames and lasts (t_end - t_0) / scale seconds."""
    info, _ = exported
    n, duration = expected_frames(reference.t, FPS, TIME_SCALE)
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert commands[-1] is anim, "the animation must come after the bodies it moves"
    clips = [a["clip"] for a in anim["animations"]]
    assert {c["fps"] for c in clips} == {FPS}
    keys = [[k["time"] for k in tr["keys"]] for c in clips for tr in c["tracks"]]
    assert {len(k) for k in keys} == {n}
    assert max(k[-1] for k in keys) / FPS == pytest.approx(duration, abs=TIME_TOL)
    assert (info.frames, info.duration_s) == (n, pytest.approx(duration, abs=TIME_TOL))
    assert info.size_bytes == info.path.stat().st_size
    animated = {a["path"] for a in anim["animations"]}
    for link, tags in urdf_visuals(robot).items():
        if link != "base":  # the fixed base carries no track
            assert all(f"/meshcat/{ROBOT_NODE}/visuals/{link}_{j}" in animated
                       for j in range(len(tags)))


def _track(commands: list[dict], path: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    (clip,) = [a["clip"] for a in anim["animations"] if a["path"] == path]
    (track,) = [tr for tr in clip["tracks"] if tr["name"] == name]
    return (np.array([k["time"] for k in track["keys"]]) / clip["fps"],
            np.array([k["value"] for k in track["keys"]]))


def test_platform_track_follows_the_poses(reference, commands):
    """The drawn platform is at the trajectory's (x, y, z) at each frame's simulated time."""
    play, pos = _track(commands, f"/meshcat/{ROBOT_NODE}/visuals/platform_0", ".position")
    sim = reference.t[0] + play * TIME_SCALE
    np.testing.assert_allclose(pos, interp_rows(sim, reference.t, reference.pose[:, :3]),
                               atol=POS_TOL)


def test_force_arrows_scale_with_the_forces(reference, forces, commands):
    """Each total arrow is its force times one scale mapping the largest |force| to max."""
    f_max = max(np.abs(f).max() for f in forces)
    for kind, f in zip(("actual", "theory"), forces, strict=True):
        for i in range(6):
            path = f"/meshcat/{FORCES_NODE}/total/{kind}/slider_{i + 1}/<object>"
            play, scale = _track(commands, path, ".scale")
            expect = np.interp(reference.t[0] + play * TIME_SCALE, reference.t, f[:, i])
            np.testing.assert_allclose(scale[:, 2], expect * ARROW_MAX_LENGTH / f_max,
                                       atol=1e-3 * ARROW_MAX_LENGTH)
            _, rgb = _track(commands, path, ".material.color")
            assert rgb.shape == (play.shape[0], 3)


def test_deviation_arrows_have_their_own_scale(reference, forces, commands):
    """Each deviation arrow is (actual - theory) times one scale mapping its largest |.| to max."""
    n, duration = expected_frames(reference.t, FPS, TIME_SCALE)
    frames = np.minimum(np.arange(n) / FPS, duration)  # playback time of each frame [s]
    sim = reference.t[0] + frames * TIME_SCALE
    dev = interp_rows(sim, reference.t, forces[0] - forces[1])  # at the frames drawn
    scale = ARROW_MAX_LENGTH / np.abs(dev).max()
    for i in range(6):
        play, z = _track(commands, f"/meshcat/{FORCES_NODE}/deviation/slider_{i + 1}/<object>",
                         ".scale")
        np.testing.assert_allclose(play, frames, atol=TIME_TOL)
        np.testing.assert_allclose(z[:, 2], dev[:, i] * scale, atol=1e-4 * ARROW_MAX_LENGTH)
    shown = {c["path"]: c["value"] for c in commands if c["type"] == "set_property"
             and c["property"] == "visible" and c["path"].startswith(f"/meshcat/{FORCES_NODE}/")}
    assert shown == {f"/meshcat/{FORCES_NODE}/deviation": True,
                     f"/meshcat/{FORCES_NODE}/total": False}


def test_arrow_colours_are_none_of_the_robots(robot):
    """Every colour of both arrow maps is at least MIN_COLOUR_DISTANCE from each robot colour."""
    materials = ET.fromstring(urdf_text(robot)).iter("color")
    robot_rgb = np.array([[float(x) for x in c.get("rgba").split()[:3]] for c in materials])
    assert len(robot_rgb) >= 5
    for stops in (COLOR_STOPS, DEVIATION_STOPS):
        arrows = magnitude_colors(np.linspace(0.0, 1.0, 41), stops)
        distance = np.linalg.norm(arrows[:, None, :] - robot_rgb[None, :, :], axis=2)
        assert distance.min() >= MIN_COLOUR_DISTANCE, (stops, distance.min())


def test_zero_force_draws_no_arrow(robot, reference):
    """An arrow of zero force is scaled to a point (no disc); a long one has its full width."""
    n = 40
    actual = np.zeros((n, 6))
    actual[:, 0] = np.linspace(0.0, 100.0, n)  # branch 1 ramps from zero; the others stay zero
    anim = animate(robot, reference.t[:n], reference.pose[:n], actual, actual, fps=FPS)
    commands = [c.lower() for c in anim.commands]
    for i, full in ((0, True), (3, False)):
        _, scale = _track(commands, f"/meshcat/{FORCES_NODE}/total/actual/slider_{i + 1}"
                          "/<object>", ".scale")
        assert np.all(scale[:, 0] <= 1.0) and np.all(scale[:, 0] == scale[:, 1])
        if full:
            assert scale[0, 0] < 1e-3 and scale[-1, 0] == 1.0  # zero first, the largest last
            z = np.abs(scale[:, 2])
            short = (z < ARROW_FULL_WIDTH_LENGTH) & (z > 1e-3)  # the zero frame is clamped
            np.testing.assert_allclose(scale[short, 0], z[short] / ARROW_FULL_WIDTH_LENGTH,
                                       rtol=1e-5)
        else:
            assert np.all(scale[:, 0] < 1e-3), "a zero force must not show a disc"


def test_page_names_the_run_and_controller_and_has_a_clock_and_branch_numbers(robot,
                                                                               reference,
                                                                               tmp_path):
    """The exported page states its run and controller, a time readout and six branch labels."""
    path = tmp_path / "named.html"
    export_html(robot, reference.t[:30], reference.pose[:30], path=path, run="run-42.npz",
                controller="force-PI")
    page = path.read_text(encoding="utf-8")
    assert "run: run-42.npz" in page and "controller: force-PI" in page
    assert 'id="pusupu-time"' in page
    labels = re.findall(r'data-branch="(\d)">([^<]+)<', page)
    assert [int(b) for b, _ in labels] == list(range(1, 7))
    assert dict(labels)[str(FORCE_BRANCH)] == f"{FORCE_BRANCH} force"


def test_scene_cues_axes_hidden_gravity_and_path_on_top(commands):
    """World axes and grid hidden, a gravity arrow pointing down, the path drawn on top."""
    props = {(c["path"], c["property"]): c["value"] for c in commands
             if c["type"] == "set_property"}
    assert props[("/Axes", "visible")] is False and props[("/Grid", "visible")] is False
    (gravity,) = [c for c in commands if c["type"] == "set_transform"
                  and c["path"] == f"/meshcat/{GRAVITY_NODE}"]
    m = np.array(gravity["matrix"]).reshape(4, 4).T  # column-major
    assert m[2, 2] < 0 and np.allclose(m[:2, 2], 0) and np.allclose(m[2, :2], 0)
    assert props[(f"/meshcat/{TRACE_NODE}/<object>", "renderOrder")] > 0
    (trace,) = [c for c in commands if c["type"] == "set_object"
                and c["path"] == f"/meshcat/{TRACE_NODE}"]
    assert trace["object"]["materials"][0]["depthTest"] is False


def test_magnified_motion_is_stated_and_checked(robot, reference, tmp_path):
    """A magnification K draws p0 + K (p - p0), says so; an unreachable K is refused."""
    k = 3.0
    info = export_html(robot, reference.t, reference.pose, fps=10.0, magnify=k,
                       path=tmp_path / "m.html")
    page = info.path.read_text()
    cmds = decode_page(page)
    play, pos = _track(cmds, f"/meshcat/{ROBOT_NODE}/visuals/platform_0", ".position")
    true = interp_rows(reference.t[0] + play, reference.t, reference.pose[:, :3])
    np.testing.assert_allclose(pos, reference.pose[0, :3] + k * (true - reference.pose[0, :3]),
                               atol=POS_TOL)
    assert "motion magnified 3&times;" in page
    with pytest.raises(InputError, match="magnified 60x about the first pose"):
        animate(robot, reference.t, reference.pose, magnify=60.0)
    for bad in (0.5, float("nan"), 1e3):
        with pytest.raises(InputError, match="magnify must be"):
            animate(robot, reference.t, reference.pose, magnify=bad)
    with pytest.raises(InputError, match="arrows must be one of deviation, total"):
        animate(robot, reference.t, reference.pose, arrows="both")


def test_export_starts_no_server(robot, reference, tmp_path, monkeypatch):
    """export_html works with meshcat's server launcher disabled (no process to leak)."""
    import meshcat.visualizer

    def refuse(*args, **kwargs):
        raise AssertionError("export_html started a meshcat server")

    monkeypatch.setattr(meshcat.visualizer, "start_zmq_server_as_subprocess", refuse)
    info = export_html(robot, reference.t[:50], reference.pose[:50], path=tmp_path / "a.html")
    assert info.frames == expected_frames(reference.t[:50], 30.0, 1.0)[0]


def test_serve_listens_on_loopback_and_close_ends_the_process(robot, reference):
    """serve() answers on 127.0.0.1 with meshcat's page; close() ends its server process."""
    out = io.StringIO()
    server = serve(robot, reference.t[:40], reference.pose[:40], block=False, out=out)
    try:
        assert server.url.startswith("http://127.0.0.1:")
        assert server.url in out.getvalue()
        with urllib.request.urlopen(server.url, timeout=10) as resp:
            assert resp.status == 200 and b"main.min.js" in resp.read()
    finally:
        server.close()
    assert server.closed
    with pytest.raises(ProcessLookupError):
        os.kill(server.pid, 0)


#: `pusupu view`'s exit time after SIGINT once serving, 0.5 s, measured at load average 3 (the
#: quietest the shared 2-core machine was, 2026-12-23; 0.1-0.6 s during start-up). A signal that
#: lands in trimesh waits for the rest of that import besides (3.7 s at load 8), so the bound is
#: generous: 30 times it [s] (the slowest exit after the fix at load 8-10 was 4.2 s).
VIEW_EXIT_BOUND = 30 * 0.5

#: Runs `pusupu view` with SIGINT's default handler, whatever the shell that ran pytest set
#: (`pytest &` in a script ignores SIGINT in every child), and sends it SIGINT when the module
#: named by argv[1] starts importing (none when it is "-").
VIEW_WITH_SIGINT_AT_IMPORT = r"""
import os, runpy, signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
target = sys.argv.pop(1)
class SigintAtImport:
    def find_spec(self, name, path=None, module=None):
        if name == target:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, SigintAtImport())
runpy.run_module("pusupu.cli", run_name="__main__", alter_sys=True)
"""


def _children(pid: int) -> set[int]:
    """Process ids of ``pid``'s children (from /proc)."""
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return {int(c) for c in f.read().split()}
    except OSError:
        return set()


def _alive(pid: int) -> bool:
    """Whether a process exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("point", [
    "networkx",  # imported by trimesh inside its `except BaseException` (pinocchio.visualize)
    "trimesh",  # imported by pinocchio.visualize, outside trimesh's own guards
    "server starting",  # the meshcat server process exists, it does not listen yet
    "serving",  # the URL is printed
])
def test_view_exits_soon_after_sigint_at_any_point_of_start_up(point):
    """SIGINT at any point of `pusupu view`'s start-up ends it and its server within the bound."""
    import signal
    import time

    target = point if point in ("networkx", "trimesh") else "-"
    proc = subprocess.Popen([sys.executable, "-c", VIEW_WITH_SIGINT_AT_IMPORT, target, "view",
                             "--trajectory", "reference", "--fps", "5"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    children: set[int] = set()
    try:
        if point == "server starting":
            while not children and proc.poll() is None:
                children |= _children(proc.pid)
                time.sleep(0.002)
            proc.send_signal(signal.SIGINT)
        elif point == "serving":
            line = proc.stdout.readline()
            assert "http://127.0.0.1:" in line, line
            children |= _children(proc.pid)
            proc.send_signal(signal.SIGINT)
        sent = time.monotonic()
        deadline = sent + VIEW_EXIT_BOUND
        while proc.poll() is None and time.monotonic() < deadline:
            children |= _children(proc.pid)
            time.sleep(0.01)
        while any(_alive(c) for c in children) and time.monotonic() < deadline:
            time.sleep(0.01)
        late = proc.poll() is None
        if late:
            proc.kill()
        out = proc.communicate(timeout=10)[0]
        assert not late, f"pusupu view still ran {VIEW_EXIT_BOUND} s after SIGINT: {out[-400:]}"
        assert not any(_alive(c) for c in children), "its meshcat server outlived it"
        if point in ("networkx", "trimesh"):
            assert proc.returncode == 130 and "http://" not in out, out[-400:]
    finally:
        if proc.poll() is None:
            proc.kill()
        for c in children:
            if _alive(c):
                os.kill(c, signal.SIGKILL)


def test_view_started_with_sigint_ignored_says_how_to_stop_it():
    """Started with SIGINT ignored (`pusupu view &`), the viewer names `kill PID`, and it works."""
    import signal

    proc = subprocess.Popen([sys.executable, "-m", "pusupu.cli", "view", "--trajectory",
                             "reference", "--fps", "5"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        assert "http://127.0.0.1:" in proc.stdout.readline()
        assert f"`kill {proc.pid}` stops the server" in proc.stdout.readline()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=VIEW_EXIT_BOUND) == 0  # the Ctrl-C path: stopped as asked
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _free_port_pair() -> int:
    """A port P on 127.0.0.1 with P and P + 1 both free (seeded search)."""
    import random
    import socket

    rng = random.Random(32)
    for _ in range(200):
        port = rng.randrange(20000, 60000)
        try:
            with socket.socket() as a, socket.socket() as b:
                a.bind(("127.0.0.1", port))
                b.bind(("127.0.0.1", port + 1))
        except OSError:
            continue
        return port
    raise AssertionError("no two adjacent free ports found")


def test_serve_port_is_the_first_port_tried(robot, reference):
    """serve(port=P) serves on P, and on P + 1 when P is taken; the URL names the port bound."""
    import socket

    port = _free_port_pair()
    # Taken first: P then never held a connection, so no TIME_WAIT keeps it from the free case.
    for taken, expected in ((True, port + 1), (False, port)):
        with socket.socket() as blocker:
            if taken:
                blocker.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                blocker.bind(("127.0.0.1", port))
                blocker.listen()
            server = serve(robot, reference.t[:20], reference.pose[:20], block=False,
                           out=io.StringIO(), port=port)
            try:
                assert server.url == f"http://127.0.0.1:{expected}/pusupu/"
                with urllib.request.urlopen(server.url, timeout=10) as resp:
                    assert resp.status == 200
            finally:
                server.close()


def test_view_port_option_shows_its_default_and_checks_its_range(capsys):
    """`pusupu view --help` shows --port's default (7000); a port outside 1-65535 is refused."""
    from pusupu.cli import main
    from pusupu.visualization.meshcat_server import DEFAULT_PORT

    assert main(["view", "--help"]) == 0
    assert re.search(r"--port PORT\s.*\(default 7000\)", capsys.readouterr().out, re.S)
    assert DEFAULT_PORT == 7000
    for bad in ("0", "65536", "x"):
        assert main(["view", "--port", bad]) == 2
        assert "--port" in capsys.readouterr().err


def test_serve_on_a_non_loopback_host_warns(robot, reference):
    """Binding another host than loopback warns that others can reach the viewer."""
    with pytest.warns(UserWarning, match="anyone who can reach"):
        server = serve(robot, reference.t[:20], reference.pose[:20], block=False,
                       out=io.StringIO(), host="0.0.0.0")
    server.close()
    assert server.closed


def test_package_import_does_not_import_meshcat():
    """Importing pusupu and pusupu.visualization leaves meshcat unimported."""
    code = ("import sys, pusupu, pusupu.visualization; "
            "sys.exit(int('meshcat' in sys.modules or 'pinocchio.visualize' in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# ----------------------------------------------------------------------------- real browser
def start_chromium(user_data_dir: Path, page_load_strategy: str = "none"):
    """Headless Debian Chromium through selenium at 1400x900 (skips, or fails under CI, without).

    The console is logged (for errors). With ``page_load_strategy="none"`` get() returns at
    once: the tests wait for the page's own readiness signal (one checks what the page shows
    from its first drawn frame on, which chromedriver's wait for the load event would hide).
    """
    missing = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.exists()]
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        missing.append("the selenium package")
    if missing:
        reason = f"{', '.join(missing)} not installed (bash viewer/install-browser.sh)"
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the browser test: {reason}")
        pytest.skip(reason)
    os.environ.setdefault("SE_OFFLINE", "true")  # selenium-manager must never download
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={user_data_dir}"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    opts.page_load_strategy = page_load_strategy
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=opts)
    driver.set_script_timeout(30)
    return driver


def set_viewport(driver, width: int = 1400, height: int = 900) -> None:
    """The page's viewport (not the window, which has browser chrome) is width x height."""
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                           {"width": width, "height": height, "deviceScaleFactor": 1,
                            "mobile": False})


OVERLAY_JS = """
viewer.animator.pause();
viewer.animator.seek(arguments[0]);
const done = arguments[arguments.length - 1];
requestAnimationFrame(() => requestAnimationFrame(() => done({
    clock: document.getElementById("pusupu-time").textContent,
    viewport: [innerWidth, innerHeight],
    legend: document.getElementById("pusupu-legend").getBoundingClientRect().bottom,
    labels: [...document.querySelectorAll("[data-branch]")].map(e => {
        const r = e.getBoundingClientRect();
        return {text: e.textContent, force: e.classList.contains("force"),
                x: r.left + r.width / 2, y: r.top + r.height / 2,
                shown: getComputedStyle(e).display !== "none"};
    })})));
"""


@pytest.mark.browser
def test_browser_shows_the_simulated_time_and_a_number_at_each_rail(exported, reference,
                                                                    tmp_path):
    """At a 1400x900 viewport: the clock reads the frame's simulated time; six branch labels."""
    from selenium.webdriver.support.ui import WebDriverWait

    info, _ = exported
    driver = start_chromium(tmp_path / "chromium")
    try:
        set_viewport(driver)
        driver.get(info.path.resolve().as_uri())
        WebDriverWait(driver, 60).until(lambda d: d.execute_script(
            "return window.pusupuReady === true"))
        tau = 0.4 * info.duration_s
        seen = driver.execute_async_script(OVERLAY_JS, tau)
    finally:
        driver.quit()
    assert seen["viewport"] == [1400, 900]
    assert seen["clock"] == f"{reference.t[0] + tau * TIME_SCALE:.3f} s"
    labels = seen["labels"]
    assert [lab["text"] for lab in labels] == [*map(str, range(1, 6)), f"{FORCE_BRANCH} force"]
    assert [lab["force"] for lab in labels] == [False] * 5 + [True]
    for lab in labels:
        assert lab["shown"] and 0 < lab["x"] < 1400 and seen["legend"] < lab["y"] < 900, lab
    xy = np.array([[lab["x"], lab["y"]] for lab in labels])
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=2) + 1e9 * np.eye(6)
    assert gaps.min() > 20, "two branch numbers drawn on top of each other"


@pytest.fixture(scope="module")
def chromium(tmp_path_factory):
    driver = start_chromium(tmp_path_factory.mktemp("chromium"))
    yield driver
    driver.quit()


def _screenshot(driver) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB"),
                      dtype=int)


SEEK_JS = """
viewer.animator.pause();
viewer.animator.seek(arguments[0]);
viewer.scene_tree.find(["meshcat"]).object.visible = arguments[1];
viewer.render();
const V = viewer.camera.position.constructor;
const platform = viewer.scene_tree.find(["meshcat", "robot", "visuals", "platform_0"]).object;
viewer.scene.updateMatrixWorld(true);
const world = platform.getWorldPosition(new V());
const root = viewer.scene_tree.find(["meshcat"]).object;  // drawn shifted: undo the shift
const inScene = world.clone().applyMatrix4(root.matrixWorld.clone().invert());
const ndc = world.clone().project(viewer.camera);
const rect = viewer.renderer.domElement.getBoundingClientRect();
const dpr = window.devicePixelRatio;
return {pos: inScene.toArray(),
        px: [(rect.left + (ndc.x + 1) / 2 * rect.width) * dpr,
             (rect.top + (1 - ndc.y) / 2 * rect.height) * dpr]};
"""


@pytest.mark.browser
def test_browser_draws_the_robot_and_it_moves(chromium, exported, reference, tmp_path):
    """Headless Chromium draws the robot where the pose puts it, and two times look different."""
    from selenium.webdriver.support.ui import WebDriverWait

    info, _ = exported
    chromium.get(info.path.resolve().as_uri())
    WebDriverWait(chromium, 60).until(lambda d: d.execute_script(
        "return window.pusupuReady === true && document.querySelector('canvas') !== null"))
    duration = chromium.execute_script("return viewer.animator.duration")
    assert duration == pytest.approx(info.duration_s, abs=1e-4)

    times = (0.0, 0.3 * info.duration_s)  # playback times [s]
    empty = chromium.execute_script(SEEK_JS, times[0], False)
    background = _screenshot(chromium)
    shots, where = [], []
    for k, tau in enumerate(times):
        where.append(chromium.execute_script(SEEK_JS, tau, True))
        shots.append(_screenshot(chromium))
        _save(shots[-1], tmp_path / f"robot_t{k}.png")
    assert empty["px"] == pytest.approx(where[0]["px"])

    h, w, _ = background.shape
    for tau, shot, at in zip(times, shots, where, strict=True):
        sim = reference.t[0] + tau * TIME_SCALE
        np.testing.assert_allclose(at["pos"], interp_rows(np.array([sim]), reference.t,
                                                          reference.pose[:, :3])[0], atol=1e-4)
        drawn = np.abs(shot - background).sum(axis=2) > DIFF_LEVEL
        x, y = (int(round(c)) for c in at["px"])
        assert 0 <= x < w and 0 <= y < h, f"platform projects off screen at {x, y}"
        assert drawn[y - 4:y + 5, x - 4:x + 5].all(), "no robot drawn at the platform's pixel"
        centre = drawn[h // 5:h * 9 // 10, w // 5:w * 4 // 5]
        assert centre.mean() > 0.05, "too little of the robot drawn in the middle of the view"
        assert drawn[: h // 10].mean() < 0.01, "drawing found in the top band (sky)"
    moved = np.abs(shots[0] - shots[1]).sum(axis=2) > DIFF_LEVEL
    assert moved.sum() > 500, "the two animation times render the same picture"
    assert where[0]["pos"] != pytest.approx(where[1]["pos"], abs=1e-3)


DETACHED_JS = """
return [viewer.animator.actions.length, viewer.animator.actions.filter(a => {
    let o = a.getRoot();
    while (o.parent) { o = o.parent; }
    return o !== viewer.scene;
}).length];
"""


@pytest.mark.browser
def test_browser_joining_serve_late_binds_every_clip(chromium, robot, reference, forces):
    """A browser that connects to serve() after the scene was sent animates bodies and arrows."""
    from selenium.webdriver.support.ui import WebDriverWait

    n = 60
    with serve(robot, reference.t[:n], reference.pose[:n], forces[0][:n], forces[1][:n],
               block=False, out=io.StringIO()) as server:
        chromium.get(server.url)
        WebDriverWait(chromium, 60).until(
            lambda d: d.execute_script("return typeof viewer !== 'undefined' && "
                                       "viewer.animator.actions.length > 0"))
        actions, detached = chromium.execute_script(DETACHED_JS)
        WebDriverWait(chromium, 60).until(lambda d: d.execute_script(
            "return window.pusupuReady === true"))
        legend = chromium.execute_script(LEGEND_JS)
    moving = sum(1 for link, tags in urdf_visuals(robot).items() if link != "base" for _ in tags)
    assert (actions, detached) == (moving + 12 + 6, 0)  # total and deviation arrows
    assert legend["shown"] and "actual - theory of each slider force" in legend["text"]
    assert console_errors(chromium) == []


LEGEND_JS = """
const e = document.getElementById("pusupu-legend");
return {shown: e !== null && e.getBoundingClientRect().height > 20,
        text: e === null ? "" : e.innerText};
"""

# Screen bounding box of what is drawn, and each deviation arrow's world and screen length.
ARROWS_JS = """
viewer.animator.pause();
viewer.animator.seek(arguments[0]);
viewer.scene_tree.find(["meshcat"]).object.visible = arguments[1];
viewer.render();
viewer.scene.updateMatrixWorld(true);
const V = viewer.camera.position.constructor;
const rect = viewer.renderer.domElement.getBoundingClientRect();
const dpr = window.devicePixelRatio;
const px = (p) => {
  const n = p.clone().project(viewer.camera);
  return [(rect.left + (n.x + 1) / 2 * rect.width) * dpr,
          (rect.top + (1 - n.y) / 2 * rect.height) * dpr];
};
const root = viewer.scene_tree.find(["meshcat"]).object;
const out = [];
for (let i = 1; i <= 6; i++) {
  const o = viewer.scene_tree.find(["meshcat", "forces", "deviation", "slider_" + i,
                                    "<object>"]).object;
  const base = new V(0, 0, 0).applyMatrix4(o.matrixWorld);
  const tip = new V(0, 0, 1).applyMatrix4(o.matrixWorld);
  const [a, b] = [px(base), px(tip)];
  const toScene = root.matrixWorld.clone().invert();  // three.js is y-up; the scene z-up
  out.push({world: base.distanceTo(tip), screen: Math.hypot(a[0] - b[0], a[1] - b[1]),
            up: tip.clone().applyMatrix4(toScene).z > base.clone().applyMatrix4(toScene).z});
}
return out;
"""


def console_errors(driver) -> list[str]:
    """The page's console messages of level SEVERE (errors), since the last call."""
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def deviation_forces(t: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Seeded forces like the paper's: 160-208 N totals, actual within 2-8 N of theory [N]."""
    rng = np.random.default_rng(seed)
    theory = 184.0 + 24.0 * np.sin(2 * np.pi * 0.3 * t[:, None] + rng.uniform(0, 6, 6))
    dev = rng.uniform(2.0, 8.0, 6) * np.sin(2 * np.pi * rng.uniform(0.2, 0.6, 6) * t[:, None]
                                            + rng.uniform(0, 6, 6))
    return theory + dev, theory


FILL_HEIGHT = 0.6  # [-] share of the viewport height the drawn robot must span (issue: 0.5)
LENGTH_TOL = 2e-3  # [m] deviation arrow length against |actual - theory| x scale
RATIO_TOL = 0.3  # [-] |log(screen ratio) - log(world ratio)| between two instants


@pytest.mark.browser
def test_browser_frames_the_robot_and_deviation_arrows_follow_the_data(chromium, robot,
                                                                        reference, tmp_path):
    """The robot spans >= half the view, whole; deviation arrows' drawn lengths follow the data."""
    from selenium.webdriver.support.ui import WebDriverWait

    fa, ft = deviation_forces(reference.t, seed=3)
    anim = animate(robot, reference.t, reference.pose, fa, ft, fps=10.0)
    path = tmp_path / "deviation.html"
    path.write_text(anim.static_html(), encoding="utf-8")
    chromium.get(path.as_uri())
    WebDriverWait(chromium, 60).until(lambda d: d.execute_script(
        "return window.pusupuReady === true"))
    chromium.execute_script(ARROWS_JS, 0.0, False)
    background = _screenshot(chromium)
    dev = fa - ft
    scale = ARROW_MAX_LENGTH / np.abs(interp_rows(anim.sim_time, reference.t, dev)).max()
    # Two instants whose deviations differ most (by the sum of relative changes).
    frames = anim.sim_time
    d_frames = np.abs(interp_rows(frames, reference.t, dev))
    k1 = int(np.argmax(d_frames.sum(axis=1)))
    k2 = int(np.argmin(d_frames.sum(axis=1)))
    measured, expected = [], []
    for k in (k1, k2):
        tau = k / anim.fps  # playback time of frame k [s]
        arrows = chromium.execute_script(ARROWS_JS, tau, True)
        shot = _screenshot(chromium)
        _save(shot, tmp_path / f"deviation_{k}.png")
        drawn = np.abs(shot - background).sum(axis=2) > DIFF_LEVEL
        rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
        h, w = drawn.shape
        assert (rows[-1] - rows[0]) / h >= FILL_HEIGHT, f"spans {rows[-1] - rows[0]} of {h} px"
        assert rows[0] > 2 and rows[-1] < h - 3 and cols[0] > 2 and cols[-1] < w - 3, \
            "the robot is cut by the edge of the view"
        d_true = interp_rows(np.array([frames[k]]), reference.t, dev)[0]
        np.testing.assert_allclose([a["world"] for a in arrows], np.abs(d_true) * scale,
                                   atol=LENGTH_TOL)
        assert [a["up"] for a in arrows] == [bool(x > 0) for x in d_true], (
            [a["up"] for a in arrows], d_true.tolist(), k)
        measured.append(np.array([a["screen"] for a in arrows]))
        expected.append(np.abs(d_true))
    changed = np.abs(np.log(expected[1] / expected[0])) > 0.5
    assert changed.sum() >= 3, "pick instants where the deviations differ"
    err = np.abs(np.log(measured[1] / measured[0]) - np.log(expected[1] / expected[0]))
    assert np.all(err[changed] < RATIO_TOL), (measured, expected)
    assert console_errors(chromium) == []


PLAYBACK_JS = """
const a = viewer.animator;
return {ready: window.pusupuReady === true, playing: a.playing, time: a.time,
        since_ready: (performance.now() - window.pusupuReadyAt) / 1000,
        slider: a.time_scrubber.getValue(), duration: a.duration,
        platform: (() => {
          const root = viewer.scene_tree.find(["meshcat"]).object;
          const p = viewer.scene_tree.find(["meshcat", "robot", "visuals", "platform_0"]).object;
          viewer.scene.updateMatrixWorld(true);
          const w = p.getWorldPosition(new viewer.camera.position.constructor());
          return w.applyMatrix4(root.matrixWorld.clone().invert()).toArray();
        })()};
"""
STALL_JS = """
const done = arguments[arguments.length - 1];
const t0 = viewer.animator.time, w0 = performance.now();
requestAnimationFrame(() => {
  const end = performance.now() + 1500;
  while (performance.now() < end) {}  // a 1.5 s stall of the page
  requestAnimationFrame(() => requestAnimationFrame(() => done(
      {advanced: viewer.animator.time - t0, wall: (performance.now() - w0) / 1000})));
});
"""
STALL_S = 1.5  # [s]
FRAME_CAP_S = 0.25  # [s] the page's largest animation step per drawn frame


@pytest.mark.browser
def test_browser_playback_starts_when_drawn_never_skips_and_ends_on_the_last_frame(
        chromium, robot, reference):
    """Playback starts at 0 once drawn, a stall does not skip it, the end keeps the last frame."""
    from selenium.webdriver.support.ui import WebDriverWait

    n = 400  # 2 s of the reference
    t, pose = reference.t[:n], reference.pose[:n]
    path = Path(export_html(robot, t, pose, fps=10.0, path=Path(os.environ.get(
        "PYTEST_TMP", "/tmp")) / f"pusupu_playback_{os.getpid()}.html").path)
    try:
        chromium.get(path.as_uri())
        WebDriverWait(chromium, 60, poll_frequency=0.02).until(lambda d: d.execute_script(
            "return window.pusupuReady === true"))
        first = chromium.execute_script(PLAYBACK_JS)  # within a frame or two of the start
        # Nothing played before the first frame was drawn: the animation is not ahead of the
        # wall time since then (with meshcat's own player, 2.5 s of 7 had played 1 s after load).
        assert first["playing"] and first["time"] <= first["since_ready"] + 0.02, first
        stall = chromium.execute_async_script(STALL_JS)
        # Not skipped: without the cap the animation would advance by the whole wall time
        # (>= 1.5 s). Up to two capped steps are allowed: a fresh-clone CI run on an idle
        # machine (2026-12-15) advanced 0.553 s over 1.69 s of wall time, more than one
        # 0.25 s step above the un-stalled 0.19 s (so did a local run of the commit before).
        assert stall["advanced"] <= stall["wall"] - STALL_S + 2 * FRAME_CAP_S + 0.05, stall
        assert stall["advanced"] < STALL_S - 0.5, stall
        WebDriverWait(chromium, 60).until(lambda d: not d.execute_script(
            "return viewer.animator.playing"))
        end = chromium.execute_script(PLAYBACK_JS)
        duration = t[-1] - t[0]
        assert end["time"] == pytest.approx(duration) and end["slider"] == pytest.approx(duration)
        np.testing.assert_allclose(end["platform"], pose[-1, :3], atol=1e-4)  # not frame 0
        chromium.execute_script("pusupuLoop(true); viewer.animator.play();")
        WebDriverWait(chromium, 60).until(lambda d: d.execute_script(
            "return viewer.animator.time > 0.5"))
        WebDriverWait(chromium, 60).until(lambda d: d.execute_script(
            "return viewer.animator.time < 0.5"))  # came round again
        assert chromium.execute_script("return viewer.animator.playing")
        chromium.execute_script("pusupuArrows('total')")  # no arrows here: must not throw
        assert console_errors(chromium) == []
    finally:
        path.unlink(missing_ok=True)


def _save(img: np.ndarray, path: Path) -> Path:
    from PIL import Image

    Image.fromarray(img.astype(np.uint8)).save(path)
    return path


# ----------------------------------------------------------------------------- bad input
def _write(path: Path, robot: Robot, reference, **override) -> Path:
    n = reference.t.shape[0]
    arrays = {"t": reference.t, "pose_actual": reference.pose, "pose_desired": reference.pose,
              "forces_actual": np.zeros((n, 6)), "forces_theory": np.ones((n, 6)),
              "robot_fingerprint": np.array(robot_fingerprint(robot)),
              "settings": np.array({"kp": 15.0}, dtype=object)}
    arrays.update(override)
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})
    return path


def other_robot() -> Robot:
    params = load_params()
    geometry = dataclasses.replace(params.geometry,
                                   link_length=params.geometry.link_length + 0.01)
    return Robot.from_params(dataclasses.replace(params, geometry=geometry))


def test_fingerprint_is_the_description_sha256(robot):
    """robot_fingerprint hashes the committed URDF + closure file and changes with the geometry."""
    d = repo_urdf_dir()
    committed = (d / "6pus_upu.urdf").read_bytes() + (d / "6pus_upu.closures.json").read_bytes()
    assert robot_fingerprint(robot) == hashlib.sha256(committed).hexdigest()[:16]
    assert robot_fingerprint(other_robot()) != robot_fingerprint(robot)


def test_load_result_reads_a_good_file(robot, reference, tmp_path):
    """A complete file loads (pose_actual preferred, pickled extras ignored) with its arrays."""
    res = load_result(_write(tmp_path / "r.npz", robot, reference,
                             pose=np.zeros_like(reference.pose)), robot)
    np.testing.assert_array_equal(res.pose, reference.pose)
    np.testing.assert_array_equal(res.t, reference.t)
    assert res.pose_key == "pose_actual" and res.forces_theory.shape == (len(reference.t), 6)
    bare = load_result(_write(tmp_path / "b.npz", robot, reference, pose_actual=None,
                              pose=reference.pose, forces_actual=None, forces_theory=None,
                              robot_fingerprint=None), robot, check_robot=False)
    assert bare.pose_key == "pose" and bare.forces_actual is None and bare.fingerprint is None


def test_load_result_missing_or_malformed_file(robot, tmp_path):
    """A missing file, a non-archive, and a single-array .npy raise ResultFileError."""
    with pytest.raises(ResultFileError, match="no such file"):
        load_result(tmp_path / "absent.npz", robot)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"PK\x03\x04 not really a zip archive")
    with pytest.raises(ResultFileError, match="not a readable .npz"):
        load_result(junk, robot)
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(ResultFileError, match="single array"):
        load_result(single, robot)


@pytest.mark.parametrize(("override", "match"), [
    ({"t": None}, "missing key 't'"),
    ({"pose_actual": None, "pose_desired": None}, "missing key 'pose_actual' or 'pose'"),
    ({"robot_fingerprint": None}, "missing key 'robot_fingerprint'"),
    ({"t": "stack"}, r"t must have shape \(N,\)"),
    ({"t": "reversed"}, "strictly increasing"),
    ({"pose_actual": "4 columns"}, r"pose_actual must have shape \(1400, 5\)"),
    ({"pose_actual": "short"}, r"pose_actual must have shape \(1400, 5\)"),
    ({"forces_theory": "5 columns"}, r"forces_theory must have shape \(1400, 6\)"),
    ({"forces_actual": "nan"}, "forces_actual holds NaN or inf at sample 3"),
    ({"pose_actual": "text"}, "expected a numeric array"),
])
def test_load_result_bad_keys_and_shapes(robot, reference, tmp_path, override, match):
    """Missing keys, wrong shapes and non-finite values raise ResultFileError naming the key."""
    n = reference.t.shape[0]
    bad = {"stack": np.stack([reference.t, reference.t], 1), "reversed": reference.t[::-1],
           "4 columns": reference.pose[:, :4], "short": reference.pose[:-1],
           "5 columns": np.zeros((n, 5)), "text": np.array(["a"] * n)}
    nan = np.zeros((n, 6))
    nan[3, 2] = np.nan
    bad["nan"] = nan
    value = {k: (bad[v] if isinstance(v, str) else v) for k, v in override.items()}
    path = _write(tmp_path / "bad.npz", robot, reference, **value)
    with pytest.raises(ResultFileError, match=match) as err:
        load_result(path, robot)
    assert isinstance(err.value, InputError) and str(path) in str(err.value)


def test_load_result_from_another_robot(robot, reference, tmp_path):
    """A result whose fingerprint is another robot's raises RobotMismatchError."""
    other = other_robot()
    path = _write(tmp_path / "other.npz", other, reference)
    with pytest.raises(RobotMismatchError, match="another robot") as err:
        load_result(path, robot)
    assert err.value.found == robot_fingerprint(other)
    assert err.value.expected == robot_fingerprint(robot)
    assert load_result(path, other).fingerprint == robot_fingerprint(other)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"pose": np.zeros((10, 5))}, r"pose must have shape \(1400, 5\)"),
    ({"forces_actual": np.zeros((1400, 3))}, r"forces_actual must have shape \(1400, 6\)"),
    ({"fps": 0.0}, "fps must be a positive"),
    ({"time_scale": -1.0}, "time_scale must be > 0"),
    ({"fps": 1e6}, "exceed"),
    ({"pose": "far"}, "no tree configuration"),
])
def test_animate_rejects_bad_arrays_and_options(robot, reference, kwargs, match):
    """Animating raises InputError for bad shapes, fps, time scale and unreachable poses."""
    args = {"t": reference.t, "pose": reference.pose, **kwargs}
    if isinstance(args["pose"], str):
        args["pose"] = reference.pose + np.array([2.0, 0.0, 0.0, 0.0, 0.0])  # 2 m off centre
    with pytest.raises(InputError, match=match):
        animate(robot, **args)
