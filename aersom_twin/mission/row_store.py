"""Bounded-memory stores of a run's rows (the runner's ``rows[topic]``), read back as equal row dicts.

A run makes ~1.5 MB of row dicts per simulated second; ``ColumnStore`` keeps a topic's rows of
numbers, booleans and fixed-length (optionally null) number vectors (``mission.rows.SCHEMAS``) as
float64 rows in fixed-size chunks, and writes every full chunk to an anonymous temporary file, so
the memory it holds stays one chunk whatever the run's length. Reading back (iteration, indexing,
``len``) decodes the same dicts: float64 keeps every value exactly (ints and bools as small whole
numbers), so metrics computed from the store and from the original rows agree bit for bit. A topic
with strings (``/events``, a few rows per phase) stays a plain list (``store_for``).

Imports numpy and mission.rows only.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from aersom_twin.mission.rows import SCHEMAS

CHUNK_ROWS = 2048  # rows per chunk (the /state chunk: 2048 x 70 float64 = 1.1 MB)

_NUM, _INT, _BOOL, _VEC = 0, 1, 2, 3


def _layout(props: dict) -> list[tuple[str, int, int, bool]] | None:
    """(key, kind, length, nullable) per field of a schema's properties; None if a field is not numeric."""
    out = []
    for key, s in props.items():
        nullable = "anyOf" in s
        if nullable:
            s = next(x for x in s["anyOf"] if x.get("type") != "null")
        t = s.get("type")
        if t == "number":
            out.append((key, _NUM, 1, False))
        elif t == "integer":
            out.append((key, _INT, 1, False))
        elif t == "boolean":
            out.append((key, _BOOL, 1, False))
        elif t == "array" and s.get("items", {}).get("type") == "number" and s.get("minItems") == s.get("maxItems"):
            out.append((key, _VEC, int(s["maxItems"]), nullable))
        else:
            return None
    return out


def _codecs(layout: list[tuple[str, int, int, bool]]):
    """(flatten, decode) compiled for ``layout``: ``flatten(row)`` the flat float row (a list whose
    length is the store's width unless a vector field has the wrong length), ``decode(flat)`` the row
    dict back. Generated once per store: one expression per field instead of a loop over the layout
    with a branch per field on every row (5 rows per 5 ms tick)."""
    parts, fields = [], []
    i = 0
    for key, kind, n, nullable in layout:
        k = f"r[{key!r}]"
        if kind == _VEC:
            if nullable:
                parts.append(f"*((1.0,) + _Z{n} if {k} is None else (0.0, *{k}))")
                fields.append(f"{key!r}: None if f[{i}] else f[{i + 1}:{i + 1 + n}]")
                i += 1 + n
            else:
                parts.append(f"*{k}")
                fields.append(f"{key!r}: f[{i}:{i + n}]")
                i += n
        else:
            parts.append(k)
            fields.append(f"{key!r}: " + (f"f[{i}]" if kind == _NUM else f"int(f[{i}])" if kind == _INT
                                          else f"bool(f[{i}])"))
            i += 1
    zeros = {f"_Z{n}": (0.0,) * n for _, _, n, nullable in layout if nullable}
    src = f"def flatten(r):\n    return [{', '.join(parts)}]\n" \
          f"def decode(f):\n    return {{{', '.join(fields)}}}\n"
    ns: dict[str, Any] = dict(zeros)
    exec(compile(src, "<row_store codecs>", "exec"), ns)  # noqa: S102 - source built from the schema above
    return ns["flatten"], ns["decode"]


