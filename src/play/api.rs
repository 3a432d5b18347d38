//! The HTTP API: routing, the episode requests and their replies.

use std::path::Path;

use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::Value;

use super::episode::{Act, Answer, Mode, PlayEpisode, PlayError};
use super::log::{Record, now};
use super::{ErrorCode, PAGE, Play, Reply, view};
use crate::framework::Intention;
use crate::han::tasks::Split;
use crate::han::world::World;

/// `POST /api/episodes`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CreateRequest {
    #[serde(deserialize_with = "mode")]
    mode: Mode,
    #[serde(deserialize_with = "split")]
    split: Split,
    /// The task's index in the split (checked, and any bad value named, once the split's size
    /// is known); none or `null`: the next one this mode has not played.
    #[serde(default, deserialize_with = "index")]
    task: Option<Value>,
}

/// `POST /api/episodes/N/act`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ActRequest {
    #[serde(deserialize_with = "intention")]
    intention: Intention,
    /// For `do`: the move's index among the viewpoint's neighbours.
    #[serde(default, deserialize_with = "move_index")]
    r#move: Option<usize>,
}

const CREATE_FORM: &str = r#"{"mode": "assist" | "agent", "split": "<split>", "task": <index>}"#;
const ANSWER_FORM: &str = r#"{"keep": [<feature set indices>]} or {"node": <viewpoint>}"#;
const ACT_FORM: &str =
    r#"{"intention": "cur" | "goal" | "sub" | "do" | "done", "move": <index, for do>}"#;

/// A field given by name (`mode`, `split`, `intention`): an error names the field and the
/// names it may take.
fn named<'de, D: Deserializer<'de>, T>(
    d: D,
    parse: impl FnOnce(&str) -> Result<T, String>,
) -> Result<T, D::Error> {
    let v = Value::deserialize(d)?;
    parse(v.as_str().unwrap_or_default()).map_err(D::Error::custom)
}

fn mode<'de, D: Deserializer<'de>>(d: D) -> Result<Mode, D::Error> {
    named(d, Mode::parse)
}

fn split<'de, D: Deserializer<'de>>(d: D) -> Result<Split, D::Error> {
    named(d, |s| Split::parse(s).map_err(|e| format!("split: {e}")))
}

fn intention<'de, D: Deserializer<'de>>(d: D) -> Result<Intention, D::Error> {
    named(d, |s| {
        s.parse::<Intention>().map_err(|e| format!("intention {e}"))
    })
}

/// The task index, checked against its split's size once the split is known.
fn index<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Value>, D::Error> {
    Value::deserialize(d).map(|v| Some(v).filter(|v| !v.is_null()))
}

fn move_index<'de, D: Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
    match Value::deserialize(d)? {
        Value::Null => Ok(None),
        m => m
            .as_u64()
            .map(|m| Some(m as usize))
            .ok_or_else(|| D::Error::custom(format!("move {m}: expected a move index (0, 1, …)"))),
    }
}

/// `GET /api/info`.
#[derive(Serialize)]
struct InfoReply<'a> {
    agent: &'a str,
    log: &'a Path,
    server: &'a str,
    splits: Vec<SplitInfo>,
    trace: &'a Path,
}

/// A split the server serves, and its number of tasks.
#[derive(Serialize)]
struct SplitInfo {
    name: &'static str,
    tasks: usize,
}

fn play_error(e: PlayError) -> Reply {
    let code = match e {
        PlayError::Invalid(_) => ErrorCode::BadRequest,
        PlayError::Over(_) => ErrorCode::Ended,
        PlayError::NotNow(_) => ErrorCode::NotNow,
    };
    Reply::error(code, e.to_string())
}

/// A failure of the server itself (the log or trace not written, …).
fn internal(e: anyhow::Error) -> Reply {
    Reply::error(ErrorCode::Internal, format!("{e:#}"))
}

