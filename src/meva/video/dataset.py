"""Video sequences and the torch datasets cut from them: training windows and mixed 2D/3D batches.

Every video source (the simulated benchmark, VIBE-format databases) yields
:class:`VideoSequence` objects with one schema, so models, training and evaluation never look at
where the data came from:

- ``features`` (T, D) float32 per-frame image features;
- ``kp2d`` (T, 14, 3): common-14 keypoints (LSP order, :data:`meva.geometry.joints.COMMON14_NAMES`),
  crop-normalised x, y in [−1, 1] (:func:`meva.video.camera.normalize_to_crop`) and a confidence
  (0 = missing: the 2D loss ignores it);
- ``joints3d`` (T, 14, 3) common-14 and ``joints3d_smpl24`` (T, 24, 3), camera frame (OpenCV,
  +Y down), metres; ``pose`` (T, 72) SMPL axis-angle with the **camera-frame** root, ``betas``
  (T, 10), ``trans`` (T, 3) camera-frame SMPL translation — each ``None`` where the source has no
  such label (2D-only sequences have none of them);
- ``w_smpl``, ``w_3d`` (T,) float32: per-frame supervision weights of the SMPL and 3D losses
  (MEVA_REFERENCE §4.4), 0 where the label is absent;
- ``valid`` (T,) bool: frames that count in evaluation (3DPW's ``campose_valid``);
- ``occluded`` (T, 14) bool: joints whose image evidence is occluded, when known.

Training windows (:class:`WindowDataset`) are W consecutive frames at a per-dataset stride;
sequences shorter than W give one window padded by repeating the last frame, with ``mask`` 0 on
the padding (never skipped). :class:`MixedBatchSampler` builds VIBE's batches: ``int(B·ratio)``
2D windows first, then 3D windows, in one batch.
"""

from __future__ import annotations

import bisect
import logging
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from torch.utils.data import ConcatDataset, DataLoader, Dataset, Sampler

__all__ = [
    "NUM_KEYPOINTS",
    "MixedBatchSampler",
    "VideoDatasetPart",
    "VideoSequence",
    "WindowBatches",
    "WindowDataset",
    "collate_windows",
    "mixed_training_loader",
    "mixed_training_set",
    "owned_tensor",
    "plan_training_windows",
]

log = logging.getLogger(__name__)

NUM_KEYPOINTS = 14


def owned_tensor(array: np.ndarray, dtype: type | np.dtype) -> torch.Tensor:
    """``array`` as a contiguous tensor of ``dtype``, sharing its memory where it is writable and
    copied where it is read-only (a sequence memory-mapped from the video cache): torch cannot
    share a read-only array safely, and warns when asked to."""
    array = np.ascontiguousarray(array, dtype=dtype)
    return torch.from_numpy(array if array.flags.writeable else array.copy())


def _check_array(
    where: str, name: str, value: np.ndarray | None, shape: tuple[int, ...], optional: bool
) -> None:
    """Raise a ValueError naming ``where`` and ``name`` unless ``value`` has ``shape`` (−1 any)."""
    if value is None:
        if not optional:
            raise ValueError(f"{where}: {name} is required")
        return
    if not isinstance(value, np.ndarray):
        raise TypeError(f"{where}: {name} must be a numpy array, got {type(value).__name__}")
    if value.ndim != len(shape) or any(
        s not in (-1, v) for s, v in zip(shape, value.shape, strict=True)
    ):
        want = "(" + ", ".join("?" if s == -1 else str(s) for s in shape) + ")"
        raise ValueError(f"{where}: {name} must have shape {want}, got {value.shape}")


