# craft_ui: `make serve` and `make test` work on a fresh machine (they create .venv).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
PY     := $(BIN)/python
BOARD  ?=
PORT   ?= 8080

.PHONY: serve test lint fmt install dev chromium bench clean

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/activate pyproject.toml
	$(PY) -m pip install --quiet -e .
	touch $@

# torch's CPU build (the learned tracer's extra) where a wheel of it is at hand; the package
# index's default torch is a multi-GB CUDA build. Without it the learned tracer's tests skip.
TORCH_WHEELS ?= /opt/wheels

$(VENV)/.dev-installed: $(VENV)/.installed
	$(PY) -m pip install --quiet -e '.[dev,plots,ray]'
	@if ls $(TORCH_WHEELS)/torch-2.13.0+cpu-*.whl >/dev/null 2>&1; then \
	  $(PY) -m pip install --quiet --find-links $(TORCH_WHEELS) -e '.[learned]'; \
	else echo "no CPU torch wheel in $(TORCH_WHEELS): the learned tracer's tests will skip"; fi
	touch $@

install: $(VENV)/.installed

dev: $(VENV)/.dev-installed chromium

# Browser tests drive Debian's Chromium; never a downloaded browser build.
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  echo "installing Debian's chromium for the browser tests"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) >/dev/null; }

serve: install
	$(BIN)/craft-ui serve $(BOARD) --port $(PORT)

lint: $(VENV)/.dev-installed
	$(BIN)/ruff check craft_ui tests
	$(BIN)/ruff format --check craft_ui tests
	$(BIN)/pyright

fmt: $(VENV)/.dev-installed
	$(BIN)/ruff check --fix craft_ui tests
	$(BIN)/ruff format craft_ui tests

test: dev lint
	$(BIN)/pytest -q

bench: install
	$(PY) -m craft_ui.bench.plan_speed

clean:
	rm -rf $(VENV) test-artifacts .pytest_cache .ruff_cache
