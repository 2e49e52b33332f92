//! Which shard a process runs, and where it comes from: `--shard I/N`, a Slurm array task, a
//! Kubernetes Indexed Job, or (none of them) the whole campaign. A pure function of the flags
//! and an environment map, so every rule is tested without a scheduler.

use super::exec::Shard;
use std::collections::BTreeMap;
use std::fmt;

/// The Slurm array task id of a process.
pub const SLURM_ARRAY_TASK_ID: &str = "SLURM_ARRAY_TASK_ID";
/// Number of tasks in the Slurm array.
pub const SLURM_ARRAY_TASK_COUNT: &str = "SLURM_ARRAY_TASK_COUNT";
/// Lowest task id of the Slurm array.
pub const SLURM_ARRAY_TASK_MIN: &str = "SLURM_ARRAY_TASK_MIN";
/// Highest task id of the Slurm array.
pub const SLURM_ARRAY_TASK_MAX: &str = "SLURM_ARRAY_TASK_MAX";
/// Step between the Slurm array's task ids.
pub const SLURM_ARRAY_TASK_STEP: &str = "SLURM_ARRAY_TASK_STEP";
/// The completion index of a Kubernetes Indexed Job's pod.
pub const JOB_COMPLETION_INDEX: &str = "JOB_COMPLETION_INDEX";

/// Every variable [`resolve`] reads (what to copy out of the process environment).
pub const VARIABLES: [&str; 6] = [
    SLURM_ARRAY_TASK_ID,
    SLURM_ARRAY_TASK_COUNT,
    SLURM_ARRAY_TASK_MIN,
    SLURM_ARRAY_TASK_MAX,
    SLURM_ARRAY_TASK_STEP,
    JOB_COMPLETION_INDEX,
];

/// Where a shard came from (its `Display` is what `flatbed campaign` prints).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ShardSource {
    /// `--shard I/N`.
    Flag,
    /// A Slurm array task; the count from the array's own variables.
    SlurmArray {
        /// `SLURM_ARRAY_TASK_ID`.
        task_id: usize,
        /// `SLURM_ARRAY_TASK_MIN` (0 when unset).
        min: usize,
        /// The variable(s) the count came from.
        count_from: &'static str,
    },
    /// A Slurm array task with the count from `--shard-count`: the task id is the shard index.
    SlurmTask {
        /// `SLURM_ARRAY_TASK_ID`.
        task_id: usize,
    },
    /// A Kubernetes Indexed Job's pod with the count from `--shard-count`.
    Kubernetes {
        /// `JOB_COMPLETION_INDEX`.
        index: usize,
    },
    /// No flag and no scheduler variable: the whole campaign.
    Whole,
}

impl fmt::Display for ShardSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Flag => write!(f, "--shard"),
            Self::SlurmArray {
                task_id,
                min,
                count_from,
            } => write!(
                f,
                "Slurm array ({SLURM_ARRAY_TASK_ID}={task_id}, {SLURM_ARRAY_TASK_MIN}={min}, \
                 count from {count_from})"
            ),
            Self::SlurmTask { task_id } => write!(
                f,
                "Slurm array ({SLURM_ARRAY_TASK_ID}={task_id}, count from --shard-count)"
            ),
            Self::Kubernetes { index } => write!(
                f,
                "Kubernetes Indexed Job ({JOB_COMPLETION_INDEX}={index}, count from \
                 --shard-count)"
            ),
            Self::Whole => write!(
                f,
                "no --shard, {SLURM_ARRAY_TASK_ID} or {JOB_COMPLETION_INDEX}: the whole campaign"
            ),
        }
    }
}