@dataclass(frozen=True)
class VideoSequence:
    """One tracked person in one video; the schema is in the module docstring."""

    name: str
    dataset: str
    fps: float
    features: np.ndarray
    kp2d: np.ndarray
    w_smpl: np.ndarray
    w_3d: np.ndarray
    valid: np.ndarray
    joints3d: np.ndarray | None = None
    joints3d_smpl24: np.ndarray | None = None
    pose: np.ndarray | None = None
    betas: np.ndarray | None = None
    trans: np.ndarray | None = None
    bbox: np.ndarray | None = None
    occluded: np.ndarray | None = None
    frame_id: np.ndarray | None = None
    subject: str = field(default="")

    def __post_init__(self) -> None:
        where = f"sequence {self.dataset}/{self.name}"
        T = self.features.shape[0] if isinstance(self.features, np.ndarray) else -1
        if T < 1:
            raise ValueError(f"{where}: features must be a non-empty (T, D) array")
        _check_array(where, "features", self.features, (T, -1), optional=False)
        _check_array(where, "kp2d", self.kp2d, (T, NUM_KEYPOINTS, 3), optional=False)
        for name in ("w_smpl", "w_3d", "valid"):
            _check_array(where, name, getattr(self, name), (T,), optional=False)
        _check_array(where, "joints3d", self.joints3d, (T, NUM_KEYPOINTS, 3), optional=True)
        _check_array(where, "joints3d_smpl24", self.joints3d_smpl24, (T, 24, 3), optional=True)
        _check_array(where, "pose", self.pose, (T, 72), optional=True)
        _check_array(where, "betas", self.betas, (T, 10), optional=True)
        _check_array(where, "trans", self.trans, (T, 3), optional=True)
        _check_array(where, "bbox", self.bbox, (T, 4), optional=True)
        _check_array(where, "occluded", self.occluded, (T, NUM_KEYPOINTS), optional=True)
        _check_array(where, "frame_id", self.frame_id, (T,), optional=True)
        if self.joints3d is None and np.any(self.w_3d > 0):
            raise ValueError(f"{where}: w_3d > 0 but the sequence has no joints3d")
        if (self.pose is None or self.betas is None) and np.any(self.w_smpl > 0):
            raise ValueError(f"{where}: w_smpl > 0 but the sequence has no pose/betas")
        if not self.fps > 0:
            raise ValueError(f"{where}: fps must be positive, got {self.fps}")

    @property
    def num_frames(self) -> int:
        """Number of frames T."""
        return int(self.features.shape[0])

    @property
    def feature_dim(self) -> int:
        """Feature dimension D."""
        return int(self.features.shape[1])

    @property
    def has_3d(self) -> bool:
        """True when the sequence carries 3D joint labels (a "3D dataset" sequence)."""
        return self.joints3d is not None


@dataclass(frozen=True)
class VideoDatasetPart:
    """The sequences of one dataset of a split (e.g. ``3dpw`` or ``wild3d``) and its training
    ``stride`` (MEVA_REFERENCE §4.4: 3DPW 22, MPI-INF-3DHP 90, H36M 45, Insta 90, Penn 22)."""

    name: str
    sequences: list[VideoSequence]
    stride: int

    @property
    def has_3d(self) -> bool:
        """True when the dataset's sequences carry 3D labels (all or none do)."""
        kinds = {s.has_3d for s in self.sequences}
        if len(kinds) > 1:
            raise ValueError(f"dataset {self.name}: mixes sequences with and without 3D labels")
        return kinds.pop() if kinds else False

    @property
    def num_frames(self) -> int:
        """Total frames over the dataset's sequences."""
        return sum(s.num_frames for s in self.sequences)


