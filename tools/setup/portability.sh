#!/usr/bin/env bash
# Portability check (tools/setup/test.sh --portability): the results the test suite compares must not depend on
# the CPU they were produced on. Another x86-64 CPU changes two things: PyTorch's kernel path and reduction order
# (vector width, thread count) in the reference that writes the parity fixtures, and lavapipe's vector width in
# the engine. This script forces each of them in turn on this machine:
#   1. the fixture steps (tools/make_parity_fixtures.py, tools/make_main_fixtures.py) generate every case from
#      nothing into build/portability/<config>/ and check it against the committed manifests, for
#      ATEN_CPU_CAPABILITY = default, avx2 (and avx512 where the CPU has it) x torch.set_num_threads 1 and 2;
#   2. the whole default suite but the Python tests (the fixture steps, every parity, refine, detect, draw, bench
#      and op test) runs with LP_NATIVE_VECTOR_WIDTH = 128 and 256.
# Prints one line per configuration and a summary; exits 1 when any configuration fails. Takes ~40 min on 2 cores.
# Options: --quick (only ATEN_CPU_CAPABILITY=default with 1 thread, and width 128), --only torch|lavapipe (one of the
# two parts), --keep (keep the generated files).
set -uo pipefail
cd "$(dirname "$0")/../.."
quick=0 keep=0 only=""
while [[ $# -gt 0 ]]; do
  a=$1
  shift
  case "$a" in
    --quick) quick=1 ;;
    --keep) keep=1 ;;
    --only) only=${1:-}; shift || true
            [[ "$only" == torch || "$only" == lavapipe ]] || { echo "portability: --only torch|lavapipe" >&2; exit 2; } ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "portability: unknown option $a (see --help)" >&2; exit 2 ;;
  esac
done
bash tools/setup/build.sh --python || exit 1
PY=/usr/bin/python3
root=build/portability
mkdir -p "$root"
caps=(default avx2)
grep -q avx512f /proc/cpuinfo && caps+=(avx512)
threads=(1 2)
widths=(128 256)
if [[ $quick -eq 1 ]]; then caps=(default); threads=(1); widths=(128); fi
if [[ "$only" == lavapipe ]]; then caps=(); fi
if [[ "$only" == torch ]]; then widths=(); fi
echo "portability: CPU $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores," \
     "AVX-512 $(grep -q avx512f /proc/cpuinfo && echo yes || echo no)"
results=()
failed=0
record() {  # name, status, seconds
  results+=("$(printf '%-44s %-4s %5d s' "$1" "$2" "$3")")
  [[ "$2" == "ok" ]] || failed=1
  echo "portability: $1: $2 ($3 s)"
}
for cap in ${caps[@]+"${caps[@]}"}; do
  for t in "${threads[@]}"; do
    name="fixtures ATEN_CPU_CAPABILITY=$cap threads=$t"
    dir="$root/torch-$cap-t$t"
    rm -rf "$dir"
    mkdir -p "$dir"
    start=$SECONDS
    status=ok
    for gen in tools/make_parity_fixtures.py tools/make_main_fixtures.py; do
      if ! ATEN_CPU_CAPABILITY=$cap $PY "$gen" --ensure --threads "$t" --out "$dir" > "$dir/log.txt" 2>&1; then
        status=FAIL
        echo "portability: $gen under $name:" >&2
        grep -E "MISMATCH|mismatches|Error" "$dir/log.txt" | head -20 >&2
      fi
    done
    record "$name" "$status" $((SECONDS - start))
    [[ $keep -eq 1 ]] || rm -f "$dir"/*.safetensors
  done
done
for w in ${widths[@]+"${widths[@]}"}; do
  name="suite LP_NATIVE_VECTOR_WIDTH=$w"
  start=$SECONDS
  if LP_NATIVE_VECTOR_WIDTH=$w ctest --test-dir build --output-on-failure -LE "slow|python" -j1 \
       > "$root/lavapipe-$w.log" 2>&1; then
    status=ok
  else
    status=FAIL
    /usr/bin/python3 tools/setup/not_run_summary.py < "$root/lavapipe-$w.log" | grep -E "Failed|not run|tests passed" >&2
  fi
  echo "portability: $(grep -E 'tests passed' "$root/lavapipe-$w.log")"
  record "$name" "$status" $((SECONDS - start))
done
echo "portability summary:"
printf '  %s\n' "${results[@]}"
if [[ $failed -eq 0 ]]; then echo "portability: all ${#results[@]} configurations pass"; else echo "portability: FAILED"; fi
exit $failed
