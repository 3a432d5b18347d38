//! The docs quote the committed results: every figure of Table 1 in `results/small/README.md`,
//! and of the shorter table under README.md's "Results at a glance", equals
//! `results/small/table1_test.csv` (one decimal, as written there).

use std::collections::HashMap;
use std::path::Path;

/// The tables' row labels and the agents of `table1_test.csv` they quote.
const ROWS: [(&str, &str); 13] = [
    ("no assistance", "no_assistance"),
    ("dense goal", "dense_goal"),
    ("dense state", "dense_state"),
    ("dense goal + state", "dense_goal_and_state"),
    ("random (budget-matched)", "random_matched"),
    ("uncertainty_top_prob_cur", "uncertainty_top_prob_cur"),
    ("uncertainty_top_prob_sub", "uncertainty_top_prob_sub"),
    ("uncertainty_entropy_cur", "uncertainty_entropy_cur"),
    ("uncertainty_entropy_sub", "uncertainty_entropy_sub"),
    ("**learned RL**", "learned_rl"),
    (
        "learned RL, greedy decoding (not in the paper)",
        "learned_rl_greedy",
    ),
    (
        "learned RL, uncooperative assistant",
        "learned_rl_uncooperative",
    ),
    ("skyline (perfect subgoals)", "skyline_perfect_subgoals"),
];

/// The page with the full Table 1, and its heading there.
const RESULTS: &str = "results/small/README.md";
const HEADING: &str = "### Table 1 (test), `small`";
/// README.md's heading of the short table: a subset of the rows, every figure checked.
const GLANCE: &str = "## Results at a glance";

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The committed table: agent → its seven cells (three successes, four counts).
fn committed() -> HashMap<String, Vec<String>> {
    let path = root().join("results/small/table1_test.csv");
    let mut r = csv::Reader::from_path(&path).expect("results/small/table1_test.csv");
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            let cells: Vec<String> = rec.iter().skip(1).map(String::from).collect();
            (rec[0].to_string(), cells)
        })
        .collect()
}

/// The rows of the first table after `heading` in `text` (the contents of `file`): label → the
/// seven figures of its "ours" columns, in CSV order.
fn quoted(file: &str, text: &str, heading: &str) -> HashMap<String, Vec<String>> {
    let start = text
        .find(heading)
        .unwrap_or_else(|| panic!("{file} has no section \"{heading}\""));
    let mut rows = HashMap::new();
    for line in text[start..]
        .lines()
        .skip(1)
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
    {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if cells.len() < 3 || cells[0] == "agent" || cells[0].starts_with("---") {
            continue;
        }
        let strip = |s: &str| s.trim_matches('*').to_string();
        let mut figures: Vec<String> = cells[1].split('/').map(|s| strip(s.trim())).collect();
        figures.extend(cells[2].split_whitespace().map(strip));
        rows.insert(cells[0].to_string(), figures);
    }
    rows
}

fn read(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The quoted rows that differ from the committed CSV, as messages naming `file`.
fn differences(file: &str, quoted: &HashMap<String, Vec<String>>) -> Vec<String> {
    let committed = committed();
    let mut wrong = Vec::new();
    for (label, agent) in ROWS {
        let csv = committed
            .get(agent)
            .unwrap_or_else(|| panic!("table1_test.csv has no row {agent}"));
        if let Some(row) = quoted.get(label)
            && row != csv
        {
            wrong.push(format!(
                "{label}: {file} {row:?}, results/small/table1_test.csv {csv:?}"
            ));
        }
    }
    wrong
}

#[test]
fn results_table1_equals_the_committed_csv() {
    let quoted = quoted(RESULTS, &read(RESULTS), HEADING);
    for (label, _) in ROWS {
        assert!(
            quoted.contains_key(label),
            "{RESULTS}'s Table 1 has no row \"{label}\""
        );
    }
    let wrong = differences(RESULTS, &quoted);
    assert!(
        wrong.is_empty(),
        "{RESULTS}'s Table 1 differs from the committed CSV:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn readme_results_at_a_glance_equal_the_committed_csv() {
    let quoted = quoted("README.md", &read("README.md"), GLANCE);
    assert!(
        quoted.len() >= 3,
        "README.md's \"{GLANCE}\" quotes {} rows",
        quoted.len()
    );
    for label in quoted.keys() {
        assert!(
            ROWS.iter().any(|(l, _)| *l == label.as_str()),
            "README.md's \"{GLANCE}\" has a row \"{label}\" that no CSV row checks: use one of {:?}",
            ROWS.map(|(l, _)| l)
        );
    }
    let wrong = differences("README.md", &quoted);
    assert!(
        wrong.is_empty(),
        "README.md's \"{GLANCE}\" differs from the committed CSV:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_readme_parser_reads_a_row_and_misses_none() {
    let text = format!(
        "{HEADING} — x\n\n| agent | ours | counts | paper |\n|---|---|---|---|\n\
         | **learned RL** | **88.6 / 89.2 / 14.4** | 9.1 0.2 6.3 14.1 | 85.8 |\n\nafter\n| x | y |\n"
    );
    let q = quoted("the test text", &text, HEADING);
    assert_eq!(q.len(), 1);
    assert_eq!(
        q["**learned RL**"],
        ["88.6", "89.2", "14.4", "9.1", "0.2", "6.3", "14.1"]
    );
}
