"""Live mode: the walk in real time in a Meshcat browser tab, steered while it walks.

``lipwalk live [SCENARIO]`` on the command line, or from a notebook cell::

    from lipwalk_drake.live import live
    session = live("paper_edes05")      # prints the URL; runs until Stop, Ctrl-C or "interrupt"

The Meshcat page gets a slider and buttons (:class:`LiveControls`):

* ``E_des [J/kg]``: the desired orbit energy, fed to the planner's ``desired_orbit_energy``
  input (what ``speed_commands`` drive in a scenario) -- the walking speed;
* ``Push forward`` / ``Push backward``: a push of ``push_force`` N for ``push_duration`` s at
  the torso COM (by default the paper's push, :data:`DEFAULTS`), added to the scenario's own
  pushes by the push source, so it shows in the logged ``push`` like a scheduled one;
* ``Reset``: back to the initial state (after a fall, the walk waits for it);
* ``Camera: follow / free``: keep the camera beside the robot, or leave it to the mouse;
* ``Stop``: end the session (as Ctrl-C does).

For tests and scripts, :func:`start_live` returns the :class:`LiveSession` without running it;
``session.advance_to(t)`` steps it (``realtime_rate=0``: as fast as possible), and the buttons
can be pressed through Meshcat's API in between. Units: s, N, J/kg.

The defaults of every argument are :data:`DEFAULTS` (``lipwalk live --help`` shows them); a bad
argument raises :class:`ArgumentRangeError` (:func:`check_live_arguments`) before any server is
started.
"""

from __future__ import annotations

import dataclasses as dc
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, EventStatus, LeafSystem

from lipwalk_drake import model
from lipwalk_drake.diagram import (
    BuiltDiagram,
    build_diagram,
    make_meshcat,
    make_simulator,
    set_initial_state,
)
from lipwalk_drake.scenario import Scenario, ScenarioError, load_scenario

__all__ = [
    "BUTTONS",
    "DEFAULTS",
    "SLIDER",
    "ArgumentRangeError",
    "LiveControls",
    "LiveDefaults",
    "LiveSession",
    "check_live_arguments",
    "check_port",
    "e_des_range",
    "live",
    "start_live",
]

#: The Meshcat slider of the desired orbit energy.
SLIDER = "E_des [J/kg]"
PUSH_FORWARD = "Push forward"
PUSH_BACKWARD = "Push backward"
RESET = "Reset"
STOP = "Stop"
CAMERA = "Camera: follow / free"
#: Every button of the live page, with its keyboard shortcut.
BUTTONS = {PUSH_FORWARD: "KeyF", PUSH_BACKWARD: "KeyB", RESET: "KeyR", STOP: "", CAMERA: "KeyC"}

# A push starts at the first poll at or after the click; 1e-9 s absorbs t = k * dt rounding.
_TIME_TOL = 1e-9
# Discrete state of LiveControls.
_E, _START, _FX, _FWD, _BWD = range(5)


@dc.dataclass(frozen=True)
class LiveDefaults:
    """The defaults of live mode: the one home that :class:`LiveControls`, :class:`LiveSession`,
    :func:`start_live`, :func:`live` and ``lipwalk live`` (its ``--help``) read.

    Attributes:
        port: Meshcat TCP port; None: the scenario's ``output.meshcat_port`` (0: the first free
            one of 7000-7099).
        realtime_rate: target speed as a multiple of real time [-]; 0: as fast as possible.
        push_force: each push button's force [N] (the paper's push).
        push_duration: its length [s], a whole number of poll periods.
        poll_period: how often the controls read Meshcat's slider and buttons [s].
        slider_step: the E_des slider's step [J/kg] (its range: :func:`e_des_range`).
        keep_log: the logs are cleared once they span this long [s] (bounded memory).
        chunk: simulated time between two looks at the page's buttons [s].
    """

    port: int | None = None
    realtime_rate: float = 1.0
    push_force: float = 100.0
    push_duration: float = 0.1
    poll_period: float = 0.01
    slider_step: float = 0.01
    keep_log: float = 60.0
    chunk: float = 0.05


#: The defaults of live mode.
DEFAULTS = LiveDefaults()
#: The TCP ports a server may be asked for, besides 0 (any free one).
PORTS = (1024, 65535)


class ArgumentRangeError(ValueError):
    """An argument of live mode (or a local server's port) outside its range; not a scenario
    field (those raise ScenarioError). ``argument`` is its name (the keyword argument, also the
    command line option's dest), ``value`` the value given, ``limit`` the allowed range."""

    def __init__(self, argument: str, value: object, limit: str) -> None:
        self.argument = argument
        self.value = value
        self.limit = limit
        super().__init__(f"{argument} = {value!r} is out of range: {limit}")


