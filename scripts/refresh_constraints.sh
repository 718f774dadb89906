#!/usr/bin/env bash
# Re-resolve constraints.txt to the newest versions that pyproject.toml's ranges allow.
# The project itself is left out (--unsafe-package: the test extra names puu2r-viz[dask],
# which pip-compile would pin as a path to this folder). Run the suite afterwards
# (README's test command) and commit the file only if it is green.
set -euo pipefail
cd "$(dirname "$0")/.."
python -m pip install -q "pip-tools>=7.4"
python -m piptools compile --upgrade --quiet --all-extras --strip-extras \
  --no-emit-index-url --no-emit-find-links --annotation-style=line \
  --unsafe-package puu2r-viz \
  --output-file=constraints.txt pyproject.toml
git --no-pager diff --stat -- constraints.txt || true
