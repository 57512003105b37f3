"""The report stage: run the whole pipeline on a configuration and write a report.

``run_report(load_config("reports/report.toml"), "reports/")`` converts the recordings, trains and
samples every generator, evaluates every system (Zabala et al.'s Tables 1 and 2), runs the
questionnaire
statistics (Table 3), draws the figures, writes a rerun audit per system, and renders
``report.md``, a self-contained ``report.html``, ``tables/*.csv`` and ``metrics.json``.
"""

from __future__ import annotations

from gesturedata.report.config import ReportConfig, load_config
from gesturedata.report.run import ReportResult, run_report

__all__ = ["ReportConfig", "ReportResult", "load_config", "run_report"]
