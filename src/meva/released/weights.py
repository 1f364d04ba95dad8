"""The project's own MEVA, VIBE and motion VAE, built at a released file's sizes with its weights.

:func:`build_released` reads every size from the state dict's keys and shapes
(:func:`vae_arguments`, :func:`encoder_arguments`, :func:`regressor_arguments`): GRU widths,
layers and directions, the linear layers, MLP widths, the latent size, the regressor's width.
What the weights cannot say comes from the originals' code, stated here once:

- the window (the VAE's ``t_total`` and MEVA's ``seqlen``: 90; VIBE's ``SEQLEN``: 16), overridable
  (``released.window``);
- the activations (MEVA's encoders tanh, VIBE's ReLU), the residual connection (``use_residual``
  is on in every released config and applies where the encoder's output has the input's size),
  the regressor's 3 iterations, dropout 0.5 and no activation between fc1 and fc2.

Every tensor is mapped by name (:func:`vae_key`, :data:`_VIDEO_KEYS`) into the project's layout
(the GRUs keep torch's gate order, so no tensor is reshaped) and checked against the project
model's shape; a file key left over, or a network weight of the project model the file does not
fill, is an error naming the keys. Two layouts differ and are converted exactly:

- VIBE's regressor works in SPIN's 6D layout ``[R00, R01, R10, R11, R20, R21]``; the project's
  (and MEVA's) is ``[R00, R10, R20, R01, R11, R21]`` (:mod:`meva.geometry.rotations`). The pose
  head's rows, fc1's pose columns and the initial pose are permuted per joint, so the permuted
  network computes the same rotations.
- The regressor's buffers ``init_shape`` and ``init_cam`` become the model's ``mean_shape`` and
  ``mean_cam`` (VIBE's ``init_pose`` its ``mean_pose``). MEVA starts its regressor from the VME
  motion, so its ``regressor.init_pose`` is unused, as is ``vae_init_mlp`` beside a VAErecV2
  (the original builds it always and uses it only with VAErec).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch

from meva.geometry.body import BodyModel
from meva.geometry.rotations import rot6d_spin_to_canonical
from meva.models.meva import MEVA
from meva.models.vae import MotionVAE
from meva.models.vibe import VIBE
from meva.released.files import ReleasedState

__all__ = [
    "ORIGINAL_WINDOWS",
    "ReleasedModel",
    "build_released",
    "encoder_arguments",
    "regressor_arguments",
    "vae_arguments",
    "vae_key",
]

ORIGINAL_WINDOWS: Mapping[str, int] = {"MEVA": 90, "VAErecV2": 90, "VAErec": 90, "VIBE": 16}
# The originals' regressor (SPIN's, MEVA's local copy): not in the weights.
_REGRESSOR_CONSTANTS = {"n_iter": 3, "dropout": 0.5, "activation": "none", "head_gain": 0.01}
_ACTIVATION = {"MEVA": "tanh", "VIBE": "relu"}
# The losses a model.pt carries when no run config gives them (the paper's, §4.1; unused by eval).
_PAPER_LOSS = {"w_2d": 300.0, "w_3d": 300.0, "w_pose": 60.0, "w_shape": 0.06}
_GRU_WEIGHTS = ("weight_ih", "weight_hh", "bias_ih", "bias_hh")


@dataclass(frozen=True)
class ReleasedModel:
    """A released file as a project model: ``model`` (eval mode), and for MEVA/VIBE the resolved
    ``model`` block (``model_cfg``) and ``vae.model`` arguments (``vae_cfg``, None for VIBE) that
    :func:`meva.training.video_model.build_video_model` rebuilds it from, its ``feature_dim``;
    ``unused`` lists the file's keys the original's forward never reads."""

    kind: str
    model: MEVA | VIBE | MotionVAE
    model_cfg: dict[str, Any] | None
    vae_cfg: dict[str, Any] | None
    feature_dim: int | None
    unused: tuple[str, ...]


def _shape(state: Mapping[str, torch.Tensor], key: str, where: str) -> tuple[int, ...]:
    if key not in state:
        raise ValueError(f"{where}: expected the key {key!r}; it is missing")
    return tuple(state[key].shape)


def _count(state: Mapping[str, torch.Tensor], pattern: str) -> int:
    """How many of ``pattern.format(0), pattern.format(1), …`` are consecutive keys of state."""
    n = 0
    while pattern.format(n) in state:
        n += 1
    return n


def _mlp_widths(state: Mapping[str, torch.Tensor], mlp: str) -> list[int]:
    """Output widths of a DLow MLP's consecutive ``{mlp}.affine_layers.{k}`` layers."""
    pattern = f"{mlp}.affine_layers.{{}}.weight"
    return [int(state[pattern.format(k)].shape[0]) for k in range(_count(state, pattern))]


