"""The soak of benchmarks/soak.py, shortened: ``pytest -m slow tests/test_soak.py``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_soak_leaves_no_process_no_temporary_and_consistent_results():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "soak.py"), "--count", "60", "--json"],
        capture_output=True, text=True, env=env, timeout=1800, check=False,
    )
    verdict = json.loads(done.stdout)
    assert verdict["wrong_status"] == []
    assert verdict["processes_left"] == []
    assert verdict["temporaries"] == []
    assert verdict["inconsistent_sets"] == 0 and verdict["problems"] == []
    assert verdict["result_sets"] > 0 and verdict["sweep_sets"] > 0
    assert verdict["peak_memory_bytes"] < verdict["memory_limit_bytes"]
    assert done.returncode == 0
