# Set-up and entry points.  `make demo` and `make test` do everything on a fresh machine.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.bolt-installed
PYTHON ?= python3

.PHONY: setup demo test clean

$(STAMP): pyproject.toml tools/gltf-validator/package.json tools/gltf-validator/package-lock.json
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# torch==2.13.0 is pinned in pyproject: the CPU build (a larger range would fetch a CUDA build)
	$(PY) -m pip install --quiet -e ".[test]"
	cd tools/gltf-validator && npm ci --no-audit --no-fund --loglevel=error
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/bolt demo --out bolt-demo

test: $(STAMP)
	$(PY) -m pytest

clean:
	rm -rf $(VENV) tools/gltf-validator/node_modules bolt-demo