# ----------------------------------------------------------------------------------------------
# Sizes from shapes
# ----------------------------------------------------------------------------------------------
def vae_arguments(
    state: Mapping[str, torch.Tensor], prefix: str, window: int, where: str
) -> dict[str, Any]:
    """:class:`MotionVAE` arguments of a VAErec/VAErecV2 state dict (keys under ``prefix``)."""
    p = prefix
    if f"{p}e_rnn.rnn_b.weight_ih" not in state:
        raise ValueError(
            f"{where}: the VAE encoder is not bidirectional (no {p}e_rnn.rnn_b.*); "
            "the released VAEs' is (e_birnn: true)"
        )
    pose_dim = _shape(state, f"{p}e_rnn.rnn_f.weight_ih", where)[1]
    enc = 2 * _shape(state, f"{p}e_rnn.rnn_f.weight_hh", where)[1]
    e_mlp = _mlp_widths(state, f"{p}e_mlp")
    d_mlp = _mlp_widths(state, f"{p}d_mlp")
    if not e_mlp or e_mlp != d_mlp:
        raise ValueError(
            f"{where}: expected encoder and decoder MLPs of the same widths (nh_mlp); "
            f"got {e_mlp} and {d_mlp}"
        )
    latent = _shape(state, f"{p}e_mu.weight", where)[0]
    decoder_hidden = _shape(state, f"{p}d_rnn.rnn_f.weight_hh", where)[1]
    d_in = _shape(state, f"{p}d_rnn.rnn_f.weight_ih", where)[1]
    if d_in != pose_dim + latent:
        raise ValueError(
            f"{where}: the decoder GRU reads {d_in} values, expected pose + latent = "
            f"{pose_dim} + {latent}"
        )
    predicted = f"{p}init_pose_mlp.affine_layers.0.weight" in state
    init_mlp = _mlp_widths(state, f"{p}init_pose_mlp")
    return {
        "pose_dim": pose_dim,
        "window": int(window),
        "latent_dim": latent,
        "encoder_hidden": enc,
        "decoder_hidden": decoder_hidden,
        "mlp_hidden": e_mlp,
        "init_mlp_hidden": init_mlp if predicted else list(e_mlp),
        "initial_frame": "predicted" if predicted else "given",
        "delta_decoding": False,
        "normalize": False,
        "decoder_initial_hidden": "zeros",
        "decoder_time_periods": [],
    }


def encoder_arguments(
    state: Mapping[str, torch.Tensor], prefix: str, activation: str, where: str
) -> dict[str, Any]:
    """:class:`~meva.models.temporal.TemporalEncoder` arguments (``input_dim`` and
    ``output_dim`` included) of an original ``TemporalEncoder`` under ``prefix``."""
    layers = _count(state, f"{prefix}gru.weight_ih_l{{}}")
    if layers == 0:
        raise ValueError(f"{where}: expected the GRU {prefix}gru.weight_ih_l0; it is missing")
    input_dim = _shape(state, f"{prefix}gru.weight_ih_l0", where)[1]
    hidden = _shape(state, f"{prefix}gru.weight_hh_l0", where)[1]
    bidirectional = f"{prefix}gru.weight_ih_l0_reverse" in state
    linear = f"{prefix}linear.weight" in state
    output = _shape(state, f"{prefix}linear.weight", where)[0] if linear else None
    return {
        "input_dim": input_dim,
        "output_dim": output,
        "hidden_size": hidden,
        "num_layers": layers,
        "bidirectional": bidirectional,
        "activation": activation if linear else "none",
        "linear": linear,
        "residual": output == input_dim,
    }


def regressor_arguments(
    state: Mapping[str, torch.Tensor], prefix: str, where: str
) -> dict[str, Any]:
    """:class:`~meva.models.regressor.IterativeRegressor` arguments (``feature_dim`` included)
    of SPIN's regressor under ``prefix``: the sizes from the shapes, the rest the original's."""
    hidden, fc1_in = _shape(state, f"{prefix}fc1.weight", where)
    pose = _shape(state, f"{prefix}decpose.weight", where)[0]
    shape = _shape(state, f"{prefix}decshape.weight", where)[0]
    cam = _shape(state, f"{prefix}deccam.weight", where)[0]
    return {
        "feature_dim": fc1_in - pose - shape - cam,
        "pose_dim": pose,
        "shape_dim": shape,
        "cam_dim": cam,
        "hidden_dim": hidden,
        **_REGRESSOR_CONSTANTS,
    }


