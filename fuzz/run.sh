#!/usr/bin/env bash
# Runs every fuzz target for N seconds each (default 30): `fuzz/run.sh [N]`.
# Needs the nightly toolchain; installs cargo-fuzz when it is missing. Each target starts
# from the seeds in fuzz/seeds/<target> and keeps what it finds in fuzz/corpus/<target>;
# a crash stops the run with a non-zero status and leaves its input in fuzz/artifacts/.
set -euo pipefail

seconds="${1:-30}"
cd "$(dirname "$0")"

if ! cargo fuzz --version >/dev/null 2>&1; then
    cargo install --locked cargo-fuzz
fi

for target in stl obj ply threemf dex scene; do
    mkdir -p "corpus/$target"
    echo "== fuzzing $target for ${seconds}s"
    cargo +nightly fuzz run "$target" "corpus/$target" "seeds/$target" -- \
        -max_total_time="$seconds" -print_final_stats=1
done
