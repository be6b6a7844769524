#!/usr/bin/env bash
# Coverage-guided fuzzing of Glide's loaders with AFL++ (Debian's afl++) on the stable toolchain:
# rustc's sancov pass emits the trace-pc-guard coverage that AFL++'s compiler runtime reads
# (crates/glide-fuzz says why not cargo-fuzz). Targets: diagram (the RON diagram loader), mechanism (the
# mechanism loader), model-description (the modelDescription.xml parser), fmu (the ZIP reader, archive
# checks and unpacking), each with a dictionary of its format's tokens (crates/glide-fuzz/dict). Each
# runs for SECONDS; the script prints each target's executions, paths,
# crashes and hangs, and fails if any target crashed or hung.
# Usage: scripts/fuzz.sh [SECONDS per target, default 60] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(diagram mechanism model-description fmu)

if ! command -v afl-fuzz >/dev/null; then
  echo "installing afl++ from Debian"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q >/dev/null
  apt-get install -y -q --no-install-recommends afl++ >/dev/null
fi
rt=/usr/lib/afl/afl-compiler-rt.o
[ -f "$rt" ] || { echo "error: $rt not found (Debian's afl++ package has it)"; exit 1; }

work=target/fuzz
host=$(rustc -vV | sed -n 's/^host: //p')
# The seeds, from a plain build (the shipped diagrams and mechanisms, the test FMUs).
CARGO_TARGET_DIR=$work/plain cargo run -q --release -p glide-fuzz --bin fuzz-seeds -- "$work/seeds"
# The instrumented targets. `--target` keeps the flags off build scripts; overflow and debug assertions
# are on so that arithmetic slips are found too.
RUSTFLAGS="-C passes=sancov-module -C llvm-args=-sanitizer-coverage-level=3 \
  -C llvm-args=-sanitizer-coverage-trace-pc-guard -C llvm-args=-sanitizer-coverage-prune-blocks=0 \
  -C llvm-args=-sanitizer-coverage-trace-compares -C debug-assertions -C overflow-checks \
  -C link-arg=$rt" \
  CARGO_TARGET_DIR=$work/afl cargo build -q --release -p glide-fuzz --features afl --target "$host" --bins

export AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_UI=1 AFL_NO_AFFINITY=1
export AFL_AUTORESUME=1
failed=0
printf '%-18s %12s %8s %8s %6s %6s\n' target executions exec/s paths crashes hangs
for t in "${targets[@]}"; do
  out=$work/out/$t
  mkdir -p "$out"
  afl-fuzz -i "$work/seeds/$t" -o "$out" -x "crates/glide-fuzz/dict/$t.dict" -V "$secs" -t 2000 -m none \
    -- "$work/afl/$host/release/fuzz-$t" \
    >"$out.log" 2>&1 || { echo "afl-fuzz failed on $t:"; tail -30 "$out.log"; exit 1; }
  stats=$out/default/fuzzer_stats
  get() { sed -n "s/^$1 *: *//p" "$stats"; }
  crashes=$(get saved_crashes)
  hangs=$(get saved_hangs)
  printf '%-18s %12s %8s %8s %6s %6s\n' "$t" "$(get execs_done)" "$(get execs_per_sec)" \
    "$(get corpus_count)" "$crashes" "$hangs"
  if [ "$crashes" != 0 ] || [ "$hangs" != 0 ]; then
    failed=1
    echo "  findings in $out/default/crashes and $out/default/hangs; replay one with"
    echo "  cargo run -p glide-fuzz --bin fuzz-$t < FILE"
  fi
done
exit $failed