# ----------------------------------------------------------------------------------------------
# Key maps: original name → the project's
# ----------------------------------------------------------------------------------------------
_VAE_RULES = (
    (r"e_rnn\.rnn_f\.(\w+)$", r"encoder_rnn.\1_l0"),
    (r"e_rnn\.rnn_b\.(\w+)$", r"encoder_rnn.\1_l0_reverse"),
    (r"e_mu\.(\w+)$", r"mu_head.\1"),
    (r"e_logvar\.(\w+)$", r"logvar_head.\1"),
    (r"d_rnn\.rnn_f\.(\w+)$", r"decoder_cell.\1"),
    (r"d_out\.(\w+)$", r"decoder_out.\1"),
    (r"init_pose_out\.(\w+)$", r"init_pose_out.\1"),
)
_MLP_RULE = re.compile(r"(e_mlp|d_mlp|init_pose_mlp)\.affine_layers\.(\d+)\.(\w+)$")
_MLP_NAMES = {"e_mlp": "encoder_mlp", "d_mlp": "decoder_mlp", "init_pose_mlp": "init_pose_mlp"}


def vae_key(key: str) -> str | None:
    """The project's :class:`MotionVAE` name of an original VAE key (no prefix), or None.
    An MLP's k-th Linear is the project's Sequential entry 2k (each Linear is followed by its
    activation)."""
    mlp = _MLP_RULE.match(key)
    if mlp:
        return f"{_MLP_NAMES[mlp[1]]}.{2 * int(mlp[2])}.{mlp[3]}"
    for pattern, replacement in _VAE_RULES:
        if re.match(pattern, key):
            return re.sub(pattern, replacement, key)
    return None


# The video models: (original prefix, project prefix); GRU and Linear names are torch's on both.
_REGRESSOR_KEYS = (("regressor.fc", "regressor.fc"), ("regressor.dec", "regressor.dec"))
_VIDEO_KEYS: Mapping[str, tuple[tuple[str, str], ...]] = {
    "MEVA": (("feat_encoder.", "ste."), ("motion_encoder.", "motion_encoder."), *_REGRESSOR_KEYS),
    "VIBE": (("encoder.", "encoder."), *_REGRESSOR_KEYS),
}
_BUFFERS = {"regressor.init_shape": "mean_shape", "regressor.init_cam": "mean_cam"}


def _mapped_vae(state: Mapping[str, torch.Tensor], prefix: str, into: str) -> dict[str, str]:
    """{project key: original key} of every VAE key under ``prefix``."""
    out = {}
    for key in state:
        if key.startswith(prefix):
            name = vae_key(key[len(prefix) :])
            if name is not None:
                out[into + name] = key
    return out


