# The two commands a new user needs: `make demo` and `make test`. Both create .venv themselves.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/offboard demo

test: $(STAMP)
	$(BIN)/ruff check offboard sim tools tests examples
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/offboard bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
