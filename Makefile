# cskill: `make test` and `make train` install everything into .venv first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.install-stamp
export OMP_NUM_THREADS ?= 1
export SDL_AUDIODRIVER ?= dummy

.PHONY: install test test-results test-docs test-fast test-e2e test-cluster lint format docs docs-serve bench train baseline tensorboard record results clean

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

test: lint  ## the unit and e2e tiers (subprocess runs, the docs build), on both cores; CI also runs test-cluster, test-results and test-docs
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup --durations=10 --ignore=tests/test_results.py -m "not docs_run and not cluster"

test-docs: install  ## the docs' commands as written: each train/baseline/study command composes, the tutorial runs (about 6 min)
	$(BIN)/python -m pytest -q -n 2 --durations=5 -m docs_run

test-results: install  ## the published results' reproductions: every committed small study recomputed (about 10 min)
	$(BIN)/python -m pytest -q -n 2 --durations=10 tests/test_results.py

test-fast: install  ## the unit tier only: fast, in-process
	$(BIN)/python -m pytest -q -m "not e2e and not cluster and not docs_run"

test-e2e: install  ## the end-to-end tier: train.py, generalize.py, baseline.py, the install, the docs, in subprocesses
	$(BIN)/python -m pytest -q -m e2e

test-cluster: install  ## the cluster tier: a local Ray cluster and Hydra's launchers (about 3 min)
	$(BIN)/python -m pytest -q --durations=5 -m cluster

lint: install  ## ruff: the rules and the formatting
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: install  ## apply ruff's formatting
	$(BIN)/ruff format .

docs: install  ## the documentation site into site/ (mkdocs, strict: a broken link fails)
	$(BIN)/mkdocs build --strict

docs-serve: install  ## the documentation site on http://127.0.0.1:8000
	$(BIN)/mkdocs serve -a 127.0.0.1:8000

bench: install
	$(BIN)/python -m bench

train: install  ## a short Flappy Ball run (CS, seed 0, paper protocol) in runs/quickstart-fb
	$(BIN)/python train.py +domain=fb evolution.generations=30 hydra.run.dir=runs/quickstart-fb
	@echo "Next: $(BIN)/python -m cskill.evaluate runs/quickstart-fb   |   make tensorboard"

baseline: install  ## a short gradient-RL baseline on Flappy Ball (RecurrentPPO, 200k env steps) in runs/quickstart-fb-rppo
	$(BIN)/python baseline.py +domain=fb algo=recurrent_ppo total_timesteps=200000 hydra.run.dir=runs/quickstart-fb-rppo
	@echo "Next: $(BIN)/python generalize.py runs='[runs/quickstart-fb,runs/quickstart-fb-rppo]' grid_steps=3 episodes=1 include_unfinished=true"

results: install  ## rebuild every study in results/ from the committed networks (tools/make_results.py)
	$(BIN)/python tools/make_results.py

tensorboard: install
	$(BIN)/tensorboard --logdir runs

record: install
	$(BIN)/python -m envs.record --out flappy_ball.gif

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache site build
