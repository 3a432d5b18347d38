//! The exchange log of `hari play`: one JSON line per exchange, appended and flushed (and
//! synced) before the exchange takes effect, so that no answer a person gave is lost. A
//! restarted server reads it back and replays every unfinished episode.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::{Deserialize, Serialize};

use super::episode::{Answer, Mode};
use crate::han::tasks::Split;

/// One line of the log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum Record {
    /// An episode began: enough to rebuild it.
    Start {
        episode: u64,
        mode: Mode,
        split: Split,
        task_index: usize,
        task_id: u32,
        house: String,
        /// The browser tab that plays it.
        tab: String,
        /// Seed of every random draw of the episode.
        seed: u64,
        /// The server's preset, world and agent: a log is replayed only by the same.
        server: String,
        time: u64,
    },
    /// Assist mode: the agent asked, the simulated assistant proposed, the person answered.
    Answer {
        episode: u64,
        t: u32,
        asked: String,
        /// What the simulated assistant proposed, as the answer that accepts it.
        proposed: Option<Answer>,
        answer: Answer,
        /// The answer as text (the description's feature sets, or the subgoal).
        text: Vec<String>,
        time: u64,
    },
    /// Agent mode: the person's intention (and move).
    Act {
        episode: u64,
        t: u32,
        intention: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        r#move: Option<usize>,
        /// What the simulated assistant answered, as text (requests only).
        #[serde(default)]
        text: Vec<String>,
        time: u64,
    },
    /// Another tab took the episode over.
    Takeover {
        episode: u64,
        tab: String,
        time: u64,
    },
    /// The episode ended; its trace line went to the trace file.
    End {
        episode: u64,
        success: bool,
        task_error: f32,
        end: String,
        steps: usize,
        time: u64,
    },
}

impl Record {
    pub fn episode(&self) -> u64 {
        match self {
            Record::Start { episode, .. }
            | Record::Answer { episode, .. }
            | Record::Act { episode, .. }
            | Record::Takeover { episode, .. }
            | Record::End { episode, .. } => *episode,
        }
    }
}

/// Seconds since the Unix epoch (for the person reading the log; never replayed).
pub fn now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The open log: appends only.
pub struct ExchangeLog {
    pub path: PathBuf,
    file: File,
}

impl ExchangeLog {
    /// Opens (creating) the log at `path` and returns the records already in it, numbered by
    /// line. A line that is not a record is an error naming the file and line.
    pub fn open(path: &Path) -> anyhow::Result<(Self, Vec<(usize, Record)>)> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("creating the log folder {}", dir.display()))?;
        }
        let mut records = Vec::new();
        let text = match std::fs::read(path) {
            Ok(b) => String::from_utf8(b)
                .with_context(|| format!("{}: the log is not UTF-8 text", path.display()))?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
        };
        let torn = !text.is_empty() && !text.ends_with('\n');
        let lines: Vec<&str> = text.lines().collect();
        let mut keep_bytes = text.len();
        for (i, line) in lines.iter().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            match serde_json::from_str::<Record>(line) {
                Ok(r) => records.push((i + 1, r)),
                // A server killed in the middle of its last write: that exchange never took
                // effect (its answer was not acknowledged), so it is dropped.
                Err(_) if torn && i + 1 == lines.len() => {
                    eprintln!(
                        "{}:{}: dropping an incomplete last line (the server stopped while \
                         writing it)",
                        path.display(),
                        i + 1
                    );
                    keep_bytes = text.len() - line.len();
                }
                Err(e) => anyhow::bail!(
                    "{}:{}: not a `hari play` log record ({e}); expected one JSON object per \
                     line with \"type\": start, answer, act, takeover or end",
                    path.display(),
                    i + 1
                ),
            }
        }
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("opening {} to append", path.display()))?;
        if keep_bytes < text.len() {
            file.set_len(keep_bytes as u64)?;
        } else if torn {
            file.write_all(b"\n")?;
        }
        Ok((
            ExchangeLog {
                path: path.to_path_buf(),
                file,
            },
            records,
        ))
    }

    /// Appends one record and makes it durable before returning.
    pub fn append(&mut self, r: &Record) -> anyhow::Result<()> {
        let mut line = serde_json::to_vec(r)?;
        line.push(b'\n');
        self.file
            .write_all(&line)
            .and_then(|()| self.file.flush())
            .and_then(|()| self.file.sync_data())
            .with_context(|| format!("appending to the log {}", self.path.display()))
    }
}
