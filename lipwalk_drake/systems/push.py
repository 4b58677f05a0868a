"""Horizontal pushes on the torso COM as ExternallyAppliedSpatialForce, from compiled systems.

The scenario's pushes are a piecewise-constant force [fx, fz](t) held by a Drake
``TrajectorySource`` (a zero-order-hold ``PiecewisePolynomial``), turned into the plant's
spatial forces by a Drake ``Propeller`` (one "propeller" per world axis, at the torso COM): no
Python call per plant step. ``set_pushes`` gives a built diagram other pushes (a sweep continues
a saved state with another push); with ``runtime_input=True`` the source also adds whatever
force its ``runtime_push_W`` input carries (e.g. the push buttons of
:class:`lipwalk_drake.live.LiveControls`), through a compiled ``Adder``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant, Propeller, PropellerInfo
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantValueSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from lipwalk_drake.model import TORSO_BODY, TORSO_COM

#: A push is active for start - TIME_TOL <= t < start + duration - TIME_TOL [s]: the tolerance
#: absorbs the rounding of t = k * time_step so that a 0.1 s push at 1 ms lasts exactly 100
#: plant steps. The one home of this tolerance (``simulate.pause_time`` pauses before it).
TIME_TOL = 1e-9
# Push edges closer than this are one break of the schedule [s] (far below TIME_TOL).
_MERGE = 1e-12
# Exact permutation matrices (no rounding): the propeller's thrust axis z along world x, and z.
_Z_TO_X = RotationMatrix(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))
_Z_TO_Z = RotationMatrix()


def _flat(pushes: Sequence) -> list[tuple[float, float, float, float]]:
    return [
        (float(p.start), float(p.start + p.duration), float(p.force_x), float(p.force_z))
        for p in pushes
    ]


def force_at(t: float, pushes: Sequence[tuple[float, float, float, float]]) -> tuple[float, float]:
    """Total push force [fx, fz] in N at time t [s] of ``pushes``, (start, end, fx, fz) tuples
    [s, s, N, N]: the sum over the pushes with start <= t < end (to 1e-9 s)."""
    fx = fz = 0.0
    for t0, t1, px, pz in pushes:
        if t0 - TIME_TOL <= t < t1 - TIME_TOL:
            fx += px
            fz += pz
    return fx, fz


def push_profile(pushes: Sequence[tuple[float, float, float, float]]) -> PiecewisePolynomial:
    """The zero-order hold [fx, fz](t) [N] of ``pushes`` ((start, end, fx, fz) tuples [s, s, N,
    N]): each segment holds :func:`force_at` of its first instant, so the trajectory equals
    :func:`force_at` at every t (zero before the first push and after the last)."""
    raw = sorted({e for t0, t1, _, _ in pushes for e in (t0 - TIME_TOL, t1 - TIME_TOL)})
    # One push ending where the next starts gives edges a rounding apart (0.7 + 0.1 vs 0.8),
    # closer than a zero-order hold's breaks may be: keep the last of each such group (its
    # value is the one after both changes; no step time lies within 1e-12 s of an edge).
    edges = [e for e, nxt in zip(raw, [*raw[1:], math.inf]) if nxt - e > _MERGE]
    if not edges:
        return PiecewisePolynomial(np.zeros((2, 1)))  # no push: zero at every time
    breaks = [edges[0] - 1.0, *edges, edges[-1] + 1.0]
    values = [force_at(b, pushes) for b in breaks]
    return PiecewisePolynomial.ZeroOrderHold(breaks, np.array(values, dtype=float).T)


class TorsoPushSource(Diagram):
    """Applies the scenario's pushes at the torso COM (0.1 m above the hip, Table 1).

    Each push is a constant world-frame force [fx, fz] in N over [start, start + duration) s.
    Compiled parts only (``TrajectorySource``, ``Propeller``, ``Adder``): no Python call per
    step. :meth:`set_pushes` replaces the pushes (as many as the constructor's).

    Input port (only with ``runtime_input=True``):
        runtime_push_W (2): a further world-frame force [fx, fz] [N] added to the scheduled
            pushes (connect it, or fix it to zeros).

    Output ports:
        spatial_forces: list of ExternallyAppliedSpatialForce for the plant's
            ``applied_spatial_force`` input: two, at the torso COM, along world x (fx) and
            world z (fz); zero forces when no push acts.
        push_force_W: [fx, fz] [N] currently applied (for logs and plots), the runtime push
            included.
    """

    def __init__(
        self, plant: MultibodyPlant, pushes: Sequence, *, runtime_input: bool = False
    ) -> None:
        super().__init__()
        self._pushes = _flat(pushes)
        builder = DiagramBuilder()
        self._schedule = builder.AddNamedSystem(
            "push_schedule", TrajectorySource(push_profile(self._pushes))
        )
        force = self._schedule.get_output_port()
        if runtime_input:
            adder = builder.AddNamedSystem("push_runtime_sum", Adder(2, 2))
            builder.Connect(force, adder.get_input_port(0))
            builder.ExportInput(adder.get_input_port(1), "runtime_push_W")
            force = adder.get_output_port()
        torso = plant.GetBodyByName(TORSO_BODY).index()
        p_com = np.array([0.0, 0.0, TORSO_COM])
        # The Propeller turns its command into a force along its z axis rotated by the body's
        # pose; with the identity pose it is R_BP z: world x for the first, world z for the
        # second, applied at the torso COM.
        thrusters = builder.AddNamedSystem(
            "push_forces",
            Propeller(
                [
                    PropellerInfo(torso, RigidTransform(_Z_TO_X, p_com)),
                    PropellerInfo(torso, RigidTransform(_Z_TO_Z, p_com)),
                ]
            ),
        )
        poses = builder.AddNamedSystem(
            "push_frame",
            ConstantValueSource(AbstractValue.Make([RigidTransform()] * plant.num_bodies())),
        )
        builder.Connect(force, thrusters.get_command_input_port())
        builder.Connect(poses.get_output_port(), thrusters.get_body_poses_input_port())
        builder.ExportOutput(thrusters.get_spatial_forces_output_port(), "spatial_forces")
        builder.ExportOutput(force, "push_force_W")
        builder.BuildInto(self)

    def set_pushes(self, root_context: Context, pushes: Sequence) -> None:
        """Give this system other pushes, as many as the constructor's, and mark every cached
        value of ``root_context`` out of date.

        The pushes belong to the system (its ``TrajectorySource``), not to a context: every
        context of the diagram sees them; set them before each run that uses it. A change of a
        system is not tracked by Drake's caching, so the whole context is marked out of date:
        ``root_context`` must be the root context (of the diagram that holds this source, or of
        this source alone), not the source's subcontext, whose invalidation would leave the
        values computed downstream of the push (e.g. the plant's) stale.

        Raises:
            ValueError: a number of pushes other than the constructor's, or a context that is
                not a root context of this source's diagram (nothing is changed then).
        """
        flat = _flat(pushes)
        if len(flat) != len(self._pushes):
            raise ValueError(
                f"{len(pushes)} pushes for a push source built with {len(self._pushes)}"
            )
        try:
            self.GetMyContextFromRoot(root_context)  # raises unless a root context of ours
        except RuntimeError as err:
            raise ValueError(
                "set_pushes needs the root context of the diagram that holds the push source "
                f"(not a subcontext): {err}"
            ) from None
        self._pushes = flat
        self._schedule.UpdateTrajectory(push_profile(flat))
        root_context.SetAllCacheEntriesOutOfDate()
