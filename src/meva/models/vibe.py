"""VIBE, the baseline (VIBE:lib/models/vibe.py, as MEVA_REFERENCE §3.3 describes it).

Per window of T frames of features (N, T, D): a unidirectional 2-layer GRU encoder (hidden 1024,
ReLU, linear 1024 → D, residual; :class:`~meva.models.temporal.TemporalEncoder`), then the same
iterative regressor as MEVA (:class:`~meva.models.regressor.IterativeRegressor`) initialised from
the **mean pose**, mean shape and mean camera. There is no VAE. The means are buffers set from the
training data (:meth:`VIBE.set_mean_parameters`): SPIN's mean-parameter file and pretrained SPIN
regressor are not available here, so the regressor trains from scratch.

The optional **motion discriminator** (:class:`MotionDiscriminator`, VIBE's adversarial prior,
off by default: ``model.discriminator.enabled``) scores pose sequences (the 23 body joints'
axis-angle, 69 values per frame, no root) as real mocap or regressed; training uses it as VIBE
does (least-squares GAN losses; :mod:`meva.training.video_module`).

Outputs are those of MEVA (:func:`~meva.models.projection.parameter_outputs`), without
``vme_pose_6d`` and ``motion_z``.
"""

from __future__ import annotations

import torch
from torch import nn

from meva.geometry.body import BodyModel
from meva.geometry.rotations import rotmat_to_rot6d
from meva.models.meva import check_window_features
from meva.models.projection import NUM_POSE_JOINTS, parameter_outputs
from meva.models.regressor import IterativeRegressor
from meva.models.temporal import TemporalEncoder

__all__ = ["VIBE", "MotionDiscriminator", "build_vibe"]

_POSE_DIM = NUM_POSE_JOINTS * 6
_BODY_POSE_AA = (NUM_POSE_JOINTS - 1) * 3  # 69: the 23 non-root joints' axis-angle


class MotionDiscriminator(nn.Module):
    """VIBE's motion discriminator: GRU over pose sequences → attention pooling → one score.

    Input (N, T, 69): per frame the axis-angle of SMPL joints 1–23 (no root). A GRU
    (``hidden_size``, ``num_layers``, unidirectional), then self-attention pooling over time
    (``attention_layers`` of Linear + tanh with dropout, then a linear score per frame, softmax
    over time, weighted sum), then a linear layer to one real/fake score per sequence (N, 1).
    """

    def __init__(
        self,
        input_dim: int = _BODY_POSE_AA,
        hidden_size: int = 1024,
        num_layers: int = 2,
        attention_size: int = 1024,
        attention_layers: int = 3,
        attention_dropout: float = 0.2,
    ) -> None:
        super().__init__()
        if attention_layers < 1:
            raise ValueError(f"attention_layers: expected ≥ 1, got {attention_layers}")
        self.input_dim = input_dim
        self.gru = nn.GRU(input_dim, hidden_size, num_layers)
        layers: list[nn.Module] = []
        width = hidden_size
        for _ in range(attention_layers):
            layers += [nn.Linear(width, attention_size), nn.Tanh(), nn.Dropout(attention_dropout)]
            width = attention_size
        layers.append(nn.Linear(width, 1))
        self.attention = nn.Sequential(*layers)
        self.score = nn.Linear(hidden_size, 1)

    def forward(self, motion: torch.Tensor) -> torch.Tensor:
        """Pose sequences (N, T, 69) → scores (N, 1) (≈ 1 real, ≈ 0 regressed)."""
        if motion.dim() != 3 or motion.shape[-1] != self.input_dim:
            raise ValueError(
                f"motion: expected (N, T, {self.input_dim}) body-pose axis-angle, got "
                f"{tuple(motion.shape)}"
            )
        hidden, _ = self.gru(motion.transpose(0, 1))  # (T, N, H)
        weights = torch.softmax(self.attention(hidden), dim=0)  # (T, N, 1) over time
        pooled = (weights * hidden).sum(dim=0)
        return self.score(pooled)


