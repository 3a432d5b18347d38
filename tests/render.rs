//! Traces read back: `hari render` (the map of one episode), `hari eval --render`, `hari score`
//! (eval's rows from a trace) and their errors. Traces come from `hari eval` with the oracle or
//! noisy-oracle executor and rule agents, so nothing is trained.

mod common;

use std::path::{Path, PathBuf};

use common::data_dir;

use clap::Parser;
use hari::cli::{Cli, run};
use hari::eval::{TraceEpisode, read_trace};
use hari::plot::episode::{CANVAS, LEGEND_W, PATH_COLOR};

/// Runs `hari ARGS…` in this process.
fn hari(args: &[&str]) -> anyhow::Result<()> {
    let mut all = vec!["hari"];
    all.extend_from_slice(args);
    run(Cli::try_parse_from(all).expect("arguments parse"))
}

/// `hari ARGS…` must fail; its message (with causes).
fn hari_err(args: &[&str]) -> String {
    match hari(args) {
        Ok(()) => panic!("hari {args:?} succeeded"),
        Err(e) => format!("{e:#}"),
    }
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

/// A `tiny` trace of one rule agent on the oracle executor, on `split`.
fn tiny_trace(dir: &Path, split: &str) -> PathBuf {
    let t = dir.join("trace.jsonl");
    hari(&[
        "eval",
        "--preset",
        "tiny",
        "--exec",
        "oracle",
        "--agent",
        "dense_goal_and_state",
        "--split",
        split,
        "--trace",
        s(&t),
    ])
    .unwrap();
    t
}

/// Width, height and RGB pixels of a PNG.
fn read_png(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let bytes = &buf[..info.buffer_size()];
    let step = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        c => panic!("unexpected colour type {c:?}"),
    };
    let px = bytes.chunks(step).map(|c| [c[0], c[1], c[2]]).collect();
    (info.width, info.height, px)
}

/// Pixels of exactly `color` in the map area (left of the legend, below the title).
fn count_in_map(w: u32, px: &[[u8; 3]], color: [u8; 3]) -> usize {
    px.iter()
        .enumerate()
        .filter(|(i, p)| {
            let (x, y) = ((*i as u32) % w, (*i as u32) / w);
            x < w - LEGEND_W as u32 && y > 70 && **p == color
        })
        .count()
}

fn write_lines(path: &Path, eps: &[TraceEpisode]) {
    let text: String = eps
        .iter()
        .map(|e| serde_json::to_string(e).unwrap() + "\n")
        .collect();
    std::fs::write(path, text).unwrap();
}

