#!/usr/bin/env bash
# Run lint and the suite against the NEWEST releases pyproject.toml allows (no constraints),
# in a throw-away venv, so that a release that would break us is seen before a fresh clone is.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=$(mktemp -d)/venv
python -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
"$venv/bin/python" -m pip install -q --upgrade -e ".[test]"
"$venv/bin/python" -m pip list --format=freeze > "$venv/../versions.txt"
echo "newest versions: $venv/../versions.txt"
"$venv/bin/ruff" check .
"$venv/bin/python" -m pytest -q "$@"
