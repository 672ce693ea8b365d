"""The wheel carries configs/, tuning/, the built-in rewards' entry points, its licence and types,
and, installed outside the repository, runs its console script."""

import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    pytest.importorskip("setuptools", minversion="77")
    pytest.importorskip("wheel")
    out = tmp_path_factory.mktemp("wheel")
    root = __file__.rsplit("/tests/", 1)[0]
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(out), root], check=True, capture_output=True)  # fmt: skip
    (path,) = out.glob("erl_sb3-*.whl")
    return path


def test_wheel_ships_configs_tuning_and_reward_entry_points(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        entry_points = z.read(next(n for n in names if n.endswith("entry_points.txt"))).decode()
        metadata = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    for path in ("erl_sb3/configs/train.yaml", "erl_sb3/configs/scenario/paper.yaml",
                 "erl_sb3/configs/reward/l1.yaml", "erl_sb3/configs/experiment/paper.yaml",
                 "erl_sb3/tuning/l1.yaml", "erl_sb3/rewards/builtin.py", "erl_sb3/merl/merl.py"):  # fmt: skip
        assert path in names, path
    assert "[erl_sb3.rewards]" in entry_points
    for name in ("l1", "l2", "none", "global", "difference", "events"):
        assert f"{name} = erl_sb3.rewards.builtin:" in entry_points
    assert "[console_scripts]" in entry_points and "erl-sb3 = erl_sb3.__main__:main" in entry_points
    assert "License-Expression: MIT" in metadata and "Classifier: Typing :: Typed" in metadata
    assert "erl_sb3/py.typed" in names and any(n.endswith("licenses/LICENSE") for n in names)
    root = Path(__file__).parents[1]
    for folder, _, files in os.walk(root / "erl_sb3"):  # every subpackage, erl_sb3.peers too
        if "__init__.py" in files:
            assert f"{Path(folder).relative_to(root).as_posix()}/__init__.py" in names, folder


@pytest.mark.slow
def test_the_installed_wheel_runs_its_console_script_outside_the_repository(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, system_site_packages=True, with_pip=False)  # the dependencies from this Python
    python, script = env_dir / "bin" / "python", env_dir / "bin" / "erl-sb3"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q", str(wheel)],
                   check=True, capture_output=True)  # fmt: skip
    work = tmp_path / "elsewhere"
    work.mkdir()

    def run(*args):
        return subprocess.run([str(script), *args], cwd=work, capture_output=True, text=True, timeout=300)

    where = subprocess.run([str(python), "-c", "import erl_sb3; print(erl_sb3.__file__)"], cwd=work,
                           capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert where.startswith(str(env_dir))  # the wheel's copy, not this checkout
    listed = run("rewards")
    assert listed.returncode == 0 and "\nl2: " in listed.stdout, listed.stderr
    trained = run("train", "ea.population_size=8", "ea.elites=2", "generations=2", "dqn.gradient_steps=1",
                  "dqn.batch_size=8", "progress=false", "name=wheel")  # fmt: skip
    assert trained.returncode == 0, trained.stderr
    assert (work / "runs" / "wheel" / "metrics.csv").exists() and (
        work / "runs" / "wheel" / "trajectory.png"
    ).exists()
    assert run("nope").returncode == 2