#[test]
fn render_draws_a_map_with_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny_trace(dir.path(), "test_unseen_env");
    let eps = read_trace(&t).unwrap();
    // An episode that moves (the oracle reaches every goal along a path of ≥ 4 moves).
    let k = eps
        .iter()
        .position(|e| e.steps.iter().any(|s| s.node != s.next_node))
        .unwrap();
    // Into a folder that does not exist yet.
    let out = dir.path().join("new").join("map.png");
    hari(&[
        "render",
        "--preset",
        "tiny",
        "--trace",
        s(&t),
        "--episode",
        &k.to_string(),
        "--out",
        s(&out),
    ])
    .unwrap();
    let (w, h, px) = read_png(&out);
    assert_eq!((w, h), CANVAS);
    let mut colors: Vec<[u8; 3]> = px.clone();
    colors.sort_unstable();
    colors.dedup();
    assert!(colors.len() > 20, "only {} colours: blank?", colors.len());
    let white = px.iter().filter(|p| **p == [255, 255, 255]).count();
    assert!(white < px.len() * 95 / 100, "almost all white");
    let path_color = [PATH_COLOR.0, PATH_COLOR.1, PATH_COLOR.2];
    let with_path = count_in_map(w, &px, path_color);
    assert!(with_path > 100, "{with_path} path pixels");
    // The same episode without its moves draws no path.
    let mut still = eps[k].clone();
    for st in &mut still.steps {
        st.next_node = st.node;
    }
    let t2 = dir.path().join("still.jsonl");
    write_lines(&t2, &[still]);
    let out2 = dir.path().join("still.png");
    hari(&["render", "--trace", s(&t2), "--out", s(&out2)]).unwrap();
    let (w2, _, px2) = read_png(&out2);
    assert_eq!(count_in_map(w2, &px2, path_color), 0);
    // Written atomically: no temporary file left behind.
    let left: Vec<_> = std::fs::read_dir(dir.path().join("new"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn render_selects_by_task_id_and_agent() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny_trace(dir.path(), "val");
    let out = dir.path().join("t.png");
    let base = ["render", "--trace", s(&t), "--out", s(&out)];
    // Task 3 exists in all three validation splits.
    let err = hari_err(&[&base[..], &["--task-id", "3"]].concat());
    assert!(
        err.contains("several splits") && err.contains("--split"),
        "{err}"
    );
    hari(
        &[
            &base[..],
            &[
                "--task-id",
                "3",
                "--agent",
                "dense_goal_and_state",
                "--split",
                "val_unseen_obj",
            ],
        ]
        .concat(),
    )
    .unwrap();
    assert!(out.is_file());
    let err = hari_err(&[&base[..], &["--task-id", "3", "--agent", "nobody"]].concat());
    assert!(
        err.contains("no episode of agent 'nobody'") && err.contains("dense_goal_and_state"),
        "{err}"
    );
    let err = hari_err(
        &[
            &base[..],
            &["--task-id", "99999", "--split", "val_unseen_env"],
        ]
        .concat(),
    );
    assert!(err.contains("no episode with task id 99999"), "{err}");
}

#[test]
fn render_and_score_errors_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny_trace(dir.path(), "test_unseen_str");
    let eps = read_trace(&t).unwrap();
    let n = eps.len();
    let out = dir.path().join("e.png");
    let o = s(&out);

    // A missing file.
    let missing = dir.path().join("nope.jsonl");
    let err = hari_err(&["render", "--trace", s(&missing), "--out", o]);
    assert!(
        err.contains("cannot read the trace") && err.contains("nope.jsonl"),
        "{err}"
    );
    let err = hari_err(&["score", s(&missing)]);
    assert!(err.contains("cannot read the trace"), "{err}");

    // A malformed line: file and line number.
    let bad = dir.path().join("bad.jsonl");
    let first = serde_json::to_string(&eps[0]).unwrap();
    std::fs::write(&bad, format!("{first}\n{{\"agent\": \"x\", \n")).unwrap();
    for cmd in [
        vec!["render", "--trace", s(&bad), "--out", o],
        vec!["score", s(&bad)],
    ] {
        let err = hari_err(&cmd);
        assert!(err.contains(&format!("{}:2", bad.display())), "{err}");
    }
    // An unknown intention: file and line too.
    let mut odd = eps[0].clone();
    odd.steps[0].asked = "dance".into();
    write_lines(&bad, &[eps[0].clone(), eps[1].clone(), odd]);
    let err = hari_err(&["score", s(&bad)]);
    assert!(
        err.contains(&format!("{}:3", bad.display())) && err.contains("dance"),
        "{err}"
    );

    // An index out of range says how many there are.
    let err = hari_err(&[
        "render",
        "--trace",
        s(&t),
        "--episode",
        "100000",
        "--out",
        o,
    ]);
    assert!(err.contains(&format!("holds {n} episodes")), "{err}");

    // A house that this world lacks, and viewpoints out of range: suggest the world flags.
    let mut alien = eps[0].clone();
    alien.house = "nowhere-7".into();
    let mut far = eps[0].clone();
    far.start = 60000;
    // A move between viewpoints that are not neighbours.
    let preset = hari::config::Preset::load("tiny").unwrap();
    let w = hari::han::source::load_world(&preset, &hari::han::source::WorldSource::Procedural)
        .unwrap();
    let house = w.world.house(w.world.house_index(&eps[0].house).unwrap());
    let mut jump = eps[0].clone();
    let hop = jump
        .steps
        .iter()
        .position(|s| s.node != s.next_node)
        .unwrap();
    let from = jump.steps[hop].node;
    jump.steps[hop].next_node = (0..house.len() as u16)
        .find(|&v| v != from && !house.neighbours(from).contains(&v))
        .unwrap();
    for (ep, want) in [
        (alien, "house 'nowhere-7' is not in this world"),
        (far, "viewpoint 60000 is out of range"),
        (jump, "which are not neighbours"),
    ] {
        write_lines(&bad, &[ep]);
        let err = hari_err(&["render", "--trace", s(&bad), "--out", o]);
        assert!(err.contains(want) && err.contains("--preset"), "{err}");
    }
    assert!(!out.exists());
}

