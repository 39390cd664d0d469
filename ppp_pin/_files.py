"""Result files appear whole, and as a set, or not at all.

Every file is first written into a private staging folder ``DIR/.ppp-pin-tmp/PID-XXXXXXXX/``
(mode 0700, on the same file system as ``DIR``, so the final rename is atomic; ``PID`` is the
writing process). The staged files are then published together while the writer holds an
exclusive :func:`fcntl.flock` on ``DIR`` itself (no lock file is left behind) and blocks
SIGINT, SIGTERM and SIGHUP for the few renames, so two writers into one folder never
interleave their sets and a Ctrl-C cannot stop a set half published:

1. each existing target is backed up (a hard link, or a copy) into the staging folder, and a
   journal naming the targets is written there;
2. the staged files are renamed onto their targets, files that must go (the PNG of an earlier
   run saved now without a plot) are removed;
3. the journal and the staging folder are removed (and ``.ppp-pin-tmp`` when it is empty).

A failure in step 2 puts the backups back (the folder holds the old set, not a mix). A writer
killed outright (SIGKILL, a power cut) leaves its staging folder; the next writer into the same
folder finds it (its PID is no longer alive), rolls back a publication its journal says was
under way, and removes it.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import signal
import stat
import tempfile
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "STAGING_DIR",
    "check_target",
    "check_targets",
    "locked",
    "output_directory",
    "publish",
    "publish_set",
    "remove_stale",
    "save_result",
    "staging",
    "write_text",
]

STAGING_DIR = ".ppp-pin-tmp"
_JOURNAL = "publish.json"
_BACKUPS = "backups"
_DEFERRED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def output_directory(path: str | os.PathLike[str]) -> Path:
    """``path`` as a writable folder, created if missing; raises ResultFileError naming it."""
    from ppp_pin.errors import InvalidArgumentError, ResultFileError

    if not isinstance(path, (str, os.PathLike)):
        raise InvalidArgumentError(f"output directory must be a path, got {path!r}")
    if "\0" in os.fspath(path):
        raise InvalidArgumentError(f"output directory {path!r} holds a NUL character")
    directory = Path(path)
    try:
        if directory.exists() and not directory.is_dir():
            raise ResultFileError(f"output directory {directory} exists and is not a directory")
        directory.mkdir(parents=True, exist_ok=True)
    except ResultFileError:
        raise
    except OSError as exc:
        raise ResultFileError(f"cannot create output directory {directory}: {exc}") from exc
    if not os.access(directory, os.W_OK):
        raise ResultFileError(f"output directory {directory} is not writable")
    return directory


_KINDS = (
    (stat.S_ISLNK, "a symbolic link"),
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a fifo"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def check_target(target: str | os.PathLike[str]) -> Path:
    """``target`` as a Path, if it is absent or a regular file: the only things a ppp-pin
    output replaces. A symbolic link (even to a regular file), a folder, a fifo, a device or
    a socket there is refused, so that nothing is replaced by, or written through, an output.

    Raises:
        OutputTargetError: ``target`` exists and is not a regular file (naming what it is).
    """
    from ppp_pin.errors import OutputTargetError

    path = Path(target)
    try:
        mode = os.lstat(path).st_mode
    except OSError:  # absent, or not reachable (a parent that is a file): the write says why
        return path
    if stat.S_ISREG(mode):
        return path
    kind = next((name for test, name in _KINDS if test(mode)), "not a regular file")
    raise OutputTargetError(
        f"{path} is {kind}: ppp-pin replaces only regular files (and writes through no link); "
        "remove it or choose another path"
    )


def check_targets(directory: Path, names: Sequence[str]) -> None:
    """:func:`check_target` of each ``directory/name``."""
    for name in names:
        check_target(directory / name)


def _default_mode() -> int:
    """The mode ``open()`` gives a new file (0o666 less the umask); mkstemp gives 0o600."""
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Block SIGINT, SIGTERM and SIGHUP in this thread; a pending one is delivered on exit."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _DEFERRED)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextlib.contextmanager
def locked(directory: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``directory`` (every ppp-pin writer into it takes it),
    with SIGINT, SIGTERM and SIGHUP deferred: the block (a few renames or removals) runs
    whole. The holders keep it for milliseconds, so the wait for it is short too."""
    with _signals_deferred():
        handle = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX)
            yield
        finally:
            os.close(handle)  # releases the lock


def _pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (a dead writer whose parent has not
    reaped it, e.g. the worker of a killed report: orphans are not always reaped at once)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:  # no /proc: trust kill(pid, 0)
        return True
    return stat.rpartition(")")[2].split()[:1] not in (["Z"], ["X"])


def _owner(stage: Path) -> int | None:
    head = stage.name.split("-", 1)[0]
    return int(head) if head.isdigit() else None


def _roll_back(directory: Path, stage: Path, names: Sequence[str]) -> None:
    """Put each target ``names`` back as it was before the publication: its backup, or absent."""
    for name in names:
        backup = stage / _BACKUPS / name
        if backup.exists():
            os.replace(backup, directory / name)
        else:
            (directory / name).unlink(missing_ok=True)


