# The two commands: `make run` (the whole platform on its embedded default) and `make test` (every test).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PY_STAMP := $(VENV)/.installed
NPM_STAMP := frontend/node_modules/.installed
DIST := frontend/dist/index.html
FRONTEND_SOURCES := $(shell find frontend/src frontend/index.html frontend/vite.config.ts frontend/tsconfig.json -type f 2>/dev/null)

.PHONY: run test test-python test-frontend install frontend benchmarks clean

run: install frontend
	$(PY) -m backend.launcher

test: install frontend test-frontend test-python  # pytest last: its summary closes the run

test-python: install frontend
	$(PY) -m pytest

test-frontend: $(NPM_STAMP)
	cd frontend && npm test

install: $(PY_STAMP)

frontend: $(DIST)

$(PY_STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

$(NPM_STAMP): frontend/package.json frontend/package-lock.json
	cd frontend && npm ci --no-audit --no-fund --loglevel=error
	touch $@

$(DIST): $(NPM_STAMP) $(FRONTEND_SOURCES)
	cd frontend && npm run build

benchmarks: install
	$(PY) -m benchmarks

clean:
	rm -rf $(VENV) frontend/node_modules frontend/dist
