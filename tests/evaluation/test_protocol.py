"""Protocol validation, its card, the Hydra eval group, and frame-weighted evaluation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from meva.evaluation import metrics
from meva.evaluation.protocol import EvalSequence, Protocol, evaluate

CONF = Path(__file__).resolve().parents[2] / "conf"


def _pair(rng: np.random.Generator, frames: int, error_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Common-14 gt and a prediction whose non-hip joints are ``error_m`` off (MPJPE known)."""
    gt = rng.normal(scale=0.3, size=(frames, 14, 3))
    direction = rng.normal(size=(frames, 14, 3))
    direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
    direction[:, 2:4] = 0.0  # hips unchanged: the pelvis stays put
    return gt + error_m * direction, gt


def test_card_names_every_choice() -> None:
    card = Protocol().card()
    for text in ("common14", "pelvis=mid(2,3)", "pred→gt", "W=90", "O=10", "seam=cut",
                 "valid mask=on", "30 fps", "mm/frame^2", "post-filter=none"):  # fmt: skip
        assert text in card
    card = Protocol(seam="none", overlap=0, post_filter="causal_slerp",
                    post_filter_params={"ratio": 0.5}).card()  # fmt: skip
    assert "non-overlapping" in card and "causal_slerp(ratio=0.5)" in card


def test_invalid_protocols_are_rejected() -> None:
    with pytest.raises(ValueError, match="joint_set"):
        Protocol(joint_set="coco")
    with pytest.raises(ValueError, match="common14"):
        Protocol(joint_set="smpl24")  # hips_midpoint is a common-14 definition
    assert Protocol(joint_set="smpl24", pelvis=0).num_joints == 24
    with pytest.raises(ValueError, match="even overlap"):
        Protocol(overlap=5)
    with pytest.raises(ValueError, match="accel_units"):
        Protocol(accel_units="mm/s2")
    with pytest.raises(ValueError, match="post_filter"):
        Protocol(post_filter="slerp")
    with pytest.raises(TypeError, match="unknown parameter"):
        Protocol(post_filter="average", post_filter_params={"ratio": 0.5})
    with pytest.raises(ValueError, match="unknown key"):
        Protocol.from_mapping({"windows": 90})


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ([], {"seam": "cut", "stride": 8, "overlap": 22, "post_filter": "none"}),
        (["eval=overlap10"], {"seam": "cut", "stride": None, "overlap": 10, "window": 30}),
        (["experiment=paper"], {"window": 90}),
        (["eval=paper"], {"seam": "cut", "overlap": 10, "scheme": "meva", "stride": None}),
        (["eval=paper", "+ablation=vibe"], {"seam": "complete", "overlap": 0, "window": 16}),
        (["eval=nonoverlapping"], {"seam": "none", "overlap": 0, "stride": None}),
        (["eval=default", "experiment=paper"], {"seam": "cut", "stride": 8, "overlap": 82}),
        (["eval=default", "+ablation=vibe"], {"seam": "cut", "stride": 8, "overlap": 8}),
        (["eval=blend"], {"seam": "blend", "overlap": 10, "stride": None}),
        (["+ablation=slerp_filter"], {"post_filter": "average"}),
        (["+ablation=window_16"], {"window": 16}),
    ],
)
def test_hydra_eval_group_builds_a_protocol(overrides, expected) -> None:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    protocol = Protocol.from_mapping(OmegaConf.to_container(cfg.eval, resolve=True))
    for key, value in expected.items():
        assert getattr(protocol, key) == value


def test_aggregation_is_frame_weighted() -> None:
    rng = np.random.default_rng(0)
    a = EvalSequence("a", *_pair(rng, 10, 0.010))
    b = EvalSequence("b", *_pair(rng, 30, 0.030))
    result = evaluate([a, b], Protocol())
    expected = 12 / 14 * (10 * 10.0 + 30 * 30.0) / 40  # 12 of 14 joints off; frame-weighted
    assert result.metrics["mpjpe"] == pytest.approx(expected)
    assert result.per_sequence["a"]["mpjpe"] == pytest.approx(12 / 14 * 10.0)
    accel = [metrics.accel_error_per_frame(s.pred_joints, s.gt_joints) for s in (a, b)]
    assert result.metrics["accel_error"] == pytest.approx(np.concatenate(accel).mean())
    assert result.n_frames == 40 and result.n_sequences == 2 and result.n_accel_terms == 8 + 28
    assert result.card.endswith("40 frames, 2 sequences")
    assert result.per_frame["a"]["mpjpe"].shape == (10,)
    assert result.per_frame["a"]["accel_error"].shape == (8,)
    assert result.per_frame["a"]["vel_error"].shape == (9,)
    assert set(result.metrics) == {"mpjpe", "pa_mpjpe", "pck150", "auc", "accel", "accel_error",
                                   "vel_error"}  # fmt: skip
    assert result.to_dict()["n_frames"] == 40