#[test]
fn render_failures_exit_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hari"))
        .args(["render", "--trace"])
        .arg(dir.path().join("missing.jsonl"))
        .arg("--out")
        .arg(dir.path().join("x.png"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot read the trace"), "{err}");
}

#[test]
fn score_reproduces_eval_rows_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let (t, eval_csv, score_csv) = (
        dir.path().join("t.jsonl"),
        dir.path().join("eval.csv"),
        dir.path().join("score.csv"),
    );
    // Every rule agent and the random baseline on a noisy oracle: failures, task errors, costs.
    hari(&[
        "eval",
        "--preset",
        "tiny",
        "--exec",
        "noisy:0.6",
        "--agent",
        "all",
        "--split",
        "all",
        "--trace",
        s(&t),
        "--csv",
        s(&eval_csv),
    ])
    .unwrap();
    hari(&["score", s(&t), "--csv", s(&score_csv)]).unwrap();
    let (a, b) = (
        std::fs::read_to_string(&eval_csv).unwrap(),
        std::fs::read_to_string(&score_csv).unwrap(),
    );
    assert_eq!(a, b);
    assert_eq!(a.lines().count(), 1 + 5 * 6, "{a}");
    // Not trivially equal: some runs fail and cost something.
    let eps = read_trace(&t).unwrap();
    let rows = hari::eval::score(&eps).unwrap();
    assert!(rows.iter().any(|r| r.success < 100.0 && r.task_error > 0.0));
    assert!(rows.iter().all(|r| r.total_cost > 0.0));
    // `--by-house` splits every (agent, split) row into its houses: episodes and successes
    // add up to the split's, and each house row holds only that house's episodes.
    let by_house = hari::eval::score_grouped(&eps, true).unwrap();
    assert!(by_house.len() > rows.len());
    for r in &rows {
        let parts: Vec<_> = by_house
            .iter()
            .filter(|h| h.agent == r.agent && h.split.starts_with(&format!("{}/", r.split)))
            .collect();
        let n: usize = parts.iter().map(|h| h.episodes).sum();
        let won: f64 = parts.iter().map(|h| h.success * h.episodes as f64).sum();
        assert_eq!(n, r.episodes, "{}", r.split);
        assert!((won - r.success * r.episodes as f64).abs() < 1e-6);
        for h in &parts {
            let house = h.split.rsplit('/').next().unwrap();
            let mine = eps
                .iter()
                .filter(|e| e.agent == r.agent && e.split == r.split && e.house == house)
                .count();
            assert_eq!(mine, h.episodes);
        }
    }
    hari(&["score", s(&t), "--by-house"]).unwrap();
}

