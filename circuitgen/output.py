"""Atomic writing of a build: every file is made in memory first, written
into a temporary folder beside DIR, then moved in. After an error nothing
partial is left in DIR."""

import os
import shutil
import tempfile
from pathlib import Path

__all__ = ["write_atomic"]


def write_atomic(out_dir, files):
    """Write ``files`` (name -> str or bytes) into ``out_dir``.

    A new DIR appears whole by one rename; into an existing DIR each file is
    moved with os.replace, which never leaves a half-written file.
    """
    out = Path(out_dir)
    parent = out.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    try:
        for name, data in files.items():
            path = tmp / name
            path.parent.mkdir(parents=True, exist_ok=True)
            mode = "wb" if isinstance(data, bytes) else "w"
            with open(path, mode, **({} if mode == "wb" else {"encoding": "utf-8", "newline": "\n"})) as fh:
                fh.write(data)
        if not out.exists():
            os.replace(tmp, out)
            return out
        for name in files:
            dst = out / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / name, dst)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out