def check_port(port: int | None, argument: str = "port") -> None:
    """Reject a TCP port other than None (the default), 0 (any free one) and 1024-65535.

    Raises:
        ArgumentRangeError: naming ``argument``, the port and the range.
    """
    if port is None:
        return
    ok = isinstance(port, int) and not isinstance(port, bool)
    if not (ok and (port == 0 or PORTS[0] <= port <= PORTS[1])):
        raise ArgumentRangeError(argument, port, f"0 (any free) or {PORTS[0]}-{PORTS[1]}")


def check_live_arguments(
    *,
    port: int | None = DEFAULTS.port,
    realtime_rate: float = DEFAULTS.realtime_rate,
    push_force: float = DEFAULTS.push_force,
    push_duration: float = DEFAULTS.push_duration,
    keep_log: float = DEFAULTS.keep_log,
    duration: float | None = None,
    period: float = DEFAULTS.poll_period,
) -> None:
    """The one check of live mode's arguments (units of :class:`LiveDefaults`; ``duration``
    [s] of :func:`live`, None: no end; ``period`` the poll period [s]).

    Raises:
        ArgumentRangeError: on the first argument out of range, naming it and its limit.
    """
    check_port(port)

    def need(ok: bool, argument: str, value: float, limit: str) -> None:
        if not ok:
            raise ArgumentRangeError(argument, value, limit)

    finite = "must be >= 0 and finite"
    need(
        math.isfinite(realtime_rate) and realtime_rate >= 0, "realtime_rate", realtime_rate, finite
    )
    need(math.isfinite(push_force) and push_force >= 0, "push_force", push_force, finite)
    need(0 < push_duration < math.inf, "push_duration", push_duration, "must be > 0 s, finite")
    steps = push_duration / period
    need(
        round(steps) >= 1 and abs(steps - round(steps)) <= 1e-6,
        "push_duration",
        push_duration,
        f"a whole number (>= 1) of poll periods ({period:g} s): the push starts and ends at a poll",
    )
    need(0 < keep_log < math.inf, "keep_log", keep_log, "must be > 0 s, finite")
    if duration is not None:
        need(0 < duration < math.inf, "duration", duration, "must be > 0 s, finite")


def e_des_range(scenario: Scenario) -> tuple[float, float]:
    """The slider's range [J/kg]: 0 to the one E_max of eq (12), the bound validation enforces
    (:func:`lipwalk_drake.analysis.measures.e_max_of`)."""
    from lipwalk_drake.analysis.measures import e_max_of

    return 0.0, float(e_max_of(scenario))


