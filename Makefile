# Two set-up commands for a fresh clone: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install demo test test-all lint bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# torch first and pinned: this machine has the CPU wheel; unpinned torch is a multi-GB CUDA build.
	# Ray (the ray extra) does not depend on torch, so the pinned CPU wheel satisfies everything.
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e '.[dev,ray,web]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	rm -rf runs/demo-tictactoe
	$(VENV)/bin/selfplay train alphazero --game tictactoe --out runs/demo-tictactoe
	$(VENV)/bin/selfplay arena --game tictactoe --agents az:runs/demo-tictactoe/best.pt,sims=50 minimax random --games 40 --seed 0 --db runs/demo-tictactoe/arena.sqlite --plot runs/demo-tictactoe/ratings.png

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# Both cores (pytest-xdist, work stealing by test): the suite stays under 5 minutes on a 2-core machine.
test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest -m "not slow" -q -n 2 --dist worksteal

test-all: $(STAMP)
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -q

bench: $(STAMP)
	$(VENV)/bin/selfplay bench engines --seconds 3

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache .ruff_cache
