//! A planned sweep for running in shards: the manifest (every case, written to read back exactly), a shard
//! `I/K` and its cases, shard file names, and merging the shards' rows into the single-machine summary.
//! Text in, text out: the command line reads and writes the files.

use std::ops::Range;
use std::path::PathBuf;

use crate::{Axis, Metric, Mode, SweepError, cases, header};

/// A planned sweep as stored in `manifest.txt`: one item per line, values written to read back exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct Manifest {
    /// The diagram, as an absolute path.
    pub diagram: PathBuf,
    /// `--set` overrides applied to every case.
    pub sets: Vec<String>,
    /// Metric specifications.
    pub metrics: Vec<String>,
    /// The sweep seed.
    pub seed: u64,
    /// The swept parameters' names.
    pub axes: Vec<String>,
    /// Every case's values, one per axis.
    pub cases: Vec<Vec<f64>>,
}

impl Manifest {
    /// Plans a sweep: parses the axes (`block.param=...`) and metrics, and lists every case of the grid or
    /// of `random` seeded cases.
    pub fn plan(
        diagram: PathBuf,
        sets: &[String],
        metrics: &[String],
        params: &[String],
        random: Option<usize>,
        seed: u64,
    ) -> Result<Manifest, SweepError> {
        if params.is_empty() {
            return Err(SweepError(
                "a sweep needs at least one --param (or `params` in a sweep file)".into(),
            ));
        }
        let axes: Vec<Axis> = params
            .iter()
            .map(|p| Axis::parse(p))
            .collect::<Result<_, _>>()?;
        for (i, a) in axes.iter().enumerate() {
            if axes[..i].iter().any(|b| b.name == a.name) {
                return Err(SweepError(format!(
                    "`{}` is swept twice; give all its values in one --param",
                    a.name
                )));
            }
        }
        // The summary's columns: `case`, the parameters, the metrics, `status`, `message`.
        let mut columns: Vec<String> = vec!["case".into(), "status".into(), "message".into()];
        columns.extend(axes.iter().map(|a| a.name.clone()));
        for m in metrics {
            let name = Metric::parse(m)?.name;
            if columns.contains(&name) {
                return Err(SweepError(format!(
                    "metric `{name}` is named like another column of the summary (case, the \
                     parameters, the other metrics, status, message)"
                )));
            }
            columns.push(name);
        }
        let mode = match random {
            Some(0) => return Err(SweepError("--random N: N must be at least 1".into())),
            Some(n) => Mode::Random { n, seed },
            None => Mode::Grid,
        };
        Ok(Manifest {
            diagram,
            sets: sets.to_vec(),
            metrics: metrics.to_vec(),
            seed,
            axes: axes.iter().map(|a| a.name.clone()).collect(),
            cases: cases(&axes, mode)?,
        })
    }

    /// The manifest's text.
    pub fn to_text(&self) -> String {
        let mut s = String::from("glide-sweep 1\n");
        s += &format!("diagram {}\nseed {}\n", self.diagram.display(), self.seed);
        for x in &self.sets {
            s += &format!("set {x}\n");
        }
        for x in &self.metrics {
            s += &format!("metric {x}\n");
        }
        for x in &self.axes {
            s += &format!("param {x}\n");
        }
        for c in &self.cases {
            let vals: Vec<String> = c.iter().map(|v| format!("{v:?}")).collect();
            s += &format!("case {}\n", vals.join(" "));
        }
        s
    }

    /// Reads a manifest's text; `name` (the file) starts every error, with the line.
    pub fn parse(text: &str, name: &str) -> Result<Manifest, SweepError> {
        let mut m = Manifest {
            diagram: PathBuf::new(),
            sets: vec![],
            metrics: vec![],
            seed: 0,
            axes: vec![],
            cases: vec![],
        };
        for (i, line) in text.lines().enumerate() {
            let bad = || SweepError(format!("{name}:{}: cannot read `{line}`", i + 1));
            let (k, v) = line.split_once(' ').ok_or_else(bad)?;
            match k {
                "glide-sweep" if v == "1" => {}
                "diagram" => m.diagram = PathBuf::from(v),
                "seed" => m.seed = v.parse().map_err(|_| bad())?,
                "set" => m.sets.push(v.to_string()),
                "metric" => m.metrics.push(v.to_string()),
                "param" => m.axes.push(v.to_string()),
                "case" => m.cases.push(
                    v.split(' ')
                        .map(|x| x.parse::<f64>().map_err(|_| bad()))
                        .collect::<Result<_, _>>()?,
                ),
                _ => return Err(bad()),
            }
        }
        if let Some(i) = m.cases.iter().position(|c| c.len() != m.axes.len()) {
            return Err(SweepError(format!(
                "{name}: case {i} has {} values for {} parameters",
                m.cases[i].len(),
                m.axes.len()
            )));
        }
        Ok(m)
    }
}

