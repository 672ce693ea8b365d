"""Loading a :class:`MultiHeadDQN` or :class:`~erl_sb3.td3.MultiHeadTD3` zip as data: no entry of
the file is unpickled.

SB3's ``load`` unpickles (cloudpickle) every entry of a zip's ``data`` that JSON cannot hold: the
policy class, the spaces, the schedules. A zip from someone else can therefore run code when it
is loaded. :func:`load_policy` reads the same zip as data instead: the JSON entries as JSON, the
weights with ``torch.load(weights_only=True)`` (SB3's own reader), and rebuilds everything that
was pickled from the plain settings and the env: the policy is :class:`MultiHeadDQNPolicy` (or
:class:`~erl_sb3.td3.MultiHeadTD3Policy` where the env's actions are continuous), the spaces are
the env's (by default the scenario the zip names), the learning-rate and exploration schedules
are rebuilt from ``learning_rate`` and ``exploration_*``. A zip stays loadable by
``MultiHeadDQN.load`` for a user who trusts it.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any, BinaryIO

import torch
from gymnasium import spaces
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.utils import get_device

from erl_sb3.domains import make_domain, saved_domain
from erl_sb3.dqn.multihead_dqn import MultiHeadDQN
from erl_sb3.td3.multihead_td3 import MultiHeadTD3
from erl_sb3.utils.errors import ReportedError


class UnsafeFileError(ReportedError, ValueError):
    """A saved file that erl_sb3 refuses to read as data: it needs unpickling, or it is not one of
    erl_sb3's files."""


def zip_settings(source: str | Path | bytes | BinaryIO) -> dict[str, Any]:
    """The JSON entries of an SB3 zip's ``data``, with those SB3 pickled left out."""
    try:
        with zipfile.ZipFile(_file(source)) as archive:
            data = json.loads(archive.read("data").decode())
    except (zipfile.BadZipFile, KeyError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise UnsafeFileError(f"{_name(source)} is not an SB3 zip ({type(e).__name__}: {e})") from e
    if not isinstance(data, dict):
        raise UnsafeFileError(f"{_name(source)}: its data entry is not a JSON object")
    return {k: v for k, v in data.items() if not (isinstance(v, dict) and ":serialized:" in v)}


def load_policy(
    source: str | Path | bytes | BinaryIO, env: Any = None, device: str | torch.device = "auto"
) -> MultiHeadDQN | MultiHeadTD3:
    """The MultiHeadDQN, or MultiHeadTD3 on an env of continuous actions (:func:`model_class`), that
    ``source`` (a path, the zip's bytes or a file object) holds, read as data. ``env`` gives the
    spaces (and is the model's env); None builds the env of the domain saved in the zip (``domain_spec``, or MOP-BS's ``mopbs_scenario``). A zip whose network does not fit the env, or
    whose ``policy_kwargs`` were pickled (an activation class, say), is an :class:`UnsafeFileError`."""
    settings = zip_settings(source)
    if not isinstance(settings.get("policy_kwargs"), dict):
        raise UnsafeFileError(
            f"{_name(source)}: its policy_kwargs are missing or were pickled, so they cannot be read as data; "
            "if you trust the file, load it with MultiHeadDQN.load"
        )
    if env is None:
        spec = saved_domain(settings)
        if spec is None:
            raise UnsafeFileError(f"{_name(source)} names no domain: pass env= (an env of its domain)")
        try:
            env = make_domain(spec).make_env()
        except Exception as e:  # a spec is data too
            raise UnsafeFileError(
                f"{_name(source)}: its domain {spec} cannot be built ({type(e).__name__}: {e})"
            ) from e
    device = get_device(device)
    try:
        _, params, variables = load_from_zip_file(_file(source), device=device, load_data=False)
    except Exception as e:  # weights_only refuses pickled objects with an UnpicklingError
        raise UnsafeFileError(
            f"{_name(source)}: its weights cannot be read as data ({why_refused(e)})"
        ) from None
    model = model_class(env)("MlpPolicy", env, device=device, _init_setup_model=False)
    known = set(vars(model)) | {"mopbs_scenario", "domain_spec"}
    # As SB3's load: the saved attributes, less those that name the env or were pickled.
    model.__dict__.update({k: v for k, v in settings.items() if k in known and k not in _FROM_ENV})
    try:  # a file's settings and weights are data: any value can be wrong, and that is the file's fault
        model.check_settings()
        model._setup_model()
        model.set_parameters(params, exact_match=True, device=device)
    except Exception as e:
        raise UnsafeFileError(
            f"{_name(source)}: its settings and weights do not make a {type(model).__name__} on this env's spaces "
            f"({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})"
        ) from e
    for name, value in (variables or {}).items():
        setattr(model, name, value)
    return model


def model_class(env: Any) -> type[MultiHeadDQN] | type[MultiHeadTD3]:
    """The learner for ``env``'s joint actions: MultiHeadTD3 for continuous ones (a ``Box``), else MultiHeadDQN."""
    return MultiHeadTD3 if isinstance(env.action_space, spaces.Box) else MultiHeadDQN


#: Saved attributes that the env gives, not the file.
_FROM_ENV = {"n_envs", "_last_obs", "_last_original_obs", "_last_episode_starts"}


def why_refused(e: Exception) -> str:
    """One line for a ``torch.load(weights_only=True)`` error: the unpickler's own reason (torch
    wraps it in a paragraph of advice to load with ``weights_only=False``, which we never do)."""
    why = str(e).split("WeightsUnpickler error:")[-1].strip()
    return f"{type(e).__name__}: {why.splitlines()[0] if why else ''}"


def _file(source: str | Path | bytes | BinaryIO) -> str | Path | BinaryIO:
    if isinstance(source, bytes | bytearray):
        return io.BytesIO(source)
    if hasattr(source, "seek"):
        source.seek(0)
    return source


def _name(source: Any) -> str:
    return str(source) if isinstance(source, str | Path) else "the policy zip"
