# pre-commit hooks for contributors: `pip install pre-commit && pre-commit install` (once per clone).
# The same checks run in CI (.ci/run): ruff with the project's configuration in pyproject.toml, then mypy on the
# core modules (pyproject's [tool.mypy] files); a few hygiene checks on every file.
repos:
  - repo: https://github.com/pre-commit/pre-commit-hooks
    rev: v5.0.0
    hooks:
      - id: check-yaml
      - id: check-toml
      - id: end-of-file-fixer
        exclude: ^(leaderboards/|tests/fixtures/)
      - id: trailing-whitespace
        exclude: ^(leaderboards/|tests/fixtures/)
      - id: check-added-large-files
        args: ["--maxkb=2048"]
        exclude: ^mot_bench/models/
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.6.9
    hooks:
      - id: ruff
  - repo: local
    hooks:
      - id: mypy
        name: mypy (core modules, pyproject's [tool.mypy])
        entry: mypy
        language: system  # the project's own environment: mypy needs numpy, torch and gymnasium installed
        pass_filenames: false
        files: ^mot_bench/(envs/|metrics/|tracker\.py|plugins\.py|runner\.py)
        types: [python]
