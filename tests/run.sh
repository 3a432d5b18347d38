#!/usr/bin/env bash
# The test command (README "Quick start"; .ci/run runs it): installs what the browser test
# (tests/play_browser.rs) needs, then runs every test. Extra arguments go to `cargo test`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tests/browser/install.sh
cargo test --release "$@"
