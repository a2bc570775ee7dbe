#!/usr/bin/env bash
# Measures issue 9's targets on this machine, in one run, the way
# docs/BENCHMARKS.md measures them:
#
#   * the per-cell cost on sweeps/bench/cell-64.toml (landshark-sweep's
#     cell_timing example, best of 9 per batch, one thread) and the share
#     of the classification in it;
#   * sweeps/fig2.toml on 1 and on 2 threads, side by side in every round
#     and in turned order (1 then 2 in odd rounds, 2 then 1 in even ones:
#     on a shared machine the second of two runs tends to be the slower),
#     so that the machine's drift falls on both alike: wall time, peak RSS,
#     the ratio of the medians, the ratio within each round (which a slow
#     minute shifts for both of its runs, not for one of them), the
#     agreement line, and whether the two thread counts wrote the same
#     bytes;
#   * what bounds that ratio: fig2 on one thread pinned to one core
#     (taskset, when there is one), the CPU time of a 1-thread run per
#     second of its wall time (1.00 when `--threads 1` keeps to one core,
#     as it has since the nineteenth pass; two threads cannot beat 2 / that
#     figure), and from `--timings` the
#     chunk phase and the serial start and end of each run;
#   * the machine's own ceiling: fig2's cells on 1 and on 2 threads with
#     nothing else (landshark-sweep's cell_scaling example: no chunks, no
#     files), in the same rounds.
#
#   bash scripts/bench/issue9_targets.sh [--rounds N] [--out DIR]
#
# Needs cargo and GNU time (/usr/bin/time). Takes about 3 minutes for the
# default 5 rounds on two cores after the build. Prints min / median / max
# of each figure and the target beside it; exits 0 whatever the figures
# (the targets are judged by a reader, on the machine in question).
set -euo pipefail
cd "$(dirname "$0")/../.."

rounds=5
out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --rounds)
      rounds="${2:?--rounds needs a number, e.g. --rounds 5}"
      shift 2
      ;;
    --out)
      out="${2:?--out needs a directory}"
      shift 2
      ;;
    -h | --help)
      awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"
      exit 0
      ;;
    *)
      echo "issue9_targets.sh: unknown argument '$1' (see --help)" >&2
      exit 2
      ;;
  esac
done
case "$rounds" in
  '' | *[!0-9]*)
    echo "issue9_targets.sh: --rounds takes a whole number from 1 to 100, not '$rounds'" >&2
    exit 2
    ;;
esac
if [ "$rounds" -lt 1 ] || [ "$rounds" -gt 100 ]; then
  echo "issue9_targets.sh: --rounds takes a whole number from 1 to 100, not $rounds" >&2
  exit 2
fi
[ -x /usr/bin/time ] || {
  echo "issue9_targets.sh: needs GNU time at /usr/bin/time (Debian: apt-get install time)" >&2
  exit 2
}
if [ -z "$out" ]; then
  out="$(mktemp -d)"
  trap 'rm -rf "$out"' EXIT
fi
mkdir -p "$out"

echo "== building (release)"
cargo build --release --quiet -p landshark-cli
cargo build --release --quiet -p landshark-sweep --example cell_timing
cargo build --release --quiet -p landshark-sweep --example cell_scaling
bin=target/release/landshark
timing=target/release/examples/cell_timing
scaling=target/release/examples/cell_scaling

# min / median / max of the numbers on stdin, one per line.
stats() {
  sort -g | awk '{v[NR] = $1} END {
    if (NR == 0) { print "none"; exit }
    m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
    printf "%.2f / %.2f / %.2f", v[1], m, v[NR]
  }'
}
median() { stats | awk -F' / ' '{print $2}'; }

