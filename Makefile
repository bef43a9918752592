# Set-up and entry points.  `make demo` and `make test` do everything on a fresh machine.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.bolt-installed
PYTHON ?= python3
# Blender as a Python module, a real client the tests import characters into; bpy 5.0.1 pins
# numpy<2, so it gets its own environment (tests/io/test_blender.py runs it in a subprocess)
BLENDER_VENV ?= .venv-blender
BLENDER_STAMP := $(BLENDER_VENV)/.bpy-installed
# the suite runs in this many pytest-xdist workers, one test file per worker at a time (module
# fixtures are built once); 2 on 2 cores took 551 s against 849-929 s in one process
TEST_WORKERS ?= 2

.PHONY: setup demo test clean

$(STAMP): pyproject.toml tools/gltf-validator/package.json tools/gltf-validator/package-lock.json \
		tools/threejs/package.json tools/threejs/package-lock.json
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# torch==2.13.0 is pinned in pyproject: the CPU build (a larger range would fetch a CUDA build)
	$(PY) -m pip install --quiet -e ".[test]"
	cd tools/gltf-validator && npm ci --no-audit --no-fund --loglevel=error
	cd tools/threejs && npm ci --no-audit --no-fund --loglevel=error
	touch $(STAMP)

$(BLENDER_STAMP):
	test -x $(BLENDER_VENV)/bin/python || $(PYTHON) -m venv $(BLENDER_VENV)
	$(BLENDER_VENV)/bin/python -m pip install --quiet "bpy==5.0.1"
	touch $(BLENDER_STAMP)

setup: $(STAMP) $(BLENDER_STAMP)

demo: $(STAMP)
	$(VENV)/bin/bolt demo --out bolt-demo

test: $(STAMP) $(BLENDER_STAMP)
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadfile

clean:
	rm -rf $(VENV) $(BLENDER_VENV) tools/gltf-validator/node_modules tools/threejs/node_modules bolt-demo
