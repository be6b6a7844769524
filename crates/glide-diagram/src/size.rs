//! The size a subsystem expands to, counted before it is expanded: a file that includes another twice,
//! thirty levels deep, is small on disk and enormous flattened, and must be refused at once.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::tree::{self, Kind, Node};

/// The most blocks a diagram may flatten to (ten times the largest diagram the load benchmarks
/// measure, 10^5 blocks, which loads in about a second).
pub(crate) const MAX_FLAT_BLOCKS: u64 = 1_000_000;

/// Memoised flattened sizes, one per subsystem file (by canonical path), so each file is read once.
#[derive(Default)]
pub(crate) struct Sizes {
    known: HashMap<PathBuf, u64>,
    /// Blocks the top-level subsystems flatten to so far.
    pub(crate) total: u64,
}

impl Sizes {
    /// The number of blocks the subsystem file at `path` flattens to (saturating). Files that cannot
    /// be read or parsed, and include cycles, count as empty: expanding them reports the real error.
    pub(crate) fn of_file(&mut self, path: &Path, depth: usize) -> u64 {
        let canon = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if let Some(&n) = self.known.get(&canon) {
            return n;
        }
        if depth > crate::load::MAX_DEPTH {
            return 0;
        }
        // A placeholder while this file is counted: an include cycle counts 0, not forever.
        self.known.insert(canon.clone(), 0);
        let n = tree::read_text(path, tree::MAX_FILE_BYTES)
            .ok()
            .and_then(|text| tree::parse(&text).ok())
            .map_or(0, |doc| {
                let dir = path.parent().unwrap_or(Path::new(""));
                self.of_doc(&doc, dir, depth)
            });
        self.known.insert(canon, n);
        n
    }

    /// The number of blocks a parsed diagram's `blocks` map flattens to, subsystem files read from `dir`.
    fn of_doc(&mut self, doc: &Node, dir: &Path, depth: usize) -> u64 {
        let Some(Node {
            kind: Kind::Map(items),
            ..
        }) = doc.field("blocks")
        else {
            return 0;
        };
        let mut n: u64 = 0;
        for (_, b) in items {
            let sub = match (&b.kind, b.field("file")) {
                (Kind::Struct(Some(t), _), Some(f)) if t == crate::load::SUBSYSTEM => match &f.kind
                {
                    Kind::Str(rel) => Some(dir.join(rel)),
                    _ => None,
                },
                _ => None,
            };
            let own = match sub {
                Some(p) => self.of_file(&p, depth + 1),
                None => 1,
            };
            n = n.saturating_add(own);
        }
        n
    }
}
