"""Fingerprints of the code a step runs, so that cache keys follow the code.

A step's fingerprint (:func:`step_code_fingerprint`) covers

- the source of its function, of the helper functions and module-level constants of the
  same module that the function uses (transitively), and
- every odofuse module the function imports (module-level imports it uses, and the imports
  inside its body), each with the odofuse modules *that* module imports, transitively
  (whole-module granularity: a module's source, all its imports, module-level or local),
- the installed versions of the numeric libraries anywhere in that closure that shape
  results (numpy, scipy, OpenCV, filterpy, gtsam, numba).

Editing ``odofuse/fusion/joint/run.py`` therefore changes the fusion step's key (and so its
dependants' keys) but not the vo step's. Sources are parsed with :mod:`ast`, never
executed. Like redun's task hashing and joblib.Memory's code check, a change to comments or
formatting of a covered module counts as a change (safe, if conservative).

Parsing every module takes about 0.3 s, once per process. The fingerprints are a function of
the project's source files and the numeric libraries' versions only, which
:func:`project_digest` hashes in a few milliseconds; the runner
(:func:`odofuse.pipeline.runner.code_fingerprints`) keeps them in the cache under that
digest, so a warm run or a sweep job whose code did not change parses nothing.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.metadata
import importlib.util
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

__all__ = ["NUMERIC_LIBRARIES", "library_versions", "module_closure", "module_fingerprint",
           "project_digest", "step_code_fingerprint"]

NUMERIC_LIBRARIES = ("numpy", "scipy", "cv2", "filterpy", "gtsam", "numba")
"""Top-level import names whose versions enter a key when the step's code imports them
(numba: the particle filter's compiled kernels, imported lazily by ``odofuse.fusion.pf``;
``numba==absent`` when it is not installed, so a key also says which backend ran)."""

_PROJECT = ("odofuse",)


@dataclass(frozen=True)
class _Module:
    name: str
    source: str
    tree: ast.Module
    digest: str


@functools.cache
def _load(name: str) -> _Module | None:
    """The parsed source of project module ``name``; None when it has no Python source or
    is not a project module (third-party modules are never looked up: only their version
    counts)."""
    path = _source_path(name)
    if path is None:
        return None
    source = path.read_text(encoding="utf-8")
    return _Module(name, source, ast.parse(source), hashlib.sha256(source.encode()).hexdigest())


@functools.cache
def _source_path(name: str) -> Path | None:
    """``<pkg>/a/b.py`` or ``<pkg>/a/b/__init__.py`` of project module ``name`` (found on
    disk beside the imported top-level package: nothing is imported)."""
    top, *rest = name.split(".")
    if top not in _PROJECT:
        return None
    spec = importlib.util.find_spec(top)
    if spec is None or not spec.submodule_search_locations:
        return None
    base = Path(next(iter(spec.submodule_search_locations))).joinpath(*rest)
    for candidate in (base.with_suffix(".py") if rest else None, base / "__init__.py"):
        if candidate is not None and candidate.is_file():
            return candidate
    return None


def _is_package(name: str) -> bool:
    path = _source_path(name)
    return path is not None and path.name == "__init__.py"


def _resolve(module: str, node: ast.ImportFrom) -> str:
    """The absolute module of ``from X import ...`` written in ``module``."""
    if not node.level:
        return node.module or ""
    base = module.split(".")
    if not _is_package(module):
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports_of(module: str, nodes: list[ast.AST]) -> dict[str, str]:
    """``{bound name: module}`` of the import statements among ``nodes`` (any depth).

    ``from pkg import sub`` binds ``sub`` to ``pkg.sub`` when that is a module, else to
    ``pkg`` (an attribute of it).
    """
    out: dict[str, str] = {}
    for top in nodes:
        for node in _import_statements(top):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    bound = alias.asname or alias.name.split(".")[0]
                    out[bound] = alias.name if alias.asname else alias.name.split(".")[0]
                    out[f"\0{alias.name}"] = alias.name  # the imported module itself
            elif isinstance(node, ast.ImportFrom):
                src = _resolve(module, node)
                for alias in node.names:
                    sub = f"{src}.{alias.name}"
                    target = sub if _project(src) and _load(sub) is not None else src
                    out[alias.asname or alias.name] = target
    return out


def _import_statements(top: ast.AST) -> Iterator[ast.AST]:
    """The import statements in ``top`` at any depth, as :func:`ast.walk` finds them, but
    visiting statements only: an import is a statement, so it is never inside an
    expression, and the expressions are most of a module's nodes."""
    todo = [top]
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
            continue
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            children = getattr(node, field, None)
            if isinstance(children, list):
                todo.extend(reversed(children))


def _project(name: str) -> bool:
    return name.split(".")[0] in _PROJECT


@functools.cache
def _all_imports(name: str) -> tuple[str, ...]:
    """Modules imported anywhere in project module ``name`` (module-level or local)."""
    mod = _load(name)
    return tuple(sorted(set(_imports_of(name, [mod.tree]).values()))) if mod else ()


@functools.cache
def _module_level_imports(name: str) -> dict[str, str]:
    mod = _load(name)
    return _imports_of(name, [n for n in mod.tree.body
                              if isinstance(n, (ast.Import, ast.ImportFrom))]) if mod else {}


@functools.cache
def module_closure(name: str) -> frozenset[str]:
    """Every project module ``name`` imports (module-level or local), transitively, and it."""
    seen: set[str] = set()
    todo = [name]
    while todo:
        cur = todo.pop()
        if cur in seen or _load(cur) is None:
            continue
        seen.add(cur)
        for target in _all_imports(cur):
            if _project(target) and target not in seen:
                todo.append(target)
    return frozenset(seen)


