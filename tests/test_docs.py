"""The README is a front door (short, self-contained, its example runs); the generated docs are
current; the extras it names exist."""

import importlib.util
import re
import tomllib

import pytest
from conftest import REPO

README = REPO / "README.md"
PAPER = "Online Biped Walking Pattern Generation with Contact Consistency"


def _make_docs():
    spec = importlib.util.spec_from_file_location("make_docs", REPO / "docs" / "make_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_scenario_fields_doc_is_current():
    make_docs = _make_docs()
    text = (REPO / "docs" / "scenario_fields.md").read_text()
    assert text == make_docs.scenario_fields_doc(), "run: python docs/make_docs.py"


def test_every_scenario_field_has_a_reason():
    table = _make_docs().scenario_fields_table()
    rows = [line for line in table.splitlines()[2:] if line.startswith("| `")]
    assert len(rows) > 40
    empty = [r.split("|")[1].strip() for r in rows if not r.rstrip(" |").split("|")[-1].strip()]
    assert empty == []


def test_readme_is_a_short_front_door():
    text = README.read_text()
    assert len(text.encode()) < 15_000
    assert "make run" in text and "make test" in text
    assert PAPER in " ".join(text.split())  # cited by its title ...
    assert "shared/paper.md" not in text  # ... not by a path a clone does not have
    assert "docs/orbit_energy.png" in text
    # the history and the measurement tables live in docs/, not here
    assert "issue" not in text.lower() and "measured on a branch" not in text
    assert "<!-- scenario-fields:begin -->" not in text


def test_readme_links_resolve():
    text = README.read_text()
    links = re.findall(r"\]\(([^)#]+)\)", text)
    local = [link for link in links if not re.match(r"[a-z]+://", link)]
    assert "docs/results.md" in local and "docs/history.md" in local
    for link in local:
        assert (REPO / link).exists(), link


def test_moved_sections_are_in_docs():
    controller = (REPO / "docs" / "controller.md").read_text()
    assert "| completion (field) | why | with it off |" in controller
    results = (REPO / "docs" / "results.md").read_text()
    assert "## Walking results" in results and "## Comparison study" in results
    assert "measured on a branch and not adopted" in (REPO / "docs" / "history.md").read_text()


def test_readme_says_how_to_open_the_notebooks_and_the_extra_exists():
    text = README.read_text()
    assert 'pip install -e ".[notebook]"' in text and "jupyter lab notebooks/" in text
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert any(dep.startswith("jupyterlab") for dep in extras["notebook"])


def test_the_results_tables_use_the_metric_names():
    import sys

    from lipwalk_drake.analysis.compare import METRIC_NAMES

    sys.path.insert(0, str(REPO / "benchmarks"))
    import walking_report

    header = walking_report.header()
    results = (REPO / "docs" / "results.md").read_text()
    glossary = (REPO / "docs" / "metrics.md").read_text()
    assert header in results
    for name, _unit in METRIC_NAMES.values():
        shown = name.replace("|", "\\|")
        assert shown in header and shown in glossary, name


@pytest.mark.slow
def test_readme_python_example_runs(capsys):
    """The README's Python block, executed as a notebook user would paste it."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "no Python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)  # noqa: S102
    log = namespace["log"]
    assert log["t"][-1] == pytest.approx(namespace["scenario"].duration)
    assert log["hip_xy"][-1, 0] > 0.5  # it walked forward
    assert "hip at x =" in capsys.readouterr().out
