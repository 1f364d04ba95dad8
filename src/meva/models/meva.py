"""MEVA, the video model (MEVA_REFERENCE §3): STE → E_motion → VME (VAE decoder) → MRR.

Per window of T ≤ W frames of features (N, T, D):

1. **STE** (:class:`~meva.models.temporal.TemporalEncoder`: 2-layer bidirectional GRU, tanh,
   linear, residual) turns the features into spatio-temporal features (N, T, D). With
   ``use_ste=False`` (``+ablation=no_ste``) there is no STE: E_motion and MRR read the raw features.
2. **E_motion** (the same encoder class: 2-layer bidirectional GRU, tanh, linear to the VAE's
   latent size, mean over time) gives one motion code z (N, latent) per window, deterministically.
   With ``motion_code="vae_encoder"`` (not in the paper, issue #20; ``+ablation=vae_encoder_code``)
   there is no E_motion GRU: a per-frame *coarse regressor* (an IterativeRegressor like MRR,
   started from the VAE's mean pose) estimates each frame's pose, and the frozen VAE encoder's μ
   of that window of poses (orthonormalised 6D) is the code — the temporal compression is done by
   the encoder trained on the motion corpus, not learnt again from the video's few windows.
   ``"vae_encoder_tuned"`` starts from that encoder and trains it on with the rest (its μ head and
   GRU; the decoder stays frozen). With ``projection_steps`` > 0 (not in the paper, issue #20;
   ``+ablation=code_projection``) that μ is only the start: :meth:`MEVA.project_code` refines it
   by gradient steps until the decoded window's joints fit the coarse poses' joints — the coarse
   motion projected onto the decoder's manifold, the analysis-by-synthesis counterpart of the
   encoder's one-shot guess.
3. **VME**: the VAE decoder turns z into the coarse motion (N, T, 144) (6D, column layout), the
   first T of its autoregressive steps. VAErecV2 (``initial_frame="predicted"``) predicts its first
   frame from z with its own (frozen) MLP; for VAErec (``"given"``) a small **trainable** MLP
   (latent → ``init_mlp_hidden`` tanh → 144) supplies it, as the original's ``vae_init_mlp``.
   The pretrained VAE is frozen (no gradient to any of its parameters, kept in eval mode);
   ``pretrained_vae=False`` (``+ablation=no_pretrained_vae``) trains its decoder (and VAErecV2's
   first-frame MLP) from scratch with the rest. The VAE's encoder is never used by MEVA, so it is
   frozen in both cases.
4. **MRR** (:class:`~meva.models.regressor.IterativeRegressor`, k = 3 iterations) refines the
   VME pose per frame from [feature, pose, shape, camera], starting from the VME pose and the
   mean shape and camera. With ``use_mrr=False`` (``+ablation=vme_only``) the regressor has no
   pose head: the output pose *is* the VME pose, and shape and camera are still regressed.

Outputs (:func:`~meva.models.projection.parameter_outputs`) per frame: ``cam`` (s, tx, ty),
``pose_6d``, ``rotmat``, ``pose_aa``, ``shape``, ``joints3d`` (common-14), ``joints3d_smpl24``,
``kp2d`` (crop-normalised, §3.8 camera), plus ``vme_pose_6d`` (the coarse VME motion) and
``motion_z``; with ``motion_code="vae_encoder"`` also the coarse regressor's per-frame
``coarse_pose_6d``, ``coarse_shape`` and ``coarse_cam`` (its own loss, ``model.loss.w_coarse``).
The mean shape and camera are buffers set from the training data
(:meth:`MEVA.set_mean_parameters`): SPIN's mean-parameter file is not available here.
"""

from __future__ import annotations

import torch
from torch import nn

from meva.geometry.body import BodyModel
from meva.geometry.joints import COMMON14_PELVIS
from meva.geometry.rotations import rot6d_to_rotmat, rotmat_to_rot6d
from meva.models.projection import NUM_POSE_JOINTS, parameter_outputs
from meva.models.regressor import IterativeRegressor, RegressorOutput
from meva.models.temporal import TemporalEncoder
from meva.models.vae import MotionVAE

__all__ = ["MEVA", "MOTION_CODES", "build_meva", "check_window_features"]

