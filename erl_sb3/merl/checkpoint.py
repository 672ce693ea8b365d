"""A run's ``checkpoint.pt``: tensors and plain values only, so that loading a run never runs code.

The file is read with ``torch.load(weights_only=True)``: torch refuses any pickled object that is
not a tensor, a number, a string or a plain container. Format 3 (this one) holds:

* the EA's state as tensors (population, scores, the best member, the EA's generator state);
* the counters, the global RNG states (torch's as a tensor, NumPy's as its keys and numbers);
* the learner as its SB3 zip (a uint8 tensor), read back as data by
  :func:`erl_sb3.dqn.weights.load_policy`, and its replay buffer's filled rows as tensors;
* the MERL settings (scenario, EA config, seed) and the reward, learner and variation as data
  (:func:`plugin_state`): their class's import path and their attributes, when those are plain.

Formats 1 and 2 (erl_sb3 before this one) pickled the replay buffer and the plugins. They are
refused with the command that converts them, ``python -m erl_sb3.convert RUN trust_pickle=true``,
which a user runs only on a run they trust.
"""

from __future__ import annotations

import importlib
import pickle
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from erl_sb3.dqn.weights import UnsafeFileError, why_refused
from erl_sb3.utils.io import atomic_open

CHECKPOINT = "checkpoint.pt"
#: The layout :meth:`MERL.save` writes; :func:`read_checkpoint` reads only this one.
CHECKPOINT_FORMAT = 3


def convert_hint(run_dir: Path) -> str:
    """How to convert a run's old checkpoint, for error messages."""
    return (
        f"if it is a run you trust, convert it with `python -m erl_sb3.convert {run_dir} trust_pickle=true`"
    )


def write_checkpoint(state: dict[str, Any], path: str | Path) -> Path:
    """``state`` written atomically with ``torch.save`` in the format ``weights_only`` reads (pickle
    protocol 2; torch's older non-zip layout, about 1.5x faster to write a full replay buffer)."""
    with atomic_open(path) as f:
        torch.save(state, f, _use_new_zipfile_serialization=False)
    return Path(path)


def read_checkpoint(path: Path) -> dict[str, Any]:
    """The checkpoint at ``path``, on the CPU. A missing, damaged or too new file is a ValueError
    that names it; one that holds pickled objects (an old format, or a file made to run code) is an
    :class:`UnsafeFileError` with the command that converts an old one."""
    if not path.exists():
        raise FileNotFoundError(f"{path}: no checkpoint there")
    try:
        with warnings.catch_warnings():  # torch warns about a pickle protocol it then refuses
            warnings.simplefilter("ignore", UserWarning)
            ckpt = torch.load(path, weights_only=True, map_location="cpu")
    except pickle.UnpicklingError as e:
        # torch names a refused class as a GLOBAL; opcode 149 frames pickle protocol 4, which
        # formats 1 and 2 used. Any other refusal is damage.
        if "GLOBAL" not in str(e) and "operand 149" not in str(e):
            raise _damaged(path, e) from e
        raise UnsafeFileError(
            f"{path} holds pickled Python objects, which erl_sb3 does not load (they could run code): it is "
            f"a checkpoint of erl_sb3 before format {CHECKPOINT_FORMAT}, or not one of erl_sb3's; "
            f"{convert_hint(path.parent)}"
        ) from None
    except Exception as e:  # torch raises RuntimeError or EOFError, by damage
        raise _damaged(path, e) from e
    if not isinstance(ckpt, dict) or "population" not in ckpt:
        raise ValueError(f"{path} is not an erl_sb3 checkpoint")
    found = ckpt.get("format", 1)
    if not isinstance(found, int):
        raise ValueError(f"{path} is not an erl_sb3 checkpoint (its format is {found!r})")
    if found > CHECKPOINT_FORMAT:
        raise ValueError(
            f"{path} has checkpoint format {found}, newer than this erl_sb3 reads ({CHECKPOINT_FORMAT}): "
            "upgrade erl_sb3"
        )
    if found < CHECKPOINT_FORMAT:
        raise UnsafeFileError(f"{path} has checkpoint format {found}; {convert_hint(path.parent)}")
    return ckpt


def _damaged(path: Path, e: Exception) -> ValueError:
    return ValueError(
        f"{path} cannot be read ({why_refused(e)}): it is damaged or not a checkpoint; "
        "restore it from a copy, or delete the run directory to start again"
    )


# --- values as data -----------------------------------------------------------------------------
def is_plain(value: Any) -> bool:
    """Whether ``value`` is a tensor, None, a bool, number or string, or a list, tuple or
    str-keyed dict of such: what ``torch.load(weights_only=True)`` reads back."""
    if value is None or isinstance(value, bool | int | float | str | torch.Tensor):
        return True
    if isinstance(value, list | tuple):
        return all(is_plain(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and is_plain(v) for k, v in value.items())
    return False


def plugin_state(obj: Any) -> dict[str, Any] | None:
    """A reward, learner or variation as data: ``{"class": "module:Qualname", "state": attributes}``;
    None when its class cannot be imported by that path (a class made inside a function) or an
    attribute is not plain (a lambda, say): such a plugin must be given again on load."""
    if obj is None:
        return None
    cls = type(obj)
    path = f"{cls.__module__}:{cls.__qualname__}"
    try:
        found = _import_class(path)
    except ImportError:
        return None
    state = dict(vars(obj))
    return {"class": path, "state": state} if found is cls and is_plain(state) else None


def plugin_from_state(data: dict[str, Any], base: type, what: str) -> Any:
    """The object :func:`plugin_state` described, as pickle would rebuild it (the class's
    ``__new__``, then its attributes); a class that is not a ``base`` subclass is refused."""
    try:
        cls = _import_class(data["class"])
    except ImportError as e:
        raise ValueError(f"the checkpoint's {what} {data['class']!r} cannot be imported: {e}") from e
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise UnsafeFileError(f"the checkpoint's {what} {data['class']!r} is not a {base.__name__} subclass")
    obj = cls.__new__(cls)
    obj.__dict__.update(data["state"])
    return obj


def _import_class(path: str) -> Any:
    module, _, qualname = path.partition(":")
    if "<locals>" in qualname:
        raise ImportError(f"{path} is local to a function")
    try:
        obj: Any = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as e:
        raise ImportError(f"cannot load {path!r}: {e}") from e
    return obj


def numpy_rng_state(state: tuple[Any, ...] | None = None) -> dict[str, Any]:
    """NumPy's global generator state (SB3 draws from it), or ``state`` in the form
    ``np.random.get_state()`` gives, as a tensor and numbers."""
    kind, keys, pos, has_gauss, gauss = state if state is not None else np.random.get_state()  # noqa: NPY002
    assert kind == "MT19937"
    return {"keys": torch.from_numpy(keys.astype(np.int64)), "pos": int(pos), "has_gauss": int(has_gauss),
            "cached_gaussian": float(gauss)}  # fmt: skip


def set_numpy_rng_state(state: dict[str, Any]) -> None:
    """Put back what :func:`numpy_rng_state` gave."""
    keys = state["keys"].numpy().astype(np.uint32)
    np.random.set_state(("MT19937", keys, state["pos"], state["has_gauss"], state["cached_gaussian"]))  # noqa: NPY002


def bytes_tensor(data: bytes) -> torch.Tensor:
    """``data`` as a uint8 tensor (stored raw; protocol 2 would write ``bytes`` as latin-1 text)."""
    return torch.frombuffer(bytearray(data), dtype=torch.uint8)
