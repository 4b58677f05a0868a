"""Per-foot ground reaction forces from the plant's ContactResults (point and hydroelastic)."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer

from lipwalk_drake.model import SHANK_BODIES


class FootContactSums(LeafSystem):
    """The one Python computation of :class:`FootContactForceReporter`: one output, one call
    per plant step.

    Input ports:
        contact_results: the plant's ``ContactResults`` (abstract).
    Output ports:
        forces (5): [right Fx, right Fz, left Fx, left Fz] [N] (world frame, the force ON the
            foot), then the number of contacts that involve a body other than the feet.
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
        self.DeclareVectorOutputPort(
            "forces",
            5,
            self._calc_forces,
            prerequisites_of_calc={self.input_port_ticket(self._results_port.get_index())},
        )

    def _calc_forces(self, context: Context, out: BasicVector) -> None:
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
        out.SetFromVector(f)


class FootContactForceReporter(Diagram):
    """Sums, for each foot, the world-frame force the ground exerts on it.

    A small diagram: :class:`FootContactSums` (one Python call per plant step) and Drake's
    compiled ``Demultiplexer`` splitting its output into the two ports below (so that neither
    port costs a Python call of its own).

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
        builder = DiagramBuilder()
        sums = builder.AddNamedSystem("foot_contact_sums", FootContactSums(plant))
        split = builder.AddNamedSystem("foot_contact_split", Demultiplexer([4, 1]))
        builder.Connect(sums.get_output_port(0), split.get_input_port(0))
        builder.ExportInput(sums.get_input_port(0), "contact_results")
        builder.ExportOutput(split.get_output_port(0), "foot_forces_W")
        builder.ExportOutput(split.get_output_port(1), "other_contacts")
        builder.BuildInto(self)
