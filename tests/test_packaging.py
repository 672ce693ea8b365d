"""The wheel carries configs/, tuning/ and the built-in rewards' entry points."""

import subprocess
import sys
import zipfile

import pytest


def test_wheel_ships_configs_tuning_and_reward_entry_points(tmp_path):
    pytest.importorskip("setuptools", minversion="69")
    pytest.importorskip("wheel")
    root = __file__.rsplit("/tests/", 1)[0]
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path), root], check=True, capture_output=True)  # fmt: skip
    (wheel,) = tmp_path.glob("erl_sb3-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        entry_points = z.read(next(n for n in names if n.endswith("entry_points.txt"))).decode()
    for path in ("erl_sb3/configs/train.yaml", "erl_sb3/configs/scenario/paper.yaml",
                 "erl_sb3/configs/reward/l1.yaml", "erl_sb3/configs/experiment/paper.yaml",
                 "erl_sb3/tuning/l1.yaml", "erl_sb3/rewards/builtin.py", "erl_sb3/merl/merl.py"):  # fmt: skip
        assert path in names, path
    assert "[erl_sb3.rewards]" in entry_points
    for name in ("l1", "l2", "none", "global", "difference"):
        assert f"{name} = erl_sb3.rewards.builtin:" in entry_points
