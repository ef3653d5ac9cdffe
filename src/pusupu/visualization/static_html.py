"""Write a recorded robot animation as one HTML page: standalone (offline) or for the live server.

The standalone page holds meshcat's viewer script (``meshcat/viewer/dist/main.min.js``) and the
scene's commands, each msgpack-encoded as meshcat's own ``static_html()`` does and then
base64-encoded, in the JavaScript array ``PUSUPU_COMMANDS``. Unlike meshcat's page, which hands
each command to an asynchronous ``fetch`` (so the animation may be bound before the bodies it
moves exist), this page decodes and applies them synchronously in the recorded order. The live
page (:func:`live_html`, served by :mod:`pusupu.visualization.meshcat_server`) loads the same
script from the server and receives the commands over its websocket.

Both pages carry the same legend and the same playback (:data:`PLAYBACK_JS`): the animation
starts only after the page has drawn its first frame (``window.pusupuReady`` is then true), a
stalled page slows playback down instead of skipping it (at most 0.25 s per drawn frame), at the
end the robot stays on the last frame with the time slider on the duration (meshcat's own
player jumps back to frame 0 while its slider stays at the end), ``loop`` repeats it, and the
legend toggles the force arrows between the deviation and the total forces. The viewer is
``window.viewer``, its animation ``viewer.animator``.

No meshcat server process is started for a standalone page: the commands come from
:class:`~pusupu.visualization.animation.CommandRecorder`.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..description.robot import Robot
from ..errors import OutputError
from ..io import atomic_write_text
from .animation import (
    ARROW_MAX_LENGTH,
    COLOR_STOPS,
    DEVIATION_STOPS,
    FORCE_BRANCH,
    FORCES_NODE,
    RobotAnimation,
    animate,
    import_meshcat,
)

#: Name of the JavaScript array of base64 msgpack commands in the page.
COMMANDS_VAR = "PUSUPU_COMMANDS"
#: Where the live page loads meshcat's viewer script from (the server's static folder).
LIVE_SCRIPT_URL = "/static/main.min.js"

#: Playback and legend controls shared by both pages (``PUSUPU`` holds the page's options).
PLAYBACK_JS = """
(function () {
  const anim = viewer.animator;
  const load = anim.load.bind(anim);
  const atEnd = () => anim.actions.length > 0 && anim.actions.every(
      a => a.paused || a.time >= a.getClip().duration);
  anim.play = function () {
    if (atEnd()) { for (const a of this.actions) { a.reset(); } }
    this.clock.start();
    for (const a of this.actions) { a.paused = false; a.play(); }
    this.playing = true;
  };
  anim.update = function () {
    if (!this.playing) { return; }
    // At most 0.25 s per drawn frame: a stalled page slows playback down, never skips it.
    this.mixer.update(Math.min(this.clock.getDelta(), 0.25));
    this.viewer.set_dirty();
    let time = this.actions.reduce((m, a) => Math.max(m, a.time), 0);
    if (this.actions.length > 0 && this.actions.every(a => a.paused)) {
      if (PUSUPU.loop) {
        this.play();
        time = 0;
      } else {  // stay on the last frame, the slider on the duration
        this.pause();
        this.seek(this.duration);
        time = this.duration;
      }
    }
    this.display_progress(time);
  };
  anim.load = function (animations, options) {
    load(animations, Object.assign({}, options, {play: false}));
    for (const a of this.actions) { a.clampWhenFinished = true; }
    // Start once the page has drawn a frame of the scene (two animation frames from now).
    requestAnimationFrame(() => requestAnimationFrame(() => {
      window.pusupuReadyAt = performance.now();  // [ms] when playback may start
      window.pusupuReady = true;
      if (PUSUPU.autoplay) { anim.play(); }
    }));
  };
  window.pusupuArrows = function (mode) {
    for (const m of PUSUPU.groups) {
      viewer.scene_tree.find(["meshcat", PUSUPU.forcesNode, m]).set_property(
          "visible", m === mode);
    }
    for (const e of document.querySelectorAll("[data-arrows]")) {
      e.style.display = e.dataset.arrows === mode ? "block" : "none";
    }
    PUSUPU.arrows = mode;
    viewer.set_dirty();
  };
  window.pusupuLoop = function (on) { PUSUPU.loop = on; };
  // Every drawn frame: the simulated time of the frame shown, and each branch's number beside
  // its rail (the 3-D point projected with the viewer's camera: it follows zoom and orbit).
  const clock = document.getElementById("pusupu-time");
  const tags = [...document.querySelectorAll("[data-branch]")];
  const node = viewer.scene_tree.find(["meshcat"]).object;
  function overlay() {
    const shown = anim.actions.reduce((m, a) => Math.max(m, a.time), 0);
    clock.textContent = (PUSUPU.t0 + shown * PUSUPU.timeScale).toFixed(3) + " s";
    const box = viewer.renderer.domElement.getBoundingClientRect();
    tags.forEach((tag, i) => {
      const v = viewer.camera.position.clone().set(...PUSUPU.branchLabels[i]);
      v.applyMatrix4(node.matrixWorld).project(viewer.camera);
      const visible = v.z < 1;
      tag.style.display = visible ? "block" : "none";
      tag.style.left = (box.left + (v.x + 1) / 2 * box.width) + "px";
      tag.style.top = (box.top + (1 - v.y) / 2 * box.height) + "px";
    });
    requestAnimationFrame(overlay);
  }
  requestAnimationFrame(overlay);
})();
"""

_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><meta name="generator" content="pusupu"><title>{title}</title>
<link rel="icon" href="data:,">
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#pusupu-legend {{ position: absolute; left: 8px; top: 8px; padding: 5px 9px;
  font: 13px/1.4 sans-serif; color: #222; background: rgba(255, 255, 255, 0.85);
  border-radius: 4px; }}
#pusupu-legend label {{ cursor: pointer; margin-right: 0.8em; }}
.swatch {{ display: inline-block; width: 4.5em; height: 0.7em; vertical-align: middle;
  border: 1px solid #888; }}
#pusupu-time {{ font-weight: bold; font-variant-numeric: tabular-nums; }}
.pusupu-branch {{ position: absolute; transform: translate(-50%, -50%); pointer-events: none;
  font: bold 15px/1 sans-serif; color: #fff; background: #333; border-radius: 3px;
  padding: 2px 5px; }}
.pusupu-branch.force {{ background: #6a1b9a; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="pusupu-legend">{legend}</div>
{branches}
{viewer_script}
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var PUSUPU = {options};
{playback}
{scene}
</script>
</body>
</html>
"""

