"""Runs the stages an experiment needs (``stage=...``) through the run store.

An experiment is the chain ``vae → video → eval`` (DESIGN.md, "Stages and the run store"). Each
stage's key hashes exactly the config it depends on plus its upstream keys (see
:func:`plan_stages`), so a finished stage is reused, an interrupted one resumes from its last
checkpoint, and ``force=true`` recomputes the stages this run asks for. ``stage=`` picks where
the chain stops:

- ``body``: build the body model, pose it, log joint statistics (no store);
- ``vae`` / ``video`` / ``eval``: that stage and the ones it needs (VIBE and MEVA without a
  pretrained VAE need no ``vae`` stage);
- ``all``: the same as ``eval`` (the default experiment);
- ``plan``: print every stage's key and status, run nothing;
- ``predict``: run the finished ``video`` artifact of this config on ``predict.input`` into a
  ``predict`` artifact (:func:`run_predict`; docs/predict.md); it never trains.

With Lightning's plain ``ddp`` strategy (``trainer=ddp``), every extra process re-runs this
pipeline; such a follower (:mod:`meva.training.distributed`) takes no lock and writes nothing in
the store: it trains the stages rank 0 trains, in rank 0's artifact folders, so the DDP
collectives line up (:func:`follow_rank0`).

Heavy imports happen inside the stage functions so ``--help`` and ``stage=plan`` stay fast.
"""

from __future__ import annotations

import logging
import os
import resource
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from meva.config_checks import check_video_config
from meva.plain_config import plain
from meva.precision import run_precision
from meva.released.stage import (
    released_checkpoint,
    released_config,
    released_fingerprints,
)
from meva.store import RunStore, run_stage, select, stage_key
from meva.store.artifact import CONFIG_NAME, MANIFEST_NAME, METRICS_NAME, Status
from meva.store.provenance import fingerprint_files
from meva.store.store import Outcome, StageResult
from meva.third_party_notices import lightning_logs_through_root
from meva.training.distributed import RANK0_WAIT_S, follower_reason, wait_for_rank0

log = logging.getLogger(__name__)

STAGE_CHAIN = ("vae", "video", "eval")
TRAINED_STAGES = ("vae", "video")  # the stages that call Lightning's fit (DDP collectives)
TARGETS = ("body", "plan", "all", *STAGE_CHAIN, "predict")

# Config keys that hold machine paths or only change logging: never part of a stage key (the
# data a path points at enters the key through its fingerprint instead).
_PATH_KEYS = ("motion.root", "motion.mapping_file", "motion.workers", "video.db_dir",
              "body.model_path", "body.h36m_regressor_path", "predict.input",
              "released.checkpoint", "released.vae")  # fmt: skip
# The same keys inside each corpus of a mix (motion.corpora.<name>.corpus.<key>); `workers`
# (conversion processes) changes no number.
_CORPUS_KEYS = ("root", "mapping_file", "workers")
_COSMETIC_TRAINER_KEYS = ("enable_progress_bar", "enable_model_summary", "log_every_n_steps",
                          "num_sanity_val_steps", "profiler")  # fmt: skip


@dataclass(frozen=True)
class StagePlan:
    """One stage of this run: its key, the config subset the key hashes, and upstream keys."""

    stage: str
    key: str
    config: dict[str, Any]
    upstream: dict[str, str]


def needs_vae(cfg: DictConfig) -> bool:
    """Whether the video model builds on a trained ``vae`` artifact (MEVA with a pretrained VAE)."""
    return cfg.model.name == "meva" and bool(cfg.model.get("pretrained_vae", True))


def _existing(cfg: DictConfig, paths: tuple[str, ...]) -> list[str]:
    return [p for p in paths if OmegaConf.select(cfg, p, default=None) is not None]


def _motion_keys(cfg: DictConfig) -> tuple[str, ...]:
    """Path and performance keys of every corpus of a mixed ``motion`` (``motion.corpora``)."""
    corpora = OmegaConf.select(cfg, "motion.corpora", default=None) or {}
    return tuple(f"motion.corpora.{name}.corpus.{key}" for name in corpora
                 for key in _CORPUS_KEYS)  # fmt: skip


