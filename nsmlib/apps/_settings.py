"""Old name of :mod:`nsmlib.apps.settings`, kept only while ``_bounds_view`` imports it.

Remove once ``nsmlib/apps/_bounds_view.py`` imports ``row_layout`` from
:mod:`nsmlib.apps.settings`.
"""

from nsmlib.apps.settings import row_layout as _row

__all__ = ["_row"]
