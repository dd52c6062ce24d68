#!/usr/bin/env bash
# The test suite (slow tests excluded; run them with ./test.sh -m slow). Extra arguments go to pytest.
set -euo pipefail
source "$(dirname "$0")/scripts/ensure_env.sh"
# loadgroup: the tests of one xdist_group (the Ray ones) share a worker, so the suite starts one local Ray.
exec .venv/bin/python -m pytest -q -n 2 --dist loadgroup "$@"