def _subset(cfg: DictConfig, include: list[str], precision: str) -> dict[str, Any]:
    """``include`` from ``cfg`` without machine paths, conversion workers and cosmetic trainer
    flags, plus the resolved ``precision`` (``fp32`` | ``bf16-mixed``, never ``auto``)."""
    exclude = _existing(cfg, _PATH_KEYS + _motion_keys(cfg)) + _existing(
        cfg, tuple(f"trainer.{k}" for k in _COSMETIC_TRAINER_KEYS)
    )
    subset = select(cfg, include, exclude=[p for p in exclude if p.split(".")[0] in include])
    subset["precision"] = precision
    data = data_fingerprint(cfg, include)
    if data:
        subset["data"] = data
    return subset


def data_fingerprint(cfg: DictConfig, include: list[str]) -> dict[str, str]:
    """One hash per file-backed input the subset depends on (motion corpus, SMPL file, video db).

    Generated data (``motion=synthetic``, ``video=synthetic``, the built-in body) is identified by
    its config (seeds and knobs), which the key already holds.
    """
    sources = {  # name in the key: (the group that must be included, the path key)
        "body": ("body", "body.model_path"),
        "video": ("video", "video.db_dir"),
        "predict": ("predict", "predict.input"),
    }
    out: dict[str, str] = {}
    if "motion" in include:
        from meva.motion.corpus import corpus_files  # scipy, tqdm: only when a stage is planned

        corpora = corpus_files(plain(cfg.motion))
        hashes: dict[str, Any] = {}
        for key, root, files in corpora:
            part = fingerprint_files(files, base=root if root.is_dir() else root.parent)
            hashes.update(part if key == "motion.root" else {key: part})
        if hashes:
            out["motion"] = stage_key("data", hashes, {}).removeprefix("data-")
    for name, (group, path_key) in sources.items():
        if group not in include:
            continue
        root = OmegaConf.select(cfg, path_key, default=None)
        if root is None:
            continue
        root = Path(str(root))
        if not root.exists():
            raise FileNotFoundError(f"{path_key}={root}: no such file or folder")
        files = [root] if root.is_file() else sorted(p for p in root.glob("**/*") if p.is_file())
        if not files:
            raise FileNotFoundError(f"{path_key}={root}: the folder holds no files")
        hashes = fingerprint_files(files, base=root if root.is_dir() else root.parent)
        out[name] = stage_key("data", hashes, {}).removeprefix("data-")
    return out


