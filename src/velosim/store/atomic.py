"""Atomic file writes: a file is either written whole or not at all.

Everything velosim writes for a user (CSV, plots, reports, exported roads) goes through
``atomic_path``: the content is written to a temporary file in the same directory, flushed to
disk, then renamed over the target, so a crash or an error never leaves a half-written file.

The target's directory must exist: a missing one is a ``FileNotFoundError`` naming it (which
the callers report as one line), never created, so that a typo in a path does not become a
new directory tree (as root, ``/nonexistent/x.csv`` would have made ``/nonexistent``). A
command that makes its output directory does so itself, one level (``velosim ride --out``).
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    Raises FileNotFoundError (before anything is written) if the directory of ``path`` does
    not exist or is not a directory.

    The suffix of ``path`` is kept on the temporary file so that writers that infer the format
    from the extension (Matplotlib's ``savefig``) still work.
    """
    target = Path(path)
    if not target.parent.is_dir():
        reason = "not a directory" if target.parent.exists() else "no such directory"
        raise FileNotFoundError(errno.ENOENT, reason, str(target.parent))
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix or ".tmp",
                                    dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp creates the file 0600; give the result the permissions a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding=encoding)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
