# mapyard: `make run` and `make test` set themselves up (virtual environment in .venv).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint bench clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "mapyard needs Python >= 3.11")'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $@

run: $(STAMP)
	$(BIN)/mapyard serve --data-dir out/service --seed-sample --anonymous-read

lint: $(STAMP)
	$(BIN)/ruff format --check src tests bench
	$(BIN)/ruff check src tests bench
	$(BIN)/mypy
	$(BIN)/lint-imports

test: lint
	$(BIN)/python -m pytest --cov --cov-report=term:skip-covered

bench: $(STAMP)
	test -f bench/out/spherical_fine.bt || $(BIN)/python bench/make_large_map.py
	$(BIN)/python bench/extract.py
	$(BIN)/python bench/graph_agreement.py

clean:
	rm -rf $(VENV) out build bench/out bench/build
