"""Run files are written atomically (a failed write leaves the old file and no temp file behind), and
a best-so-far curve is scored by one rule."""

import pickle

import numpy as np
import pytest
import torch

from erl_sb3.merl.checkpoint import bytes_tensor, write_checkpoint
from erl_sb3.utils.io import atomic_write_bytes, curve_score


class Unpicklable:
    def __reduce__(self):
        raise RuntimeError("cannot pickle this")


def test_failed_save_keeps_the_old_file(tmp_path):
    path = tmp_path / "checkpoint.pt"
    write_checkpoint({"generation": 1}, path)
    with pytest.raises(RuntimeError, match="cannot pickle"):
        write_checkpoint({"generation": 2, "bad": Unpicklable()}, path)
    assert torch.load(path, weights_only=True) == {"generation": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.pt"]


def test_a_checkpoint_stores_bytes_raw_and_reads_back_as_data(tmp_path):
    """Bytes go in as a uint8 tensor (protocol 2 would inflate ``bytes`` as text), and the file loads
    with ``weights_only=True``."""
    blob = bytes(range(256)) * 4096  # 1 MiB, half of it non-ASCII
    path = write_checkpoint({"model": bytes_tensor(blob)}, tmp_path / "c.pt")
    assert bytes(torch.load(path, weights_only=True)["model"].numpy()) == blob
    assert path.stat().st_size < 1.05 * len(blob)


def test_write_bytes_replaces(tmp_path):
    path = atomic_write_bytes(tmp_path / "sub" / "x.bin", b"old")
    atomic_write_bytes(path, pickle.dumps([1, 2]))
    assert pickle.loads(path.read_bytes()) == [1, 2]


def test_curve_score():
    curve = np.array([4.0, 6.0, 6.0, 8.0])
    assert curve_score(curve) == 8.0
    assert curve_score(curve, "mean") == 6.0
    with pytest.raises(ValueError, match=r"objective='area' is invalid: choose from \['final', 'mean'\]"):
        curve_score(curve, "area")
