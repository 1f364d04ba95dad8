"""Reading the authors' released checkpoint files safely, and telling which network each holds.

The released files (MEVA_REFERENCE §1.6, §3.2; ``../shared/data/official_parity/README.md``):

- MEVA (``meva_3dpw.pth.tar``, ``model_best.pth.tar``) and VIBE (``vibe_model_w_3dpw.pth.tar``,
  ``vibe_model_wo_3dpw.pth.tar``): ``torch.save`` of a dict whose ``gen_state_dict`` is the
  network's state dict (beside ``epoch``, ``performance`` and optimiser states). They are read
  with ``torch.load(weights_only=True)``, in the zip or the legacy format.
- The motion VAE (``vae_rec_2/models/model_1000.p``): a plain ``pickle.dump`` of
  ``{"model_dict": state_dict}`` with torch tensors inside. It is read through
  :class:`meva.safe_pickle.RestrictedUnpickler`, which admits, besides plain data, exactly the two
  globals a pickled tensor names: ``torch._utils._rebuild_tensor_v2`` (rebuilt here from its
  storage, offset, size and stride) and ``torch.storage._load_from_bytes`` (whose bytes are a
  ``torch.save`` of one storage, read again with ``weights_only=True``). Anything else, e.g. a
  crafted ``os.system``, is refused before it is imported.

:func:`read_released` returns the network weights with the file's kind — ``MEVA``, ``VIBE``,
``VAErecV2`` or ``VAErec`` — read from its keys; the body model's buffers some files carry
(``regressor.smpl.*``, ``smpl.*``) are dropped and listed, never used as a body. The file's
SHA-256 identifies it in the run store.
"""

from __future__ import annotations

import hashlib
import io
import pickle
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from meva.safe_pickle import RestrictedUnpickler, StandIn, UnsafePickleError, resolve_stand_ins

__all__ = ["KIND_SIGNATURES", "RELEASED_KINDS", "ReleasedState", "file_sha256", "read_released"]

RELEASED_KINDS = ("MEVA", "VIBE", "VAErecV2", "VAErec")
# The keys that identify each kind (every one must be present), in the order they are tried.
KIND_SIGNATURES: Mapping[str, tuple[str, ...]] = {
    "MEVA": (
        "feat_encoder.gru.weight_ih_l0",
        "motion_encoder.gru.weight_ih_l0",
        "vae_model.d_rnn.rnn_f.weight_ih",
        "regressor.fc1.weight",
    ),
    "VIBE": ("encoder.gru.weight_ih_l0", "regressor.fc1.weight"),
    "VAErecV2": (
        "e_rnn.rnn_f.weight_ih",
        "d_rnn.rnn_f.weight_ih",
        "init_pose_mlp.affine_layers.0.weight",
    ),
    "VAErec": ("e_rnn.rnn_f.weight_ih", "d_rnn.rnn_f.weight_ih"),
}
# Body-model buffers inside the released MEVA/VIBE files: not network weights.
_BODY_PREFIXES = ("regressor.smpl.", "smpl.")


@dataclass(frozen=True)
class ReleasedState:
    """A released file's network weights: ``kind`` (one of :data:`RELEASED_KINDS`), ``state``
    (key → float tensor, the original's names), ``ignored`` (the body-model keys dropped),
    ``path`` and ``sha256`` (of the file's bytes)."""

    kind: str
    state: dict[str, torch.Tensor]
    ignored: tuple[str, ...]
    path: Path
    sha256: str


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex), read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


# ----------------------------------------------------------------------------------------------
# The VAE's plain pickle: the two torch globals a pickled tensor names, as stand-ins.
# ----------------------------------------------------------------------------------------------
class _StorageFromBytes(StandIn):
    """``torch.storage._load_from_bytes(b)``: ``b`` is a ``torch.save`` of one storage."""

    def resolve(self) -> Any:
        if len(self._args) != 1 or not isinstance(self._args[0], bytes | bytearray):
            raise UnsafePickleError("torch.storage._load_from_bytes: expected one bytes argument")
        storage = torch.load(
            io.BytesIO(bytes(self._args[0])), map_location="cpu", weights_only=True
        )
        if not isinstance(storage, torch.TypedStorage | torch.UntypedStorage):
            raise UnsafePickleError(
                f"torch.storage._load_from_bytes: expected a storage, got {type(storage).__name__}"
            )
        return storage


