//! `hari experiment … --slurm FILE`: the job-array script's parts, run here in order, give the
//! stages and tables a local `--jobs` run gives; `bash FILE` submits π̂, the ψθ array and the
//! tables with the right dependencies.

use std::path::Path;
use std::process::{Command, Output};

fn hari(dir: &Path, args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_hari"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "hari {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn bash(script: &Path, args: &[&str], path: Option<&str>) -> Output {
    let mut c = Command::new("bash");
    c.arg(script).args(args);
    if let Some(p) = path {
        c.env("PATH", p);
    }
    c.output().unwrap()
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn slurm_script_parts_reproduce_a_jobs_run_and_submit_with_dependencies() {
    let t = tempfile::tempdir().unwrap();
    let root = t.path();
    let (a, b) = (root.join("a"), root.join("b"));
    let script = root.join("job.sh");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    // `hari experiment stack --preset tiny --retrain` into `dir`, with `extra` options.
    let stack = |dir: &Path, extra: &[&str]| {
        let (runs, out) = (s(&dir.join("runs")), s(&dir.join("out")));
        let mut args = vec![
            "experiment",
            "stack",
            "--preset",
            "tiny",
            "--retrain",
            "--quiet",
        ];
        args.extend(["--runs", &runs, "--out", &out]);
        args.extend(extra);
        hari(root, &args);
    };
    stack(&a, &["--slurm", &s(&script)]);
    let text = std::fs::read_to_string(&script).unwrap();
    // --slurm opens the run directories (their config.json) but trains nothing itself.
    for st in files(&a.join("runs")) {
        assert_eq!(files(&a.join("runs").join(&st)), ["config.json"], "{st}");
    }
    let tasks: usize = text
        .lines()
        .find_map(|l| l.strip_prefix("TASKS="))
        .expect("TASKS= line")
        .parse()
        .unwrap();
    assert_eq!(tasks, 9, "Table 2's stages: L = 1–3 × ψθ seeds 1–3");
    // The parts in order, here, one thread each.
    let ok = |o: Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ok(bash(&script, &["pretrain"], None));
    for k in 0..tasks {
        ok(bash(&script, &["task", &k.to_string()], None));
    }
    ok(bash(&script, &["tables"], None));
    // The same experiment with two ψθ stages side by side.
    stack(&b, &["--jobs", "2"]);
    let (oa, ob) = (a.join("out/tiny"), b.join("out/tiny"));
    assert_eq!(files(&oa), files(&ob));
    for f in files(&ob)
        .iter()
        .filter(|f| f.ends_with(".csv") || f.ends_with(".txt"))
    {
        assert_eq!(
            std::fs::read(oa.join(f)).unwrap(),
            std::fs::read(ob.join(f)).unwrap(),
            "{f}"
        );
    }
    let stages = files(&ob.join("stages"));
    assert_eq!(
        files(&oa.join("stages")),
        stages,
        "the same stages (run hashes)"
    );
    assert_eq!(stages.len(), 1 + tasks, "π̂ and the nine ψθ");
    for st in &stages {
        let m = |o: &Path| std::fs::read(o.join("stages").join(st).join("metrics.csv")).unwrap();
        assert_eq!(m(&oa), m(&ob), "{st}/metrics.csv");
    }
    // A task outside the array is refused.
    let o = bash(&script, &["task", &tasks.to_string()], None);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("this array has tasks 0..8"));
    // Submission: π̂, then the array after π̂, then the tables after the array.
    let bin = root.join("bin");
    std::fs::create_dir(&bin).unwrap();
    let log = root.join("sbatch.log");
    std::fs::write(
        bin.join("sbatch"),
        format!(
            "#!/usr/bin/env bash\necho \"$*\" >> '{0}'\necho $((1000 + $(wc -l < '{0}')))\n",
            log.display()
        ),
    )
    .unwrap();
    Command::new("chmod")
        .arg("+x")
        .arg(bin.join("sbatch"))
        .status()
        .unwrap();
    let path = format!("{}:/usr/bin:/bin", bin.display());
    let o = bash(&script, &[], Some(&path));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let calls = std::fs::read_to_string(&log).unwrap();
    let calls: Vec<&str> = calls.lines().collect();
    assert_eq!(calls.len(), 3, "{calls:?}");
    assert!(calls[0].contains("--wrap bash '") && calls[0].ends_with("' pretrain"));
    assert!(
        calls[1].contains("--array 0-8 --dependency afterok:1001"),
        "{}",
        calls[1]
    );
    assert!(calls[1].ends_with("' task"));
    assert!(
        calls[2].contains("--dependency afterok:1002"),
        "{}",
        calls[2]
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("ψθ array 1002 (9 tasks), tables 1003"));
    // Without sbatch: a clear error, nothing submitted.
    let empty = root.join("empty");
    std::fs::create_dir(&empty).unwrap();
    let bare = format!("{}:/usr/bin:/bin", empty.display());
    let slurm_here = Command::new("sh")
        .args(["-c", "command -v sbatch"])
        .env("PATH", &bare)
        .output()
        .unwrap()
        .status
        .success();
    if slurm_here {
        return; // a machine with Slurm: the real sbatch would be called
    }
    let o = bash(&script, &[], Some(&bare));
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("sbatch is missing"));
}
