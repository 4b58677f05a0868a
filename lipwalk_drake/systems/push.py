"""Horizontal pushes on the torso COM as ExternallyAppliedSpatialForce.

The scenario's pushes are a schedule held as a numeric parameter (a sweep gives a saved state
other pushes with ``set_pushes``); with ``runtime_input=True`` the source also adds
whatever force its ``runtime_push_W`` input carries (e.g. the push buttons of
:class:`lipwalk_drake.live.LiveControls`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from lipwalk_drake.model import TORSO_BODY, TORSO_COM

# A push is active for start <= t < start + duration; the tolerance absorbs the rounding of
# t = k * time_step so that a 0.1 s push at 1 ms lasts exactly 100 plant steps.
_TIME_TOL = 1e-9


class TorsoPushSource(LeafSystem):
    """Applies the scenario's pushes at the torso COM (0.1 m above the hip, Table 1).

    Each push is a constant world-frame force [fx, fz] in N over [start, start + duration) s.
    The pushes are a numeric parameter of the context, [start, end, fx, fz] per push (default:
    the constructor's), so one diagram serves runs that differ only in their pushes
    (:meth:`set_pushes`; a sweep continues a saved state with another push).

    Input port (only with ``runtime_input=True``):
        runtime_push_W (2): a further world-frame force [fx, fz] [N] added to the scheduled
            pushes while it is non-zero (unconnected: nothing added).

    Output ports:
        spatial_forces: list of ExternallyAppliedSpatialForce for the plant's
            ``applied_spatial_force`` input.
        push_force_W: [fx, fz] [N] currently applied (for logs and plots), the runtime push
            included.
    """

    def __init__(
        self, plant: MultibodyPlant, pushes: Sequence, *, runtime_input: bool = False
    ) -> None:
        super().__init__()
        self._pushes = [
            (float(p.start), float(p.start + p.duration), float(p.force_x), float(p.force_z))
            for p in pushes
        ]
        self._param = self.DeclareNumericParameter(  # its index
            BasicVector(np.array(self._pushes, dtype=float).reshape(-1))
        )
        self._body_index = plant.GetBodyByName(TORSO_BODY).index()
        self._runtime = None
        prerequisites = {self.time_ticket(), self.all_parameters_ticket()}
        if runtime_input:
            self._runtime = self.DeclareVectorInputPort("runtime_push_W", 2)
            prerequisites.add(self.all_input_ports_ticket())
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial,
            prerequisites_of_calc=prerequisites,
        )
        self.DeclareVectorOutputPort(
            "push_force_W", 2, self._calc_vector, prerequisites_of_calc=prerequisites
        )

    def force_at(self, t: float, pushes=None) -> tuple[float, float]:
        """Total push force [fx, fz] in N at time t [s] (of the constructor's pushes, or of
        ``pushes``: (start, end, fx, fz) tuples)."""
        fx = fz = 0.0
        for t0, t1, px, pz in self._pushes if pushes is None else pushes:
            if t0 - _TIME_TOL <= t < t1 - _TIME_TOL:
                fx += px
                fz += pz
        return fx, fz

    def set_pushes(self, context: Context, pushes: Sequence) -> None:
        """Give ``context`` (this system's) other pushes, as many as the constructor's."""
        flat = [
            x
            for p in pushes
            for x in (
                float(p.start),
                float(p.start + p.duration),
                float(p.force_x),
                float(p.force_z),
            )
        ]
        param = context.get_mutable_numeric_parameter(self._param)
        if len(flat) != param.size():
            raise ValueError(
                f"{len(pushes)} pushes for a push source built with {param.size() // 4}"
            )
        param.SetFromVector(np.array(flat, dtype=float))

    def _pushes_of(self, context: Context) -> list:
        p = context.get_numeric_parameter(self._param).value().tolist()
        return [p[i : i + 4] for i in range(0, len(p), 4)]

    def _force(self, context: Context) -> tuple[float, float]:
        """The context's scheduled pushes at its time, plus the runtime input if there is one."""
        fx, fz = self.force_at(context.get_time(), self._pushes_of(context))
        if self._runtime is not None and self._runtime.HasValue(context):
            extra = self._runtime.Eval(context)
            fx += float(extra[0])
            fz += float(extra[1])
        return fx, fz

    def _calc_spatial(self, context: Context, output: AbstractValue) -> None:
        fx, fz = self._force(context)
        if fx == 0.0 and fz == 0.0:
            output.set_value([])  # no push now: nothing to apply (the common, cheap case)
            return
        push = ExternallyAppliedSpatialForce()
        push.body_index = self._body_index
        push.p_BoBq_B = np.array([0.0, 0.0, TORSO_COM])
        push.F_Bq_W = SpatialForce(np.zeros(3), np.array([fx, 0.0, fz]))
        output.set_value([push])

    def _calc_vector(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._force(context))
