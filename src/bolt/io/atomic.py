"""Atomic output: write to a temporary file beside the target, then rename over it."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path in the target's folder; on success rename it to ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp creates the file private (0600); give it the mode a plain open() would
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


_RENAME_EXCHANGE, _AT_FDCWD = 2, -100


def exchange_paths(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Swap two existing paths in one atomic step (Linux ``renameat2(RENAME_EXCHANGE)``).

    False where the kernel, the C library or the filesystem cannot (NFS, for one): the caller
    then falls back to two renames.  Any other failure raises OSError.
    """
    import ctypes
    import errno

    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EPERM):
        return False
    raise OSError(err, os.strerror(err), str(a), None, str(b))


_exchange = exchange_paths  # what replace_folder calls (tests replace it)


def is_replaceable_folder(path: str | os.PathLike, marker: str = "report.json") -> bool:
    """True if ``path`` is absent, an empty folder, or a folder an earlier Bolt run wrote
    (it holds ``marker``): the folders :func:`atomic_folder` may replace."""
    path = Path(path)
    if not path.exists():
        return True
    return path.is_dir() and (not any(path.iterdir()) or (path / marker).is_file())


@contextlib.contextmanager
def atomic_folder(path: str | os.PathLike, *, failed: str | os.PathLike | None = None):
    """Build a folder beside ``path`` and put it in place of ``path`` only on success.

    Yields a new, empty temporary folder in ``path``'s parent.  When the block ends normally
    the temporary folder replaces ``path`` in one rename (an exchange with the old folder
    where one exists, so no reader ever sees ``path`` missing or half written), and the old
    folder is removed.  When the block raises, ``path`` is left exactly as it was and the
    temporary folder is moved to ``failed`` (replacing an earlier one there) or removed.
    """
    import shutil

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    os.chmod(tmp, 0o777 & ~_umask())
    try:
        yield tmp
    except BaseException:
        if failed is None:
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            failed = Path(failed)
            shutil.rmtree(failed, ignore_errors=True)
            os.replace(tmp, failed)
        raise
    replace_folder(tmp, path)


def replace_folder(new: str | os.PathLike, final: str | os.PathLike, *, aside: str | os.PathLike | None = None) -> None:
    """Move the finished folder ``new`` to ``final``; an older ``final`` is replaced.

    ``final`` is never seen half-written, and never missing once it existed: where the
    filesystem can, the two folders are swapped in one step (the old one then lies at ``new``
    and is removed); elsewhere the old ``final`` is first renamed to ``aside`` (default: a
    ``.trash-*`` sibling) and the new one renamed into place, so a process killed between the
    two renames leaves the old folder at ``aside`` (where a caller such as the batch store can
    put it back), and a failed second rename puts it back at once.
    """
    import shutil
    import time

    new, final = Path(new), Path(final)
    if final.exists() and _exchange(new, final):
        shutil.rmtree(new, ignore_errors=True)  # the old folder, now at new
        return
    old = None
    if final.exists():
        old = Path(aside) if aside is not None else final.with_name(
            f".trash-{final.name}-{os.getpid()}-{time.monotonic_ns()}")
        os.rename(final, old)
    try:
        os.rename(new, final)
    except BaseException:
        if old is not None:
            os.rename(old, final)  # the earlier folder goes back
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask
