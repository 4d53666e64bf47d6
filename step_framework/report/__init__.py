"""``step-report``: the paper's tables (Tab. 2–5) and failure modes (Fig. 5) from run folders.

    from step_framework.report import load_runs, all_tables, write_report, group_runs

    runs = load_runs(["results/protocol"])        # run folders, sweeps or globs
    tables = all_tables(runs)                      # [tab2, tab3, tab4, tab5, failures]
    write_report(tables, group_runs(runs), Path("report"), [r.path for r in runs])

:mod:`.runs` reads run folders, :mod:`.tables` builds the tables, :mod:`.failures` holds the
failure-mode rules, :mod:`.output` writes Markdown, CSV and charts, :mod:`.cli` is the command.
"""

from .failures import MODES, breakdown, failure_mode
from .output import write_report
from .runs import Run, find_run_folders, load_runs
from .tables import Group, Table, all_tables, failure_table, group_runs, tab2, tab3, tab4, tab5

__all__ = [
    "MODES",
    "Group",
    "Run",
    "Table",
    "all_tables",
    "breakdown",
    "failure_mode",
    "failure_table",
    "find_run_folders",
    "group_runs",
    "load_runs",
    "tab2",
    "tab3",
    "tab4",
    "tab5",
    "write_report",
]
