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
    /// `http://127.0.0.1:PORT` (no token, no trailing slash).
    url: String,
    port: u16,
    /// The server's token, from the address it printed (`…/?token=TOKEN`).
    token: String,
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
    let printed = common::serving_url(&mut child);
    let (url, token) = printed
        .split_once("/?token=")
        .unwrap_or_else(|| panic!("no token in the printed address {printed:?}"));
    let port = url.rsplit(':').next().unwrap().parse().unwrap();
    Server {
        url: url.to_string(),
        port,
        token: token.to_string(),
        child,
    }
}

/// One request as a browser could send it: `headers` only (no token unless given); status and
/// JSON body (errors included).
fn request(
    s: &Server,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: Option<&[u8]>,
) -> (u16, Value) {
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(std::time::Duration::from_secs(60)))
        .build()
        .into();
    let mut rq = ureq::http::Request::builder()
        .method(method)
        .uri(format!("{}{path}", s.url));
    for (k, v) in headers {
        rq = rq.header(*k, *v);
    }
    let res = match body {
        Some(b) => agent.run(rq.body(b.to_vec()).unwrap()),
        None => agent.run(rq.body(()).unwrap()),
    };
    let mut r = res.unwrap_or_else(|e| panic!("{method} {path}: {e}"));
    let status = r.status().as_u16();
    (status, r.body_mut().read_json().unwrap_or(Value::Null))
}

/// One API call as the page makes it (the server's token, the tab's token, a JSON body).
fn call(
    s: &Server,
    method: &str,
    path: &str,
    tab: Option<&str>,
    body: Option<&str>,
) -> (u16, Value) {
    let mut headers = vec![("X-Hari-Token", s.token.as_str())];
    if let Some(t) = tab {
        headers.push(("X-Hari-Tab", t));
    }
    if body.is_some() {
        headers.push(("Content-Type", "application/json"));
    }
    request(s, method, path, &headers, body.map(str::as_bytes))
}

/// Bytes written as they are to a new connection (then its write side closed); the status and
/// body that came back, `None` if the connection closed without an answer. Bounded: at most
/// 1 MiB read, 20 s per read.
fn raw(s: &Server, bytes: &[u8]) -> Option<(u16, String)> {
    use std::io::{Read, Write};
    let mut c = std::net::TcpStream::connect(("127.0.0.1", s.port)).unwrap();
    c.set_read_timeout(Some(std::time::Duration::from_secs(20)))
        .unwrap();
    c.set_write_timeout(Some(std::time::Duration::from_secs(20)))
        .unwrap();
    // The server may answer (and close) before reading everything: a failed write is fine.
    let _ = c.write_all(bytes);
    let _ = c.shutdown(std::net::Shutdown::Write);
    let mut got = Vec::new();
    let mut chunk = [0u8; 8192];
    while got.len() < 1 << 20 {
        match c.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => got.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => break,
            Err(e) => panic!("reading the answer: {e}"),
        }
    }
    let text = String::from_utf8_lossy(&got);
    let (head, body) = text.split_once("\r\n\r\n")?;
    let status = head.split(' ').nth(1)?.parse().ok()?;
    Some((status, body.to_string()))
}

/// A request by hand: `Host` this server's and the token (unless `headers` has its own of
/// either), `Content-Length` from the body (unless given, or a `Transfer-Encoding` is).
fn req(s: &Server, method: &str, path: &str, headers: &[(&str, &str)], body: &[u8]) -> Vec<u8> {
    let has = |n: &str| headers.iter().any(|(k, _)| k.eq_ignore_ascii_case(n));
    let mut out = format!("{method} {path} HTTP/1.1\r\n").into_bytes();
    let host = format!("127.0.0.1:{}", s.port);
    let length = body.len().to_string();
    let mut all: Vec<(&str, &str)> = Vec::new();
    if !has("Host") {
        all.push(("Host", &host));
    }
    if !has("X-Hari-Token") {
        all.push(("X-Hari-Token", &s.token));
    }
    if !has("Content-Length") && !has("Transfer-Encoding") && !body.is_empty() {
        all.push(("Content-Length", &length));
    }
    all.extend_from_slice(headers);
    for (k, v) in all {
        out.extend_from_slice(format!("{k}: {v}\r\n").as_bytes());
    }
    out.extend_from_slice(b"\r\n");
    out.extend_from_slice(body);
    out
}

fn log_lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("log line {l:?}: {e}")))
        .collect()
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
        error_of(&v).contains("intention 'fly': expected one of cur, goal, sub, do, done"),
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

fn code_of(v: &Value) -> &str {
    v["code"].as_str().unwrap_or("")
}

