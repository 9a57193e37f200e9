# cskill: `make test` and `make train` install everything into .venv first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.install-stamp
export OMP_NUM_THREADS ?= 1
export SDL_AUDIODRIVER ?= dummy

.PHONY: install test bench train tensorboard record clean

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

test: install
	$(BIN)/python -m pytest -q

bench: install
	$(BIN)/python -m bench

train: install
	$(BIN)/python train.py +domain=fb evolution.generations=30 hydra.run.dir=runs/quickstart-fb
	@echo "TensorBoard: make tensorboard  (or: $(BIN)/tensorboard --logdir runs)"

tensorboard: install
	$(BIN)/tensorboard --logdir runs

record: install
	$(BIN)/python -m envs.record --out flappy_ball.gif

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache
