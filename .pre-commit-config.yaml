# pre-commit hooks: `pip install pre-commit && pre-commit install`, then they run on each
# commit (`pre-commit run --all-files` runs them on the whole tree).
# The hooks run the tools of the project's environment (`pip install -e ".[test]"`), the
# versions CI uses, rather than copies pinned here.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check (lint)
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
        # manual: the tree is not ruff-formatted yet, and a first run rewrites most files;
        # run it with `pre-commit run --hook-stage manual ruff-format --all-files`
        stages: [manual]
      - id: mypy
        name: mypy (odofuse; strict on core/ and fusion/)
        entry: mypy
        language: system
        types_or: [python, pyi]
        files: ^odofuse/
        pass_filenames: false  # the whole package, as configured in pyproject.toml
        require_serial: true