class LiveControls(LeafSystem):
    """Meshcat's E_des slider and push buttons as the walk's run-time commands.

    Polls Meshcat every ``period`` s (a periodic discrete update; an initialization event reads
    the slider and the click counts as they are, so a reset or a re-run does not replay old
    clicks). A click counts at the first poll after it; its push then lasts ``push_duration``.

    Output ports:
        desired_orbit_energy (1): the slider's value [J/kg] at the last poll.
        push_force_W (2): world [fx, fz] [N]: +-push_force along x during a push, else 0.

    Args:
        meshcat: where the slider and buttons are added (:data:`SLIDER`, :data:`BUTTONS`).
        e_des: the slider's initial value [J/kg]; e_range: its (min, max) [J/kg].
        push_force: the buttons' push [N]; push_duration: its length [s], a whole number of
            poll periods.
        period: poll period [s]. Defaults: :data:`DEFAULTS`.

    Raises:
        ArgumentRangeError: a push out of range (:func:`check_live_arguments`).
    """

    def __init__(
        self,
        meshcat: Meshcat,
        *,
        e_des: float,
        e_range: tuple[float, float],
        push_force: float = DEFAULTS.push_force,
        push_duration: float = DEFAULTS.push_duration,
        period: float = DEFAULTS.poll_period,
    ) -> None:
        super().__init__()
        check_live_arguments(push_force=push_force, push_duration=push_duration, period=period)
        self.set_name("live_controls")
        self._meshcat = meshcat
        self._force = float(push_force)
        self._duration = float(push_duration)
        # A server used before (a notebook cell run again) may still hold this page's controls.
        meshcat.DeleteSlider(SLIDER, strict=False)
        for name in BUTTONS:
            meshcat.DeleteButton(name, strict=False)
        lo, hi = e_range
        meshcat.AddSlider(
            SLIDER,
            min=lo,
            max=hi,
            step=DEFAULTS.slider_step,
            value=min(max(e_des, lo), hi),
            decrement_keycode="ArrowLeft",
            increment_keycode="ArrowRight",
        )
        for name, key in BUTTONS.items():
            meshcat.AddButton(name, key)
        initial = np.array([e_des, -math.inf, 0.0, 0.0, 0.0])
        self._xd = self.DeclareDiscreteState(initial)
        self.DeclareInitializationDiscreteUpdateEvent(self._read_counts)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._poll)
        self.DeclareVectorOutputPort(
            "desired_orbit_energy",
            1,
            self._calc_e_des,
            prerequisites_of_calc={self.discrete_state_ticket(self._xd)},
        )
        self.DeclareVectorOutputPort(
            "push_force_W",
            2,
            self._calc_push,
            prerequisites_of_calc={self.discrete_state_ticket(self._xd)},
        )

    def _read_counts(self, context: Context, xd: DiscreteValues) -> EventStatus:
        mc = self._meshcat
        x = xd.get_mutable_vector(self._xd)
        x.SetAtIndex(_E, mc.GetSliderValue(SLIDER))
        x.SetAtIndex(_START, -math.inf)
        x.SetAtIndex(_FX, 0.0)
        x.SetAtIndex(_FWD, mc.GetButtonClicks(PUSH_FORWARD))
        x.SetAtIndex(_BWD, mc.GetButtonClicks(PUSH_BACKWARD))
        return EventStatus.Succeeded()

    def _poll(self, context: Context, xd: DiscreteValues) -> EventStatus:
        mc = self._meshcat
        old = context.get_discrete_state(self._xd).get_value()
        x = xd.get_mutable_vector(self._xd)
        x.SetAtIndex(_E, mc.GetSliderValue(SLIDER))
        fwd = mc.GetButtonClicks(PUSH_FORWARD)
        bwd = mc.GetButtonClicks(PUSH_BACKWARD)
        t = context.get_time()
        if fwd > old[_FWD] or bwd > old[_BWD]:
            x.SetAtIndex(_START, t)
            x.SetAtIndex(_FX, self._force if fwd > old[_FWD] else -self._force)
        elif t >= old[_START] + self._duration - _TIME_TOL:  # the push is over
            x.SetAtIndex(_FX, 0.0)
        x.SetAtIndex(_FWD, fwd)
        x.SetAtIndex(_BWD, bwd)
        return EventStatus.Succeeded()

    def _calc_e_des(self, context: Context, out: BasicVector) -> None:
        out.SetAtIndex(0, context.get_discrete_state(self._xd).GetAtIndex(_E))

    def _calc_push(self, context: Context, out: BasicVector) -> None:
        # From the discrete state alone (set and cleared at the polls): no call per plant step.
        out.SetFromVector([context.get_discrete_state(self._xd).GetAtIndex(_FX), 0.0])


