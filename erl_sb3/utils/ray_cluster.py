"""Connecting to Ray, one way for every part that uses it (experiment cells, sharded evaluation)."""

from __future__ import annotations

import os
from typing import Any

from erl_sb3.utils.errors import ConfigError


def connect(what: str) -> Any:
    """The ``ray`` module, connected: to the cluster at ``RAY_ADDRESS`` (or one ``ray start`` began
    on this machine), else to a new local instance. Ray 2.61 authenticates with a token: the
    driver reads it where ``ray start`` did (``~/.ray/auth_token``, ``RAY_AUTH_TOKEN`` or
    ``RAY_AUTH_TOKEN_PATH``). ``what`` names the setting that asked for Ray, for the error."""
    try:
        import ray
    except ImportError as e:
        raise ConfigError(f"{what} needs Ray: pip install 'erl-sb3[ray]'") from e
    if not ray.is_initialized():
        ray.init(address=os.environ.get("RAY_ADDRESS"), log_to_driver=False)
    return ray
