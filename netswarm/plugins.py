"""Plug-ins: models a scenario names by ``kind``, built-in and third-party alike.

A *registry* maps a ``kind`` (the string a scenario file writes, ``kind = "bernoulli"``) to a
:class:`Plugin`: the pydantic model that validates the table's parameters and the function that builds
the working object from it. netswarm's own models are registered exactly as a third party's are; the
only difference is where the registration comes from:

* built-ins register themselves when their module is imported (``netswarm.radio.loss`` registers the
  loss models; the registry imports that module before its first lookup);
* an installed package registers through a Python entry point in the registry's group, whose name is the
  kind and whose object is a :class:`Plugin`::

      [project.entry-points."netswarm.loss"]
      log_distance = "my_models.loss:LOG_DISTANCE"

  so a plug-in installed in the environment is nameable in TOML, validated with the same one-line errors
  as a built-in (its own parameters included), and found by every Dask worker of that environment.
* a script or notebook can also call :meth:`Registry.register` directly (that process only).

The groups (:data:`GROUPS`):

* ``netswarm.loss``: a loss model in the ``radio.loss`` chain (ns-3's chained propagation-loss models),
  built as ``build(config, netswarm.radio.loss.LossContext)`` into a ``netswarm.radio.loss.LossModel``;
* ``netswarm.latency``: the ``radio.latency`` delay model, ``build(config,
  netswarm.radio.delay.LatencyContext)`` into a ``netswarm.radio.delay.DelayModel``;
* ``netswarm.controller``: the motion strategy of ``motion.controller`` (the paper's is ``paper``),
  ``build(config, netswarm.control.contract.ControllerContext)`` into a
  ``netswarm.control.contract.Controller``;
* ``netswarm.metric``: an extra metric of ``run.metrics``, ``build(config,
  netswarm.metrics.extra.MetricContext)`` into a ``netswarm.metrics.extra.MetricConsumer`` fed every
  control step's snapshot; its values join the run's result;
* ``netswarm.hello_field``: an extra HELLO field of ``radio.hello_fields``, ``build(config,
  netswarm.protocol.hello_fields.HelloFieldContext)`` into a ``HelloField`` whose per-robot values every
  HELLO carries into the neighbours' tables (``TableView.fields``).

Each context lives with the concept it serves, so this module imports nothing but the schema base and
the scenario schema can import it.
Which plug-in distributions are installed is part of every result's code fingerprint
(:mod:`netswarm.fingerprint`), so results of different plug-in versions are not mixed.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, Generic, TypeVar

from pydantic import ValidationError

from netswarm.schema import PluginConfig, format_validation_error

__all__ = ["CONTROLLERS", "GROUPS", "HELLO_FIELDS", "LATENCY_MODELS", "LOSS_MODELS", "METRICS", "Plugin",
           "PluginError", "Registry", "installed_plugins"]

B = TypeVar("B", bound=Callable[..., Any])


class PluginError(ValueError):
    """A plug-in that cannot be registered or loaded; ``str()`` is one line."""


@dataclass(frozen=True)
class Plugin(Generic[B]):
    """One kind: ``config`` validates its scenario table (a :class:`~netswarm.schema.PluginConfig`
    whose ``kind`` field is this kind), ``build`` makes the working object from a validated config and
    the registry's build context. ``origin`` says where it came from (``netswarm`` or ``dist version``);
    the registry fills it in."""

    config: type[PluginConfig]
    build: B
    origin: str = ""

    @property
    def kind(self) -> str:
        field = self.config.model_fields.get("kind")
        default = field.default if field is not None else None
        if not isinstance(default, str):
            raise PluginError(f"{self.config.__name__}: a plug-in config needs a 'kind' field with a "
                              "string default (its kind)")
        return default


class Registry(Generic[B]):
    """The kinds of one group. Lookups load the built-ins (by importing ``builtins``) and the group's
    entry points once, on first use, so that importing netswarm stays cheap and import-cycle free."""

    def __init__(self, group: str, what: str, builtins: str) -> None:
        self.group = group  # the entry-point group, e.g. "netswarm.loss"
        self.what = what  # how errors name one, e.g. "loss model"
        self._builtins = builtins
        self._plugins: dict[str, Plugin[B]] = {}
        self._loaded = False
        self._lock = threading.RLock()  # Dask workers may run several threads

    def register(self, plugin: Plugin[B], *, origin: str = "script", replace: bool = False) -> Plugin[B]:
        """Add ``plugin`` under its kind; a kind already taken is an error unless ``replace``."""
        kind = plugin.kind
        if not isinstance(plugin.config, type) or not issubclass(plugin.config, PluginConfig):
            raise PluginError(f"{self.group}: {kind}: config must subclass netswarm.schema.PluginConfig")
        if not callable(plugin.build):
            raise PluginError(f"{self.group}: {kind}: build must be callable")
        with self._lock:
            old = self._plugins.get(kind)
            if old is not None and not replace and old.config is not plugin.config:
                raise PluginError(f"{self.group}: the {self.what} kind {kind!r} is taken (by {old.origin})")
            entry = Plugin(plugin.config, plugin.build, plugin.origin or origin)
            self._plugins[kind] = entry
            return entry

    def _load(self) -> None:
        if self._loaded:
            return
        with self._lock:
            if self._loaded:
                return
            self._loaded = True  # set first: the built-in module registers through register()
            importlib.import_module(self._builtins)
            for ep in entry_points(group=self.group):
                try:
                    obj = ep.load()
                except Exception as err:
                    raise PluginError(f"{self.group}: cannot load plug-in {ep.name!r} ({ep.value}): "
                                      f"{type(err).__name__}: {err}") from None
                if not isinstance(obj, Plugin):
                    raise PluginError(f"{self.group}: entry point {ep.name!r} ({ep.value}) is not a "
                                      "netswarm.plugins.Plugin")
                if obj.kind != ep.name:
                    raise PluginError(f"{self.group}: entry point {ep.name!r} names kind {obj.kind!r}")
                dist = ep.dist
                origin = f"{dist.name} {dist.version}" if dist is not None else ep.value
                self.register(obj, origin=origin)

    def kinds(self) -> list[str]:
        self._load()
        return sorted(self._plugins)

    def get(self, kind: str) -> Plugin[B]:
        """The plug-in of ``kind``; a one-line error naming the known kinds otherwise."""
        self._load()
        plugin = self._plugins.get(kind)
        if plugin is None:
            raise PluginError(f"unknown {self.what} {kind!r} (known: {', '.join(self.kinds())}; a plug-in "
                              f"adds one through the {self.group!r} entry-point group)")
        return plugin

    def plugin_of(self, cfg: Any, where: str) -> Plugin[B]:
        """The plug-in that builds the validated config ``cfg``, or a one-line ``ValueError`` naming
        ``where`` (``radio.loss.0``): a config the registry does not know is never skipped."""
        kind = getattr(cfg, "kind", None)
        try:
            plugin = self.get(kind) if isinstance(kind, str) else None
        except PluginError as err:
            raise ValueError(f"{where}.kind: {err}") from None
        if plugin is None or not isinstance(cfg, plugin.config):
            raise ValueError(f"{where}.kind: unknown {self.what} {cfg!r}")
        return plugin

    def validate(self, value: Any) -> PluginConfig:
        """A scenario table (or an already validated config) as its kind's config model.

        Errors read as the built-in discriminated unions' did: ``kind: unknown ...`` or
        ``<kind>.<field>: <rule>``, which the scenario's error formatter prefixes with the table's place.
        """
        if isinstance(value, PluginConfig):
            kind = getattr(value, "kind", None)
            plugin = self.get(kind) if isinstance(kind, str) else None
            if plugin is not None and isinstance(value, plugin.config):
                return value
            raise ValueError(f"kind: a {type(value).__name__} is not a {self.what}")
        if not isinstance(value, Mapping):
            raise ValueError(f"kind: a {self.what} is a table with a kind, not {type(value).__name__}")
        kind = value.get("kind")
        if not isinstance(kind, str):
            raise ValueError(f"kind: required, one of {', '.join(self.kinds())}")
        try:
            plugin = self.get(kind)
        except PluginError as err:
            raise ValueError(f"kind: {err}") from None
        try:
            return plugin.config.model_validate(dict(value))
        except ValidationError as err:
            raise ValueError(format_validation_error(err, prefix=kind)) from None


# Each registry names the module whose import registers its built-ins.
LOSS_MODELS: Registry[Callable[..., Any]] = Registry("netswarm.loss", "loss model", "netswarm.radio.loss")
LATENCY_MODELS: Registry[Callable[..., Any]] = Registry("netswarm.latency", "latency model",
                                                        "netswarm.radio.delay")
CONTROLLERS: Registry[Callable[..., Any]] = Registry("netswarm.controller", "controller",
                                                     "netswarm.control.motion")
METRICS: Registry[Callable[..., Any]] = Registry("netswarm.metric", "metric", "netswarm.metrics.flocking")
HELLO_FIELDS: Registry[Callable[..., Any]] = Registry("netswarm.hello_field", "HELLO field",
                                                      "netswarm.protocol.hello_fields")
GROUPS = {r.group: r for r in (LOSS_MODELS, LATENCY_MODELS, CONTROLLERS, METRICS, HELLO_FIELDS)}


def installed_plugins() -> list[str]:
    """``dist version`` of every installed distribution with a netswarm entry point, sorted (read from
    package metadata, nothing imported): what the code fingerprint records."""
    found = set()
    for group in GROUPS:
        for ep in entry_points(group=group):
            if ep.dist is not None and ep.dist.name != "netswarm":
                found.add(f"{ep.dist.name} {ep.dist.version}")
    return sorted(found)
