//! Diagnostics with file, line and column, the block concerned, and rendering with source snippets.

use std::fmt;

use codespan_reporting::diagnostic::{Diagnostic as CsDiagnostic, Label};
use codespan_reporting::files::SimpleFiles;
use codespan_reporting::term;
use glide_core::Span;

use crate::tree::line_col;

/// The texts diagnostics point into: diagram files and command-line overrides.
#[derive(Clone, Debug, Default)]
pub struct Sources {
    files: Vec<(String, String)>,
}

impl Sources {
    /// Adds a source; returns its id.
    pub fn add(&mut self, name: String, text: String) -> usize {
        self.files.push((name, text));
        self.files.len() - 1
    }

    /// Name (path as given) of source `id`.
    pub fn name(&self, id: usize) -> &str {
        &self.files[id].0
    }

    /// Text of source `id`.
    pub fn text(&self, id: usize) -> &str {
        &self.files[id].1
    }

    /// `(line, column)` of a byte offset in source `id`, 1-based.
    pub fn line_col(&self, id: usize, pos: usize) -> (usize, usize) {
        line_col(&self.files[id].1, pos)
    }
}

/// One problem in a diagram, located in a source.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Source id.
    pub file: usize,
    /// Where.
    pub span: Span,
    /// What is wrong.
    pub message: String,
    /// The block concerned (full name, e.g. `plant/gain`), if any.
    pub block: Option<String>,
    /// Further places involved: `(source, span, note)`.
    pub related: Vec<(usize, Span, String)>,
    /// Extra lines (e.g. the subsystem include chain).
    pub notes: Vec<String>,
}

impl Diagnostic {
    /// A diagnostic at a span.
    pub fn new(file: usize, span: Span, message: impl Into<String>) -> Self {
        Diagnostic {
            file,
            span,
            message: message.into(),
            block: None,
            related: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Sets the block.
    pub fn block(mut self, b: impl Into<String>) -> Self {
        self.block = Some(b.into());
        self
    }

    /// Adds a note.
    pub fn note(mut self, n: impl Into<String>) -> Self {
        self.notes.push(n.into());
        self
    }
}

/// Why a diagram could not be loaded or compiled: every problem found, with the sources to show them.
#[derive(Clone, Debug)]
pub struct LoadError {
    /// The problems, in the order found.
    pub diagnostics: Vec<Diagnostic>,
    /// The texts they point into.
    pub sources: Sources,
}

impl LoadError {
    /// `path:line:col` of diagnostic `i`.
    pub fn location(&self, i: usize) -> String {
        let d = &self.diagnostics[i];
        let (l, c) = self.sources.line_col(d.file, d.span.start);
        format!("{}:{l}:{c}", self.sources.name(d.file))
    }

    /// Whether diagnostic `i`'s source line is too long to show (a generated file on one line).
    fn long_line(&self, i: usize) -> bool {
        let d = &self.diagnostics[i];
        let text = self
            .sources
            .files
            .get(d.file)
            .map_or("", |(_, t)| t.as_str());
        let at = d.span.start.min(text.len());
        let start = text[..at].rfind('\n').map_or(0, |k| k + 1);
        let end = text[at..].find('\n').map_or(text.len(), |k| at + k);
        end - start > MAX_SNIPPET_LINE
    }

    /// Renders the diagnostics with a source snippet (as a compiler does): the first [`MAX_SHOWN`], then
    /// how many more there are, so the output stays small whatever the input (30 000 unconnected inputs
    /// make 30 000 problems). A diagnostic on a line longer than a few hundred characters, or with a very
    /// long message, is shown without its snippet and with its message cut.
    pub fn render(&self) -> String {
        let mut files = SimpleFiles::new();
        for (n, t) in &self.sources.files {
            files.add(n.clone(), t.clone());
        }
        let config = term::Config::default();
        let mut out = String::new();
        for (i, d) in self.diagnostics.iter().enumerate().take(MAX_SHOWN) {
            let message = cut(&d.message);
            let head = match &d.block {
                Some(b) => format!("{}: block `{b}`: {message}", self.location(i)),
                None => format!("{}: {message}", self.location(i)),
            };
            if self.long_line(i) || d.related.len() > MAX_RELATED {
                out += &format!("error: {head}\n");
                for n in d.notes.iter().take(MAX_RELATED) {
                    out += &format!("  = {}\n", cut(n));
                }
                continue;
            }
            let mut labels = vec![Label::primary(
                d.file,
                d.span.start..d.span.end.max(d.span.start),
            )];
            for (f, s, n) in &d.related {
                labels.push(Label::secondary(*f, s.start..s.end).with_message(n.clone()));
            }
            let cs = CsDiagnostic::error()
                .with_message(head)
                .with_labels(labels)
                .with_notes(d.notes.clone());
            match term::emit_into_string(&config, &files, &cs) {
                Ok(s) => out.push_str(&s),
                Err(_) => return self.to_string(),
            }
        }
        if self.diagnostics.len() > MAX_SHOWN {
            out += &format!(
                "... and {} more problems (the first {MAX_SHOWN} are shown)\n",
                self.diagnostics.len() - MAX_SHOWN
            );
        }
        out
    }
}

/// The most diagnostics [`LoadError::render`] and `Display` show.
pub const MAX_SHOWN: usize = 50;
/// The longest source line shown as a snippet.
const MAX_SNIPPET_LINE: usize = 400;
/// The most related places (and notes) shown with a snippet.
const MAX_RELATED: usize = 20;
/// The longest message shown in full.
const MAX_MESSAGE: usize = 2_000;

/// `m`, cut to about [`MAX_MESSAGE`] characters: its start and its end (where the reason usually is, after
/// an echoed input), with the characters left out counted.
fn cut(m: &str) -> std::borrow::Cow<'_, str> {
    let n = m.chars().count();
    if n <= MAX_MESSAGE {
        return m.into();
    }
    let keep = MAX_MESSAGE / 2;
    let head: String = m.chars().take(keep).collect();
    let tail: String = m.chars().skip(n - keep).collect();
    format!("{head} … ({} characters left out) … {tail}", n - 2 * keep).into()
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics.iter().enumerate().take(MAX_SHOWN) {
            let message = cut(&d.message);
            match &d.block {
                Some(b) => writeln!(f, "{}: error: block `{b}`: {message}", self.location(i))?,
                None => writeln!(f, "{}: error: {message}", self.location(i))?,
            }
            for n in d.notes.iter().take(MAX_RELATED) {
                writeln!(f, "  = {}", cut(n))?;
            }
        }
        if self.diagnostics.len() > MAX_SHOWN {
            writeln!(
                f,
                "... and {} more problems (the first {MAX_SHOWN} are shown)",
                self.diagnostics.len() - MAX_SHOWN
            )?;
        }
        Ok(())
    }
}

impl std::error::Error for LoadError {}
