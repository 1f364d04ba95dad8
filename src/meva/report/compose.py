"""Compose each row's config as ``src/run.py`` would, and plan its stages to find its keys.

A row of a table runs as ``python src/run.py experiment=<E> stage=<vae|all> <report overrides>
<row overrides> seed=<S>`` from the project root. :class:`RowComposer` composes exactly that
with Hydra's compose API over ``conf/`` and hands it to :func:`meva.pipeline.plan_stages`, so
the keys it finds are the keys that command writes. Outside a Hydra run there is no
``hydra:runtime``, so the composer pins ``paths.root_dir`` to the project root (unless the
report's own overrides or ``MEVA_ROOT`` set it): the run store is then the one the command uses.

An override that does not compose (``+ablation=nope``, a misspelled key) becomes a
:class:`RowIssue` whose message names the spec file, the row and the override, found by
composing the row's overrides one at a time; nothing raises out of :meth:`RowComposer.plan`.
"""

from __future__ import annotations

import copy
import logging
import os
import shlex
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from meva.motion.corpus import corpus_label
from meva.pipeline import StagePlan, plan_stages
from meva.plain_config import plain

__all__ = ["RowComposer", "RowIssue", "RunPlan", "run_command", "stage_target"]

log = logging.getLogger(__name__)

RUN_SCRIPT = "src/run.py"
# What each table stage asks src/run.py for: `vae` stops after the VAE, `all` runs to eval.
_TARGETS = {"vae": "vae", "eval": "all"}
_COMPOSE_ERRORS = (HydraException, OmegaConfBaseException, ValueError, KeyError, TypeError)


def stage_target(stage: str) -> str:
    """The ``stage=`` value of ``src/run.py`` that produces a table stage's artifact."""
    if stage not in _TARGETS:
        raise ValueError(f"stage: expected one of {sorted(_TARGETS)}, got {stage!r}")
    return _TARGETS[stage]


def run_command(overrides: Sequence[str], multirun: bool = False) -> str:
    """The shell command (run from the project root) for ``src/run.py`` with ``overrides``."""
    words = ["python", RUN_SCRIPT, *(["-m"] if multirun else []), *overrides]
    return " ".join(shlex.quote(w) for w in words)


@dataclass(frozen=True)
class RunPlan:
    """One (row, seed) of a table: its ``src/run.py`` overrides, composed config and stage keys.

    ``overrides`` is everything but the seed (experiment, stage, the report's and the row's
    overrides); ``stages`` are the planned stages in order, the last one being the table's.
    """

    row_id: str
    seed: int
    stage: str
    overrides: tuple[str, ...]
    stages: tuple[StagePlan, ...]
    runs_dir: Path
    cfg: DictConfig = field(repr=False, compare=False)

    @property
    def key(self) -> str:
        """The key of the artifact whose metrics the table reads."""
        return self.stage_plan.key

    @property
    def stage_plan(self) -> StagePlan:
        """The plan of the table's stage (``vae`` or ``eval``)."""
        return next(p for p in self.stages if p.stage == self.stage)

    @property
    def keys(self) -> dict[str, str]:
        """Every planned stage → key (upstream stages first)."""
        return {p.stage: p.key for p in self.stages}

    @property
    def command(self) -> str:
        """The exact command that produces this run."""
        return run_command([*self.overrides, f"seed={self.seed}"])

    @property
    def data_name(self) -> str:
        """The data a dataset's ``ours`` mapping is keyed by (``video.name`` / ``motion.name``)."""
        return str(self.cfg.video.name if self.stage == "eval" else self.cfg.motion.name)

    def config_value(self, path: str) -> Any:
        """A value of the composed config (``model.seqlen``), or ``'?'`` when it has none."""
        try:
            value = OmegaConf.select(self.cfg, path, default="?", throw_on_missing=False)
        except OmegaConfBaseException as error:
            return f"? ({error})"
        return plain(value)

    @property
    def corpus(self) -> str:
        """The data a claim is judged on: the data groups' names, the same for a ``vae`` and an
        ``eval`` row of one report (``motion=synthetic, video=synthetic, body=builtin``)."""
        fields = (("video", "name"), ("body", "source"))
        names = [f"{g}={OmegaConf.select(self.cfg, f'{g}.{k}', default='?')}" for g, k in fields]
        return ", ".join([f"motion={corpus_label(self.cfg.motion)}", *names])

    def data_summary(self) -> str:
        """Which data the run used: the data groups' names and any file fingerprints."""
        fields = (("video", "name"), ("body", "source"))
        names = {g: OmegaConf.select(self.cfg, f"{g}.{k}", default="?") for g, k in fields}
        names["motion"] = corpus_label(self.cfg.motion)
        groups = ("motion", "video", "body") if self.stage == "eval" else ("motion", "body")
        parts = [f"{g}={names[g]}" for g in groups]
        fingerprints = {k: v for p in self.stages for k, v in p.config.get("data", {}).items()}
        parts += [f"{k} data {v}" for k, v in sorted(fingerprints.items())]
        return ", ".join(parts)


