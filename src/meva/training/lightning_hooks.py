"""Lightning hooks both training modules (the VAE's and the video model's) answer the same way.

- Checkpoints carry torch's RNG state, so a resumed run draws what the uninterrupted one would
  (the VAE's z samples and crops, the video model's dropout draw from torch's global generator).
- Gradient clipping is part of each recipe (``grad_clip_norm`` in the stage's config), not a
  Trainer flag: Lightning's hook calls the module's :meth:`TrainingHooks.clip_recipe_gradients`.

Mix :class:`TrainingHooks` in before ``lightning.LightningModule``.
"""

from __future__ import annotations

from typing import Any

import torch

__all__ = ["RNG_STATE_KEY", "TrainingHooks"]

RNG_STATE_KEY = "torch_rng_state"


class TrainingHooks:
    """Checkpoint and gradient-clipping hooks shared by meva's LightningModules."""

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        """Store torch's RNG state under :data:`RNG_STATE_KEY`."""
        checkpoint[RNG_STATE_KEY] = torch.get_rng_state()

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        """Restore torch's RNG state when the checkpoint has one (older ones may not)."""
        state = checkpoint.get(RNG_STATE_KEY)
        if state is not None:
            torch.set_rng_state(state)

    def configure_gradient_clipping(
        self,
        optimizer: torch.optim.Optimizer,
        gradient_clip_val: float | None = None,
        gradient_clip_algorithm: str | None = None,
    ) -> None:
        """Lightning's clipping hook: the recipe's :meth:`clip_recipe_gradients`; the Trainer's
        ``gradient_clip_*`` flags are not used."""
        self.clip_recipe_gradients()

    def clip_recipe_gradients(self) -> None:
        """Clip (and log) the gradients as the module's recipe says."""
        raise NotImplementedError(f"{type(self).__name__} must define clip_recipe_gradients")
