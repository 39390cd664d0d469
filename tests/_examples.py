"""Running example scripts and ``python -m`` commands as subprocesses, all started at once.

Shared by the ``test_examples_*`` modules: every command starts before any is waited for, so
a module's examples cost about as long as its slowest one. Output is read as UTF-8 (the
callers' environments set ``PYTHONIOENCODING=utf-8``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run_at_once(
    commands: Mapping[str, tuple[Sequence[str], Path]],
    env: Mapping[str, str],
    timeout: float,
) -> dict[str, subprocess.CompletedProcess]:
    """Each command's (interpreter arguments, working folder) run with ``sys.executable`` and
    ``env``, all started first, then each waited for at most ``timeout`` [s]."""
    running = {
        key: subprocess.Popen(
            [sys.executable, *args],
            cwd=cwd,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            encoding="utf-8",
        )
        for key, (args, cwd) in commands.items()
    }
    done = {}
    for key, process in running.items():
        stdout, stderr = process.communicate(timeout=timeout)
        done[key] = subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)
    return done


def run_into_folders(
    tmp_path_factory: pytest.TempPathFactory, scripts: Iterable[str]
) -> dict[str, tuple[subprocess.CompletedProcess, Path]]:
    """Each script (a path from the repository root) run from the root with no display and the
    Agg backend, given a fresh output folder of its own as its argument; its completed
    process and that folder."""
    env = {**os.environ, "PYTHONIOENCODING": "utf-8", "MPLBACKEND": "Agg"}
    env.pop("DISPLAY", None)
    folders = {script: tmp_path_factory.mktemp(Path(script).stem) for script in scripts}
    commands = {script: ([str(ROOT / script), str(out)], ROOT) for script, out in folders.items()}
    done = run_at_once(commands, env, timeout=300)
    return {script: (done[script], out) for script, out in folders.items()}
