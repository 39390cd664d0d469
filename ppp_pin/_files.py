"""Result files appear whole or not at all: written to a temporary name, then renamed."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _default_mode() -> int:
    """The mode ``open()`` gives a new file (0o666 less the umask); mkstemp gives 0o600."""
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


def temporary_beside(target: Path) -> Path:
    """A new empty temporary file in ``target``'s folder (same file system, so rename is atomic)."""
    handle, path = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(handle)
    return Path(path)


def publish(temporary: Path, target: Path) -> None:
    """Give ``temporary`` the usual file mode and rename it onto ``target``."""
    os.chmod(temporary, _default_mode())
    os.replace(temporary, target)


def write_text(target: Path, text: str) -> None:
    """Write ``text`` to ``target`` atomically; no partial file remains on failure."""
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = temporary_beside(target)
    try:
        temporary.write_text(text, encoding="utf-8")
        publish(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
