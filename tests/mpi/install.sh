#!/usr/bin/env bash
# Installs what a build with `--features mpi` needs on a fresh Debian machine: Open MPI (its
# `mpirun` and headers; the `mpi` crate finds it through `mpicc`) and libclang (bindgen reads
# mpi.h with it).
set -euo pipefail
need=()
command -v mpirun >/dev/null 2>&1 || need+=(openmpi-bin)
command -v mpicc >/dev/null 2>&1 || need+=(libopenmpi-dev)
# libclang itself (libclang.so / libclang-N.so), not libclang-cpp, which other packages bring and
# bindgen cannot use.
ls /usr/lib/llvm-*/lib/libclang.so* /usr/lib/llvm-*/lib/libclang-[0-9]*.so* >/dev/null 2>&1 || need+=(libclang-dev)
if [ ${#need[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" = 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${need[@]}" >/dev/null
fi
echo "MPI ready: $(mpirun --version 2>/dev/null | head -1)"
