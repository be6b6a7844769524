//! Logged results of a run: signals sampled on the output grid, held in memory for Rust callers and sinks.

use std::ops::Range;

/// Signals logged during a run, one row per output-grid time. Storage is reserved before the run starts, so
/// logging never allocates in the step loop.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    pub(crate) names: Vec<String>,
    pub(crate) groups: Vec<(String, Option<usize>, Range<usize>)>,
    pub(crate) time: Vec<f64>,
    pub(crate) data: Vec<f64>,
}

impl Recording {
    /// Column names (`block.port[i]`), excluding time.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Logged times.
    pub fn times(&self) -> &[f64] {
        &self.time
    }

    /// Number of rows logged.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Row `i`, all columns.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.names.len();
        &self.data[i * w..(i + 1) * w]
    }

    /// A column by name, as a new vector.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.names.iter().position(|n| n == name)?;
        let w = self.names.len();
        Some((0..self.time.len()).map(|i| self.data[i * w + c]).collect())
    }

    /// The value of a column at the last logged row.
    pub fn last(&self, name: &str) -> Option<f64> {
        let c = self.names.iter().position(|n| n == name)?;
        let n = self.time.len();
        (n > 0).then(|| self.data[(n - 1) * self.names.len() + c])
    }

    /// The log of one sink block, or of the diagram-level `log` list (`block == None`).
    pub fn group(&self, block: Option<usize>) -> Option<BlockLog<'_>> {
        let (label, _, cols) = self.groups.iter().find(|g| g.1 == block)?;
        Some(BlockLog {
            label,
            time: &self.time,
            names: &self.names[cols.clone()],
            cols: cols.clone(),
            rec: self,
        })
    }

    /// All groups: `(label, block index or None)`.
    pub fn groups(&self) -> impl Iterator<Item = (&str, Option<usize>)> {
        self.groups.iter().map(|(l, b, _)| (l.as_str(), *b))
    }
}

/// The logged columns of one sink block.
#[derive(Clone, Debug)]
pub struct BlockLog<'a> {
    /// The block's name (or `log` for the diagram-level list).
    pub label: &'a str,
    /// Logged times.
    pub time: &'a [f64],
    /// This group's column names.
    pub names: &'a [String],
    cols: Range<usize>,
    rec: &'a Recording,
}

impl BlockLog<'_> {
    /// Value of column `c` (of this group) at row `i`.
    pub fn value(&self, i: usize, c: usize) -> f64 {
        self.rec.data[i * self.rec.names.len() + self.cols.start + c]
    }

    /// Row `i` of this group.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.rec.names.len();
        &self.rec.data[i * w + self.cols.start..i * w + self.cols.end]
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}
