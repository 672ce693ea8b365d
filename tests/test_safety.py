"""Loading a run never runs its code: crafted checkpoints, replay buffers and policies are refused
(exit 2, or UnsafeFileError in Python) by every reader, and their payload never runs."""

import base64
import io
import json
import os
import shutil
import zipfile

import cloudpickle
import pytest
import torch
from test_experiment import tiny_experiment

from erl_sb3 import MERL
from erl_sb3.dqn.weights import UnsafeFileError, load_policy
from erl_sb3.evaluate import main as evaluate_main
from erl_sb3.experiment import run_experiment
from erl_sb3.merl.checkpoint import bytes_tensor
from erl_sb3.report import main as report_main
from erl_sb3.train import main as train_main

TINY = ["scenario=paper", "scenario.horizon=20", "ea.population_size=4", "ea.elites=1", "dqn.net_arch=[8]", "ea.init=default",
        "dqn.buffer_size=2000", "dqn.gradient_steps=2", "dqn.batch_size=16", "progress=false"]  # fmt: skip


class Payload:
    """What an attacker would put in a file: unpickling it creates ``marker``."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A finished two-generation run with a dense reward (so its checkpoint holds a replay buffer)."""
    root = tmp_path_factory.mktemp("runs")
    assert train_main([*TINY, "reward=l1", "generations=2", f"runs_dir={root}", "name=run"]) == 0
    return root / "run"


def copy_of(trained, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(trained, run_dir)
    return run_dir


def crafted_zip(data: bytes, where: str, payload: Payload) -> bytes:
    """The policy zip ``data`` with ``payload`` pickled into ``where``: a weights file, or a JSON entry
    of ``data`` as SB3 stores what JSON cannot hold (base64 cloudpickle)."""
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            content = src.read(name)
            if name == where:
                f = io.BytesIO()
                torch.save({"evil": payload}, f)
                content = f.getvalue()
            elif name == "data" and where.startswith("data:"):
                entries = json.loads(content)
                blob = base64.b64encode(cloudpickle.dumps(payload)).decode()
                entries[where[5:]] = {":type:": "<class 'dict'>", ":serialized:": blob}
                content = json.dumps(entries).encode()
            dst.writestr(name, content)
    return out.getvalue()


def craft_checkpoint(run_dir, part, marker):
    """Put a payload into ``part`` of ``run_dir``'s checkpoint: the file itself, its replay buffer,
    or the learner's zip inside it."""
    path = run_dir / "checkpoint.pt"
    ckpt = torch.load(path, weights_only=True)
    if part == "file":
        ckpt["evil"] = Payload(marker)
    elif part == "replay_buffer":
        ckpt["replay_buffer"]["rng"] = Payload(marker)
    else:
        ckpt["model"] = bytes_tensor(crafted_zip(bytes(ckpt["model"].numpy()), "policy.pth", Payload(marker)))
    torch.save(ckpt, path)


PARTS = ["file", "replay_buffer", "model"]


@pytest.mark.parametrize("part", PARTS)
def test_train_resume_refuses_a_crafted_checkpoint(trained, tmp_path, capsys, part):
    run_dir, marker = copy_of(trained, tmp_path), tmp_path / "pwned"
    craft_checkpoint(run_dir, part, marker)
    assert train_main([f"resume={run_dir}", "generations=3"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not marker.exists()


@pytest.mark.parametrize("part", PARTS)
def test_merl_load_refuses_a_crafted_checkpoint(trained, tmp_path, part):
    run_dir, marker = copy_of(trained, tmp_path), tmp_path / "pwned"
    craft_checkpoint(run_dir, part, marker)
    with pytest.raises(UnsafeFileError):
        MERL.load(run_dir, device="cpu")
    assert not marker.exists()


@pytest.mark.parametrize("where", ["policy.pth", "policy.optimizer.pth", "data:policy_kwargs"])
def test_evaluate_refuses_a_crafted_policy(trained, tmp_path, capsys, where):
    run_dir, marker = copy_of(trained, tmp_path), tmp_path / "pwned"
    policy = run_dir / "best_policy.zip"
    policy.write_bytes(crafted_zip(policy.read_bytes(), where, Payload(marker)))
    assert evaluate_main([str(run_dir), "episodes=2"]) == 2
    err = capsys.readouterr().err
    assert "best_policy.zip" in err and len(err.strip().splitlines()) == 1
    assert not marker.exists()


def test_a_pickled_entry_that_a_policy_does_not_need_is_never_read(trained, tmp_path):
    """SB3 pickles the policy class, spaces and schedules; they are rebuilt, so a payload there is
    never unpickled and the weights load."""
    marker = tmp_path / "pwned"
    data = (trained / "best_policy.zip").read_bytes()
    model = load_policy(crafted_zip(data, "data:policy_class", Payload(marker)))
    assert torch.equal(model.parameters_to_vector(), load_policy(data).parameters_to_vector())
    assert not marker.exists()


def test_report_refuses_a_crafted_policy_in_its_heldout_evaluation(tmp_path, capsys):
    cfg = tiny_experiment(tmp_path, "seeds=1", "methods={ea_only: {reward: none}}",
                          "evaluate={scenario: random, episodes: 3, seed: 99}")  # fmt: skip
    run_experiment(cfg)
    policy, marker = tmp_path / "paper" / "ea_only" / "seed_0" / "best_policy.zip", tmp_path / "pwned"
    policy.write_bytes(crafted_zip(policy.read_bytes(), "policy.pth", Payload(marker)))
    assert report_main([str(tmp_path / "paper")]) == 2
    err = capsys.readouterr().err
    assert "best_policy.zip" in err and "Traceback" not in err
    assert not marker.exists()


def test_the_policy_zip_stays_loadable_by_sb3_and_both_loaders_agree(trained):
    from erl_sb3 import MultiHeadDQN

    trusted = MultiHeadDQN.load(trained / "best_policy.zip")
    as_data = load_policy(trained / "best_policy.zip")
    assert torch.equal(trusted.parameters_to_vector(), as_data.parameters_to_vector())
    assert trusted.policy_kwargs == as_data.policy_kwargs and trusted.gamma == as_data.gamma


def with_entry(data: bytes, key: str, value) -> bytes:
    """The policy zip ``data`` with one JSON entry of its ``data`` set to ``value``."""
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            content = src.read(name)
            dst.writestr(name, json.dumps({**json.loads(content), key: value}) if name == "data" else content)
    return out.getvalue()


@pytest.mark.parametrize(
    ("key", "value"), [("compile", "yes"), ("loss", "l3"), ("replay_ratio", -1), ("double_q", "no")]
)
def test_a_policy_whose_td_settings_are_invalid_is_refused_naming_the_value(trained, key, value):
    data = with_entry((trained / "best_policy.zip").read_bytes(), key, value)
    with pytest.raises(UnsafeFileError, match=f"{key}={value!r}"):
        load_policy(data)
