"""Per-foot ground reaction forces from the plant's ContactResults (point and hydroelastic)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from lipwalk_drake.model import SHANK_BODIES


class FootContactForceReporter(LeafSystem):
    """Sums, for each foot, the world-frame force the ground exerts on it.

    Input ports:
        contact_results: the plant's ``ContactResults`` (abstract).
    Output ports:
        foot_forces_W: [right Fx, right Fz, left Fx, left Fz] [N], world frame W, the force ON
            the foot (Fz > 0 when the ground pushes up). Point-pair and hydroelastic contacts
            alike; any contact that involves neither foot is counted in ``other_contacts``.
        other_contacts: [n] number of contacts that involve a body other than the feet.
    """

    def __init__(self, plant: MultibodyPlant) -> None:
        super().__init__()
        self._body_leg = {
            plant.GetBodyByName(name).index(): leg for leg, name in enumerate(SHANK_BODIES)
        }
        self._geometry_leg: dict = {}
        for leg, name in enumerate(SHANK_BODIES):
            for gid in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name)):
                self._geometry_leg[gid] = leg
        self._results_port = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        self._cache = self.DeclareCacheEntry(
            description="forces",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(5)), calc=self._calc_forces
            ),
            prerequisites_of_calc={self.input_port_ticket(self._results_port.get_index())},
        )
        self.DeclareVectorOutputPort(
            "foot_forces_W",
            4,
            self._calc_foot_forces,
            prerequisites_of_calc={self._cache.ticket()},
        )
        self.DeclareVectorOutputPort(
            "other_contacts",
            1,
            self._calc_other,
            prerequisites_of_calc={self._cache.ticket()},
        )

    def _calc_forces(self, context: Context, out: AbstractValue) -> None:
        results: ContactResults = self._results_port.Eval(context)
        # right fx, right fz, left fx, left fz, other count (Python floats: the same sums)
        f = [0.0, 0.0, 0.0, 0.0, 0.0]
        body_leg = self._body_leg
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            fx, _, fz = info.contact_force().tolist()  # force on body B
            leg_b = body_leg.get(info.bodyB_index())
            leg_a = body_leg.get(info.bodyA_index())
            if leg_b is not None and leg_a is None:
                f[2 * leg_b] += fx
                f[2 * leg_b + 1] += fz
            elif leg_a is not None and leg_b is None:
                f[2 * leg_a] -= fx
                f[2 * leg_a + 1] -= fz
            else:
                f[4] += 1
        geometry_leg = self._geometry_leg
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            fx, _, fz = info.F_Ac_W().translational().tolist()  # A carries geometry M
            leg_m = geometry_leg.get(surface.id_M())
            leg_n = geometry_leg.get(surface.id_N())
            if leg_m is not None and leg_n is None:
                f[2 * leg_m] += fx
                f[2 * leg_m + 1] += fz
            elif leg_n is not None and leg_m is None:
                f[2 * leg_n] -= fx
                f[2 * leg_n + 1] -= fz
            else:
                f[4] += 1
        out.set_value(np.array(f))

    def _calc_foot_forces(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._cache.Eval(context)[:4])

    def _calc_other(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._cache.Eval(context)[4])
