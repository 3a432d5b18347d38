//! The paper-shaped tables and the experiments' small CSVs, each a `#[derive(Serialize)]` row
//! written by the csv crate. Numbers carry the precision of the paper's tables (one decimal for
//! success and counts), declared per field.

use serde::Serialize;

use crate::eval::EvalRow;

/// `{:.1}`, `{:.2}`, `{:.4}` and `{}` as serde field formats.
mod fixed {
    use serde::Serializer;

    pub fn dp1<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&format_args!("{x:.1}"))
    }
    pub fn dp2<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&format_args!("{x:.2}"))
    }
    pub fn dp4<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&format_args!("{x:.4}"))
    }
    /// Shortest form (`0.01`, `10`, not `10.0`).
    pub fn plain<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(x)
    }
    /// Numbers with one decimal, space-separated, in one field.
    pub fn dp1_list<S: Serializer>(x: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let cells: Vec<String> = x.iter().map(|v| format!("{v:.1}")).collect();
        s.collect_str(&cells.join(" "))
    }
    /// [`dp1_list`] with the sign always shown (differences).
    pub fn signed_dp1_list<S: Serializer>(x: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let cells: Vec<String> = x.iter().map(|v| format!("{v:+.1}")).collect();
        s.collect_str(&cells.join(" "))
    }
    /// One decimal, or an empty field.
    pub fn opt_dp1<S: Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match x {
            Some(x) => dp1(x, s),
            None => s.serialize_str(""),
        }
    }
}

/// Rows as CSV text, the header from the row type.
pub(super) fn csv_text<T: Serialize>(rows: &[T]) -> anyhow::Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    Ok(String::from_utf8(w.into_inner()?)?)
}

/// [`csv_text`] with the first column renamed (a sweep's `x` is named after its setting).
pub(super) fn csv_text_named<T: Serialize>(first: &str, rows: &[T]) -> anyhow::Result<String> {
    let text = csv_text(rows)?;
    let (header, body) = text.split_once('\n').unwrap_or((&text, ""));
    let rest = header.split_once(',').map_or("", |(_, r)| r);
    Ok(format!("{first},{rest}\n{body}"))
}

/// A line of the paper's tables: its key (the agent in Table 1, L in Table 2; the CSV names the
/// column), success per test/validation split, then the mean Cur, Goal, Sub, Do counts over the
/// splits.
#[derive(Clone, Debug, Serialize)]
pub(super) struct PaperLine {
    pub key: String,
    #[serde(serialize_with = "fixed::opt_dp1")]
    pub success_unseen_str: Option<f64>,
    #[serde(serialize_with = "fixed::opt_dp1")]
    pub success_unseen_obj: Option<f64>,
    #[serde(serialize_with = "fixed::opt_dp1")]
    pub success_unseen_env: Option<f64>,
    #[serde(serialize_with = "fixed::dp1")]
    pub cur: f64,
    #[serde(serialize_with = "fixed::dp1")]
    pub goal: f64,
    #[serde(serialize_with = "fixed::dp1")]
    pub sub: f64,
    #[serde(rename = "do", serialize_with = "fixed::dp1")]
    pub r#do: f64,
}

impl PaperLine {
    pub fn of(key: impl ToString, mine: &[&EvalRow]) -> Self {
        let succ = |suffix: &str| {
            mine.iter()
                .find(|r| r.split.ends_with(suffix))
                .map(|r| r.success)
        };
        let n = mine.len().max(1) as f64;
        let m = |f: fn(&EvalRow) -> f64| mine.iter().map(|r| f(r)).sum::<f64>() / n;
        PaperLine {
            key: key.to_string(),
            success_unseen_str: succ("unseen_str"),
            success_unseen_obj: succ("unseen_obj"),
            success_unseen_env: succ("unseen_env"),
            cur: m(|r| r.cur),
            goal: m(|r| r.goal),
            sub: m(|r| r.sub),
            r#do: m(|r| r.r#do),
        }
    }
}