: >"$out/cell_us"
: >"$out/class_pct"
: >"$out/t1"
: >"$out/t2"
: >"$out/rss"
: >"$out/tc1"
: >"$out/pure1"
: >"$out/pure2"
: >"$out/pure_pair"
: >"$out/pair"
: >"$out/pair_c1"
taskset="$(command -v taskset || true)"
same=yes
agreement=""
for r in $(seq 1 "$rounds"); do
  echo "== round $r of $rounds"
  "$timing" sweeps/bench/cell-64.toml 9 >"$out/timing.txt"
  sed -n 's/^landshark per cell: \([0-9.]*\) us.*/\1/p' "$out/timing.txt" >>"$out/cell_us"
  sed -n 's/.*classification.*(\([0-9.]*\) % of the cell).*/\1/p' "$out/timing.txt" >>"$out/class_pct"
  # Odd rounds 1 thread first, even rounds 2 threads first; the pinned
  # run sits next to the 2-thread one either way.
  if [ $((r % 2)) = 1 ]; then order="1 2 c1"; else order="c1 2 1"; fi
  for t in $order; do
    [ "$t" = c1 ] && continue # the bare cells have no pinned run
    "$scaling" sweeps/fig2.toml "$t" | awk '{print $4}' >>"$out/pure$t"
  done
  awk -v a="$(tail -n 1 "$out/pure1")" -v b="$(tail -n 1 "$out/pure2")" \
    'BEGIN {printf "%.3f\n", a / b}' >>"$out/pure_pair"
  for t in $order; do
    # c1: one thread pinned to one core, background syncs and all.
    case "$t" in
      c1) run=(taskset -c 0 "$bin" sweep sweeps/fig2.toml --out "$out/fig2-c1" --threads 1) ;;
      *) run=("$bin" sweep sweeps/fig2.toml --out "$out/fig2-t$t" --threads "$t") ;;
    esac
    [ "$t" = c1 ] && [ -z "$taskset" ] && continue
    /usr/bin/time -f "%e %M %U %S" -o "$out/time.txt" \
      "${run[@]}" --force --quiet --timings >"$out/sweep.txt" 2>&1
    read -r wall rss user sys <"$out/time.txt"
    echo "$wall" >>"$out/t$t"
    [ "$t" = c1 ] && continue
    echo "$rss" >>"$out/rss"
    if [ "$t" = 1 ]; then
      awk -v w="$wall" -v u="$user" -v s="$sys" 'BEGIN {printf "%.3f\n", (u + s) / w}' >>"$out/cpu_per_wall1"
    fi
    # The --timings report: the chunk phase, and the serial start and end.
    awk '$3 == "set-up" {s = $1} $3 == "chunks-saved" {c = $1} $3 == "plotted" {p = $1}
      END {printf "%.3f %.3f\n", c - s, s + (p - c)}' "$out/sweep.txt" >"$out/phases.txt"
    read -r chunks serial <"$out/phases.txt"
    echo "$chunks" >>"$out/chunks$t"
    echo "$serial" >>"$out/serial$t"
    agreement="$(grep -o '[0-9]* of [0-9]* grid points' "$out/sweep.txt" || true)"
  done
  awk -v a="$(tail -n 1 "$out/t1")" -v b="$(tail -n 1 "$out/t2")" \
    'BEGIN {printf "%.3f\n", a / b}' >>"$out/pair"
  if [ -s "$out/tc1" ]; then
    awk -v a="$(tail -n 1 "$out/tc1")" -v b="$(tail -n 1 "$out/t2")" \
      'BEGIN {printf "%.3f\n", a / b}' >>"$out/pair_c1"
  fi
  for f in cells.parquet map.parquet map.png map.svg; do
    cmp -s "$out/fig2-t1/$f" "$out/fig2-t2/$f" || same="no ($f differs)"
    if [ -n "$taskset" ]; then
      cmp -s "$out/fig2-t1/$f" "$out/fig2-c1/$f" || same="no ($f differs on one core)"
    fi
  done
done

