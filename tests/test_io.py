"""Run files are written atomically (a failed write leaves the old file and no temp file behind), and
a best-so-far curve is scored by one rule."""

import pickle

import numpy as np
import pytest
import torch

from erl_sb3.utils.io import atomic_torch_save, atomic_write_bytes, curve_score


class Unpicklable:
    def __reduce__(self):
        raise RuntimeError("cannot pickle this")


def test_failed_save_keeps_the_old_file(tmp_path):
    path = tmp_path / "checkpoint.pt"
    atomic_torch_save({"generation": 1}, path)
    with pytest.raises(RuntimeError, match="cannot pickle"):
        atomic_torch_save({"generation": 2, "bad": Unpicklable()}, path)
    assert torch.load(path, weights_only=False) == {"generation": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.pt"]


def test_torch_save_stores_bytes_raw(tmp_path):
    """Protocol 4 writes a pickled buffer's bytes as they are (protocol 2 would inflate them as text)."""
    blob = bytes(range(256)) * 4096  # 1 MiB, half of it non-ASCII
    path = atomic_torch_save({"replay_buffer": blob}, tmp_path / "c.pt")
    assert torch.load(path, weights_only=False)["replay_buffer"] == blob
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
