"""Convert an old run's checkpoint to the current format: ``python -m erl_sb3.convert <run dir> trust_pickle=true``.

Checkpoints of erl_sb3 before format 3 pickled the replay buffer and the reward, learner and
variation objects, so reading one can run any code the file holds; today's erl_sb3 refuses them.
This command reads one such file once, with pickle, and writes it again as tensors and plain values
(the old file is kept beside it as checkpoint.pt.pickled). Run it only on a run you trust: your own,
or one whose source you know. trust_pickle=true says that you do.
"""

from __future__ import annotations

import pickle
import sys
from collections.abc import Sequence
from pathlib import Path

import torch

from erl_sb3.dqn import MultiAgentReplayBuffer
from erl_sb3.merl.checkpoint import (
    CHECKPOINT,
    CHECKPOINT_FORMAT,
    bytes_tensor,
    numpy_rng_state,
    plugin_state,
    write_checkpoint,
)
from erl_sb3.utils.cli import run_cli
from erl_sb3.utils.io import atomic_write_bytes

BACKUP = "checkpoint.pt.pickled"


def convert(run_dir: str | Path, trust_pickle: bool = False) -> Path:
    """Rewrite ``run_dir/checkpoint.pt`` (format 1 or 2) in format 3; the old file stays as
    ``checkpoint.pt.pickled``. Unpickles the old file, so it needs ``trust_pickle=True``."""
    path = Path(run_dir) / CHECKPOINT
    if not trust_pickle:
        raise ValueError(
            f"converting {path} unpickles it, which runs any code the file holds: "
            "pass trust_pickle=true if you trust the run"
        )
    if not path.exists():
        raise FileNotFoundError(f"{path}: no checkpoint there")
    old = torch.load(path, weights_only=False, map_location="cpu")  # the user trusts this file
    if not isinstance(old, dict) or "population" not in old:
        raise ValueError(f"{path} is not an erl_sb3 checkpoint")
    if old.get("format", 1) >= CHECKPOINT_FORMAT:
        raise ValueError(f"{path} has checkpoint format {old['format']} already: nothing to convert")
    buffer = old["replay_buffer"]
    settings = old.get("settings")
    new = {
        **old,
        "format": CHECKPOINT_FORMAT,
        "numpy_rng": numpy_rng_state(old["numpy_rng"]),
        "model": bytes_tensor(old["model"]),
        "replay_buffer": _buffer(pickle.loads(buffer)).state_dict() if buffer is not None else None,
        "settings": None
        if settings is None
        else {**settings, **{k: plugin_state(settings.get(k)) for k in ("reward", "learner", "variation")}},
    }
    atomic_write_bytes(path.with_name(BACKUP), path.read_bytes())
    return write_checkpoint(new, path)


def _buffer(obj: object) -> MultiAgentReplayBuffer:
    if not isinstance(obj, MultiAgentReplayBuffer):
        raise ValueError(
            f"the checkpoint's replay buffer is a {type(obj).__name__}, not a MultiAgentReplayBuffer"
        )
    return obj


def _parse(argv: list[str]) -> Path:
    flags = {"trust_pickle=true": True, "trust_pickle=false": False}
    dirs = [a for a in argv if a not in flags]
    if len(dirs) != 1:
        raise ValueError("usage: python -m erl_sb3.convert <run dir> trust_pickle=true")
    # Converting is quick and its failures (no trust given, no checkpoint, not one) are the user's.
    return convert(dirs[0], trust_pickle=any(flags.get(a, False) for a in argv))


def _run(path: Path) -> None:
    print(
        f"converted {path} to checkpoint format {CHECKPOINT_FORMAT}; the old file is {path.with_name(BACKUP)}"
    )


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(__doc__, argv, _parse, _run)


if __name__ == "__main__":
    sys.exit(main())