#[test]
fn eval_render_draws_the_first_episodes_of_each_split() {
    let dir = tempfile::tempdir().unwrap();
    let pics = dir.path().join("pics");
    hari(&[
        "eval",
        "--preset",
        "tiny",
        "--exec",
        "oracle",
        "--agent",
        "dense_goal",
        "--split",
        "test",
        "--render",
        s(&pics),
        "--render-count",
        "2",
    ])
    .unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&pics)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 6, "{names:?}");
    for split in ["test_unseen_str", "test_unseen_obj", "test_unseen_env"] {
        for id in [0, 1] {
            assert!(
                names
                    .iter()
                    .any(|n| n.starts_with(&format!("dense_goal-{split}-task{id}-"))
                        && (n.ends_with("-success.png") || n.ends_with("-failure.png"))),
                "{names:?}"
            );
        }
    }
    let (w, h, _) = read_png(&pics.join(&names[0]));
    assert_eq!((w, h), CANVAS);
}

#[test]
fn mp3d_public_houses_get_one_panel_per_floor() {
    let Some(data) = data_dir() else {
        eprintln!("skipped: no Matterport3D public data");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("mp.jsonl");
    let world = [
        "--preset",
        "tiny",
        "--world",
        "mp3d-public",
        "--mp3d-dir",
        s(&data),
    ];
    hari(
        &[
            &["eval"][..],
            &world,
            &[
                "--exec",
                "noisy:0.7",
                "--agent",
                "dense_goal",
                "--split",
                "val",
                "--trace",
                s(&t),
            ],
        ]
        .concat(),
    )
    .unwrap();
    let eps = read_trace(&t).unwrap();
    let preset = hari::config::Preset::load("tiny").unwrap();
    let w = hari::han::source::load_world(
        &preset,
        &hari::han::source::WorldSource::Mp3dPublic(data.clone()),
    )
    .unwrap();
    // 1LXtFkjw3qL: a basement, a ground floor and an upper floor (cameras at about −1.7, 1.3
    // and 4.6 m); 17DRP5sb8fy is one floor.
    for (house, floors) in [("1LXtFkjw3qL", 3), ("17DRP5sb8fy", 1)] {
        let ep = eps
            .iter()
            .find(|e| e.house == house)
            .unwrap_or_else(|| panic!("no episode in {house}"));
        let out = dir.path().join(format!("{house}.png"));
        let map = hari::plot::episode::draw_in(&out, &w.world, ep).unwrap();
        assert_eq!(map.floors, floors, "{house}");
        let (wd, ht, px) = read_png(&out);
        assert_eq!((wd, ht), CANVAS);
        assert!(px.iter().filter(|p| **p != [255, 255, 255]).count() > 10_000);
    }
    // Through the command line, with the world flags.
    let k = eps.iter().position(|e| e.house == "1LXtFkjw3qL").unwrap();
    let out = dir.path().join("cli.png");
    hari(
        &[
            &["render"][..],
            &world,
            &[
                "--trace",
                s(&t),
                "--episode",
                &k.to_string(),
                "--out",
                s(&out),
            ],
        ]
        .concat(),
    )
    .unwrap();
    // Without them the house is not in the (procedural) world.
    let err = hari_err(&[
        "render",
        "--trace",
        s(&t),
        "--episode",
        "0",
        "--out",
        s(&out),
    ]);
    assert!(
        err.contains("is not in this world") && err.contains("--world"),
        "{err}"
    );
}

#[test]
fn success_charts_take_error_bars() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bars.png");
    let groups: Vec<String> = ["L = 1", "L = 2"].iter().map(|s| s.to_string()).collect();
    let series: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
    let values = vec![vec![50.0, 70.0], vec![10.0, 30.0]];
    let se: Vec<Vec<f64>> = values
        .iter()
        .map(|r| {
            r.iter()
                .map(|&v| 100.0 * hari::eval::binomial_se(v / 100.0, 300))
                .collect()
        })
        .collect();
    hari::plot::grouped_bars(&p, "t", "success (%)", &groups, &series, &values, Some(&se)).unwrap();
    let (w, h, _) = read_png(&p);
    assert_eq!((w, h), (800, 480));
    let l = dir.path().join("lines.png");
    hari::plot::lines(
        &l,
        "t",
        "x",
        "success (%)",
        &[0.0, 1.0],
        &series,
        &values,
        Some(&se),
    )
    .unwrap();
    assert!(l.is_file());
}
