"""Computations behind the figures: what :mod:`nsmlib.plots` draws, without plotly.

* :mod:`nsmlib.analysis.regions`: the linear regions of small ReLU networks (activation
  patterns, exact breakpoints on a line, regions on a grid in the plane) and readable names of
  the MILP's columns and rows.
"""
