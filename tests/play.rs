//! `hari play`: the person-in-the-loop episode driver and its HTTP API, run as a real server
//! process on 127.0.0.1 (the page itself is driven in a browser by tests/play_browser.rs).

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};

use rand::SeedableRng;
use serde_json::{Value, json};

use hari::agents::{NoisyOracle, RandomBudgets};
use hari::config::Preset;
use hari::framework::{Intention, Rng, Rollout};
use hari::han::assistant::HanAssistant;
use hari::han::description::{DescKind, HanDesc};
use hari::han::source::{WorldSource, datasets, load_world};
use hari::han::tasks::Split;
use hari::play::episode::{AgentPair, Answer, Mode, PlayEpisode, Proposal};

/// A `hari play` process on a free port, killed (SIGKILL) when dropped.
struct Server {
    child: Child,
    url: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `hari play` on tiny with a fast, untrained agent (`agent`, default random_matched, on a
/// noisy oracle π̂).
fn play_command(log: &Path, agent: Option<&str>) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hari"));
    c.args(["play", "--preset", "tiny", "--port", "0", "--quiet"])
        .args([
            "--exec",
            "noisy:0.8",
            "--agent",
            agent.unwrap_or("random_matched"),
        ])
        .arg("--log")
        .arg(log);
    c
}

fn spawn(log: &Path) -> Server {
    let mut child = play_command(log, None)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("hari play starts");
    let url = common::serving_url(&mut child)
        .trim_end_matches('/')
        .to_string();
    Server { child, url }
}

/// One API call: status and JSON body (errors included).
fn call(
    s: &Server,
    method: &str,
    path: &str,
    tab: Option<&str>,
    body: Option<&str>,
) -> (u16, Value) {
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .into();
    let mut rq = ureq::http::Request::builder()
        .method(method)
        .uri(format!("{}{path}", s.url));
    if let Some(t) = tab {
        rq = rq.header("X-Hari-Tab", t);
    }
    let res = match body {
        Some(b) => agent.run(
            rq.header("Content-Type", "application/json")
                .body(b.to_string())
                .unwrap(),
        ),
        None => agent.run(rq.body(()).unwrap()),
    };
    let mut r = res.unwrap_or_else(|e| panic!("{method} {path}: {e}"));
    let status = r.status().as_u16();
    (status, r.body_mut().read_json().unwrap_or(Value::Null))
}

fn error_of(v: &Value) -> &str {
    v["error"].as_str().unwrap_or("")
}

fn start(s: &Server, mode: &str, task: usize) -> (u64, String, Value) {
    let body = json!({"mode": mode, "split": "val_unseen_str", "task": task}).to_string();
    let (st, v) = call(s, "POST", "/api/episodes", None, Some(&body));
    assert_eq!(st, 201, "{v}");
    (
        v["id"].as_u64().unwrap(),
        v["tab"].as_str().unwrap().to_string(),
        v,
    )
}

/// Answers what the simulated assistant proposes, dropping the last kept feature set of every
/// description (a person's edit), until the episode ends; returns the last view.
fn assist_to_end(s: &Server, id: u64, tab: &str, mut v: Value) -> Value {
    while !v["over"].as_bool().unwrap() {
        let p = &v["pending"];
        let body = if let Some(c) = p["candidates"].as_array() {
            let mut keep: Vec<u64> = c
                .iter()
                .filter(|c| c["kept"].as_bool().unwrap())
                .map(|c| c["index"].as_u64().unwrap())
                .collect();
            if keep.len() > 1 {
                keep.pop();
            }
            json!({"keep": keep})
        } else {
            json!({"node": p["suggested"]})
        };
        let (st, next) = call(
            s,
            "POST",
            &format!("/api/episodes/{id}/answer"),
            Some(tab),
            Some(&body.to_string()),
        );
        assert_eq!(st, 200, "{next}");
        v = next;
    }
    v
}

#[test]
fn the_api_refuses_bad_input_with_clear_messages() {
    let dir = tempfile::tempdir().unwrap();
    let s = spawn(&dir.path().join("ex.jsonl"));
    let (st, info) = call(&s, "GET", "/api/info", None, None);
    assert_eq!(st, 200);
    assert_eq!(info["splits"].as_array().unwrap().len(), 6, "{info}");
    let page = ureq::get(&format!("{}/", s.url)).call().unwrap();
    assert_eq!(page.status().as_u16(), 200);

    let post = |body: &str| call(&s, "POST", "/api/episodes", None, Some(body));
    let (st, v) = post("{not json");
    assert_eq!(st, 400);
    assert!(error_of(&v).contains("not valid JSON"), "{v}");
    let (st, v) = post(r#"{"mode": "boss", "split": "val_unseen_str"}"#);
    assert_eq!(st, 400);
    assert!(error_of(&v).contains("expected assist or agent"), "{v}");
    let (st, v) = post(r#"{"mode": "agent", "split": "val_nowhere"}"#);
    assert_eq!(st, 400);
    assert!(
        error_of(&v).contains("val_unseen_env"),
        "lists the splits: {v}"
    );
    let (st, v) = post(r#"{"mode": "agent", "split": "val_unseen_str", "task": 100000}"#);
    assert_eq!(st, 400);
    assert!(error_of(&v).contains("has tasks 0.."), "{v}");
    let (st, v) = call(&s, "GET", "/api/episodes/99", None, None);
    assert_eq!(st, 404);
    assert!(error_of(&v).contains("no episode 99"), "{v}");

    // Agent mode.
    let (id, tab, v) = start(&s, "agent", 0);
    assert!(
        v.get("agent_node").is_none(),
        "the person-agent never sees its true viewpoint"
    );
    let ep = format!("/api/episodes/{id}");
    let act = |body: &str, tab: &str| call(&s, "POST", &format!("{ep}/act"), Some(tab), Some(body));
    let (st, v) = call(&s, "GET", &format!("{ep}/map"), Some(&tab), None);
    assert_eq!(st, 403, "the map is hidden from the agent: {v}");
    let (st, v) = call(&s, "GET", &ep, Some("someone-else"), None);
    assert_eq!(st, 409);
    assert!(error_of(&v).contains("another browser tab"), "{v}");
    let (st, v) = act(r#"{"intention": "fly"}"#, &tab);
    assert_eq!(st, 400);
    assert!(
        error_of(&v).contains("expected cur, goal, sub, do or done"),
        "{v}"
    );
    let (st, v) = act(r#"{"intention": "do"}"#, &tab);
    assert_eq!(st, 400);
    assert!(error_of(&v).contains("do needs a move"), "{v}");
    let (st, v) = act(r#"{"intention": "do", "move": 99}"#, &tab);
    assert_eq!(st, 400);
    assert!(error_of(&v).contains("move 99"), "{v}");
    let (st, v) = act(r#"{"intention": "goal", "move": 0}"#, &tab);
    assert_eq!(st, 400, "{v}");
    let (st, v) = call(
        &s,
        "POST",
        &format!("{ep}/answer"),
        Some(&tab),
        Some(r#"{"node": 1}"#),
    );
    assert_eq!(st, 409);
    assert!(error_of(&v).contains("nothing to answer"), "{v}");
    // L = 2: one Sub fills the stack, a second is not legal.
    let (st, v) = act(r#"{"intention": "sub"}"#, &tab);
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["stack"]["len"], 2);
    assert!(!v["legal"].as_array().unwrap().contains(&json!("sub")));
    let (st, v) = act(r#"{"intention": "sub"}"#, &tab);
    assert_eq!(st, 409);
    assert!(error_of(&v).contains("not legal now"), "{v}");
    // A second tab takes over; the first one is then refused.
    let (st, v) = call(&s, "POST", &format!("{ep}/takeover"), None, None);
    assert_eq!(st, 200);
    let tab2 = v["tab"].as_str().unwrap().to_string();
    assert_eq!(act(r#"{"intention": "cur"}"#, &tab).0, 409);
    assert_eq!(act(r#"{"intention": "cur"}"#, &tab2).0, 200);
    // Done twice: pops the subgoal, then ends the episode; then the map is shown.
    act(r#"{"intention": "done"}"#, &tab2);
    let (st, v) = act(r#"{"intention": "done"}"#, &tab2);
    assert_eq!(st, 200);
    assert!(v["over"].as_bool().unwrap(), "{v}");
    assert!(v.get("agent_node").is_some());
    assert_eq!(
        call(&s, "GET", &format!("{ep}/map"), Some(&tab2), None).0,
        200
    );
    let (st, v) = act(r#"{"intention": "cur"}"#, &tab2);
    assert_eq!(st, 409);
    assert!(error_of(&v).contains("has ended"), "{v}");

    // Assist mode: the agent runs until it asks; bad answers are refused and change nothing.
    let (id, tab, mut v) = (0..20)
        .map(|k| start(&s, "assist", k))
        .find(|(_, _, v)| !v["pending"].is_null())
        .expect("the agent asks something in one of 20 tasks");
    let ep = format!("/api/episodes/{id}");
    let answer = |body: &str| call(&s, "POST", &format!("{ep}/answer"), Some(&tab), Some(body));
    let t = v["t"].clone();
    let mut seen_describe = false;
    let mut seen_sub = false;
    while !(v["over"].as_bool().unwrap() || seen_describe && seen_sub) {
        if v["pending"]["candidates"].is_array() {
            seen_describe = true;
            let n = v["pending"]["candidates"].as_array().unwrap().len();
            let (st, e) = answer(&format!(r#"{{"keep": [0, {n}]}}"#));
            assert_eq!(st, 400);
            assert!(error_of(&e).contains(&format!("index {n} is not")), "{e}");
            let (st, e) = answer(r#"{"keep": []}"#);
            assert_eq!(st, 400);
            assert!(error_of(&e).contains("keep at least one"), "{e}");
            let (st, e) = answer(r#"{"node": 3}"#);
            assert_eq!(st, 400);
            assert!(error_of(&e).contains("answer with {\"keep\""), "{e}");
            v = answer(r#"{"keep": [0]}"#).1;
        } else {
            seen_sub = true;
            let (st, e) = answer(r#"{"node": 60000}"#);
            assert_eq!(st, 400);
            assert!(
                error_of(&e).contains("viewpoint 60000 is not in house"),
                "{e}"
            );
            let (st, e) = answer(r#"{"keep": [0]}"#);
            assert_eq!(st, 400);
            assert!(error_of(&e).contains("answer with {\"node\""), "{e}");
            v = answer(&json!({"node": v["pending"]["suggested"]}).to_string()).1;
        }
        assert!(v.get("error").is_none(), "{v}");
    }
    assert!(v["t"].as_u64() > t.as_u64());
    let (st, e) = call(
        &s,
        "POST",
        &format!("{ep}/act"),
        Some(&tab),
        Some(r#"{"intention": "do", "move": 0}"#),
    );
    assert_eq!(st, 409, "{e}");
}

#[test]
fn a_killed_server_resumes_every_unfinished_episode_from_its_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("ex.jsonl");
    let trace = dir.path().join("trace.jsonl");
    let (agent_id, agent_tab, assist_id, assist_tab, before_agent, before_assist) = {
        let s = spawn(&log);
        let (agent_id, agent_tab, _) = start(&s, "agent", 1);
        let ep = format!("/api/episodes/{agent_id}");
        for body in [
            r#"{"intention": "goal"}"#,
            r#"{"intention": "do", "move": 0}"#,
            r#"{"intention": "cur"}"#,
        ] {
            assert_eq!(
                call(
                    &s,
                    "POST",
                    &format!("{ep}/act"),
                    Some(&agent_tab),
                    Some(body)
                )
                .0,
                200
            );
        }
        let before_agent = call(&s, "GET", &ep, Some(&agent_tab), None).1;
        let (assist_id, assist_tab, v) = (0..20)
            .map(|k| start(&s, "assist", k))
            .find(|(_, _, v)| !v["pending"].is_null())
            .unwrap();
        let body = match v["pending"]["candidates"].as_array() {
            Some(_) => r#"{"keep": [0]}"#.to_string(),
            None => json!({"node": v["pending"]["suggested"]}).to_string(),
        };
        let ep = format!("/api/episodes/{assist_id}");
        let after = call(
            &s,
            "POST",
            &format!("{ep}/answer"),
            Some(&assist_tab),
            Some(&body),
        )
        .1;
        (
            agent_id,
            agent_tab,
            assist_id,
            assist_tab,
            before_agent,
            after,
        )
        // dropped: SIGKILL in the middle of both episodes
    };
    let s = spawn(&log);
    let ep = format!("/api/episodes/{agent_id}");
    let (st, v) = call(&s, "GET", &ep, Some(&agent_tab), None);
    assert_eq!(st, 200, "the old tab's token still holds: {v}");
    assert_eq!(v, before_agent, "the agent-mode episode is where it was");
    let (st, v) = call(
        &s,
        "GET",
        &format!("/api/episodes/{assist_id}"),
        Some(&assist_tab),
        None,
    );
    assert_eq!(st, 200);
    assert_eq!(v, before_assist, "the assisted episode is where it was");
    // Both go on to their ends; each leaves one trace line and one end record.
    let (_, v) = call(
        &s,
        "POST",
        &format!("{ep}/act"),
        Some(&agent_tab),
        Some(r#"{"intention": "done"}"#),
    );
    assert!(v["over"].as_bool().unwrap());
    assist_to_end(&s, assist_id, &assist_tab, v_of(&s, assist_id, &assist_tab));
    let traces: Vec<Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let agents: Vec<&str> = traces
        .iter()
        .map(|t| t["agent"].as_str().unwrap())
        .collect();
    assert_eq!(agents, ["person", "random_matched+person"]);
    assert_eq!(traces[0]["steps"].as_array().unwrap().len(), 4);
    let log_text = std::fs::read_to_string(&log).unwrap();
    assert_eq!(log_text.matches(r#""type":"end""#).count(), 2);
    // The played episodes are scored like any agent's: one row each, beside Table 1's.
    let out = Command::new(env!("CARGO_BIN_EXE_hari"))
        .arg("score")
        .arg(&trace)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| l.contains("val_unseen_str"))
        .collect();
    assert!(rows.iter().any(|l| l.starts_with("person ")), "{table}");
    assert!(
        rows.iter().any(|l| l.starts_with("random_matched+person")),
        "{table}"
    );
    drop(s);

    // Another server configuration refuses an unfinished episode of this log, naming the line.
    let (_, tab, _) = {
        let s = spawn(&log);
        start(&s, "agent", 2)
    };
    let _ = tab;
    let out = play_command(&log, Some("no_assistance")).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("ex.jsonl:") && err.contains("agent random_matched"),
        "{err}"
    );
    // A malformed line: the file and line are named, nothing is served.
    std::fs::write(&log, format!("{log_text}{{\"type\": \"answer\"}}\n")).unwrap();
    let out = play_command(&log, None).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let line = log_text.lines().count() + 1;
    assert!(err.contains(&format!("ex.jsonl:{line}")), "{err}");
}

fn v_of(s: &Server, id: u64, tab: &str) -> Value {
    call(s, "GET", &format!("/api/episodes/{id}"), Some(tab), None).1
}

/// The person in the loop changes only who answers: accepting every proposal gives the
/// episode the framework's rollout gives (same seed, same draws), step for step.
#[test]
fn accepting_every_proposal_reproduces_the_rollout() {
    let preset = Preset::load("tiny").unwrap();
    let w = load_world(&preset, &WorldSource::Procedural).unwrap();
    let ds = datasets(&preset, &w).unwrap();
    let d = ds
        .iter()
        .find(|d| d.header.split == Split::ValUnseenEnv)
        .unwrap();
    let tasks = d.framework_tasks(&w.world).unwrap();
    let assistant = HanAssistant::new(preset.l_max).unwrap();
    let agent = || AgentPair {
        exec: Box::new(NoisyOracle::new(0.7).unwrap()),
        policy: Box::new(RandomBudgets::new(preset.random_budgets).unwrap()),
    };
    let mut asked = [0usize; 3];
    for (i, task) in tasks.iter().enumerate().take(25) {
        let seed = 1000 + i as u64;
        let mut p = PlayEpisode::start(
            &w.world,
            &preset.env,
            &assistant,
            1,
            Mode::Assist,
            d.header.split,
            i,
            d.tasks[i].clone(),
            task.clone(),
            Some(agent()),
            seed,
        );
        while !p.is_over() {
            asked[p.pending.unwrap().index()] += 1;
            let answer = match p.proposal(&w.world, &assistant).unwrap() {
                Proposal::Describe { keep, .. } => Answer::Keep { keep },
                Proposal::Subgoal { node } => Answer::Node { node },
            };
            p.answer(&w.world, &assistant, &answer).unwrap();
        }
        let mut rng = Rng::seed_from_u64(seed);
        let mut a = agent();
        let expected = Rollout::default().run(
            &w.world,
            &assistant,
            &preset.env,
            std::slice::from_ref(task),
            &mut a.exec,
            &mut a.policy,
            &mut rng,
            true,
        );
        // (World is not PartialEq, so neither is EpisodeResult<World>: compare what it prints.)
        assert_eq!(
            format!("{:?}", p.result.as_ref().unwrap()),
            format!("{:?}", expected[0]),
            "task {i}"
        );
    }
    assert!(
        asked.iter().all(|&n| n > 0),
        "Cur, Goal and Sub were all asked: {asked:?}"
    );
}

/// An edit that keeps everything is the dense description itself; any other keeps exactly the
/// chosen feature sets, in order.
#[test]
fn edited_descriptions_keep_exactly_what_the_person_kept() {
    let preset = Preset::load("tiny").unwrap();
    let w = load_world(&preset, &WorldSource::Procedural).unwrap().world;
    let mut all = Vec::new();
    for h in 0..w.houses.len() as u16 {
        for node in 0..w.house(h).len() as u16 {
            for kind in [DescKind::StateDense, DescKind::GoalDense] {
                let dense = HanDesc {
                    house: h,
                    node,
                    kind,
                    extra: 0,
                };
                let mask = w.dense_mask(dense).unwrap();
                let (mut a, mut b) = (Vec::new(), Vec::new());
                w.features(dense, &mut a);
                w.features(
                    HanDesc {
                        kind: DescKind::Edited,
                        extra: mask,
                        ..dense
                    },
                    &mut b,
                );
                assert_eq!(a, b, "house {h} node {node} {kind:?}");
            }
            w.edit_candidates(h, node, &mut all);
            let mut b = Vec::new();
            w.features(
                HanDesc {
                    house: h,
                    node,
                    kind: DescKind::Edited,
                    extra: 0b1010_0001,
                },
                &mut b,
            );
            let want: Vec<_> = [0, 5, 7]
                .iter()
                .filter_map(|&k| all.get(k))
                .map(|c| c.feature)
                .collect();
            assert_eq!(b, want);
        }
    }
    assert_eq!(Intention::Cur.name(), "cur");
}