@dc.dataclass
class LiveSession:
    """A live walk: the diagram, its simulator and the Meshcat page that steers it.

    Attributes:
        scenario: the scenario as run (its speed_commands replaced by the slider).
        built: the diagram (``built.systems["live_controls"]`` the controls).
        simulator: Drake's simulator; ``simulator.get_context()`` the live context.
        meshcat: the page's server; url: where to open it.
        fell: the fall (time [s], cause) since the last reset, or None.
    """

    scenario: Scenario
    built: BuiltDiagram
    simulator: Simulator
    meshcat: Meshcat
    url: str
    keep_log: float = DEFAULTS.keep_log
    fell: tuple[float, str] | None = None
    _clicks: dict[str, int] = dc.field(default_factory=dict)
    _follow: bool = True

    @property
    def time(self) -> float:
        """Simulated time [s] since the start or the last reset."""
        return self.simulator.get_context().get_time()

    def clicked(self, name: str) -> bool:
        """Whether button ``name`` was clicked since the last call (one of :data:`BUTTONS`)."""
        n = self.meshcat.GetButtonClicks(name)
        new = n > self._clicks.get(name, 0)
        self._clicks[name] = n
        return new

    def advance_to(self, t: float) -> bool:
        """Simulate up to time ``t`` [s] (stops early at a fall). Returns False on a fall."""
        if self.fell is not None:
            return False
        try:
            status = self.simulator.AdvanceTo(t)
        except RuntimeError:  # a solver failure: a numerical fault, a fall as in simulate.run
            self.fell = (self.time, "non_finite_state")
            return False
        if status.reason() == status.ReturnReason.kReachedTerminationCondition:
            return False
        self._trim_log()
        return self.fell is None

    def reset(self) -> None:
        """Back to the scenario's initial state at t = 0 (the slider keeps its value)."""
        root = self.simulator.get_mutable_context()
        set_initial_state(self.built, root, self.scenario)
        for sink in self.built.loggers.values():
            sink.FindMutableLog(root).Clear()
        self.fell = None
        self.simulator.Initialize()
        self.simulator.ResetStatistics()

    def log(self) -> dict[str, np.ndarray]:
        """The logged arrays since the start, the last reset or the last trim (at most
        ``keep_log`` s), as :class:`lipwalk_drake.simulate.Run` documents them."""
        from lipwalk_drake.simulate import collect_arrays

        arrays = collect_arrays(self.built, self.simulator.get_context())
        arrays.pop("_other_contacts", None)
        return arrays

    def follow_camera(self) -> None:
        """Put the camera beside the robot (world -y side), looking at the hip."""
        if not self._follow:
            return
        plant = self.built.plant
        q = plant.GetPositions(plant.GetMyContextFromRoot(self.simulator.get_context()))
        x = float(q[model.Q_X])
        if math.isfinite(x):
            self.meshcat.SetCameraPose(np.array([x, -2.6, 0.9]), np.array([x, 0.0, 0.5]))

    def _trim_log(self) -> None:
        """Clear the logs once they span more than ``keep_log`` s (bounded memory)."""
        root = self.simulator.get_context()
        state = self.built.loggers["state"].FindLog(root)
        if state.num_samples() and state.sample_times()[-1] - state.sample_times()[0] > (
            self.keep_log
        ):
            for sink in self.built.loggers.values():
                sink.FindMutableLog(root).Clear()

    def run(
        self,
        duration: float | None = None,
        *,
        chunk: float = DEFAULTS.chunk,
        echo: Callable[[str], None] | None = None,
    ) -> LiveSession:
        """Walk until Stop, Ctrl-C (or a notebook's interrupt), or ``duration`` simulated s.

        After a fall the walk waits for Reset (with ``duration`` set, the session ends
        instead). Meshcat is polled every ``chunk`` s of simulated time.
        """
        say = echo if echo is not None else print
        try:
            # Inside the try: GetButtonClicks waits on Meshcat's server thread (e.g. while it
            # serves the page), and a Ctrl-C that lands then is a stop like any other.
            for name in BUTTONS:
                self.clicked(name)  # clicks before the run do not count
            self.simulator.ResetStatistics()
            while duration is None or self.time < duration - 1e-9:
                if self.clicked(STOP):
                    say(f"stopped at t = {self.time:.2f} s")
                    break
                if self.clicked(CAMERA):
                    self._follow = not self._follow
                if self.clicked(RESET):
                    self.reset()
                    say("reset to the initial state")
                if self.fell is not None:
                    if duration is not None:
                        break
                    time.sleep(0.05)
                    continue
                t_next = self.time + chunk
                if duration is not None:
                    t_next = min(t_next, duration)
                if not self.advance_to(t_next) and self.fell is not None:
                    t, cause = self.fell
                    say(
                        f"the robot fell at t = {t:.2f} s ({cause}); press Reset in the "
                        "browser to start again, Stop or Ctrl-C to quit"
                    )
                self.follow_camera()
            else:
                say(f"done at t = {self.time:.2f} s")
        except KeyboardInterrupt:
            say(f"stopped at t = {self.time:.2f} s")
        target = self.simulator.get_target_realtime_rate()
        actual = self.simulator.get_actual_realtime_rate()
        if target > 0 and actual < 0.9 * target:
            say(f"(this machine ran at {actual:.2f}x real time, short of the {target:g}x asked)")
        return self