def test_invalid_frames_are_excluded_and_gaps_are_not_bridged() -> None:
    rng = np.random.default_rng(1)
    pred, gt = _pair(rng, 20, 0.02)
    pred[10:] += rng.normal(scale=0.05, size=(1, 14, 3))  # a jump across the gap
    valid = np.ones(20, dtype=bool)
    valid[8:10] = False
    pred_nan = pred.copy()
    pred_nan[8:10] = np.nan  # invalid frames may hold anything
    masked = evaluate([EvalSequence("s", pred_nan, gt, valid=valid)], Protocol())
    parts = evaluate(
        [EvalSequence("s0", pred[:8], gt[:8]), EvalSequence("s1", pred[10:], gt[10:])], Protocol()
    )
    for key, value in parts.metrics.items():
        assert masked.metrics[key] == pytest.approx(value, rel=1e-12), key
    assert masked.n_frames == 18 and masked.n_accel_terms == 6 + 8
    glued = np.concatenate([pred[:8], pred[10:]]), np.concatenate([gt[:8], gt[10:]])
    concatenated = evaluate([EvalSequence("c", *glued)], Protocol())
    assert abs(concatenated.metrics["accel_error"] - masked.metrics["accel_error"]) > 1.0
    # Without the mask, the NaN frames are evaluated and rejected with the sequence's name.
    with pytest.raises(ValueError, match=r"'s'.*NaN"):
        evaluate([EvalSequence("s", pred_nan, gt, valid=valid)], Protocol(use_valid_mask=False))


def test_per_second_units_scale_by_fps() -> None:
    rng = np.random.default_rng(2)
    seq = EvalSequence("s", *_pair(rng, 12, 0.01))
    per_frame = evaluate([seq], Protocol())
    per_second = evaluate([seq], Protocol(accel_units="mm/s^2", fps=25.0))
    assert per_second.metrics["accel_error"] == pytest.approx(
        625 * per_frame.metrics["accel_error"]
    )
    assert per_second.metrics["vel_error"] == pytest.approx(25 * per_frame.metrics["vel_error"])
    assert per_second.metrics["mpjpe"] == pytest.approx(per_frame.metrics["mpjpe"])
    assert "mm/s^2" in per_second.card and "25 fps" in per_second.card


def test_pve_when_vertices_are_given() -> None:
    rng = np.random.default_rng(3)
    pred, gt = _pair(rng, 5, 0.01)
    verts = rng.normal(size=(5, 30, 3))
    seq = EvalSequence("v", pred, gt, pred_verts=verts + np.array([0.0, 0.0, 0.02]), gt_verts=verts)
    assert evaluate([seq], Protocol()).metrics["pve"] == pytest.approx(20.0)
    with pytest.raises(ValueError, match="not for"):
        evaluate([seq, EvalSequence("w", pred, gt)], Protocol())


def test_bad_sequences_are_rejected_with_their_names() -> None:
    rng = np.random.default_rng(4)
    pred, gt = _pair(rng, 5, 0.01)
    with pytest.raises(ValueError, match=r"'x'.*J=14"):
        evaluate([EvalSequence("x", pred, gt)], Protocol(joint_set="smpl24", pelvis=0))
    with pytest.raises(ValueError, match="duplicate"):
        evaluate([EvalSequence("x", pred, gt), EvalSequence("x", pred, gt)], Protocol())
    with pytest.raises(ValueError, match=r"'y'.*valid"):
        EvalSequence("y", pred, gt, valid=np.ones(4, dtype=bool))
    with pytest.raises(ValueError, match="'z'"):
        EvalSequence("z", pred, gt[:4])
    with pytest.raises(ValueError, match="empty"):
        evaluate([], Protocol())


