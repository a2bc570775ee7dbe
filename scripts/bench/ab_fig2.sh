#!/usr/bin/env bash
# Compares two landshark binaries on sweeps/fig2.toml, 1 and 2 threads, in
# ABBA order (A1 B1 B2 A2, then B1 A1 A2 B2, ...) with a pause before each
# run: on a shared 2-vCPU machine the second of two runs back to back tends
# to be the slower, so a fixed order favours one binary
# (docs/BENCHMARKS.md, eleventh pass).
#
#   bash scripts/bench/ab_fig2.sh [--rounds N] [--pause S] A B
#
# A and B are paths to `landshark` binaries (build each from its commit
# with `cargo build --release` and copy target/release/landshark away).
# Prints one line per run (binary, threads, wall s, user s, system s) and
# then min / median / max of each binary's wall and CPU time per thread
# count. Needs GNU time (/usr/bin/time) and python3.
set -euo pipefail
cd "$(dirname "$0")/../.."

rounds=8
pause=2
while [ $# -gt 0 ]; do
  case "$1" in
    --rounds)
      rounds="${2:?--rounds needs a number, e.g. --rounds 8}"
      shift 2
      ;;
    --pause)
      pause="${2:?--pause needs seconds, e.g. --pause 2}"
      shift 2
      ;;
    -h | --help)
      awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"
      exit 0
      ;;
    -*)
      echo "ab_fig2.sh: unknown option '$1' (see --help)" >&2
      exit 2
      ;;
    *) break ;;
  esac
done
[ $# -eq 2 ] || {
  echo "ab_fig2.sh: give two binaries, A and B (see --help)" >&2
  exit 2
}
case "$rounds" in '' | *[!0-9]*)
  echo "ab_fig2.sh: --rounds takes a whole number, not '$rounds'" >&2
  exit 2
  ;;
esac
for b in "$1" "$2"; do
  [ -x "$b" ] || {
    echo "ab_fig2.sh: $b is not an executable landshark binary" >&2
    exit 2
  }
done
[ -x /usr/bin/time ] || {
  echo "ab_fig2.sh: needs GNU time at /usr/bin/time (Debian: apt-get install time)" >&2
  exit 2
}

out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
run() { # binary label threads
  sleep "$pause"
  /usr/bin/time -f "$2 $3 %e %U %S" -o "$out/time.txt" \
    "$1" sweep sweeps/fig2.toml --out "$out/$2-$3" --force --quiet --threads "$3" \
    >/dev/null 2>&1
  tee -a "$out/all.txt" <"$out/time.txt"
}
for r in $(seq 1 "$rounds"); do
  if [ $((r % 2)) = 1 ]; then
    run "$1" A 1; run "$2" B 1; run "$2" B 2; run "$1" A 2
  else
    run "$2" B 1; run "$1" A 1; run "$1" A 2; run "$2" B 2
  fi
done
python3 - "$out/all.txt" <<'EOF'
import statistics, sys
runs = {}
for line in open(sys.argv[1]):
    who, threads, wall, user, system = line.split()
    runs.setdefault((who, threads), []).append((float(wall), float(user) + float(system)))
for (who, threads), v in sorted(runs.items()):
    w = sorted(x[0] for x in v)
    c = sorted(x[1] for x in v)
    print(f"{who}, {threads} thread(s): wall {w[0]:.2f} / {statistics.median(w):.2f} / {w[-1]:.2f} s,"
          f" CPU {c[0]:.2f} / {statistics.median(c):.2f} / {c[-1]:.2f} s (min / median / max)")
EOF
