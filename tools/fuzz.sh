#!/usr/bin/env bash
# Runs the mutation fuzzer: N cases (default 10000) per target, every reader and
# the scene, TF and .npy parsers; prints the report of docs/reliability.md.
#   tools/fuzz.sh [N] [SEED] [TARGET]
set -euo pipefail
cd "$(dirname "$0")/.."
exec cargo run --release --quiet --example fuzz -- "${1:-10000}" "${2:-1}" ${3:+"$3"}