def remove_stale(directory: Path) -> list[Path]:
    """Remove the staging folders in ``directory`` whose writer is no longer alive.

    A folder holding a journal (its writer died while publishing) is first rolled back; the
    staging root goes too when nothing is left in it. Call it holding :func:`locked`. Returns
    the folders removed.
    """
    root = directory / STAGING_DIR
    removed = []
    with contextlib.suppress(FileNotFoundError):
        for stage in sorted(root.iterdir()):
            pid = _owner(stage)
            if pid is None or pid == os.getpid() or _pid_alive(pid):
                continue
            journal = stage / _JOURNAL
            if journal.exists():
                with contextlib.suppress(OSError, ValueError):
                    _roll_back(directory, stage, json.loads(journal.read_text())["targets"])
            shutil.rmtree(stage, ignore_errors=True)
            removed.append(stage)
    with contextlib.suppress(OSError):
        root.rmdir()  # only when no writer stages there
    return removed


@contextlib.contextmanager
def staging(directory: Path) -> Iterator[Path]:
    """A new private folder ``directory/.ppp-pin-tmp/PID-XXXXXXXX/`` for this writer's files.

    Stale folders of dead writers are removed first. On exit the folder (and the staging root
    when it is empty) is removed, whatever happened.
    """
    root = directory / STAGING_DIR
    stage = None
    try:
        with locked(directory):
            remove_stale(directory)
            root.mkdir(mode=0o700, exist_ok=True)
            stage = Path(tempfile.mkdtemp(prefix=f"{os.getpid()}-", dir=root))
        yield stage
    finally:
        with locked(directory):
            if stage is not None:
                shutil.rmtree(stage, ignore_errors=True)
            with contextlib.suppress(OSError):
                root.rmdir()  # only when no other writer stages there


def publish(temporary: Path, target: Path) -> None:
    """Give ``temporary`` the usual file mode and rename it onto ``target``."""
    os.chmod(temporary, _default_mode())
    os.replace(temporary, target)


def _backup(target: Path, backup: Path) -> None:
    try:
        os.link(target, backup)
    except OSError:
        shutil.copy2(target, backup)


def publish_set(
    directory: Path, stage: Path, files: Mapping[str, Path], remove: Sequence[str] = ()
) -> dict[str, Path]:
    """Rename the staged ``files`` (target name → staged path) into ``directory`` as one set,
    and remove the targets named in ``remove``; all of it, or (on an OSError) none of it.

    Returns the published targets by name.
    """
    names = [*files, *(name for name in remove if name not in files)]
    backups = stage / _BACKUPS
    with locked(directory):
        check_targets(directory, names)
        backups.mkdir(exist_ok=True)
        for name in names:
            if (directory / name).exists():
                _backup(directory / name, backups / name)
        journal = stage / _JOURNAL
        journal.write_text(json.dumps({"targets": names}))
        try:
            for name, staged in files.items():
                publish(staged, directory / name)
            for name in remove:
                if name not in files:
                    (directory / name).unlink(missing_ok=True)
        except OSError:
            _roll_back(directory, stage, names)
            raise
        finally:
            journal.unlink(missing_ok=True)
    return {name: directory / name for name in files}


def write_text(target: Path, text: str) -> None:
    """Write ``text`` to ``target`` atomically; no partial file remains on failure. A target
    that is not a regular file is refused (:func:`check_target`) before anything is written."""
    write_with(target, lambda path: path.write_text(text, encoding="utf-8"))


def write_with(target: Path, write: Callable[[Path], None]) -> None:
    """``write(path)`` into a staged file, then published onto ``target`` atomically (e.g. a
    figure's ``savefig``); no partial file remains on failure, and a target that is not a
    regular file is refused (:func:`check_target`) before ``write`` runs."""
    check_target(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    with staging(target.parent) as stage:
        staged = stage / target.name
        write(staged)
        publish_set(target.parent, stage, {target.name: staged})


def save_result(
    result: Any,
    out_dir: str | os.PathLike[str],
    scope: Callable[[Path], None] | None = None,
) -> dict[str, Path]:
    """Write ``NAME.npz``, ``NAME.json`` and (given ``scope``) ``NAME.png`` of ``result`` as
    one set.

    ``result`` is an :class:`~ppp_pin.experiments.ExperimentResult` (its ``name``,
    ``npz_arrays()`` and ``summary()``); ``scope(path)`` writes its PNG (the result's
    :func:`ppp_pin.plotting.save_scope`). A new run id (a uuid4 in hex) is written as
    ``run_id`` into the json and as a 0-d array ``run_id`` into the npz. Without ``scope`` an
    earlier ``NAME.png`` is removed, so it is never taken for this run's.

    Raises:
        ResultFileError: ``out_dir`` cannot be created or written; the folder then holds the
            files it held before.
    """
    from ppp_pin.errors import ResultFileError

    directory = output_directory(out_dir)
    name = result.name
    run_id = uuid.uuid4().hex
    names = {"npz": f"{name}.npz", "json": f"{name}.json", "png": f"{name}.png"}
    check_targets(directory, list(names.values()))
    try:
        with staging(directory) as stage:
            staged = {names["npz"]: stage / names["npz"], names["json"]: stage / names["json"]}
            with open(staged[names["npz"]], "wb") as stream:
                np.savez(stream, **result.npz_arrays(), run_id=np.array(run_id))
            summary = {"name": name, "run_id": run_id, **result.summary()}
            text = json.dumps(summary, indent=2, allow_nan=False)
            staged[names["json"]].write_text(text + "\n")
            if scope is not None:
                staged[names["png"]] = stage / names["png"]
                scope(staged[names["png"]])
            published = publish_set(
                directory, stage, staged, remove=() if scope is not None else (names["png"],)
            )
    except OSError as exc:
        raise ResultFileError(f"cannot write results of {name} to {directory}: {exc}") from exc
    return {kind: published[file] for kind, file in names.items() if file in published}
