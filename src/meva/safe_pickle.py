"""A restricted unpickler for the pickle-based data formats (SMPL models, VIBE databases, 3DPW).

Unpickling an arbitrary file runs arbitrary code: every global a pickle names is imported and
may be called. :func:`load_pickle` resolves only an allow-list of globals:

- plain data builtins (``set``, ``frozenset``, ``bytearray``, ``complex``, ``slice``, ``range``,
  ``object``, …) and ``collections.OrderedDict``;
- what numpy needs to rebuild arrays, dtypes and scalars (``numpy.ndarray``, ``numpy.dtype``,
  ``numpy.core.multiarray._reconstruct``/``scalar``, ``numpy.core.numeric._frombuffer``, under both
  the ``numpy.core`` and the ``numpy._core`` spellings), and ``_codecs.encode`` (how Python 3
  pickles ``bytes`` at protocol < 3);
- ``scipy.sparse`` CSR/CSC/COO matrices (any module spelling of any scipy version), rebuilt
  explicitly from their index arrays rather than by restoring private attributes;
- ``copyreg._reconstructor``/``__newobj__``, replaced by versions that only instantiate the
  classes above;
- and, only when the caller opts in through ``stand_ins``, named classes mapped to
  :class:`StandIn` subclasses (e.g. :data:`CHUMPY_STAND_INS` maps chumpy's ``Ch``, found in the
  official SMPL files, to the array it holds, so chumpy need not be installed).

Any other global is refused with :class:`UnsafePickleError`, naming the file and the global,
before anything from it is imported. Python 2 names (``__builtin__``, ``copy_reg``) are mapped
to their Python 3 modules; the default text encoding is latin-1, which reads Python 2 pickles
(and their numpy arrays) byte for byte.
"""

from __future__ import annotations

import builtins
import collections
import io
import pickle
from collections.abc import Callable, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import scipy.sparse

__all__ = [
    "CHUMPY_STAND_INS",
    "ChumpyArray",
    "RestrictedUnpickler",
    "StandIn",
    "UnsafePickleError",
    "load_pickle",
    "resolve_stand_ins",
]


class UnsafePickleError(pickle.UnpicklingError, ValueError):
    """A pickle named a global outside the allow-list (also a ValueError, for uniform handling)."""


class StandIn:
    """Safe replacement for a class named in a pickle: records the pickled state, then resolves.

    The unpickler creates the instance without calling ``__init__`` (as pickle does) and hands it
    the pickled state through :meth:`__setstate__`; after loading, :func:`load_pickle` replaces
    every stand-in in the result by :meth:`resolve`'s return value. Subclasses implement
    :meth:`resolve` and must not execute anything found in the state.
    """

    _state: Any = None
    _args: tuple = ()

    def __new__(cls, *args: Any) -> StandIn:
        obj = super().__new__(cls)
        obj._args = args
        return obj

    def __setstate__(self, state: Any) -> None:
        self._state = state

    def resolve(self) -> Any:
        """The value that replaces this object in the loaded result."""
        raise NotImplementedError


class ChumpyArray(StandIn):
    """Stand-in for ``chumpy.ch.Ch``: a chumpy node pickles its ``__dict__``; the array is ``x``."""

    def resolve(self) -> np.ndarray:
        state = self._state
        if not isinstance(state, dict) or "x" not in state:
            keys = sorted(state) if isinstance(state, dict) else type(state).__name__
            raise ValueError(f"chumpy object without an 'x' array in its state (state: {keys})")
        return np.asarray(resolve_stand_ins(state["x"]))


CHUMPY_STAND_INS: Mapping[str, type[StandIn]] = MappingProxyType({"chumpy.ch.Ch": ChumpyArray})


