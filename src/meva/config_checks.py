"""Refusals of data / body / protocol combinations that would run but mislead (issue #15).

:func:`check_video_config` is called before any stage plans or reads data (``video_split``,
:func:`meva.pipeline.plan_stages`). It refuses, each time naming the fix:

- a real video source (``video=vibe_db``, ``video=threedpw``) with the built-in body: their
  labels are SMPL's (pose, shape, joints of the SMPL mesh), which the built-in body is not;
- a protocol on H36M-17 joints (``eval.joint_set=h36m17``), or on common-14 joints against a real
  database (whose common-14 ground truth is the community's, regressed with
  ``J_regressor_h36m``), with no ``body.h36m_regressor_path``: the predictions would be SMPL's
  own joints and the ground truth regressed ones.

Light on purpose (no torch, outside :mod:`meva.video`, whose package imports torch): the
pipeline imports it to plan.
"""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

__all__ = ["REAL_VIDEO_SOURCES", "check_video_config"]

# Video sources whose labels come from real recordings fitted with SMPL.
REAL_VIDEO_SOURCES = ("vibe_db", "threedpw")


def _select(cfg: DictConfig, key: str) -> object:
    return OmegaConf.select(cfg, key, default=None)


def check_video_config(cfg: DictConfig) -> None:
    """Raise ValueError for the combinations of the module docstring; return otherwise."""
    video = _select(cfg, "video.name")
    source = _select(cfg, "body.source")
    real = video in REAL_VIDEO_SOURCES
    if real and source == "builtin":
        raise ValueError(
            f"video={video} with body=builtin: real video databases carry SMPL labels (SMPL "
            "pose, shape and the joints of the SMPL mesh), which the built-in body does not "
            "reproduce; use body=smpl (body.model_path: your SMPL_NEUTRAL.pkl)"
        )
    joint_set = _select(cfg, "eval.joint_set")
    if _select(cfg, "body.h36m_regressor_path") is not None:
        return
    if joint_set == "h36m17":
        raise ValueError(
            f"eval.joint_set=h36m17 with body={'smpl' if source == 'file' else source} and no "
            "body.h36m_regressor_path: H36M-17 joints are J_regressor_h36m @ vertices; set "
            "body.h36m_regressor_path to J_regressor_h36m.npy (with body=smpl)"
        )
    if real and joint_set == "common14":
        raise ValueError(
            f"eval.joint_set=common14 on video={video} with body=smpl and no "
            "body.h36m_regressor_path: real-data common-14 joints are the community's "
            "(J_regressor_h36m @ vertices, then H36M-17 → common-14; the VIBE-format ground "
            "truth), and SMPL's own joints would be scored instead; set "
            "body.h36m_regressor_path to J_regressor_h36m.npy"
        )
