"""Safe reading of pickle and joblib files (the VIBE-format databases are joblib files).

Loading never runs ``pickle.load``/``joblib.load`` on a user's file. :func:`load_pickled`
unpickles with the restricted allow-list of :mod:`meva.safe_pickle` (numpy arrays and plain
builtins only) and handles joblib's container itself: joblib pickles a small
``NumpyArrayWrapper`` record (dtype, shape, order) for each array and writes the raw bytes right
after it; here that record is a :class:`~meva.safe_pickle.StandIn` that reads those bytes (memory
mapping them straight from an uncompressed file) and nothing else. zlib, gzip, bz2 and xz/lzma
compressed files are read with the standard library. A refused global is reported with the file
and the database key whose value referenced it.
"""

from __future__ import annotations

import bz2
import io
import lzma
import pickle
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from meva.safe_pickle import RestrictedUnpickler, StandIn, UnsafePickleError, resolve_stand_ins

__all__ = ["load_pickled"]

_JOBLIB_WRAPPER = "joblib.numpy_pickle.NumpyArrayWrapper"
_JOBLIB_OLD_WRAPPERS = (
    "joblib.numpy_pickle.NDArrayWrapper",
    "joblib.numpy_pickle_compat.NDArrayWrapper",
)
_READ_CHUNK = 1 << 20
# Arrays at least this large are memory-mapped from uncompressed files instead of read.
_MMAP_MIN_BYTES = 1 << 16


class _Stream:
    """Exact reads (no read-ahead) over a file, optionally through a streaming decompressor.

    The unpickler and the array reader share it, so the position after each pickle opcode is
    where joblib wrote the next array's bytes.
    """

    def __init__(self, raw: BinaryIO, decompressor: Any | None) -> None:
        self._raw = raw
        self._decompressor = decompressor
        self._buffer = bytearray()
        self._eof = False
        self.position = 0

    @property
    def compressed(self) -> bool:
        return self._decompressor is not None

    def _fill(self, n: int) -> None:
        while len(self._buffer) < n and not self._eof:
            chunk = self._raw.read(_READ_CHUNK)
            if not chunk:
                self._eof = True
                if self._decompressor is not None and hasattr(self._decompressor, "flush"):
                    self._buffer += self._decompressor.flush()
                break
            self._buffer += (
                chunk if self._decompressor is None else self._decompressor.decompress(chunk)
            )

    def read(self, n: int = -1) -> bytes:
        if n is None or n < 0:
            while not self._eof:
                self._fill(len(self._buffer) + _READ_CHUNK)
            n = len(self._buffer)
        self._fill(n)
        out = bytes(self._buffer[:n])
        del self._buffer[:n]
        self.position += len(out)
        return out

    def readline(self) -> bytes:
        while b"\n" not in self._buffer and not self._eof:
            self._fill(len(self._buffer) + _READ_CHUNK)
        end = self._buffer.find(b"\n")
        return self.read(len(self._buffer) if end < 0 else end + 1)

    def read_exact(self, n: int, what: str) -> bytes:
        data = self.read(n)
        if len(data) != n:
            raise ValueError(f"truncated file: expected {n} bytes of {what}, got {len(data)}")
        return data

    def skip(self, n: int) -> None:
        """Advance ``n`` bytes without keeping them (uncompressed files: a seek)."""
        if self._decompressor is None and len(self._buffer) == 0:
            self._raw.seek(n, io.SEEK_CUR)
            self.position += n
            return
        while n > 0:
            n -= len(self.read(min(n, _READ_CHUNK)))


def _open_stream(path: Path, raw: BinaryIO) -> _Stream:
    """Pick the decompressor from the file's first bytes (joblib's prefixes)."""
    head = raw.read(6)
    raw.seek(0)
    if head.startswith(b"\x78"):
        return _Stream(raw, zlib.decompressobj(zlib.MAX_WBITS))
    if head.startswith(b"\x1f\x8b"):
        return _Stream(raw, zlib.decompressobj(31))
    if head.startswith(b"BZ"):
        return _Stream(raw, bz2.BZ2Decompressor())
    if head.startswith(b"\xfd7zXZ") or head.startswith(b"\x5d\x00"):
        return _Stream(raw, lzma.LZMADecompressor())
    if head.startswith(b"\x04\x22\x4d\x18"):
        raise ValueError(
            f"{path}: lz4-compressed joblib files are not supported; re-save it "
            "uncompressed or with zlib/gzip/bz2/xz compression"
        )
    if head.startswith(b"ZF"):
        raise ValueError(f"{path}: a joblib < 0.10 file (ZF format); re-save it with joblib ≥ 0.10")
    return _Stream(raw, None)