#[test]
fn error_replies_carry_a_code_and_bad_bodies_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let s = spawn(&dir.path().join("ex.jsonl"));
    let post = |body: &str| call(&s, "POST", "/api/episodes", None, Some(body));
    // Bodies that do not fit the request: 400, bad_request, the field and the form named.
    for (body, says) in [
        ("{not json", "not valid JSON"),
        ("[1]", "expected a JSON object"),
        (r#"{"split": "val_unseen_str"}"#, "missing field `mode`"),
        (
            r#"{"mode": "agent", "split": "val_unseen_str", "seed": 1}"#,
            "unknown field `seed`",
        ),
        (
            r#"{"mode": 1, "split": "val_unseen_str"}"#,
            "expected assist or agent",
        ),
        (r#"{"mode": "agent", "split": 7}"#, "split: unknown split"),
    ] {
        let (st, v) = post(body);
        assert_eq!((st, code_of(&v)), (400, "bad_request"), "{body}: {v}");
        assert!(error_of(&v).contains(says), "{body}: {v}");
        assert!(
            error_of(&v).contains(r#"{"mode": "assist" | "agent""#),
            "{body}: names the form: {v}"
        );
    }
    let (st, v) = call(&s, "GET", "/api/episodes/99", None, None);
    assert_eq!((st, code_of(&v)), (404, "not_found"), "{v}");

    let (id, tab, _) = start(&s, "agent", 0);
    let ep = format!("/api/episodes/{id}");
    let act = |body: &str, tab: &str| call(&s, "POST", &format!("{ep}/act"), Some(tab), Some(body));
    for (body, says) in [
        (
            r#"{"intention": "do", "move": -1}"#,
            "move -1: expected a move index",
        ),
        (r#"{"intention": "do", "step": 0}"#, "unknown field `step`"),
        (r#"{"move": 0}"#, "missing field `intention`"),
        (r#"{"intention": "fly"}"#, "intention 'fly'"),
    ] {
        let (st, v) = act(body, &tab);
        assert_eq!((st, code_of(&v)), (400, "bad_request"), "{body}: {v}");
        assert!(error_of(&v).contains(says), "{body}: {v}");
        assert!(
            error_of(&v).contains(r#"{"intention": "cur""#),
            "{body}: names the form: {v}"
        );
    }
    let (st, v) = call(&s, "GET", &format!("{ep}/map"), Some(&tab), None);
    assert_eq!((st, code_of(&v)), (403, "forbidden"), "{v}");
    let (st, v) = call(
        &s,
        "POST",
        &format!("{ep}/answer"),
        Some(&tab),
        Some(r#"{"node": 1}"#),
    );
    assert_eq!((st, code_of(&v)), (409, "not_now"), "{v}");

    // Another tab takes the episode over: this one is told so by its code (what the page reads),
    // the message unchanged.
    let (st, v) = call(&s, "POST", &format!("{ep}/takeover"), None, None);
    assert_eq!(st, 200, "{v}");
    let tab2 = v["tab"].as_str().unwrap().to_string();
    let (st, v) = act(r#"{"intention": "cur"}"#, &tab);
    assert_eq!((st, code_of(&v)), (409, "taken_over"), "{v}");
    assert!(error_of(&v).contains("another browser tab"), "{v}");
    let (st, v) = act(r#"{"intention": "done"}"#, &tab2);
    assert_eq!(st, 200, "{v}");
    assert!(v.get("code").is_none() && v.get("error").is_none(), "{v}");
    assert!(v["over"].as_bool().unwrap(), "{v}");
    let (st, v) = act(r#"{"intention": "cur"}"#, &tab2);
    assert_eq!((st, code_of(&v)), (409, "ended"), "{v}");

    // Refusals before the API: the gate and the HTTP layer.
    let (st, v) = request(&s, "GET", "/api/info", &[], None);
    assert_eq!((st, code_of(&v)), (403, "forbidden"), "{v}");
    let big = vec![b' '; 65 * 1024];
    let (st, body) = raw(&s, &req(&s, "POST", "/api/episodes", &[], &big)).unwrap();
    let v: Value = serde_json::from_str(&body).unwrap();
    assert_eq!((st, code_of(&v)), (413, "too_large"), "{v}");
}

#[test]
fn a_killed_server_resumes_every_unfinished_episode_from_its_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("ex.jsonl");
    let trace = dir.path().join("trace.jsonl");
    let mut first_token = String::new();
    let (agent_id, agent_tab, assist_id, assist_tab, before_agent, before_assist) = {
        let s = spawn(&log);
        first_token.clone_from(&s.token);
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
    assert_eq!(
        s.token, first_token,
        "a server restarted on the same log keeps its token: an open page goes on"
    );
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

/// Issue 24: another web page in the same browser must not drive the server. Only this
/// server's `Host` is answered (DNS rebinding), a POST from a foreign `Origin` is refused (a
/// cross-site form or "simple" fetch), and every API call needs the printed token; none of the
/// refused requests leaves a line in the log.
#[test]
fn only_this_server_s_host_origin_and_token_are_answered() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("ex.jsonl");
    let s = spawn(&log);
    assert!(
        s.token.len() == 32 && s.token.bytes().all(|b| b.is_ascii_hexdigit()),
        "{}",
        s.token
    );
    let kept = std::fs::read_to_string(dir.path().join("ex.jsonl.token")).unwrap();
    assert_eq!(kept.trim(), s.token, "the token is kept beside the log");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(dir.path().join("ex.jsonl.token"))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o600, "readable by its owner only");
    }
    let episode = br#"{"mode": "agent", "split": "val_unseen_str", "task": 0}"#;
    let status = |bytes: Vec<u8>| raw(&s, &bytes).expect("an answer").0;
    let body_of =
        |bytes: Vec<u8>| serde_json::from_str::<Value>(&raw(&s, &bytes).unwrap().1).unwrap();

    // Host: this server's, by address or by name, and nothing else.
    let port = s.port;
    for host in [
        "evil.example".to_string(),
        format!("evil.example:{port}"),
        "127.0.0.1".into(),
        format!("127.0.0.1:{}", port.wrapping_add(1)),
        format!("127.0.0.2:{port}"),
        format!("[::1]:{port}"),
        format!("localhost.evil.example:{port}"),
        String::new(),
    ] {
        let rq = req(&s, "GET", "/api/info", &[("Host", &host)], b"");
        let v = body_of(rq.clone());
        assert_eq!(status(rq), 403, "Host {host:?}: {v}");
        assert!(
            error_of(&v).contains("not this server") || error_of(&v).contains("Host"),
            "{v}"
        );
        assert!(
            v.get("log").is_none(),
            "nothing of the server's is told: {v}"
        );
    }
    assert_eq!(
        status(req(&s, "GET", "/", &[("Host", "evil.example")], b"")),
        403
    );
    let no_host = format!(
        "GET /api/info HTTP/1.1\r\nX-Hari-Token: {}\r\n\r\n",
        s.token
    );
    assert_eq!(status(no_host.into_bytes()), 403, "no Host at all");
    let two_hosts = req(
        &s,
        "GET",
        "/api/info",
        &[
            ("Host", &format!("127.0.0.1:{port}")),
            ("Host", "evil.example"),
        ],
        b"",
    );
    assert_eq!(status(two_hosts), 403);
    for host in [
        format!("127.0.0.1:{port}"),
        format!("localhost:{port}"),
        format!("LocalHost:{port}"),
    ] {
        assert_eq!(
            status(req(&s, "GET", "/api/info", &[("Host", &host)], b"")),
            200,
            "{host}"
        );
    }

    // Origin: a foreign page's POST is refused, even the CORS "simple" kind (text/plain).
    for origin in [
        "http://evil.example".to_string(),
        "null".into(),
        format!("https://127.0.0.1:{port}"),
        format!("http://127.0.0.1:{port}.evil.example"),
        format!("http://127.0.0.1:{}", port.wrapping_add(1)),
        "http://127.0.0.1".into(),
    ] {
        let (st, v) = request(
            &s,
            "POST",
            "/api/episodes",
            &[
                ("Origin", &origin),
                ("Content-Type", "text/plain"),
                ("X-Hari-Token", &s.token),
            ],
            Some(episode),
        );
        assert_eq!(st, 403, "Origin {origin}: {v}");
        assert!(error_of(&v).contains("cross-origin"), "{v}");
    }
    assert_eq!(
        std::fs::read_to_string(&log).unwrap(),
        "",
        "no episode started"
    );
    // The page's own POST (browsers send Origin on it) and one without Origin are answered.
    for origin in [
        format!("http://127.0.0.1:{port}"),
        format!("http://localhost:{port}"),
    ] {
        let (st, v) = request(
            &s,
            "POST",
            "/api/episodes",
            &[
                ("Origin", &origin),
                ("Content-Type", "application/json"),
                ("X-Hari-Token", &s.token),
            ],
            Some(episode),
        );
        assert_eq!(st, 201, "{origin}: {v}");
    }
    let (id, tab, _) = start(&s, "agent", 1);
    let started = log_lines(&log).len();
    assert_eq!(started, 3);

    // The token: on every API call, not on the page itself.
    let (st, page) = request(&s, "GET", "/", &[], None);
    assert_eq!(st, 200, "the page needs no token");
    assert!(page.is_null(), "(HTML, not JSON)");
    assert_eq!(request(&s, "GET", "/app.js", &[], None).0, 200);
    let wrong = {
        let mut w = s.token.clone().into_bytes();
        w[31] = if w[31] == b'0' { b'1' } else { b'0' };
        String::from_utf8(w).unwrap()
    };
    let upper = s.token.to_ascii_uppercase();
    let ep = format!("/api/episodes/{id}");
    let act = format!("{ep}/act");
    for token in [
        None,
        Some(""),
        Some("0"),
        Some(wrong.as_str()),
        Some(&s.token[..31]),
        Some(&upper),
    ]
    .into_iter()
    .filter(|t| *t != Some(s.token.as_str()))
    {
        let mut headers = vec![
            ("X-Hari-Tab", tab.as_str()),
            ("Content-Type", "application/json"),
        ];
        if let Some(t) = token {
            headers.push(("X-Hari-Token", t));
        }
        for (method, path, body) in [
            ("GET", "/api/info", None),
            ("POST", "/api/episodes", Some(&episode[..])),
            ("GET", ep.as_str(), None),
            ("GET", &format!("{ep}/map"), None),
            ("POST", act.as_str(), Some(&br#"{"intention": "cur"}"#[..])),
            ("POST", &format!("{ep}/takeover"), None),
        ] {
            let (st, v) = request(&s, method, path, &headers, body);
            assert_eq!(st, 403, "token {token:?}: {method} {path}: {v}");
            let e = error_of(&v);
            assert!(
                e.contains("X-Hari-Token") && e.contains("printed") && e.contains("?token="),
                "{v}"
            );
            assert!(
                !e.contains(&s.token),
                "the refusal does not tell the token: {v}"
            );
        }
    }
    // The token in the query instead of the header is not enough; two tokens are refused.
    let in_query = request(
        &s,
        "GET",
        &format!("/api/info?token={}", s.token),
        &[],
        None,
    );
    assert_eq!(in_query.0, 403);
    let two = req(
        &s,
        "GET",
        "/api/info",
        &[("X-Hari-Token", &s.token), ("X-Hari-Token", &s.token)],
        b"",
    );
    assert_eq!(status(two), 403);
    // Paths that the page's parser would fold into an API path still need the token.
    for path in [
        "//api/info",
        "/api//info",
        "/api/info/",
        "/favicon.ico/../api/info",
    ] {
        assert_eq!(request(&s, "GET", path, &[], None).0, 403, "{path}");
    }
    assert_eq!(log_lines(&log).len(), started, "nothing refused was logged");
    assert_eq!(
        call(
            &s,
            "POST",
            &act,
            Some(&tab),
            Some(r#"{"intention": "cur"}"#)
        )
        .0,
        200
    );
    assert_eq!(log_lines(&log).len(), started + 1);
}

/// Bodies are capped at 64 KiB: a longer one gets 413 (up front when its Content-Length says
/// so), and is never read whole. (Before, one request claiming a terabyte killed the server.)
#[test]
fn bodies_over_64_kib_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("ex.jsonl");
    let s = spawn(&log);
    let limit = 64 * 1024;
    let padded = |n: usize| {
        let mut b = br#"{"mode": "agent", "split": "val_unseen_str", "task": 0}"#.to_vec();
        b.resize(n, b' ');
        b
    };
    let json = [
        ("X-Hari-Token", s.token.as_str()),
        ("Content-Type", "application/json"),
    ];
    let (st, v) = request(&s, "POST", "/api/episodes", &json, Some(&padded(limit)));
    assert_eq!(st, 201, "exactly 64 KiB is accepted: {v}");
    for n in [limit + 1, 2 * limit, 4 * limit] {
        let (st, v) = request(&s, "POST", "/api/episodes", &json, Some(&padded(n)));
        assert_eq!(st, 413, "{n} bytes: {v}");
        assert!(error_of(&v).contains("64 KiB"), "{v}");
    }
    // A Content-Length over the limit is refused before any of the body is read: the answer
    // comes though the body never does.
    for length in [
        "65537",
        "1000000000000",
        "18446744073709551615",
        "99999999999999999999999999",
    ] {
        let rq = req(
            &s,
            "POST",
            "/api/episodes",
            &[("Content-Length", length)],
            b"{}",
        );
        let (st, body) = raw(&s, &rq).expect("an answer");
        assert_eq!(st, 413, "Content-Length {length}: {body}");
    }
    {
        use std::io::{Read, Write};
        let mut c = std::net::TcpStream::connect(("127.0.0.1", s.port)).unwrap();
        c.set_read_timeout(Some(std::time::Duration::from_secs(20)))
            .unwrap();
        c.write_all(&req(
            &s,
            "POST",
            "/api/episodes",
            &[("Content-Length", "1000000000000")],
            b"",
        ))
        .unwrap();
        let mut got = [0u8; 12];
        c.read_exact(&mut got).unwrap();
        assert_eq!(
            &got, b"HTTP/1.1 413",
            "answered while the connection stays open"
        );
    }
    // A client that waits for "100 Continue" before it sends its body gets it.
    {
        use std::io::{Read, Write};
        let body = padded(2000);
        let length = body.len().to_string();
        let mut c = std::net::TcpStream::connect(("127.0.0.1", s.port)).unwrap();
        c.set_read_timeout(Some(std::time::Duration::from_secs(20)))
            .unwrap();
        let head = req(
            &s,
            "POST",
            "/api/episodes",
            &[("Expect", "100-continue"), ("Content-Length", &length)],
            b"",
        );
        c.write_all(&head).unwrap();
        let mut got = [0u8; 25];
        c.read_exact(&mut got).unwrap();
        assert_eq!(&got, b"HTTP/1.1 100 Continue\r\n\r\n");
        c.write_all(&body).unwrap();
        let mut answer = String::new();
        c.read_to_string(&mut answer).unwrap();
        assert!(answer.starts_with("HTTP/1.1 201"), "{answer}");
    }
    // A chunked body (no length up front) is decoded up to the limit, and refused past it.
    let chunked = |body: &[u8], size: usize| {
        let mut out = Vec::new();
        for c in body.chunks(size) {
            out.extend_from_slice(format!("{:x};ext=1\r\n", c.len()).as_bytes());
            out.extend_from_slice(c);
            out.extend_from_slice(b"\r\n");
        }
        out.extend_from_slice(b"0\r\nX-Trailer: 1\r\n\r\n");
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Transfer-Encoding", "chunked")],
            &out,
        )
    };
    let (st, body) = raw(&s, &chunked(&padded(limit), 1000)).unwrap();
    assert_eq!(st, 201, "64 KiB in chunks: {body}");
    for (n, size) in [(limit + 1, 1000), (2 * limit, 8192), (limit + 1, limit + 1)] {
        let (st, body) = raw(&s, &chunked(&padded(n), size)).unwrap();
        assert_eq!(st, 413, "{n} bytes in chunks of {size}: {body}");
    }
    assert_eq!(
        log_lines(&log).len(),
        3,
        "only the two 64 KiB episodes and the 2 KB one started"
    );
    assert_eq!(
        call(&s, "GET", "/api/info", None, None).0,
        200,
        "still serving"
    );
}

/// At least fifty malformed or hostile requests: each is answered below 500 (or, for a
/// connection closed without a request, not at all), none changes the log, and the server
/// goes on serving; every log line stays valid JSON.
#[test]
fn hostile_requests_never_break_the_server() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("ex.jsonl");
    let s = spawn(&log);
    let (id, tab, _) = start(&s, "agent", 0);
    let before = std::fs::read_to_string(&log).unwrap();
    let ep = format!("/api/episodes/{id}");
    let (act, answer) = (format!("{ep}/act"), format!("{ep}/answer"));
    let t = [
        ("X-Hari-Tab", tab.as_str()),
        ("Content-Type", "application/json"),
    ];
    let post = |path: &str, body: &[u8]| req(&s, "POST", path, &t, body);
    let nested =
        |open: &str, close: &str, n: usize| format!("{}{}", open.repeat(n), close.repeat(n));
    let host = format!("127.0.0.1:{}", s.port);
    let long_query = format!("/api/info?{}", "x".repeat(8000));
    let long_path = format!("/{}", "a".repeat(20_000));
    let many_headers: Vec<(String, String)> =
        (0..200).map(|k| (format!("X-{k}"), "1".into())).collect();
    let many: Vec<(&str, &str)> = many_headers
        .iter()
        .map(|(k, v)| (k.as_str(), v.as_str()))
        .collect();
    let big_string = format!(
        r#"{{"mode": "{}", "split": "val_unseen_str"}}"#,
        "a".repeat(60_000)
    );

    let mut cases: Vec<(String, Vec<u8>)> = Vec::new();
    let mut case = |name: &str, bytes: Vec<u8>| cases.push((name.to_string(), bytes));
    // Bodies: not JSON, not an object, wrong types, huge numbers, deep nesting.
    for (name, body) in [
        ("not json", b"{not json".to_vec()),
        ("empty body", Vec::new()),
        ("null", b"null".to_vec()),
        ("array", b"[]".to_vec()),
        ("string", br#""agent""#.to_vec()),
        ("number", b"123".to_vec()),
        ("mode 1e400", br#"{"mode": 1e400}"#.to_vec()),
        (
            "task 1e400",
            br#"{"mode": "agent", "split": "val_unseen_str", "task": 1e400}"#.to_vec(),
        ),
        (
            "task 2^64",
            br#"{"mode": "agent", "split": "val_unseen_str", "task": 18446744073709551616}"#
                .to_vec(),
        ),
        (
            "task u64::MAX",
            br#"{"mode": "agent", "split": "val_unseen_str", "task": 18446744073709551615}"#
                .to_vec(),
        ),
        (
            "task -1",
            br#"{"mode": "agent", "split": "val_unseen_str", "task": -1}"#.to_vec(),
        ),
        (
            "task 1.5",
            br#"{"mode": "agent", "split": "val_unseen_str", "task": 1.5}"#.to_vec(),
        ),
        (
            "task as text",
            br#"{"mode": "agent", "split": "val_unseen_str", "task": "0"}"#.to_vec(),
        ),
        (
            "task 1e30 digits",
            format!(
                r#"{{"mode": "agent", "split": "val_unseen_str", "task": {}}}"#,
                "9".repeat(300)
            )
            .into_bytes(),
        ),
        (
            "10,000 nested arrays",
            nested("[", "]", 10_000).into_bytes(),
        ),
        (
            "10,000 nested objects",
            nested(r#"{"a":"#, "}", 10_000).into_bytes(),
        ),
        (
            "nesting inside a valid request",
            format!(
                r#"{{"mode": "agent", "split": "val_unseen_str", "x": {}}}"#,
                nested("[", "]", 10_000)
            )
            .into_bytes(),
        ),
        ("unclosed nesting", "[".repeat(30_000).into_bytes()),
        ("mode null", br#"{"mode": null, "split": null}"#.to_vec()),
        ("60 KB mode", big_string.into_bytes()),
        (
            "duplicate keys",
            br#"{"mode": "agent", "mode": "boss", "split": "val_unseen_str"}"#.to_vec(),
        ),
        (
            "invalid UTF-8 body",
            b"{\"mode\": \"\xff\xfe\", \"split\": \"val_unseen_str\"}".to_vec(),
        ),
        (
            "NUL in body",
            b"{\"mode\": \"agent\0\", \"split\": \"val_unseen_str\"}".to_vec(),
        ),
        (
            "trailing garbage",
            br#"{"mode": "agent", "split": "val_unseen_str"} {}"#.to_vec(),
        ),
        (
            "split traversal",
            br#"{"mode": "agent", "split": "../../etc/passwd"}"#.to_vec(),
        ),
    ] {
        case(
            &format!("POST /api/episodes: {name}"),
            post("/api/episodes", &body),
        );
    }
    // Content types other than JSON, with bodies that are not a request.
    for ct in [
        "text/plain",
        "application/x-www-form-urlencoded",
        "multipart/form-data; boundary=x",
        "application/json; charset=utf-16",
    ] {
        case(
            &format!("content type {ct}"),
            req(
                &s,
                "POST",
                "/api/episodes",
                &[("Content-Type", ct)],
                b"mode=agent&split=val_unseen_str",
            ),
        );
    }
    // The episode's own API, with bad bodies and bad tabs.
    for (name, path, body) in [
        (
            "move 1e308",
            &act,
            br#"{"intention": "do", "move": 1e308}"#.to_vec(),
        ),
        (
            "move -1",
            &act,
            br#"{"intention": "do", "move": -1}"#.to_vec(),
        ),
        (
            "move u64::MAX",
            &act,
            br#"{"intention": "do", "move": 18446744073709551615}"#.to_vec(),
        ),
        (
            "intention nested",
            &act,
            format!(r#"{{"intention": {}}}"#, nested("[", "]", 10_000)).into_bytes(),
        ),
        ("intention number", &act, br#"{"intention": 3}"#.to_vec()),
        (
            "keep u64::MAX",
            &answer,
            br#"{"keep": [18446744073709551615]}"#.to_vec(),
        ),
        ("node 1e10", &answer, br#"{"node": 10000000000}"#.to_vec()),
        ("keep text", &answer, br#"{"keep": "x"}"#.to_vec()),
        (
            "keep 10,000 nested",
            &answer,
            format!(r#"{{"keep": {}}}"#, nested("[", "]", 10_000)).into_bytes(),
        ),
    ] {
        case(&format!("episode: {name}"), post(path, &body));
    }
    case(
        "act without a tab",
        req(&s, "POST", &act, &[], br#"{"intention": "cur"}"#),
    );
    case(
        "act with another tab",
        req(
            &s,
            "POST",
            &act,
            &[("X-Hari-Tab", "0000000000000000")],
            br#"{"intention": "cur"}"#,
        ),
    );
    // Paths: unknown, traversal, odd encodings, too long.
    for path in [
        "/../../../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/api/../Cargo.toml",
        "/app.js/../../src/main.rs",
        "/api/episodes/18446744073709551616",
        "/api/episodes/-1",
        &format!("{ep}/../../info"),
        &format!("{ep}/takeover/../act"),
        "/api/episodes/%31",
        "/api/info#fragment",
        &long_query,
        &long_path,
        "/index.html",
    ] {
        case(
            &format!("GET {}", &path[..path.len().min(40)]),
            req(&s, "GET", path, &t, b""),
        );
    }
    // Every method, the usual and the odd.
    for method in [
        "PUT", "DELETE", "PATCH", "OPTIONS", "TRACE", "HEAD", "BREW", "PROPFIND", "get", "M-SEARCH",
    ] {
        case(
            &format!("{method} episode"),
            req(&s, method, &ep, &t, br#"{"intention": "cur"}"#),
        );
    }
    case("method with a bracket", b"GE(T / HTTP/1.1\r\n\r\n".to_vec());
    case("40-letter method", req(&s, &"X".repeat(40), "/", &[], b""));
    case(
        "CONNECT",
        format!("CONNECT 127.0.0.1:22 HTTP/1.1\r\nHost: {host}\r\n\r\n").into_bytes(),
    );
    case(
        "absolute target",
        format!("GET http://evil.example/api/info HTTP/1.1\r\nHost: {host}\r\n\r\n").into_bytes(),
    );
    case(
        "asterisk target",
        format!("OPTIONS * HTTP/1.1\r\nHost: {host}\r\n\r\n").into_bytes(),
    );
    // The protocol itself.
    case(
        "HTTP/2.0",
        format!("GET / HTTP/2.0\r\nHost: {host}\r\n\r\n").into_bytes(),
    );
    case(
        "HTTP/1.2",
        format!("GET / HTTP/1.2\r\nHost: {host}\r\n\r\n").into_bytes(),
    );
    case("no version", b"GET /\r\n\r\n".to_vec());
    case(
        "two spaces",
        format!("GET  / HTTP/1.1\r\nHost: {host}\r\n\r\n").into_bytes(),
    );
    case(
        "TLS hello",
        b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03\r\n\r\n".to_vec(),
    );
    case("binary noise", (0..=255u8).cycle().take(3000).collect());
    case(
        "invalid UTF-8 path",
        b"GET /\xff\xfe HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(),
    );
    case(
        "invalid UTF-8 header",
        req(&s, "GET", "/api/info", &[("X-Hari-Tab", "\u{fffd}")], b"")
            .into_iter()
            .map(|b| if b == 0xef { 0xff } else { b })
            .collect(),
    );
    case("NUL in path", req(&s, "GET", "/api\0/info", &[], b""));
    case(
        "header without colon",
        format!("GET / HTTP/1.1\r\nHost: {host}\r\nNo colon here\r\n\r\n").into_bytes(),
    );
    case(
        "folded header",
        format!("GET / HTTP/1.1\r\nHost: {host}\r\nX-A: 1\r\n  folded\r\n\r\n").into_bytes(),
    );
    case(
        "space before colon",
        format!("GET / HTTP/1.1\r\nHost : {host}\r\n\r\n").into_bytes(),
    );
    case("200 headers", req(&s, "GET", "/api/info", &many, b""));
    case(
        "20 KB header",
        req(
            &s,
            "GET",
            "/api/info",
            &[("X-Big", &"b".repeat(20_000))],
            b"",
        ),
    );
    case(
        "bare LF",
        format!(
            "GET /api/info HTTP/1.1\nHost: {host}\nX-Hari-Token: {}\n\n",
            s.token
        )
        .into_bytes(),
    );
    for (name, te, body) in [
        ("chunked", "chunked", &b"2\r\n{}\r\n0\r\n\r\n"[..]),
        ("chunk size not hex", "chunked", b"zz\r\n{}\r\n0\r\n\r\n"),
        ("chunk size negative", "chunked", b"-2\r\n{}\r\n0\r\n\r\n"),
        (
            "chunk size 2^64",
            "chunked",
            b"10000000000000000\r\n{}\r\n0\r\n\r\n",
        ),
        (
            "chunk longer than its size",
            "chunked",
            b"1\r\n{}\r\n0\r\n\r\n",
        ),
        ("chunks without an end", "chunked", b"2\r\n{}\r\n"),
        ("chunk line of 5 KB", "chunked", &[b'1'; 5000][..]),
        ("gzip", "gzip, chunked", b"2\r\n{}\r\n0\r\n\r\n"),
    ] {
        case(
            name,
            req(
                &s,
                "POST",
                "/api/episodes",
                &[("Transfer-Encoding", te)],
                body,
            ),
        );
    }
    case(
        "chunked and a length",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Transfer-Encoding", "chunked"), ("Content-Length", "13")],
            b"2\r\n{}\r\n0\r\n\r\n",
        ),
    );
    case(
        "two lengths",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Content-Length", "2"), ("Content-Length", "3")],
            b"{}",
        ),
    );
    case(
        "length abc",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Content-Length", "abc")],
            b"{}",
        ),
    );
    case(
        "length -5",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Content-Length", "-5")],
            b"{}",
        ),
    );
    case(
        "length +2",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Content-Length", "+2")],
            b"{}",
        ),
    );
    case(
        "body shorter than its length",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Content-Length", "100")],
            b"{}",
        ),
    );
    case(
        "a terabyte announced",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Content-Length", "1000000000000")],
            b"{}",
        ),
    );
    case(
        "Expect: 100-continue",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Expect", "100-continue")],
            b"{}",
        ),
    );
    case(
        "pipelined second request",
        [
            post("/api/episodes", b"{}"),
            post(
                "/api/episodes",
                br#"{"mode": "agent", "split": "val_unseen_str"}"#,
            ),
        ]
        .concat(),
    );
    case(
        "head cut short",
        format!("GET /api/info HTTP/1.1\r\nHost: {host}\r\n").into_bytes(),
    );
    // Who may ask: foreign hosts and origins, bad tokens.
    case(
        "Host evil",
        req(&s, "GET", "/api/info", &[("Host", "evil.example")], b""),
    );
    case(
        "Host without port",
        req(&s, "GET", "/api/info", &[("Host", "127.0.0.1")], b""),
    );
    case(
        "Origin evil on POST",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("Origin", "http://evil.example")],
            br#"{"mode": "agent", "split": "val_unseen_str"}"#,
        ),
    );
    case(
        "Origin evil on DELETE",
        req(&s, "DELETE", &ep, &[("Origin", "http://evil.example")], b""),
    );
    case(
        "Origin null on PUT",
        req(&s, "PUT", "/api/episodes", &[("Origin", "null")], b"{}"),
    );
    case(
        "empty token",
        req(
            &s,
            "POST",
            "/api/episodes",
            &[("X-Hari-Token", "")],
            br#"{"mode": "agent", "split": "val_unseen_str"}"#,
        ),
    );
    case(
        "long token",
        req(
            &s,
            "GET",
            "/api/info",
            &[("X-Hari-Token", &"f".repeat(5000))],
            b"",
        ),
    );

    assert!(cases.len() >= 100, "{} cases", cases.len());
    for (name, bytes) in &cases {
        let answer = raw(&s, bytes);
        let (st, body) = answer.unwrap_or_else(|| panic!("{name}: no answer"));
        assert!((100..500).contains(&st), "{name}: status {st} {body}");
        if name.starts_with("HEAD") {
            assert!(body.is_empty(), "{name}: HEAD gets no body");
            continue;
        }
        let v: Value = serde_json::from_str(&body)
            .unwrap_or_else(|e| panic!("{name}: the answer is not JSON ({e}): {body:?}"));
        assert!(st < 400 || !error_of(&v).is_empty(), "{name}: {v}");
    }
    // A connection that sends nothing and closes: nobody to answer; blank lines: 400.
    assert_eq!(raw(&s, b""), None);
    assert_eq!(raw(&s, b"\r\n\r\n").unwrap().0, 400);
    // Clients that connect and send nothing, or stop in the middle (head or body), hold up
    // only themselves: the others are answered meanwhile, and they get 408 after 5 s.
    {
        use std::io::{Read, Write};
        let began = std::time::Instant::now();
        let mut stalled = Vec::new();
        for partial in [
            Vec::new(),
            Vec::new(),
            format!("GET /api/info HTTP/1.1\r\nHost: {host}\r\n").into_bytes(),
            req(
                &s,
                "POST",
                "/api/episodes",
                &[("Content-Length", "100")],
                b"{",
            ),
            req(
                &s,
                "POST",
                "/api/episodes",
                &[("Transfer-Encoding", "chunked")],
                b"10\r\n{",
            ),
        ] {
            let mut c = std::net::TcpStream::connect(("127.0.0.1", s.port)).unwrap();
            c.set_read_timeout(Some(std::time::Duration::from_secs(20)))
                .unwrap();
            c.write_all(&partial).unwrap();
            stalled.push((c, partial.is_empty()));
        }
        assert_eq!(call(&s, "GET", "/api/info", None, None).0, 200);
        assert!(
            began.elapsed() < std::time::Duration::from_secs(3),
            "answered while five clients stall: {:?}",
            began.elapsed()
        );
        for (mut c, idle) in stalled {
            let mut got = Vec::new();
            c.read_to_end(&mut got).unwrap();
            if idle {
                assert!(
                    got.is_empty() || got.starts_with(b"HTTP/1.1 408"),
                    "{got:?}"
                );
            } else {
                assert!(
                    got.starts_with(b"HTTP/1.1 408"),
                    "{:?}",
                    String::from_utf8_lossy(&got)
                );
            }
        }
        assert!(began.elapsed() < std::time::Duration::from_secs(15));
    }

    assert_eq!(
        std::fs::read_to_string(&log).unwrap(),
        before,
        "no hostile request was logged"
    );
    assert_eq!(
        call(&s, "GET", "/api/info", None, None).0,
        200,
        "still serving"
    );
    let (st, v) = call(
        &s,
        "POST",
        &act,
        Some(&tab),
        Some(r#"{"intention": "cur"}"#),
    );
    assert_eq!(st, 200, "{v}");
    let lines = log_lines(&log);
    assert_eq!(lines.len(), 2, "start and the one act");
}
