//! `hari play`: a person in the loop, in a local web page.
//!
//! - [`episode`]: one episode driven step by step, the person answering (assist mode) or acting
//!   (agent mode).
//! - [`log`]: the exchange log (append, flush and sync per exchange; replayed on restart).
//! - [`view`]: what the page shows (descriptions as text, the episode in the person's role, the
//!   map).
//! - [`http`]: the HTTP/1.1 it speaks (one request per connection, size and time limits).
//! - `api`: the HTTP API, its routes and episode requests.
//! - `server`: serving it (127.0.0.1 only; every request on one thread: π̂ and ψθ stay on it)
//!   and who may call it (the `Host` and `Origin` checks and the server's token; see
//!   docs/play.md).
//! - this file: the sessions (started, logged, replayed, finished) and the page itself
//!   (`page/`, compiled into the binary).
//!
//! API (JSON in and out; every API request carries the server's `X-Hari-Token`, every episode
//! request the `X-Hari-Tab` token its tab got):
//! `GET /api/info`, `POST /api/episodes {"mode", "split", "task"?}`, `GET /api/episodes/N`,
//! `GET /api/episodes/N/map`, `POST /api/episodes/N/answer {"keep": [..]} | {"node": v}`,
//! `POST /api/episodes/N/act {"intention", "move"?}`, `POST /api/episodes/N/takeover`. Every
//! error reply is `{"code", "error"}` ([`ErrorCode`], the message).

mod api;
pub mod episode;
pub mod http;
pub mod log;
mod server;
pub mod view;

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

use anyhow::Context;
use serde::Serialize;

use crate::eval::{trace_episodes, write_trace};
use crate::framework::{Intention, IntentionEnvConfig};
use crate::han::assistant::HanAssistant;
use crate::han::tasks::{Dataset, Split};
use crate::han::world::World;
use episode::{Act, AgentPair, Mode, PlayEpisode};
use log::{ExchangeLog, Record, now};

use server::server_token;
pub use server::{CONNECTION_LIMIT, serve, token_path};

/// Builds π̂ and ψθ afresh for one assisted episode.
pub type MakeAgent = Box<dyn FnMut() -> anyhow::Result<AgentPair>>;

/// Everything a play server needs.
pub struct PlaySetup {
    pub world: World,
    pub datasets: Vec<Dataset>,
    pub env: IntentionEnvConfig,
    pub assistant: HanAssistant,
    pub seed: u64,
    pub l_max: u32,
    /// The assisted agent's name (traces name assist episodes `<agent>+person`).
    pub agent_name: String,
    /// Preset, world and agent, recorded with every episode: only the same server replays it.
    pub signature: String,
    pub log: PathBuf,
    /// Where every finished episode goes, in `hari eval --trace` format.
    pub trace: PathBuf,
    /// Builds π̂ and ψθ for one assisted episode.
    pub make_agent: MakeAgent,
}

/// An HTTP answer: status, content type, body.
pub struct Reply {
    pub status: u16,
    pub content_type: &'static str,
    pub body: String,
}

/// What an error reply is about, for the page to act on: every error reply's body is
/// `{"code": …, "error": "<message>"}`. The code fixes the HTTP status.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// 400: a malformed request, or a body that does not fit the request (the message says
    /// what is expected).
    BadRequest,
    /// 403: refused by the `Host`, `Origin` or token check, or the map while a person plays
    /// the agent.
    Forbidden,
    /// 404: no such page, API or episode.
    NotFound,
    /// 408: the request did not arrive in time.
    Timeout,
    /// 409: another browser tab plays the episode (this one may take it over).
    TakenOver,
    /// 409: the episode has ended.
    Ended,
    /// 409: not possible at this point of the episode (nothing to answer, an illegal
    /// intention).
    NotNow,
    /// 413: the body is over the limit.
    TooLarge,
    /// 431: the request line and headers are over the limit (code `too_large` too).
    #[serde(rename = "too_large")]
    HeadersTooLarge,
    /// 500: the server failed (the log could not be written, …).
    Internal,
}

