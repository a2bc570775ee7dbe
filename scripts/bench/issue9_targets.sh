#!/usr/bin/env bash
# Measures issue 9's targets on this machine, in one run, the way
# docs/BENCHMARKS.md measures them:
#
#   * the per-cell cost on sweeps/bench/cell-64.toml (landshark-sweep's
#     cell_timing example, best of 9 per batch, one thread) and the share
#     of the classification in it;
#   * sweeps/fig2.toml on 1 and on 2 threads, alternated round by round so
#     that the machine's drift falls on both alike: wall time, peak RSS,
#     the ratio of the medians, the agreement line, and whether the two
#     thread counts wrote the same bytes.
#
#   bash scripts/bench/issue9_targets.sh [--rounds N] [--out DIR]
#
# Needs cargo and GNU time (/usr/bin/time). Takes about 2 minutes for the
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
bin=target/release/landshark
timing=target/release/examples/cell_timing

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
same=yes
agreement=""
for r in $(seq 1 "$rounds"); do
  echo "== round $r of $rounds"
  "$timing" sweeps/bench/cell-64.toml 9 >"$out/timing.txt"
  sed -n 's/^landshark per cell: \([0-9.]*\) us.*/\1/p' "$out/timing.txt" >>"$out/cell_us"
  sed -n 's/.*classification.*(\([0-9.]*\) % of the cell).*/\1/p' "$out/timing.txt" >>"$out/class_pct"
  for t in 1 2; do
    /usr/bin/time -f "%e %M" -o "$out/time.txt" \
      "$bin" sweep sweeps/fig2.toml --out "$out/fig2-t$t" --force --quiet --threads "$t" \
      >"$out/sweep.txt" 2>&1
    read -r wall rss <"$out/time.txt"
    echo "$wall" >>"$out/t$t"
    echo "$rss" >>"$out/rss"
    agreement="$(grep -o '[0-9]* of [0-9]* grid points' "$out/sweep.txt" || true)"
  done
  for f in cells.parquet map.parquet map.png map.svg; do
    cmp -s "$out/fig2-t1/$f" "$out/fig2-t2/$f" || same="no ($f differs)"
  done
done

m1="$(median <"$out/t1")"
m2="$(median <"$out/t2")"
ratio="$(awk -v a="$m1" -v b="$m2" 'BEGIN {printf "%.2f", a / b}')"
rss_mib="$(awk '{printf "%.1f\n", $1 / 1024}' "$out/rss" | stats)"
echo
echo "issue 9's targets on $(nproc) cores ($rounds rounds; min / median / max):"
printf '  %-40s %-30s %s\n' "figure" "measured" "target"
printf '  %-40s %-30s %s\n' "cell-64, per cell (us, 1 core)" "$(stats <"$out/cell_us")" "<= 15 (goal 10)"
printf '  %-40s %-30s %s\n' "cell-64, classification (% of the cell)" "$(stats <"$out/class_pct")" "<= 20"
printf '  %-40s %-30s %s\n' "fig2, 2 threads (s)" "$(stats <"$out/t2")" "<= 3"
printf '  %-40s %-30s %s\n' "fig2, 1 thread (s)" "$(stats <"$out/t1")" ""
printf '  %-40s %-30s %s\n' "2 threads against 1 (medians)" "${ratio}x" ">= 1.9x"
printf '  %-40s %-30s %s\n' "fig2 peak RSS (MiB)" "$rss_mib" "independent of the grid"
printf '  %-40s %-30s %s\n' "fig2 agreement" "${agreement:-not printed}" "all points"
printf '  %-40s %-30s %s\n' "same bytes on 1 and 2 threads" "$same" "yes"