def _spin_pose_rows(pose_dim: int) -> torch.Tensor:
    """Index i of the project's 6D pose vector → the index of the same value in SPIN's layout."""
    # canonical[i] = spin[order[i]]: the conversion applied to the indices themselves.
    order = rot6d_spin_to_canonical(torch.arange(6, dtype=torch.float64)).long()
    return (6 * torch.arange(pose_dim // 6)[:, None] + order).reshape(-1)


def _to_canonical_6d(
    values: dict[str, torch.Tensor], regressor_feature_dim: int, pose_dim: int
) -> None:
    """VIBE's regressor, in place, from SPIN's 6D layout to the project's (module docstring)."""
    rows = _spin_pose_rows(pose_dim)
    values["regressor.decpose.weight"] = values["regressor.decpose.weight"][rows]
    values["regressor.decpose.bias"] = values["regressor.decpose.bias"][rows]
    fc1 = values["regressor.fc1.weight"].clone()
    d = regressor_feature_dim
    fc1[:, d : d + pose_dim] = fc1[:, d : d + pose_dim][:, rows]
    values["regressor.fc1.weight"] = fc1
    values["mean_pose"] = values["mean_pose"].reshape(-1)[rows]


def _load(
    model: torch.nn.Module,
    released: ReleasedState,
    mapping: Mapping[str, str],
    unused: set[str],
    where: str,
) -> dict[str, torch.Tensor]:
    """Check ``mapping`` (project key → file key) against the file and ``model``: every file key
    mapped or ``unused``, every network weight of ``model`` filled, every shape equal. Returns
    the project-named tensors (to be converted, then :func:`_fill`)."""
    leftover = sorted(set(released.state) - set(mapping.values()) - unused)
    if leftover:
        raise ValueError(
            f"{where}: keys no released {released.kind} has: {leftover[:12]}"
            f"{' …' if len(leftover) > 12 else ''}"
        )
    unfilled = sorted({name for name, _ in model.named_parameters()} - set(mapping))
    if unfilled:
        raise ValueError(
            f"{where}: the file lacks weights the {released.kind} network needs "
            f"(project names): {unfilled[:12]}"
        )
    target = model.state_dict()
    for name, key in mapping.items():
        value = released.state[key]
        if name not in target or tuple(target[name].shape) != tuple(value.shape):
            want = tuple(target[name].shape) if name in target else "no such tensor"
            raise ValueError(
                f"{where}: {key} has shape {tuple(value.shape)}; the {released.kind} "
                f"built from the file's sizes expects {want} for {name}"
            )
    return {name: released.state[key] for name, key in mapping.items()}


def _fill(model: torch.nn.Module, values: Mapping[str, torch.Tensor]) -> None:
    """Load ``values`` over ``model``'s own state (its body buffers and the like stay)."""
    model.load_state_dict({**model.state_dict(), **values})


# ----------------------------------------------------------------------------------------------
# Building
# ----------------------------------------------------------------------------------------------
def _video_model_cfg(
    kind: str, state: Mapping[str, torch.Tensor], window: int, base: Mapping[str, Any], where: str
) -> tuple[dict[str, Any], int]:
    """The resolved ``model`` block of a released MEVA/VIBE, and its feature size: the sizes
    from the file, the losses and the training block (eval chunk size) from ``base``."""
    act = _ACTIVATION[kind]
    enc = encoder_arguments(state, "feat_encoder." if kind == "MEVA" else "encoder.", act, where)
    feature_dim = enc.pop("input_dim")
    if enc.pop("output_dim") != feature_dim or not enc["residual"]:
        raise ValueError(
            f"{where}: the temporal encoder must map its {feature_dim}-d features "
            "back to their size (linear + residual), as the released ones do"
        )
    reg = regressor_arguments(state, "regressor.", where)
    reg_feature = reg.pop("feature_dim")
    for key in ("pose_dim", "shape_dim", "cam_dim"):
        if reg.pop(key) != {"pose_dim": 144, "shape_dim": 10, "cam_dim": 3}[key]:
            raise ValueError(
                f"{where}: expected SPIN's regressor (144-d 6D pose, 10 betas, 3-d camera)"
            )
    if reg_feature != feature_dim:
        raise ValueError(
            f"{where}: the regressor reads {reg_feature}-d features, the encoder "
            f"gives {feature_dim}-d"
        )
    cfg = {
        "loss": dict(base.get("loss", _PAPER_LOSS)),
        "training": dict(base.get("training", {"eval_chunk_size": 64})),
    }
    cfg.update({"name": kind.lower(), "seqlen": int(window), "encoder": enc, "regressor": reg})
    if kind == "MEVA":
        motion = encoder_arguments(state, "motion_encoder.", act, where)
        motion.pop("input_dim"), motion.pop("output_dim")
        init_hidden = (
            _shape(state, "vae_init_mlp.0.weight", where)[0]
            if "vae_init_mlp.0.weight" in state
            else 256
        )
        cfg.update(
            {
                "use_ste": True,
                "use_mrr": True,
                "pretrained_vae": True,
                "motion_encoder": {**motion, "pooling": "mean"},
                "init_mlp_hidden": init_hidden,
                "motion_code": "e_motion",
                "latent_init": "none",
            }
        )
    return cfg, feature_dim


def build_released(
    released: ReleasedState,
    body: BodyModel | None,
    base_model_cfg: Mapping[str, Any] | None = None,
    window: int | None = None,
    vae: ReleasedState | None = None,
) -> ReleasedModel:
    """The project model of a released file, its weights loaded, in eval mode.

    Args:
        released: :func:`~meva.released.files.read_released`'s result.
        body: the body model a MEVA/VIBE poses (None for a VAE file).
        base_model_cfg: the run's ``model`` block, for what the weights do not hold (the losses,
            the eval chunk size; None = the paper's losses, chunks of 64 windows); its sizes
            are ignored: the file's are used.
        window: the window, None = the original's (:data:`ORIGINAL_WINDOWS`).
        vae: a released VAE file given beside a MEVA checkpoint: it must hold the same VAE as
            the checkpoint's ``vae_model.*`` (the original trained MEVA on that frozen VAE).
    """
    from meva.training.video_model import build_video_model  # lightning-free, but heavy

    kind = released.kind
    window = ORIGINAL_WINDOWS[kind] if window is None else int(window)
    where = f"released {kind} file {released.path}"
    if kind in ("VAErecV2", "VAErec"):
        args = vae_arguments(released.state, "", window, where)
        model = MotionVAE(**args)
        _fill(model, _load(model, released, _mapped_vae(released.state, "", ""), set(), where))
        return ReleasedModel(kind, model.eval(), None, args, None, ())
    if vae is not None and kind != "MEVA":
        raise ValueError(
            f"released.vae={vae.path}: only a MEVA checkpoint builds on a VAE; "
            f"released.checkpoint is a {kind}"
        )
    if body is None:
        raise ValueError(f"{where}: a video model needs a body model")
    if body.num_betas != 10:
        raise ValueError(
            f"{where}: the released models regress 10 betas; body has {body.num_betas}"
        )
    if vae is not None:
        _check_same_vae(released, vae)
    # The regressor's buffers are stored (1, n), as SPIN's mean parameters; the project's are (n,).
    state = {
        k: v.reshape(-1)
        if k.startswith("regressor.init_") and v.dim() == 2 and v.shape[0] == 1
        else v
        for k, v in released.state.items()
    }
    released = dataclasses.replace(released, state=state)
    model_cfg, feature_dim = _video_model_cfg(kind, state, window, base_model_cfg or {}, where)
    vae_args = vae_arguments(state, "vae_model.", window, where) if kind == "MEVA" else None
    model = build_video_model(
        model_cfg, feature_dim, body, MotionVAE(**vae_args) if vae_args else None
    )
    mapping: dict[str, Any] = {}
    for original, ours in _VIDEO_KEYS[kind]:
        mapping.update({ours + k[len(original) :]: k for k in state if k.startswith(original)})
    mapping.update({ours: key for key, ours in _BUFFERS.items()})
    unused = {"regressor.init_pose"} if kind == "MEVA" else set()
    if kind == "MEVA":
        mapping.update(_mapped_vae(state, "vae_model.", "vae."))
        init_mlp = {
            f"init_mlp.{k[len('vae_init_mlp.') :]}": k
            for k in state
            if k.startswith("vae_init_mlp.")
        }
        if vae_args["initial_frame"] == "given":
            mapping.update(init_mlp)
        else:
            unused |= set(init_mlp.values())
    else:
        mapping["mean_pose"] = "regressor.init_pose"
    values = _load(model, released, mapping, unused, where)
    if kind == "VIBE":
        _to_canonical_6d(values, feature_dim, 144)
    _fill(model, values)
    model.eval()
    return ReleasedModel(kind, model, model_cfg, vae_args, feature_dim, tuple(sorted(unused)))


def _check_same_vae(meva: ReleasedState, vae: ReleasedState) -> None:
    """A VAE file given beside a MEVA checkpoint must be the checkpoint's own VAE."""
    if vae.kind not in ("VAErecV2", "VAErec"):
        raise ValueError(
            f"released.vae={vae.path}: expected a VAErec/VAErecV2 file, got a {vae.kind} checkpoint"
        )
    ours = {k[len("vae_model.") :]: v for k, v in meva.state.items() if k.startswith("vae_model.")}
    if set(ours) != set(vae.state):
        raise ValueError(
            f"released.vae={vae.path} is not the VAE of released.checkpoint="
            f"{meva.path}: their keys differ "
            f"({sorted(set(ours) ^ set(vae.state))[:8]})"
        )
    differ = sorted(
        k for k, v in vae.state.items() if v.shape != ours[k].shape or not torch.equal(v, ours[k])
    )
    if differ:
        raise ValueError(
            f"released.vae={vae.path} is not the VAE of released.checkpoint="
            f"{meva.path}: {len(differ)} tensors differ (first {differ[:4]}); the "
            "checkpoint holds the VAE it was trained on, so released.vae is not "
            "needed with it"
        )