def plan_training_windows(
    lengths: Sequence[int], seqlen: int, stride: int, tail: bool
) -> np.ndarray:
    """Windows (N, 2) of ``(sequence index, start frame)`` for training.

    Regular windows start at 0, stride, 2·stride, … while they fit (VIBE's ``split_into_chunks``);
    with ``tail`` an extra end-aligned window covers frames a regular one left out. A sequence
    shorter than ``seqlen`` gets one window at 0 (padded when read).
    """
    if seqlen < 1 or stride < 1:
        raise ValueError(f"seqlen/stride: expected positive integers, got {seqlen}/{stride}")
    rows: list[tuple[int, int]] = []
    for i, n in enumerate(lengths):
        if n < 1:
            raise ValueError(f"lengths[{i}]: expected a positive frame count, got {n}")
        if n <= seqlen:
            rows.append((i, 0))
            continue
        starts = list(range(0, n - seqlen + 1, stride))
        if tail and starts[-1] + seqlen < n:
            starts.append(n - seqlen)
        rows.extend((i, s) for s in starts)
    return np.asarray(rows, dtype=np.int64).reshape(-1, 2)


def _empty_batch(size: int, seqlen: int, feature_dim: int) -> dict[str, np.ndarray]:
    """Uninitialised batch buffers (see :class:`WindowDataset` for the keys)."""
    f32 = np.float32
    shapes: dict[str, tuple[tuple[int, ...], type]] = {
        "features": ((feature_dim,), f32),
        "kp2d": ((NUM_KEYPOINTS, 3), f32),
        "joints3d": ((NUM_KEYPOINTS, 3), f32),
        "pose": ((72,), f32),
        "betas": ((10,), f32),
        "w_smpl": ((), f32),
        "w_3d": ((), f32),
        "mask": ((), f32),
        "valid": ((), np.bool_),
        "occluded": ((), np.bool_),
    }
    out = {k: np.empty((size, seqlen, *shape), dtype) for k, (shape, dtype) in shapes.items()}
    out["sequence"] = np.empty(size, np.int64)
    out["start"] = np.empty(size, np.int64)
    return out


def _put(dst: np.ndarray, src: np.ndarray | None, start: int, real: int) -> None:
    """Copy frames [start, start + real) of ``src`` into ``dst`` (W, ...), repeating the last
    frame over the padding; zeros when the label is absent."""
    if src is None:
        dst[...] = 0
        return
    dst[:real] = src[start : start + real]
    if real < dst.shape[0]:
        dst[real:] = src[start + real - 1]


class WindowDataset(Dataset):
    """Training windows of ``seqlen`` frames cut from ``sequences`` at ``stride``.

    Item ``i`` is a dict of tensors, time first: ``features`` (W, D), ``kp2d`` (W, 14, 3),
    ``joints3d`` (W, 14, 3), ``pose`` (W, 72), ``betas`` (W, 10), ``w_smpl``, ``w_3d``,
    ``mask`` (W,) float32 (0 on padding; the weights and keypoint confidences are 0 there too),
    ``valid`` and ``occluded`` (W,) bool, plus ``sequence`` and ``start`` (int64 scalars).
    Absent labels are zeros with weight 0.
    """

    def __init__(
        self, sequences: Sequence[VideoSequence], seqlen: int, stride: int, tail: bool = True
    ) -> None:
        if not sequences:
            raise ValueError("sequences: expected at least one sequence to cut windows from")
        dims = {s.feature_dim for s in sequences}
        if len(dims) != 1:
            raise ValueError(
                f"sequences: feature dimensions differ across sequences: {sorted(dims)}"
            )
        self.sequences = list(sequences)
        self.seqlen = int(seqlen)
        self.windows = plan_training_windows(
            [s.num_frames for s in self.sequences], self.seqlen, stride, tail
        )
        short = sum(s.num_frames < self.seqlen for s in self.sequences)
        if short:
            log.info(
                "%d of %d sequences are shorter than seqlen=%d: one padded, masked window each",
                short,
                len(self.sequences),
                self.seqlen,
            )

    def __len__(self) -> int:
        return int(self.windows.shape[0])

    @property
    def feature_dim(self) -> int:
        """Feature dimension D of the sequences."""
        return self.sequences[0].feature_dim

    def fill(self, index: int, out: dict[str, np.ndarray], row: int) -> None:
        """Write window ``index`` into row ``row`` of batch buffers ``out`` (one copy per frame)."""
        seq_index, start = (int(v) for v in self.windows[index])
        seq = self.sequences[seq_index]
        real = min(start + self.seqlen, seq.num_frames) - start
        for key in ("features", "kp2d", "joints3d", "pose", "betas", "w_smpl", "w_3d", "valid"):
            _put(out[key][row], getattr(seq, key), start, real)
        mask = out["mask"][row]
        mask[:real], mask[real:] = 1.0, 0.0
        out["kp2d"][row, real:, :, 2] = 0.0
        for key in ("w_smpl", "w_3d", "valid"):
            out[key][row, real:] = 0
        occluded = out["occluded"][row]
        occluded[real:] = False
        if seq.occluded is None:
            occluded[:real] = False
        else:
            occluded[:real] = seq.occluded[start : start + real].any(axis=1)
        out["sequence"][row], out["start"][row] = seq_index, start

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        out = _empty_batch(1, self.seqlen, self.feature_dim)
        self.fill(index, out, 0)
        return {k: torch.from_numpy(v[0:1].reshape(v.shape[1:])) for k, v in out.items()}