def test_seam_fraction_for_known_lengths() -> None:
    """Cut seams, O = 10, 300-frame sequences: a seam touches the 2 acceleration terms whose
    frames come from two windows, so about 2/(W − O) of the 298 terms cross one."""
    cut = {w: Protocol(window=w, overlap=10, seam="cut").seam_fraction([300]) for w in (16, 30, 90)}
    assert cut[16] == pytest.approx(96 / 298)  # 48 seams (every 6 frames from frame 11)
    assert cut[30] == pytest.approx(28 / 298)  # 14 seams: 25, 45, …, 265 and the tail's 285
    assert cut[90] == pytest.approx(6 / 298)  # 3 seams: 85, 165, 245
    assert [round(100 * cut[w]) for w in (16, 30, 90)] == [32, 9, 2]
    # A blended overlap counts every term touching a cross-faded frame: b + 2 for b blended
    # frames; starts 0, 80, 160, 210 give overlaps of 10, 10 and 40 frames (the end-aligned one).
    blend = Protocol(window=90, overlap=10, seam="blend").seam_fraction([300])
    assert blend == pytest.approx((12 + 12 + 42) / 298)
    # One window covers everything: no seam; sequences under 3 frames have no term.
    assert Protocol(window=90, overlap=10).seam_fraction([90, 2]) == 0.0
    assert np.isnan(Protocol(window=90, overlap=10).seam_fraction([2]))


def test_fair_stride_puts_seams_at_one_density_for_every_window() -> None:
    fair = {w: Protocol(window=w, overlap=None, stride=8) for w in (16, 30, 90)}
    assert [p.overlap for p in fair.values()] == [8, 22, 82]
    long = {w: p.seam_fraction([3000]) for w, p in fair.items()}
    for value in long.values():  # 2 terms every 8 frames, less the first and last pieces
        assert 0.235 < value < 0.25
    short = {w: p.seam_fraction([300]) for w, p in fair.items()}
    assert short[16] == pytest.approx(72 / 298) and short[90] == pytest.approx(54 / 298)
    assert "windows W=90 stride 8 (O=82) seam=cut" in fair[90].card()
    with pytest.raises(ValueError, match=r"stride=8 sets the overlap to window − stride"):
        Protocol(window=90, overlap=10, stride=8)
    with pytest.raises(ValueError, match=r"stride: expected 1 ≤ stride ≤ window=16, got 20"):
        Protocol(window=16, overlap=None, stride=20)


def test_paper_scheme_keeps_each_originals_windows_and_says_so() -> None:
    vibe = Protocol(window=16, overlap=None, seam=None, scheme="vibe")
    assert (vibe.overlap, vibe.seam) == (0, "complete")
    assert "VIBE's own scheme: windows W=16 non-overlapping, complete windows only" in vibe.card()
    assert vibe.scored_frames(300) == 288 and vibe.scored_frames(15) == 0
    assert vibe.plan(40).covered().tolist() == [True] * 32 + [False] * 8
    assert vibe.seam_fraction([300]) == pytest.approx(34 / 286)  # 17 seams on 288 frames
    meva = Protocol(window=90, overlap=None, seam=None, scheme="meva")
    assert (meva.overlap, meva.seam) == (10, "cut")
    assert "MEVA's own scheme: windows W=90 O=10 seam=cut" in meva.card()
    with pytest.raises(
        ValueError, match=r"scheme='vibe' fixes the overlap and seam .*\['overlap'\]"
    ):
        Protocol(window=16, overlap=10, seam=None, scheme="vibe")
    with pytest.raises(
        ValueError, match=r"scheme: expected 'explicit' or one of \['meva', 'vibe'\]"
    ):
        Protocol(window=16, overlap=None, seam=None, scheme="tcmr")


def test_evaluation_result_and_card_report_the_seam_fraction() -> None:
    rng = np.random.default_rng(0)
    gt = rng.normal(size=(300, 14, 3))
    seq = EvalSequence("a", gt + 0.01 * rng.normal(size=gt.shape), gt)
    result = evaluate([seq], Protocol(window=16, overlap=10, seam="cut"))
    assert result.n_accel_terms == 298 and result.n_seam_terms == 96
    assert result.seam_fraction == pytest.approx(96 / 298)
    assert "| 32.2 % of accel terms across a window seam | 300 frames, 1 sequences" in result.card
    assert result.to_dict()["seam_fraction"] == pytest.approx(96 / 298)
    # Terms dropped by the valid mask are not counted: frames 0–20 invalid drop 21 + 2 terms.
    valid = np.ones(300, dtype=bool)
    valid[:21] = False
    masked = evaluate([EvalSequence("a", seq.pred_joints, gt, valid=valid)],
                      Protocol(window=16, overlap=10, seam="cut"))  # fmt: skip
    assert masked.n_accel_terms == 298 - 21
    assert masked.n_seam_terms == 96 - 4  # the seams at 11 and 17 (2 terms each) fall inside