def _third_party(modules: frozenset[str]) -> set[str]:
    """Top-level names of the non-project modules imported anywhere in ``modules``."""
    tops: set[str] = set()
    for name in modules:
        for target in _all_imports(name):
            if target and not _project(target):
                tops.add(target.split(".")[0])
    return tops


_DISTRIBUTIONS = {
    "numpy": ("numpy",),
    "scipy": ("scipy",),
    "cv2": ("opencv-python-headless", "opencv-python", "opencv-contrib-python-headless",
            "opencv-contrib-python"),
    "filterpy": ("filterpy",),
    "gtsam": ("gtsam",),
}


@functools.cache
def _version(top: str) -> str:
    for dist in _DISTRIBUTIONS.get(top, (top,)):
        try:
            return f"{dist}=={importlib.metadata.version(dist)}"
        except importlib.metadata.PackageNotFoundError:
            continue
    return f"{top}==absent"


def library_versions(modules: frozenset[str]) -> dict[str, str]:
    """``{import name: "distribution==version"}`` of the numeric libraries ``modules`` use."""
    return {top: _version(top) for top in sorted(_third_party(modules) & set(NUMERIC_LIBRARIES))}


def _top_level_defs(tree: ast.Module) -> dict[str, ast.AST]:
    """Module-level functions, classes and assigned names -> their statement."""
    defs: dict[str, ast.AST] = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defs[node.name] = node
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                for n in ast.walk(t):
                    if isinstance(n, ast.Name):
                        defs[n.id] = node
    return defs


def _code_parts(node: ast.AST) -> list[ast.AST]:
    """The parts of a definition that run: body, decorators and default values (not the
    annotations, which only name types)."""
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
        return [*node.body, *node.decorator_list, *node.args.defaults,
                *(d for d in node.args.kw_defaults if d is not None)]
    if isinstance(node, ast.ClassDef):
        return [*node.body, *node.decorator_list, *node.bases]
    if isinstance(node, ast.AnnAssign):
        return [node.value] if node.value is not None else []
    return [node]


def _function_parts(module: str, function: str) -> tuple[list[str], set[str]]:
    """(sources of the function and the same-module defs it uses, project modules it uses)."""
    mod = _load(module)
    if mod is None:
        return [f"{module}:{function}:no-source"], set()
    defs = _top_level_defs(mod.tree)
    module_imports = _module_level_imports(module)
    lines = mod.source.splitlines()
    if function not in defs:
        return [f"{module}:{function}:missing"], set()
    sources: list[str] = []
    modules: set[str] = set()
    done: set[str] = set()
    todo = [function]
    while todo:
        name = todo.pop()
        if name in done:
            continue
        done.add(name)
        node = defs[name]
        sources.append("\n".join(lines[node.lineno - 1:node.end_lineno]))
        parts = _code_parts(node)
        local = _imports_of(module, [n for part in parts for n in ast.walk(part)
                                     if isinstance(n, (ast.Import, ast.ImportFrom))])
        modules.update(t for t in local.values() if _project(t))
        for n in (n for part in parts for n in ast.walk(part)):
            if isinstance(n, ast.Name):
                if n.id in defs and n.id not in done:
                    todo.append(n.id)
                elif n.id in module_imports and _project(module_imports[n.id]):
                    modules.add(module_imports[n.id])
    return sources, modules


@functools.cache
def module_fingerprint(name: str) -> str:
    """sha256 of module ``name``, the project modules it imports (transitively) and the
    versions of the numeric libraries among their imports."""
    closure = module_closure(name)
    h = hashlib.sha256()
    for m in sorted(closure):
        h.update(f"{m}={_load(m).digest}\0".encode())
    for top, version in library_versions(closure).items():
        h.update(f"{top}:{version}\0".encode())
    return h.hexdigest()


@functools.cache
def step_code_fingerprint(fn: str) -> str:
    """sha256 of the code behind step function ``"module:function"`` (module docstring).

    Cached per process: a running process's code does not change under it.
    """
    module, _, function = fn.partition(":")
    sources, modules = _function_parts(module, function)
    closure: set[str] = set()
    for m in modules:
        closure |= module_closure(m)
    h = hashlib.sha256()
    for src in sources:
        h.update(src.encode() + b"\0")
    for m in sorted(closure):
        h.update(f"{m}={_load(m).digest}\0".encode())
    own = frozenset(closure | {module})
    for top, version in library_versions(own).items():
        h.update(f"{top}:{version}\0".encode())
    return h.hexdigest()


@functools.cache
def project_digest() -> str:
    """sha256 of everything the fingerprints here are computed from: every project source
    file (its path in the package and its bytes) and the installed version of every numeric
    library. Equal digests give equal fingerprints, so a process can take them from a store
    instead of parsing the sources again (about 0.3 s; the runner keeps them in the cache).

    Reads the files and hashes them; nothing is parsed (a few milliseconds).
    """
    h = hashlib.sha256()
    for top in _PROJECT:
        spec = importlib.util.find_spec(top)
        if spec is None or not spec.submodule_search_locations:
            h.update(f"{top}:absent\0".encode())
            continue
        base = Path(next(iter(spec.submodule_search_locations)))
        for path in sorted(base.rglob("*.py")):
            h.update(f"{top}/{path.relative_to(base).as_posix()}\0".encode())
            h.update(hashlib.sha256(path.read_bytes()).digest())
    for top in NUMERIC_LIBRARIES:
        h.update(f"{top}:{_version(top)}\0".encode())
    return h.hexdigest()