class _JoblibArray(StandIn):
    """Stand-in for joblib's ``NumpyArrayWrapper``: reads the array bytes that follow it."""

    _stream: _Stream
    _path: Path
    _mmap: bool
    _array: np.ndarray

    def __setstate__(self, state: Any) -> None:
        self._state = state
        self._array = self._read(state)

    def _read(self, state: Any) -> np.ndarray:
        if not isinstance(state, dict):
            raise ValueError(
                f"joblib array record: expected a dict state, got {type(state).__name__}"
            )
        dtype, shape, order = state.get("dtype"), state.get("shape"), state.get("order", "C")
        if state.get("subclass", np.ndarray) not in (np.ndarray, np.matrix):
            raise ValueError(
                f"joblib array record: unsupported array class {state.get('subclass')!r}"
            )
        shape_ok = isinstance(shape, tuple) and all(isinstance(n, int) and n >= 0 for n in shape)
        if not isinstance(dtype, np.dtype) or not shape_ok or order not in ("C", "F"):
            raise ValueError(
                f"joblib array record: bad dtype/shape/order {dtype!r}/{shape!r}/{order!r}"
            )
        if dtype.hasobject:
            # joblib writes object arrays as a nested pickle: load it with the same allow-list.
            nested = _unpickle(self._stream, self._path, {})
            if not isinstance(nested, np.ndarray):
                raise ValueError(
                    f"joblib object array: expected an ndarray, got {type(nested).__name__}"
                )
            return nested
        if state.get("numpy_array_alignment_bytes") is not None:
            padding = self._stream.read_exact(1, "array padding length")[0]
            self._stream.read_exact(padding, "array padding")
        count = int(np.prod(shape, dtype=np.int64))
        nbytes = count * dtype.itemsize
        if self._mmap and not self._stream.compressed and nbytes >= _MMAP_MIN_BYTES:
            offset = self._stream.position
            array = np.memmap(self._path, dtype, "r", offset, shape, order)
            self._stream.skip(nbytes)
            return array
        data = bytearray(self._stream.read_exact(nbytes, f"a {dtype} array of shape {shape}"))
        return np.frombuffer(data, dtype=dtype, count=count).reshape(shape, order=order)

    def resolve(self) -> np.ndarray:
        return self._array


class _KeyAwareUnpickler(pickle._Unpickler):
    """The restricted allow-list of :mod:`meva.safe_pickle`, on the pure-Python unpickler whose
    stack can be inspected, so a refused global is reported with the dict key it belongs to."""

    def __init__(self, stream: _Stream, path: Path, stand_ins: Mapping[str, type]) -> None:
        super().__init__(stream, encoding="latin1", fix_imports=True)
        self._path = path
        self._policy = RestrictedUnpickler(io.BytesIO(), str(path), stand_ins)

    def find_class(self, module: str, name: str) -> Any:
        if f"{module}.{name}" in _JOBLIB_OLD_WRAPPERS:
            raise ValueError(
                f"{self._path}: a joblib < 0.10 file (arrays in side files); "
                "re-save it with joblib ≥ 0.10"
            )
        try:
            return self._policy.find_class(module, name)
        except UnsafePickleError as err:
            key = self._current_key()
            if key is None:
                raise
            raise UnsafePickleError(f"{err} (while reading key {key!r})") from None

    def _current_key(self) -> str | None:
        """The top-level dict key whose value is being unpickled, when the file is a dict.

        The outermost stack frame starts with the dict; its pending ``key, value, …`` items sit
        right after it (single-item SETITEM) or in the next frame (a MARKed SETITEMS batch).
        """
        frames = [*self.metastack, self.stack]
        if not frames[0] or not isinstance(frames[0][0], dict):
            return None
        items = frames[0][1:] if len(frames[0]) > 1 else (frames[1] if len(frames) > 1 else [])
        if not items:
            return None
        key = items[(len(items) - 1) // 2 * 2]
        return key if isinstance(key, str) else None


def _unpickle(stream: _Stream, path: Path, stand_ins: Mapping[str, type]) -> Any:
    return resolve_stand_ins(_KeyAwareUnpickler(stream, path, stand_ins).load())


def load_pickled(path: str | Path, mmap: bool = True) -> Any:
    """Load a pickle or joblib file admitting only numpy arrays and plain builtins.

    Large arrays of uncompressed joblib files are memory-mapped read-only when ``mmap`` is true.
    Python 2 pickles are read with latin-1 (as 3DPW's). Raises FileNotFoundError for a missing
    file, :class:`~meva.safe_pickle.UnsafePickleError` (a ValueError) naming the file, the global
    and the key for anything beyond the allow-list, ValueError naming the file otherwise.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"file not found: {path}")
    with path.open("rb") as raw:
        stream = _open_stream(path, raw)
        array_class = type(
            "_BoundJoblibArray", (_JoblibArray,), {"_stream": stream, "_path": path, "_mmap": mmap}
        )
        try:
            return _unpickle(stream, path, {_JOBLIB_WRAPPER: array_class})
        except UnsafePickleError:
            raise
        except ValueError as err:
            if str(path) in str(err):
                raise
            raise ValueError(f"{path}: {err}") from err
        except Exception as err:
            raise ValueError(
                f"{path}: not a readable pickle/joblib file: {type(err).__name__}: {err}"
            ) from err