_POSE_DIM = NUM_POSE_JOINTS * 6
_CAM_DIM = 3
# Where the motion code comes from: "e_motion" (the paper: a GRU over the window's features),
# "vae_encoder" (per-frame coarse poses through the frozen VAE encoder; issue #20) or
# "vae_encoder_tuned" (the same, the encoder trained on with the video losses, the decoder frozen).
MOTION_CODES = ("e_motion", "vae_encoder", "vae_encoder_tuned")


def orthonormal_6d(pose_6d: torch.Tensor) -> torch.Tensor:
    """(…, 144) 6D poses → the same rotations as exact (orthonormal) 6D: a regressor's raw 6D
    has columns of any length, which the VAE encoder, trained on exact 6D, reads as another pose."""
    shape = pose_6d.shape
    return rotmat_to_rot6d(rot6d_to_rotmat(pose_6d.reshape(*shape[:-1], -1, 6))).reshape(shape)


def check_window_features(features: object, feature_dim: int, max_frames: int | None) -> None:
    """Raise a clear ValueError unless ``features`` is a finite (N, T, feature_dim) tensor with
    1 ≤ T ≤ ``max_frames`` (``None``: no limit)."""
    if not isinstance(features, torch.Tensor) or features.dim() != 3:
        got = (
            tuple(features.shape) if isinstance(features, torch.Tensor) else type(features).__name__
        )
        raise ValueError(f"features: expected a (N, T, {feature_dim}) tensor of windows, got {got}")
    if features.shape[-1] != feature_dim:
        raise ValueError(
            f"features: the model was built for {feature_dim}-d features, got "
            f"{features.shape[-1]}-d (shape {tuple(features.shape)}); use features of the "
            "dataset the model was trained on (video.feature_dim)"
        )
    if features.shape[1] < 1:
        raise ValueError(f"features: expected at least one frame, got {tuple(features.shape)}")
    if max_frames is not None and features.shape[1] > max_frames:
        raise ValueError(
            f"features: a window of {features.shape[1]} frames is longer than the VAE's window "
            f"W={max_frames} (its decoder produces W frames); use model.seqlen ≤ {max_frames} "
            f"and windows of at most {max_frames} frames, or train a VAE with a longer window "
            f"(python src/run.py stage=vae vae.model.window={features.shape[1]})"
        )


