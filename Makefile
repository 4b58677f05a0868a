# Two commands set up and use a fresh machine:  make run  and  make test.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint format clean bench soak suite

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

## make run: set up .venv if needed and run the default scenario (out/paper_edes05/)
run: $(STAMP)
	$(BIN)/lipwalk run

## make test: set up .venv if needed, lint, then the whole test suite
test: $(STAMP)
	$(BIN)/ruff check lipwalk_drake tests
	MPLBACKEND=Agg $(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check lipwalk_drake tests
	$(BIN)/ruff format --check lipwalk_drake tests

format: $(STAMP)
	$(BIN)/ruff format lipwalk_drake tests

clean:
	rm -rf $(VENV) out .pytest_cache

## make bench: speed and memory figures (benchmarks/bench.py); last line is the ratio
bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py

## make soak: 60 s walks at both paper energies, periodicity judged from the logs
soak: $(STAMP)
	$(BIN)/python benchmarks/soak.py

## make suite: the held-out generalization suite (seed 2026, 100 cases: report on it, never tune on
## it) and the push basin of paper_edes05; benchmarks, not tests (out/suite_seed2026.*,
## out/sweep_paper_edes05_basin.csv and its heat map)
suite: $(STAMP)
	$(BIN)/lipwalk suite --seed 2026 --n 100
	$(BIN)/lipwalk sweep paper_edes05 --grid magnitude=0:200:11 --grid phase=0:0.95:20 \
		--grid direction=forward,backward --out out/sweep_paper_edes05_basin.csv
