"""Named views of the vectors the walking systems exchange (issue 12 item 4).

The ports stay vector-valued (loggers, CSV logs and replays read them unchanged); readers and
writers see names through a view instead of numeric indices:

* :class:`PlanState` -- the planner's discrete state and its ``planner_state`` output
  (:data:`PLAN_STATE_FIELDS`, :data:`PLAN_STATE_SIZE`);
* :class:`TaskTargets` -- the swing source's ``targets`` output, the controller's input
  (:data:`TASK_TARGET_FIELDS`, :data:`TASK_TARGETS_SIZE`), with its blocks (``P_des``, ...,
  ``landing_guard``) as slices.

Both are subclasses of classes made by pydrake's :func:`~pydrake.common.containers.namedview`:
a view aliases the sequence it is made on (a Python list, a numpy vector, or a logged array
transposed to (fields, samples)), ``view.L_des`` reads element 5 and ``view.L_des = x`` writes
it. They are leaner than the base for the control loop (1000 calls per simulated second): the
constructor checks the length without asserts, each field property reads the viewed sequence
directly, and an assignment goes straight to the sequence instead of through the base's
``hasattr`` check and the property (a fifth of the base's cost). An unknown name raises
AttributeError, a wrong length ValueError.
"""

from __future__ import annotations

from pydrake.common.containers import namedview

#: Layout of the planner's discrete state (and of its ``planner_state`` output).
PLAN_STATE_FIELDS = (
    "stance",  # 0 right, 1 left
    "foot_x_W",  # stance foot point, world x [m]
    "foot_z_W",  # stance foot point, world z [m]
    "x_start_S",  # LIP point x in S when this stance began (= -L') [m]
    "L_prev",  # L'_des [m]
    "L_des",  # L_des [m] (eq 18)
    "steps",  # stance switches so far
    "t_touchdown",  # time of the last stance switch [s] (-1 before the first)
    "swing_x0_S",  # swing foot x in S at lift-off [m]
    "swing_y0_S",  # swing foot y in S at lift-off [m]
    "X_step",  # step trigger of this stance [m] (eq 11, or closer: lip.plan_step)
    "E_plan",  # orbit energy the current L_des was planned with [J/kg]
    "swing_lag",  # phase deficit delta of the swing curve, sigma = s - delta (swing.retime) [-]
    "transfer_hold",  # 1 while the weight transfer waits for the stance foot's load [-]
    "stance_fz",  # the stance foot's measured normal force at the last tick [N]
    "swing_rate",  # its rate factor kappa in [0, 1], d sigma/dt = kappa ds/dt [-]
    "catch",  # 1 while the swing foot makes a catch step (planner.catch_step) [-]
    "t_catch",  # time the catch swing began [s]
    "catch_x0_S",  # swing foot x in S when the catch swing began [m]
    "catch_y0_S",  # its y [m]
    "catch_vx0_S",  # its x velocity [m/s]
    "catch_vy0_S",  # its y velocity [m/s]
    "catch_foot_S",  # catch foothold x in S, re-planned every tick (lip.catch_foothold) [m]
    "post_catch",  # 1 in a stance that began with a catch touchdown [-]
    "rise",  # 1 in a stance begun by a drop landing: its COM rises back (planner.drop_slope)
    "drop",  # 1 while this stance's COM descends into a drop landing [-]
    "drop_x_S",  # the LIP point's x in S where that descent began [m]
    "drop_slope",  # the slope the descent reaches the trigger with, dz/dx [-]
    "td_height",  # the COM's height above the stance foot point at this stance's touchdown [m]
    "td_x_S",  # the LIP point's x in S at this stance's touchdown [m]
    "td_slope",  # the COM path's slope dz/dx at this stance's touchdown [-]
)
PLAN_STATE_SIZE = len(PLAN_STATE_FIELDS)

