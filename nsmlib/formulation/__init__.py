"""The exact big-M MILP of a ReLU network: as sparse matrices (:mod:`nsmlib.formulation.matrix`,
with the design constraints' rows from :mod:`nsmlib.formulation.design_rows`), or as a Pyomo
model a user can extend (:mod:`nsmlib.formulation.pyomo_model`)."""