class _TensorFromStorage(StandIn):
    """``torch._utils._rebuild_tensor_v2(storage, offset, size, stride, requires_grad, hooks)``,
    rebuilt as a plain tensor viewing the storage (no hooks, no gradient)."""

    def resolve(self) -> torch.Tensor:
        if len(self._args) < 4:
            raise UnsafePickleError("torch._utils._rebuild_tensor_v2: expected ≥ 4 arguments")
        storage, offset, size, stride = (resolve_stand_ins(a) for a in self._args[:4])
        if not isinstance(storage, torch.TypedStorage):
            raise UnsafePickleError("torch._utils._rebuild_tensor_v2: expected a typed storage")
        if not (isinstance(offset, int) and all(isinstance(v, int) for v in (*size, *stride))):
            raise UnsafePickleError("torch._utils._rebuild_tensor_v2: expected integer geometry")
        tensor = torch.empty((0,), dtype=storage.dtype)
        return tensor.set_(storage._untyped_storage, offset, tuple(size), tuple(stride))


_TENSOR_STAND_INS: Mapping[str, type[StandIn]] = {
    "torch.storage._load_from_bytes": _StorageFromBytes,
    "torch._utils._rebuild_tensor_v2": _TensorFromStorage,
}


def _first_pickle_object(path: Path) -> Any:
    """The first object of a pickle stream, through the restricted unpickler (a legacy
    ``torch.save`` file starts with its magic number)."""
    with path.open("rb") as f:
        try:
            return resolve_stand_ins(RestrictedUnpickler(f, str(path), _TENSOR_STAND_INS).load())
        except UnsafePickleError:
            raise
        except Exception as err:
            raise ValueError(
                f"{path}: neither a torch checkpoint nor a readable pickle "
                f"({type(err).__name__}: {err})"
            ) from err


def _load_container(path: Path) -> tuple[str, Any]:
    """(``"torch"`` | ``"pickle"``, the loaded object) of a released file."""
    if zipfile.is_zipfile(path):
        return "torch", _torch_load(path)
    first = _first_pickle_object(path)
    if isinstance(first, int) and first == torch.serialization.MAGIC_NUMBER:
        return "torch", _torch_load(path)  # the legacy (pre-1.6) torch.save format
    return "pickle", first


def _torch_load(path: Path) -> Any:
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:  # weights_only refuses what is not plain data
        raise UnsafePickleError(
            f"{path}: refusing to load: torch.load(weights_only=True) rejected it ({err})"
        ) from err


def _state_dict_of(path: Path, container: str, obj: Any) -> dict[str, Any]:
    """The state dict inside a released container (``gen_state_dict`` or ``model_dict``)."""
    if isinstance(obj, Mapping):
        for key in ("gen_state_dict", "model_dict"):
            if key in obj and isinstance(obj[key], Mapping):
                return dict(obj[key])
        if obj and all(isinstance(v, torch.Tensor) for v in obj.values()):
            return dict(obj)  # a bare state dict
    found = sorted(map(str, obj)) if isinstance(obj, Mapping) else type(obj).__name__
    raise ValueError(
        f"{path}: a released {container} file holds its weights under 'gen_state_dict' (MEVA, "
        f"VIBE: torch.save) or 'model_dict' (the VAE: pickle); found {found}"
    )


def _kind_of(path: Path, state: Mapping[str, Any]) -> str:
    for kind, keys in KIND_SIGNATURES.items():
        if all(k in state for k in keys):
            return kind
    expected = "; ".join(f"{kind}: {', '.join(keys)}" for kind, keys in KIND_SIGNATURES.items())
    prefixes = sorted({k.split(".")[0] + "." for k in state})
    shown = sorted(state)[:12]
    raise ValueError(
        f"{path}: not a released MEVA, VIBE or VAE state dict: expected the keys of one of "
        f"[{expected}]; found {len(state)} keys under {prefixes} (first: {shown})"
    )


def read_released(path: str | Path) -> ReleasedState:
    """The network weights and kind of a released MEVA / VIBE / VAE file (module docstring).

    Raises:
        FileNotFoundError: no such file.
        UnsafePickleError: the file needs a global outside the allow-list (names it).
        ValueError: the container or the state dict's layout is not a released one (names the
            keys expected and found).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"released checkpoint {path}: no such file")
    container, obj = _load_container(path)
    raw = _state_dict_of(path, container, obj)
    ignored = tuple(sorted(k for k in raw if k.startswith(_BODY_PREFIXES)))
    state = {k: v for k, v in raw.items() if not k.startswith(_BODY_PREFIXES)}
    bad = sorted(
        k for k, v in state.items() if not (isinstance(v, torch.Tensor) and v.is_floating_point())
    )
    if bad:
        raise ValueError(f"{path}: expected floating-point tensors; not so for {bad[:8]}")
    kind = _kind_of(path, state)
    state = {k: v.detach().to(torch.float32).contiguous() for k, v in state.items()}
    return ReleasedState(kind, state, ignored, path, file_sha256(path))