#: The task vector's order, in the stance-foot frame S: torso pitch [rad], height of the hip
#: (or COM) [m], swing foot x and y relative to the stance foot [m].
TASKS = ("theta", "y_height", "x_swing", "y_swing")
#: The blocks of the swing source's ``targets``, in order: (name, length). The first five are
#: ``task_targets`` (per task of :data:`TASKS`): P_des [rad or m], Pdot_des [per s], Pddot_des
#: [per s^2], dP_des/dx [per m of x], d2P_des/dx2 [per m^2 of x]; then ``landing_guard``:
#: [dy_sw_des/dx_sw, d2y_sw_des/dx_sw2] [-, 1/m], non-zero only while the landing guard holds
#: the swing foot up; then ``swing_dt`` and ``swing_dt2``: the swing targets' explicit
#: dependence on time, [dx_sw/dt, dy_sw/dt] [m/s] and [d2x_sw/dt2, d2y_sw/dt2] [m/s^2] (a catch
#: step's time-parameterised swing, planner.catch_step; zero otherwise).
TASK_TARGET_BLOCKS = (
    ("P_des", 4),
    ("Pdot_des", 4),
    ("Pddot_des", 4),
    ("dP_dx", 4),
    ("d2P_dx2", 4),
    ("landing_guard", 2),
    ("swing_dt", 2),
    ("swing_dt2", 2),
)
#: One field per element: "<block>_<task>" for the task blocks, then the guard's two slopes.
TASK_TARGET_FIELDS = (
    *(f"{block}_{task}" for block, _ in TASK_TARGET_BLOCKS[:5] for task in TASKS),
    "guard_dy_dx",
    "guard_d2y_dx2",
    "swing_dx_dt",
    "swing_dy_dt",
    "swing_d2x_dt2",
    "swing_d2y_dt2",
)
TASK_TARGETS_SIZE = len(TASK_TARGET_FIELDS)


def _block_slices(blocks) -> dict[str, slice]:
    out, start = {}, 0
    for name, n in blocks:
        out[name] = slice(start, start + n)
        start += n
    return out


#: name -> slice of :class:`TaskTargets`: each block, and ``task_targets`` (the first 20).
TASK_TARGET_SLICES = {
    **_block_slices(TASK_TARGET_BLOCKS),
    "task_targets": slice(0, 20),
}


def _lean_namedview(name: str, fields: tuple[str, ...], blocks: dict[str, slice], doc: str):
    """A subclass of pydrake's ``namedview(name, fields)`` with a lean constructor, direct field
    properties, an assignment without the base's ``hasattr`` check, and a read/write property
    per entry of ``blocks`` (a slice of the viewed sequence: a list copy or a numpy view; an
    assignment must have the block's length)."""
    base = namedview(name, fields, sanitize_field_names=False)
    size = len(fields)
    index = {f: i for i, f in enumerate(fields)}
    ns: dict = {"__doc__": doc, "__module__": __name__, "__qualname__": name}

    def __init__(self, value) -> None:
        if len(value) != size:
            raise ValueError(f"{name} views {size} elements, got {len(value)}")
        self.__dict__["_value"] = value

    ns["__init__"] = __init__
    # Reads: one property per field and block; writes: __setattr__ (both).
    for i, f in enumerate(fields):
        ns[f] = property(lambda self, i=i: self._value[i], doc=f"element {i}")
    for b, sl in blocks.items():
        assert b not in index, b
        ns[b] = property(lambda self, sl=sl: self._value[sl], doc=f"elements {sl.start}:{sl.stop}")

    def __setattr__(self, attr: str, value) -> None:
        i = index.get(attr)
        if i is not None:
            self._value[i] = value
            return
        sl = blocks.get(attr)
        if sl is None:
            raise AttributeError(
                f"{name} has no field {attr!r} (fields: {', '.join(fields)}; blocks: "
                f"{', '.join(blocks) or 'none'})"
            )
        if len(value) != sl.stop - sl.start:
            raise ValueError(f"{name}.{attr} has {sl.stop - sl.start} elements, got {len(value)}")
        self._value[sl] = value

    ns["__setattr__"] = __setattr__
    return type(name, (base,), ns)


PlanState = _lean_namedview(
    "PlanState",
    PLAN_STATE_FIELDS,
    {},
    """Named view of the planner's state vector (:data:`PLAN_STATE_FIELDS`).""",
)
TaskTargets = _lean_namedview(
    "TaskTargets",
    TASK_TARGET_FIELDS,
    {k: TASK_TARGET_SLICES[k] for k in ("task_targets", *dict(TASK_TARGET_BLOCKS))},
    """Named view of the swing source's ``targets`` (:data:`TASK_TARGET_FIELDS`); the blocks of
    :data:`TASK_TARGET_SLICES` are properties too (``view.P_des``: elements 0:4).""",
)
