"""Window plans and stitched long-sequence inference (MEVA_REFERENCE §5)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from meva.evaluation.windows import SEAM_MODES, plan_windows, run_windowed

W, OV = 8, 4  # small window and (even) overlap for fast tests
LENGTHS = (1, W - 1, W, W + 1, 3 * W + 7)


def _kept_ranges(plan) -> list[tuple[int, int]]:
    """Output frame ranges [first, last] of each piece."""
    return [
        (plan.starts[p.window] + p.local_start, plan.starts[p.window] + p.local_stop - 1)
        for p in plan.pieces
    ]


@pytest.mark.parametrize(
    ("overlap", "num_frames", "starts", "kept"),
    [
        (10, 300, (0, 80, 160, 210), [(0, 84), (85, 164), (165, 244), (245, 299)]),
        (20, 170, (0, 70, 80), [(0, 79), (80, 149), (150, 169)]),
    ],
)
def test_cut_reproduces_the_reference_worked_examples(overlap, num_frames, starts, kept) -> None:
    plan = plan_windows(num_frames, 90, overlap, "cut")
    assert plan.starts == starts
    assert _kept_ranges(plan) == kept
    assert plan.seams == tuple(first for first, _ in kept[1:])


def test_cut_always_appends_the_end_window_even_when_it_duplicates() -> None:
    # N = 250 with O = 10: regular starts 0, 80, 160 end exactly at 250; the extra window is the
    # same one, so it runs once and contributes its last O/2 frames.
    plan = plan_windows(250, 90, 10, "cut")
    assert plan.starts == (0, 80, 160)
    assert _kept_ranges(plan) == [(0, 84), (85, 164), (165, 244), (245, 249)]
    assert plan.pieces[-1].window == plan.pieces[-2].window == 2


def test_none_is_non_overlapping_with_an_end_aligned_last_window() -> None:
    plan = plan_windows(3 * W + 7, W, 0, "none")
    assert plan.starts == (0, W, 2 * W, 3 * W + 7 - W)
    assert _kept_ranges(plan)[-1] == (3 * W, 3 * W + 6)  # only the 7 frames not covered before


PADDED_MODES = tuple(m for m in SEAM_MODES if m != "complete")


@pytest.mark.parametrize("seam", PADDED_MODES)
@pytest.mark.parametrize("num_frames", LENGTHS)
def test_every_frame_is_covered_once_or_blended_to_unit_weight(seam, num_frames) -> None:
    plan = plan_windows(num_frames, W, OV, seam)
    np.testing.assert_allclose(plan.weight_sum(), 1.0, atol=1e-12)
    if seam in ("none", "cut"):
        np.testing.assert_array_equal(plan.piece_count(), 1)
    assert all(0 <= s <= plan.padded_length - W for s in plan.starts)


@pytest.mark.parametrize("num_frames", LENGTHS)
def test_complete_covers_whole_windows_only(num_frames) -> None:
    plan = plan_windows(num_frames, W, OV, "complete")
    whole = num_frames // W
    assert plan.starts == tuple(range(0, whole * W, W))
    np.testing.assert_array_equal(plan.covered(), np.arange(num_frames) < whole * W)
    np.testing.assert_allclose(plan.weight_sum(), plan.covered().astype(float))
    if whole:
        x = _sequence(num_frames)
        out = run_windowed(_WindowModel(), x, W, OV, "complete")
        for s in plan.starts:
            assert torch.equal(out[s : s + W], _single_window_output(x, s))
        assert torch.all(out[whole * W :] == 0)
    else:
        with pytest.raises(ValueError, match="no complete window"):
            run_windowed(_WindowModel(), _sequence(num_frames), W, OV, "complete")


class _WindowModel:
    """Output depends on the whole window (cumulative sum + window mean); records batch sizes."""

    def __init__(self) -> None:
        self.batch_sizes: list[int] = []

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        self.batch_sizes.append(x.shape[0])
        return torch.cumsum(x, dim=1) + x.mean(dim=1, keepdim=True) * torch.arange(1, 4)


def _sequence(num_frames: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(num_frames)
    return torch.randn(num_frames, 3, generator=g, dtype=torch.float64)


def _single_window_output(x: torch.Tensor, start: int) -> torch.Tensor:
    index = torch.arange(start, start + W).clamp_max(x.shape[0] - 1)
    return _WindowModel()(x[index][None])[0]


@pytest.mark.parametrize("seam", PADDED_MODES)
@pytest.mark.parametrize("num_frames", LENGTHS)
def test_stitched_length_and_equality_to_single_windows(seam, num_frames) -> None:
    x = _sequence(num_frames)
    out = run_windowed(_WindowModel(), x, W, OV, seam, chunk_size=2)
    assert out.shape == (num_frames, 3)
    plan = plan_windows(num_frames, W, OV, seam)
    covering = np.zeros(plan.padded_length, dtype=int)
    for s in plan.starts:
        covering[s : s + W] += 1
    singles = {s: _single_window_output(x, s) for s in plan.starts}
    checked = 0
    for frame in range(num_frames):
        if covering[frame] == 1:  # away from every overlap: exactly the one window's output
            (start,) = [s for s in plan.starts if s <= frame < s + W]
            assert torch.equal(out[frame], singles[start][frame - start])
            checked += 1
    assert checked > 0
    if seam != "blend":  # hard cuts: every frame, overlap or not, is its source window's output
        for piece in plan.pieces:
            s = plan.starts[piece.window]
            lo, hi = s + piece.local_start, min(s + piece.local_stop, num_frames)
            if lo < hi:
                expected = singles[s][piece.local_start : piece.local_start + hi - lo]
                assert torch.equal(out[lo:hi], expected)


def test_blend_is_a_linear_cross_fade_in_a_regular_overlap() -> None:
    x = _sequence(3 * W + 7)
    out = run_windowed(_WindowModel(), x, W, OV, "blend")
    a, b = _single_window_output(x, 0), _single_window_output(x, W - OV)
    for i in range(OV):  # frame W − OV + i: weight (i + 1)/(OV + 1) on the second window
        w = (i + 1) / (OV + 1)
        frame = W - OV + i
        torch.testing.assert_close(out[frame], (1 - w) * a[frame] + w * b[i], rtol=0, atol=1e-12)


def test_short_sequences_are_padded_with_the_last_frame_and_cropped() -> None:
    x = _sequence(3)
    seen = []

    def model(batch: torch.Tensor) -> torch.Tensor:
        seen.append(batch.clone())
        return batch * 2

    out = run_windowed(model, x, W, OV, "cut")
    assert out.shape == (3, 3)
    torch.testing.assert_close(out, x * 2)
    assert seen[0].shape == (1, W, 3)
    torch.testing.assert_close(seen[0][0, 3:], x[-1].expand(W - 3, 3))


def test_batches_are_bounded_by_chunk_size_and_results_do_not_depend_on_it() -> None:
    x = _sequence(20 * W + 3)
    plan = plan_windows(x.shape[0], W, OV, "cut")
    reference = run_windowed(_WindowModel(), x, W, OV, "cut", chunk_size=plan.num_windows)
    for chunk in (1, 3, 7):
        model = _WindowModel()
        out = run_windowed(model, x, W, OV, "cut", chunk_size=chunk)
        assert max(model.batch_sizes) == chunk
        assert sum(model.batch_sizes) == plan.num_windows  # each window runs exactly once
        torch.testing.assert_close(out, reference, rtol=0, atol=1e-12)


def test_dict_inputs_and_outputs() -> None:
    x = _sequence(2 * W + 1)
    mask = torch.arange(2 * W + 1)

    def model(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {"double": batch["x"] * 2, "frame": batch["frame"]}

    out = run_windowed(model, {"x": x, "frame": mask}, W, OV, "cut")
    torch.testing.assert_close(out["double"], 2 * x)
    torch.testing.assert_close(out["frame"], mask)  # integer outputs stitch under hard cuts


def test_bad_arguments_and_outputs_are_rejected() -> None:
    x = _sequence(20)
    with pytest.raises(ValueError, match="even overlap"):
        plan_windows(20, W, 3, "cut")
    with pytest.raises(ValueError, match="overlap < window"):
        plan_windows(20, W, W, "blend")
    with pytest.raises(ValueError, match="seam"):
        plan_windows(20, W, 2, "average")
    with pytest.raises(ValueError, match="num_frames"):
        plan_windows(0, W, 2, "cut")
    with pytest.raises(ValueError, match=r"fn output: expected shape \(2, 8, ...\)"):
        run_windowed(lambda b: b[:, :-1], x, W, 2, "cut", chunk_size=2)
    with pytest.raises(TypeError, match="floating-point"):
        run_windowed(lambda b: b.long(), x, W, 2, "blend")
    with pytest.raises(ValueError, match="chunk_size"):
        run_windowed(lambda b: b, x, W, 2, "cut", chunk_size=0)
    with pytest.raises(ValueError, match="one shared N"):
        run_windowed(lambda b: b["a"], {"a": x, "b": x[:-1]}, W, 2, "cut")
