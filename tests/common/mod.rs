//! Helpers shared by the integration tests (each test file uses some of them).
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::Child;

/// The real public data, if present; with `CI=true` its absence is a failure, not a skip.
pub fn data_dir() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("HARI_MP3D_DIR").map(PathBuf::from),
        Some(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/mp3d")),
    ];
    let found = candidates
        .into_iter()
        .flatten()
        .find(|p| p.join("connectivity").is_dir() && p.join("objects").is_dir());
    if found.is_none() && std::env::var("CI").as_deref() == Ok("true") {
        panic!(
            "CI=true but the Matterport3D public data is missing: set HARI_MP3D_DIR or provide ../shared/data/mp3d"
        );
    }
    found
}

/// The address a started `hari play` prints on its first line (`http://127.0.0.1:PORT/`).
pub fn serving_url(server: &mut Child) -> String {
    let mut line = String::new();
    BufReader::new(server.stdout.take().expect("stdout is piped"))
        .read_line(&mut line)
        .unwrap();
    line.split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string()
}
