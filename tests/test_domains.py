"""The domain protocol: a user's own domain, written as the guide writes it, trains, saves and
loads; the registry refuses what is not a domain."""

import pytest
import torch

from erl_sb3.domains import Domain, DomainError, available_domains, make_domain, register_domain
from erl_sb3.domains import _registered as registered
from erl_sb3.dqn.weights import load_policy
from erl_sb3.merl import MERL


@pytest.fixture
def guide(doc_blocks, monkeypatch):
    """The guide's own-domain example, run; its registration undone afterwards."""
    monkeypatch.setattr("erl_sb3.domains._registered", dict(registered))
    blocks = doc_blocks("docs/guide/domains.md", "## Your own simulator")
    namespace = {}
    exec(compile(blocks[0], "domains.md", "exec"), namespace)
    return namespace


def test_a_users_domain_from_the_guide_learns_saves_and_loads(guide, tmp_path):
    merl, line = guide["merl"], guide["Line"]
    assert "line" in available_domains()
    start = -5.0  # where every agent stays put: the mean distance to goals drawn in [0, 10]
    assert float(merl.best_scores[0]) > start / 5  # the EA found agents that walk to their goals
    assert merl.env_steps % 20 == 0 and merl.env_steps > 15 * 20  # whole episodes: no agent ever ends early
    merl.save(tmp_path)
    again = MERL.load(tmp_path)
    assert isinstance(again.domain, line) and again.domain.spec() == merl.domain.spec()
    a, b = merl.generation(), again.generation()
    assert a["best_fitness"] == b["best_fitness"] and a["mean_fitness"] == b["mean_fitness"]
    merl.best_policy().save(tmp_path / "best.zip")
    policy = load_policy(tmp_path / "best.zip")  # the zip names its domain: its env is rebuilt
    assert torch.equal(policy.parameters_to_vector(), merl.best_vector.cpu())


def test_the_registry_refuses_what_is_not_a_named_domain():
    with pytest.raises(DomainError, match="not a Domain subclass"):
        register_domain(dict)
    with pytest.raises(DomainError, match="is built in"):
        register_domain(type("Mine", (Domain,), {"name": "vmas"}))
    with pytest.raises(DomainError, match="domain='nowhere' is unknown: choose one of .*mopbs"):
        make_domain({"domain": "nowhere"})
