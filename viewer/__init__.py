"""Interactive replay reports: a model or a run in 3-D and in plots, as one self-contained HTML file.

``armrobot view`` writes one of a model, a trial or a run's CSV (:func:`view`); verify, replay
and cosim write one beside their results (:func:`report_of_verification`,
:func:`report_of_replay`, :func:`report_of_cosim`). The linkage and the arm are drawn from the
description's own geometry (:mod:`.scene`), the page is built by :mod:`.page` on plotly.js
(inlined: no server, no network), the runs by :mod:`.runs`.

Above the engine (models, plant, data), beside the packagings: nothing here imports
verification, cosim or the command line; they call it.
"""

from .page import Line, Panel, Run, write_report
from .reports import REPORT, check_name, report_of_cosim, report_of_replay, report_of_verification, report_path, view

__all__ = ["view", "report_of_verification", "report_of_replay", "report_of_cosim", "report_path", "check_name",
           "REPORT", "Run", "Panel", "Line", "write_report"]