@dataclass(frozen=True)
class RowIssue:
    """A (row, seed) that cannot be planned: its config does not compose, or planning failed.
    ``absent``: the missing data file or folder, when that alone stopped the planning (a real
    data variant on a machine without ``../shared/data``): the row says so, and it is not a
    problem of the spec."""

    row_id: str
    seed: int
    message: str
    absent: str = ""

    @property
    def no_data(self) -> bool:
        """Planning failed only because data the row reads is absent."""
        return bool(self.absent)

    @property
    def state(self) -> str:
        """The row's state in its table: ``no data`` or ``invalid``."""
        return "no data" if self.no_data else "invalid"


def _short(error: BaseException) -> str:
    """An exception as one readable line (Hydra's config search path dump removed)."""
    text = str(error).split("Config search path:")[0]
    text = " ".join(text.split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


class RowComposer:
    """Composes rows over ``<root>/conf`` with the report's experiment and overrides.

    Args:
        root: the project root (the folder holding ``conf/`` and ``src/run.py``).
        experiment: the size preset (``experiment=`` of ``src/run.py``).
        overrides: overrides the report applies to every row (``trainer=ci``,
            ``paths.runs_dir=...``); they appear in every command.
    """

    def __init__(self, root: Path, experiment: str, overrides: Sequence[str] = ()) -> None:
        self.root = Path(root).resolve()
        self.conf_dir = self.root / "conf"
        if not (self.conf_dir / "config.yaml").is_file():
            raise FileNotFoundError(f"{self.conf_dir}: no conf/config.yaml (is {self.root} the "
                                    "project root?)")  # fmt: skip
        self.experiment = experiment
        self.overrides = tuple(overrides)
        pinned = any(o.lstrip("+~").startswith("paths.root_dir=") for o in self.overrides)
        # Internal only (never in a shown command): where the project root is without hydra.
        self._internal = () if pinned or "MEVA_ROOT" in os.environ else (
            f"paths.root_dir={self.root}",)  # fmt: skip
        self._configs: dict[tuple[str, ...], DictConfig | str] = {}

    def _compose(self, overrides: Sequence[str]) -> DictConfig:
        if GlobalHydra.instance().is_initialized():
            raise RuntimeError(
                "meva.report composes rows with Hydra's compose API and cannot run inside a Hydra "
                "app or an initialize() block; call it from a plain Python process"
            )
        with initialize_config_dir(str(self.conf_dir), version_base="1.3"):
            return compose("config", overrides=[*self._internal, *overrides])

    def run_overrides(self, stage: str, row_overrides: Sequence[str]) -> tuple[str, ...]:
        """What ``src/run.py`` gets for a row (without the seed)."""
        return (f"experiment={self.experiment}", f"stage={stage_target(stage)}", *self.overrides,
                *row_overrides)  # fmt: skip

    def _diagnose(self, stage: str, row_overrides: Sequence[str], where: str) -> str:
        """Which override breaks composition: the report's own, or the row's i-th."""
        base = self.run_overrides(stage, ())
        try:
            self._compose(base)
        except _COMPOSE_ERRORS as error:
            return (f"the report's overrides {list(base)} do not compose "
                    f"(not the spec's fault): {_short(error)}")  # fmt: skip
        for i, override in enumerate(row_overrides):
            try:
                self._compose([*base, *row_overrides[: i + 1]])
            except _COMPOSE_ERRORS as error:
                return f"{where}: override {override!r} does not compose: {_short(error)}"
        return f"{where}: the overrides {list(row_overrides)} do not compose together"

    def config(self, stage: str, row_overrides: Sequence[str], where: str) -> DictConfig | str:
        """The composed config (seed unset) or, when it does not compose, the reason."""
        overrides = self.run_overrides(stage, row_overrides)
        if overrides not in self._configs:
            try:
                self._configs[overrides] = self._compose(overrides)
            except _COMPOSE_ERRORS:
                self._configs[overrides] = self._diagnose(stage, row_overrides, where)
        return self._configs[overrides]

    def plan(
        self, stage: str, row_id: str, row_overrides: Sequence[str], seed: int, where: str
    ) -> RunPlan | RowIssue:
        """Compose ``(row, seed)`` and plan its stages; ``where`` names the spec and row."""
        base = self.config(stage, row_overrides, where)
        if isinstance(base, str):
            return RowIssue(row_id, seed, base)
        cfg = copy.deepcopy(base)
        OmegaConf.update(cfg, "seed", seed, merge=False)
        try:
            stages = tuple(plan_stages(cfg))
            runs_dir = Path(str(cfg.paths.runs_dir))
        except FileNotFoundError as error:
            absent = _short(error)
            return RowIssue(row_id, seed, f"{where}: its data is absent: {absent}", absent=absent)
        except (*_COMPOSE_ERRORS, OSError) as error:
            return RowIssue(row_id, seed, f"{where}: cannot plan its stages: {_short(error)}")
        if not runs_dir.is_absolute():
            runs_dir = self.root / runs_dir  # relative to the project root, where run.py starts
        return RunPlan(row_id, seed, stage, self.run_overrides(stage, row_overrides), stages,
                       runs_dir, cfg)  # fmt: skip
