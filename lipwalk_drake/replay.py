"""Replays that explain themselves: Meshcat annotations drawn live and into the recording.

:class:`ReplayAnnotator` is a LeafSystem that publishes, at the replay frame rate, under the
Meshcat path ``/drake/annotations``:

* ``force_right``, ``force_left``: the ground force on each foot as an arrow from the foot
  point (1 m per :data:`NEWTONS_PER_METER` N), hidden while the foot is unloaded;
* ``friction_cone``: the friction cone |Fx| <= mu Fz at the stance foot (apex at the foot
  point, half-angle atan(mu)); the force arrow stays inside it while contact is consistent;
* ``foothold``: the planned foothold of the swing foot, world x = foot_x + X_step + L_des
  (eqs 11, 18), on the ground (only with the planner);
* ``swing_target``: the swing-foot target P_des of the swing trajectory source (eqs 27-28 or
  the smooth curve), only with the planner;
* ``push``: the push as an arrow ending at the torso COM, shown only while it acts.

Every ``SetTransform``/``SetProperty`` carries the context time, so while Meshcat is recording
(``MeshcatVisualizer.StartRecording``) the annotations become part of the animation that
``replay.html`` (``Meshcat.StaticHtml``) embeds: the file still opens offline.

Wiring: :func:`add_replay_annotations` finds every system it needs by name in the builder
(``plant``, ``foot_contact``, ``torso_push``, and when present ``lip_planner`` and
``swing_trajectory``), so ``build_diagram`` needs one call after adding the visualizer.

Opening a written replay: :func:`open_replay` (the default browser, ``lipwalk replay DIR``) or
:func:`serve_replay` (a local HTTP server, ``lipwalk replay DIR --serve``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, MeshcatCone, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import Context, DiagramBuilder, EventStatus, LeafSystem

from lipwalk_drake import model
from lipwalk_drake.systems.ports import PLAN_STATE_SIZE, TASK_TARGETS_SIZE, PlanState, TaskTargets

__all__ = [
    "ANNOTATION_PATHS",
    "NEWTONS_PER_METER",
    "PREFIX",
    "ReplayAnnotator",
    "add_replay_annotations",
    "open_replay",
    "replay_file",
    "serve_replay",
]

PREFIX = "annotations"
#: Arrow scale: 1 m of arrow per this many newtons (the robot's weight, 382 N, is 0.48 m).
NEWTONS_PER_METER = 800.0
#: Forces below this [N] are not drawn.
MIN_FORCE = 5.0
#: Height of the drawn friction cone [m].
CONE_HEIGHT = 0.3
#: Lateral (world y) offset of each leg's foot [m], right and left (the hips in biped.urdf).
LEG_Y = (-0.06, 0.06)
ANNOTATION_PATHS = (
    "force_right",
    "force_left",
    "friction_cone",
    "foothold",
    "swing_target",
    "push",
)

_FORCE_RGBA = Rgba(0.1, 0.3, 0.9, 1.0)
_PUSH_RGBA = Rgba(0.95, 0.5, 0.1, 1.0)
_CONE_RGBA = Rgba(0.2, 0.8, 0.3, 0.25)
_FOOTHOLD_RGBA = Rgba(0.95, 0.75, 0.1, 0.9)
_TARGET_RGBA = Rgba(0.85, 0.1, 0.75, 0.9)


class _Arrow:
    """A cylinder with a cone head along a frame's +z, stretched per frame by ``scale``."""

    def __init__(self, meshcat: Meshcat, path: str, rgba: Rgba, radius: float = 0.008) -> None:
        self.meshcat = meshcat
        self.path = path
        self.head = 3.0 * radius
        meshcat.SetObject(f"{path}/cylinder", Cylinder(radius, 1.0), rgba)
        meshcat.SetObject(f"{path}/head", MeshcatCone(self.head, 2 * radius, 2 * radius), rgba)
        meshcat.SetProperty(path, "visible", False)

    def show(self, tail: np.ndarray, vector: np.ndarray, t: float) -> None:
        """Draw from ``tail`` (world, m) along ``vector`` (world, m; head included)."""
        length = float(np.linalg.norm(vector))
        shaft = max(length - self.head, 1e-4)
        direction = vector / length
        mid = tail + direction * (0.5 * shaft)
        rot = RotationMatrix.MakeFromOneVector(direction, 2)
        mc = self.meshcat
        mc.SetTransform(self.path, RigidTransform(rot, mid), t)
        mc.SetProperty(f"{self.path}/cylinder", "scale", [1.0, 1.0, shaft], t)
        mc.SetTransform(
            f"{self.path}/head",
            RigidTransform(
                RotationMatrix.MakeXRotation(math.pi), [0.0, 0.0, 0.5 * shaft + self.head]
            ),
            t,
        )
        mc.SetProperty(self.path, "visible", True, t)

    def hide(self, t: float) -> None:
        self.meshcat.SetProperty(self.path, "visible", False, t)