_STANDALONE_SCENE = """var {commands_var} = {commands};
(function () {{
  for (const b64 of {commands_var}) {{
    const raw = atob(b64);
    const bytes = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) {{ bytes[i] = raw.charCodeAt(i); }}
    viewer.handle_command_bytearray(bytes);
  }}
}})();"""

_LIVE_SCENE = """viewer.connect();"""


class ExportInfo(NamedTuple):
    """What :func:`export_html` wrote.

    Attributes:
        path: The HTML file.
        size_bytes: Its size [bytes].
        frames: Number of animation frames.
        duration_s: Playback duration [s].
    """

    path: Path
    size_bytes: int
    frames: int
    duration_s: float


def encode_commands(anim: RobotAnimation) -> list[str]:
    """Each command of ``anim`` as base64 of its msgpack encoding (meshcat's wire format).

    Floats are packed as float32 (meshcat's viewer reads either).
    """
    import umsgpack

    # float32 halves the payload; 1e-7 relative is far below a pixel.
    return [base64.b64encode(umsgpack.packb(cmd.lower(), force_float_precision="single"))
            .decode("ascii") for cmd in anim.commands]


def _gradient(stops: tuple) -> str:
    """A legend swatch of a colour map (CSS linear gradient)."""
    parts = ", ".join(f"rgb({', '.join(str(round(255 * c)) for c in rgb)}) {100 * x:g}%"
                      for x, rgb in stops)
    return f'<span class="swatch" style="background: linear-gradient(to right, {parts})"></span>'


