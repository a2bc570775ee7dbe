#!/usr/bin/env bash
# Peak memory of a sweep does not grow with the grid: the same family on a
# 33 x 33 and on a 513 x 513 grid (2 gaits, full model, 1 cycle), peak RSS
# read by GNU time.
#
#   bash scripts/bench/memory.sh [N ...]    (grid sizes, default 33 513)
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet -p landshark-cli
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sizes=("$@"); [ ${#sizes[@]} -gt 0 ] || sizes=(33 513)
for n in "${sizes[@]}"; do
  cat > "$tmp/spec-$n.toml" <<SPEC
name = "memory-$n"
model = "full"
[grid]
mass_ratio   = { logspace = [0.1, 10.0, $n] }
length_ratio = { logspace = [0.1, 10.0, $n] }
[gait]
amplitude = [0.3, 1.2]
omega = [2.0]
cycles = 1
SPEC
  /usr/bin/time -f "%M %e" -o "$tmp/time-$n" ./target/release/landshark sweep "$tmp/spec-$n.toml" --out "$tmp/out-$n" --quiet > /dev/null
  read -r rss secs < "$tmp/time-$n"
  cells=$((n * n * 2))
  size=$(du -k "$tmp/out-$n/cells.parquet" | cut -f1)
  echo "grid ${n}x${n}: $cells cells, peak RSS $((rss / 1024)) MiB, ${secs} s, cells.parquet ${size} KiB"
done