class ReplayAnnotator(LeafSystem):
    """Publishes the contact forces, friction cone, foothold, swing target and push to Meshcat.

    Input ports:
        plant_state (14): plant q, v [m, rad, m/s, rad/s].
        foot_forces_W (4): [right Fx, right Fz, left Fx, left Fz] on the feet, world [N].
        push_force_W (2): applied push [Fx, Fz] [N].
        planner_state (optional, PLAN_STATE_SIZE): the planner's state vector (``lip_planner``),
            read through :class:`~lipwalk_drake.systems.ports.PlanState` (stance, foot_x_W,
            foot_z_W, L_des, X_step).
        targets (optional, TASK_TARGETS_SIZE): the swing trajectory source's ``targets``, read
            through :class:`~lipwalk_drake.systems.ports.TaskTargets` (P_des of the swing foot,
            in the stance-foot frame [m]).

    Args:
        meshcat: where to draw.
        mu: friction coefficient (the cone's half-angle is atan(mu)).
        period: publish period [s] (the replay's frame period).
        with_planner: declare the ``planner_state`` input.
        with_swing_targets: declare the ``targets`` input (used only with the planner's).
    """

    def __init__(
        self,
        meshcat: Meshcat,
        mu: float,
        period: float,
        with_planner: bool = False,
        with_swing_targets: bool = False,
    ) -> None:
        super().__init__()
        self.set_name("replay_annotations")
        self._meshcat = meshcat
        self._mu = float(mu)
        self._state_in = self.DeclareVectorInputPort("plant_state", 2 * model.NQ)
        self._forces_in = self.DeclareVectorInputPort("foot_forces_W", 4)
        self._push_in = self.DeclareVectorInputPort("push_force_W", 2)
        self._plan_in = (
            self.DeclareVectorInputPort("planner_state", PLAN_STATE_SIZE) if with_planner else None
        )
        self._swing_in = (
            self.DeclareVectorInputPort("targets", TASK_TARGETS_SIZE)
            if with_swing_targets
            else None
        )
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)
        p = PREFIX
        self._arrows = [
            _Arrow(meshcat, f"{p}/force_right", _FORCE_RGBA),
            _Arrow(meshcat, f"{p}/force_left", _FORCE_RGBA),
        ]
        self._push = _Arrow(meshcat, f"{p}/push", _PUSH_RGBA, radius=0.012)
        r = CONE_HEIGHT * self._mu
        meshcat.SetObject(f"{p}/friction_cone", MeshcatCone(CONE_HEIGHT, r, r), _CONE_RGBA)
        meshcat.SetObject(f"{p}/foothold", Cylinder(0.03, 0.004), _FOOTHOLD_RGBA)
        meshcat.SetObject(f"{p}/swing_target", Sphere(0.015), _TARGET_RGBA)
        for name in ("foothold", "swing_target"):
            meshcat.SetProperty(f"{p}/{name}", "visible", False)

    def _planner(self, context: Context) -> PlanState | None:
        if self._plan_in is None or not self._plan_in.HasValue(context):
            return None
        return PlanState(self._plan_in.Eval(context))

    def _publish(self, context: Context) -> EventStatus:
        t = context.get_time()
        mc = self._meshcat
        x = self._state_in.Eval(context)
        q = x[: model.NQ]
        forces = self._forces_in.Eval(context)
        feet = model.foot_points(q)
        plan = self._planner(context)
        if plan is not None:
            stance = int(round(plan.stance))
        else:  # no planner: the more loaded foot
            stance = model.LEFT if forces[3] > forces[1] else model.RIGHT
        for leg, arrow in enumerate(self._arrows):
            fx, fz = forces[2 * leg], forces[2 * leg + 1]
            if math.hypot(fx, fz) < MIN_FORCE or not np.isfinite([fx, fz]).all():
                arrow.hide(t)
                continue
            tail = np.array([feet[leg, 0], LEG_Y[leg], feet[leg, 1]])
            arrow.show(tail, np.array([fx, 0.0, fz]) / NEWTONS_PER_METER, t)
        foot = np.array([feet[stance, 0], LEG_Y[stance], feet[stance, 1]])
        mc.SetTransform(f"{PREFIX}/friction_cone", RigidTransform(foot), t)

        swing = 1 - stance
        shown = {"foothold": False, "swing_target": False}
        if plan is not None:
            xf = plan.foot_x_W + plan.X_step + plan.L_des
            if np.isfinite(xf):
                mc.SetTransform(f"{PREFIX}/foothold", RigidTransform([xf, LEG_Y[swing], 0.002]), t)
                shown["foothold"] = True
        if plan is not None and self._swing_in is not None:
            targets = TaskTargets(self._swing_in.Eval(context))
            p = [
                plan.foot_x_W + targets.P_des_x_swing,
                LEG_Y[swing],
                plan.foot_z_W + targets.P_des_y_swing,
            ]
            if np.isfinite(p).all():
                mc.SetTransform(f"{PREFIX}/swing_target", RigidTransform(p), t)
                shown["swing_target"] = True
        for name, visible in shown.items():
            mc.SetProperty(f"{PREFIX}/{name}", "visible", visible, t)

        push = self._push_in.Eval(context)
        if math.hypot(push[0], push[1]) >= MIN_FORCE:
            th = q[model.Q_PITCH]
            com = np.array(
                [
                    q[model.Q_X] + model.TORSO_COM * math.sin(th),
                    0.0,
                    q[model.Q_Z] + model.TORSO_COM * math.cos(th),
                ]
            )
            vec = np.array([push[0], 0.0, push[1]]) / NEWTONS_PER_METER * 2.0
            self._push.show(com - vec, vec, t)
        else:
            self._push.hide(t)
        return EventStatus.Succeeded()


