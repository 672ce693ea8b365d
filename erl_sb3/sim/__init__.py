"""The MOP-BS simulator's old name: it is the ``mopbs`` domain's folder, :mod:`erl_sb3.domains.mopbs`,
now. ``erl_sb3.sim``'s names and modules (``erl_sb3.sim.core``, ...) are those of that folder."""

from erl_sb3.domains.mopbs import *  # noqa: F403
from erl_sb3.domains.mopbs import __all__  # noqa: F401
from erl_sb3.utils.imports import alias_package

alias_package(__name__, "erl_sb3.domains.mopbs")
