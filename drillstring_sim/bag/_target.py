"""Where a bag's bytes go, shared by both bag writers: a path (atomic or direct) or a stream.

``atomic=True``: a hidden temporary file in the target's directory, fsync'ed and renamed over
the target by :meth:`BagTarget.commit`; :meth:`BagTarget.discard` removes it, so a failed write
never leaves a half-written file under the final name. ``atomic=False``: the target path itself
(a live recording is visible while it runs). A caller's stream is flushed, never closed.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path
from typing import IO

from drillstring_common.errors import BagError, ParameterError


class BagTarget:
    """The output of one bag writer.

    Parameters
    ----------
    target : str, os.PathLike or binary stream
        Output path, or a writable binary stream (behaves like ``atomic=False``).
    atomic : bool
        Path targets only: write a temporary file, rename it on :meth:`commit`.

    Raises
    ------
    BagError
        If the file cannot be created, naming the path and the OS reason.
    ParameterError
        If ``target`` is neither a path nor a writable stream.
    """

    def __init__(self, target: str | os.PathLike[str] | IO[bytes], atomic: bool) -> None:
        self.path: Path | None = None
        self.tmp: Path | None = None
        self.owns_stream = False
        if isinstance(target, (str, os.PathLike)):
            self.path = Path(target)
            self.stream: IO[bytes] = self._open_file(self.path, atomic)
            self.owns_stream = True
        elif callable(getattr(target, "write", None)):
            self.stream = target
        else:
            raise ParameterError(f"target {target!r}: must be a path or a writable binary stream")

    @property
    def name(self) -> str:
        """The final path, or ``<stream>``, for messages."""
        return str(self.path) if self.path is not None else "<stream>"

    @property
    def file_name(self) -> str:
        """The final file's name (``bag.mcap`` for a stream): the rosbag2 record's file list."""
        return self.path.name if self.path is not None else "bag.mcap"

    def commit(self) -> None:
        """Flush; for an owned file fsync and close it; for an atomic one rename it into place.

        One fsync at the end, so the rename never exposes a file whose data is not on disk
        yet. Raises the ``OSError`` of a failing step (the caller words and discards).
        """
        self.stream.flush()
        if self.owns_stream:
            os.fsync(self.stream.fileno())
            self.stream.close()
        if self.tmp is not None and self.path is not None:
            os.replace(self.tmp, self.path)
            self.tmp = None

    def discard(self) -> None:
        """Close an owned file and remove an atomic write's temporary file."""
        if self.owns_stream:
            try:
                self.stream.close()
            except OSError:
                pass  # e.g. ENOSPC again while flushing the buffer; the file is being dropped
        if self.tmp is not None:
            try:
                os.unlink(self.tmp)
            except FileNotFoundError:
                pass
            self.tmp = None

    def error(self, action: str, exc: OSError) -> BagError:
        """``cannot <action> bag <path>: <OS reason>``."""
        reason = exc.strerror or str(exc)
        return BagError(f"cannot {action} bag {self.name}: {reason}")

    def _open_file(self, path: Path, atomic: bool) -> IO[bytes]:
        if path.is_dir():
            raise BagError(f"cannot create bag {path}: is a directory")
        if not atomic:
            try:
                return open(path, "wb")  # closed in commit() or discard()
            except OSError as exc:
                raise self.error("create", exc) from exc
        # O_EXCL with a random name, not tempfile.mkstemp: mkstemp forces mode 0600, and the
        # renamed bag should get the usual umask-derived permissions.
        for _ in range(16):
            tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.part"
            try:
                fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            except FileExistsError:
                continue
            except OSError as exc:
                raise self.error("create", exc) from exc
            self.tmp = tmp
            return os.fdopen(fd, "wb")
        raise BagError(f"cannot create bag {path}: no free temporary name in {path.parent}")
