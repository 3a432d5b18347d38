//! `hari play`: a person in the loop, in a local web page.
//!
//! - [`episode`]: one episode driven step by step, the person answering (assist mode) or acting
//!   (agent mode).
//! - [`log`]: the exchange log (append, flush and sync per exchange; replayed on restart).
//! - [`view`]: what the page shows (descriptions as text, the episode in the person's role, the
//!   map).
//! - [`http`]: the HTTP/1.1 it speaks (one request per connection, size and time limits).
//! - this file: the sessions and the HTTP API (127.0.0.1 only, one thread: π̂ and ψθ stay on
//!   it), who may call it (the `Host` and `Origin` checks and the server's token; see
//!   docs/play.md), and the page itself (`page/`, compiled into the binary).
//!
//! API (JSON in and out; every API request carries the server's `X-Hari-Token`, every episode
//! request the `X-Hari-Tab` token its tab got):
//! `GET /api/info`, `POST /api/episodes {"mode", "split", "task"?}`, `GET /api/episodes/N`,
//! `GET /api/episodes/N/map`, `POST /api/episodes/N/answer {"keep": [..]} | {"node": v}`,
//! `POST /api/episodes/N/act {"intention", "move"?}`, `POST /api/episodes/N/takeover`.

pub mod episode;
pub mod http;
pub mod log;
pub mod view;

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

use anyhow::Context;
use serde_json::{Value, json};

use crate::eval::{trace_episodes, write_trace};
use crate::framework::{Intention, IntentionEnvConfig};
use crate::han::assistant::HanAssistant;
use crate::han::tasks::{Dataset, Split};
use crate::han::world::World;
use episode::{Act, AgentPair, Answer, Mode, PlayEpisode, PlayError};
use log::{ExchangeLog, Record, now};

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

impl Reply {
    fn json(status: u16, v: Value) -> Self {
        Reply {
            status,
            content_type: "application/json",
            body: v.to_string(),
        }
    }
    fn error(status: u16, msg: impl Into<String>) -> Self {
        Reply::json(status, json!({"error": msg.into()}))
    }
}

