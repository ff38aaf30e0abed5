"""Collection rules for the whole tree: the docstrings of ``ntrailer.envs`` need gymnasium."""

import importlib.util

# without the gym extra, ntrailer.envs cannot be imported, so its doctests are not collected
# (tests/test_envs.py skips itself with the reason)
collect_ignore_glob = [] if importlib.util.find_spec("gymnasium") else ["src/ntrailer/envs/*"]
