"""Domains: the simulators MERL runs on, behind one protocol (:class:`~erl_sb3.domains.base.Domain`).

``mopbs`` (:mod:`erl_sb3.domains.mopbs`, the default) and ``vmas`` (:mod:`erl_sb3.domains.vmas`, the extra
``vmas``) are built in; :func:`make_domain` builds one from its name or saved :meth:`spec`. The
registry names each domain's class as ``module:Class`` and imports it only when asked, so that
the core (``ea/``, ``dqn/``, ``merl/``) depends on the protocol alone. A user's domain joins with
:func:`register_domain`, or with an entry point in the group ``erl_sb3.domains``.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from importlib.metadata import entry_points
from typing import Any

from erl_sb3.domains.base import Domain, DomainError

#: The built-in domains: name -> ``module:Class``, imported when asked for.
DOMAINS = {"mopbs": "erl_sb3.domains.mopbs.domain:MOPBSDomain", "vmas": "erl_sb3.domains.vmas:VMASDomain"}
#: The entry-point group a package registers its own domains in (name = "module:Class").
GROUP = "erl_sb3.domains"
_registered: dict[str, type[Domain]] = {}


def register_domain(cls: type[Domain]) -> type[Domain]:
    """Make ``cls`` a domain by its ``name`` in this process (a decorator), so that checkpoints and
    policy zips of it load; a package does it for every process with an entry point in
    :data:`GROUP`."""
    if not (isinstance(cls, type) and issubclass(cls, Domain)) or not cls.name:
        raise DomainError(f"{cls!r} is not a Domain subclass with a name")
    if cls.name in DOMAINS:
        raise DomainError(f"domain {cls.name!r} is built in: give yours another name")
    _registered[cls.name] = cls
    return cls


def available_domains() -> list[str]:
    """The built-in, registered and entry-point domains' names."""
    return sorted({*DOMAINS, *_registered, *(ep.name for ep in entry_points(group=GROUP))})


def domain_class(name: str) -> type[Domain]:
    """The class of the domain ``name``; an unknown one is an error naming the valid ones."""
    if name in _registered:
        return _registered[name]
    found = {ep.name: ep.value for ep in entry_points(group=GROUP)} | DOMAINS
    if name not in found:
        raise DomainError(f"domain={name!r} is unknown: choose one of {', '.join(available_domains())}")
    module, cls = found[name].split(":")
    return getattr(importlib.import_module(module), cls)


def make_domain(spec: Domain | Mapping[str, Any] | Any, device: str | Any = "cpu") -> Domain:
    """A domain from ``spec``: a domain (as it is), a mapping ``{"domain": name, **its settings}`` as
    :meth:`Domain.spec` writes it, or anything else MOP-BS takes as a scenario (a name, a mapping
    of its keys, a :class:`~erl_sb3.domains.mopbs.Scenario`)."""
    if isinstance(spec, Domain):
        return spec
    if isinstance(spec, Mapping) and "domain" in spec:
        settings = dict(spec)
        return domain_class(settings.pop("domain")).from_spec(settings, device=device)
    return domain_class("mopbs").from_spec({"scenario": spec}, device=device)


def saved_domain(settings: Mapping[str, Any]) -> dict[str, Any] | None:
    """The domain spec a policy zip or checkpoint's settings hold: ``domain_spec``, or MOP-BS's
    ``mopbs_scenario`` / ``scenario`` (all that files written before there were domains hold);
    None if neither."""
    if isinstance(settings.get("domain_spec"), Mapping):
        return dict(settings["domain_spec"])
    for key in ("mopbs_scenario", "scenario"):
        if isinstance(settings.get(key), Mapping):
            return {"domain": "mopbs", "scenario": dict(settings[key])}
    return None


def domain_record(domain: Domain, legacy_key: str) -> dict[str, Any]:
    """What a saved file records of ``domain``, the writing side of :func:`saved_domain`:
    ``domain_spec``, and MOP-BS's scenario also under ``legacy_key``, where erl_sb3 before domains
    reads it (``mopbs_scenario`` in a zip, ``scenario`` in a checkpoint's settings)."""
    spec = domain.spec()
    return {"domain_spec": spec, **({legacy_key: spec["scenario"]} if domain.name == "mopbs" else {})}


def tag_model(model: Any, domain: Domain) -> None:
    """Record ``domain`` on ``model``, so that every zip it saves knows its domain."""
    model.__dict__.update(domain_record(domain, "mopbs_scenario"))


__all__ = [
    "DOMAINS",
    "GROUP",
    "Domain",
    "DomainError",
    "available_domains",
    "domain_class",
    "domain_record",
    "make_domain",
    "register_domain",
    "saved_domain",
    "tag_model",
]
