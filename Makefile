# Self-sufficient targets: each creates or reuses .venv and installs what it needs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: install test test-all demo lunarlander lunarlander-quick lint clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# CPU torch first: an unpinned torch would pull a multi-GB CUDA build.
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

install: $(STAMP)

## test: the default suite (fast; slow tests excluded). Fails on zero collected tests.
test: $(STAMP)
	$(PY) -m pytest -q

## test-all: include the slow tests too (100k-step physics stress per terrain, ~10 min)
test-all: $(STAMP)
	$(PY) -m pytest -q -m ""

## demo: the main job: held-out adaptation of the shipped sources to rock (reduced: 20 evaluation episodes)
demo: $(STAMP)
	$(PY) -m offroad_sim.adapt --target rock --eval-episodes 20 --out runs/demo --force

## lunarlander: the paper's LunarLander experiment with the shipped sources (docs/results/lunarlander.md)
lunarlander: $(STAMP)
	$(PY) -m benchmarks.lunarlander all

## lunarlander-quick: the same pipeline end to end with tiny budgets (a smoke test, a few minutes)
lunarlander-quick: $(STAMP)
	$(PY) -m benchmarks.lunarlander all --quick --out runs/lunarlander-quick --force

lint: $(STAMP)
	$(PY) -m ruff check .

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info