fn play_error(e: PlayError) -> Reply {
    match e {
        PlayError::Invalid(m) => Reply::error(400, m),
        e => Reply::error(409, e.to_string()),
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
                    let intention = parse_intention(&intention).map_err(anyhow::Error::msg)?;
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

    /// Answers one API or page request.
    pub fn handle(&mut self, method: &str, url: &str, tab: Option<&str>, body: &str) -> Reply {
        let path = url.split('?').next().unwrap_or("");
        if method == "GET"
            && let Some(&(_, ct, page)) = PAGE.iter().find(|(p, _, _)| *p == path)
        {
            return Reply {
                status: 200,
                content_type: ct,
                body: page.to_string(),
            };
        }
        if path == "/favicon.ico" {
            return Reply {
                status: 204,
                content_type: "image/x-icon",
                body: String::new(),
            };
        }
        let parts: Vec<&str> = path.trim_matches('/').split('/').collect();
        let result = match (method, parts.as_slice()) {
            ("GET", ["api", "info"]) => Ok(self.info()),
            ("POST", ["api", "episodes"]) => self.create(body),
            (m, ["api", "episodes", id, rest @ ..]) => match id.parse::<u64>() {
                Ok(id) if self.episodes.contains_key(&id) => {
                    self.on_episode(m, id, rest, tab, body)
                }
                _ => Err(Reply::error(
                    404,
                    format!("no episode {id} on this server (start one with POST /api/episodes)"),
                )),
            },
            _ => Err(Reply::error(
                404,
                format!("no such page or API: {method} {path}"),
            )),
        };
        result.unwrap_or_else(|e| e)
    }

    fn info(&self) -> Reply {
        let splits: Vec<Value> = self
            .s
            .datasets
            .iter()
            .map(|d| json!({"name": d.header.split.name(), "tasks": d.tasks.len()}))
            .collect();
        Reply::json(
            200,
            json!({
                "server": self.s.signature,
                "agent": self.s.agent_name,
                "splits": splits,
                "log": self.log.path,
                "trace": self.s.trace,
            }),
        )
    }

    fn create(&mut self, body: &str) -> Result<Reply, Reply> {
        let v = parse_body(
            body,
            r#"{"mode": "assist" | "agent", "split": "<split>", "task": <index>}"#,
        )?;
        let mode =
            Mode::parse(v["mode"].as_str().unwrap_or("")).map_err(|e| Reply::error(400, e))?;
        let split = Split::parse(v["split"].as_str().unwrap_or(""))
            .map_err(|e| Reply::error(400, format!("split: {e}")))?;
        let n = self
            .dataset(split)
            .map_err(|e| Reply::error(400, e.to_string()))?
            .tasks
            .len();
        let index = match &v["task"] {
            Value::Null => self.next_task(mode, split, n),
            t => match t.as_u64() {
                Some(i) if (i as usize) < n => i as usize,
                _ => {
                    return Err(Reply::error(
                        400,
                        format!("task {t}: split {} has tasks 0..{n}", split.name()),
                    ));
                }
            },
        };
        let id = self.next_id;
        let seed = crate::streams::Stream::PlayEpisode(id).seed(self.s.seed);
        let tab = format!("{:016x}", rand::random::<u64>());
        let p = self
            .start_episode(id, mode, split, index, seed)
            .map_err(|e| Reply::error(500, format!("{e:#}")))?;
        let start = Record::Start {
            episode: id,
            mode,
            split,
            task_index: index,
            task_id: p.han.id,
            house: p.han.house.clone(),
            tab: tab.clone(),
            seed,
            server: self.s.signature.clone(),
            time: now(),
        };
        self.log
            .append(&start)
            .map_err(|e| Reply::error(500, format!("{e:#}")))?;
        self.next_id += 1;
        self.episodes.insert(id, p);
        self.tabs.insert(id, tab.clone());
        self.finish(id)
            .map_err(|e| Reply::error(500, format!("{e:#}")))?;
        let mut view = self.view(id);
        view["tab"] = json!(tab);
        Ok(Reply::json(201, view))
    }

    /// The first task of `split` no episode of `mode` has started yet (cycling).
    fn next_task(&self, mode: Mode, split: Split, n: usize) -> usize {
        let played = self
            .episodes
            .values()
            .filter(|p| p.mode == mode && p.split == split)
            .count();
        played % n.max(1)
    }

    fn view(&self, id: u64) -> Value {
        view::episode_view(&self.s.world, &self.s.assistant, &self.episodes[&id])
    }

    fn on_episode(
        &mut self,
        method: &str,
        id: u64,
        rest: &[&str],
        tab: Option<&str>,
        body: &str,
    ) -> Result<Reply, Reply> {
        if rest == ["takeover"] && method == "POST" {
            let tab = format!("{:016x}", rand::random::<u64>());
            self.log
                .append(&Record::Takeover {
                    episode: id,
                    tab: tab.clone(),
                    time: now(),
                })
                .map_err(|e| Reply::error(500, format!("{e:#}")))?;
            self.tabs.insert(id, tab.clone());
            let mut view = self.view(id);
            view["tab"] = json!(tab);
            return Ok(Reply::json(200, view));
        }
        if tab != self.tabs.get(&id).map(String::as_str) {
            return Err(Reply::error(
                409,
                format!(
                    "episode {id} is being played in another browser tab; close this one, or \
                     take the episode over here (POST /api/episodes/{id}/takeover)"
                ),
            ));
        }
        let p = &self.episodes[&id];
        match (method, rest) {
            ("GET", []) => Ok(Reply::json(200, self.view(id))),
            ("GET", ["map"]) => {
                if p.mode == Mode::Agent && !p.is_over() {
                    return Err(Reply::error(
                        403,
                        "the map stays hidden while a person plays the agent: the agent sees \
                         only its descriptions",
                    ));
                }
                Ok(Reply::json(200, view::map_view(&self.s.world, p)))
            }
            ("POST", ["answer"]) => self.answer(id, body),
            ("POST", ["act"]) => self.act(id, body),
            _ => Err(Reply::error(
                404,
                format!(
                    "no such episode API: {method} /api/episodes/{id}/{}",
                    rest.join("/")
                ),
            )),
        }
    }

    fn answer(&mut self, id: u64, body: &str) -> Result<Reply, Reply> {
        let expected = r#"{"keep": [<feature set indices>]} or {"node": <viewpoint>}"#;
        let v = parse_body(body, expected)?;
        let answer: Answer = serde_json::from_value(v)
            .map_err(|_| Reply::error(400, format!("expected {expected}")))?;
        let (world, assistant) = (&self.s.world, &self.s.assistant);
        let p = self.episodes.get_mut(&id).expect("checked");
        let (t, asked) = (p.ep.t, p.pending);
        let proposed = p.proposal(world, assistant);
        // A bad answer is neither logged nor applied.
        p.validate_answer(world, assistant, &answer)
            .map_err(play_error)?;
        let text = answer_text(world, p, &answer);
        let record = Record::Answer {
            episode: id,
            t,
            asked: asked.map_or("", |i| i.name()).to_string(),
            proposed: match &proposed {
                Some(episode::Proposal::Describe { keep, .. }) => json!({"keep": keep}),
                Some(episode::Proposal::Subgoal { node }) => json!({"node": node}),
                None => Value::Null,
            },
            answer: answer.clone(),
            text,
            time: now(),
        };
        self.log
            .append(&record)
            .map_err(|e| Reply::error(500, format!("{e:#}")))?;
        let p = self.episodes.get_mut(&id).expect("checked");
        p.answer(world, assistant, &answer).map_err(play_error)?;
        self.finish(id)
            .map_err(|e| Reply::error(500, format!("{e:#}")))?;
        Ok(Reply::json(200, self.view(id)))
    }

    fn act(&mut self, id: u64, body: &str) -> Result<Reply, Reply> {
        let expected =
            r#"{"intention": "cur" | "goal" | "sub" | "do" | "done", "move": <index, for do>}"#;
        let v = parse_body(body, expected)?;
        let intention = parse_intention(v["intention"].as_str().unwrap_or(""))
            .map_err(|e| Reply::error(400, e))?;
        let r#move = match &v["move"] {
            Value::Null => None,
            m => Some(m.as_u64().ok_or_else(|| {
                Reply::error(400, format!("move {m}: expected a move index (0, 1, …)"))
            })? as usize),
        };
        let act = Act { intention, r#move };
        let (world, assistant) = (&self.s.world, &self.s.assistant);
        let p = self.episodes.get_mut(&id).expect("checked");
        let t = p.ep.t;
        p.validate_act(world, act).map_err(play_error)?;
        let record = Record::Act {
            episode: id,
            t,
            intention: intention.name().to_string(),
            r#move,
            text: Vec::new(),
            time: now(),
        };
        self.log
            .append(&record)
            .map_err(|e| Reply::error(500, format!("{e:#}")))?;
        let p = self.episodes.get_mut(&id).expect("checked");
        p.act(world, assistant, act).map_err(play_error)?;
        self.finish(id)
            .map_err(|e| Reply::error(500, format!("{e:#}")))?;
        Ok(Reply::json(200, self.view(id)))
    }
}

/// The person's answer as text, for the log.
fn answer_text(world: &World, p: &PlayEpisode, answer: &Answer) -> Vec<String> {
    match answer {
        Answer::Node { node } => vec![format!("subgoal: viewpoint {node}")],
        Answer::Keep { keep } => {
            let Some(top) = p.ep.stack.top() else {
                return Vec::new();
            };
            let node = match p.pending {
                Some(Intention::Goal) => top.goal.node,
                _ => p.ep.state.node,
            };
            let mut all = Vec::new();
            world.edit_candidates(p.ep.state.house, node, &mut all);
            keep.iter()
                .filter_map(|&k| all.get(k))
                .map(|c| view::feature_text(world, &c.feature))
                .collect()
        }
    }
}

pub fn parse_intention(s: &str) -> Result<Intention, String> {
    Intention::ALL
        .into_iter()
        .find(|i| i.name() == s)
        .ok_or_else(|| format!("intention '{s}': expected cur, goal, sub, do or done"))
}

fn parse_body(body: &str, expected: &str) -> Result<Value, Reply> {
    match serde_json::from_str::<Value>(body) {
        Ok(v @ Value::Object(_)) => Ok(v),
        Ok(_) => Err(Reply::error(
            400,
            format!("expected a JSON object: {expected}"),
        )),
        Err(e) => Err(Reply::error(
            400,
            format!("the request body is not valid JSON ({e}); expected {expected}"),
        )),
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

/// Where the server's token is kept: beside the log (`<log>.token`, readable by its owner
/// only), so that a server restarted on the same log keeps it and an open page goes on.
pub fn token_path(log: &std::path::Path) -> PathBuf {
    let mut name = log.file_name().unwrap_or_default().to_os_string();
    name.push(".token");
    log.with_file_name(name)
}

fn is_token_text(t: &str) -> bool {
    t.len() == 32
        && t.bytes()
            .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase())
}

/// The token kept at `path`, or a fresh one written there: 32 hex digits from the thread RNG
/// (seeded by the OS, never by the experiment's seed: no experiment number depends on it).
fn server_token(path: &std::path::Path) -> anyhow::Result<String> {
    use std::io::Write;
    if let Ok(t) = std::fs::read_to_string(path)
        && is_token_text(t.trim())
    {
        restrict(path);
        return Ok(t.trim().to_string());
    }
    let token = format!("{:032x}", rand::random::<u128>());
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
    let mut f = options
        .open(path)
        .with_context(|| format!("writing the server's token to {}", path.display()))?;
    restrict(path);
    f.write_all(format!("{token}\n").as_bytes())
        .and_then(|()| f.sync_data())
        .with_context(|| format!("writing the server's token to {}", path.display()))?;
    Ok(token)
}

/// Owner-only permissions (best effort).
fn restrict(path: &std::path::Path) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600));
    }
    #[cfg(not(unix))]
    let _ = path;
}

