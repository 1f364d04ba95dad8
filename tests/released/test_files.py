"""Reading released files: the containers (zip and legacy torch.save, the VAE's plain pickle),
what is refused (a pickle that would run code, a layout of no released kind, a missing or
unexpected tensor, a VAE that is not the checkpoint's own), never executing anything."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import pytest
import torch

from meva.geometry.body import BodyModel
from meva.released.files import read_released
from meva.released.weights import build_released
from meva.safe_pickle import UnsafePickleError


class _RunsCode:
    """A pickle payload that would create a file when unpickled."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_pickle_that_would_run_code_is_refused_before_anything_runs(tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    crafted = tmp_path / "model_1000.p"
    with crafted.open("wb") as f:
        pickle.dump({"model_dict": {"e_rnn.rnn_f.weight_ih": _RunsCode(marker)}}, f)
    with pytest.raises(UnsafePickleError, match=r"model_1000\.p.*forbidden global '(posix|os)"):
        read_released(crafted)
    assert not marker.exists()


def test_a_torch_checkpoint_with_an_object_that_is_not_plain_data_is_refused(
    tmp_path: Path,
) -> None:
    marker = tmp_path / "ran"
    crafted = tmp_path / "meva.pth.tar"
    torch.save({"gen_state_dict": {}, "hook": _RunsCode(marker)}, crafted)
    with pytest.raises(UnsafePickleError, match=r"meva\.pth\.tar.*weights_only=True"):
        read_released(crafted)
    assert not marker.exists()


def test_the_vae_pickle_and_both_torch_formats_read_the_same_tensors(files, tmp_path) -> None:
    vae = read_released(files["vae"])
    meva = read_released(files["meva"])
    for key, value in vae.state.items():
        assert torch.equal(value, meva.state[f"vae_model.{key}"]), key
    legacy = tmp_path / "legacy.pth.tar"
    payload = torch.load(files["vibe"], weights_only=True)
    torch.save(payload, legacy, _use_new_zipfile_serialization=False)
    old, new = read_released(legacy), read_released(files["vibe"])
    assert old.kind == new.kind == "VIBE" and old.sha256 != new.sha256
    assert old.state.keys() == new.state.keys()
    assert all(torch.equal(old.state[k], new.state[k]) for k in new.state)


def test_a_layout_of_no_released_kind_names_the_keys_expected_and_found(tmp_path: Path) -> None:
    path = tmp_path / "resnet.pth.tar"
    torch.save({"gen_state_dict": {"backbone.conv1.weight": torch.zeros(2, 3)}}, path)
    with pytest.raises(ValueError, match=r"expected the keys of one of \[MEVA: feat_encoder"
                       r".*found 1 keys under \['backbone\.'\]"):  # fmt: skip
        read_released(path)
    other = tmp_path / "lightning.ckpt"
    torch.save({"state_dict": {"vae.x": torch.zeros(1)}, "epoch": 1}, other)
    with pytest.raises(
        ValueError, match=r"under 'gen_state_dict'.*found \['epoch', 'state_dict'\]"
    ):
        read_released(other)


def _resaved(files, tmp_path: Path, kind: str, change) -> Path:
    payload = torch.load(files[kind], weights_only=True)
    change(payload["gen_state_dict"])
    path = tmp_path / f"changed_{kind}.pth.tar"
    torch.save(payload, path)
    return path


def test_a_missing_or_unexpected_tensor_is_named(files, tmp_path: Path) -> None:
    body = BodyModel.builtin()
    missing = _resaved(files, tmp_path, "vibe", lambda s: s.pop("regressor.fc2.weight"))
    with pytest.raises(ValueError, match=r"regressor\.fc2\.weight"):
        build_released(read_released(missing), body)
    extra = _resaved(files, tmp_path, "vibe", lambda s: s.update(extra_head=torch.zeros(3)))
    with pytest.raises(ValueError, match=r"keys no released VIBE has: \['extra_head'\]"):
        build_released(read_released(extra), body)
    wrong = _resaved(
        files, tmp_path, "vibe", lambda s: s.update({"regressor.deccam.weight": torch.zeros(3, 8)})
    )
    with pytest.raises(ValueError, match=r"regressor\.deccam\.weight has shape \(3, 8\)"):
        build_released(read_released(wrong), body)


def test_a_vae_beside_a_meva_checkpoint_must_be_its_own(files, tmp_path: Path) -> None:
    body, meva = BodyModel.builtin(), read_released(files["meva"])
    built = build_released(meva, body, vae=read_released(files["vae"]))  # its own: accepted
    assert built.kind == "MEVA"
    other = tmp_path / "other_vae.p"
    state = {k: v.clone() for k, v in read_released(files["vae"]).state.items()}
    state["d_out.bias"] += 1e-3
    with other.open("wb") as f:
        pickle.dump({"model_dict": state}, f)
    with pytest.raises(ValueError, match=r"is not the VAE of.*1 tensors differ.*d_out\.bias"):
        build_released(meva, body, vae=read_released(other))
    with pytest.raises(ValueError, match=r"expected a VAErec/VAErecV2 file, got a VIBE"):
        build_released(meva, body, vae=read_released(files["vibe"]))
