//! Logged results of a run: signals sampled on the output grid, held in memory for Rust callers and sinks.

use std::ops::Range;

/// Signals logged during a run, one row per output-grid time. Storage is reserved before the run starts, so
/// logging never allocates in the step loop.
///
/// Sinks that declare a coarser log interval ([`crate::Interface::logging_every`]) keep their columns in
/// tables of their own, with their own times: [`Recording::group`] gives either kind.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    pub(crate) names: Vec<String>,
    pub(crate) groups: Vec<(String, Option<usize>, Range<usize>)>,
    pub(crate) time: Vec<f64>,
    pub(crate) data: Vec<f64>,
    pub(crate) own: Vec<OwnTable>,
}

/// The log of one sink kept at its own interval.
#[derive(Clone, Debug)]
pub(crate) struct OwnTable {
    pub(crate) label: String,
    pub(crate) block: Option<usize>,
    pub(crate) names: Vec<String>,
    pub(crate) time: Vec<f64>,
    pub(crate) data: Vec<f64>,
    /// Rows reserved for the run (no more are kept).
    pub(crate) cap: usize,
    /// The latest grid row not kept (its time, NaN if none since the last kept one, and its values): the
    /// run's last grid row is kept at its end, whenever it ends.
    pub(crate) tail_t: f64,
    pub(crate) tail: Vec<f64>,
}

impl OwnTable {
    /// A table with these columns and no rows.
    pub(crate) fn new(label: String, block: Option<usize>, names: Vec<String>) -> OwnTable {
        OwnTable {
            label,
            block,
            names,
            time: Vec::new(),
            data: Vec::new(),
            cap: 0,
            tail_t: f64::NAN,
            tail: Vec::new(),
        }
    }

    /// The same table without its rows.
    pub(crate) fn emptied(&self) -> OwnTable {
        OwnTable::new(self.label.clone(), self.block, self.names.clone())
    }

    /// Keeps the latest grid row not kept, if any (at the end of a run).
    pub(crate) fn finish(&mut self) {
        if !self.tail_t.is_nan() && self.time.len() < self.cap {
            self.time.push(self.tail_t);
            self.data.extend_from_slice(&self.tail);
            self.tail_t = f64::NAN;
        }
    }

    fn log(&self) -> BlockLog<'_> {
        BlockLog {
            label: &self.label,
            time: &self.time,
            names: &self.names,
            data: &self.data,
            width: self.names.len(),
            start: 0,
        }
    }
}

impl Recording {
    /// Column names (`block.port[i]`) of the grid table (`row`), excluding time. Sinks logged at their own
    /// interval have theirs in their [`Recording::group`].
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Logged times of the grid table.
    pub fn times(&self) -> &[f64] {
        &self.time
    }

    /// Number of rows logged on the grid.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether nothing was logged on the grid.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Row `i` of the grid table, all its columns.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.names.len();
        &self.data[i * w..(i + 1) * w]
    }

    /// A column by name, as a new vector: at the grid's times, or at its sink's own times (that group's
    /// [`BlockLog::time`]) for a sink logged at its own interval.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let (log, c) = self.find(name)?;
        Some((0..log.len()).map(|i| log.value(i, c)).collect())
    }

    /// The value of a column at its last logged row.
    pub fn last(&self, name: &str) -> Option<f64> {
        let (log, c) = self.find(name)?;
        let n = log.len();
        (n > 0).then(|| log.value(n - 1, c))
    }

    /// The table holding column `name` (all of the grid table, or a sink's own) and its index there.
    fn find(&self, name: &str) -> Option<(BlockLog<'_>, usize)> {
        if let Some(c) = self.names.iter().position(|n| n == name) {
            return Some((self.grid(0..self.names.len(), ""), c));
        }
        self.own
            .iter()
            .find_map(|t| Some((t.log(), t.names.iter().position(|n| n == name)?)))
    }

    fn grid<'a>(&'a self, cols: Range<usize>, label: &'a str) -> BlockLog<'a> {
        BlockLog {
            label,
            time: &self.time,
            names: &self.names[cols.clone()],
            data: &self.data,
            width: self.names.len(),
            start: cols.start,
        }
    }

    /// The whole output-grid table: every column logged on the grid, in order.
    pub fn table(&self) -> BlockLog<'_> {
        self.grid(0..self.names.len(), "table")
    }

    /// The log of one sink block, or of the diagram-level `log` list (`block == None`).
    pub fn group(&self, block: Option<usize>) -> Option<BlockLog<'_>> {
        if let Some((label, _, cols)) = self.groups.iter().find(|g| g.1 == block) {
            return Some(self.grid(cols.clone(), label));
        }
        self.own
            .iter()
            .find(|t| t.block == block)
            .map(OwnTable::log)
    }

    /// All groups: `(label, block index or None)`.
    pub fn groups(&self) -> impl Iterator<Item = (&str, Option<usize>)> {
        self.groups
            .iter()
            .map(|(l, b, _)| (l.as_str(), *b))
            .chain(self.own.iter().map(|t| (t.label.as_str(), t.block)))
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
    data: &'a [f64],
    width: usize,
    start: usize,
}

impl BlockLog<'_> {
    /// Value of column `c` (of this group) at row `i`.
    pub fn value(&self, i: usize, c: usize) -> f64 {
        self.data[i * self.width + self.start + c]
    }

    /// Row `i` of this group.
    pub fn row(&self, i: usize) -> &[f64] {
        let at = i * self.width + self.start;
        &self.data[at..at + self.names.len()]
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

/// Formats a logged number as text that reads back to the same bits, without very long fixed-point
/// strings: Rust's shortest round-trip form, in exponent notation below 1e-5 and from 1e16 on. Every
/// table Glide writes (scopes, logs, sweep summaries, FMU results) formats its numbers with it.
pub fn fmt_number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-5..1e16).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}
