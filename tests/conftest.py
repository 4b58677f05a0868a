"""Shared fixtures: a parsed plant, and the repository's folders."""

import signal
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DIAGRAMS = REPO / "diagrams"

# Some tests press Ctrl-C (SIGINT) on `lipwalk live` and `lipwalk replay --serve`, in this
# process or in a child. A shell that starts pytest in the background (`make test &`, nohup)
# ignores SIGINT, and an ignored signal stays ignored across exec, so Python would never raise
# KeyboardInterrupt and the commands would serve on after the test. Handle it as a terminal
# does: a handler is reset to the default on exec, so children get Ctrl-C back too.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def plant_and_context():
    """The biped parsed into a bare (continuous) MultibodyPlant, with a default context."""
    from pydrake.multibody.plant import MultibodyPlant

    from lipwalk_drake.diagram import add_biped

    plant = MultibodyPlant(0.0)
    add_biped(plant)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()
