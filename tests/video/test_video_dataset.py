"""Training windows, padding masks and VIBE's mixed 2D/3D batches."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from meva.video.dataset import (
    MixedBatchSampler,
    VideoDatasetPart,
    VideoSequence,
    WindowBatches,
    WindowDataset,
    collate_windows,
    mixed_training_set,
    plan_training_windows,
)


def _sequence(
    T: int, has_3d: bool, name: str = "s", D: int = 8, offset: float = 0.0
) -> VideoSequence:
    frames = np.arange(T, dtype=np.float32) + offset
    kp2d = np.ones((T, 14, 3), dtype=np.float32) * frames[:, None, None] / 1000
    kw = {}
    if has_3d:
        kw = dict(
            joints3d=np.broadcast_to(frames[:, None, None], (T, 14, 3)).copy(),
            pose=np.broadcast_to(frames[:, None], (T, 72)).copy(),
            betas=np.zeros((T, 10), dtype=np.float32),
        )
    return VideoSequence(
        name=name,
        dataset="3d" if has_3d else "2d",
        fps=30.0,
        features=np.broadcast_to(frames[:, None], (T, D)).copy(),
        kp2d=kp2d,
        w_smpl=np.full(T, 1.0 if has_3d else 0.0, dtype=np.float32),
        w_3d=np.full(T, 1.0 if has_3d else 0.0, dtype=np.float32),
        valid=np.ones(T, dtype=bool),
        **kw,
    )


def test_plan_training_windows_strides_tail_and_short_sequences():
    windows = plan_training_windows([200, 90, 50, 100], seqlen=90, stride=45, tail=False)
    np.testing.assert_array_equal(windows, [[0, 0], [0, 45], [0, 90], [1, 0], [2, 0], [3, 0]])
    with_tail = plan_training_windows([200, 100], seqlen=90, stride=45, tail=True)
    np.testing.assert_array_equal(with_tail, [[0, 0], [0, 45], [0, 90], [0, 110], [1, 0], [1, 10]])
    with pytest.raises(ValueError, match="lengths"):
        plan_training_windows([0], 90, 45, True)


def test_window_items_copy_the_frames_and_pad_short_sequences_with_a_mask():
    ds = WindowDataset(
        [_sequence(100, True), _sequence(40, True, offset=1000)], seqlen=90, stride=10
    )
    assert len(ds) == 2 + 1
    item = ds[1]  # the end-aligned tail window of the first sequence starts at 10
    assert int(item["start"]) == 10 and int(item["sequence"]) == 0
    np.testing.assert_array_equal(item["features"][:, 0].numpy(), np.arange(10, 100))
    assert item["mask"].sum() == 90
    short = ds[2]
    assert short["features"].shape == (90, 8)
    np.testing.assert_array_equal(short["mask"].numpy(), np.r_[np.ones(40), np.zeros(50)])
    # Padding repeats the last real frame; its weights and confidences are zero.
    assert torch.all(short["features"][40:] == 1039)
    assert torch.all(short["w_3d"][40:] == 0) and torch.all(short["w_3d"][:40] == 1)
    assert torch.all(short["kp2d"][40:, :, 2] == 0) and torch.all(short["kp2d"][:40, :, 2] > 0)
    assert not short["valid"][40:].any()


def test_two_d_windows_have_zero_labels_and_weights():
    item = WindowDataset([_sequence(95, False)], seqlen=90, stride=90)[0]
    assert torch.all(item["joints3d"] == 0) and torch.all(item["pose"] == 0)
    assert torch.all(item["w_smpl"] == 0) and torch.all(item["w_3d"] == 0)


def test_sequence_schema_is_validated():
    with pytest.raises(ValueError, match="kp2d must have shape"):
        VideoSequence(
            name="x",
            dataset="d",
            fps=30.0,
            features=np.zeros((5, 4)),
            kp2d=np.zeros((5, 13, 3)),
            w_smpl=np.zeros(5),
            w_3d=np.zeros(5),
            valid=np.ones(5, bool),
        )
    with pytest.raises(ValueError, match="w_3d > 0 but the sequence has no joints3d"):
        VideoSequence(
            name="x",
            dataset="d",
            fps=30.0,
            features=np.zeros((5, 4)),
            kp2d=np.zeros((5, 14, 3)),
            w_smpl=np.zeros(5),
            w_3d=np.ones(5),
            valid=np.ones(5, bool),
        )


def test_mixed_batches_put_int_ratio_2d_windows_first_and_cycle_each_part():
    sampler = MixedBatchSampler(
        num_2d=7, num_3d=5, batch_size=32, ratio_2d=0.6, num_batches=3, seed=1
    )
    batches = list(sampler)
    assert len(batches) == 3 and all(len(b) == 32 for b in batches)
    for b in batches:
        assert all(i < 7 for i in b[:19]) and all(7 <= i < 12 for i in b[19:])
    # Each part is a sequence of permutations: every window once before any repeats.
    stream_2d = [i for b in batches for i in b[:19]]
    assert sorted(stream_2d[:7]) == list(range(7)) and sorted(stream_2d[7:14]) == list(range(7))
    assert batches == list(sampler)
    sampler.set_epoch(1)
    assert batches != list(sampler)
    with pytest.raises(ValueError, match="no"):
        MixedBatchSampler(num_2d=0, num_3d=5, batch_size=4, ratio_2d=0.5, num_batches=1, seed=0)


def test_mixed_training_set_uses_each_parts_stride_and_loads_with_a_dataloader():
    parts = [
        VideoDatasetPart("wild3d", [_sequence(200, True, "a")], stride=22),
        VideoDatasetPart("studio3d", [_sequence(200, True, "b")], stride=45),
        VideoDatasetPart("wild2d", [_sequence(180, False, "c")], stride=90),
    ]
    dataset, sampler = mixed_training_set(
        parts, seqlen=90, batch_size=10, ratio_2d=0.6, num_batches=2, seed=0, tail=False
    )
    # 2D part first: 180 frames at stride 90 → 2 windows; 3D: 6 (stride 22) + 3 (stride 45).
    assert sampler.num_2d == 2 and sampler.num_3d == 9 and len(dataset) == 11
    loader = torch.utils.data.DataLoader(dataset, batch_sampler=sampler, collate_fn=collate_windows)
    batch = next(iter(loader))
    assert batch["features"].shape == (10, 90, 8)
    assert torch.all(batch["w_3d"][:6] == 0) and torch.all(batch["w_3d"][6:] == 1)
    # The one-copy batch path equals stacking the items one by one.
    indices = next(iter(sampler))
    stacked = collate_windows([dataset[i] for i in indices])
    for key, value in dataset.__getitems__(indices).items():
        assert torch.equal(value, stacked[key]), key
    assert torch.equal(batch["features"], stacked["features"])


def test_batch_gather_pads_short_sequences_like_single_items():
    dataset = WindowBatches([WindowDataset([_sequence(40, True), _sequence(120, False)], 90, 30)])
    batch = dataset.__getitems__([0, 1, 2])
    for row in range(3):
        item = dataset[row]
        for key in item:
            assert torch.equal(batch[key][row], item[key]), key
    assert batch["mask"][0].sum() == 40 and torch.all(batch["features"][0, 40:] == 39)
    assert not batch["valid"][0, 40:].any() and torch.all(batch["w_3d"][1:] == 0)