/// One line per agent, in first-seen order.
fn per_agent(rows: &[EvalRow]) -> Vec<PaperLine> {
    let mut agents: Vec<&str> = Vec::new();
    for r in rows {
        if !agents.contains(&r.agent.as_str()) {
            agents.push(&r.agent);
        }
    }
    agents
        .into_iter()
        .map(|a| {
            let mine: Vec<&EvalRow> = rows.iter().filter(|r| r.agent == a).collect();
            PaperLine::of(a, &mine)
        })
        .collect()
}

/// Rows in the layout of `../shared/paper/table1_test.csv`: one line per agent, success per test
/// split, and the mean counts averaged over the three test splits.
pub fn paper_shape(rows: &[EvalRow]) -> String {
    csv_text_named("agent", &per_agent(rows)).expect("in-memory CSV")
}

/// [`paper_shape`] as an aligned text table for the terminal.
pub fn paper_table(rows: &[EvalRow]) -> String {
    let line = |f: [&str; 8]| {
        format!(
            "{:<28} {:>9} {:>9} {:>9} {:>5} {:>5} {:>5} {:>5}\n",
            f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7]
        )
    };
    let mut out = line([
        "agent",
        "UnseenStr",
        "UnseenObj",
        "UnseenEnv",
        "Cur",
        "Goal",
        "Sub",
        "Do",
    ]);
    let one = |x: Option<f64>| x.map_or(String::new(), |x| format!("{x:.1}"));
    for c in per_agent(rows) {
        let cells = [
            one(c.success_unseen_str),
            one(c.success_unseen_obj),
            one(c.success_unseen_env),
            one(Some(c.cur)),
            one(Some(c.goal)),
            one(Some(c.sub)),
            one(Some(c.r#do)),
        ];
        out.push_str(&line([
            &c.key, &cells[0], &cells[1], &cells[2], &cells[3], &cells[4], &cells[5], &cells[6],
        ]));
    }
    out
}

/// A line of a sweep's CSV (its first column is named after the swept setting).
#[derive(Serialize)]
pub(super) struct SweepRow {
    #[serde(serialize_with = "fixed::plain")]
    pub x: f64,
    pub split: String,
    #[serde(serialize_with = "fixed::dp1")]
    pub success: f64,
    #[serde(serialize_with = "fixed::dp2")]
    pub cur: f64,
    #[serde(serialize_with = "fixed::dp2")]
    pub goal: f64,
    #[serde(serialize_with = "fixed::dp2")]
    pub sub: f64,
    #[serde(rename = "do", serialize_with = "fixed::dp2")]
    pub r#do: f64,
}

/// A line of a sweep over ψθ seeds: one x and split, the success of each seed, their mean and
/// the standard error of that mean.
#[derive(Serialize)]
pub(super) struct SeedSummaryRow {
    #[serde(serialize_with = "fixed::plain")]
    pub x: f64,
    pub split: String,
    #[serde(serialize_with = "fixed::dp1_list")]
    pub per_seed: Vec<f64>,
    #[serde(serialize_with = "fixed::dp1")]
    pub mean: f64,
    #[serde(serialize_with = "fixed::dp1")]
    pub se: f64,
}

/// A line of `figure3_cost_seeds_f2.csv`: at one cost and test split, learned RL's and its tuned
/// random baseline's success as the mean over ψθ seeds, then learned RL − random per seed, its
/// mean and the standard error of that mean.
#[derive(Serialize)]
pub(super) struct CostFindingRow {
    #[serde(serialize_with = "fixed::plain")]
    pub cost: f64,
    pub split: &'static str,
    #[serde(serialize_with = "fixed::dp1")]
    pub learned_rl: f64,
    #[serde(serialize_with = "fixed::dp1")]
    pub random_matched: f64,
    #[serde(serialize_with = "fixed::signed_dp1_list")]
    pub per_seed: Vec<f64>,
    #[serde(serialize_with = "fixed::dp1")]
    pub mean: f64,
    #[serde(serialize_with = "fixed::dp1")]
    pub se: f64,
}

/// A line of Figure 3b over ψθ seeds: one x and split, each request's mean count per episode
/// over seeds and the standard error of that mean.
#[derive(Serialize)]
pub(super) struct SeedCountRow {
    #[serde(serialize_with = "fixed::plain")]
    pub x: f64,
    pub split: String,
    #[serde(serialize_with = "fixed::dp2")]
    pub cur: f64,
    #[serde(serialize_with = "fixed::dp2")]
    pub cur_se: f64,
    #[serde(serialize_with = "fixed::dp2")]
    pub goal: f64,
    #[serde(serialize_with = "fixed::dp2")]
    pub goal_se: f64,
    #[serde(serialize_with = "fixed::dp2")]
    pub sub: f64,
    #[serde(serialize_with = "fixed::dp2")]
    pub sub_se: f64,
    #[serde(rename = "do", serialize_with = "fixed::dp2")]
    pub r#do: f64,
    #[serde(serialize_with = "fixed::dp2")]
    pub do_se: f64,
}

/// A line of `seeds_findings.csv`: one difference on one split, per seed, then its mean and the
/// standard error of that mean (sample standard deviation / √n).
#[derive(Serialize)]
pub(super) struct FindingRow {
    pub finding: &'static str,
    pub split: &'static str,
    #[serde(serialize_with = "fixed::signed_dp1_list")]
    pub per_seed: Vec<f64>,
    #[serde(serialize_with = "fixed::dp1")]
    pub mean: f64,
    #[serde(serialize_with = "fixed::dp1")]
    pub se: f64,
}

/// A line of `pi_seeds_findings.csv`: one finding on one split and one π̂ seed (its value per ψθ
/// seed, or its one value), or over `all` π̂ seeds (every value, in π̂ seed order; the mean of
/// the π̂ seeds' means and the standard error over them).
#[derive(Serialize)]
pub(super) struct PiFindingRow {
    pub finding: &'static str,
    pub split: &'static str,
    pub pi_seed: String,
    /// The values, one decimal each, space-separated (differences signed).
    pub values: String,
    #[serde(serialize_with = "fixed::dp1")]
    pub mean: f64,
    #[serde(serialize_with = "fixed::dp1")]
    pub se: f64,
}

/// A line of `figure3_cost_pi_seeds.csv`: one finding (`success` on validation, or learned RL −
/// random on test) at one cost and split, on one π̂ seed (its value per ψθ seed) or over `all`
/// π̂ seeds (every value, in π̂ seed order; the mean of the π̂ seeds' means and the standard
/// error over them).
#[derive(Serialize)]
pub(super) struct PiCostRow {
    pub finding: &'static str,
    #[serde(serialize_with = "fixed::plain")]
    pub cost: f64,
    pub split: &'static str,
    pub pi_seed: String,
    /// The values, one decimal each, space-separated (differences signed).
    pub values: String,
    #[serde(serialize_with = "fixed::dp1")]
    pub mean: f64,
    #[serde(serialize_with = "fixed::dp1")]
    pub se: f64,
}

/// Values one decimal each, space-separated; `signed`: with their sign (differences).
pub(super) fn values_text(xs: &[f64], signed: bool) -> String {
    let cell = |x: &f64| match signed {
        true => format!("{x:+.1}"),
        false => format!("{x:.1}"),
    };
    xs.iter().map(cell).collect::<Vec<_>>().join(" ")
}

/// A line of Figure 2b's CSV: the share of live episodes asking each request at step t.
#[derive(Serialize)]
pub(super) struct ShareRow {
    pub t: usize,
    #[serde(serialize_with = "fixed::dp4")]
    pub cur: f64,
    #[serde(serialize_with = "fixed::dp4")]
    pub goal: f64,
    #[serde(serialize_with = "fixed::dp4")]
    pub sub: f64,
    #[serde(rename = "do", serialize_with = "fixed::dp4")]
    pub r#do: f64,
    #[serde(serialize_with = "fixed::plain")]
    pub live_episodes: f64,
}
