"""The old name of :mod:`erl_sb3.domains.mopbs.envs.sb3_vec_env`: this module is that one."""

import importlib
import sys

sys.modules[__name__] = importlib.import_module("erl_sb3.domains.mopbs.envs.sb3_vec_env")
