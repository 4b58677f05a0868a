"""The README's scenario-fields table is the one generated from the source (not stale)."""

import importlib.util

from conftest import REPO


def _make_docs():
    spec = importlib.util.spec_from_file_location("make_docs", REPO / "docs" / "make_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_scenario_fields_table_is_current():
    make_docs = _make_docs()
    readme = (REPO / "README.md").read_text()
    table = make_docs.scenario_fields_table()
    assert make_docs.BEGIN in readme and make_docs.END in readme
    assert make_docs.splice_fields(readme, table) == readme, "run: python docs/make_docs.py"


def test_every_scenario_field_has_a_reason():
    table = _make_docs().scenario_fields_table()
    rows = [line for line in table.splitlines()[2:] if line.startswith("| `")]
    assert len(rows) > 40
    empty = [r.split("|")[1].strip() for r in rows if not r.rstrip(" |").split("|")[-1].strip()]
    assert empty == []
