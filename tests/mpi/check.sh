#!/usr/bin/env bash
# Data-parallel DAgger and A2C on MPI against one process, on `tiny` with π̂'s and ψθ's batches
# in two shards (dagger.shards = 2, no dropout; a2c.shards = 2, 160 iterations; a checkpoint
# every 20 updates):
#  1. `mpirun -np 2 hari pretrain` (one shard per rank) gives one process's metrics.csv (both
#     shards side by side) byte for byte, and its run directory holds the same files (rank 0
#     alone writes);
#  2. killed with -9 in one rank after its first checkpoint, the same `mpirun` resumes to the
#     same metrics.csv again;
#  3. and 4. the same for `mpirun -np 2 hari train` (ψθ's A2C on that π̂);
#  5. `cargo bench --features mpi --bench scale -- tiny` runs (its all-reduce under mpirun).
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
  -e 's/^\[a2c\]/[a2c]\nshards = 2/' -e 's/^iterations = 30/iterations = 150/' \
  -e 's/^checkpoint_every = 50/checkpoint_every = 20/' experiments/tiny.toml >"$preset"
root=""
[ "$(id -u)" = 0 ] && root="--allow-run-as-root"
ranks() { # command, runs folder
  local table=()
  [ "$1" = train ] && table=(--no-table)
  mpirun $root --oversubscribe -np 2 target/release/hari "$1" --preset "$preset" --threads 1 \
    --quiet "${table[@]}" --runs "$2"
}
fail() {
  echo "MPI: $*" >&2
  exit 1
}
# Both stages, against one process: `$1` (pretrain or train) writes the stage `$2` is the name of
# in one process's runs folder.
check() { # command, stage
  local cmd=$1 stage=$2
  ranks "$cmd" "$out/ranks" >/dev/null
  if ! cmp -s "$out/one/$stage/metrics.csv" "$out/ranks/$stage/metrics.csv"; then
    diff -u "$out/one/$stage/metrics.csv" "$out/ranks/$stage/metrics.csv" | head -20 >&2 || true
    fail "$cmd: two ranks' metrics differ from one process's"
  fi
  [ "$(files "$out/one/$stage")" = "$(files "$out/ranks/$stage")" ] ||
    fail "$cmd: the ranks' run directory holds other files than one process's: $(files "$out/ranks/$stage" | tr '\n' ' ')"
  # kill -9 of one rank after the first checkpoint, then the same command again.
  ranks "$cmd" "$out/killed" >"$out/killed.log" 2>&1 &
  local launcher=$!
  local progress="$out/killed/$stage/progress.json"
  for _ in $(seq 1 600); do
    grep -qs '"checkpoint":1' "$progress" && break
    sleep 0.1
  done
  grep -qs '"checkpoint":1' "$progress" || fail "$cmd: no first checkpoint: $(tail -3 "$out/killed.log")"
  pkill -9 -n -f "hari $cmd --preset $preset" || fail "$cmd: no rank left to kill"
  wait "$launcher" && fail "$cmd: mpirun exited 0 after a rank was killed"
  grep -q '"done":true' "$progress" && fail "$cmd: the run finished before the kill; nothing resumed"
  ranks "$cmd" "$out/killed" >/dev/null
  cmp -s "$out/one/$stage/metrics.csv" "$out/killed/$stage/metrics.csv" ||
    fail "$cmd: resumed after kill -9 of a rank, the metrics differ from one process's"
  echo "MPI $cmd: 2 ranks × 1 shard equal 1 process × 2 shards ($(wc -l <"$out/one/$stage/metrics.csv") metrics rows), killed and resumed too"
}
files() { (cd "$1" && find . | sort); }
target/release/hari pretrain --preset "$preset" --threads 2 --quiet --runs "$out/one" >/dev/null
check pretrain "$(basename "$(echo "$out"/one/pretrain-*)")"
target/release/hari train --preset "$preset" --threads 2 --quiet --no-table --runs "$out/one" >/dev/null
check train "$(basename "$(echo "$out"/one/train-*)")"
# The scale bench's MPI path (its all-reduce ranks under mpirun) on `tiny`.
cargo bench --quiet --features mpi --bench scale -- tiny >"$out/scale.log" 2>&1 ||
  fail "the scale bench failed: $(tail -5 "$out/scale.log")"
grep -q "all-reduce of π̂'s gradients" "$out/scale.log" || fail "the scale bench measured no all-reduce"
echo "MPI: the scale bench ran on tiny"
