"""Reading a user's text file: UTF-8, a byte-order mark accepted, an
undecodable byte refused by file, line and column.

>>> import tempfile
>>> p = Path(tempfile.mkdtemp()) / "a.toml"
>>> _ = p.write_bytes(b"\\xef\\xbb\\xbffc = 10\\n")
>>> read_text(p, ValueError)
'fc = 10\\n'
>>> _ = p.write_bytes(b"# ok\\n# caf\\xe9\\n")
>>> try:
...     read_text(p, ValueError, label="a.toml")
... except ValueError as exc:
...     print(exc)
a.toml: line 2, column 6: byte 0xe9 is not UTF-8; accepted: UTF-8 text (a byte-order mark is accepted)
"""

from __future__ import annotations

import codecs
from pathlib import Path

__all__ = ["read_text", "ACCEPTED_TEXT"]

#: what a text file circuitgen reads may contain
ACCEPTED_TEXT = "UTF-8 text (a byte-order mark is accepted)"


def read_text(path: str | Path, error: type[Exception], label: str | None = None) -> str:
    """The text of the file ``path``, decoded as UTF-8 with a leading
    byte-order mark dropped; ``error`` (an exception class taking one
    message) naming ``label`` (default: the path), the line and column of
    the first byte that is not UTF-8. OSError is the caller's."""
    data = Path(path).read_bytes()
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8):]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = data[:exc.start]
        line = before.count(b"\n") + 1
        column = exc.start - (before.rfind(b"\n") + 1) + 1
        raise error(f"{label or path}: line {line}, column {column}: byte "
                    f"0x{data[exc.start]:02x} is not UTF-8; accepted: {ACCEPTED_TEXT}") from None
