"""Atomic file writes: every file the project writes goes through ``atomic_path`` (the
results store's lock file, which holds only a process id, aside)."""
from __future__ import annotations

import contextlib
import errno
import os
import shutil
import tempfile
from pathlib import Path
from typing import Callable


class StorageError(OSError):
    """A file could not be written (full or read-only disk, no permission): one line
    naming the path and the cause.  The earlier file, if any, is kept."""

    def __init__(self, path, cause: str, code: int | None = None):
        super().__init__(code, f"cannot write {path}: {cause}")
        self.path = Path(path)

    def __str__(self) -> str:
        return self.strerror


def _umask() -> int:
    """The process's umask, read from /proc where Linux shows it (setting and restoring
    it, the portable way, races with other threads writing files meanwhile)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, overwrite: bool = True, size: int = 0):
    """Yield a temporary path in the folder of ``path``; on success it becomes ``path``.

    The temporary file gets the permissions a new file would (0666 less the umask); on
    leaving the block it is fsynced and renamed into place and the folder is fsynced,
    so a reader sees either the old file or the complete new one.  With ``size`` (the
    bytes to be written) the free space is checked first.  Any OSError becomes a
    StorageError naming the path and the cause; on any error the temporary file is
    removed and the earlier file kept.  With ``overwrite`` False an existing ``path``
    raises FileExistsError (also if it appears meanwhile: the rename is a link).
    """
    path = Path(path)
    if not overwrite and path.exists():
        raise FileExistsError(f"{path} exists")
    try:
        if size and shutil.disk_usage(path.parent).free < size + 65536:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
        os.close(fd)
    except OSError as e:
        raise StorageError(path, e.strerror or str(e), e.errno) from None
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        yield Path(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        if overwrite:
            os.replace(tmp, path)
        else:
            _place_new(tmp, path)
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    except FileExistsError:
        _remove(tmp)
        raise
    except OSError as e:
        _remove(tmp)
        if isinstance(e, StorageError):
            raise
        raise StorageError(path, e.strerror or str(e), e.errno) from None
    except BaseException:
        _remove(tmp)
        raise


def atomic_write(path: str | os.PathLike, write: Callable[[Path], None],
                 overwrite: bool = True, size: int = 0) -> Path:
    """Create ``path`` by ``write(tmp)`` on a temporary file (``atomic_path``)."""
    with atomic_path(path, overwrite, size) as tmp:
        write(tmp)
    return Path(path)


def _place_new(tmp: str, path: Path) -> None:
    """Rename ``tmp`` to ``path`` unless ``path`` exists: a hard link, which fails if it does;
    on a file system without hard links, a check and a rename (a narrow race)."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise
    except OSError as e:
        if e.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EXDEV,
                           errno.EMLINK):
            raise
        if path.exists():
            raise FileExistsError(f"{path} exists") from None
        os.replace(tmp, path)
        return
    os.unlink(tmp)


def _remove(tmp: str) -> None:
    """Remove a temporary file; on a read-only disk there may be nothing one can do."""
    try:
        Path(tmp).unlink(missing_ok=True)
    except OSError:
        pass
