//! Helpers shared by the `hari play` tests.

use std::io::{BufRead, BufReader};
use std::process::Child;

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
