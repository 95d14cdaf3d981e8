# The two commands: `make run` (the whole platform on its embedded default) and `make test` (every test).
# The interpreter the venv is made from: the distribution's /usr/bin/python3 when it is 3.11 or newer and
# can make a venv, else python3 on PATH (`make PYTHON=...` picks another). Debian's is linked statically
# against libpython; a build on a shared libpython (pyenv's --enable-shared, say) runs the control loop with
# about a fifth more instructions per tick (the benchmark report names the interpreter it ran on).
PYTHON ?= $(shell /usr/bin/python3 -c 'import sys, ensurepip; sys.exit(sys.version_info < (3, 11))' 2>/dev/null \
	&& echo /usr/bin/python3 || echo python3)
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
