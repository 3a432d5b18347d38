//! `experiment cost_seeds`: Figure 3's cost sweep with ψθ seeds 1–3. Its seed-1 column is
//! `experiment cost`'s own ψθ (the same stages), the mean and standard error are over seeds,
//! and the seeds' stages are the ones `--jobs` and `experiment stack` name. Beside Figure 3, F2
//! (learned RL − its tuned random baseline, test) at every cost.

use std::path::Path;
use std::process::Command;

fn experiment(root: &Path, names: &[&str], jobs: &str) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_hari"))
        .arg("experiment")
        .args(names)
        .args(["--preset", "tiny", "--retrain", "--jobs", jobs])
        .arg("--runs")
        .arg(root.join("runs"))
        .arg("--out")
        .arg(root.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{names:?}: {err}");
    err
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// One CSV's rows as field lists (header left out).
fn rows(p: &Path) -> Vec<Vec<String>> {
    read(p)
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

#[test]
fn cost_seeds_trains_every_cost_with_psi_seeds_1_to_3_and_summarises_over_seeds() {
    let t = tempfile::tempdir().unwrap();
    let log = experiment(t.path(), &["cost_seeds"], "2");
    // Six costs × three ψθ seeds, none trained before.
    assert!(
        log.contains("training 18 ψθ stages, 2 side by side"),
        "{log}"
    );
    let out = t.path().join("out/tiny");
    for f in [
        "figure3a_cost_vs_success_seeds.png",
        "figure3b_cost_vs_actions_seeds.png",
        "figure3_cost_seeds_config.txt",
    ] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 0, "{f}");
    }
    assert!(
        read(&out.join("figure3_cost_seeds_config.txt")).starts_with("# experiment cost_seeds")
    );
    let summary = rows(&out.join("figure3_cost_seeds.csv"));
    let splits = ["val_unseen_str", "val_unseen_obj", "val_unseen_env"];
    let costs = ["0", "0.01", "0.05", "0.1", "0.2", "0.5"];
    assert_eq!(summary.len(), costs.len() * splits.len());
    let long = rows(&out.join("figure3_cost_seeds_long.csv"));
    assert_eq!(long.len(), costs.len() * splits.len() * 3);
    for (i, r) in summary.iter().enumerate() {
        let (cost, split) = (costs[i / 3], splits[i % 3]);
        assert_eq!((r[0].as_str(), r[1].as_str()), (cost, split), "{r:?}");
        // Each seed's success is its own evaluation row in the long CSV …
        let per_seed: Vec<f64> = r[2].split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!(per_seed.len(), 3, "{r:?}");
        for (k, s) in per_seed.iter().enumerate() {
            let agent = format!("learned_rl_cost{cost}.seed{}", k + 1);
            let row = long
                .iter()
                .find(|l| l[0] == agent && l[1] == split)
                .unwrap_or_else(|| panic!("{agent} on {split} is not in the long CSV"));
            let success: f64 = row[3].parse().unwrap();
            assert!((success - s).abs() <= 0.05 + 1e-9, "{agent} {split}");
        }
        // … and the mean and its standard error are over the three seeds.
        let mean = per_seed.iter().sum::<f64>() / 3.0;
        let sd = (per_seed.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
        let (m, se): (f64, f64) = (r[3].parse().unwrap(), r[4].parse().unwrap());
        assert!((m - mean).abs() <= 0.1, "{r:?}");
        assert!((se - sd / 3f64.sqrt()).abs() <= 0.1, "{r:?}");
    }
    assert_eq!(
        rows(&out.join("figure3_cost_seeds_actions.csv")).len(),
        costs.len() * splits.len()
    );
    // F2 at every cost on the test splits: learned RL − the random baseline tuned on validation
    // to that ψθ's counts, per seed (each its own pair of test rows), mean and s.e. over seeds.
    let config = read(&out.join("figure3_cost_seeds_config.txt"));
    let f2 = rows(&out.join("figure3_cost_seeds_f2.csv"));
    let f2_long = rows(&out.join("figure3_cost_seeds_f2_long.csv"));
    let tests = ["test_unseen_str", "test_unseen_obj", "test_unseen_env"];
    assert_eq!(f2.len(), costs.len() * tests.len());
    assert_eq!(f2_long.len(), costs.len() * tests.len() * 3 * 2);
    let test_success = |agent: &str, split: &str| -> f64 {
        let row = f2_long
            .iter()
            .find(|l| l[0] == agent && l[1] == split)
            .unwrap_or_else(|| panic!("{agent} on {split} is not in the F2 long CSV"));
        row[3].parse().unwrap()
    };
    for (i, r) in f2.iter().enumerate() {
        let (cost, split) = (costs[i / 3], tests[i % 3]);
        assert_eq!((r[0].as_str(), r[1].as_str()), (cost, split), "{r:?}");
        let per_seed: Vec<f64> = r[4].split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!(per_seed.len(), 3, "{r:?}");
        let (mut ours, mut random) = (0.0, 0.0);
        for (k, d) in per_seed.iter().enumerate() {
            let seed = k + 1;
            let a = test_success(&format!("learned_rl_cost{cost}.seed{seed}"), split);
            let b = test_success(&format!("random_matched_cost{cost}.seed{seed}"), split);
            assert!(
                (a - b - d).abs() <= 0.1 + 1e-9,
                "{r:?}: seed {seed} {a} − {b}"
            );
            (ours, random) = (ours + a / 3.0, random + b / 3.0);
            // Each seed's baseline was tuned to its own counts.
            assert!(
                config.contains(&format!("# random_matched_cost{cost}.seed{seed}: target")),
                "{config}"
            );
        }
        let mean = per_seed.iter().sum::<f64>() / 3.0;
        let m: f64 = r[5].parse().unwrap();
        assert!((m - mean).abs() <= 0.1, "{r:?}");
        let (l, rm): (f64, f64) = (r[2].parse().unwrap(), r[3].parse().unwrap());
        assert!(
            (l - ours).abs() <= 0.1 && (rm - random).abs() <= 0.1,
            "{r:?}"
        );
    }
    assert!(
        std::fs::metadata(out.join("figure3c_cost_vs_f2_seeds.png"))
            .unwrap()
            .len()
            > 0
    );
    // Seed 1 is `experiment cost`'s ψθ: that experiment now trains nothing and its success at
    // every cost and split is the seed-1 column.
    let log = experiment(t.path(), &["cost"], "2");
    assert!(!log.contains("training"), "{log}");
    let cost = rows(&out.join("figure3_cost.csv"));
    for (r, c) in summary.iter().zip(&cost) {
        assert_eq!((&r[0], &r[1]), (&c[0], &c[1]));
        assert_eq!(r[2].split(' ').next().unwrap(), c[2], "{r:?} against {c:?}");
    }
}

#[test]
fn cost_pi_seeds_runs_cost_seeds_on_pi_seeds_1_to_3_and_summarises_over_them() {
    let t = tempfile::tempdir().unwrap();
    let log = experiment(t.path(), &["cost_pi_seeds"], "2");
    // Six costs × three ψθ seeds on each of the three π̂.
    assert_eq!(
        log.matches("training 18 ψθ stages, 2 side by side").count(),
        3,
        "{log}"
    );
    let out = t.path().join("out/tiny");
    // Each π̂ seed's own sweep, in the folder `--pi-seed S` writes to.
    let dirs = [out.clone(), out.join("pi_seed2"), out.join("pi_seed3")];
    let key = |r: &[String]| (r[0].clone(), r[1].clone());
    let per_pi: Vec<_> = dirs
        .iter()
        .map(|d| {
            let success = rows(&d.join("figure3_cost_seeds.csv"));
            let f2 = rows(&d.join("figure3_cost_seeds_f2.csv"));
            (success, f2)
        })
        .collect();
    let all = rows(&out.join("figure3_cost_pi_seeds.csv"));
    // Per cost: three validation and three test splits, each on π̂ 1, 2, 3 and over all.
    assert_eq!(all.len(), 6 * 6 * 4);
    let nums = |s: &str| -> Vec<f64> { s.split(' ').map(|x| x.parse().unwrap()).collect() };
    for group in all.chunks_exact(4) {
        let (finding, cost, split) = (&group[0][0], &group[0][1], &group[0][2]);
        let (mut values, mut means) = (Vec::new(), Vec::new());
        for (pi, r) in group[..3].iter().enumerate() {
            assert_eq!((&r[0], &r[1], &r[2]), (finding, cost, split), "{r:?}");
            assert_eq!(r[3], (pi + 1).to_string(), "{r:?}");
            // Its values and mean are that π̂'s own cost_seeds row: success per ψθ seed on
            // validation, or learned RL − random per ψθ seed on test.
            let (success, f2) = &per_pi[pi];
            let (table, values_at, mean_at) = match finding.as_str() {
                "success" => (success, 2, 3),
                "learned_rl - random_matched" => (f2, 4, 5),
                f => panic!("unknown finding {f}"),
            };
            let own = table
                .iter()
                .find(|o| key(o) == (cost.clone(), split.clone()))
                .unwrap_or_else(|| panic!("π̂ {}: no {cost} {split} row", pi + 1));
            assert_eq!(nums(&r[4]), nums(&own[values_at]), "{r:?} against {own:?}");
            assert_eq!(r[5], own[mean_at], "{r:?} against {own:?}");
            values.extend(nums(&r[4]));
            means.push(r[5].parse::<f64>().unwrap());
        }
        // Over all π̂: every value, the mean of the π̂ seeds' means and its standard error.
        let a = &group[3];
        assert_eq!(
            (&a[0], &a[1], &a[2], a[3].as_str()),
            (finding, cost, split, "all")
        );
        assert_eq!(nums(&a[4]), values, "{a:?}");
        let mean = means.iter().sum::<f64>() / 3.0;
        let sd = (means.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
        let (m, se): (f64, f64) = (a[5].parse().unwrap(), a[6].parse().unwrap());
        assert!((m - mean).abs() <= 0.1, "{a:?}");
        assert!((se - sd / 3f64.sqrt()).abs() <= 0.1, "{a:?}");
    }
    for f in [
        "figure3a_cost_vs_success_pi_seeds.png",
        "figure3c_cost_vs_f2_pi_seeds.png",
    ] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 0, "{f}");
    }
    // The config names three different π̂ and where each one's tunings are.
    let config = read(&out.join("figure3_cost_pi_seeds_config.txt"));
    assert!(config.starts_with("# experiment cost_pi_seeds"), "{config}");
    let stages: Vec<&str> = config
        .lines()
        .filter(|l| l.starts_with("# π̂ seed "))
        .collect();
    assert_eq!(stages.len(), 3, "{config}");
    assert!(
        stages[1].ends_with("pi_seed2/figure3_cost_seeds_config.txt"),
        "{config}"
    );
    let names: std::collections::BTreeSet<_> = stages
        .iter()
        .map(|l| l.split("stage ").nth(1).unwrap().split(')').next().unwrap())
        .collect();
    assert_eq!(names.len(), 3, "{config}");
}
