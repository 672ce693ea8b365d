"""The old name of :mod:`erl_sb3.domains.mopbs.kernels`: this module is that one."""

import importlib
import sys

sys.modules[__name__] = importlib.import_module("erl_sb3.domains.mopbs.kernels")
