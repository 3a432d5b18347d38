#!/usr/bin/env bash
# Data-parallel DAgger on MPI against one process, on `tiny` with π̂'s batch in two shards
# (dagger.shards = 2, no dropout, a checkpoint every 20 of the 60 updates):
#  1. `mpirun -np 2` (one shard per rank) gives one process's metrics.csv (both shards side by
#     side) byte for byte, and its run directory holds the same files (rank 0 alone writes);
#  2. killed with -9 in one rank after its first checkpoint, the same `mpirun` resumes to the
#     same metrics.csv again.
# Usage: bash tests/mpi/check.sh OUT_DIR   (after tests/mpi/install.sh; builds --features mpi)
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:?usage: bash tests/mpi/check.sh OUT_DIR}"
mkdir -p "$out"
cargo build --release --quiet --features mpi
preset="$out/tiny_two_shards.toml"
sed -e 's/^name = "tiny"/name = "tiny-two-shards"/' \
  -e 's/^\[exec_model\]/[exec_model]\nattention_dropout = 0.0\nhidden_dropout = 0.0/' \
  -e 's/^\[dagger\]/[dagger]\nshards = 2/' \
  -e 's/^checkpoint_every = 50/checkpoint_every = 20/' experiments/tiny.toml >"$preset"
root=""
[ "$(id -u)" = 0 ] && root="--allow-run-as-root"
ranks() { # runs folder
  mpirun $root --oversubscribe -np 2 target/release/hari pretrain --preset "$preset" --threads 1 \
    --quiet --runs "$1"
}
fail() {
  echo "MPI: $*" >&2
  exit 1
}
target/release/hari pretrain --preset "$preset" --threads 2 --quiet --runs "$out/one" >/dev/null
one=$(echo "$out"/one/pretrain-*)
stage=$(basename "$one")
ranks "$out/ranks" >/dev/null
if ! cmp -s "$one/metrics.csv" "$out/ranks/$stage/metrics.csv"; then
  diff -u "$one/metrics.csv" "$out/ranks/$stage/metrics.csv" | head -20 >&2 || true
  fail "two ranks' metrics differ from one process's"
fi
files() { (cd "$1" && find . | sort); }
[ "$(files "$one")" = "$(files "$out/ranks/$stage")" ] ||
  fail "the ranks' run directory holds other files than one process's: $(files "$out/ranks/$stage" | tr '\n' ' ')"
# kill -9 of one rank after the first checkpoint, then the same command again.
ranks "$out/killed" >"$out/killed.log" 2>&1 &
launcher=$!
progress="$out/killed/$stage/progress.json"
for _ in $(seq 1 600); do
  grep -qs '"checkpoint":1' "$progress" && break
  sleep 0.1
done
grep -qs '"checkpoint":1' "$progress" || fail "no first checkpoint: $(tail -3 "$out/killed.log")"
pkill -9 -n -f "hari pretrain --preset $preset" || fail "no rank left to kill"
wait "$launcher" && fail "mpirun exited 0 after a rank was killed"
grep -q '"done":true' "$progress" && fail "the run finished before the kill; nothing resumed"
ranks "$out/killed" >/dev/null
cmp -s "$one/metrics.csv" "$out/killed/$stage/metrics.csv" ||
  fail "resumed after kill -9 of a rank, the metrics differ from one process's"
echo "MPI: 2 ranks × 1 shard equal 1 process × 2 shards ($(wc -l <"$one/metrics.csv") metrics rows), killed and resumed too"