def plan_stages(cfg: DictConfig) -> list[StagePlan]:
    """The stages ``cfg.stage`` needs, in order, with their keys.

    Every stage also hashes the resolved precision (:func:`meva.precision.run_precision`).

    - ``vae`` hashes ``motion, augment, vae, body, seed, trainer``;
    - ``video`` hashes ``video, motion, model, body, seed, trainer`` (plus ``vae`` for MEVA) and
      the ``vae`` key when it builds on one;
    - ``eval`` hashes ``eval`` and the ``video`` key (a post-filter change re-runs only eval);
    - ``predict`` (``stage=predict`` only) hashes ``predict`` (the input by its content, not its
      path), ``eval`` (windows, seams, post-filter) and the ``video`` key.

    With ``released.checkpoint`` (:mod:`meva.released.stage`) a ``released`` stage, hashing the
    files' content (not their names), ``released``, ``body`` and ``model.{name,loss,training}``,
    takes the place of ``vae`` and ``video``: ``eval`` and ``predict`` read its key instead of
    the video key.
    """
    cfg = released_config(cfg)  # a released model's window (its stage checked)
    target = {"all": "eval", "plan": "eval", "predict": "video"}.get(cfg.stage, cfg.stage)
    if target not in STAGE_CHAIN:
        raise ValueError(f"stage: expected one of {list(TARGETS)}, got {cfg.stage!r}")
    if target in ("video", "eval"):
        check_video_config(cfg)
    plans: dict[str, StagePlan] = {}
    precision = run_precision(cfg)
    if released_checkpoint(cfg) is not None:
        include = ["released", "body", "model.name", "model.loss", "model.training"]
        config = _subset(cfg, include, precision)
        config["data"] = {**config.get("data", {}), **released_fingerprints(cfg)}
        plans["released"] = StagePlan("released", stage_key("released", config, {}), config, {})
    elif needs_vae(cfg) or target == "vae":
        config = _subset(cfg, ["motion", "augment", "vae", "body", "seed", "trainer"], precision)
        plans["vae"] = StagePlan("vae", stage_key("vae", config, {}), config, {})
    if target in ("video", "eval") and "released" not in plans:
        include = ["video", "motion", "model", "body", "seed", "trainer"]
        if cfg.model.name == "meva":
            include.append("vae")
        config = _subset(cfg, include, precision)
        upstream = {"vae": plans["vae"].key} if "vae" in plans else {}
        plans["video"] = StagePlan("video", stage_key("video", config, upstream), config, upstream)
    model = plans["released"] if "released" in plans else plans.get("video")
    if target == "eval":
        config = _subset(cfg, ["eval"], precision)
        upstream = {model.stage: model.key}
        plans["eval"] = StagePlan("eval", stage_key("eval", config, upstream), config, upstream)
    if cfg.stage == "predict":
        if cfg.predict.get("input") is None:
            raise ValueError(
                "predict.input: give the path of a features .npz, a VIBE-format database or a "
                "folder of OpenPose JSON files (docs/predict.md)"
            )
        from meva.video.predict_input import check_input_path

        check_input_path(str(cfg.predict.input))
        config = _subset(cfg, ["predict", "eval"], precision)
        upstream = {model.stage: model.key}
        plans["predict"] = StagePlan("predict", stage_key("predict", config, upstream), config,
                                     upstream)  # fmt: skip
    return list(plans.values())


def _stage_fn(cfg: DictConfig, plan: StagePlan, done: Mapping[str, Any]) -> Callable[..., dict]:
    """The function that computes ``plan.stage`` into its artifact, given finished upstreams
    (the stage's module, and with it Lightning, imported; Lightning's lines routed through the
    application's log handlers so that each prints once)."""
    compute = _stage_compute(cfg, plan, done)
    lightning_logs_through_root()
    return compute


def stage_purpose(cfg: DictConfig, stage: str) -> str:
    """One line saying what ``stage`` does in this run, for the header a stage starts with."""
    if stage == "vae":
        return (f"train the motion VAE <vae={cfg.vae.name}> on motion={cfg.motion.name}, then "
                "score its reconstruction of held-out motion")  # fmt: skip
    if stage == "video":
        return (f"train the video model <model={cfg.model.name}> on video={cfg.video.name}, "
                "selecting the checkpoint on the validation split")  # fmt: skip
    if stage == "eval":
        return (f"evaluate the selected {cfg.model.name} checkpoint on video={cfg.video.name}'s "
                f"test sets (window {cfg.eval.window}, seam {cfg.eval.seam})")  # fmt: skip
    if stage == "predict":
        return f"run the trained {cfg.model.name} on predict.input={cfg.predict.input}"
    if stage == "released":
        return (f"import the released {cfg.model.name} checkpoint "
                f"{Path(str(released_checkpoint(cfg))).name} as the project's model")  # fmt: skip
    raise ValueError(f"stage: expected one of {(*STAGE_CHAIN, 'predict', 'released')}, got "
                     f"{stage!r}")  # fmt: skip


