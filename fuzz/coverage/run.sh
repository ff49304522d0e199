#!/usr/bin/env bash
# Coverage-guided fuzzing of every reader of outside data with libFuzzer (cargo-fuzz), the
# benchmark command: `fuzz/coverage/run.sh SECONDS [TARGET ...]` fuzzes each target (all seven
# when none is named) for SECONDS, one after another, and prints executions, coverage and
# findings per target.
#
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`). Each target starts
# from vxn-fuzz's seed corpus (`fuzz/corpus/TARGET`, encoded as single buffers into
# `fuzz/coverage/corpus/TARGET`, where libFuzzer keeps what it finds), logs to
# `fuzz/coverage/logs/TARGET.log` and saves a finding (crash, out-of-memory, timeout) in
# `fuzz/coverage/artifacts/TARGET/`; rerun one with
# `cargo +nightly fuzz run --fuzz-dir fuzz/coverage TARGET FILE`. The instrumented build goes to
# `$COVERAGE_TARGET_DIR` (`fuzz/coverage/target` by default), apart from the workspace's own.
set -euo pipefail

if [[ $# -lt 1 || ! $1 =~ ^[0-9]+$ ]]; then
    echo "usage: $0 SECONDS [TARGET ...]" >&2
    exit 2
fi
seconds=$1
shift
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
    targets=(scenario episodes wav sofa glb checkpoint optimizer-state)
fi
command -v cargo-fuzz > /dev/null || {
    echo "cargo-fuzz is not installed: run \`cargo install cargo-fuzz\`" >&2
    exit 1
}

root=$(cd "$(dirname "$0")/../.." && pwd)
coverage="$root/fuzz/coverage"
cd "$root"
mkdir -p "$coverage/logs"
cargo build --quiet -p vxn-fuzz
fuzz() {
    CARGO_TARGET_DIR="${COVERAGE_TARGET_DIR:-$coverage/target}" cargo +nightly fuzz "$@"
}
fuzz build --fuzz-dir "$coverage" 2> "$coverage/logs/build.log" \
    || { tail -20 "$coverage/logs/build.log" >&2; exit 1; }

summary=()
for target in "${targets[@]}"; do
    cargo run --quiet -p vxn-fuzz -- encode-seeds "$target" "$coverage/corpus/$target" > /dev/null
    mkdir -p "$coverage/artifacts/$target"
    log="$coverage/logs/$target.log"
    # Findings are the artifacts newer than this mark: earlier runs' stay where they are.
    touch "$log.started"
    echo "fuzzing $target for $seconds s (log: $log)" >&2
    # A finding ends libFuzzer's run with a non-zero status; the table below reports it.
    fuzz run --fuzz-dir "$coverage" "$target" "$coverage/corpus/$target" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 -malloc_limit_mb=2048 \
        -print_final_stats=1 > "$log" 2>&1 || true
    executions=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    progress=$(grep -E '^#[0-9]+' "$log" | tail -1)
    coverage_points=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<< "$progress")
    features=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<< "$progress")
    corpus=$(sed -n 's/.* corp: \([0-9]*\).*/\1/p' <<< "$progress")
    findings=$(find "$coverage/artifacts/$target" -type f -newer "$log.started" | wc -l)
    summary+=("$(printf '%-16s %12s %10s %8s %9s %7s %9s' "$target" "${executions:-?}" \
        "${rate:-?}" "${coverage_points:-?}" "${features:-?}" "${corpus:-?}" "$findings")")
done

printf '%-16s %12s %10s %8s %9s %7s %9s\n' target executions exec/s cov features corpus findings
printf '%s\n' "${summary[@]}"