impl ErrorCode {
    pub fn status(self) -> u16 {
        match self {
            ErrorCode::BadRequest => 400,
            ErrorCode::Forbidden => 403,
            ErrorCode::NotFound => 404,
            ErrorCode::Timeout => 408,
            ErrorCode::TakenOver | ErrorCode::Ended | ErrorCode::NotNow => 409,
            ErrorCode::TooLarge => 413,
            ErrorCode::HeadersTooLarge => 431,
            ErrorCode::Internal => 500,
        }
    }
}

/// The body of every error reply.
#[derive(Serialize)]
struct ErrorReply<'a> {
    code: ErrorCode,
    error: &'a str,
}

impl Reply {
    fn json(status: u16, v: &impl Serialize) -> Self {
        match serde_json::to_string(v) {
            Ok(body) => Reply {
                status,
                content_type: "application/json",
                body,
            },
            Err(e) => Reply::error(
                ErrorCode::Internal,
                format!("the reply could not be written as JSON: {e}"),
            ),
        }
    }
    fn error(code: ErrorCode, msg: impl Into<String>) -> Self {
        let msg = msg.into();
        let body = serde_json::to_string(&ErrorReply { code, error: &msg })
            .expect("a code and a string are JSON");
        Reply {
            status: code.status(),
            content_type: "application/json",
            body,
        }
    }
}

const PAGE: [(&str, &str, &str); 3] = [
    (
        "/",
        "text/html; charset=utf-8",
        include_str!("page/index.html"),
    ),
    (
        "/app.js",
        "text/javascript; charset=utf-8",
        include_str!("page/app.js"),
    ),
    (
        "/style.css",
        "text/css; charset=utf-8",
        include_str!("page/style.css"),
    ),
];

/// The sessions of one server.
pub struct Play {
    s: PlaySetup,
    episodes: BTreeMap<u64, PlayEpisode>,
    tabs: HashMap<u64, String>,
    log: ExchangeLog,
    next_id: u64,
    /// The secret every API request must carry (`X-Hari-Token`).
    token: String,
}

impl Play {
    /// Opens the log and replays every episode it holds unfinished.
    pub fn new(s: PlaySetup) -> anyhow::Result<Self> {
        let (log, records) = ExchangeLog::open(&s.log)?;
        let token = server_token(&token_path(&s.log))?;
        let mut play = Play {
            s,
            episodes: BTreeMap::new(),
            tabs: HashMap::new(),
            log,
            next_id: 1,
            token,
        };
        play.replay(records)?;
        Ok(play)
    }

    /// Episodes in progress (resumed or started here).
    pub fn running(&self) -> usize {
        self.episodes.values().filter(|p| !p.is_over()).count()
    }

