# Voila configuration of the MINID Workbench, loaded by `make app` and `make serve`
# (voila --Voila.config_file_paths=serve ...). Settings come from the environment:
# make serve sets NSM_SERVED=1, NSM_TOKEN, NSM_IDLE and NSM_MAX_SOLVE, make app NSM_IDLE;
# see nsmlib/serve.
from nsmlib.serve import configure

configure(get_config())  # noqa: F821 (traitlets defines get_config in config files)
