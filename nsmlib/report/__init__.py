"""Reports of an inversion result: a standalone HTML page, one JSON object, CSV tables.

* :func:`~nsmlib.report.html_report.html_report` and :func:`write_report`: one HTML file with
  the certificate, the figures of :mod:`nsmlib.plots` (plotly.js inlined once, nothing loaded
  from the network) and the design table (``nsmlib invert ... --html report.html``);
* :func:`~nsmlib.report.exports.result_json` and :func:`result_csv`: the same result as data;
* :func:`~nsmlib.report.robust.robust_report`, :func:`robust_json`, :func:`robust_csv`: a
  robust-design search (App 5).

plotly is imported only when an HTML report is built.
"""

from __future__ import annotations

from nsmlib.report.exports import result_csv, result_json
from nsmlib.report.html_report import STATUS_WORDS, check_report_path, html_report, write_report
from nsmlib.report.robust import robust_csv, robust_json, robust_report

__all__ = [
    "STATUS_WORDS",
    "check_report_path",
    "html_report",
    "result_csv",
    "result_json",
    "robust_csv",
    "robust_json",
    "robust_report",
    "write_report",
]