def add_replay_annotations(
    builder: DiagramBuilder, meshcat: Meshcat, scenario
) -> ReplayAnnotator | None:
    """Add a :class:`ReplayAnnotator` to ``builder`` and connect it by system names.

    Needs ``plant``, ``foot_contact`` and ``torso_push`` in the builder; uses ``lip_planner``
    (its ``planner_state``) and ``swing_trajectory`` (its ``targets``) when present.
    Publishes at ``scenario.output.replay_fps``. Idempotent: returns the existing annotator
    when the builder already has one, and None when ``meshcat`` is None.
    """
    if meshcat is None:
        return None
    if builder.HasSubsystemNamed("replay_annotations"):
        return builder.GetSubsystemByName("replay_annotations")
    plant = builder.GetSubsystemByName("plant")
    contact = builder.GetSubsystemByName("foot_contact")
    push = builder.GetSubsystemByName("torso_push")
    planner = swing = None
    if builder.HasSubsystemNamed("lip_planner"):
        planner = builder.GetSubsystemByName("lip_planner")
    if planner is not None and builder.HasSubsystemNamed("swing_trajectory"):
        swing = builder.GetSubsystemByName("swing_trajectory")
    annotator = builder.AddSystem(
        ReplayAnnotator(
            meshcat,
            mu=scenario.contact.mu,
            period=1.0 / scenario.output.replay_fps,
            with_planner=planner is not None,
            with_swing_targets=swing is not None,
        )
    )
    builder.Connect(plant.get_state_output_port(), annotator.GetInputPort("plant_state"))
    builder.Connect(contact.GetOutputPort("foot_forces_W"), annotator.GetInputPort("foot_forces_W"))
    builder.Connect(push.GetOutputPort("push_force_W"), annotator.GetInputPort("push_force_W"))
    if planner is not None:
        builder.Connect(
            planner.GetOutputPort("planner_state"), annotator.GetInputPort("planner_state")
        )
    if swing is not None:
        builder.Connect(swing.GetOutputPort("targets"), annotator.GetInputPort("targets"))
    return annotator


