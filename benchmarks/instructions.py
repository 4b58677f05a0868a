"""Instructions per simulated second of the closed loop and of the bare plant (callgrind).

    python benchmarks/instructions.py          # ~15 min on 2 cores (valgrind is ~50x slower)

Wall-time ratios (``make bench``) drift with a shared machine's speed; instruction counts do not:
``valgrind --tool=callgrind`` counts the same total for the same binary, inputs and environment
whatever else runs. Each kind (the default scenario's closed loop, ``simulate.run``; the bare
plant with Drake's compiled PD, ``diagram.build_bare_plant``) is counted for 1 s and for 3 s
simulated, in fresh processes, and the difference over 2 s is its cost per simulated second (the
imports, the build and numba's cache loading cancel). A first 1 s closed-loop run under valgrind
is not counted: numba keys its cache by the CPU, and valgrind's emulated CPU needs its own.

Prints ``instructions per simulated second: closed loop``, ``bare plant`` and, last,
``closed_loop_vs_bare_plant_instructions: X``. Not the issue's ratio (wall time, where Python's
interpreter loop runs at fewer instructions per cycle than the plant's compiled code), but one
that a change moves by what the change did.
"""

from __future__ import annotations

import concurrent.futures as cf
import re
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

_CHILD = """
import sys
from lipwalk_drake.diagram import build_bare_plant
from lipwalk_drake.scenario import load_scenario
from lipwalk_drake.simulate import run
kind, T = sys.argv[1], float(sys.argv[2])
sc = load_scenario("paper_edes05", [f"duration={T}", "output.meshcat=false"])
if kind == "bare":
    build_bare_plant(sc)[0].AdvanceTo(T)
else:
    run(sc, progress=False)
"""


def count(kind: str, seconds: float, tmp: Path) -> int:
    """Instructions (callgrind's Ir total) of a fresh process that simulates ``seconds`` [s]
    of ``kind`` ("closed" or "bare")."""
    out = tmp / f"{kind}_{seconds:g}.out"
    subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            f"--callgrind-out-file={out}",
            sys.executable,
            "-c",
            _CHILD,
            kind,
            str(seconds),
        ],
        cwd=REPO,
        check=True,
        capture_output=True,
    )
    m = re.search(r"^summary: (\d+)$", out.read_text(), re.MULTILINE)
    if m is None:
        raise RuntimeError(f"no callgrind summary in {out}")
    return int(m.group(1))


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        count("closed", 1.0, tmp)  # numba's cache for valgrind's CPU (not counted)
        jobs = [(k, t) for k in ("closed", "bare") for t in (1.0, 3.0)]
        with cf.ThreadPoolExecutor(2) as ex:
            n = dict(zip(jobs, ex.map(lambda j: count(*j, tmp), jobs)))
    per = {k: (n[(k, 3.0)] - n[(k, 1.0)]) / 2.0 for k in ("closed", "bare")}
    print(f"instructions per simulated second: closed loop {per['closed'] / 1e9:.3f} G")
    print(f"instructions per simulated second: bare plant {per['bare'] / 1e9:.3f} G")
    print(f"closed_loop_vs_bare_plant_instructions: {per['closed'] / per['bare']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
