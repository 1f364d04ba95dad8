"""Report: rebuild the paper's tables and figures from the run store (``python src/report.py``).

Modules, one concern each: :mod:`~.specs` (the table and figure specs in ``ablations/``),
:mod:`~.compose` (each row's config and stage keys, as ``src/run.py`` would compose them),
:mod:`~.results` (what the store holds for a run), :mod:`~.failures` (why a run failed),
:mod:`~.runner` (run the missing rows as Hydra multiruns), :mod:`~.tables` (aggregate over seeds,
Markdown and CSV), :mod:`~.claims` (the paper's claims in ``ablations/claims.yaml``),
:mod:`~.verdicts` (each claim judged by one rule), :mod:`~.claims_page` (``reports/claims.md``
and CSV), :mod:`~.figures` (the paper's figures from eval artifacts), :mod:`~.index`
(``reports/README.md``), :mod:`~.ledger` (the results ledger: one record per stage run),
:mod:`~.staleness` (a stage's source fingerprint), :mod:`~.verify` (recompute a record and
compare), :mod:`~.figure_arrays` (what the figures read), :mod:`~.generate` (all of it, end to
end). See ``docs/report.md``.
"""

from meva.report.generate import ReportSettings, ReportSummary, generate
from meva.report.specs import SpecError, load_figure_specs, load_table_spec

__all__ = ["ReportSettings", "ReportSummary", "SpecError", "generate", "load_figure_specs",
           "load_table_spec"]  # fmt: skip
