"""Scale-out on Dask: one client factory and task map (:mod:`nsmlib.tasks`), many independent
targets (:mod:`nsmlib.scaleout.batch`).

The parallel parts of nsmlib take an optional ``client=`` (a :class:`distributed.Client`):
:func:`invert_many`, MILP bound tightening (``compute_bounds(..., "milp", client=...)``, one task
per neuron), :func:`nsmlib.robustness.rank_designs` (one task per design), the brute-force
material selection (one task per batch of subsets) and the nanosphere simulator.  Without one
they run in this process.
"""

from nsmlib.scaleout.batch import invert_many, run_batch
from nsmlib.tasks import client_for, dashboard_link, run_tasks

__all__ = ["client_for", "dashboard_link", "invert_many", "run_batch", "run_tasks"]
