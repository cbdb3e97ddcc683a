"""Old name of :mod:`nsmlib.apps.presets`, kept only while ``_bounds_view`` imports it.

Remove once ``nsmlib/apps/_bounds_view.py`` imports ``sample_designs`` from
:mod:`nsmlib.apps.presets`.
"""

from nsmlib.apps.presets import sample_designs

__all__ = ["sample_designs"]
