//! The `hari play` page in a real browser: Debian's chromium, driven by playwright-core
//! (tests/browser/play.mjs), plays one episode in each mode against a real server running the
//! trained tiny agent; the server's exchange log and trace must record exactly what was clicked.
//! The page gets the server's token from the printed address (`?token=…`), as a person's would.
//!
//! Needs `bash tests/browser/install.sh` once; README's test command (and `.ci/run`) runs it
//! before `cargo test`.

mod common;

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};

use serde_json::Value;

fn lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn require_browser() {
    let browser_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser");
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let missing: Vec<&str> = [
        (!Path::new(&chromium).exists()).then_some("chromium"),
        Command::new("node")
            .arg("--version")
            .output()
            .is_err()
            .then_some("node"),
        (!browser_dir
            .join("node_modules/playwright-core/package.json")
            .exists())
        .then_some("playwright-core"),
    ]
    .into_iter()
    .flatten()
    .collect();
    assert!(
        missing.is_empty(),
        "the browser test needs {}: run `bash tests/browser/install.sh` once",
        missing.join(", ")
    );
}

/// `hari play` on tiny with the trained agent from the committed stages (never trained here).
fn serve(dir: &Path, port: u16) -> (Child, String) {
    let mut server = Command::new(env!("CARGO_BIN_EXE_hari"))
        .args([
            "play",
            "--preset",
            "tiny",
            "--quiet",
            "--reuse-only",
            "--port",
        ])
        .arg(port.to_string())
        .arg("--runs")
        .arg(dir.join("runs"))
        .arg("--log")
        .arg(dir.join("ex.jsonl"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let url = common::serving_url(&mut server);
    (server, url)
}

fn node(script_args: &[&str]) -> Command {
    let mut c = Command::new("node");
    c.arg("play.mjs")
        .args(script_args)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser"));
    c
}

#[test]
fn a_person_plays_one_episode_in_each_mode_in_a_real_browser() {
    require_browser();
    let dir = tempfile::tempdir().unwrap();
    let (log, trace, shots) = (
        dir.path().join("ex.jsonl"),
        dir.path().join("trace.jsonl"),
        dir.path().join("shots"),
    );
    std::fs::create_dir_all(&shots).unwrap();
    let (mut server, url) = serve(dir.path(), 0);
    let out = node(&[&url, shots.to_str().unwrap()]).output().unwrap();
    let _ = server.kill();
    let _ = server.wait();
    assert!(
        out.status.success(),
        "play.mjs failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let records = lines(&log);
    let of = |ep: &Value, kind: &str| -> Vec<Value> {
        records
            .iter()
            .filter(|r| r["episode"] == *ep && r["type"] == kind)
            .cloned()
            .collect()
    };

    // Agent mode: every click is one logged act, in order; the trace has every step.
    let agent = &summary["agent"];
    let clicks: Vec<&str> = agent["clicks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(&clicks[..2], ["goal", "sub"]);
    let acts: Vec<String> = of(&agent["episode"], "act")
        .iter()
        .map(|r| r["intention"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(acts, clicks);
    assert_eq!(of(&agent["episode"], "start")[0]["mode"], "agent");
    assert_eq!(of(&agent["episode"], "end").len(), 1);
    assert!(agent["result"].as_str().unwrap().contains("ended by done"));
    assert!(
        agent["goal_desc"].as_array().unwrap().len() > 2,
        "Goal made d^g dense: {agent}"
    );

    // Assist mode: every answer is logged with what was proposed and what the person sent.
    let assist = &summary["assist"];
    let answers = assist["answers"].as_array().unwrap();
    let logged = of(&assist["episode"], "answer");
    assert!(!answers.is_empty());
    assert_eq!(logged.len(), answers.len());
    for (a, r) in answers.iter().zip(&logged) {
        match a["kind"].as_str().unwrap() {
            "describe" => {
                let proposed = r["proposed"]["keep"].as_array().unwrap().len();
                assert_eq!(proposed as u64, a["proposed"].as_u64().unwrap());
                assert_eq!(
                    r["answer"]["keep"].as_array().unwrap().len() as u64,
                    a["kept"].as_u64().unwrap()
                );
                assert_eq!(
                    r["text"].as_array().unwrap().len() as u64,
                    a["kept"].as_u64().unwrap()
                );
            }
            _ => {
                assert_eq!(r["proposed"]["node"], a["suggested"]);
                assert_eq!(
                    r["answer"]["node"], a["chosen"],
                    "the clicked viewpoint was sent"
                );
            }
        }
    }
    assert_eq!(of(&assist["episode"], "end").len(), 1);

    // The second tab is refused with a message and offered the takeover.
    let tab = &summary["second_tab"];
    assert!(
        tab["message"]
            .as_str()
            .unwrap()
            .contains("another browser tab"),
        "{tab}"
    );
    assert_eq!(tab["takeover"], 1);

    // Without the printed token the page is served, its API calls are not.
    let refused = summary["no_token"]["message"].as_str().unwrap();
    assert!(
        refused.contains("X-Hari-Token") && refused.contains("printed"),
        "{refused}"
    );
    assert!(url.contains("?token="), "{url}");
    assert_eq!(
        lines(&log).len(),
        records.len(),
        "nothing logged without it"
    );

    // Both episodes are traces in `hari eval --trace` format.
    let traces = lines(&trace);
    let names: Vec<&str> = traces
        .iter()
        .map(|t| t["agent"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["person", "learned_rl+person"]);
    assert_eq!(traces[0]["steps"].as_array().unwrap().len(), clicks.len());
    assert_eq!(traces[0]["split"], "val_unseen_str");

    for f in [
        "play-agent.png",
        "play-agent-end.png",
        "play-assist.png",
        "play-assist-sub.png",
    ] {
        assert!(
            std::fs::metadata(shots.join(f)).unwrap().len() > 10_000,
            "{f}"
        );
        if let Ok(keep) = std::env::var("HARI_PLAY_SCREENSHOTS") {
            std::fs::copy(shots.join(f), Path::new(&keep).join(f)).unwrap();
        }
    }
}

/// The server stops in the middle of an episode: the page says so (and how to go on), and once
/// the server is back a reload continues the episode where the log left it.
#[test]
fn the_page_survives_a_server_stopped_mid_episode() {
    require_browser();
    let dir = tempfile::tempdir().unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let (mut server, url) = serve(dir.path(), port);
    let mut script = node(&[&url, dir.path().to_str().unwrap(), "restart"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut to_script = script.stdin.take().unwrap();
    let mut summary = None;
    for line in BufReader::new(script.stdout.take().unwrap()).lines() {
        let line = line.unwrap();
        match line.as_str() {
            "STOP-SERVER" => {
                server.kill().unwrap();
                server.wait().unwrap();
                writeln!(to_script, "stopped").unwrap();
            }
            "START-SERVER" => {
                let (s, again) = serve(dir.path(), port);
                assert_eq!(again, url, "same port, same token (kept beside the log)");
                server = s;
                writeln!(to_script, "started").unwrap();
            }
            json => summary = Some(serde_json::from_str::<Value>(json).unwrap()),
        }
    }
    assert!(script.wait().unwrap().success(), "play.mjs restart failed");
    let _ = server.kill();
    let _ = server.wait();
    let r = &summary.expect("play.mjs printed its summary")["restart"];
    let offline = r["offline"].as_str().unwrap();
    assert!(
        offline.contains("not answering") && offline.contains("reload"),
        "{offline}"
    );
    assert_eq!(r["resumed"], 1, "the step before the stop is still there");
    assert_eq!(
        r["steps"], 2,
        "the request sent while stopped never happened"
    );
    let acts: Vec<String> = lines(&dir.path().join("ex.jsonl"))
        .iter()
        .filter(|x| x["type"] == "act")
        .map(|x| x["intention"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(acts, ["goal", "done"]);
}
