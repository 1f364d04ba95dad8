"""Long-sequence inference: split a sequence into fixed-length windows and stitch the outputs.

A temporal model sees W frames at a time (W = 90 for MEVA). :func:`plan_windows` decides, for a
sequence of N frames, where the windows start and which of their frames make the output, without
running anything; :func:`run_windowed` runs a model over all windows of a sequence in batches of at
most ``chunk_size`` windows and stitches the result back to N frames.

Seam modes (MEVA_REFERENCE §5):

- ``none``: non-overlapping windows at 0, W, 2W, … (the paper). When N is not a multiple of W, the
  last window is **end-aligned** (it covers the last W real frames) and only its frames not
  covered before are kept, so the model never sees made-up frames when N ≥ W.
- ``cut``: the original code's ``get_chunk_with_overlap`` scheme (O even): regular windows at
  0, W−O, 2(W−O), … while they fit, plus one window on the last W frames, always; the first window
  keeps local frames [0, W−O/2), the others [O/2, W−O/2), the end-aligned one its last
  L = N − W − s_last + O/2 frames (s_last: start of the last regular window). Hard cuts in the
  middle of each overlap; every frame comes from exactly one window.
- ``blend``: windows as for ``cut`` (stride W−O, end-aligned last window, no duplicate); inside
  each overlap the two windows are cross-faded linearly, weights normalised to sum to one per
  frame. Frames covered by a single window are copied unchanged.
- ``complete``: VIBE's evaluator (MEVA_REFERENCE §5.4): non-overlapping windows at 0, W, 2W, …
  while they fit, **complete windows only**: the N mod W tail frames, and every frame of a
  sequence shorter than W, get no prediction (:meth:`WindowPlan.covered`; the evaluation stage
  scores the covered prefix only).

Except under ``complete``, sequences shorter than W are padded at the end by repeating the last
frame, and the output is cropped back to N frames: they are never skipped.

:meth:`WindowPlan.seam_terms` marks the acceleration terms (frames t, t+1, t+2) that cross a
seam: whose three output frames are not all copied from one and the same window (a cut between
windows, or a blended frame). With ``cut`` each seam touches 2 terms, so with O = 10 about
2/(W − O) of them: 32 % for W = 16, 9 % for W = 30, 2 % for W = 90 on 300-frame sequences.

Frame indices are 0-based; local indices count from a window's first frame.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from meva.checks import checked_int

__all__ = ["SEAM_MODES", "WindowPiece", "WindowPlan", "plan_windows", "run_windowed"]

log = logging.getLogger(__name__)

SEAM_MODES: tuple[str, ...] = ("none", "cut", "blend", "complete")

TensorOrDict = torch.Tensor | Mapping[str, torch.Tensor]


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields explicitly
class WindowPiece:
    """The frames one window contributes: local [local_start, local_stop) with ``weights``.

    ``weights`` (local_stop − local_start,) float64 are 1 except inside ``blend`` overlaps.
    """

    window: int
    local_start: int
    local_stop: int
    weights: np.ndarray

    @property
    def is_copy(self) -> bool:
        """True when every weight is exactly 1 (the frames are copied, not blended)."""
        return bool(np.all(self.weights == 1.0))


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields explicitly
class WindowPlan:
    """Where the windows of an N-frame sequence start and which frames each one contributes.

    ``starts`` are window starts in the padded sequence of ``padded_length`` = max(N, W) frames;
    ``pieces`` map window frames to output frames (output frame = start + local index).
    """

    num_frames: int
    window: int
    overlap: int
    seam: str
    starts: tuple[int, ...]
    pieces: tuple[WindowPiece, ...]

    @property
    def padded_length(self) -> int:
        """Frames after edge padding: max(N, W)."""
        return max(self.num_frames, self.window)

    @property
    def num_windows(self) -> int:
        """Number of distinct windows the model runs on."""
        return len(self.starts)

    def weight_sum(self) -> np.ndarray:
        """Sum over pieces of the weight each output frame receives, (N,); all ones when correct."""
        total = np.zeros(self.padded_length)
        for piece in self.pieces:
            s = self.starts[piece.window]
            total[s + piece.local_start : s + piece.local_stop] += piece.weights
        return total[: self.num_frames]

    def piece_count(self) -> np.ndarray:
        """How many pieces contribute to each output frame, (N,) ints (1 for ``none``/``cut``)."""
        count = np.zeros(self.padded_length, dtype=np.int64)
        for piece in self.pieces:
            s = self.starts[piece.window]
            count[s + piece.local_start : s + piece.local_stop] += 1
        return count[: self.num_frames]

    def covered(self) -> np.ndarray:
        """(N,) bool: the output frames some window predicts (all but ``complete``'s tail)."""
        return self.piece_count() > 0

    def frame_sources(self) -> np.ndarray:
        """(N,) int: the window each output frame is copied from; −1 where it is blended from
        several windows (or, under ``complete``, not predicted)."""
        source = np.full(self.padded_length, -1, dtype=np.int64)
        count = np.zeros(self.padded_length, dtype=np.int64)
        for piece in self.pieces:
            s = self.starts[piece.window]
            frames = slice(s + piece.local_start, s + piece.local_stop)
            count[frames] += 1
            source[frames] = np.where(piece.weights == 1.0, piece.window, -1)
        source[count != 1] = -1
        return source[: self.num_frames]

    def seam_terms(self) -> np.ndarray:
        """(max(N − 2, 0),) bool: acceleration term t (frames t, t+1, t+2) crosses a seam — its
        three frames are not all copied from the same single window."""
        if self.num_frames < 3:
            return np.zeros(0, dtype=bool)
        src = self.frame_sources()
        same = (src[:-2] == src[1:-1]) & (src[1:-1] == src[2:]) & (src[:-2] >= 0)
        return ~same

    @property
    def seams(self) -> tuple[int, ...]:
        """Output frames where the output switches to a new window (cut frames; blend centres)."""
        if self.seam == "blend":
            out = [
                (self.starts[k] + self.starts[k - 1] + self.window) // 2
                for k in range(1, len(self.starts))
            ]
        else:
            out = [
                self.starts[p.window] + p.local_start
                for prev, p in zip(self.pieces, self.pieces[1:], strict=False)
                if p.window != prev.window
            ]
        return tuple(f for f in out if 0 < f < self.num_frames)


def _regular_starts(padded: int, window: int, stride: int) -> list[int]:
    return list(range(0, padded - window + 1, stride))


def _ones_piece(window: int, start: int, stop: int) -> WindowPiece:
    return WindowPiece(window, start, stop, np.ones(stop - start))


def _plan_none(padded: int, window: int) -> tuple[list[int], list[WindowPiece]]:
    starts = _regular_starts(padded, window, window)
    pieces = [_ones_piece(k, 0, window) for k in range(len(starts))]
    remainder = padded - (starts[-1] + window)
    if remainder > 0:
        starts.append(padded - window)
        pieces.append(_ones_piece(len(starts) - 1, window - remainder, window))
    return starts, pieces


def _plan_complete(num_frames: int, window: int) -> tuple[list[int], list[WindowPiece]]:
    starts = _regular_starts(num_frames, window, window)
    return starts, [_ones_piece(k, 0, window) for k in range(len(starts))]


def _plan_cut(padded: int, window: int, overlap: int) -> tuple[list[int], list[WindowPiece]]:
    half = overlap // 2
    starts = _regular_starts(padded, window, window - overlap)
    pieces = [_ones_piece(0, 0, window - half)]
    pieces += [_ones_piece(k, half, window - half) for k in range(1, len(starts))]
    keep_last = padded - window - starts[-1] + half
    if starts[-1] != padded - window:
        starts.append(padded - window)
    if keep_last > 0:
        pieces.append(_ones_piece(len(starts) - 1, window - keep_last, window))
    return starts, pieces


def _plan_blend(padded: int, window: int, overlap: int) -> tuple[list[int], list[WindowPiece]]:
    starts = _regular_starts(padded, window, window - overlap)
    if starts[-1] != padded - window:
        starts.append(padded - window)
    local = np.arange(window, dtype=np.float64)
    raw = []
    for k, s in enumerate(starts):
        w = np.ones(window)
        if k > 0:  # ramp up across the overlap with the previous window
            ov = starts[k - 1] + window - s
            w = np.minimum(w, (local + 1.0) / (ov + 1.0))
        if k + 1 < len(starts):  # ramp down across the overlap with the next window
            ov = s + window - starts[k + 1]
            w = np.minimum(w, (window - local) / (ov + 1.0))
        raw.append(w)
    total = np.zeros(padded)
    for s, w in zip(starts, raw, strict=True):
        total[s : s + window] += w
    pieces = [
        WindowPiece(k, 0, window, w / total[s : s + window])
        for k, (s, w) in enumerate(zip(starts, raw, strict=True))
    ]
    return starts, pieces


def plan_windows(num_frames: int, window: int, overlap: int = 0, seam: str = "none") -> WindowPlan:
    """Plan the windows of a ``num_frames`` sequence for windows of ``window`` frames.

    ``overlap`` O (frames shared by consecutive windows) must satisfy 0 ≤ O < W; it must be even
    for ``cut`` and is ignored by ``none`` (which has no overlap but the end-aligned last window)
    and ``complete`` (no overlap, no end-aligned window: the tail is not predicted).
    """
    num_frames = checked_int(num_frames, "num_frames", 1)
    window = checked_int(window, "window", 1)
    overlap = checked_int(overlap, "overlap", 0)
    if seam not in SEAM_MODES:
        raise ValueError(f"seam: expected one of {SEAM_MODES}, got {seam!r}")
    if overlap >= window:
        raise ValueError(f"overlap: expected 0 ≤ overlap < window={window}, got {overlap}")
    if seam == "cut" and overlap % 2:
        raise ValueError(
            f"overlap: seam='cut' cuts mid-overlap and needs an even overlap, got {overlap}"
        )
    padded = max(num_frames, window)
    if seam == "complete":
        starts, pieces = _plan_complete(num_frames, window)
    elif seam == "none":
        starts, pieces = _plan_none(padded, window)
    elif seam == "cut":
        starts, pieces = _plan_cut(padded, window, overlap)
    else:
        starts, pieces = _plan_blend(padded, window, overlap)
    return WindowPlan(num_frames, window, overlap, seam, tuple(starts), tuple(pieces))


def _as_input_dict(inputs: TensorOrDict) -> tuple[dict[str, torch.Tensor], bool]:
    if isinstance(inputs, torch.Tensor):
        return {"": inputs}, False
    if not isinstance(inputs, Mapping) or not inputs:
        raise TypeError("inputs: expected a tensor (N, ...) or a non-empty dict of such tensors")
    out = {}
    for key, value in inputs.items():
        if not isinstance(value, torch.Tensor):
            raise TypeError(f"inputs[{key!r}]: expected a torch.Tensor, got {type(value).__name__}")
        out[key] = value
    return out, True


def _sequence_length(inputs: dict[str, torch.Tensor]) -> int:
    lengths = {key: (v.shape[0] if v.dim() > 0 else None) for key, v in inputs.items()}
    if None in lengths.values() or len(set(lengths.values())) != 1:
        shapes = {k or "inputs": tuple(v.shape) for k, v in inputs.items()}
        raise ValueError(f"inputs: expected tensors (N, ...) with one shared N, got {shapes}")
    num_frames = next(iter(lengths.values()))
    if num_frames == 0:
        raise ValueError("inputs: the sequence has no frames")
    return num_frames


class _Stitcher:
    """Accumulates window outputs (B, W, ...) into (padded_length, ...) tensors."""

    def __init__(self, plan: WindowPlan) -> None:
        self.plan = plan
        self.by_window: dict[int, list[WindowPiece]] = {}
        for piece in plan.pieces:
            self.by_window.setdefault(piece.window, []).append(piece)
        self.out: dict[str, torch.Tensor] | None = None
        self.is_dict = False

    def _outputs(self, result: object, batch: int) -> dict[str, torch.Tensor]:
        if isinstance(result, torch.Tensor):
            outputs, is_dict = {"": result}, False
        elif isinstance(result, Mapping) and result:
            outputs, is_dict = dict(result), True
        else:
            raise TypeError(f"fn: expected a tensor or a non-empty dict of tensors, got {result!r}")
        for key, value in outputs.items():
            name = f"fn output[{key!r}]" if is_dict else "fn output"
            if not isinstance(value, torch.Tensor):
                raise TypeError(f"{name}: expected a torch.Tensor, got {type(value).__name__}")
            if value.dim() < 2 or tuple(value.shape[:2]) != (batch, self.plan.window):
                raise ValueError(
                    f"{name}: expected shape ({batch}, {self.plan.window}, ...), "
                    f"got {tuple(value.shape)}"
                )
            if self.plan.seam == "blend" and not value.is_floating_point():
                raise TypeError(
                    f"{name}: seam='blend' needs floating-point outputs, got {value.dtype}"
                )
        if self.out is None:
            self.is_dict = is_dict
            self.out = {
                k: v.new_zeros((self.plan.padded_length, *v.shape[2:])) for k, v in outputs.items()
            }
        elif set(outputs) != set(self.out) or is_dict != self.is_dict:
            raise ValueError("fn: returned different output keys for different window batches")
        return outputs

    def add(self, first_window: int, result: object, batch: int) -> None:
        outputs = self._outputs(result, batch)
        for b in range(batch):
            start = self.plan.starts[first_window + b]
            for piece in self.by_window.get(first_window + b, ()):
                lo, hi = start + piece.local_start, start + piece.local_stop
                for key, y in outputs.items():
                    src = y[b, piece.local_start : piece.local_stop]
                    if piece.is_copy and self.plan.seam != "blend":
                        self.out[key][lo:hi] = src
                    else:
                        w = torch.as_tensor(piece.weights, dtype=src.dtype, device=src.device)
                        self.out[key][lo:hi] += w.reshape(-1, *([1] * (src.dim() - 1))) * src

    def result(self) -> TensorOrDict:
        cropped = {k: v[: self.plan.num_frames] for k, v in self.out.items()}
        return cropped if self.is_dict else cropped[""]


def run_windowed(
    fn: Callable[[TensorOrDict], TensorOrDict],
    inputs: TensorOrDict,
    window: int,
    overlap: int = 0,
    seam: str = "none",
    chunk_size: int = 32,
    progress: bool = False,
) -> TensorOrDict:
    """Run ``fn`` over all windows of one sequence and stitch its outputs back to N frames.

    ``inputs`` is a tensor (N, ...) or a dict of tensors sharing N; ``fn`` receives the same kind
    of object batched as (B, W, ...) with B ≤ ``chunk_size`` and returns a tensor or a dict of
    tensors (B, W, ...). At most ``chunk_size`` windows exist at once (bounded memory). The result
    has the structure of ``fn``'s output with leading length N (under ``complete``, zeros on the
    tail frames no whole window covers). Runs under ``torch.no_grad()``.
    """
    chunk_size = checked_int(chunk_size, "chunk_size", 1)
    named, inputs_are_dict = _as_input_dict(inputs)
    num_frames = _sequence_length(named)
    plan = plan_windows(num_frames, window, overlap, seam)
    if plan.num_windows == 0:
        raise ValueError(
            f"seam='complete': a {num_frames}-frame sequence has no complete window of {window} "
            "frames (VIBE's evaluator skips it; so does the evaluation stage)"
        )
    device = next(iter(named.values())).device
    starts = torch.tensor(plan.starts, dtype=torch.long, device=device)
    local = torch.arange(plan.window, device=device)
    stitcher = _Stitcher(plan)
    chunks = range(0, plan.num_windows, chunk_size)
    log.debug("run_windowed: N=%d, %d windows, seam=%s", num_frames, plan.num_windows, seam)
    with torch.no_grad():
        for first in tqdm(chunks, desc="windows", unit="chunk", disable=not progress):
            # Frame indices of the chunk's windows; clamping repeats the last frame (padding).
            index = (starts[first : first + chunk_size, None] + local).clamp_max(num_frames - 1)
            batch = {k: v[index] for k, v in named.items()}
            result = fn(batch if inputs_are_dict else batch[""])
            stitcher.add(first, result, index.shape[0])
    return stitcher.result()
