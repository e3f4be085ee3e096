#!/usr/bin/env bash
# Set up (if needed) and run the main job on the generated JRDB-format sample set.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/jrmot-demo "$@"
