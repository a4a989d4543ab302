# Self-sufficient targets: each creates or reuses .venv and installs what it needs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# The lock file: every distribution the targets install, pinned with ==; every pip install below uses it as a
# constraint file (-c). Regenerate it with `make lock` (requirements/constraints.in lists the extra inputs).
LOCK   := requirements/constraints.txt
# Must match the lock file's torch pin.
TORCH_SPEC ?= 2.13.0
# An extra index for the torch install only. Empty: the machine's configured pip indexes, which on this
# project's machines provide the CPU wheel 2.13.0+cpu. Where the index is plain public PyPI, torch==2.13.0 is
# the CUDA build (about 20 nvidia-*, cuda-* and triton packages, several GB); there use
#   make test TORCH_INDEX=https://download.pytorch.org/whl/cpu
TORCH_INDEX ?=
TORCH_INDEX_ARG = $(if $(TORCH_INDEX),--extra-index-url $(TORCH_INDEX))
# make lock: pip-tools in a throwaway venv; LOCK_ARGS=--upgrade moves every pin to the newest fitting release.
LOCK_VENV := build/lock-venv
PIP_TOOLS := pip-tools==7.7.0
LOCK_ARGS ?=

.PHONY: install test test-all demo lunarlander lunarlander-quick carracing-quick lint lock clean

$(STAMP): pyproject.toml $(LOCK)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	# The locked pip and setuptools (the build backend, used without build isolation: no unpinned download).
	$(PY) -m pip install --quiet -c $(LOCK) pip setuptools
	# torch first, on its own, so TORCH_INDEX applies to it alone.
	$(PY) -m pip install --quiet -c $(LOCK) $(TORCH_INDEX_ARG) torch==$(TORCH_SPEC)
	$(PY) -m pip install --quiet -c $(LOCK) --no-build-isolation -e ".[dev]"
	touch $(STAMP)

install: $(STAMP)

## test: the default suite (fast; slow tests excluded). Fails on zero collected tests.
# The suite's worker processes (pytest-xdist): auto = one per core, 0 = all tests in one process. A file is
# the unit of distribution (--dist loadfile), so each module-scoped fixture is built once.
TEST_WORKERS ?= auto
test: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile

## test-all: include the slow tests too (100k-step physics stress per terrain, ~10 min)
test-all: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m ""

## demo: the main job: held-out adaptation of the shipped sources to rock (reduced: 40 context trials, 20 evaluation episodes)
demo: $(STAMP)
	$(PY) -m offroad_sim.adapt --target rock --context-trials 40 --context-max-trials 40 --eval-episodes 20 --out runs/demo --force

## lunarlander: the paper's LunarLander experiment with the shipped sources (docs/results/lunarlander.md)
lunarlander: $(STAMP)
	$(PY) -m experiments.lunarlander all

## lunarlander-quick: the same pipeline end to end with tiny budgets (a smoke test, a few minutes)
lunarlander-quick: $(STAMP)
	$(PY) -m experiments.lunarlander all --quick --out runs/lunarlander-quick --force

## carracing-quick: the CarRacing pipeline end to end with tiny budgets (a smoke test, a few minutes)
CARRACING_QUICK_OUT ?= runs/carracing-quick
carracing-quick: $(STAMP)
	$(PY) -m experiments.carracing all --quick --out $(CARRACING_QUICK_OUT) --force

## lint: ruff's rules, ruff's formatter (check only) and mypy over the typed packages (settings: pyproject.toml)
FORMAT_PATHS := carol offroad_sim runkit terrains experiments benchmarks tests
TYPED_PATHS  := carol offroad_sim
lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check $(FORMAT_PATHS)
	$(PY) -m mypy $(TYPED_PATHS)

## lock: re-resolve $(LOCK) from pyproject.toml (dependencies and the dev extra) and requirements/constraints.in.
## Existing pins are kept where they still fit; `make lock LOCK_ARGS=--upgrade` moves them all.
lock:
	test -x $(LOCK_VENV)/bin/pip-compile || \
	  { $(PYTHON) -m venv $(LOCK_VENV) && $(LOCK_VENV)/bin/pip install --quiet -c $(LOCK) $(PIP_TOOLS); }
	CUSTOM_COMPILE_COMMAND="make lock" $(LOCK_VENV)/bin/pip-compile --quiet --allow-unsafe --strip-extras \
	  --no-emit-index-url --no-emit-find-links --extra dev $(TORCH_INDEX_ARG) $(LOCK_ARGS) \
	  --output-file $(LOCK) pyproject.toml requirements/constraints.in
	# torch without its local tag (2.13.0+cpu -> 2.13.0): the pin then matches the CPU wheel on any index.
	sed -i -e 's/^torch==\([^+]*\)+.*$$/torch==\1/' \
	  -e '/^torch==/i # torch: no local version tag, so the pin matches the CPU wheel (2.13.0+cpu) as well as the' \
	  -e '/^torch==/i # CUDA build. The CUDA build'"'"'s nvidia-*, cuda-* and triton packages are not locked: the CPU wheel' \
	  -e '/^torch==/i # does not install them (make lock fails if they appear; then pass TORCH_INDEX, see Makefile).' \
	  $(LOCK)
	@! grep -nE '^(nvidia-|cuda-|triton)' $(LOCK) || \
	  { echo "$(LOCK): CUDA packages locked; rerun with TORCH_INDEX=https://download.pytorch.org/whl/cpu"; exit 1; }

clean:
	rm -rf $(VENV) $(LOCK_VENV) .pytest_cache .ruff_cache *.egg-info