class _SparseMatrix(StandIn):
    """Stand-in for a scipy.sparse matrix; rebuilt from its index arrays on resolve."""

    format: str = ""

    def _field(self, *names: str) -> Any:
        state = self._state if isinstance(self._state, dict) else {}
        for name in names:
            if name in state:
                return resolve_stand_ins(state[name])
        raise ValueError(
            f"pickled scipy.sparse {self.format} matrix lacks {' / '.join(names)} "
            f"(has {sorted(state)})"
        )

    def resolve(self) -> scipy.sparse.spmatrix:
        shape = tuple(int(s) for s in self._field("_shape", "shape"))
        if self.format in ("csr", "csc"):
            data, indices, indptr = (self._field(k) for k in ("data", "indices", "indptr"))
            cls = scipy.sparse.csr_matrix if self.format == "csr" else scipy.sparse.csc_matrix
            return cls((np.asarray(data), np.asarray(indices), np.asarray(indptr)), shape=shape)
        data = np.asarray(self._field("data"))
        state = self._state if isinstance(self._state, dict) else {}
        if "coords" in state:
            row, col = (np.asarray(c) for c in resolve_stand_ins(state["coords"]))
        else:
            row, col = np.asarray(self._field("row")), np.asarray(self._field("col"))
        return scipy.sparse.coo_matrix((data, (row, col)), shape=shape)


def _sparse_class(fmt: str) -> type[StandIn]:
    return type(f"_Sparse_{fmt}", (_SparseMatrix,), {"format": fmt})


_SPARSE_STAND_INS: dict[str, type[StandIn]] = {
    f"{fmt}_{kind}": _sparse_class(fmt)
    for fmt in ("csr", "csc", "coo")
    for kind in ("matrix", "array")
}

_PY2_MODULES = {"__builtin__": "builtins", "copy_reg": "copyreg"}

_SAFE_BUILTINS = frozenset(
    {"set", "frozenset", "bytearray", "bytes", "complex", "slice", "range", "object", "bool",
     "int", "float", "str", "list", "tuple", "dict"}
)  # fmt: skip

# numpy's own rebuilders, taken from its reductions so they work under numpy 1.x and 2.x alike.
_NUMPY_FUNCTIONS: dict[str, Callable[..., Any]] = {
    "multiarray._reconstruct": np.zeros(1).__reduce__()[0],
    "multiarray.scalar": np.float64(0).__reduce__()[0],
}


def _numpy_global(module: str, name: str) -> Any | None:
    """numpy's array/dtype/scalar rebuilders under any of numpy's module spellings, else None."""
    if module == "numpy" and name in ("ndarray", "dtype"):
        return getattr(np, name)
    for prefix in ("numpy.core.", "numpy._core."):
        if module.startswith(prefix):
            key = f"{module[len(prefix) :]}.{name}"
            if key in _NUMPY_FUNCTIONS:
                return _NUMPY_FUNCTIONS[key]
            if key == "numeric._frombuffer":
                return _frombuffer
    return None


def _frombuffer(buf: Any, dtype: np.dtype, shape: tuple, order: str) -> np.ndarray:
    """What numpy's protocol-5 reduction calls: an array over ``buf`` (copied, so writable)."""
    if not isinstance(dtype, np.dtype) or dtype.hasobject:
        raise UnsafePickleError(f"_frombuffer: refusing dtype {dtype!r}")
    return np.frombuffer(buf, dtype=dtype).reshape(shape, order=order).copy()