/// Why no shard could be determined. Each names the variable or flag and the value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// A variable that is not a whole number ≥ 0.
    #[error("{var}=`{value}` is not a whole number ≥ 0")]
    NotANumber {
        /// The variable.
        var: &'static str,
        /// Its value.
        value: String,
    },
    /// A shard count of 0.
    #[error("{from} gives a shard count of 0; it must be at least 1")]
    ZeroCount {
        /// Where the count came from (`SLURM_ARRAY_TASK_COUNT=0`, `--shard-count 0`).
        from: String,
    },
    /// An index at or beyond the count.
    #[error(
        "shard index {index} ({index_from}) is not below the shard count {count} ({count_from})"
    )]
    IndexOutOfRange {
        /// The index.
        index: usize,
        /// Where it came from.
        index_from: String,
        /// The count.
        count: usize,
        /// Where it came from.
        count_from: String,
    },
    /// An index variable without any count.
    #[error("{var}={value} is set but no shard count is: {hint}")]
    MissingCount {
        /// The index variable.
        var: &'static str,
        /// Its value.
        value: usize,
        /// What gives the count.
        hint: &'static str,
    },
    /// A Slurm array that is not one range with step 1.
    #[error(
        "the Slurm array is not one contiguous range (SLURM_ARRAY_TASK_MIN={min}, \
         SLURM_ARRAY_TASK_MAX={max}, {detail}): its task ids cannot define shards; pass \
         --shard-count N to use the task id as the shard index of N"
    )]
    NonContiguous {
        /// `SLURM_ARRAY_TASK_MIN`.
        min: usize,
        /// `SLURM_ARRAY_TASK_MAX`.
        max: usize,
        /// The count or step that disagrees (`SLURM_ARRAY_TASK_COUNT=2`).
        detail: String,
    },
    /// `SLURM_ARRAY_TASK_ID` below `SLURM_ARRAY_TASK_MIN`.
    #[error("SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}")]
    BelowMin {
        /// `SLURM_ARRAY_TASK_ID`.
        id: usize,
        /// `SLURM_ARRAY_TASK_MIN`.
        min: usize,
    },
    /// Both schedulers' variables are set.
    #[error(
        "both SLURM_ARRAY_TASK_ID={slurm} and JOB_COMPLETION_INDEX={kubernetes} are set: pass \
         --shard I/N"
    )]
    Ambiguous {
        /// `SLURM_ARRAY_TASK_ID`.
        slurm: usize,
        /// `JOB_COMPLETION_INDEX`.
        kubernetes: usize,
    },
    /// `--shard-count` without an index from the environment.
    #[error(
        "--shard-count {0} needs SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX in the environment \
         (or use --shard I/N)"
    )]
    CountWithoutIndex(usize),
    /// `--shard` and `--shard-count` together.
    #[error("--shard {0}/{1} and --shard-count {2} exclude each other")]
    FlagAndCount(usize, usize, usize),
}

fn number(env: &BTreeMap<String, String>, var: &'static str) -> Result<Option<usize>, ShardError> {
    env.get(var)
        .map(|v| {
            v.trim().parse().map_err(|_| ShardError::NotANumber {
                var,
                value: v.clone(),
            })
        })
        .transpose()
}

fn checked(
    index: usize,
    index_from: String,
    count: usize,
    count_from: String,
) -> Result<Shard, ShardError> {
    if count == 0 {
        return Err(ShardError::ZeroCount { from: count_from });
    }
    if index >= count {
        return Err(ShardError::IndexOutOfRange {
            index,
            index_from,
            count,
            count_from,
        });
    }
    Ok(Shard { index, count })
}