class WindowBatches(ConcatDataset):
    """Window datasets concatenated; :meth:`__getitems__` builds a whole batch at once.

    A ``DataLoader`` with a batch sampler calls ``__getitems__(indices)``: every window is
    copied once, straight from the (memory-mapped) sequences into the batch buffers, with no
    per-item tensors and no stacking. Pass ``collate_fn=collate_windows``.
    """

    def __init__(self, datasets: Sequence[WindowDataset]) -> None:
        super().__init__(datasets)
        dims = {d.feature_dim for d in datasets}
        lengths = {d.seqlen for d in datasets}
        if len(dims) != 1 or len(lengths) != 1:
            raise ValueError(
                f"datasets: feature dims {sorted(dims)} / seqlens {sorted(lengths)} differ"
            )
        self.seqlen, self.feature_dim = lengths.pop(), dims.pop()

    def __getitems__(self, indices: Sequence[int]) -> dict[str, torch.Tensor]:
        out = _empty_batch(len(indices), self.seqlen, self.feature_dim)
        for row, index in enumerate(indices):
            part = bisect.bisect_right(self.cumulative_sizes, index)
            local = index - (self.cumulative_sizes[part - 1] if part else 0)
            self.datasets[part].fill(local, out, row)
        return {k: torch.from_numpy(v) for k, v in out.items()}


