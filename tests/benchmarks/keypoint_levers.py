"""The levers of ``experiment=keypoints_real`` (issue #31, point 4), one switched off per row.

    python tests/benchmarks/keypoint_levers.py [--model vibe|meva] [--rows preset,one_body]

Each row trains (or reuses) ``python src/run.py experiment=keypoints_real [+ablation=vibe]
precision=fp32 stage=video <the row's overrides>`` (the row ``before``: the benchmark's
keypoint model, ``experiment=quickstart +video.features=keypoints``), scores that model on two
fixed test sets — the preset's own test split (held-out CMU performers, sampled cameras, the
measured detector) and the built-in benchmark's ``wild`` and ``studio`` test sets seen as
keypoints — under the evaluation protocol, and runs ``stage=predict`` on the Pose2Sim clip
(``../shared/data``), reading its reprojection error and the measures without a 3D reference
(:mod:`meva.export.plausibility`). Prints one Markdown table.
The run store is ``MEVA_ROOT`` (as for ``src/run.py``); runs are reused when done.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import subprocess
import sys
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from meva.pipeline import plan_stages
from meva.training.eval_stage import evaluate_sequences, load_checked_model
from meva.training.video_model import MODEL_FILE
from meva.video.sources import video_split

ROOT = Path(__file__).resolve().parents[2]
CLIP = ROOT / ".." / "shared" / "data" / "video" / "pose2sim_single_person" / "cam03_json"
PRESET = ["experiment=keypoints_real", "precision=fp32"]
BENCHMARK = ["experiment=quickstart", "+video.features=keypoints", "precision=fp32"]
# force=true: a prediction takes seconds, and the measures' code is not in its key.
PREDICT = [f"predict.input={CLIP}", "predict.fps=60", "predict.image_size=[1088,1920]",
           "predict.preview=false", "predict.bvh=false", "force=true"]  # fmt: skip
# The benchmark's in-the-wild camera family (conf/video/synthetic.yaml) as this source's ranges.
BENCHMARK_CAMERAS = [
    "video.camera.source_fps=[30]", "video.camera.portrait=1.0", "video.camera.long_side=[1920]",
    "video.camera.focal_fraction=[0.78125,0.78125]", "video.camera.distance=[2.5,5.0]",
    "video.camera.height=[0.8,1.9]", "video.camera.pan_deg_per_s=[-15,15]",
    "video.camera.follow=1.0",
]  # fmt: skip
# Row id → (label, overrides on top of the preset); "before" is the benchmark's keypoint model.
ROWS: dict[str, tuple[str, list[str]]] = {
    "before": ("before: the benchmark's keypoint model", []),
    "preset": ("the preset: every lever on", []),
    "benchmark_detector": ("the benchmark's detector", ["video.detector.errors=benchmark"]),
    "exact_detector": ("exact detections", ["video.detector.errors=none"]),
    "no_offsets": ("no definitional offsets", ["video.detector.offsets=false"]),
    "one_body": ("one body (β = 0)", ["video.proportions.betas_std=0"]),
    "builtin_motion": ("the built-in motion", ["motion=synthetic"]),
    "benchmark_cameras": ("the benchmark's cameras at 30 fps", BENCHMARK_CAMERAS),
}
MEASURES = ("reprojection_px_median", "bone_cv_median", "lr_swap_fraction",
            "foot_contact_fraction", "foot_skate_mm_per_frame", "accel_mm_per_frame2")  # fmt: skip
log = logging.getLogger("keypoint_levers")


def _compose(overrides: list[str]) -> DictConfig:
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        return compose("config", overrides=overrides)


def _run(overrides: list[str]) -> None:
    command = [sys.executable, str(ROOT / "src" / "run.py"), *overrides]
    log.info("$ %s", " ".join(command[1:]))
    done = subprocess.run(command, cwd=ROOT, check=False, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(overrides)} exited with {done.returncode}:\n"
                           f"{done.stdout[-3000:]}{done.stderr[-3000:]}")  # fmt: skip


def _scores(cfg: DictConfig, checkpoint: Path, tests: dict) -> dict[str, dict[str, float]]:
    model, meta, protocol = load_checked_model(cfg, checkpoint)
    chunk = int(meta["model"]["training"]["eval_chunk_size"])
    return {name: evaluate_sequences(model, part.sequences, protocol, chunk)["metrics"]
            for name, part in tests.items()}  # fmt: skip


def _clip_measures(root: Path, video_key: str) -> dict[str, float]:
    found = []
    for path in (root / "runs" / "predict").glob("*/metrics.json"):
        metrics = json.loads(path.read_text())
        if metrics.get("model_key") == video_key and "cam03_json" in metrics.get("people", {}):
            found.append((path.stat().st_mtime, metrics["people"]["cam03_json"]))
    if not found:
        raise RuntimeError(f"no prediction of {video_key} on the clip under {root}/runs/predict")
    person = max(found, key=lambda f: f[0])[1]
    return {"reprojection_px_median": person["reprojection_px_median"], **person["plausibility"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", choices=("vibe", "meva"), default="vibe")
    parser.add_argument("--rows", default=",".join(ROWS), help="comma-separated row ids")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    model = ["+ablation=vibe"] if args.model == "vibe" else []
    seed = [f"seed={args.seed}"]
    root = Path(os.environ.get("MEVA_ROOT", ROOT)).resolve()
    tests = {f"preset {k}": v for k, v in video_split(_compose(PRESET + seed), "test").items()}
    tests |= {f"built-in {k}": v for k, v in video_split(_compose(BENCHMARK), "test").items()}
    rows = []
    for row in args.rows.split(","):
        label, overrides = ROWS[row]
        spec = [*(BENCHMARK if row == "before" else PRESET), *model, *seed, *overrides]
        _run([*spec, "stage=video"])
        _run([*spec, "stage=predict", *PREDICT])
        cfg = _compose([*spec, "stage=video"])
        (video,) = [p for p in plan_stages(cfg) if p.stage == "video"]
        checkpoint = Path(str(cfg.paths.runs_dir)) / "video" / video.key / MODEL_FILE
        scores = _scores(cfg, checkpoint, tests)
        rows.append((row, label, video.key, scores, _clip_measures(root, video.key)))
        log.info("%s done: %s", row, {k: round(v["pa_mpjpe"], 1) for k, v in scores.items()})
    names = list(tests)
    log.info("test sets: MPJPE / PA-MPJPE / ACC-ERR (mm, mm/frame²); the clip's measures")
    print(f"| row | video key | {' | '.join(names)} | clip: reprojection px | bone CV | "
          "L/R exchanged | feet in contact | skate mm/frame | accel mm/frame² |")  # fmt: skip
    print("|---|---|" + "---|" * (len(names) + len(MEASURES)))
    for row, label, key, scores, clip in rows:
        cells = [f"{scores[n]['mpjpe']:.1f} / {scores[n]['pa_mpjpe']:.1f} / "
                 f"{scores[n]['accel_error']:.1f}" for n in names]  # fmt: skip
        measures = [f"{clip[m]:.3f}" if m.endswith(("cv_median", "fraction")) else
                    f"{clip[m]:.1f}" for m in MEASURES]  # fmt: skip
        print(f"| {label} (`{row}`) | `{key}` | {' | '.join(cells)} | {' | '.join(measures)} |")


if __name__ == "__main__":
    main()