/// The shard of a process from `--shard` (`flag`), `--shard-count` (`count`) and its
/// environment (`env`: variable → value; only the `SLURM_ARRAY_TASK_*` variables and
/// `JOB_COMPLETION_INDEX` are read), and where it came from.
///
/// Precedence: `--shard I/N` wins; else `SLURM_ARRAY_TASK_ID`; else `JOB_COMPLETION_INDEX` (both
/// set is an error); else shard 0/1. Slurm's count is `SLURM_ARRAY_TASK_COUNT`, or without it
/// `SLURM_ARRAY_TASK_MAX − SLURM_ARRAY_TASK_MIN + 1`; the index is
/// `SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN` (MIN taken as 0 when unset), so `--array=0-9`
/// and `--array=1-10` both give shards 0..9 of 10. An array that is not one contiguous range
/// with step 1 (`--array=3,7`, `--array=0-9:2`) cannot define shards and is refused, unless
/// `--shard-count N` pins the count: then the task id *is* the shard index, which is how the
/// generated sbatch script runs, so `sbatch --array=3,7 campaign.sbatch` reruns exactly shards 3
/// and 7. A Kubernetes Indexed Job has no count in its pods' environment: `--shard-count N` (the
/// Job's `completions`) is required with `JOB_COMPLETION_INDEX`.
pub fn resolve(
    flag: Option<Shard>,
    count: Option<usize>,
    env: &BTreeMap<String, String>,
) -> Result<(Shard, ShardSource), ShardError> {
    if let Some(s) = flag {
        return match count {
            Some(n) => Err(ShardError::FlagAndCount(s.index, s.count, n)),
            None => Ok((s, ShardSource::Flag)),
        };
    }
    let slurm = number(env, SLURM_ARRAY_TASK_ID)?;
    let kubernetes = number(env, JOB_COMPLETION_INDEX)?;
    let count_flag = |n: usize| format!("--shard-count {n}");
    match (slurm, kubernetes) {
        (Some(s), Some(k)) => Err(ShardError::Ambiguous {
            slurm: s,
            kubernetes: k,
        }),
        (Some(id), None) => {
            let from_id = format!("{SLURM_ARRAY_TASK_ID}={id}");
            if let Some(n) = count {
                let s = checked(id, from_id, n, count_flag(n))?;
                return Ok((s, ShardSource::SlurmTask { task_id: id }));
            }
            let n_var = number(env, SLURM_ARRAY_TASK_COUNT)?;
            let min_var = number(env, SLURM_ARRAY_TASK_MIN)?;
            let max_var = number(env, SLURM_ARRAY_TASK_MAX)?;
            let step = number(env, SLURM_ARRAY_TASK_STEP)?;
            let min = min_var.unwrap_or(0);
            let span = max_var.map(|max| (max + 1).saturating_sub(min));
            if let (Some(max), Some(step)) = (max_var, step)
                && step != 1
                && max > min
            {
                return Err(ShardError::NonContiguous {
                    min,
                    max,
                    detail: format!("{SLURM_ARRAY_TASK_STEP}={step}"),
                });
            }
            let (n, count_from, count_desc) = match (n_var, span, max_var) {
                (Some(n), Some(span), Some(max)) if n != span => {
                    return Err(ShardError::NonContiguous {
                        min,
                        max,
                        detail: format!("{SLURM_ARRAY_TASK_COUNT}={n}"),
                    });
                }
                (Some(n), _, _) => (
                    n,
                    SLURM_ARRAY_TASK_COUNT,
                    format!("{SLURM_ARRAY_TASK_COUNT}={n}"),
                ),
                (None, Some(span), Some(max)) => (
                    span,
                    "SLURM_ARRAY_TASK_MAX − SLURM_ARRAY_TASK_MIN + 1",
                    format!("{SLURM_ARRAY_TASK_MAX}={max} − {SLURM_ARRAY_TASK_MIN}={min} + 1"),
                ),
                (None, _, _) => {
                    return Err(ShardError::MissingCount {
                        var: SLURM_ARRAY_TASK_ID,
                        value: id,
                        hint: "expected SLURM_ARRAY_TASK_COUNT or SLURM_ARRAY_TASK_MIN/MAX \
                               (or pass --shard-count N)",
                    });
                }
            };
            if id < min {
                return Err(ShardError::BelowMin { id, min });
            }
            let index_desc = format!("{from_id} − {SLURM_ARRAY_TASK_MIN}={min}");
            let s = checked(id - min, index_desc, n, count_desc)?;
            Ok((
                s,
                ShardSource::SlurmArray {
                    task_id: id,
                    min,
                    count_from,
                },
            ))
        }
        (None, Some(index)) => {
            let Some(n) = count else {
                return Err(ShardError::MissingCount {
                    var: JOB_COMPLETION_INDEX,
                    value: index,
                    hint: "pass --shard-count N (the Job's `completions`)",
                });
            };
            let s = checked(
                index,
                format!("{JOB_COMPLETION_INDEX}={index}"),
                n,
                count_flag(n),
            )?;
            Ok((s, ShardSource::Kubernetes { index }))
        }
        (None, None) => match count {
            Some(n) => Err(ShardError::CountWithoutIndex(n)),
            None => Ok((Shard::default(), ShardSource::Whole)),
        },
    }
}

/// The variables of [`VARIABLES`] that are set in this process's environment.
pub fn process_env() -> BTreeMap<String, String> {
    VARIABLES
        .iter()
        .filter_map(|v| std::env::var(v).ok().map(|x| ((*v).to_string(), x)))
        .collect()
}

impl Shard {
    /// The shard's name in a shared campaign directory: index and count zero-padded to the
    /// count's digits (at least 3), e.g. `003-of-010`, so names sort by index.
    pub fn tag(self) -> String {
        let w = self.count.to_string().len().max(3);
        format!("{:0w$}-of-{:0w$}", self.index, self.count)
    }