def start_live(
    scenario: Scenario | str | Path = "paper_edes05",
    overrides: Sequence[str] = (),
    *,
    meshcat: Meshcat | None = None,
    port: int | None = DEFAULTS.port,
    realtime_rate: float = DEFAULTS.realtime_rate,
    push_force: float = DEFAULTS.push_force,
    push_duration: float = DEFAULTS.push_duration,
    keep_log: float = DEFAULTS.keep_log,
) -> LiveSession:
    """Build a live session (nothing simulated yet): the diagram with :class:`LiveControls`.

    Args:
        scenario: a Scenario, or a YAML path or bare name in ``diagrams/`` (with ``overrides``,
            ``--set`` style). Its speed_commands are replaced by the slider.
        meshcat: the server to use; None starts one on localhost (``port``, else the
            scenario's ``output.meshcat_port``; 0: the first free one of 7000-7099).
        realtime_rate: target multiple of real time (1: real time; 0: as fast as possible).
        push_force: each button's push [N]; push_duration: its length [s].
        keep_log: the logs are cleared once they span this long [s] (bounded memory).
        Defaults: :data:`DEFAULTS`.

    Raises:
        ArgumentRangeError: an argument out of range (before anything is loaded or started).
        ScenarioError: a bad scenario (before any server is started).
    """
    check_live_arguments(
        port=port,
        realtime_rate=realtime_rate,
        push_force=push_force,
        push_duration=push_duration,
        keep_log=keep_log,
    )
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, list(overrides))
    elif overrides:
        from lipwalk_drake.scenario import apply_overrides, validate

        scenario = apply_overrides(scenario, list(overrides))
        validate(scenario)
    if scenario.controller.mode == "hold":
        raise ScenarioError(
            "controller.mode = 'hold' has no planner to steer: live mode needs a walking "
            "controller (mode 'completed' or 'paper')"
        )
    scenario = dc.replace(scenario, speed_commands=[])
    scenario.output = dc.replace(scenario.output, meshcat=True)
    if meshcat is None:
        meshcat = make_meshcat(scenario.output.meshcat_port if port is None else port)
    controls = LiveControls(
        meshcat,
        e_des=scenario.planner.e_des,
        e_range=e_des_range(scenario),
        push_force=push_force,
        push_duration=push_duration,
        period=DEFAULTS.poll_period,
    )
    built = build_diagram(scenario, meshcat=meshcat, commands=controls)
    simulator = make_simulator(built)
    simulator.set_target_realtime_rate(realtime_rate)
    session = LiveSession(
        scenario=scenario,
        built=built,
        simulator=simulator,
        meshcat=meshcat,
        url=meshcat.web_url(),
        keep_log=keep_log,
    )
    from lipwalk_drake.simulate import _fall_cause

    plant = built.plant
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())  # reset keeps it
    limits = (scenario.fall.min_hip_height, scenario.fall.max_pitch)

    def monitor(context) -> EventStatus:
        if session.fell is not None:
            return EventStatus.Succeeded()
        cause = _fall_cause(plant.GetPositionsAndVelocities(plant_context).tolist(), *limits)
        if cause is not None:
            session.fell = (context.get_time(), cause)
            return EventStatus.ReachedTermination(None, f"fall: {cause}")
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    session.follow_camera()
    return session


def live(
    scenario: Scenario | str | Path = "paper_edes05",
    overrides: Sequence[str] = (),
    *,
    duration: float | None = None,
    realtime_rate: float = DEFAULTS.realtime_rate,
    port: int | None = DEFAULTS.port,
    push_force: float = DEFAULTS.push_force,
    push_duration: float = DEFAULTS.push_duration,
    echo: Callable[[str], None] | None = None,
) -> LiveSession:
    """Walk ``scenario`` live in Meshcat until Stop, Ctrl-C / interrupt, or ``duration`` s.

    Prints the URL to open and what the controls do, then runs (see :class:`LiveSession`).
    Returns the session: ``session.log()`` holds the walk since the start, the last reset or
    the last trim of the logs (at most ``keep_log`` s). Arguments as :func:`start_live`'s;
    ``duration`` [s] > 0, None: until Stop or Ctrl-C.

    Raises:
        ArgumentRangeError: an argument out of range; ScenarioError: a bad scenario (both
            before any server is started).
    """
    check_live_arguments(
        port=port,
        realtime_rate=realtime_rate,
        push_force=push_force,
        push_duration=push_duration,
        duration=duration,
    )
    session = start_live(
        scenario,
        overrides,
        port=port,
        realtime_rate=realtime_rate,
        push_force=push_force,
        push_duration=push_duration,
    )
    say = echo if echo is not None else print
    # Ctrl-C as soon as the URL is shown is a stop before the walk, also when it lands while
    # the lines are still being written (the URL can be read, and a page opened, before print
    # returns: on a busy machine the interrupt is then raised as it returns).
    try:
        say(
            f"Meshcat live walk of {session.scenario.name}: open {session.url} in a browser.\n"
            f"  slider {SLIDER!r}: the desired orbit energy (the walking speed)\n"
            f"  {PUSH_FORWARD!r} / {PUSH_BACKWARD!r} (keys F / B): {push_force:g} N for "
            f"{push_duration:g} s at the torso\n"
            f"  {RESET!r} (R) restarts, {CAMERA!r} (C), {STOP!r} or Ctrl-C ends"
            + ("" if duration is None else f"; ends by itself at t = {duration:g} s")
        )
        sys.stdout.flush()
    except KeyboardInterrupt:
        say(f"stopped at t = {session.time:.2f} s")
        return session
    return session.run(duration, echo=say)
