"""Result files appear whole or not at all: written to a temporary name, then renamed."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def output_directory(path: str | os.PathLike[str]) -> Path:
    """``path`` as a writable folder, created if missing; raises ResultFileError naming it."""
    from ppp_pin.errors import ResultFileError

    directory = Path(path)
    if directory.exists() and not directory.is_dir():
        raise ResultFileError(f"output directory {directory} exists and is not a directory")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultFileError(f"cannot create output directory {directory}: {exc}") from exc
    if not os.access(directory, os.W_OK):
        raise ResultFileError(f"output directory {directory} is not writable")
    return directory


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