def _branches() -> str:
    """The six branch numbers the page places beside the rails (the force branch marked)."""
    return "".join(
        f'<div class="pusupu-branch{" force" if i == FORCE_BRANCH else ""}" data-branch="{i}">'
        f'{i}{" force" if i == FORCE_BRANCH else ""}</div>' for i in range(1, 7))


def _legend(anim: RobotAnimation, title: str, run: str, controller: str) -> str:
    speed = "real time" if anim.time_scale == 1.0 else f"{anim.time_scale:g}x speed"
    cm = 100 * ARROW_MAX_LENGTH
    what = " &middot; ".join(html.escape(x) for x in (f"run: {run}" if run else "",
                                                       f"controller: {controller}"
                                                       if controller else "") if x)
    lines = [f"<b>{html.escape(title)}</b>" + (f" &middot; {what}" if what else ""),
             f'simulated time <span id="pusupu-time">{anim.t_start:.3f} s</span> &middot; '
             f"{anim.duration:.2f} s of playback ({speed}, {anim.frames} frames at "
             f"{anim.fps:g} fps)",
             f'branch numbers at the rails; <span class="pusupu-branch force" '
             f'style="position: static; transform: none">{FORCE_BRANCH} force</span> is the '
             "force-controlled branch, 1-5 hold the pose"]
    if anim.magnify != 1.0:
        lines.append(f"<b>motion magnified {anim.magnify:g}&times;</b> about the first pose "
                     "(the forces are true)")
    lines.append('<span style="color:#d62fd6">&#9472;&#9472;</span> platform centre path '
                 "&middot; dark arrow, top right: gravity (-z; z is up)")
    dev, tot = anim.groups.get("deviation"), anim.groups.get("total")
    if dev is not None:
        lines.append(
            f'<div data-arrows="deviation">arrows: actual - theory of each slider force, up = '
            f"actual above theory; {cm:.0f} cm = {dev.max_value:.3g} N; "
            f"{_gradient(DEVIATION_STOPS)} 0 &rarr; {dev.max_value:.3g} N (no arrow at 0)</div>")
    if tot is not None:
        kinds = {"actual": "solid = actual", "theory": "translucent = theory"}
        lines.append(
            '<div data-arrows="total">arrows: slider forces, '
            + ", ".join(kinds[k] for k in tot.kinds)
            + f", up = positive; {cm:.0f} cm = {tot.max_value:.4g} N; "
            f"{_gradient(COLOR_STOPS)} 0 &rarr; {tot.max_value:.4g} N (no arrow at 0)</div>")
    controls = []
    if len(anim.groups) > 1:
        for mode, label in (("deviation", "actual - theory"), ("total", "total forces")):
            checked = " checked" if mode == anim.arrows else ""
            controls.append(f'<label><input type="radio" name="pusupu-arrows" value="{mode}"'
                            f'{checked} onchange="pusupuArrows(this.value)"> {label}</label>')
    loop = " checked" if anim.loop else ""
    controls.append(f'<label><input type="checkbox" id="pusupu-loop"{loop} '
                    f'onchange="pusupuLoop(this.checked)"> loop</label>')
    lines.append("show: " + " ".join(controls) + " &middot; play, pause, time: Open Controls")
    return "".join(line if line.startswith("<div") else f"<div>{line}</div>" for line in lines)


def _options(anim: RobotAnimation) -> str:
    options = {"loop": anim.loop, "autoplay": anim.autoplay, "arrows": anim.arrows,
               "groups": list(anim.groups), "forcesNode": FORCES_NODE, "t0": anim.t_start,
               "timeScale": anim.time_scale, "branchLabels": anim.branch_labels.tolist()}
    return json.dumps(options, allow_nan=False)