class MEVA(nn.Module):
    """STE → E_motion → VME → MRR over windows of features; see the module docstring.

    Build it with :func:`build_meva` from the ``model`` config. Args: ``ste`` (None without
    STE), ``motion_encoder`` (output size = the VAE's latent size, mean pooling; None with
    ``coarse_regressor``, which makes the code the frozen VAE encoder's μ of its poses), ``vae``,
    ``regressor`` (its ``refine_pose`` is ``use_mrr``), ``body``, ``pretrained_vae`` (freeze the
    VAE), ``init_mlp_hidden`` (VAErec's trainable first-frame MLP; unused for VAErecV2) and
    ``seqlen`` (the training window, ≤ the VAE's W), ``code_affine`` (a fixed per-dimension
    shift and scale on E_motion's code, :meth:`set_code_affine`; off in the paper),
    ``projection_steps`` and ``projection_lr`` (:meth:`project_code`; 0 steps = off, the
    ``vae_encoder`` codes only), ``projection_train_steps`` (the steps while the module is in
    training mode; None = ``projection_steps``, the same in training and evaluation) and
    ``projection_validation_steps`` (the steps while :attr:`validating` is set, i.e. in the
    video stage's checkpoint-selection passes; None = ``projection_steps``).
    """

    def __init__(
        self,
        ste: TemporalEncoder | None,
        motion_encoder: TemporalEncoder | None,
        vae: MotionVAE,
        regressor: IterativeRegressor,
        body: BodyModel,
        seqlen: int,
        pretrained_vae: bool = True,
        init_mlp_hidden: int = 256,
        code_affine: bool = False,
        coarse_regressor: IterativeRegressor | None = None,
        tune_encoder: bool = False,
        projection_steps: int = 0,
        projection_lr: float = 0.1,
        projection_train_steps: int | None = None,
        projection_validation_steps: int | None = None,
    ) -> None:
        super().__init__()
        train_steps = projection_steps if projection_train_steps is None else projection_train_steps
        validation_steps = (projection_steps if projection_validation_steps is None
                            else projection_validation_steps)  # fmt: skip
        for key, value in (("steps", projection_steps), ("train_steps", train_steps),
                           ("validation_steps", validation_steps)):  # fmt: skip
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"model.code_projection.{key}: expected an int ≥ 0, got "
                                 f"{value!r}")  # fmt: skip
        for key, value in (("train_steps", train_steps), ("validation_steps", validation_steps)):
            if value and not projection_steps:
                raise ValueError(f"model.code_projection.{key}={value} needs steps > 0 (the "
                                 "evaluation's steps; 0 turns the projection off)")  # fmt: skip
        if projection_steps and coarse_regressor is None:
            raise ValueError("model.code_projection: only a MEVA whose code is the VAE "
                             "encoder's μ of coarse poses (model.motion_code=vae_encoder or "
                             "vae_encoder_tuned) has poses to project; E_motion has "
                             "none")  # fmt: skip
        if not projection_lr > 0:
            raise ValueError(f"model.code_projection.lr: expected > 0, got {projection_lr!r}")
        if (motion_encoder is None) == (coarse_regressor is None):
            raise ValueError("MEVA takes exactly one of motion_encoder (E_motion, the paper) and "
                             "coarse_regressor (motion_code=vae_encoder)")  # fmt: skip
        reads = (motion_encoder.input_dim if motion_encoder is not None
                 else coarse_regressor.feature_dim)  # fmt: skip
        self.feature_dim = reads if ste is None else ste.input_dim
        step_dim = self.feature_dim if ste is None else ste.output_dim
        if reads != step_dim or regressor.feature_dim != step_dim:
            raise ValueError(
                f"E_motion and MRR read {'raw' if ste is None else 'STE'} features of size "
                f"{step_dim}; got E_motion input {reads}, MRR input "
                f"{regressor.feature_dim}"
            )
        if coarse_regressor is not None and (
            not pretrained_vae or code_affine or coarse_regressor.pose_dim != _POSE_DIM
        ):
            raise ValueError("motion_code=vae_encoder reads the code from the pretrained, frozen "
                             "VAE encoder: it needs pretrained_vae=True, no code_affine "
                             "(latent_init) and a 144-d coarse pose")  # fmt: skip
        if motion_encoder is not None and (
            motion_encoder.pooling != "mean" or motion_encoder.output_dim != vae.latent_dim
        ):
            raise ValueError(
                f"E_motion must pool over time (pooling=mean) to the VAE's latent size "
                f"{vae.latent_dim}; got pooling={motion_encoder.pooling!r}, output "
                f"{motion_encoder.output_dim}"
            )
        if vae.pose_dim != _POSE_DIM or regressor.pose_dim != _POSE_DIM:
            raise ValueError(f"the VAE and MRR must work on {_POSE_DIM}-d 6D poses")
        if not isinstance(seqlen, int) or not 1 <= seqlen <= vae.window:
            raise ValueError(
                f"model.seqlen={seqlen!r} must be between 1 and the VAE's window W={vae.window} "
                f"(the decoder produces W frames); set model.seqlen ≤ {vae.window} or train a "
                f"VAE with vae.model.window ≥ {seqlen}"
            )
        self.ste = ste
        self.motion_encoder = motion_encoder
        self.coarse_regressor = coarse_regressor
        if tune_encoder and coarse_regressor is None:
            raise ValueError("tune_encoder: only a MEVA whose code is the VAE encoder's "
                             "(motion_code=vae_encoder_tuned) trains that encoder")  # fmt: skip
        self.tune_encoder = bool(tune_encoder)
        self.projection_steps = projection_steps
        self.projection_train_steps = train_steps
        self.projection_validation_steps = validation_steps
        # Set by the video stage around its validation passes (checkpoint selection), so the
        # projection can take fewer steps there than in evaluation; not a module mode of torch.
        self.validating = False
        self.projection_lr = float(projection_lr)
        self.vae = vae
        self.regressor = regressor
        self.body = body
        self.seqlen = seqlen
        self.pretrained_vae = bool(pretrained_vae)
        self.use_mrr = regressor.refine_pose
        if vae.initial_frame == "given":
            self.init_mlp = nn.Sequential(
                nn.Linear(vae.latent_dim, init_mlp_hidden), nn.Tanh(),
                nn.Linear(init_mlp_hidden, vae.pose_dim),
            )  # fmt: skip
        else:
            self.init_mlp = None
        self._freeze_vae()
        self.code_affine = bool(code_affine)
        if self.code_affine:  # z = shift + scale ⊙ E_motion(x), set by set_code_affine
            self.register_buffer("code_shift", torch.zeros(vae.latent_dim))
            self.register_buffer("code_scale", torch.ones(vae.latent_dim))
        self.register_buffer("mean_shape", torch.zeros(body.num_betas))
        self.register_buffer("mean_cam", torch.tensor([0.9, 0.0, 0.0]))

    @property
    def use_ste(self) -> bool:
        """Whether the STE exists (False: E_motion and MRR read the raw features)."""
        return self.ste is not None

    def _freeze_vae(self) -> None:
        """The encoder is frozen (E_motion's MEVA does not use it) unless ``tune_encoder``
        (its GRU, MLP and μ head train; log σ² is never used). The rest only with
        ``pretrained_vae``."""
        encoder = (self.vae.encoder_rnn, self.vae.encoder_mlp, self.vae.mu_head,
                   self.vae.logvar_head)  # fmt: skip
        for module in encoder:
            module.requires_grad_(False)
        if self.pretrained_vae:
            self.vae.requires_grad_(False)
            self.vae.eval()
        if self.tune_encoder:  # in eval mode still: the encoder has no dropout or batch norm
            for module in encoder[:3]:
                module.requires_grad_(True)

    def train(self, mode: bool = True) -> MEVA:
        """As ``nn.Module.train``, but a pretrained (frozen) VAE always stays in eval mode."""
        super().train(mode)
        if self.pretrained_vae:
            self.vae.eval()
        return self

    def set_mean_parameters(self, shape: torch.Tensor, cam: torch.Tensor) -> None:
        """Set the regressor's initial shape (10,) and camera (3,) (the training data's means)."""
        shape = torch.as_tensor(shape, dtype=self.mean_shape.dtype)
        cam = torch.as_tensor(cam, dtype=self.mean_cam.dtype)
        if shape.shape != self.mean_shape.shape or cam.shape != (_CAM_DIM,):
            raise ValueError(
                f"set_mean_parameters: expected shape {tuple(self.mean_shape.shape)} and cam (3,), "
                f"got {tuple(shape.shape)} and {tuple(cam.shape)}"
            )
        if not (torch.isfinite(shape).all() and torch.isfinite(cam).all()) or cam[0] <= 0:
            raise ValueError(
                f"set_mean_parameters: values must be finite with scale > 0, got {cam}"
            )
        self.mean_shape.copy_(shape)
        self.mean_cam.copy_(cam)

    @property
    def motion_code_source(self) -> str:
        """``"e_motion"`` (the paper), ``"vae_encoder"`` or ``"vae_encoder_tuned"`` (see the
        module docstring)."""
        if self.coarse_regressor is None:
            return "e_motion"
        return "vae_encoder_tuned" if self.tune_encoder else "vae_encoder"

    def _coarse_start(self) -> torch.Tensor:
        """The coarse regressor's starting pose (144,): the VAE's normalisation mean as exact 6D
        where it has one (``vae.model.normalize``), else the identity (rest) pose."""
        mean = self.vae.pose_mean.reshape(-1, 2, 3)
        if self.vae.normalize and bool((mean.norm(dim=-1) > 1e-3).all()):
            return orthonormal_6d(self.vae.pose_mean)
        eye = torch.eye(3, dtype=mean.dtype, device=mean.device).expand(NUM_POSE_JOINTS, 3, 3)
        return rotmat_to_rot6d(eye).reshape(_POSE_DIM)

    def coarse_poses(self, step_features: torch.Tensor) -> RegressorOutput:
        """The coarse regressor (``vae_encoder`` models only): (N, T, F) → per-frame pose,
        shape and camera rows (N·T, ·), from the VAE's mean pose and the mean shape and camera."""
        if self.coarse_regressor is None:
            raise ValueError("coarse_poses: this MEVA reads its code with E_motion (no coarse "
                             "regressor)")  # fmt: skip
        N, T, _ = step_features.shape
        rows = step_features.reshape(N * T, -1)
        return self.coarse_regressor(rows, self._coarse_start(), self.mean_shape, self.mean_cam)

    def motion_code(
        self, step_features: torch.Tensor, coarse: RegressorOutput | None = None
    ) -> torch.Tensor:
        """(N, T, F) → z (N, latent). E_motion (with ``code_affine``, shift + scale ⊙ E(x)); or,
        for ``vae_encoder`` models, the frozen VAE encoder's μ of the coarse poses (``coarse``,
        computed here when not given)."""
        if self.coarse_regressor is not None:
            N, T, _ = step_features.shape
            coarse = self.coarse_poses(step_features) if coarse is None else coarse
            return self.vae.encode(orthonormal_6d(coarse.pose.reshape(N, T, _POSE_DIM)))[0]
        z = self.motion_encoder(step_features)
        return self.code_shift + self.code_scale * z if self.code_affine else z

    def set_code_affine(self, shift: torch.Tensor, scale: torch.Tensor) -> None:
        """Set the fixed per-dimension shift and scale (latent,) of E_motion's output
        (``code_affine`` models only; scale > 0)."""
        if not self.code_affine:
            raise ValueError("set_code_affine: this MEVA was built without code_affine")
        shift = torch.as_tensor(shift, dtype=self.code_shift.dtype)
        scale = torch.as_tensor(scale, dtype=self.code_scale.dtype)
        if shift.shape != self.code_shift.shape or scale.shape != self.code_scale.shape:
            raise ValueError(f"set_code_affine: expected ({self.vae.latent_dim},) each, got "
                             f"{tuple(shift.shape)} and {tuple(scale.shape)}")  # fmt: skip
        if not (torch.isfinite(shift).all() and torch.isfinite(scale).all() and (scale > 0).all()):
            raise ValueError("set_code_affine: shift must be finite and scale finite and > 0")
        self.code_shift.copy_(shift)
        self.code_scale.copy_(scale)

    def _centred_joints(self, pose_6d: torch.Tensor) -> torch.Tensor:
        """(N, T, 144) 6D → common-14 joints (N, T, 14, 3) of the mean shape, minus the hips'
        midpoint (the frame the 3D loss and the metrics use)."""
        N, T, _ = pose_6d.shape
        joints = self.body.common14(rot6d_to_rotmat(pose_6d.reshape(N, T, NUM_POSE_JOINTS, 6)),
                                    self.mean_shape.expand(N, T, -1))  # fmt: skip
        return joints - joints[..., list(COMMON14_PELVIS), :].mean(dim=-2, keepdim=True)

    def project_code(self, z: torch.Tensor, pose_6d: torch.Tensor) -> torch.Tensor:
        """Codes z (N, latent) refined so the decoder's motion fits ``pose_6d`` (N, T, 144):
        ``projection_steps`` Adam steps (``projection_train_steps`` in training mode,
        ``projection_validation_steps`` while :attr:`validating`; lr ``projection_lr``) from z
        on the mean squared error between the decoded and the given poses' pelvis-centred
        common-14 joints (mean shape). The steps differentiate with respect to the code only
        (never a parameter), in training and under no-grad or inference mode alike. The result
        is straight-through: its value is the refined code, its gradient reaches z unchanged
        (so the coarse regressor still learns through the VME)."""
        if self.training:
            steps = self.projection_train_steps
        else:
            steps = self.projection_validation_steps if self.validating else self.projection_steps
        if steps == 0:
            return z
        frames = pose_6d.shape[1]
        with torch.inference_mode(False), torch.enable_grad():
            target = self._centred_joints(pose_6d.detach().clone()).detach()
            code = z.detach().clone().requires_grad_(True)
            optimizer = torch.optim.Adam([code], lr=self.projection_lr)
            for _ in range(steps):
                fitted = self._centred_joints(self.decode_motion(code, frames))
                loss = (fitted - target).square().mean()
                (code.grad,) = torch.autograd.grad(loss, code)
                optimizer.step()
            refined = code.detach()
        return z + (refined - z.detach())

    def decode_motion(self, z: torch.Tensor, frames: int) -> torch.Tensor:
        """VME: z (N, latent) → the coarse motion (N, frames, 144), 6D."""
        first = self.init_mlp(z) if self.init_mlp is not None else None
        return self.vae.decode(z, steps=frames, first_frame=first)

    def forward(
        self,
        features: torch.Tensor,
        with_smpl24: bool = True,
        with_vertices: bool = False,
        with_pose_aa: bool = True,
    ) -> dict[str, torch.Tensor]:
        """Windows of features (N, T, D), T ≤ W → per-frame outputs (N, T, ·) (module docstring)."""
        check_window_features(features, self.feature_dim, self.vae.window)
        N, T, _ = features.shape
        step = self.ste(features) if self.ste is not None else features
        coarse = self.coarse_poses(step) if self.coarse_regressor is not None else None
        z = self.motion_code(step, coarse)
        if coarse is not None and self.projection_steps:
            z = self.project_code(z, orthonormal_6d(coarse.pose.reshape(N, T, _POSE_DIM)))
        vme = self.decode_motion(z, T)
        refined = self.regressor(
            step.reshape(N * T, -1), vme.reshape(N * T, _POSE_DIM), self.mean_shape, self.mean_cam
        )
        out = parameter_outputs(
            self.body,
            refined.pose.reshape(N, T, _POSE_DIM),
            refined.shape.reshape(N, T, -1),
            refined.cam.reshape(N, T, _CAM_DIM),
            with_smpl24=with_smpl24,
            with_vertices=with_vertices,
            with_pose_aa=with_pose_aa,
        )
        out["vme_pose_6d"] = vme
        out["motion_z"] = z
        if coarse is not None:
            out["coarse_pose_6d"] = coarse.pose.reshape(N, T, _POSE_DIM)
            out["coarse_shape"] = coarse.shape.reshape(N, T, -1)
            out["coarse_cam"] = coarse.cam.reshape(N, T, _CAM_DIM)
        return out


