#!/bin/sh
# Downloads the BROAD dataset's trials from their publisher (github.com/dlaidig/broad, CC BY 4.0) and
# converts them to the project's recording CSV format, for `make bench`:
#
#   scripts/get_broad.sh ~/broad                 the four trials the benchmark reports
#   scripts/get_broad.sh --all ~/broad           every trial
#   scripts/get_broad.sh --from ~/dl ~/broad     convert .mat files downloaded by other means (offline)
#   AHRSLAB_BROAD=~/broad make bench
#
# Runs scripts/get_broad.py in the project's Python environment (make pyenv: numpy, scipy from PyPI).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${AHRSLAB_BUILD:-build}
case "$BUILD" in /*) ;; *) BUILD=$ROOT/$BUILD ;; esac
if [ ! -x "$BUILD/pyenv/bin/python" ]; then
    make -s -C "$ROOT" BUILD="$BUILD" pyenv >&2 || {
        echo "get_broad: cannot set up the Python environment (make pyenv: needs python3-venv and PyPI)" >&2
        exit 1
    }
fi
exec "$BUILD/pyenv/bin/python" "$ROOT/scripts/get_broad.py" "$@"