class MixedBatchSampler(Sampler[list[int]]):
    """Batches of ``int(batch_size·ratio_2d)`` 2D windows, then the rest 3D (VIBE/MEVA §4.3).

    Indices address the 2D windows first, then the 3D windows (:func:`mixed_training_set`'s
    :class:`WindowBatches`). Each part
    is drawn from its own reshuffled permutation, so every window is used once before any
    repeats; an epoch is ``num_batches`` batches. Call :meth:`set_epoch` for a new order.
    """

    def __init__(
        self,
        num_2d: int,
        num_3d: int,
        batch_size: int,
        ratio_2d: float,
        num_batches: int,
        seed: int,
    ) -> None:
        if not 0.0 <= ratio_2d <= 1.0:
            raise ValueError(f"ratio_2d: expected a fraction in [0, 1], got {ratio_2d}")
        if batch_size < 1 or num_batches < 1:
            raise ValueError(
                "batch_size/num_batches: expected positive integers, got "
                f"{batch_size}/{num_batches}"
            )
        self.batch_2d = int(batch_size * ratio_2d)
        self.batch_3d = batch_size - self.batch_2d
        if self.batch_2d and num_2d < 1:
            raise ValueError(f"ratio_2d={ratio_2d} asks for 2D windows but there are none")
        if self.batch_3d and num_3d < 1:
            raise ValueError("the batch needs 3D windows but there are none")
        self.num_2d, self.num_3d = int(num_2d), int(num_3d)
        self.num_batches = int(num_batches)
        self.seed = int(seed)
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        """Reseed the draw order (call once per epoch, like DistributedSampler)."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return self.num_batches

    @staticmethod
    def _stream(rng: np.random.Generator, n: int, offset: int) -> Iterator[int]:
        while True:
            yield from (offset + rng.permutation(n)).tolist()

    def __iter__(self) -> Iterator[list[int]]:
        rng = np.random.default_rng([self.seed, self.epoch])
        stream_2d = self._stream(rng, self.num_2d, 0) if self.batch_2d else iter(())
        stream_3d = self._stream(rng, self.num_3d, self.num_2d) if self.batch_3d else iter(())
        for _ in range(self.num_batches):
            batch = [next(stream_2d) for _ in range(self.batch_2d)]
            batch += [next(stream_3d) for _ in range(self.batch_3d)]
            yield batch


def collate_windows(
    items: Sequence[dict[str, torch.Tensor]] | Mapping[str, torch.Tensor],
) -> dict[str, torch.Tensor]:
    """Batch window items: a batch already built by :meth:`WindowBatches.__getitems__` passes
    through; a list of items is stacked with numpy (one single-threaded copy per key — torch's
    multi-threaded ``stack`` took 350 ms instead of 4 ms for a 32 × 90 × 2048 batch on 2 busy
    cores)."""
    if isinstance(items, Mapping):
        return dict(items)
    if not items:
        raise ValueError("items: expected at least one window item")
    return {k: torch.from_numpy(np.stack([item[k].numpy() for item in items])) for k in items[0]}


def mixed_training_set(
    parts: Sequence[VideoDatasetPart],
    seqlen: int,
    batch_size: int,
    ratio_2d: float,
    num_batches: int,
    seed: int,
    tail: bool = True,
) -> tuple[WindowBatches, MixedBatchSampler]:
    """Training windows of every part (each at its own stride) and the sampler of mixed batches.

    Use as ``DataLoader(dataset, batch_sampler=sampler, collate_fn=collate_windows)`` (or
    :func:`mixed_training_loader`): each batch holds ``int(B·ratio_2d)``
    windows of the 2D-only parts, then windows of the 3D parts, each part contributing in
    proportion to its number of windows (VIBE concatenates its datasets the same way).
    """
    windows_2d = [WindowDataset(p.sequences, seqlen, p.stride, tail) for p in parts if not p.has_3d]
    windows_3d = [WindowDataset(p.sequences, seqlen, p.stride, tail) for p in parts if p.has_3d]
    if not windows_2d and not windows_3d:
        raise ValueError("parts: expected at least one dataset part")
    sampler = MixedBatchSampler(
        num_2d=sum(len(w) for w in windows_2d),
        num_3d=sum(len(w) for w in windows_3d),
        batch_size=batch_size,
        ratio_2d=ratio_2d,
        num_batches=num_batches,
        seed=seed,
    )
    for p in parts:
        log.info(
            "Training windows: %s (%s) stride %d, %d sequences, %d frames",
            p.name,
            "3D" if p.has_3d else "2D",
            p.stride,
            len(p.sequences),
            p.num_frames,
        )
    return WindowBatches([*windows_2d, *windows_3d]), sampler


def mixed_training_loader(
    windows: tuple[WindowBatches, MixedBatchSampler], num_workers: int = 0
) -> DataLoader:
    """A ``DataLoader`` over ``windows`` = :func:`mixed_training_set`'s result (numpy collate).

    Call ``loader.batch_sampler.set_epoch(epoch)`` for a new draw order each epoch.
    """
    dataset, sampler = windows
    return DataLoader(
        dataset,
        batch_sampler=sampler,
        collate_fn=collate_windows,
        num_workers=num_workers,
        persistent_workers=num_workers > 0,
    )