def _stage_compute(
    cfg: DictConfig, plan: StagePlan, done: Mapping[str, Any]
) -> Callable[..., dict]:
    if plan.stage == "vae":
        from meva.training.vae_stage import run_vae_stage

        return lambda artifact, resume: run_vae_stage(cfg, artifact.path, resume)
    if plan.stage == "video":
        from meva.training.video_stage import run_video_stage

        vae_ckpt = None
        if "vae" in plan.upstream:
            vae = done["vae"]
            if not vae.metrics.get("checkpoint"):
                raise ValueError(
                    f"the vae stage {vae.key} saved no checkpoint (its budget, vae.train.max_steps,"
                    " ended before the first epoch did); give it at least one epoch"
                )
            vae_ckpt = vae.artifact.path / str(vae.metrics["checkpoint"])
        return lambda artifact, resume: run_video_stage(cfg, artifact.path, resume, vae_ckpt)
    if plan.stage == "released":
        from meva.released.stage import run_released_stage

        return lambda artifact, resume: run_released_stage(cfg, artifact.path)
    from meva.training.eval_stage import run_eval_stage
    from meva.training.video_model import MODEL_FILE

    (source,) = plan.upstream  # "video", or "released" for a released checkpoint
    video_ckpt = done[source].artifact.path / MODEL_FILE
    return lambda artifact, resume: run_eval_stage(cfg, artifact.path, video_ckpt)


def _log_plan(store: RunStore, plans: list[StagePlan]) -> None:
    for p in plans:
        artifact = store.artifact(p.stage, p.key)
        log.info("%-5s %s  %-8s %s", p.stage, p.key, artifact.status.value, artifact.path)


