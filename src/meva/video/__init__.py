"""Video datasets: the simulated benchmark, VIBE-format databases and 3DPW sequences.

- :mod:`~meva.video.camera`: the simulated camera, projection, crops, weak perspective;
- :mod:`~meva.video.backbone`: the frozen random feature network of the benchmark;
- :mod:`~meva.video.synthetic`: filming motion clips into cached video splits (``video=synthetic``);
- :mod:`~meva.video.vibe_db`: safe reading of VIBE-format joblib databases (``video=vibe_db``);
- :mod:`~meva.video.threedpw`: 3DPW sequence pickles as per-person clips with valid masks;
- :mod:`~meva.video.dataset`: the common :class:`VideoSequence` schema, training windows and
  mixed 2D/3D batches;
- :mod:`~meva.video.sources`: :func:`video_split`, the config-driven entry point (moved here
  from ``meva.video.dataset``, which the sources build on).
"""

from meva.video.dataset import (
    MixedBatchSampler,
    VideoDatasetPart,
    VideoSequence,
    WindowDataset,
    collate_windows,
    mixed_training_loader,
    mixed_training_set,
)
from meva.video.sources import video_split

__all__ = [
    "MixedBatchSampler",
    "VideoDatasetPart",
    "VideoSequence",
    "WindowDataset",
    "collate_windows",
    "mixed_training_loader",
    "mixed_training_set",
    "video_split",
]