class VIBE(nn.Module):
    """Temporal encoder → iterative regressor from the mean pose; see the module docstring.

    Build it with :func:`build_vibe`. ``seqlen`` is the training window (16 in VIBE);
    the model itself accepts any window length.
    """

    def __init__(
        self,
        encoder: TemporalEncoder,
        regressor: IterativeRegressor,
        body: BodyModel,
        seqlen: int,
        discriminator: MotionDiscriminator | None = None,
    ) -> None:
        super().__init__()
        if encoder.pooling != "none" or regressor.feature_dim != encoder.output_dim:
            raise ValueError(
                f"the regressor reads the encoder's per-frame output ({encoder.output_dim}-d, "
                f"pooling none); got regressor input {regressor.feature_dim}, pooling "
                f"{encoder.pooling!r}"
            )
        if not regressor.refine_pose:
            raise ValueError("VIBE regresses its pose: the regressor needs refine_pose=True")
        if not isinstance(seqlen, int) or seqlen < 1:
            raise ValueError(f"model.seqlen: expected a positive integer, got {seqlen!r}")
        self.encoder = encoder
        self.regressor = regressor
        self.body = body
        self.seqlen = seqlen
        self.discriminator = discriminator
        self.feature_dim = encoder.input_dim
        identity = torch.eye(3).expand(NUM_POSE_JOINTS, 3, 3)
        self.register_buffer("mean_pose", rotmat_to_rot6d(identity).reshape(_POSE_DIM).clone())
        self.register_buffer("mean_shape", torch.zeros(body.num_betas))
        self.register_buffer("mean_cam", torch.tensor([0.9, 0.0, 0.0]))

    def set_mean_parameters(
        self, shape: torch.Tensor, cam: torch.Tensor, pose_6d: torch.Tensor
    ) -> None:
        """Set the regressor's initial pose (144,) 6D, shape (10,) and camera (3,)."""
        values = {
            "pose_6d": (torch.as_tensor(pose_6d, dtype=self.mean_pose.dtype), self.mean_pose),
            "shape": (torch.as_tensor(shape, dtype=self.mean_shape.dtype), self.mean_shape),
            "cam": (torch.as_tensor(cam, dtype=self.mean_cam.dtype), self.mean_cam),
        }
        for name, (value, buffer) in values.items():
            if value.shape != buffer.shape or not torch.isfinite(value).all():
                raise ValueError(
                    f"set_mean_parameters: {name} must be finite with shape "
                    f"{tuple(buffer.shape)}, got {tuple(value.shape)}"
                )
        if values["cam"][0][0] <= 0:
            raise ValueError(f"set_mean_parameters: the camera scale must be > 0, got {cam}")
        for value, buffer in values.values():
            buffer.copy_(value)

    def forward(
        self,
        features: torch.Tensor,
        with_smpl24: bool = True,
        with_vertices: bool = False,
        with_pose_aa: bool = True,
    ) -> dict[str, torch.Tensor]:
        """Windows of features (N, T, D) → per-frame outputs (N, T, ·)."""
        check_window_features(features, self.feature_dim, None)
        N, T, _ = features.shape
        encoded = self.encoder(features)
        refined = self.regressor(
            encoded.reshape(N * T, -1), self.mean_pose, self.mean_shape, self.mean_cam
        )
        return parameter_outputs(
            self.body,
            refined.pose.reshape(N, T, _POSE_DIM),
            refined.shape.reshape(N, T, -1),
            refined.cam.reshape(N, T, 3),
            with_smpl24=with_smpl24,
            with_vertices=with_vertices,
            with_pose_aa=with_pose_aa,
        )


def build_vibe(
    feature_dim: int,
    body: BodyModel,
    seqlen: int,
    encoder: dict,
    regressor: dict,
    discriminator: dict | None = None,
) -> VIBE:
    """VIBE from the ``model`` config's blocks: ``encoder`` (TemporalEncoder arguments),
    ``regressor`` (IterativeRegressor's) and ``discriminator`` (``enabled`` plus
    MotionDiscriminator's arguments, or None). Unknown keys raise a TypeError naming them."""
    temporal = TemporalEncoder(input_dim=feature_dim, output_dim=feature_dim, **encoder)
    mrr = IterativeRegressor(feature_dim=temporal.output_dim, pose_dim=_POSE_DIM, **regressor)
    disc = None
    if discriminator is not None:
        options = dict(discriminator)
        if options.pop("enabled", False):
            disc = MotionDiscriminator(**options)
    return VIBE(encoder=temporal, regressor=mrr, body=body, seqlen=seqlen, discriminator=disc)
