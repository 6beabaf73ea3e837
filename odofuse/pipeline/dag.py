"""The step DAG, read from a declaration file (``pipelines/odometry.yaml``).

Steps are plain functions; this module only knows their names, inputs, config subtrees,
versions and sensor requirements, and computes which of them a sensor set needs.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from odofuse._resources import pipelines_dir
from odofuse.errors import ConfigError

__all__ = ["StepSpec", "Variant", "Dag", "load_dag", "import_target", "PIPELINES_DIR"]

PIPELINES_DIR = pipelines_dir()


@dataclass(frozen=True)
class Variant:
    """A declared input made of upstream steps run on other drives.

    For each name in the config list at ``over`` (``calibration.sequences``), ``config``
    (``"module:function"``, ``(run config, name) -> config``) makes that drive's config and
    the runner runs ``steps`` on it (through the cache, pruned by the sensor set). The step
    receives ``{drive name: {step: artefact}}`` as input ``name``.
    """

    name: str
    over: str
    steps: tuple[str, ...]
    config: str


@dataclass(frozen=True)
class StepSpec:
    """One declared step. ``inputs`` are step names; ``optional`` the subset that may be None."""

    name: str
    fn: str
    inputs: tuple[str, ...]
    optional: tuple[str, ...]
    config: tuple[str, ...]
    version: int | str = 0  # a manual override only: the code fingerprints invalidate
    requires: tuple[str, ...] = ()
    cache: bool = True
    compress: bool = False
    params: tuple[tuple[str, str], ...] = ()  # (config key, "module:ParamsClass|function")
    key: str | None = None  # "module:function": config -> what the cache key covers
    variants: tuple[Variant, ...] = ()  # inputs made of the same steps on other drives

    def function(self) -> Callable[..., Any]:
        module, _, attr = self.fn.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise ConfigError(f"step {self.name}: cannot import {self.fn}: {exc}") from exc

    def param_classes(self) -> list[tuple[str, Any]]:
        """``(config key, parameter dataclass or validating function)`` of each settings
        subtree the step validates."""
        return [(key, self._import(target, f"params {key}")) for key, target in self.params]

    def key_config(self, sub: dict[str, Any]) -> Any:
        """What the step's cache key covers of its config ``sub`` (``key:``, else ``sub``),
        never its ``runtime.*`` keys: they say how a step runs (threads, progress bars),
        and a step must give the same result for any of their values."""
        sub = {k: v for k, v in sub.items() if not k.startswith("runtime.")}
        return self._import(self.key, "key")(sub) if self.key else sub

    def _import(self, target: str, what: str) -> Any:
        return import_target(target, f"step {self.name}: {what}")


def import_target(target: str, what: str) -> Any:
    """The object at ``"module:attr"``; ConfigError naming ``what`` when it cannot import."""
    module, _, attr = target.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"{what}: cannot import {target}: {exc}") from exc


@dataclass(frozen=True)
class Dag:
    steps: dict[str, StepSpec]

    def order(self) -> list[str]:
        """Topological order (declaration order where free)."""
        done: list[str] = []
        visiting: set[str] = set()

        def visit(name: str) -> None:
            if name in done:
                return
            if name in visiting:
                raise ConfigError(f"pipeline: cycle through step {name}")
            visiting.add(name)
            for dep in self.steps[name].inputs:
                visit(dep)
            visiting.discard(name)
            done.append(name)

        for name in self.steps:
            visit(name)
        return done

    def allowed(self, name: str, sensors: Iterable[str]) -> bool:
        """Whether step ``name`` may run under the sensor set (its ``requires`` is met)."""
        req = self.steps[name].requires
        return not req or bool(set(sensors) & set(req))

    def active(self, sensors: Iterable[str], wanted: Iterable[str]) -> list[str]:
        """Steps needed for ``wanted`` under the sensor set, in run order.

        A step whose ``requires`` is not met is pruned; a step that needs a pruned step as a
        mandatory input is an error.
        """
        sensors = set(sensors)
        allowed = {n for n in self.steps if self.allowed(n, sensors)}
        needed: set[str] = set()

        def need(name: str, by: str) -> None:
            if name not in self.steps:
                raise ConfigError(f"pipeline: unknown step {name!r} (needed by {by})")
            if name not in allowed:
                raise ConfigError(f"pipeline: step {by} needs {name}, which the sensor set "
                                  f"{sorted(sensors)} prunes")
            if name in needed:
                return
            needed.add(name)
            spec = self.steps[name]
            for dep in spec.inputs:
                if dep in spec.optional and dep not in allowed:
                    continue
                need(dep, name)

        for w in wanted:
            need(w, "the run")
        return [n for n in self.order() if n in needed]


def _variants(path: Path, step: str, raw: Any, config: list[str]) -> tuple[Variant, ...]:
    out = []
    for name, v in (raw or {}).items():
        if not isinstance(v, dict) or set(v) != {"over", "steps", "config"} or not any(
                v["over"] == c or str(v["over"]).startswith(c + ".") for c in config):
            raise ConfigError(f"{path}: step {step}: variants.{name} needs over (one of its "
                              "config keys), steps and config")
        out.append(Variant(str(name), str(v["over"]), tuple(map(str, v["steps"])),
                           str(v["config"])))
    return tuple(out)


def load_dag(path: Path | None = None) -> Dag:
    """Read a pipeline declaration; malformed entries raise ConfigError naming the step."""
    path = path or PIPELINES_DIR / "odometry.yaml"
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read the pipeline declaration: {exc}") from exc
    steps: dict[str, StepSpec] = {}
    known = {"fn", "inputs", "optional", "config", "version", "requires", "cache", "compress",
             "params", "key", "variants"}
    for name, raw in (doc or {}).get("steps", {}).items():
        unknown = set(raw) - known
        if unknown or "fn" not in raw:
            raise ConfigError(f"{path}: step {name}: needs fn; unknown keys "
                              f"{sorted(unknown)}")
        inputs = tuple(str(i) for i in raw.get("inputs", []))
        optional = tuple(str(i) for i in raw.get("optional", []))
        params = raw.get("params") or {}
        config = [str(c) for c in raw.get("config", [])]
        if not isinstance(params, dict) or not all(
                any(k == c or str(k).startswith(c + ".") for c in config) for k in params):
            raise ConfigError(f"{path}: step {name}: params must map keys of its config (or "
                              "below them) to parameter classes")
        if set(optional) - set(inputs):
            raise ConfigError(f"{path}: step {name}: optional {sorted(set(optional) - set(inputs))}"
                              " are not among its inputs")
        steps[name] = StepSpec(
            name=name,
            fn=raw["fn"],
            inputs=inputs,
            optional=optional,
            config=tuple(raw.get("config", [])),
            version=raw.get("version", 0),
            requires=tuple(raw.get("requires", [])),
            cache=bool(raw.get("cache", True)),
            compress=bool(raw.get("compress", False)),
            params=tuple((str(k), str(v)) for k, v in params.items()),
            key=str(raw["key"]) if raw.get("key") else None,
            variants=_variants(path, name, raw.get("variants") or {}, config),
        )
    for spec in steps.values():
        for dep in spec.inputs:
            if dep not in steps:
                raise ConfigError(f"{path}: step {spec.name}: unknown input {dep!r}")
    return Dag(steps)
