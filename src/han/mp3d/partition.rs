//! The paper's house partition (appendix "Data": "From a total of 72 environments provided by the
//! Matterport3D dataset, we use 36 environments for pre-training, 18 as unseen environments for
//! training, 7 for validation UnseenEnv, and 11 for test UnseenEnv").
//!
//! The 72 are Matterport3D's benchmark train (61) and val (11) scenes; its 18 test scenes are not
//! used by the paper. The scene lists below are copied (ids only, file order) from the Matterport
//! repository, github.com/niessner/Matterport, `tasks/benchmark/scenes_{train,val,test}.txt`; the
//! same split is R2R's train / val_unseen / test scans.
//!
//! Rule (deterministic, documented guess: the paper does not list its houses):
//! * test UnseenEnv = the 11 Matterport val scenes (R2R val_unseen), sorted;
//! * the 61 Matterport train scenes sorted by id (byte order, as `str::cmp`): the first 36 are
//!   pre-training houses, the next 18 training-only houses (unseen in pre-training), the last 7
//!   validation UnseenEnv houses.

/// Matterport3D `tasks/benchmark/scenes_train.txt` (61 scenes, file order).
pub const MATTERPORT_TRAIN_SCENES: [&str; 61] = [
    "17DRP5sb8fy",
    "1LXtFkjw3qL",
    "1pXnuDYAj8r",
    "29hnd4uzFmX",
    "5LpN3gDmAk7",
    "5q7pvUzZiYa",
    "759xd9YjKW5",
    "7y3sRwLe3Va",
    "82sE5b5pLXE",
    "8WUmhLawc2A",
    "aayBHfsNo7d",
    "ac26ZMwG7aT",
    "B6ByNegPMKs",
    "b8cTxDM8gDG",
    "cV4RVeZvu5T",
    "D7N2EKCX4Sj",
    "e9zR4mvMWw7",
    "EDJbREhghzL",
    "GdvgFV5R1Z5",
    "gTV8FGcVJC9",
    "HxpKQynjfin",
    "i5noydFURQK",
    "JeFG25nYj2p",
    "JF19kD82Mey",
    "jh4fc5c5qoQ",
    "kEZ7cmS4wCh",
    "mJXqzFtmKg4",
    "p5wJjkQkbXX",
    "Pm6F8kyY3z2",
    "pRbA3pwrgk9",
    "PuKPg4mmafe",
    "PX4nDJXEHrG",
    "qoiz87JEwZ2",
    "rPc6DW4iMge",
    "s8pcmisQ38h",
    "S9hNv5qa7GM",
    "sKLMLpTHeUy",
    "SN83YJsR3w2",
    "sT4fr6TAbpF",
    "ULsKaCPVFJR",
    "uNb9QFRL6hY",
    "Uxmj2M2itWa",
    "V2XKFyX4ASd",
    "VFuaQ6m2Qom",
    "VVfe2KiqLaN",
    "Vvot9Ly1tCj",
    "vyrNrziPKCB",
    "VzqfbhrpDEA",
    "XcA2TqTSSAj",
    "2n8kARJN3HM",
    "D7G3Y4RVNrH",
    "dhjEzFoUFzH",
    "E9uDoFAP3SH",
    "gZ6f7yhEvPG",
    "JmbYfDe2QKZ",
    "r1Q1Z4BcV1o",
    "r47D5H71a5s",
    "ur6pFq6Qu1A",
    "VLzqgDo317F",
    "YmJkqBEsHnH",
    "ZMojNkEp431",
];

/// Matterport3D `tasks/benchmark/scenes_val.txt` (11 scenes, file order).
pub const MATTERPORT_VAL_SCENES: [&str; 11] = [
    "2azQ1b91cZZ",
    "8194nk5LbLH",
    "EU6Fwq7SyZv",
    "oLBMNvg9in8",
    "QUCTc6BB5sX",
    "TbHJrupSAjP",
    "X7HyMhZNoso",
    "pLe4wQe7qrG",
    "x8F5xyUWy9e",
    "Z6MFQCViBuw",
    "zsNo4HB9uLZ",
];

/// Matterport3D `tasks/benchmark/scenes_test.txt` (18 scenes, file order); not in the paper's 72.
pub const MATTERPORT_TEST_SCENES: [&str; 18] = [
    "2t7WUuJeko7",
    "5ZKStnWn8Zo",
    "ARNzJeq3xxb",
    "fzynW3qQPVF",
    "jtcxE69GiFV",
    "pa4otMbVnkk",
    "q9vSo1VnCiC",
    "rqfALeAoiTq",
    "UwV83HsGsw3",
    "wc2JMjhGNzB",
    "WYY7iVyf5p8",
    "YFuZgdQ5vWj",
    "yqstnuAEVhm",
    "YVUC4YcDtcY",
    "gxdoqLR6rwA",
    "gYvKGZ5eRqb",
    "RPmz2sHmrrY",
    "Vt2qJdWjCF2",
];

/// The paper's four house sets; every list is sorted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Partition {
    /// 36 houses for pre-training the execution policy.
    pub pretrain: Vec<&'static str>,
    /// 18 houses seen only when training the interaction policy.
    pub train_only: Vec<&'static str>,
    /// 7 validation UnseenEnv houses.
    pub val_env: Vec<&'static str>,
    /// 11 test UnseenEnv houses.
    pub test_env: Vec<&'static str>,
}

impl Partition {
    /// All 72 houses: pre-training, training-only, validation, test.
    pub fn all(&self) -> Vec<&'static str> {
        [
            &self.pretrain,
            &self.train_only,
            &self.val_env,
            &self.test_env,
        ]
        .into_iter()
        .flatten()
        .copied()
        .collect()
    }
}

/// The partition of the module docs: 36 / 18 / 7 from the sorted Matterport train scenes, 11 from
/// the Matterport val scenes.
pub fn paper_partition() -> Partition {
    let mut train = MATTERPORT_TRAIN_SCENES.to_vec();
    train.sort_unstable();
    let mut test_env = MATTERPORT_VAL_SCENES.to_vec();
    test_env.sort_unstable();
    Partition {
        pretrain: train[..36].to_vec(),
        train_only: train[36..54].to_vec(),
        val_env: train[54..].to_vec(),
        test_env,
    }
}
