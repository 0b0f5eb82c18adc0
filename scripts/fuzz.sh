#!/usr/bin/env bash
# Coverage-guided fuzzing on the stable toolchain: AFL++ (built by cargo-afl
# from its crate) runs each target of fuzz/ — the Molmo answer parser, the
# scene reader, the scenarios.json reader, the batch file reader and the
# camera file reader — for SECONDS (default 60), then prints and records in
# fuzz/RESULTS.md how many executions ran and how many crashes and hangs were
# found. A crashing or hanging input is copied into fuzz/regressions/TARGET/:
# commit it (tests/fuzz_replay.rs replays every one in CI) and fix the reader.
# Not run by CI (too long); CI replays the corpus and mutations of it.
#
#   scripts/fuzz.sh            # 60 s per target
#   scripts/fuzz.sh 600 scene  # 10 min of the scene reader only
set -euo pipefail

secs="${1:-60}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(points scene scenarios batch camera)
here="$(cd "$(dirname "$0")/.." && pwd)"

if ! cargo afl --version >/dev/null 2>&1; then
    echo "installing cargo-afl (cargo install)" >&2
    cargo install cargo-afl --locked
fi
# AFL++ itself, once per toolchain (a no-op when already built).
cargo afl config --build >/dev/null 2>&1 || true

cd "$here/fuzz"
cargo afl build --release --quiet
mkdir -p out
# Without root the kernel's core pattern and CPU governor cannot be set;
# AFL++ then needs these to start (they cost it nothing here).
export AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_UI=1
export AFL_NO_AFFINITY=1

stat() { awk -F' *: *' -v k="$1" '$1 == k {print $2}' "$2"; }
rows=()
bad=0
for t in "${targets[@]}"; do
    echo "fuzzing $t for $secs s…" >&2
    rm -rf "out/$t"
    cargo afl fuzz -V "$secs" -i "corpus/$t" -o "out/$t" "target/release/$t" >"out/$t.log" 2>&1 || {
        echo "afl-fuzz failed for $t; see fuzz/out/$t.log" >&2
        exit 1
    }
    s="out/$t/default/fuzzer_stats"
    execs="$(stat execs_done "$s")"
    crashes="$(stat saved_crashes "$s")"
    hangs="$(stat saved_hangs "$s")"
    paths="$(stat corpus_count "$s")"
    mkdir -p "regressions/$t"
    for kind in crashes hangs; do
        for f in "out/$t/default/$kind"/id:*; do
            [ -e "$f" ] || continue
            cp "$f" "regressions/$t/$kind-$(sha256sum "$f" | cut -c1-16)"
            bad=1
        done
    done
    rows+=("| $t | $secs | $execs | $paths | $crashes | $hangs |")
done

{
    echo "# Fuzzing results"
    echo
    echo "Written by \`scripts/fuzz.sh $secs ${targets[*]}\` on $(date -u +%Y-%m-%d) ($(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)); AFL++ via cargo-afl $(cargo afl --version 2>/dev/null | awk '{print $2}'), rustc $(rustc --version | awk '{print $2}')."
    echo
    echo "| target | seconds | executions | corpus entries | crashes | hangs |"
    echo "|---|---|---|---|---|---|"
    printf '%s\n' "${rows[@]}"
} >RESULTS.md
cat RESULTS.md
if [ "$bad" = 1 ]; then
    echo "crashing or hanging inputs copied into fuzz/regressions/: commit them and fix the reader" >&2
    exit 1
fi
