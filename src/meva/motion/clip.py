"""The common motion clip: SMPL-24 axis-angle poses with root translation, at a known frame rate.

World frame (the canonical upright mocap frame): +Y up, the ground at y = 0, metres. The SMPL
rest pose faces +Z with +X towards the body's left. ``trans`` is SMPL's ``transl``: it is added
to every joint and vertex after forward kinematics, so the pelvis sits at ``J_rest[0] + trans``
when the root rotation is the identity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NUM_JOINTS = 24
CANONICAL_FPS = 30.0


@dataclass(frozen=True)
class MotionClip:
    """One motion: ``poses`` (T, 24, 3) axis-angle, ``trans`` (T, 3) metres, at ``fps``.

    Loaders return clips at 30 fps (:data:`CANONICAL_FPS`); augmentations may change ``fps``.
    ``source`` names the corpus (``synthetic``, ``cmu``, ``amass``, …), ``subject`` the performer
    (the unit of train/val/test splits), ``name`` the clip. ``betas`` (10,) is the performer's
    shape when the source has one.
    """

    poses: np.ndarray
    trans: np.ndarray
    fps: float
    source: str
    subject: str
    name: str
    betas: np.ndarray | None = field(default=None)

    def __post_init__(self) -> None:
        poses = np.asarray(self.poses)
        trans = np.asarray(self.trans)
        where = f"clip {self.source}/{self.name}"
        if poses.ndim != 3 or poses.shape[1:] != (NUM_JOINTS, 3):
            raise ValueError(f"{where}: poses must have shape (T, 24, 3), got {poses.shape}")
        if trans.shape != (poses.shape[0], 3):
            raise ValueError(
                f"{where}: trans must have shape ({poses.shape[0]}, 3), got {trans.shape}"
            )
        if poses.shape[0] == 0:
            raise ValueError(f"{where}: the clip has no frames")
        if not (np.isfinite(poses).all() and np.isfinite(trans).all()):
            raise ValueError(f"{where}: poses or trans contain NaN or infinite values")
        if not self.fps > 0:
            raise ValueError(f"{where}: fps must be positive, got {self.fps}")
        if self.betas is not None and np.asarray(self.betas).shape != (10,):
            raise ValueError(f"{where}: betas must have shape (10,), got {np.shape(self.betas)}")
        object.__setattr__(self, "poses", poses.astype(np.float32, copy=False))
        object.__setattr__(self, "trans", trans.astype(np.float32, copy=False))

    @property
    def num_frames(self) -> int:
        """Number of frames T."""
        return int(self.poses.shape[0])

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.num_frames / self.fps