impl Play {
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
                    ErrorCode::NotFound,
                    format!("no episode {id} on this server (start one with POST /api/episodes)"),
                )),
            },
            _ => Err(Reply::error(
                ErrorCode::NotFound,
                format!("no such page or API: {method} {path}"),
            )),
        };
        result.unwrap_or_else(|e| e)
    }

    fn info(&self) -> Reply {
        let splits = self
            .s
            .datasets
            .iter()
            .map(|d| SplitInfo {
                name: d.header.split.name(),
                tasks: d.tasks.len(),
            })
            .collect();
        Reply::json(
            200,
            &InfoReply {
                agent: &self.s.agent_name,
                log: &self.log.path,
                server: &self.s.signature,
                splits,
                trace: &self.s.trace,
            },
        )
    }

    fn create(&mut self, body: &str) -> Result<Reply, Reply> {
        let CreateRequest { mode, split, task } = parse_body(body, CREATE_FORM)?;
        let n = self
            .dataset(split)
            .map_err(|e| Reply::error(ErrorCode::BadRequest, e.to_string()))?
            .tasks
            .len();
        let index = match task {
            None => self.next_task(mode, split, n),
            Some(t) => match t.as_u64() {
                Some(i) if (i as usize) < n => i as usize,
                _ => {
                    return Err(Reply::error(
                        ErrorCode::BadRequest,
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
            .map_err(internal)?;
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
        self.log.append(&start).map_err(internal)?;
        self.next_id += 1;
        self.episodes.insert(id, p);
        self.tabs.insert(id, tab.clone());
        self.finish(id).map_err(internal)?;
        let mut view = self.view(id);
        view.tab = Some(tab);
        Ok(Reply::json(201, &view))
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

    fn view(&self, id: u64) -> view::EpisodeView {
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
                .map_err(internal)?;
            self.tabs.insert(id, tab.clone());
            let mut view = self.view(id);
            view.tab = Some(tab);
            return Ok(Reply::json(200, &view));
        }
        if tab != self.tabs.get(&id).map(String::as_str) {
            return Err(Reply::error(
                ErrorCode::TakenOver,
                format!(
                    "episode {id} is being played in another browser tab; close this one, or \
                     take the episode over here (POST /api/episodes/{id}/takeover)"
                ),
            ));
        }
        let p = &self.episodes[&id];
        match (method, rest) {
            ("GET", []) => Ok(Reply::json(200, &self.view(id))),
            ("GET", ["map"]) => {
                if p.mode == Mode::Agent && !p.is_over() {
                    return Err(Reply::error(
                        ErrorCode::Forbidden,
                        "the map stays hidden while a person plays the agent: the agent sees \
                         only its descriptions",
                    ));
                }
                Ok(Reply::json(200, &view::map_view(&self.s.world, p)))
            }
            ("POST", ["answer"]) => self.answer(id, body),
            ("POST", ["act"]) => self.act(id, body),
            _ => Err(Reply::error(
                ErrorCode::NotFound,
                format!(
                    "no such episode API: {method} /api/episodes/{id}/{}",
                    rest.join("/")
                ),
            )),
        }
    }

    fn answer(&mut self, id: u64, body: &str) -> Result<Reply, Reply> {
        let answer = parse_object(body, ANSWER_FORM)?;
        let answer: Answer = serde_json::from_value(answer)
            .map_err(|_| Reply::error(ErrorCode::BadRequest, format!("expected {ANSWER_FORM}")))?;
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
            proposed: proposed.map(|p| p.answer()),
            answer: answer.clone(),
            text,
            time: now(),
        };
        self.log.append(&record).map_err(internal)?;
        let p = self.episodes.get_mut(&id).expect("checked");
        p.answer(world, assistant, &answer).map_err(play_error)?;
        self.finish(id).map_err(internal)?;
        Ok(Reply::json(200, &self.view(id)))
    }

    fn act(&mut self, id: u64, body: &str) -> Result<Reply, Reply> {
        let ActRequest { intention, r#move } = parse_body(body, ACT_FORM)?;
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
        self.log.append(&record).map_err(internal)?;
        let p = self.episodes.get_mut(&id).expect("checked");
        p.act(world, assistant, act).map_err(play_error)?;
        self.finish(id).map_err(internal)?;
        Ok(Reply::json(200, &self.view(id)))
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

/// A request body as `T`: a JSON object of the form `expected` (named in every error).
fn parse_body<T: DeserializeOwned>(body: &str, expected: &str) -> Result<T, Reply> {
    let v = parse_object(body, expected)?;
    serde_json::from_value(v).map_err(|e| {
        Reply::error(
            ErrorCode::BadRequest,
            format!("{e}; the request body should be {expected}"),
        )
    })
}

/// A request body that is a JSON object, as a [`Value`].
fn parse_object(body: &str, expected: &str) -> Result<Value, Reply> {
    match serde_json::from_str::<Value>(body) {
        Ok(v @ Value::Object(_)) => Ok(v),
        Ok(_) => Err(Reply::error(
            ErrorCode::BadRequest,
            format!("expected a JSON object: {expected}"),
        )),
        Err(e) => Err(Reply::error(
            ErrorCode::BadRequest,
            format!("the request body is not valid JSON ({e}); expected {expected}"),
        )),
    }
}