class RestrictedUnpickler(pickle.Unpickler):
    """Resolves only allow-listed globals (see the module docstring).

    Public so that other readers of pickled formats (``meva.video.vibe_db``) share this one
    allow-list: call :meth:`find_class` from their own unpickler, then
    :func:`resolve_stand_ins` on the result."""

    def __init__(self, file: io.BufferedIOBase, source: str, stand_ins: Mapping[str, type]):
        super().__init__(file, encoding="latin1", fix_imports=True)
        self._source = source
        self._stand_ins = dict(stand_ins)

    def _refuse(self, dotted: str, why: str = "not on the allow-list") -> UnsafePickleError:
        return UnsafePickleError(
            f"{self._source}: refusing to unpickle: it references the forbidden global "
            f"'{dotted}' ({why}); only numpy/scipy.sparse arrays, plain builtins and explicitly "
            f"mapped classes are admitted"
        )

    def find_class(self, module: str, name: str) -> Any:
        module = _PY2_MODULES.get(module, module)
        dotted = f"{module}.{name}"
        if dotted in self._stand_ins:
            return self._stand_ins[dotted]
        if module == "builtins" and name in _SAFE_BUILTINS:
            return getattr(builtins, name)
        if dotted == "collections.OrderedDict":
            return collections.OrderedDict
        if dotted == "_codecs.encode":
            return _codecs_encode
        if module == "copyreg" and name == "_reconstructor":
            return self._reconstructor
        if module == "copyreg" and name == "__newobj__":
            return self._newobj
        found = _numpy_global(module, name)
        if found is not None:
            return found
        if module.split(".")[:2] == ["scipy", "sparse"] and name in _SPARSE_STAND_INS:
            return _SPARSE_STAND_INS[name]
        raise self._refuse(dotted)

    def _admitted_class(self, cls: Any) -> bool:
        return isinstance(cls, type) and (
            issubclass(cls, StandIn) or cls in (set, frozenset, object, collections.OrderedDict)
        )

    def _reconstructor(self, cls: Any, base: Any, state: Any) -> Any:
        """copyreg._reconstructor, restricted to admitted classes on an ``object`` base."""
        if base is not object or not self._admitted_class(cls):
            raise self._refuse(
                f"copyreg._reconstructor({cls!r}, {base!r})",
                "only admitted classes, on an object base",
            )
        return object.__new__(cls)

    def _newobj(self, cls: Any, *args: Any) -> Any:
        """copyreg.__newobj__, restricted to admitted classes."""
        if not self._admitted_class(cls):
            raise self._refuse(f"copyreg.__newobj__({cls!r})", "class not admitted")
        return cls.__new__(cls, *args)


def _codecs_encode(obj: str, encoding: str = "utf-8") -> bytes:
    """``_codecs.encode`` as Python 3 uses it to pickle ``bytes``: text codecs only."""
    if not isinstance(obj, str) or encoding not in ("latin1", "latin-1", "utf-8", "utf8"):
        raise UnsafePickleError(f"_codecs.encode: refusing encoding {encoding!r}")
    return obj.encode(encoding)


def resolve_stand_ins(obj: Any) -> Any:
    """Replace every :class:`StandIn` inside containers (and object arrays) by its value, in
    place where the container is mutable; returns the result."""
    if isinstance(obj, StandIn):
        return obj.resolve()
    if isinstance(obj, dict):
        for key, value in obj.items():
            obj[key] = resolve_stand_ins(value)
        return obj
    if isinstance(obj, list):
        obj[:] = [resolve_stand_ins(v) for v in obj]
        return obj
    if type(obj) is tuple:
        return tuple(resolve_stand_ins(v) for v in obj)
    if isinstance(obj, np.ndarray) and obj.dtype == object:
        flat = obj.reshape(-1)
        for i in range(flat.size):
            flat[i] = resolve_stand_ins(flat[i])
        return obj
    return obj


def load_pickle(
    path: str | Path,
    *,
    stand_ins: Mapping[str, type[StandIn]] | None = None,
) -> Any:
    """Load a pickle file admitting only the allow-list of the module docstring.

    Args:
        path: the pickle file.
        stand_ins: opt-in mapping ``"module.Class" -> StandIn subclass`` for classes a format is
            known to contain (e.g. :data:`CHUMPY_STAND_INS` for SMPL model files).

    Raises:
        FileNotFoundError: ``path`` does not exist.
        UnsafePickleError: the file references a global outside the allow-list (names both).
        ValueError: the file is not a readable pickle (names the file and the reason).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"pickle file not found: {path}")
    mapping: Mapping[str, type[StandIn]] = stand_ins or {}
    for dotted, cls in mapping.items():
        if not (isinstance(cls, type) and issubclass(cls, StandIn)):
            raise TypeError(f"stand_ins[{dotted!r}]: expected a StandIn subclass, got {cls!r}")
    with path.open("rb") as f:
        try:
            result = RestrictedUnpickler(f, str(path), mapping).load()
            return resolve_stand_ins(result)
        except UnsafePickleError:
            raise
        except Exception as err:  # any failure inside pickle: say which file and why
            raise ValueError(f"{path}: not a readable pickle: {type(err).__name__}: {err}") from err
