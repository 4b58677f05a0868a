"""Shared fixtures: a parsed plant, and the repository's folders."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DIAGRAMS = REPO / "diagrams"


@pytest.fixture(scope="session")
def plant_and_context():
    """The biped parsed into a bare (continuous) MultibodyPlant, with a default context."""
    from pydrake.multibody.plant import MultibodyPlant

    from lipwalk_drake.diagram import add_biped

    plant = MultibodyPlant(0.0)
    add_biped(plant)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()