m1="$(median <"$out/t1")"
m2="$(median <"$out/t2")"
ratio="$(awk -v a="$m1" -v b="$m2" 'BEGIN {printf "%.2f", a / b}')"
if [ -s "$out/tc1" ]; then
  mc1="$(median <"$out/tc1")"
  ratio_c1="$(awk -v a="$mc1" -v b="$m2" 'BEGIN {printf "%.2fx", a / b}')"
else
  ratio_c1="not measured (no taskset)"
fi
# A 2-thread run needs at least the CPU time of a 1-thread one, on two
# cores: T2 >= CPU1 / 2, so T1 / T2 <= 2 T1 / CPU1 = 2 / (CPU1 / T1).
bound="$(awk -v c="$(median <"$out/cpu_per_wall1")" 'BEGIN {printf "%.2fx", 2 / c}')"
pure_ratio="$(awk -v a="$(median <"$out/pure1")" -v b="$(median <"$out/pure2")" 'BEGIN {printf "%.2fx", a / b}')"
rss_mib="$(awk '{printf "%.1f\n", $1 / 1024}' "$out/rss" | stats)"
echo
echo "issue 9's targets on $(nproc) cores ($rounds rounds; min / median / max):"
printf '  %-40s %-30s %s\n' "figure" "measured" "target"
printf '  %-40s %-30s %s\n' "cell-64, per cell (us, 1 core)" "$(stats <"$out/cell_us")" "<= 15 (goal 10)"
printf '  %-40s %-30s %s\n' "cell-64, classification (% of the cell)" "$(stats <"$out/class_pct")" "<= 20"
printf '  %-40s %-30s %s\n' "fig2, 2 threads (s)" "$(stats <"$out/t2")" "<= 3"
printf '  %-40s %-30s %s\n' "fig2, 1 thread (s)" "$(stats <"$out/t1")" ""
printf '  %-40s %-30s %s\n' "2 threads against 1 (medians)" "${ratio}x" ">= 1.9x"
printf '  %-40s %-30s %s\n' "  the same within each round" "$(stats <"$out/pair")" ">= 1.9"
printf '  %-40s %-30s %s\n' "fig2, 1 thread pinned to 1 core (s)" "$(stats <"$out/tc1")" ""
printf '  %-40s %-30s %s\n' "2 threads against 1 core (medians)" "$ratio_c1" ""
printf '  %-40s %-30s %s\n' "  the same within each round" "$(stats <"$out/pair_c1")" ""
printf '  %-40s %-30s %s\n' "1 thread: CPU time / wall time" "$(stats <"$out/cpu_per_wall1")" ""
printf '  %-40s %-30s %s\n' "  so 2 threads against 1 is at most" "$bound" "(2 / that median)"
printf '  %-40s %-30s %s\n' "fig2's cells alone, 1 thread (s)" "$(stats <"$out/pure1")" ""
printf '  %-40s %-30s %s\n' "fig2's cells alone, 2 threads (s)" "$(stats <"$out/pure2")" ""
printf '  %-40s %-30s %s\n' "  2 threads against 1 (the machine's)" "$pure_ratio" "(ceiling, medians)"
printf '  %-40s %-30s %s\n' "  the same within each round" "$(stats <"$out/pure_pair")" ""
printf '  %-40s %-30s %s\n' "chunk phase, 1 thread (s)" "$(stats <"$out/chunks1")" ""
printf '  %-40s %-30s %s\n' "chunk phase, 2 threads (s)" "$(stats <"$out/chunks2")" ""
printf '  %-40s %-30s %s\n' "serial start + end, 1 thread (s)" "$(stats <"$out/serial1")" ""
printf '  %-40s %-30s %s\n' "serial start + end, 2 threads (s)" "$(stats <"$out/serial2")" ""
printf '  %-40s %-30s %s\n' "fig2 peak RSS (MiB)" "$rss_mib" "independent of the grid"
printf '  %-40s %-30s %s\n' "fig2 agreement" "${agreement:-not printed}" "all points"
printf '  %-40s %-30s %s\n' "same bytes on 1 and 2 threads" "$same" "yes"