def build_meva(
    feature_dim: int,
    vae: MotionVAE,
    body: BodyModel,
    seqlen: int,
    use_ste: bool,
    use_mrr: bool,
    pretrained_vae: bool,
    encoder: dict,
    motion_encoder: dict,
    regressor: dict,
    init_mlp_hidden: int = 256,
    code_affine: bool = False,
    motion_code: str = "e_motion",
    code_projection: dict | None = None,
) -> MEVA:
    """MEVA from the ``model`` config's blocks: ``encoder`` (the STE's TemporalEncoder
    arguments), ``motion_encoder`` (E_motion's), ``regressor`` (the IterativeRegressor's, also
    the coarse regressor's with ``motion_code="vae_encoder"``, where E_motion is not built); the
    sizes that follow from the data and the VAE (feature size, latent size) are filled in here;
    ``code_projection`` (``{steps, lr, train_steps, validation_steps}``, None = off) is
    :meth:`MEVA.project_code`'s.
    An unknown key in a block raises a TypeError naming it."""
    projection = dict(code_projection or {})
    known = ("lr", "steps", "train_steps", "validation_steps")
    unknown = sorted(set(projection) - set(known))
    if unknown:
        raise TypeError(f"model.code_projection: unexpected key(s) {unknown}; it takes "
                        f"{list(known)}")  # fmt: skip
    if motion_code not in MOTION_CODES:
        raise ValueError(f"model.motion_code: expected one of {MOTION_CODES}, got {motion_code!r}")
    ste = (
        TemporalEncoder(input_dim=feature_dim, output_dim=feature_dim, **encoder)
        if use_ste
        else None
    )
    step_dim = feature_dim if ste is None else ste.output_dim
    e_motion = coarse = None
    if motion_code == "e_motion":
        e_motion = TemporalEncoder(input_dim=step_dim, output_dim=vae.latent_dim,
                                   **motion_encoder)  # fmt: skip
    else:
        coarse = IterativeRegressor(feature_dim=step_dim, pose_dim=_POSE_DIM, **regressor)
    mrr = IterativeRegressor(feature_dim=step_dim, pose_dim=_POSE_DIM, refine_pose=use_mrr,
                             **regressor)  # fmt: skip
    return MEVA(ste=ste, motion_encoder=e_motion, vae=vae, regressor=mrr, body=body,
                seqlen=seqlen, pretrained_vae=pretrained_vae,
                init_mlp_hidden=init_mlp_hidden, code_affine=code_affine,
                coarse_regressor=coarse,
                tune_encoder=motion_code == "vae_encoder_tuned",
                projection_steps=projection.get("steps", 0),
                projection_lr=projection.get("lr", 0.1),
                projection_train_steps=projection.get("train_steps"),
                projection_validation_steps=projection.get("validation_steps"))  # fmt: skip