def _hidden_other_group(anim: RobotAnimation) -> str:
    """CSS hiding the legend line of the group not shown first."""
    return "".join(f'<style>[data-arrows="{m}"] {{ display: none; }}</style>'
                   for m in anim.groups if m != anim.arrows)


def _page(anim: RobotAnimation, title: str, viewer_script: str, scene: str, run: str = "",
          controller: str = "") -> str:
    return _PAGE.format(title=html.escape(title), branches=_branches(),
                        legend=_legend(anim, title, run, controller) + _hidden_other_group(anim),
                        viewer_script=viewer_script, options=_options(anim),
                        playback=PLAYBACK_JS, scene=scene)


def scene_html(anim: RobotAnimation, title: str = "pusupu: 6PUS-UPU", *, run: str = "",
               controller: str = "") -> str:
    """The standalone HTML page of ``anim`` (see the module doc for its layout).

    Args:
        anim: The recorded scene.
        title: Page title, also the legend's first words.
        run: The run's name, shown in the legend (none when empty).
        controller: The controller of the run, shown in the legend (none when empty).
    """
    meshcat = import_meshcat()
    viewer_js = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    script = f"<script>\n{viewer_js.read_text(encoding='utf-8')}\n</script>"
    commands = json.dumps(encode_commands(anim), allow_nan=False)
    scene = _STANDALONE_SCENE.format(commands_var=COMMANDS_VAR, commands=commands)
    return _page(anim, title, script, scene, run, controller)


def live_html(anim: RobotAnimation, title: str = "pusupu: 6PUS-UPU", *, run: str = "",
              controller: str = "") -> str:
    """The live server's page of ``anim``: the same legend and playback, scene by websocket."""
    return _page(anim, title, f'<script src="{LIVE_SCRIPT_URL}"></script>', _LIVE_SCENE, run,
                 controller)


def export_html(robot: Robot, t: np.ndarray, pose: np.ndarray,
                forces_actual: np.ndarray | None = None,
                forces_theory: np.ndarray | None = None, fps: float = 30.0,
                time_scale: float = 1.0, *, path: str | Path,
                title: str = "pusupu: 6PUS-UPU", arrows: str = "deviation",
                magnify: float = 1.0, loop: bool = False,
                autoplay: bool = True, run: str = "", controller: str = "") -> ExportInfo:
    """Animate a motion (see :func:`~pusupu.visualization.animation.animate`) into one HTML file.

    The file opens offline in any browser; play, pause, speed and a time scrubber are in the
    "Animations" folder of meshcat's control panel, the arrow toggle and loop in the legend.

    Args:
        robot: The robot to draw.
        t: Sample times of shape (N,) [s].
        pose: Poses of shape (N, 5) [m, rad].
        forces_actual: Optional actual slider forces of shape (N, 6) [N].
        forces_theory: Optional theoretical slider forces of shape (N, 6) [N].
        fps: Animation frames per second of playback time.
        time_scale: Playback speed relative to the simulation (0.5 = half speed).
        path: The HTML file to write (its folder is created; written atomically).
        title: Page title, also shown in the legend.
        arrows: Arrow group shown first, ``"deviation"`` or ``"total"``.
        magnify: Motion magnification about the first pose (1 = true motion).
        loop: Repeat the playback.
        autoplay: Start playing once the page is drawn.
        run: The run's name, shown on the page (e.g. a result file's name).
        controller: The run's controller, shown on the page.

    Returns:
        (path, size_bytes, frames, duration_s).

    Raises:
        OutputError: ``path`` is a folder or cannot be written.
    """
    out = Path(path)
    if out.is_dir():
        raise OutputError("is a folder; a file is expected here", out)
    anim = animate(robot, t, pose, forces_actual, forces_theory, fps=fps, time_scale=time_scale,
                   arrows=arrows, magnify=magnify, loop=loop, autoplay=autoplay)
    atomic_write_text(out, scene_html(anim, title, run=run, controller=controller))
    return ExportInfo(out, out.stat().st_size, anim.frames, anim.duration)
