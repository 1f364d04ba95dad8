"""The one entry point of meva: ``python src/run.py [stage=...] [+ablation=NAME] [key=value ...]``.

A Hydra app over ``conf/`` (root ``conf/config.yaml``). It only composes the config and hands it
to :func:`meva.pipeline.run`, which runs the stages the experiment needs.
"""

from __future__ import annotations

from meva.third_party_notices import silence_third_party_notices

# Before Lightning is imported: torch 2.13's LeafSpec FutureWarning and Lightning's tips, once.
silence_third_party_notices()

import hydra  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from meva.pipeline import run  # noqa: E402


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    """Run the configured stages; return the optimised metric (for sweepers), if any."""
    # Again in the job itself: a parallel launcher's workers (joblib/loky) run this function
    # without executing this module's top level, so its filters would be missing there.
    silence_third_party_notices()
    return run(cfg)


if __name__ == "__main__":
    main()