/// Equal secrets, in time that depends only on their lengths.
fn same_secret(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// The page itself (and the favicon): served to anyone this server's `Host` check lets in,
/// without the token, so that the printed address opens.
fn is_public(method: &str, path: &str) -> bool {
    matches!(method, "GET" | "HEAD")
        && (path == "/favicon.ico" || PAGE.iter().any(|(p, _, _)| *p == path))
}

/// Who may call a server bound to `port`: see [`Gate::admit`].
struct Gate {
    port: u16,
    token: String,
    token_file: PathBuf,
}

impl Gate {
    /// Admits `head` or says why not (403): its `Host` must be this server's (against DNS
    /// rebinding), a request other than GET and HEAD must come with no `Origin` or this
    /// server's (against cross-site forms and fetches), and every request but the page's own
    /// must carry the token.
    fn admit(&self, head: &http::Head) -> Result<(), Reply> {
        let port = self.port;
        let own = [format!("127.0.0.1:{port}"), format!("localhost:{port}")];
        let hosts: Vec<&str> = head.all("Host").collect();
        let [host] = hosts[..] else {
            return Err(Reply::error(
                403,
                format!(
                    "a request needs exactly one Host header, {} or {}",
                    own[0], own[1]
                ),
            ));
        };
        if !own.iter().any(|o| o.eq_ignore_ascii_case(host)) {
            return Err(Reply::error(
                403,
                format!(
                    "Host {host:?} is not this server: open http://127.0.0.1:{port}/ (or \
                     localhost:{port})"
                ),
            ));
        }
        if !matches!(head.method.as_str(), "GET" | "HEAD") {
            for origin in head.all("Origin") {
                if !own
                    .iter()
                    .any(|o| origin.eq_ignore_ascii_case(&format!("http://{o}")))
                {
                    return Err(Reply::error(
                        403,
                        format!(
                            "cross-origin request refused: {} from Origin {origin:?}, not this \
                             server's page (http://127.0.0.1:{port})",
                            head.method
                        ),
                    ));
                }
            }
        }
        if is_public(&head.method, head.path()) {
            return Ok(());
        }
        let tokens: Vec<&str> = head.all("X-Hari-Token").collect();
        match tokens[..] {
            [t] if same_secret(t.as_bytes(), self.token.as_bytes()) => Ok(()),
            _ => Err(Reply::error(
                403,
                format!(
                    "missing or wrong X-Hari-Token: open the address `hari play` printed in \
                     its terminal when it started (http://127.0.0.1:{port}/?token=…); the \
                     token is also in {}",
                    self.token_file.display()
                ),
            )),
        }
    }
}

/// An admitted request, read whole, for the thread that holds [`Play`]; its answer goes back
/// on `reply`.
struct Admitted {
    method: String,
    target: String,
    tab: Option<String>,
    body: String,
    reply: std::sync::mpsc::Sender<Reply>,
}

/// One connection, on its own thread: reads one request (within [`http`]'s limits), admits it
/// or not, has `play` answer it, writes the answer.
fn connection(
    mut stream: std::net::TcpStream,
    gate: &Gate,
    play: &std::sync::mpsc::Sender<Admitted>,
) {
    let deadline = std::time::Instant::now() + http::DEADLINE;
    let refused = |f: http::Failure| match f {
        http::Failure::Refuse(status, msg) => Some(Reply::error(status, msg)),
        http::Failure::Gone => None,
    };
    let head = match http::read_head(&mut stream, deadline) {
        Ok(head) => head,
        Err(f) => {
            if let Some(r) = refused(f) {
                http::respond(
                    stream,
                    r.status,
                    r.content_type,
                    r.body.as_bytes(),
                    false,
                    true,
                );
            }
            return;
        }
    };
    let head_only = head.method == "HEAD";
    let (reply, unread) = match gate.admit(&head) {
        Err(r) => (r, true),
        Ok(()) => match http::read_body(&mut stream, &head, deadline) {
            Err(f) => match refused(f) {
                Some(r) => (r, true),
                None => return,
            },
            Ok(body) => match String::from_utf8(body) {
                Err(_) => (
                    Reply::error(400, "the request body is not UTF-8 text"),
                    false,
                ),
                Ok(body) => {
                    let (tx, rx) = std::sync::mpsc::channel();
                    let rq = Admitted {
                        // HEAD is answered as GET is (every GET only reads), without the body.
                        method: if head_only {
                            "GET".into()
                        } else {
                            head.method.clone()
                        },
                        target: head.target.clone(),
                        tab: head.get("X-Hari-Tab").map(str::to_string),
                        body,
                        reply: tx,
                    };
                    match play.send(rq).ok().and_then(|()| rx.recv().ok()) {
                        Some(r) => (r, false),
                        None => return, // the server is stopping
                    }
                }
            },
        },
    };
    http::respond(
        stream,
        reply.status,
        reply.content_type,
        reply.body.as_bytes(),
        head_only,
        unread,
    );
}

/// The most connections read at once; the next waits in the listen queue until one ends.
pub const CONNECTION_LIMIT: usize = 32;

/// Serves `play` on 127.0.0.1:`port` (0: any free port) until the process ends; `ready` gets
/// the address to open (with the token) once the socket listens. Each connection is read and
/// answered on its own thread (at most [`CONNECTION_LIMIT`] at once), so that a slow client
/// holds up only itself; every request is handled on this thread, one at a time (π̂ and ψθ
/// stay on it).
pub fn serve(mut play: Play, port: u16, ready: impl FnOnce(&str)) -> anyhow::Result<()> {
    use std::sync::{Arc, Condvar, Mutex, mpsc};
    let listener = std::net::TcpListener::bind(("127.0.0.1", port))
        .with_context(|| format!("listening on 127.0.0.1:{port}"))?;
    let addr = listener.local_addr().context("the listening address")?;
    let gate = Arc::new(Gate {
        port: addr.port(),
        token: play.token.clone(),
        token_file: token_path(&play.log.path),
    });
    let (to_play, requests) = mpsc::channel::<Admitted>();
    let open = Arc::new((Mutex::new(0usize), Condvar::new()));
    std::thread::Builder::new()
        .name("hari-play-accept".into())
        .spawn(move || {
            for stream in listener.incoming() {
                let stream = match stream {
                    Ok(s) => s,
                    Err(e) => {
                        // (e.g. out of file descriptors: wait a moment rather than spin)
                        eprintln!("hari play: accepting a connection: {e}");
                        std::thread::sleep(std::time::Duration::from_millis(50));
                        continue;
                    }
                };
                {
                    let (count, freed) = &*open;
                    let mut n = count.lock().unwrap_or_else(|e| e.into_inner());
                    while *n >= CONNECTION_LIMIT {
                        n = freed.wait(n).unwrap_or_else(|e| e.into_inner());
                    }
                    *n += 1;
                }
                let (gate, to_play, slot) = (gate.clone(), to_play.clone(), open.clone());
                let spawned = std::thread::Builder::new()
                    .name("hari-play-connection".into())
                    .spawn(move || {
                        connection(stream, &gate, &to_play);
                        let (count, freed) = &*slot;
                        *count.lock().unwrap_or_else(|e| e.into_inner()) -= 1;
                        freed.notify_one();
                    });
                if let Err(e) = spawned {
                    eprintln!("hari play: starting a connection thread: {e}");
                    let (count, _) = &*open;
                    *count.lock().unwrap_or_else(|e| e.into_inner()) -= 1;
                }
            }
        })
        .context("starting the accept thread")?;
    ready(&play.url(addr));
    for rq in requests {
        let reply = play.handle(&rq.method, &rq.target, rq.tab.as_deref(), &rq.body);
        let _ = rq.reply.send(reply);
    }
    anyhow::bail!("hari play: the accept thread stopped")
}

impl Play {
    /// The address to open: this server's page, with its token.
    pub fn url(&self, addr: std::net::SocketAddr) -> String {
        format!("http://{addr}/?token={}", self.token)
    }
}