def peak_rss_mb() -> float:
    """This process's peak resident memory so far, in MB (``getrusage``; Linux reports KiB,
    macOS bytes)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024


def _needed(plans: list[StagePlan], statuses: Mapping[str, Status], force: bool) -> int:
    """Index of the first stage this run needs: upstream stages are only inputs, so when a later
    stage is done they are not needed (a deleted VAE artifact is not retrained to re-serve a
    finished evaluation). ``force`` needs every stage."""
    finished = [i for i, p in enumerate(plans) if statuses[p.stage] == Status.DONE]
    return finished[-1] if finished and not force else 0


def run(cfg: DictConfig) -> float | None:
    """Run ``cfg.stage`` and return its optimised metric (``None`` when there is none)."""
    if cfg.stage == "body":
        from meva.geometry.demo import body_demo

        return body_demo(cfg).get("optimized_metric")
    cfg = released_config(cfg)
    follower = follower_reason()
    if follower is not None:
        return follow_rank0(cfg, follower)
    plans = plan_stages(cfg)
    store = RunStore(Path(cfg.paths.runs_dir))
    log.info("Stages of this run (stage, key, status, folder):")
    _log_plan(store, plans)
    if cfg.stage == "plan":
        return None
    if cfg.stage == "predict":
        return run_predict(cfg, store, plans)
    done: dict[str, Any] = {}
    statuses = {p.stage: store.artifact(p.stage, p.key).status for p in plans}
    ledger = _ledger_dir(cfg)
    stale = _stale_stages(ledger, plans) if ledger is not None and cfg.get("force_stale") else set()
    first = _needed(plans, statuses, bool(cfg.force) or bool(stale))  # stale: load upstreams
    for p in plans[:first]:
        log.info("%s %s: not needed (a later stage is done)", p.stage, p.key)
    plans = plans[first:]
    forced = bool(cfg.force)
    for p in plans:
        # Built only when the stage computes: a reused stage needs no upstream artifacts.
        def compute(artifact: Any, resume: bool, p: StagePlan = p) -> dict:
            return _stage_fn(cfg, p, done)(artifact, resume)

        log.info("── %s %s: %s", p.stage, p.key, stage_purpose(cfg, p.stage))
        forced = forced or p.stage in stale  # a stale stage, and every stage after it
        source = None if ledger is None else _source_fingerprint(p.stage)  # the code that runs
        started = time.perf_counter()
        result = run_stage(store, p.stage, p.key, p.config, compute, force=forced,
                           upstream=p.upstream)  # fmt: skip
        log.info("── %s %s: %s in %.0f s wall", p.stage, p.key, result.outcome.value,
                 time.perf_counter() - started)  # fmt: skip
        if source is not None and result.outcome is not Outcome.REUSED:
            source = _imported_source(cfg, source)
            _record(ledger, result.artifact, source, cfg.get("ledger_arrays") or ())
        done[p.stage] = result
    last = done[plans[-1].stage]
    table = last.artifact.file("metrics.md")
    if table.is_file():
        log.info("%s results (%s):\n%s", plans[-1].stage, last.key, table.read_text())
    log.info("Artifacts: %s", ", ".join(str(d.artifact.path) for d in done.values()))
    log.info("Peak resident memory of this run: %.0f MB; precision %s", peak_rss_mb(),
             plans[-1].config["precision"])  # fmt: skip
    value = last.metrics.get("optimized_metric")
    return None if value is None else float(value)


def _ledger_dir(cfg: DictConfig) -> Path | None:
    """``cfg.ledger_dir`` (relative to ``paths.root_dir``), or None: no records."""
    folder = cfg.get("ledger_dir")
    if folder is None:
        return None
    folder = Path(str(folder))
    return folder if folder.is_absolute() else Path(str(cfg.paths.root_dir)) / folder


def _source_fingerprint(stage: str) -> dict[str, str]:
    from meva.report.staleness import source_fingerprint

    return source_fingerprint(stage)


def _imported_source(cfg: DictConfig, source: dict[str, str]) -> dict[str, str]:
    """The fingerprint's files whose modules this process imported by now (data files kept);
    the whole closure under ``ddp_spawn``, whose workers import what this process may not."""
    from meva.report.staleness import imported_only

    if str(cfg.trainer.get("strategy", "")) == "ddp_spawn":
        return source
    return imported_only(source, set(sys.modules))


def _stale_stages(ledger: Path, plans: list[StagePlan]) -> set[str]:
    """The stages whose latest ledger record is stale (``force_stale``), each logged."""
    from meva.report.ledger import Ledger

    records = Ledger(ledger)
    stale = set()
    for p in plans:
        changed = records.stale([(p.stage, p.key)])
        if changed:
            log.info("%s %s is stale <force_stale=true>: %s changed since its record; "
                     "recomputing it", p.stage, p.key, ", ".join(changed))  # fmt: skip
            stale.add(p.stage)
    return stale


def _record(ledger: Path, artifact: Any, source: dict[str, str], requests: Sequence[str]) -> None:
    """The ledger record of a stage this run computed (``ledger_dir``), with the figure arrays
    ``ledger_arrays`` asks of it."""
    from meva.report.ledger import write_record

    path = write_record(ledger, artifact, source, [str(r) for r in requests])
    log.info("%s %s recorded in the ledger <ledger_dir=%s>: %s", artifact.stage, artifact.key,
             ledger, path.name)  # fmt: skip


def run_predict(cfg: DictConfig, store: RunStore, plans: list[StagePlan]) -> None:
    """``stage=predict``: the finished video artifact of ``plans`` on ``predict.input``, into the
    ``predict`` artifact (reused when the model, the input's content and the options match)."""
    from meva.export.predict_stage import run_predict_stage
    from meva.training.video_model import MODEL_FILE

    video, predict = plans[-2], plans[-1]
    if video.stage == "released":  # importing a released checkpoint is not training
        log.info("── released %s: %s", video.key, stage_purpose(cfg, "released"))
        run_stage(store, "released", video.key, video.config, _stage_fn(cfg, video, {}),
                  force=bool(cfg.force))  # fmt: skip
    artifact = store.artifact(video.stage, video.key)
    if artifact.status is not Status.DONE:
        raise ValueError(
            f"stage=predict: the video model of this config (video {video.key}) is "
            f"{artifact.status.value}; train it first with `python src/run.py stage=video` and "
            "the same overrides (predict never trains)"
        )
    checkpoint = artifact.file(MODEL_FILE)

    def compute(out: Any, resume: bool) -> dict:
        return run_predict_stage(cfg, out.path, checkpoint, video.key)

    log.info("── predict %s: %s", predict.key, stage_purpose(cfg, "predict"))
    started = time.perf_counter()
    result = run_stage(store, "predict", predict.key, predict.config, compute,
                       force=bool(cfg.force), upstream=predict.upstream)  # fmt: skip
    log.info("── predict %s: %s in %.0f s wall", predict.key, result.outcome.value,
             time.perf_counter() - started)  # fmt: skip
    files = sorted(p.name for p in result.artifact.path.iterdir() if p.is_file())
    log.info("Predictions of %s on %s: %s (%s)", video.key, cfg.predict.input,
             result.artifact.path, ", ".join(files))  # fmt: skip
    return None


def follow_rank0(cfg: DictConfig, reason: str, wait_s: float = RANK0_WAIT_S) -> None:
    """The pipeline of a non-zero DDP rank (``reason``: the rank variable that says so).

    It plans the same stages and reads their status once (it starts during rank 0's first
    ``fit``, so the stages before it are done and the rest untouched), then, without a lock and
    without writing to the store, calls the same stage functions in rank 0's artifact folders
    for the stages rank 0 trains, in order, with rank 0's ``resume`` decision. Before a later
    stage it waits (at most ``wait_s`` seconds) until
    rank 0 has finished the stages it reads (their ``DONE`` manifest: the VAE checkpoint the video
    stage loads is then in place). It returns at the first stage without training (``eval``:
    rank 0 runs it alone) or one rank 0 will refuse (a broken artifact without ``force``).
    """
    leader = os.getppid()  # rank 0 under Lightning's launcher; watched while waiting
    force = bool(cfg.force)
    plans = plan_stages(cfg)
    store = RunStore(Path(cfg.paths.runs_dir))
    artifacts = {p.stage: store.artifact(p.stage, p.key) for p in plans}
    statuses = {p.stage: a.status for p, a in zip(plans, artifacts.values(), strict=True)}
    log.info("DDP follower (%s): training the stages rank 0 trains, in its artifact folders; "
             "rank 0 alone locks and writes the run store", reason)  # fmt: skip
    if cfg.stage == "plan":
        return None
    done: dict[str, Any] = {}
    trained: list[str] = []
    for p in plans[_needed(plans, statuses, force) :]:
        artifact, status = artifacts[p.stage], statuses[p.stage]
        if status is Status.DONE and not force:
            log.info("%s %s: done, rank 0 reuses it", p.stage, p.key)
            done[p.stage] = StageResult(artifact, artifact.read_json(METRICS_NAME), Outcome.REUSED)
            continue
        if status is Status.BROKEN and not force:
            log.info("%s %s: broken, rank 0 refuses it; this rank stops", p.stage, p.key)
            return None
        if p.stage not in TRAINED_STAGES:
            log.info("%s %s: rank 0 runs it alone (no training); this rank is done", p.stage,
                     p.key)  # fmt: skip
            return None
        for stage in p.upstream:
            if stage in trained:  # rank 0 finishes it after fit: wait for its manifest
                upstream = artifacts[stage]
                wait_for_rank0(upstream.file(MANIFEST_NAME), f"the {stage} artifact",
                               leader_pid=leader, timeout_s=wait_s)  # fmt: skip
                done[stage] = StageResult(upstream, upstream.read_json(METRICS_NAME),
                                          Outcome.COMPUTED)  # fmt: skip
        # Rank 0 resumes a partial artifact that has its config (else it starts afresh); for the
        # stage rank 0 is training now, a fresh folder has no checkpoint, so this is the same.
        resume = not force and status is Status.PARTIAL and artifact.file(CONFIG_NAME).is_file()
        log.info("%s %s: training with rank 0 in %s; rank 0 writes the artifact", p.stage, p.key,
                 artifact.path)  # fmt: skip
        _stage_fn(cfg, p, done)(artifact, resume)
        trained.append(p.stage)
    log.info("DDP follower (%s): trained %s; rank 0 finishes the run", reason,
             ", ".join(trained) or "nothing")  # fmt: skip
    return None
