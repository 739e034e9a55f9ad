#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang + ASan + UBSan in BUILD (default
# <repo>/build-fuzz, never the normal build/) and runs each for a bounded time, appending a
# dated section with target, time, executions, coverage and any crash files to
# fuzz/findings.md. Outside CI by design.
#
# usage: fuzz/run_fuzzers.sh [--seconds N] [--build DIR] [--corpus DIR] [--no-record] [TARGET...]
#   TARGET: fuzz_scene fuzz_participant_request fuzz_coupler_reply (default: all)
#   Needs Debian's clang (apt-get install -y clang). The corpora grow in CORPUS/TARGET (default
#   CORPUS = BUILD/corpus; keep them outside git) and are reused by the next run; findings
#   (crash-*, timeout-*, leak-*) go to BUILD/findings. The fuzzers run under nice -n 19.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
seconds=120
build="$repo/build-fuzz"
corpus_root=""
record=1
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --build) build="$2"; shift 2 ;;
    --corpus) corpus_root="$2"; shift 2 ;;
    --no-record) record=0; shift ;;
    -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "run_fuzzers.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[ -n "$corpus_root" ] || corpus_root="$build/corpus"
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_scene fuzz_participant_request fuzz_coupler_reply)
command -v clang++ >/dev/null || { echo "run_fuzzers.sh: clang++ not found (apt-get install -y clang)" >&2; exit 2; }

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$repo" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_C_COMPILER=clang -DLBMLSM_FUZZ=ON -DLBMLSM_BUILD_TESTS=OFF -DLBMLSM_NATIVE=OFF \
    "${launcher[@]}" >/dev/null
fi
cmake --build "$build" -j "${FUZZ_JOBS:-2}" --target "${targets[@]}" fuzz_seeds

# Seeds: the shipped scenes (alone, and with --set fragments after NUL bytes, as the target
# splits its input), and small real messages from fuzz_seeds.
seeds="$build/seeds"
rm -rf "$seeds" && mkdir -p "$seeds/fuzz_scene"
for scene in "$repo"/scenarios/*.textproto; do
  name="$(basename "$scene" .textproto)"
  cp "$scene" "$seeds/fuzz_scene/$name"
  { cat "$scene"; printf '\0shell { thickness: 3 substeps: 4 }\0fluid { shear_viscosity: 0.5 }'; } \
    > "$seeds/fuzz_scene/$name.set"
done
"$build/bin/fuzz_seeds" "$seeds"
mv "$seeds/participant_request" "$seeds/fuzz_participant_request"
mv "$seeds/coupler_reply" "$seeds/fuzz_coupler_reply"

# A dictionary for the scene parser: every field and enum value name of proto/scenario.proto,
# and the text format's punctuation.
{
  grep -oE '^\s*(optional |repeated )?[A-Za-z0-9_.]+\s+[a-z_0-9]+\s*=\s*[0-9]+' "$repo/proto/scenario.proto" \
    | awk '{print $NF}' | sed 's/=.*//' | awk '{print "\"" $1 "\""}'
  grep -oE '^\s*[A-Z][A-Z_0-9]*\s*=\s*[0-9]+' "$repo/proto/scenario.proto" | awk '{print "\"" $1 "\""}'
  printf '"{"\n"}"\n":"\n"#"\n"nan"\n"inf"\n"-1e308"\n'
} | sort -u > "$build/scene.dict"

mkdir -p "$build/findings" "$build/logs"
summary=""
status=0
for target in "${targets[@]}"; do
  corpus="$corpus_root/$target"
  mkdir -p "$corpus"
  log="$build/logs/$target.log"
  dict=()
  [ "$target" = fuzz_scene ] && dict=(-dict="$build/scene.dict")
  echo "== $target: ${seconds} s" >&2
  set +e
  # Leaks: libFuzzer's -detect_leaks=1 (its default under LSan) checks every input that
  # allocated more than it freed, during the run. The whole-heap check at exit is off: on this
  # loaded machine at nice 19 it took more than 10 minutes for a process of 1 GB (fuzz_scene, 2026-12-21).
  ASAN_OPTIONS=detect_leaks=1:leak_check_at_exit=0 UBSAN_OPTIONS=print_stacktrace=1 \
    nice -n 19 "$build/bin/$target" "$corpus" "$seeds/$target" -max_total_time="$seconds" -timeout=10 \
    -rss_limit_mb=2048 -max_len=16384 -print_final_stats=1 \
    -artifact_prefix="$build/findings/$target-" "${dict[@]}" >"$log" 2>&1
  rc=$?
  set -e
  execs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)"
  last="$(grep -E '^#[0-9]+' "$log" | tail -1)"
  cov="$(echo "$last" | grep -o 'cov: [0-9]*' | grep -o '[0-9]*' || true)"
  ft="$(echo "$last" | grep -o 'ft: [0-9]*' | grep -o '[0-9]*' || true)"
  units="$(echo "$last" | grep -o 'corp: [0-9]*/[0-9]*[a-zA-Z]*' | sed 's/corp: //; s|/| units, |' || true)"
  files="$(find "$corpus" -type f | wc -l)"
  artifacts="$(grep -o "Test unit written to .*" "$log" | sed 's/Test unit written to //' || true)"
  result="nothing (exit $rc)"
  if [ "$rc" -ne 0 ]; then
    result="FINDING (exit $rc): $(grep -m1 -E 'ERROR: |runtime error|deadly signal|terminate' "$log" || echo see "$log") ${artifacts}"
    status=1
  fi
  line="| $target | $seconds | ${execs:-?} | ${cov:-?} | ${ft:-?} | ${units:-?} | $files | $result |"
  echo "$line" >&2
  summary+="$line"$'\n'
done

if [ "$record" -eq 1 ]; then
  {
    echo
    echo "### Run of $(date -u '+%Y-%m-%d %H:%M UTC') ($(clang++ --version | head -1), $(git -C "$repo" rev-parse --short HEAD 2>/dev/null || echo '?'))"
    echo
    echo "| target | seconds | executions | cov (edges) | ft (features) | corpus in use (units, bytes) | corpus files | result |"
    echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
    printf '%s' "$summary"
  } >> "$here/findings.md"
fi
exit $status
