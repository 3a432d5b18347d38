//! The `hari play` page in a real browser: Debian's chromium, driven by playwright-core
//! (tests/browser/play.mjs), plays one episode in each mode against a real server running the
//! trained tiny agent; the server's exchange log and trace must record exactly what was clicked.
//!
//! Needs `bash tests/browser/install.sh` once (README "Set-up"); `.ci/run` runs it.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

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
    // The trained tiny π̂ and ψθ, from the committed stages (never trained here).
    let mut server = Command::new(env!("CARGO_BIN_EXE_hari"))
        .args([
            "play",
            "--preset",
            "tiny",
            "--port",
            "0",
            "--quiet",
            "--reuse-only",
        ])
        .arg("--runs")
        .arg(dir.path().join("runs"))
        .arg("--log")
        .arg(&log)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(server.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string();
    let out = Command::new("node")
        .arg("play.mjs")
        .arg(&url)
        .arg(&shots)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser"))
        .output()
        .unwrap();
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
