"""Rebuild the paper's tables and figures from the run store: ``python src/report.py [key=value]``.

Reads every spec in ``ablations/``, composes each row's config as ``src/run.py`` would, finds its
artifacts by stage key and writes ``reports/<table>.md`` and ``.csv``, the figures,
``reports/claims.md`` and ``.csv`` (each claim of ``ablations/claims.yaml`` judged on the runs)
and ``reports/README.md``. Options (``key=value``; anything else is a config override for every row,
e.g. ``trainer=ci`` or ``paths.runs_dir=/data/runs``; ``hydra/...`` and ``hydra.`` overrides go
to the multiruns of ``run_missing`` only, e.g. ``hydra/launcher=local_parallel``):

- ``run_missing=true``: first run every missing row through ``python src/run.py -m``; each
  stage it computes writes its record into the results ledger ``reports/ledger/``;
- ``rerun_stale=true``: first recompute every row whose ledger record is stale (its source
  changed since it ran; the pages mark such rows ``stale``), recording it anew;
- ``verify=KEY``: recompute the recorded run ``KEY`` from scratch in a scratch run store, compare
  its metrics with the record's, write the outcome beside the record, and build nothing (exit 1
  when it does not reproduce); give the experiment and overrides the report was built with;
- ``experiment=quickstart``: the size preset (``paper`` for the paper's sizes);
- ``seeds=first|all|0,1,2``: each spec's first seed (default), all its seeds, or these;
- ``tables=a,b|all|none``, ``figures=a,b|all|none``: what to build (default: all, and the
  index, which is rewritten only when both are all);
- ``claims=auto|all|none|a,b``: the claims to judge (default ``auto``: all of them when every
  table is built, else none); a named claim builds the tables it reads;
- ``rows=a,b``: the rows ``run_missing`` may run; ``in_process=true``: run them in this process;
- ``out_dir=PATH``: where to write (default ``reports/``).

Each row is read from the run store first and from the ledger second, so a fresh clone without
a run store rebuilds the committed pages from the ledger. Exit status 0 when every spec is sound
and every run started here finished, 1 otherwise (the tables are written either way, saying what
is missing or wrong), 2 for a bad command line.
"""

from __future__ import annotations

import logging
import shlex
import sys
from pathlib import Path

from meva.third_party_notices import silence_third_party_notices

# Before Lightning is imported: torch 2.13's LeafSpec FutureWarning and Lightning's tips, once.
silence_third_party_notices()

from meva.report import ReportSettings, generate  # noqa: E402
from meva.report.verify import verify  # noqa: E402

log = logging.getLogger("report")

PROJECT_ROOT = Path(__file__).resolve().parents[1]
_BOOLS = {"true": True, "false": False}
# Options that only decide what runs first: a page shows the command without them, so the page a
# build writes is the page a later `python src/report.py` rebuilds from the ledger.
_RUN_ONLY = ("run_missing", "rerun_stale", "in_process")


def _names(value: str) -> tuple[str, ...] | None:
    if value == "all":
        return None
    return () if value == "none" else tuple(v for v in value.split(",") if v)


def _seeds(value: str) -> str | tuple[int, ...]:
    if value in ("first", "all"):
        return value
    try:
        seeds = tuple(int(s) for s in value.split(","))
    except ValueError:
        raise ValueError(f"seeds={value}: expected first, all, or ints such as 0,1,2") from None
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds={value}: expected distinct ints >= 0")
    return seeds


def parse(argv: list[str]) -> ReportSettings:
    """The settings of a command line (``ValueError`` for a malformed one)."""
    settings, _ = parse_command(argv)
    return settings


def parse_command(argv: list[str]) -> tuple[ReportSettings, str | None]:
    """The settings of a command line and its ``verify=KEY`` (None without one)."""
    options: dict = {}
    overrides, launcher, shown = [], [], []
    verify_key = None
    for word in argv:
        key, sep, value = word.partition("=")
        if not sep or not key:
            raise ValueError(f"{word!r}: expected key=value (python src/report.py --help)")
        if key.startswith(("hydra/", "hydra.", "+hydra.")):
            launcher.append(word)
            continue
        if key not in _RUN_ONLY and key != "verify":
            shown.append(word)
        if key == "verify":
            if not value:
                raise ValueError("verify=: expected a stage key such as eval-4513a1ad4173b09c")
            verify_key = value
        elif key in ("run_missing", "in_process", "rerun_stale"):
            if value.lower() not in _BOOLS:
                raise ValueError(f"{key}={value}: expected true or false")
            options[key] = _BOOLS[value.lower()]
        elif key in ("tables", "figures", "rows"):
            options[key] = _names(value)
        elif key == "claims":
            options[key] = value if value in ("auto", "all") else _names(value)
        elif key == "seeds":
            options[key] = _seeds(value)
        elif key == "out_dir":
            options[key] = Path(value) if Path(value).is_absolute() else PROJECT_ROOT / value
        elif key == "experiment":
            options[key] = value
        else:
            overrides.append(word)
    command = " ".join(shlex.quote(w) for w in ["python", "src/report.py", *shown])
    settings = ReportSettings(root=PROJECT_ROOT, overrides=tuple(overrides),
                              launcher=tuple(launcher), command=command, **options)  # fmt: skip
    return settings, verify_key


def main(argv: list[str]) -> int:
    """Run the report; returns the exit status."""
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__)
        return 0
    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] "
                        "%(message)s")  # fmt: skip
    try:
        settings, verify_key = parse_command(argv)
        if verify_key is not None:
            return 0 if verify(settings, verify_key).reproduced else 1
        summary = generate(settings)
    except (ValueError, FileNotFoundError) as error:
        log.error("%s", error)
        return 2
    for path in summary.written:
        log.info("wrote %s", path)
    for error in (*summary.spec_errors, *summary.run_errors):
        log.error("%s", error)
    if summary.run_seconds:
        log.info("run_missing took %.1f min", summary.run_seconds / 60)
    return 0 if summary.ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