class ColumnStore(Sequence):
    """A topic's rows (dicts of ``layout``'s fields) as float64 chunks; full chunks on a temporary file."""

    def __init__(self, layout: list[tuple[str, int, int, bool]], chunk_rows: int = CHUNK_ROWS):
        self.layout = layout
        self.width = sum(n + (1 if nullable else 0) for _, _, n, nullable in layout)
        self.chunk_rows = int(chunk_rows)
        self._buf = np.empty((self.chunk_rows, self.width))
        self._n_buf = 0
        self._n_full = 0  # chunks on the file
        self._file = None
        self._cache: tuple[int, np.ndarray] | None = None  # (chunk index, rows) last read back
        self._flatten, self._decode = _codecs(layout)

    # ---------------------------------------------------------------- writing
    def append(self, row: dict[str, Any]) -> None:
        flat = self._flatten(row)
        if len(flat) != self.width:
            flat = self._flatten_checked(row)  # raises, naming the field
        self._buf[self._n_buf] = flat
        self._n_buf += 1
        if self._n_buf == self.chunk_rows:
            if self._file is None:
                self._file = tempfile.TemporaryFile(prefix="aersom-rows-")
            self._file.seek(0, 2)
            self._buf.tofile(self._file)
            self._n_full += 1
            self._n_buf = 0

    def _flatten_checked(self, row: dict[str, Any]) -> list[float]:
        """``row`` flat, field by field (the slow path that names a vector of the wrong length)."""
        flat: list[float] = []
        for key, kind, n, nullable in self.layout:
            v = row[key]
            if kind == _VEC:
                if nullable:
                    if v is None:
                        flat.append(1.0)
                        flat.extend([0.0] * n)
                        continue
                    flat.append(0.0)
                if len(v) != n:
                    raise ValueError(f"row field {key!r}: {len(v)} values, the schema says {n}")
                flat.extend(v)
            else:
                flat.append(v)
        return flat

    @property
    def nbytes(self) -> int:
        """Bytes of row data this store holds in memory (the in-memory chunk; full chunks are on the file)."""
        return int(self._buf.nbytes + (0 if self._cache is None else self._cache[1].nbytes))

    @property
    def file_bytes(self) -> int:
        return self._n_full * self.chunk_rows * self.width * 8

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        self._cache = None

    # ---------------------------------------------------------------- reading
    def __len__(self) -> int:
        return self._n_full * self.chunk_rows + self._n_buf

    def _chunk(self, c: int) -> np.ndarray:
        if c == self._n_full:
            return self._buf[: self._n_buf]
        if self._cache is not None and self._cache[0] == c:
            return self._cache[1]
        self._file.seek(c * self.chunk_rows * self.width * 8)
        a = np.fromfile(self._file, dtype=np.float64, count=self.chunk_rows * self.width)
        a = a.reshape(self.chunk_rows, self.width)
        self._cache = (c, a)
        return a

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        n = len(self)
        k = int(k)
        if k < 0:
            k += n
        if not 0 <= k < n:
            raise IndexError("row index out of range")
        c, i = divmod(k, self.chunk_rows)
        return self._decode(self._chunk(c)[i].tolist())

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for c in range(self._n_full + 1):
            for flat in self._chunk(c).tolist():
                yield self._decode(flat)

    def __bool__(self) -> bool:
        return len(self) > 0

    def columns(self, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
        """The fields ``keys`` of every row as arrays, read chunk by chunk: (N,) for a number, (N, n)
        for a vector of n (a nullable vector's null rows hold zeros, and ``KEY?`` is their (N,) bool
        mask). The values are the stored float64s, so they equal what the row dicts hold."""
        at, pos = {}, 0
        for key, kind, n, nullable in self.layout:
            at[key] = (pos + (1 if nullable else 0), n if kind == _VEC else 0, pos if nullable else None)
            pos += n + (1 if nullable else 0)
        unknown = [k for k in keys if k not in at]
        if unknown:
            raise KeyError(f"no field {unknown[0]!r} in these rows (fields: {', '.join(at)})")
        parts: dict[str, list[np.ndarray]] = {k: [] for k in keys}
        masks: dict[str, list[np.ndarray]] = {k: [] for k in keys if at[k][2] is not None}
        for c in range(self._n_full + 1):
            chunk = self._chunk(c)
            for k in keys:
                i, n, null_at = at[k]
                parts[k].append(chunk[:, i] if n == 0 else chunk[:, i:i + n])
                if null_at is not None:
                    masks[k].append(chunk[:, null_at] != 0.0)
        out = {k: np.concatenate(v) for k, v in parts.items()}
        out.update({f"{k}?": np.concatenate(v) for k, v in masks.items()})
        return out


def store_for(topic: str, chunk_rows: int = CHUNK_ROWS) -> ColumnStore | list:
    """The store of ``topic``'s rows: a ColumnStore where its schema is all numbers, else a list."""
    layout = _layout(SCHEMAS[topic][1]["properties"])
    return [] if layout is None else ColumnStore(layout, chunk_rows)


__all__ = ["CHUNK_ROWS", "ColumnStore", "store_for"]