# --- opening a written replay ---------------------------------------------------------------------


def replay_file(folder: str | Path) -> Path:
    """The ``replay.html`` of a run folder (or ``folder`` itself when it is that file).

    Raises:
        FileNotFoundError: saying why there is none (no folder; a run made with --no-replay).
    """
    path = Path(folder)
    if path.is_file():
        if path.suffix.lower() not in (".html", ".htm"):
            raise FileNotFoundError(f"{path} is not an HTML replay (expected DIR or replay.html)")
        return path
    if not path.is_dir():
        raise FileNotFoundError(f"{path} does not exist")
    html = path / "replay.html"
    if not html.is_file():
        why = (
            "the run was made with --no-replay (output.meshcat=false)"
            if (path / "summary.json").is_file()
            else "it is not a folder written by lipwalk run"
        )
        raise FileNotFoundError(f"{path} holds no replay.html: {why}")
    return html


def open_replay(html: Path, opener: Callable[[str], bool] | None = None) -> bool:
    """Open ``html`` in the default web browser (Python's ``webbrowser``; ``$BROWSER`` picks
    another). Returns False when no browser could be started (e.g. a headless machine)."""
    import webbrowser

    uri = Path(html).resolve().as_uri()
    try:
        return bool((opener or webbrowser.open)(uri))
    except webbrowser.Error:
        return False


#: Host names a served replay answers to (the server binds to 127.0.0.1 only).
_LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "[::1]")


def serve_replay(
    html: Path,
    port: int = 0,
    *,
    echo: Callable[[str], None] | None = None,
    ready: Callable[[object], None] | None = None,
) -> None:
    """Serve the run folder of ``html`` (the folder that holds it) on
    ``http://localhost:PORT/`` until Ctrl-C.

    Only that folder's own files are served: no directory listing, nothing outside it (a path
    or a symbolic link that leads elsewhere is not found); ``/`` redirects to the replay.
    Binds to the loopback interface only (127.0.0.1); ``port`` 0 takes a free one. Prints the
    URL of the replay (``echo``, default print with flush). ``ready(server)`` is called once
    the server listens (tests use it to stop the server: ``server.shutdown()``).

    Raises:
        OSError: the port cannot be bound.
    """
    import functools
    import http.server

    html = Path(html).resolve()
    root = html.parent

    class _RunFolder(http.server.SimpleHTTPRequestHandler):
        def send_head(self) -> BinaryIO | None:  # the file to send, or None: answered here
            host = (self.headers.get("Host") or "").rsplit(":", 1)[0] if self.headers else ""
            if host.lower() not in _LOOPBACK_HOSTS:
                # Only pages of this machine's own names: a page of another site that makes
                # its name point here (DNS rebinding) may not read the run folder.
                self.send_error(421, "served to localhost only")
                return None
            if self.path.split("?", 1)[0].split("#", 1)[0] in ("", "/"):
                self.send_response(302)
                self.send_header("Location", f"/{html.name}")
                self.send_header("Content-Length", "0")
                self.end_headers()
                return None
            path = Path(self.translate_path(self.path)).resolve()  # symbolic links followed
            if not (path.is_file() and path.is_relative_to(root)):
                self.send_error(404, "not a file of this run's folder")
                return None
            try:  # the checked path itself (no second lookup; a link swapped in is refused)
                f = os.fdopen(os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0)), "rb")
            except OSError:
                self.send_error(404, "not a file of this run's folder")
                return None
            fs = os.fstat(f.fileno())
            self.send_response(200)
            self.send_header("Content-type", self.guess_type(str(path)))
            self.send_header("Content-Length", str(fs.st_size))
            self.send_header("Last-Modified", self.date_time_string(fs.st_mtime))
            self.end_headers()
            return f

        def log_message(self, format: str, *args: object) -> None:  # noqa: A002
            pass  # no line per request

    handler = functools.partial(_RunFolder, directory=str(root))
    say = echo if echo is not None else (lambda line: print(line, flush=True))
    with http.server.ThreadingHTTPServer(("127.0.0.1", port), handler) as server:
        url = f"http://localhost:{server.server_address[1]}/{html.name}"
        say(f"serving {root} at {url} (Ctrl-C stops)")
        if ready is not None:
            ready(server)
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            say("stopped")
