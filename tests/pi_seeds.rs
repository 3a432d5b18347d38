//! π̂ seeds (`--pi-seed`, `experiment pi_seeds`): the preset's own seed is the committed π̂,
//! another seed is another π̂ stage on the same tasks, and `pi_seeds` judges Table 1's findings
//! over π̂ × ψθ seeds with the standard error over π̂ seeds.

use std::path::Path;
use std::process::{Command, Output};

fn hari(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hari"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

fn committed_pretrain_stage() -> String {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/tiny/stages");
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .find(|n| n.starts_with("pretrain-"))
        .expect("results/tiny/stages holds π̂'s stage")
}

#[test]
fn pi_seed_options_name_the_preset_pi_or_another_stage_and_refuse_zero() {
    let t = tempfile::tempdir().unwrap();
    let o = hari(
        t.path(),
        &["pretrain", "--preset", "tiny", "--pi-seed", "0"],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--pi-seed 0: π̂ seeds start at 1"), "{err}");
    // `experiment pi_seeds` picks its π̂ seeds itself and runs alone.
    for extra in [&["--pi-seed", "2"][..], &["main"][..]] {
        let mut args = vec!["experiment", "pi_seeds", "--preset", "tiny"];
        args.extend(extra);
        let o = hari(t.path(), &args);
        assert!(!o.status.success(), "{args:?}");
    }
}

#[test]
fn pi_seeds_experiment_judges_findings_over_pi_and_psi_seeds() {
    let t = tempfile::tempdir().unwrap();
    let root = t.path();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (runs, out) = (s(&root.join("runs")), s(&root.join("out")));
    let common = ["--preset", "tiny", "--retrain", "--quiet", "--runs", &runs];
    let mut args = vec!["experiment", "pi_seeds", "--jobs", "2", "--out", &out];
    args.extend(common);
    ok(hari(root, &args));
    let stages: Vec<String> = {
        let mut v: Vec<String> = std::fs::read_dir(root.join("out/tiny/stages"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let pretrain: Vec<&String> = stages
        .iter()
        .filter(|n| n.starts_with("pretrain-"))
        .collect();
    assert_eq!(pretrain.len(), 3, "one π̂ per seed: {stages:?}");
    assert_eq!(
        stages.len(),
        3 + 3 * 6,
        "and six ψθ (3 seeds × 2 assistants) on each"
    );
    // π̂ seed 1 is the preset's own π̂: the committed stage's name (its configuration's hash).
    assert!(pretrain.contains(&&committed_pretrain_stage()));
    // `--pi-seed 2` opens seed 2's stage, already finished by the experiment.
    let mut args = vec!["pretrain", "--pi-seed", "2"];
    args.extend(common.iter().filter(|a| **a != "--retrain"));
    let line = ok(hari(root, &args));
    let dir = line
        .trim()
        .strip_prefix("π̂ ready: ")
        .expect(&line)
        .to_string();
    let name = Path::new(&dir)
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert!(pretrain.contains(&&name) && name != committed_pretrain_stage());

    let csv = std::fs::read_to_string(root.join("out/tiny/pi_seeds_findings.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("finding,split,pi_seed,values,mean,se"));
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(
        rows.len(),
        5 * 3 * 4,
        "5 findings × 3 test splits × (3 π̂ seeds + all)"
    );
    for chunk in rows.chunks(4) {
        let pis: Vec<&str> = chunk.iter().map(|r| r[2].as_str()).collect();
        assert_eq!(pis, ["1", "2", "3", "all"]);
        let per_psi =
            chunk[0][0] != "dense_state - no_assistance" && chunk[0][0] != "dense_goal_and_state";
        let n = |r: &Vec<String>| r[3].split(' ').count();
        for r in &chunk[..3] {
            assert_eq!(n(r), if per_psi { 3 } else { 1 }, "{r:?}");
        }
        assert_eq!(n(&chunk[3]), 3 * n(&chunk[0]));
        // `all` is the mean of the π̂ seeds' means (to the CSV's one decimal).
        let means: Vec<f64> = chunk[..3].iter().map(|r| r[4].parse().unwrap()).collect();
        let all: f64 = chunk[3][4].parse().unwrap();
        assert!(
            (means.iter().sum::<f64>() / 3.0 - all).abs() <= 0.051,
            "{chunk:?}"
        );
    }
    let long = std::fs::read_to_string(root.join("out/tiny/pi_seeds_test_long.csv")).unwrap();
    for agent in [
        "no_assistance@pi3,",
        "dense_state@pi2,",
        "learned_rl@pi1.seed1,",
        "random_matched@pi2.seed3,",
        "learned_rl_greedy@pi1.seed2,",
        "random_matched_greedy@pi3.seed1,",
        "learned_rl_uncooperative@pi3.seed2,",
    ] {
        assert_eq!(long.matches(agent).count(), 3, "{agent} on each test split");
    }
}