    /// Parses a [`Shard::tag`] (`None` if `s` is not one, or not a valid shard).
    pub fn from_tag(s: &str) -> Option<Self> {
        let (i, n) = s.split_once("-of-")?;
        let all_digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
        if !all_digits(i) || !all_digits(n) {
            return None;
        }
        let (index, count) = (i.parse().ok()?, n.parse().ok()?);
        let s = Self { index, count };
        (count > 0 && index < count && s.tag() == format!("{i}-of-{n}")).then_some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| ((*k).to_string(), (*v).to_string()))
            .collect()
    }

    fn shard(index: usize, count: usize) -> Shard {
        Shard { index, count }
    }

    fn err(flag: Option<Shard>, count: Option<usize>, pairs: &[(&str, &str)]) -> String {
        match resolve(flag, count, &env(pairs)) {
            Ok(s) => panic!("expected an error, got {s:?}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn an_explicit_shard_wins_over_the_environment() {
        let e = env(&[(SLURM_ARRAY_TASK_ID, "3"), (SLURM_ARRAY_TASK_COUNT, "10")]);
        assert_eq!(
            resolve(Some(shard(1, 4)), None, &e),
            Ok((shard(1, 4), ShardSource::Flag))
        );
        assert!(err(Some(shard(1, 4)), Some(4), &[]).contains("--shard-count 4"));
    }

    #[test]
    fn no_flag_and_no_scheduler_runs_the_whole_campaign() {
        let (s, src) = resolve(None, None, &env(&[])).expect("whole");
        assert_eq!((s, &src), (shard(0, 1), &ShardSource::Whole));
        assert!(src.to_string().contains("the whole campaign"));
        assert!(err(None, Some(5), &[]).contains("--shard-count 5 needs"));
    }

    #[test]
    fn slurm_index_is_task_id_minus_min_and_count_is_the_array_size() {
        let full = [
            (SLURM_ARRAY_TASK_ID, "3"),
            (SLURM_ARRAY_TASK_COUNT, "10"),
            (SLURM_ARRAY_TASK_MIN, "0"),
            (SLURM_ARRAY_TASK_MAX, "9"),
            (SLURM_ARRAY_TASK_STEP, "1"),
        ];
        let (s, src) = resolve(None, None, &env(&full)).expect("slurm");
        assert_eq!(s, shard(3, 10));
        assert!(src.to_string().contains("SLURM_ARRAY_TASK_ID=3"), "{src}");
        // Count only.
        let (s, _) = resolve(
            None,
            None,
            &env(&[(SLURM_ARRAY_TASK_ID, "3"), (SLURM_ARRAY_TASK_COUNT, "10")]),
        )
        .expect("count only");
        assert_eq!(s, shard(3, 10));
        // MIN/MAX without the count, starting at 1: --array=1-10.
        let (s, src) = resolve(
            None,
            None,
            &env(&[
                (SLURM_ARRAY_TASK_ID, "4"),
                (SLURM_ARRAY_TASK_MIN, "1"),
                (SLURM_ARRAY_TASK_MAX, "10"),
            ]),
        )
        .expect("min/max");
        assert_eq!(s, shard(3, 10));
        assert!(
            src.to_string().contains("MAX − SLURM_ARRAY_TASK_MIN + 1"),
            "{src}"
        );
    }

    #[test]
    fn shard_count_makes_the_slurm_task_id_the_index() {
        // A rerun of failed tasks 3 and 7 of a 10-shard campaign: `sbatch --array=3,7`.
        let e = env(&[
            (SLURM_ARRAY_TASK_ID, "7"),
            (SLURM_ARRAY_TASK_COUNT, "2"),
            (SLURM_ARRAY_TASK_MIN, "3"),
            (SLURM_ARRAY_TASK_MAX, "7"),
        ]);
        assert_eq!(
            resolve(None, Some(10), &e),
            Ok((shard(7, 10), ShardSource::SlurmTask { task_id: 7 }))
        );
        // Without --shard-count the same array is refused rather than mis-sharded.
        let m = err(
            None,
            None,
            &e.iter()
                .map(|(k, v)| (k.as_str(), v.as_str()))
                .collect::<Vec<_>>(),
        );
        assert!(
            m.contains("SLURM_ARRAY_TASK_COUNT=2") && m.contains("--shard-count"),
            "{m}"
        );
        let m = err(
            None,
            Some(10),
            &[(SLURM_ARRAY_TASK_ID, "12"), (SLURM_ARRAY_TASK_COUNT, "13")],
        );
        assert!(m.contains("12") && m.contains("--shard-count 10"), "{m}");
    }

    #[test]
    fn a_stepped_slurm_array_is_refused() {
        let m = err(
            None,
            None,
            &[
                (SLURM_ARRAY_TASK_ID, "4"),
                (SLURM_ARRAY_TASK_MIN, "0"),
                (SLURM_ARRAY_TASK_MAX, "8"),
                (SLURM_ARRAY_TASK_STEP, "2"),
            ],
        );
        assert!(m.contains("SLURM_ARRAY_TASK_STEP=2"), "{m}");
    }

    #[test]
    fn bad_slurm_values_name_the_variable_and_the_value() {
        let m = err(
            None,
            None,
            &[(SLURM_ARRAY_TASK_ID, "x3"), (SLURM_ARRAY_TASK_COUNT, "4")],
        );
        assert!(m.contains("SLURM_ARRAY_TASK_ID=`x3`"), "{m}");
        let m = err(
            None,
            None,
            &[(SLURM_ARRAY_TASK_ID, "1"), (SLURM_ARRAY_TASK_COUNT, "-4")],
        );
        assert!(m.contains("SLURM_ARRAY_TASK_COUNT=`-4`"), "{m}");
        let m = err(
            None,
            None,
            &[(SLURM_ARRAY_TASK_ID, "4"), (SLURM_ARRAY_TASK_COUNT, "4")],
        );
        assert!(
            m.contains("index 4") && m.contains("SLURM_ARRAY_TASK_COUNT=4"),
            "{m}"
        );
        let m = err(
            None,
            None,
            &[(SLURM_ARRAY_TASK_ID, "0"), (SLURM_ARRAY_TASK_COUNT, "0")],
        );
        assert!(
            m.contains("SLURM_ARRAY_TASK_COUNT=0") && m.contains("count of 0"),
            "{m}"
        );
        let m = err(None, None, &[(SLURM_ARRAY_TASK_ID, "2")]);
        assert!(
            m.contains("SLURM_ARRAY_TASK_ID=2") && m.contains("no shard count"),
            "{m}"
        );
        let m = err(
            None,
            None,
            &[
                (SLURM_ARRAY_TASK_ID, "1"),
                (SLURM_ARRAY_TASK_MIN, "2"),
                (SLURM_ARRAY_TASK_MAX, "4"),
            ],
        );
        assert!(m.contains("SLURM_ARRAY_TASK_MIN=2"), "{m}");
    }

    #[test]
    fn kubernetes_needs_the_count_on_the_command_line() {
        let e = env(&[(JOB_COMPLETION_INDEX, "2")]);
        let (s, src) = resolve(None, Some(5), &e).expect("k8s");
        assert_eq!(
            (s, &src),
            (shard(2, 5), &ShardSource::Kubernetes { index: 2 })
        );
        assert!(src.to_string().contains("JOB_COMPLETION_INDEX=2"), "{src}");
        let m = err(None, None, &[(JOB_COMPLETION_INDEX, "2")]);
        assert!(
            m.contains("JOB_COMPLETION_INDEX=2") && m.contains("--shard-count"),
            "{m}"
        );
        let m = err(None, Some(2), &[(JOB_COMPLETION_INDEX, "2")]);
        assert!(
            m.contains("JOB_COMPLETION_INDEX=2") && m.contains("--shard-count 2"),
            "{m}"
        );
        let m = err(None, Some(0), &[(JOB_COMPLETION_INDEX, "0")]);
        assert!(m.contains("--shard-count 0"), "{m}");
        let m = err(None, Some(3), &[(JOB_COMPLETION_INDEX, "two")]);
        assert!(m.contains("JOB_COMPLETION_INDEX=`two`"), "{m}");
        let m = err(
            None,
            Some(3),
            &[(JOB_COMPLETION_INDEX, "1"), (SLURM_ARRAY_TASK_ID, "1")],
        );
        assert!(m.contains("both"), "{m}");
    }

    #[test]
    fn shard_tags_sort_by_index_and_parse_back() {
        assert_eq!(shard(3, 10).tag(), "003-of-010");
        assert_eq!(shard(999, 1000).tag(), "0999-of-1000");
        for s in [
            shard(0, 1),
            shard(3, 10),
            shard(999, 1000),
            shard(12, 12345),
        ] {
            assert_eq!(Shard::from_tag(&s.tag()), Some(s));
        }
        for bad in [
            "3-of-10",
            "010-of-010",
            "003-of-000",
            "003of010",
            "+03-of-010",
            "x",
        ] {
            assert_eq!(Shard::from_tag(bad), None, "{bad}");
        }
        let mut tags: Vec<String> = (0..12).rev().map(|i| shard(i, 12).tag()).collect();
        tags.sort();
        assert_eq!(tags[2], "002-of-012");
    }
}
