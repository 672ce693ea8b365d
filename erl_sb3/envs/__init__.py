"""The MOP-BS envs' old name: they are :mod:`erl_sb3.domains.mopbs.envs` now. ``erl_sb3.envs``'s names
and modules (``erl_sb3.envs.mopbs_env``, ...) are those of that folder."""

from erl_sb3.domains.mopbs.envs import *  # noqa: F403
from erl_sb3.domains.mopbs.envs import __all__  # noqa: F401
from erl_sb3.utils.imports import alias_package

alias_package(__name__, "erl_sb3.domains.mopbs.envs")