    fn replay(&mut self, records: Vec<(usize, Record)>) -> anyhow::Result<()> {
        let path = self.log.path.display().to_string();
        let ended: Vec<u64> = records
            .iter()
            .filter(|(_, r)| matches!(r, Record::End { .. }))
            .map(|(_, r)| r.episode())
            .collect();
        for (line, r) in records {
            let id = r.episode();
            self.next_id = self.next_id.max(id + 1);
            if ended.contains(&id) {
                continue;
            }
            let at = || format!("{path}:{line}: replaying episode {id}");
            match r {
                Record::Start {
                    mode,
                    split,
                    task_index,
                    tab,
                    seed,
                    server,
                    ..
                } => {
                    anyhow::ensure!(
                        server == self.s.signature,
                        "{path}:{line}: episode {id} is unfinished and was played on a server \
                         with {server}; this one runs {}: start `hari play` with those \
                         options, or give another --log",
                        self.s.signature
                    );
                    let p = self
                        .start_episode(id, mode, split, task_index, seed)
                        .with_context(at)?;
                    self.episodes.insert(id, p);
                    self.tabs.insert(id, tab);
                }
                Record::Takeover { tab, .. } => {
                    self.tabs.insert(id, tab);
                }
                Record::Answer { answer, asked, .. } => {
                    let p = self.episodes.get_mut(&id).with_context(at)?;
                    anyhow::ensure!(
                        p.pending.map(|i| i.name()) == Some(asked.as_str()),
                        "{}: the agent now asks {:?} where the log says {asked}; was the log \
                         written by another build or model?",
                        at(),
                        p.pending.map(|i| i.name())
                    );
                    p.answer(&self.s.world, &self.s.assistant, &answer)
                        .map_err(|e| anyhow::anyhow!("{}: {e}", at()))?;
                }
                Record::Act {
                    intention, r#move, ..
                } => {
                    let intention = intention
                        .parse::<Intention>()
                        .map_err(|e| anyhow::anyhow!("{}: intention {e}", at()))?;
                    let p = self.episodes.get_mut(&id).with_context(at)?;
                    p.act(&self.s.world, &self.s.assistant, Act { intention, r#move })
                        .map_err(|e| anyhow::anyhow!("{}: {e}", at()))?;
                }
                Record::End { .. } => {}
            }
        }
        // An episode whose last exchange was logged but not its end.
        let done: Vec<u64> = self
            .episodes
            .iter()
            .filter(|(_, p)| p.is_over())
            .map(|(&id, _)| id)
            .collect();
        for id in done {
            self.finish(id)?;
        }
        Ok(())
    }

    fn dataset(&self, split: Split) -> anyhow::Result<&Dataset> {
        self.s
            .datasets
            .iter()
            .find(|d| d.header.split == split)
            .with_context(|| format!("split {} is not served", split.name()))
    }

    fn start_episode(
        &mut self,
        id: u64,
        mode: Mode,
        split: Split,
        index: usize,
        seed: u64,
    ) -> anyhow::Result<PlayEpisode> {
        let d = self.dataset(split)?;
        let han = d.tasks.get(index).cloned().with_context(|| {
            format!(
                "task {index}: split {} has tasks 0..{}",
                split.name(),
                d.tasks.len()
            )
        })?;
        let house = self
            .s
            .world
            .house_index(&han.house)
            .with_context(|| format!("task {} names unknown house {}", han.id, han.house))?;
        let task = han.to_task(house);
        let agent = match mode {
            Mode::Assist => Some((self.s.make_agent)()?),
            Mode::Agent => None,
        };
        Ok(PlayEpisode::start(
            &self.s.world,
            &self.s.env,
            &self.s.assistant,
            id,
            mode,
            split,
            index,
            han,
            task,
            agent,
            seed,
        ))
    }

    /// Logs an episode's end and appends its trace line.
    fn finish(&mut self, id: u64) -> anyhow::Result<()> {
        let p = &self.episodes[&id];
        let Some(r) = &p.result else { return Ok(()) };
        let d = self.dataset(p.split)?;
        let one = Dataset {
            header: d.header.clone(),
            tasks: vec![p.han.clone()],
        };
        let agent = match p.mode {
            Mode::Agent => "person".to_string(),
            Mode::Assist => format!("{}+person", self.s.agent_name),
        };
        let mut line = Vec::new();
        let episodes = trace_episodes(
            &agent,
            &one,
            std::slice::from_ref(r),
            &self.s.env,
            self.s.l_max,
        );
        write_trace(&mut line, &episodes)?;
        append_line(&self.s.trace, &line)?;
        let end = Record::End {
            episode: id,
            success: r.success,
            task_error: r.task_error,
            end: format!("{:?}", r.end).to_lowercase(),
            steps: r.steps.len(),
            time: now(),
        };
        self.log.append(&end)
    }
}

/// Appends `line` to `path` and syncs it.
fn append_line(path: &std::path::Path, line: &[u8]) -> anyhow::Result<()> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening the trace {}", path.display()))?;
    f.write_all(line)
        .and_then(|()| f.sync_data())
        .with_context(|| format!("appending to the trace {}", path.display()))
}
