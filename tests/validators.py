"""Real validators used by the tests (Khronos glTF-Validator through Node.js)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GLTF_SCRIPT = ROOT / "tools" / "gltf-validator" / "validate.js"


def gltf_validate(path) -> dict:
    """The validator's JSON report for ``path``; skips (or fails in CI) when it is not installed."""
    node = shutil.which("node")
    installed = (ROOT / "tools" / "gltf-validator" / "node_modules" / "gltf-validator").is_dir()
    if node is None or not installed:
        message = "glTF-Validator not installed: run `make setup` (needs node and npm)"
        if os.environ.get("BOLT_REQUIRE_VALIDATORS"):
            pytest.fail(message)
        pytest.skip(message)
    run = subprocess.run([node, str(GLTF_SCRIPT), str(path)], capture_output=True, text=True, timeout=120)
    if run.returncode == 2:
        raise RuntimeError(run.stderr)
    return json.loads(run.stdout)


def assert_gltf_clean(path) -> dict:
    report = gltf_validate(path)
    issues = report["issues"]
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, json.dumps(issues["messages"], indent=1)
    return report
