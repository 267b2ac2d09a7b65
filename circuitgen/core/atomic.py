"""Atomic writing of a build: every file is made in memory first, written
into a temporary folder, then moved in. After an error (or a SIGINT) nothing
partial is left in DIR, and DIR is as it was. :func:`locked_folder` holds a
build folder for one writing command at a time."""


from __future__ import annotations

import fcntl
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from circuitgen.core.errors import BuildFolderError

__all__ = ["write_atomic", "locked_folder", "LOCK_FILE"]

#: the lock file of a build folder while a command writes it (removed after;
#: left by a killed process it holds no lock: the kernel drops a dead
#: process's flock, and the next command takes it and removes the file)
LOCK_FILE = ".circuitgen.lock"

_ACCEPTED = "must be a folder that exists or can be created, and can be written"


def _fail(out: Path, what: str, exc: BaseException | None = None,
          param: str = "--out") -> BuildFolderError:
    why = f" ({exc.strerror or exc})" if isinstance(exc, OSError) else ""
    accepted = _ACCEPTED if param == "--out" else "must be a build folder that can be written"
    return BuildFolderError(f"{param} = {out}: {what}{why}; {accepted}")


def _missing_ancestors(path: Path) -> list[Path]:
    """The folders of ``path`` and above that do not exist, deepest first."""
    out: list[Path] = []
    p = path
    while not p.exists() and not p.is_symlink() and p != p.parent:
        out.append(p)
        p = p.parent
    return out


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


def write_atomic(out_dir: str | Path, files: Mapping[str, str | bytes],
                 remove: Iterable[str] = (), param: str = "--out") -> Path:
    """Write ``files`` (name -> str or bytes) into ``out_dir`` and delete the
    entries named in ``remove`` (files or folders) from it, all or nothing.

    A new DIR appears whole by one rename. In an existing DIR the old
    entries that are replaced or removed are first moved aside into the
    temporary folder, then the new files are moved in; if any step fails
    every move is undone, so DIR is either the old one or the new one.
    Folders and files get the usual permissions (0o777 / 0o666 less the
    umask). Raises BuildFolderError (naming ``param``, the option or
    argument that gave DIR) if DIR names a file or cannot be created or
    written; nothing is left on disk then.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise _fail(out, "names a file", param=param)
    exists = out.is_dir()
    if exists and not os.access(out, os.W_OK | os.X_OK):
        raise _fail(out, "the folder cannot be written", param=param)
    created = [] if exists else _missing_ancestors(out.absolute().parent)
    try:
        for p in reversed(created):
            p.mkdir()
        # beside a new DIR (so that it appears by one rename), inside an old one
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.",
                                    dir=out if exists else out.absolute().parent))
    except OSError as exc:
        _rmdirs(created)
        raise _fail(out, "cannot be written" if exists else "cannot be created", exc,
                    param) from None
    try:
        new = tmp / "new"       # made by mkdir, so with the umask's mode (mkdtemp: 0o700)
        new.mkdir()
        for name, data in files.items():
            path = new / name
            path.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(data, bytes):
                path.write_bytes(data)
            else:
                with open(path, "w", encoding="utf-8", newline="\n") as fh:
                    fh.write(data)
        if not exists:
            os.replace(new, out)
            return out
        _swap_in(out, new, tmp / "old", files, remove)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        _rmdirs(created)
        raise _fail(out, "cannot be written", exc, param) from None
    except BaseException:                       # a SIGINT: undone as an error is
        shutil.rmtree(tmp, ignore_errors=True)
        _rmdirs(created)
        raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out


def _rmdirs(created: list[Path]) -> None:
    for p in created:                          # deepest first
        try:
            p.rmdir()
        except OSError:
            pass


def _swap_in(out: Path, new: Path, old: Path, files: Mapping[str, str | bytes],
             remove: Iterable[str]) -> None:
    """Move the old entries of ``files`` and ``remove`` from ``out`` into
    ``old``, then ``new``'s files into ``out``; undo every move on error."""
    moved_out: list[str] = []
    moved_in: list[str] = []
    try:
        for name in list(files) + [r for r in remove if r not in files]:
            src = out / name
            if src.exists() or src.is_symlink():
                dst = old / name
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, dst)
                moved_out.append(name)
        for name in files:
            dst = out / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(new / name, dst)
            moved_in.append(name)
    except BaseException:                       # an OSError or a SIGINT
        for name in reversed(moved_in):
            try:
                os.replace(out / name, new / name)
            except OSError:
                pass
        for name in reversed(moved_out):
            try:
                os.replace(old / name, out / name)
            except OSError:
                pass
        raise


def _take(path: Path) -> int:
    """An open descriptor of the lock file ``path`` holding its exclusive
    flock; BlockingIOError if another process holds it. The file is
    opened again if it was replaced meanwhile (a holder removes it when
    done), so that two processes never hold locks on different files."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if os.fstat(fd).st_ino == os.stat(path).st_ino:
                return fd
        except FileNotFoundError:
            pass
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)


def _holder(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        return ""


@contextmanager
def locked_folder(folder: str | Path, command: str, param: str = "--out",
                  writes: str = "") -> Iterator[Path]:
    """Hold the build folder ``folder`` for ``command`` (``build``,
    ``verify`` ...): an exclusive flock on its :data:`LOCK_FILE`, taken
    before anything is simulated or written and released (the file
    removed) after. A folder another command holds, one that names a
    file, cannot be created or cannot be written is a BuildFolderError
    naming ``param`` and the folder (``writes``: what the command puts
    there, for the message). A folder made here and left empty is removed
    again, so a refused build leaves nothing."""
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise _fail(out, "names a file", param=param)
    created = [] if out.is_dir() else _missing_ancestors(out.absolute())
    try:
        for p in reversed(created):
            p.mkdir()
    except OSError as exc:
        _rmdirs(created)
        raise _fail(out, "cannot be created", exc, param) from None
    lock = out / LOCK_FILE
    try:
        fd = _take(lock)
    except BlockingIOError:
        who = _holder(lock)
        raise BuildFolderError(f"{param} = {out}: folder in use by another circuitgen command"
                               f"{f' ({who})' if who else ''}; one command writes a build "
                               "folder at a time: wait for it to finish or use another "
                               "folder") from None
    except OSError as exc:
        _rmdirs(created)
        what = f"{command} writes {writes} there" if writes else f"{command} writes there"
        raise _fail(out, f"the folder cannot be written ({what})", exc, param) from None
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{command}, pid {os.getpid()}\n".encode())
        yield out
    finally:
        try:
            os.unlink(lock)             # before the unlock: a waiter reopens (_take)
        except OSError:
            pass
        os.close(fd)
        _rmdirs(created)