/// Shard `index` of `count`: a contiguous share of the manifest's cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// `I`, from 0.
    pub index: usize,
    /// `K`, at least 1.
    pub count: usize,
}

impl Shard {
    /// Parses `I/K`, or `K` with `I` from the array index a scheduler gives (`SLURM_ARRAY_TASK_ID`,
    /// `JOB_COMPLETION_INDEX`), passed as `task_index`.
    pub fn parse(spec: &str, task_index: Option<&str>) -> Result<Shard, SweepError> {
        let (i, k) = match spec.split_once('/') {
            Some((i, k)) => (i.parse::<usize>().ok(), k.parse::<usize>().ok()),
            None => (task_index.and_then(|v| v.parse().ok()), spec.parse().ok()),
        };
        let (Some(index), Some(count)) = (i, k) else {
            return Err(SweepError(format!(
                "--shard {spec}: expected I/K, or K with SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX set"
            )));
        };
        if count == 0 || index >= count {
            return Err(SweepError(format!(
                "--shard {index}/{count}: need 0 <= I < K"
            )));
        }
        Ok(Shard { index, count })
    }

    /// The cases of this shard among `n`: `I n / K .. (I + 1) n / K`, in 128-bit arithmetic (no wrap).
    pub fn range(self, n: usize) -> Range<usize> {
        let at = |i: usize| (i as u128 * n as u128 / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }

    /// The shard's file name, `shard-I-of-K.csv`.
    pub fn file_name(self) -> String {
        format!("shard-{}-of-{}.csv", self.index, self.count)
    }

    /// The shard a file name names, if it is one (`shard-I-of-K.csv`).
    pub fn of_file_name(name: &str) -> Option<Shard> {
        let rest = name.strip_prefix("shard-")?.strip_suffix(".csv")?;
        let (i, k) = rest.split_once("-of-")?;
        Some(Shard {
            index: i.parse().ok()?,
            count: k.parse().ok()?,
        })
    }
}

/// The summary of a sharded sweep: the header, then every shard's rows in shard order. `shards` holds each
/// shard with its file's text; they must be shards of one `K`, each once, none missing.
pub fn merge(m: &Manifest, shards: &mut [(Shard, String)]) -> Result<String, SweepError> {
    let Some(&(first, _)) = shards.first() else {
        return Err(SweepError("no shard files".into()));
    };
    let k = first.count;
    if shards.iter().any(|(s, _)| s.count != k) {
        let mut ks: Vec<usize> = shards.iter().map(|(s, _)| s.count).collect();
        ks.sort_unstable();
        ks.dedup();
        return Err(SweepError(format!(
            "shards of different K ({ks:?}); keep one sharding per directory"
        )));
    }
    shards.sort_by_key(|(s, _)| s.index);
    let missing: Vec<usize> = (0..k)
        .filter(|i| !shards.iter().any(|(s, _)| s.index == *i))
        .collect();
    if !missing.is_empty() {
        return Err(SweepError(format!("shards {missing:?} of {k} are missing")));
    }
    let metrics: Vec<Metric> = m
        .metrics
        .iter()
        .map(|x| Metric::parse(x))
        .collect::<Result<_, _>>()?;
    // Each shard holds exactly its cases of the manifest, in order: a shard of another sweep, or one cut
    // short, is refused.
    let n = m.cases.len();
    for (sh, rows) in shards.iter() {
        let want = sh.range(n);
        let got: Vec<&str> = rows
            .lines()
            .map(|l| l.split(',').next().unwrap_or(""))
            .collect();
        let expected: Vec<String> = want.clone().map(|c| c.to_string()).collect();
        if got != expected {
            return Err(SweepError(format!(
                "{} holds {} rows, not the cases {}..{} of this manifest's {n}",
                sh.file_name(),
                got.len(),
                want.start,
                want.end
            )));
        }
    }
    let mut out = header(m.axes.iter().map(String::as_str), &metrics) + "\n";
    for (_, rows) in shards.iter() {
        out += rows;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_manifest_reads_back_exactly_and_shards_cover_every_case_once() {
        let m = Manifest::plan(
            PathBuf::from("/d/x.ron"),
            &["a.k=1".into()],
            &["y=final(b.y)".into()],
            &["g.k=0.1:0.3:0.1".into(), "h.k=1,2".into()],
            None,
            3,
        )
        .unwrap();
        assert_eq!(m.cases.len(), 6);
        assert_eq!(Manifest::parse(&m.to_text(), "manifest.txt").unwrap(), m);
        // K shards partition 0..n in order, for every n and K (K > n included: empty shards).
        for n in [0, 1, 5, 6, 7, 100] {
            for k in 1..9 {
                let mut next = 0;
                for i in 0..k {
                    let r = Shard { index: i, count: k }.range(n);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, n);
            }
        }
        // No wrap at the largest sizes.
        let r = Shard { index: 1, count: 2 }.range(usize::MAX);
        assert_eq!(r, usize::MAX / 2..usize::MAX);
        assert_eq!(
            Shard::parse("2/4", None).unwrap(),
            Shard { index: 2, count: 4 }
        );
        assert_eq!(
            Shard::parse("4", Some("3")).unwrap(),
            Shard { index: 3, count: 4 }
        );
        assert!(Shard::parse("4/4", None).is_err() && Shard::parse("4", None).is_err());
        let s = Shard { index: 2, count: 5 };
        assert_eq!(Shard::of_file_name(&s.file_name()), Some(s));
        assert_eq!(Shard::of_file_name("shard-2-of-5.partial.csv"), None);
    }

    #[test]
    fn plans_and_manifests_that_cannot_be_right_are_refused() {
        let plan = |metrics: &[&str], params: &[&str], random| {
            let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
            Manifest::plan(PathBuf::from("/d"), &[], &s(metrics), &s(params), random, 0)
        };
        let e = plan(&[], &["a.k=1,2", "a.k=3"], None).unwrap_err().0;
        assert!(e.contains("`a.k` is swept twice"), "{e}");
        for name in ["status", "case", "message", "a.k", "y"] {
            let e = plan(
                &["y=final(b.y)", &format!("{name}=max(b.y)")],
                &["a.k=1"],
                None,
            );
            assert!(e.is_err(), "{name}");
        }
        assert!(plan(&[], &["a.k=1"], Some(crate::MAX_CASES + 1)).is_err());
        assert_eq!(plan(&[], &["a.k=1,2"], Some(3)).unwrap().cases.len(), 3);
        let text = "glide-sweep 1\ndiagram /d\nseed 0\nparam a.k\nparam b.k\ncase 1 2\ncase 3\n";
        let e = Manifest::parse(text, "m.txt").unwrap_err().0;
        assert!(e.contains("case 1 has 1 values for 2 parameters"), "{e}");
    }

    #[test]
    fn a_shard_that_is_not_this_manifests_is_refused_at_merge() {
        let m = Manifest::plan(
            PathBuf::from("/d"),
            &[],
            &[],
            &["a.k=1,2,3,4,5".into()],
            None,
            0,
        )
        .unwrap();
        let rows =
            |r: std::ops::Range<usize>| r.map(|c| format!("{c},1,ok,\n")).collect::<String>();
        let sh = |i| Shard { index: i, count: 2 };
        let mut good = vec![(sh(1), rows(2..5)), (sh(0), rows(0..2))];
        let out = merge(&m, &mut good).unwrap();
        assert_eq!(out.lines().count(), 1 + 5);
        // A shard cut short, and a shard from a sweep of other cases.
        let mut short = vec![(sh(0), rows(0..2)), (sh(1), rows(2..4))];
        assert!(
            merge(&m, &mut short)
                .unwrap_err()
                .0
                .contains("shard-1-of-2.csv holds 2 rows")
        );
        let mut other = vec![(sh(0), rows(0..3)), (sh(1), rows(3..5))];
        assert!(merge(&m, &mut other).is_err());
    }
}
