"""Walks the declared DAG: computes keys, serves cache hits, runs misses, records timing.

The runner, not the step, loads inputs, computes the key, checks the cache, writes
atomically and records what happened (``steps.json``).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from odofuse.errors import CacheError
from odofuse.pipeline.cache import Cache, step_key
from odofuse.pipeline.codehash import project_digest, step_code_fingerprint
from odofuse.pipeline.dag import Dag, import_target
from odofuse.pipeline.progress import NullBar

__all__ = ["StepRecord", "StepContext", "code_fingerprints", "run_dag", "select"]

CODE_STEP = "codehash"
"""The cache folder of the stored code fingerprints (:func:`code_fingerprints`)."""

log = logging.getLogger(__name__)


@dataclass
class StepRecord:
    """What happened to one step in one run (a row of ``steps.json``)."""

    step: str
    key: str | None
    cache: str  # "hit", "miss" or "uncached"
    seconds: float
    version: int | str

    def as_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class StepContext:
    """Side channels a step may use; nothing here changes its result."""

    progress: Callable[..., Any] = field(default=lambda desc, total, unit="frame": NullBar())
    log: logging.Logger = field(default=log)


def select(cfg: Mapping[str, Any], dotted: str) -> Any:
    """The value at ``dotted`` (``"paths.cache_dir"``) of a plain nested dict."""
    node: Any = cfg
    for part in dotted.split("."):
        node = node[part]
    return node


def code_fingerprints(cache: Cache, fns: Iterable[str], store: bool = True) -> dict[str, str]:
    """``{"module:function": step_code_fingerprint}`` of the step functions ``fns``.

    Parsing the sources takes about 0.3 s a process. The result depends only on the
    sources and the numeric libraries' versions (:func:`project_digest`), so it is kept in
    the cache under a key made of that digest and the function names: a process whose code
    is unchanged reads it back, and any edit or upgrade makes a new key. ``store``: False
    to read only (``mode=report``).
    """
    names = sorted(set(fns))
    key = step_key(CODE_STEP, 1, {"functions": names}, {}, "", project_digest())
    hit = cache.load(CODE_STEP, key)
    if hit is not None and isinstance(hit[0], dict) and sorted(hit[0]) == names:
        return dict(hit[0])
    prints = {fn: step_code_fingerprint(fn) for fn in names}
    if store:
        try:
            cache.store(CODE_STEP, key, prints, meta={"project_digest": project_digest()})
        except OSError as exc:  # a read-only cache still runs, parsing every time
            log.debug("code fingerprints not stored in %s: %s", cache.root, exc)
    return prints


def _run_variant(dag: Dag, var: Any, cfg: Mapping[str, Any], sub: Mapping[str, Any],
                 cache: Cache, ctx: StepContext, compute: bool,
                 on_call: Callable[[str], None] | None
                 ) -> tuple[dict[str, dict[str, Any]], str]:
    """``({drive name: {step: artefact}}, key)`` of a declared variant input."""
    import hashlib

    from odofuse.pipeline.cache import canonical_json

    make = import_target(var.config, f"variants.{var.name}")
    sensors = cfg["sensors"]["use"]
    out, parts = {}, []
    for name in select(sub, var.over):  # the drive list is part of the step's config
        vcfg = make(cfg, str(name))
        wanted = [s for s in var.steps if dag.allowed(s, sensors)]
        arts, recs = run_dag(dag, vcfg, cache, sensors, wanted, ctx=ctx, compute=compute,
                             on_call=on_call)
        out[arts["dataset"].name] = arts
        parts.append([str(name), {r.step: r.key for r in recs}])
    return out, hashlib.sha256(canonical_json(parts).encode()).hexdigest()


def _subtree(cfg: Mapping[str, Any], keys: Iterable[str]) -> dict[str, Any]:
    return {k: select(cfg, k) for k in keys}


def run_dag(
    dag: Dag,
    cfg: Mapping[str, Any],
    cache: Cache,
    sensors: Iterable[str],
    wanted: Iterable[str],
    ctx: StepContext | None = None,
    compute: bool = True,
    on_call: Callable[[str], None] | None = None,
) -> tuple[dict[str, Any], list[StepRecord]]:
    """Run (or fetch) every step ``wanted`` needs under ``sensors``.

    Parameters
    ----------
    cfg : the resolved config as plain containers.
    compute : False for ``mode=report``: a cache miss is an error, nothing is computed.
    on_call : called with the step name each time a step function actually executes
        (a call counter for tests).

    Returns
    -------
    ``(artefacts by step name, records in run order)``; pruned optional inputs are None.
    """
    ctx = ctx or StepContext()
    results: dict[str, Any] = {}
    keys: dict[str, str] = {}
    records: list[StepRecord] = []
    fingerprint = ""
    active = dag.active(sensors, wanted)
    # one bar over the steps (every step shows while it runs; vo adds its own frame bar)
    bar = ctx.progress("odofuse", len(active), unit="step") if compute else NullBar()
    codes = code_fingerprints(cache, (dag.steps[n].fn for n in active), store=compute)
    try:
        _run_steps(dag, cfg, cache, active, ctx, compute, on_call, bar, results, keys,
                   records, fingerprint, codes)
    finally:
        bar.close()
    return results, records


def _run_steps(dag: Dag, cfg: Mapping[str, Any], cache: Cache, active: list[str],
               ctx: StepContext, compute: bool, on_call: Callable[[str], None] | None,
               bar: Any, results: dict[str, Any], keys: dict[str, str],
               records: list[StepRecord], fingerprint: str, codes: Mapping[str, str]) -> None:
    for name in active:
        bar.set_description_str(f"odofuse: {name}")
        spec = dag.steps[name]
        sub = _subtree(cfg, spec.config)
        key_sub = spec.key_config(sub)
        inputs = {dep: results.get(dep) for dep in spec.inputs}
        for var in spec.variants:
            inputs[var.name], keys[var.name] = _run_variant(dag, var, cfg, sub, cache, ctx,
                                                            compute, on_call)
        t0 = time.perf_counter()
        code = codes[spec.fn]
        if not spec.cache:
            # cheap or lazy steps (the dataset reader, the on-demand depth source): run every
            # time; their key still chains into their dependants' keys
            results[name] = spec.function()(**inputs, cfg=sub, ctx=ctx)
            fingerprint = getattr(results[name], "fingerprint", fingerprint) or fingerprint
            keys[name] = step_key(name, spec.version, key_sub,
                                  {d: keys[d] for d in spec.inputs if d in keys}, fingerprint,
                                  code)
            records.append(StepRecord(name, keys[name], "uncached", time.perf_counter() - t0,
                                      spec.version))
            bar.update(1)
            continue
        input_keys = {d: keys[d] for d in (*spec.inputs, *(v.name for v in spec.variants))
                      if d in keys}
        key = step_key(name, spec.version, key_sub, input_keys, fingerprint, code)
        keys[name] = key
        hit = cache.load(name, key)
        if hit is None and not compute:
            raise CacheError(f"step {name} (key {key[:12]}) is not in the cache "
                             f"{cache.root}: run the pipeline first")
        if hit is None:
            with cache.computing(name, key):
                hit = cache.load(name, key)  # a concurrent job may have just computed it
                if hit is None:
                    if on_call:
                        on_call(name)
                    log.info("running step %s", name)
                    artefact = spec.function()(**inputs, cfg=sub, ctx=ctx)
                    cache.store(name, key, artefact, compress=spec.compress, meta={
                        "version": spec.version, "code": code, "config": key_sub,
                        "inputs": input_keys,
                        "data_fingerprint": fingerprint,
                        "seconds": time.perf_counter() - t0})
                    results[name] = artefact
                    status = "miss"
        if hit is not None:
            results[name] = hit[0]
            status = "hit"
        records.append(StepRecord(name, key, status, time.perf_counter() - t0, spec.version))
        bar.update(1)
