"""Output files: checked before any work starts, written through a temporary file, never half-written.

Every writer of walksim (``run --json``, ``run --rerun``, ``check --json``, ``check --rerun-dir``,
``sweep --out``, ``sweep --rerun-dir``) goes through this module:

- ``check_output(path, option)`` before any simulation: the directory must exist and be writable;
  the path may name nothing or a regular file. A symlink is followed (its target is what is
  checked and later replaced, so the link stays and points at the new content); a directory,
  FIFO, device or socket is refused.
- ``check_directory(path, option)``: a writable directory (for ``--rerun-dir``).
- ``atomic_write(path)``: a context manager yielding a temporary path in the target's directory;
  on success the temporary file replaces the target (``os.replace``), on any error it is removed.

Every refusal is a ``ScenarioError`` of one line naming the option and the path.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import ScenarioError


def resolve(path: str | os.PathLike) -> Path:
    """The file a write to ``path`` lands in: a symlink's final target (a dangling one too)."""
    return Path(os.path.realpath(path))


def check_output(path: str | os.PathLike, option: str) -> Path:
    """Refuse (``ScenarioError``, one line) a path that a write could not replace safely; return
    the resolved path that ``atomic_write`` will replace."""
    target = resolve(path)
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise ScenarioError(f"{option} {path}: cannot use it: {exc.strerror}") from None
    if mode is not None and not stat.S_ISREG(mode):
        kind = ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else
                "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "not a regular file")
        raise ScenarioError(f"{option} {path}: is {kind} (valid: a new or regular file in a writable directory)")
    parent = target.parent
    if not parent.is_dir():
        raise ScenarioError(f"{option} {path}: no such directory {str(parent)!r}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ScenarioError(f"{option} {path}: directory {str(parent)!r} is not writable")
    return target


def check_directory(path: str | os.PathLike, option: str) -> Path:
    """Refuse a path that is not an existing, writable directory."""
    if not os.path.isdir(path):
        raise ScenarioError(f"{option} {path}: no such directory")
    if not os.access(path, os.W_OK | os.X_OK):
        raise ScenarioError(f"{option} {path}: directory is not writable")
    return Path(path)


def temporary(path: str | os.PathLike, option: str = "output") -> str:
    """A new empty temporary file next to ``path``'s target (for a writer that needs a path, like
    a rerun recording); ``commit`` moves it into place, ``discard`` removes it."""
    target = check_output(path, option)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise ScenarioError(f"{option} {path}: cannot write: {exc.strerror or exc}") from None
    os.close(fd)
    return tmp


def commit(tmp: str, path: str | os.PathLike, option: str = "output") -> None:
    """Replace ``path``'s target by ``tmp`` (checked again first, so that a directory or device put
    there meanwhile is not swapped out); ``tmp`` is removed on any failure."""
    try:
        target = check_output(path, option)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except OSError as exc:
        raise ScenarioError(f"{option} {path}: cannot write: {exc.strerror or exc}") from None
    finally:
        discard(tmp)


def discard(tmp: str | None) -> None:
    """Remove a temporary file if it is still there."""
    if tmp is not None:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, option: str = "output") -> Iterator[str]:
    """Yield a temporary path next to ``path``'s target; on success it replaces the target
    (``commit``), on any error it is removed and an ``OSError`` becomes a one-line
    ``ScenarioError``."""
    tmp = temporary(path, option)
    try:
        yield tmp
    except OSError as exc:
        discard(tmp)
        raise ScenarioError(f"{option} {path}: cannot write: {exc.strerror or exc}") from None
    except BaseException:
        discard(tmp)
        raise
    commit(tmp, path, option)


def write_text(path: str | os.PathLike, text: str, option: str = "output") -> None:
    """Write ``text`` to ``path`` atomically (see ``atomic_write``)."""
    with atomic_write(path, option) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
