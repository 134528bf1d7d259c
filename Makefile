# frfid — one-command set-up: `make demo` and `make test` create .venv at the repo root and install frfid.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: install demo test lint sample-data validate bench fuzz clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev,plot]'
	touch $(STAMP)

install: $(STAMP)

demo: install
	$(BIN)/frfid info sample_data/paper_conn.uff

test: install
	$(BIN)/python -m pytest -q -n 2

lint: install
	$(BIN)/ruff check frfid tests scripts bench

sample-data: install
	$(BIN)/python scripts/make_sample_data.py sample_data

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis

bench: install
	$(BIN)/python bench/run.py

validate: install
	$(BIN)/python -m pytest -q -n 2 -m slow
