//! The HTTP API: routing, the episode requests and their replies.

use serde_json::{Value, json};

use super::episode::{self, Act, Answer, Mode, PlayEpisode, PlayError};
use super::log::{Record, now};
use super::{PAGE, Play, Reply, parse_intention, view};
use crate::framework::Intention;
use crate::han::tasks::Split;
use crate::han::world::World;

fn play_error(e: PlayError) -> Reply {
    match e {
        PlayError::Invalid(m) => Reply::error(400, m),
        e => Reply::error(409, e.to_string()),
    }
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
