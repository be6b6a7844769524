//! A RON document tree that keeps the byte span of every value, so semantic errors can point at the text:
//! the diagram loader and the mechanism loader both read it.
//!
//! Callers first check the syntax with the `ron` crate (the reference parser, whose errors carry
//! line:col); this reader then builds the spanned tree of a document `ron` accepted.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use glide_core::Span;

/// A RON value with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// The value.
    pub kind: Kind,
    /// Where it is.
    pub span: Span,
}

/// RON value kinds.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// Number (integers included).
    Num(f64),
    /// `true` / `false`.
    Bool(bool),
    /// String or char.
    Str(String),
    /// A bare identifier: unit struct, enum variant, `None`.
    Ident(String),
    /// `[ ... ]`.
    List(Vec<Node>),
    /// `{ key: value, ... }`.
    Map(Vec<(Node, Node)>),
    /// `Name(field: value, ...)` or `(field: value, ...)`.
    Struct(Option<String>, Vec<(String, Span, Node)>),
    /// `Name(a, b)` or `(a, b)`.
    Tuple(Option<String>, Vec<Node>),
}

impl Node {
    /// A field of a struct node.
    pub fn field(&self, name: &str) -> Option<&Node> {
        match &self.kind {
            Kind::Struct(_, fs) => fs.iter().find(|(k, _, _)| k == name).map(|(_, _, v)| v),
            _ => None,
        }
    }

    /// A short description of the kind for messages.
    pub fn describe(&self) -> &'static str {
        match self.kind {
            Kind::Num(_) => "a number",
            Kind::Bool(_) => "a boolean",
            Kind::Str(_) => "a string",
            Kind::Ident(_) => "an identifier",
            Kind::List(_) => "a list",
            Kind::Map(_) => "a map",
            Kind::Struct(..) => "a struct",
            Kind::Tuple(..) => "a tuple",
        }
    }
}

/// A syntax problem found by this reader (only reached for input `ron` rejected too).
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    /// Byte offset.
    pub pos: usize,
    /// Message.
    pub message: String,
}

struct P<'a> {
    s: &'a [u8],
    src: &'a str,
    i: usize,
    /// Lists, maps, tuples and structs open around the value being read.
    depth: usize,
}

/// A key given twice in one struct or map: its text, where it is first given, and where again.
#[derive(Clone, Debug, PartialEq)]
pub struct DuplicateKey {
    /// The key.
    pub key: String,
    /// Its first occurrence.
    pub first: Span,
    /// The repeated one.
    pub again: Span,
}

/// Every key given twice in any struct or map of the tree (fields, parameters, map keys), in document
/// order. RON's own reader takes the last silently; a loader reports them.
pub fn duplicate_keys(root: &Node) -> Vec<DuplicateKey> {
    let mut out = Vec::new();
    let mut stack = vec![root];
    // One container's keys, borrowed (a number key is written out); reused from container to container.
    let mut keys: Vec<(std::borrow::Cow<'_, str>, Span)> = Vec::new();
    while let Some(n) = stack.pop() {
        keys.clear();
        match &n.kind {
            Kind::Struct(_, fields) => {
                for (k, span, v) in fields {
                    keys.push((k.as_str().into(), *span));
                    stack.push(v);
                }
            }
            Kind::Map(entries) => {
                for (k, v) in entries {
                    match &k.kind {
                        Kind::Str(s) | Kind::Ident(s) => keys.push((s.as_str().into(), k.span)),
                        Kind::Num(x) => keys.push((x.to_string().into(), k.span)),
                        _ => stack.push(k),
                    }
                    stack.push(v);
                }
            }
            Kind::List(items) | Kind::Tuple(_, items) => stack.extend(items.iter()),
            _ => {}
        }
        repeated_keys(&keys, &mut out);
    }
    out.sort_by_key(|d| d.again.start);
    out
}

/// Appends every key of one container that repeats an earlier one. A short container (a block's
/// parameters) is scanned directly; a long one (a diagram's 100 000 blocks) goes through a hash map, so
/// the check stays linear in the document.
fn repeated_keys(keys: &[(std::borrow::Cow<'_, str>, Span)], out: &mut Vec<DuplicateKey>) {
    let mut note = |i: usize, first: Span| {
        out.push(DuplicateKey {
            key: keys[i].0.to_string(),
            first,
            again: keys[i].1,
        });
    };
    if keys.len() <= 16 {
        for i in 1..keys.len() {
            if let Some((_, first)) = keys[..i].iter().find(|(k, _)| *k == keys[i].0) {
                note(i, *first);
            }
        }
        return;
    }
    let mut seen: std::collections::HashMap<&str, Span> =
        std::collections::HashMap::with_capacity(keys.len());
    for (i, (k, span)) in keys.iter().enumerate() {
        match seen.get(k.as_ref()) {
            Some(first) => note(i, *first),
            None => {
                seen.insert(k.as_ref(), *span);
            }
        }
    }
}

/// The largest text file a loader reads (a diagram, subsystem, mechanism or robot file, a signal table).
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// Reads a text file someone else named: refused before reading unless it is a regular file (not a
/// device such as `/dev/zero`, not a FIFO that would hang the reader, not a directory) of at most
/// `max_bytes`; the read itself stops there too, in case the file grows meanwhile.
pub fn read_text(path: &std::path::Path, max_bytes: u64) -> Result<String, String> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    if meta.len() > max_bytes {
        return Err(format!(
            "{} bytes, over the limit of {max_bytes}",
            meta.len()
        ));
    }
    let mut text = String::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(max_bytes + 1).read_to_string(&mut text))
        .map_err(|e| e.to_string())?;
    if text.len() as u64 > max_bytes {
        return Err(format!("over the limit of {max_bytes} bytes"));
    }
    Ok(text)
}

/// The deepest nesting of lists, maps, tuples and structs a document may have: the `ron` crate's own
/// limit, so a file and a value given on the command line (`--set`, `--replace`) are held to the same.
pub const MAX_NESTING: usize = 128;

/// Parses a RON document into a spanned tree.
pub fn parse(src: &str) -> Result<Node, SyntaxError> {
    let mut p = P {
        s: src.as_bytes(),
        src,
        i: 0,
        depth: 0,
    };
    p.ws()?;
    // Inner attributes such as `#![enable(implicit_some)]`.
    while p.peek() == Some(b'#') {
        while let Some(c) = p.peek() {
            p.i += 1;
            if c == b']' {
                break;
            }
        }
        p.ws()?;
    }
    let v = p.value()?;
    p.ws()?;
    if p.i < p.s.len() {
        return Err(p.err("unexpected text after the document"));
    }
    Ok(v)
}

impl P<'_> {
    fn err(&self, m: &str) -> SyntaxError {
        SyntaxError {
            pos: self.i,
            message: m.to_string(),
        }
    }

    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn ws(&mut self) -> Result<(), SyntaxError> {
        loop {
            match self.peek() {
                Some(c) if c.is_ascii_whitespace() => self.i += 1,
                Some(b'/') if self.s.get(self.i + 1) == Some(&b'/') => {
                    while let Some(c) = self.peek() {
                        if c == b'\n' {
                            break;
                        }
                        self.i += 1;
                    }
                }
                Some(b'/') if self.s.get(self.i + 1) == Some(&b'*') => {
                    let mut depth = 0;
                    loop {
                        if self.s[self.i..].starts_with(b"/*") {
                            depth += 1;
                            self.i += 2;
                        } else if self.s[self.i..].starts_with(b"*/") {
                            depth -= 1;
                            self.i += 2;
                            if depth == 0 {
                                break;
                            }
                        } else if self.i >= self.s.len() {
                            return Err(self.err("unterminated block comment"));
                        } else {
                            self.i += 1;
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn eat(&mut self, c: u8) -> bool {
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn ident(&mut self) -> Option<String> {
        let start = self.i;
        if self.s[self.i..].starts_with(b"r#") {
            self.i += 2;
        }
        while let Some(c) = self.peek() {
            if c.is_ascii_alphanumeric() || c == b'_' {
                self.i += 1;
            } else {
                break;
            }
        }
        (self.i > start).then(|| self.src[start..self.i].trim_start_matches("r#").to_string())
    }

    fn value(&mut self) -> Result<Node, SyntaxError> {
        self.depth += 1;
        let v = self.value_in();
        self.depth -= 1;
        v
    }

    /// A value, one level deeper than its container (refused past [`MAX_NESTING`]).
    fn value_in(&mut self) -> Result<Node, SyntaxError> {
        self.ws()?;
        if self.depth > MAX_NESTING {
            return Err(self.err(&format!("nested deeper than {MAX_NESTING} levels")));
        }
        let start = self.i;
        let c = self
            .peek()
            .ok_or_else(|| self.err("unexpected end of input"))?;
        let kind = match c {
            b'[' => {
                self.i += 1;
                Kind::List(self.seq(b']', |p| p.value())?)
            }
            b'{' => {
                self.i += 1;
                Kind::Map(self.seq(b'}', |p| {
                    let k = p.value()?;
                    p.ws()?;
                    if !p.eat(b':') {
                        return Err(p.err("expected `:` after a map key"));
                    }
                    Ok((k, p.value()?))
                })?)
            }
            b'(' => self.paren(None)?,
            b'"' => Kind::Str(self.string()?),
            b'r' if self.raw_ahead() => Kind::Str(self.raw_string()?),
            b'\'' => {
                self.i += 1;
                let rest = &self.src[self.i..];
                let ch = rest
                    .chars()
                    .next()
                    .ok_or_else(|| self.err("unterminated char"))?;
                let mut out = String::new();
                if ch == '\\' {
                    self.i += 1;
                    out.push(self.escape()?);
                } else {
                    self.i += ch.len_utf8();
                    out.push(ch);
                }
                if !self.eat(b'\'') {
                    return Err(self.err("unterminated char"));
                }
                Kind::Str(out)
            }
            c if c == b'-' || c == b'+' || c == b'.' || c.is_ascii_digit() => self.number()?,
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let id = self.ident().unwrap_or_default();
                self.after_ident(id)?
            }
            _ => return Err(self.err("expected a value")),
        };
        Ok(Node {
            kind,
            span: Span { start, end: self.i },
        })
    }

    fn raw_ahead(&self) -> bool {
        let mut j = self.i + 1;
        while self.s.get(j) == Some(&b'#') {
            j += 1;
        }
        self.s.get(j) == Some(&b'"')
    }

    fn after_ident(&mut self, id: String) -> Result<Kind, SyntaxError> {
        match id.as_str() {
            "true" => return Ok(Kind::Bool(true)),
            "false" => return Ok(Kind::Bool(false)),
            "inf" => return Ok(Kind::Num(f64::INFINITY)),
            "NaN" => return Ok(Kind::Num(f64::NAN)),
            _ => {}
        }
        let save = self.i;
        self.ws()?;
        if self.peek() == Some(b'(') {
            return self.paren(Some(id));
        }
        self.i = save;
        Ok(Kind::Ident(id))
    }

    fn paren(&mut self, name: Option<String>) -> Result<Kind, SyntaxError> {
        self.i += 1; // (
        self.ws()?;
        // A struct if the first thing is `ident :` (but not `::`).
        let save = self.i;
        let is_struct = match self.ident() {
            Some(_) => {
                self.ws()?;
                let r = self.peek() == Some(b':');
                self.i = save;
                r
            }
            None => false,
        };
        self.i = save;
        if is_struct {
            let fields = self.seq(b')', |p| {
                let fs = p.i;
                let k = p.ident().ok_or_else(|| p.err("expected a field name"))?;
                let fspan = Span {
                    start: fs,
                    end: p.i,
                };
                p.ws()?;
                if !p.eat(b':') {
                    return Err(p.err("expected `:` after a field name"));
                }
                Ok((k, fspan, p.value()?))
            })?;
            Ok(Kind::Struct(name, fields))
        } else {
            Ok(Kind::Tuple(name, self.seq(b')', |p| p.value())?))
        }
    }

    /// Items separated by commas (a trailing comma allowed) up to `close`, which is consumed.
    fn seq<T>(
        &mut self,
        close: u8,
        mut item: impl FnMut(&mut Self) -> Result<T, SyntaxError>,
    ) -> Result<Vec<T>, SyntaxError> {
        let mut out = Vec::new();
        loop {
            self.ws()?;
            if self.eat(close) {
                return Ok(out);
            }
            out.push(item(self)?);
            self.ws()?;
            if !self.eat(b',') {
                self.ws()?;
                if !self.eat(close) {
                    return Err(self.err(&format!("expected `,` or `{}`", close as char)));
                }
                return Ok(out);
            }
        }
    }

    fn number(&mut self) -> Result<Kind, SyntaxError> {
        let start = self.i;
        let neg = self.peek() == Some(b'-');
        if matches!(self.peek(), Some(b'-') | Some(b'+')) {
            self.i += 1;
        }
        if self.s[self.i..].starts_with(b"inf") {
            self.i += 3;
            return Ok(Kind::Num(if neg {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            }));
        }
        if self.s[self.i..].starts_with(b"NaN") {
            self.i += 3;
            return Ok(Kind::Num(f64::NAN));
        }
        for (prefix, radix) in [(&b"0x"[..], 16), (&b"0b"[..], 2), (&b"0o"[..], 8)] {
            if self.s[self.i..].starts_with(prefix) {
                self.i += 2;
                let ds = self.i;
                while self
                    .peek()
                    .is_some_and(|c| c.is_ascii_hexdigit() || c == b'_')
                {
                    self.i += 1;
                }
                let digits: String = self.src[ds..self.i].chars().filter(|&c| c != '_').collect();
                let v = i64::from_str_radix(&digits, radix)
                    .map_err(|_| self.err("invalid integer"))? as f64;
                return Ok(Kind::Num(if neg { -v } else { v }));
            }
        }
        while let Some(c) = self.peek() {
            let exp_sign = matches!(c, b'+' | b'-')
                && matches!(self.s.get(self.i.wrapping_sub(1)), Some(b'e') | Some(b'E'));
            if c.is_ascii_digit() || c == b'.' || c == b'_' || c == b'e' || c == b'E' || exp_sign {
                self.i += 1;
            } else {
                break;
            }
        }
        // Type suffixes such as `1i32` or `1.0f64`.
        let end = self.i;
        if self
            .peek()
            .is_some_and(|c| c == b'i' || c == b'u' || c == b'f')
        {
            self.ident();
        }
        let text: String = self.src[start..end].chars().filter(|&c| c != '_').collect();
        text.parse::<f64>().map(Kind::Num).map_err(|_| SyntaxError {
            pos: start,
            message: format!("invalid number `{text}`"),
        })
    }

    fn escape(&mut self) -> Result<char, SyntaxError> {
        let c = self.peek().ok_or_else(|| self.err("unterminated escape"))?;
        self.i += 1;
        Ok(match c {
            b'n' => '\n',
            b't' => '\t',
            b'r' => '\r',
            b'0' => '\0',
            b'\\' => '\\',
            b'"' => '"',
            b'\'' => '\'',
            b'u' => {
                if !self.eat(b'{') {
                    return Err(self.err("expected `{` after \\u"));
                }
                let ds = self.i;
                while self.peek().is_some_and(|c| c != b'}') {
                    self.i += 1;
                }
                let code = u32::from_str_radix(&self.src[ds..self.i], 16)
                    .map_err(|_| self.err("invalid \\u escape"))?;
                self.i += 1;
                char::from_u32(code).ok_or_else(|| self.err("invalid unicode scalar"))?
            }
            b'x' => {
                let code = u32::from_str_radix(self.src.get(self.i..self.i + 2).unwrap_or(""), 16)
                    .map_err(|_| self.err("invalid \\x escape"))?;
                self.i += 2;
                char::from_u32(code).ok_or_else(|| self.err("invalid escape"))?
            }
            _ => return Err(self.err("unknown escape")),
        })
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        self.i += 1;
        let mut out = String::new();
        loop {
            let rest = &self.src[self.i..];
            let ch = rest
                .chars()
                .next()
                .ok_or_else(|| self.err("unterminated string"))?;
            match ch {
                '"' => {
                    self.i += 1;
                    return Ok(out);
                }
                '\\' => {
                    self.i += 1;
                    out.push(self.escape()?);
                }
                c => {
                    self.i += c.len_utf8();
                    out.push(c);
                }
            }
        }
    }

    fn raw_string(&mut self) -> Result<String, SyntaxError> {
        self.i += 1; // r
        let mut hashes = 0;
        while self.eat(b'#') {
            hashes += 1;
        }
        self.i += 1; // "
        let close: String = std::iter::once('"')
            .chain(std::iter::repeat_n('#', hashes))
            .collect();
        let rest = &self.src[self.i..];
        let end = rest
            .find(&close)
            .ok_or_else(|| self.err("unterminated raw string"))?;
        let s = rest[..end].to_string();
        self.i += end + close.len();
        Ok(s)
    }
}

/// The name of a RON document's top-level struct (`Diagram`, `Sweep`, `Robot`, `Mechanism`), read past
/// white space, line and (nested) block comments and `#![enable(...)]` attributes; `None` if the document
/// does not open with a named struct. A comment that mentions another name changes nothing.
pub fn top_level_name(src: &str) -> Option<&str> {
    let b = src.as_bytes();
    let mut i = 0;
    loop {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if b[i..].starts_with(b"//") {
            i += b[i..]
                .iter()
                .position(|&c| c == b'\n')
                .map_or(b.len() - i, |k| k + 1);
        } else if b[i..].starts_with(b"/*") {
            let mut depth = 0usize;
            while i < b.len() {
                if b[i..].starts_with(b"/*") {
                    depth += 1;
                    i += 2;
                } else if b[i..].starts_with(b"*/") {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if b[i..].starts_with(b"#!") {
            i += b[i..].iter().position(|&c| c == b']')? + 1;
        } else {
            break;
        }
    }
    let start = i;
    while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
        i += 1;
    }
    let name = &src[start..i];
    let rest = src[i..].trim_start();
    (!name.is_empty() && !name.as_bytes()[0].is_ascii_digit() && rest.starts_with('('))
        .then_some(name)
}

/// Line and column (1-based, columns in characters) of a byte offset.
pub fn line_col(src: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(src.len());
    let before = &src[..pos];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_top_level_name_is_read_past_comments_and_attributes() {
        assert_eq!(top_level_name("Sweep(diagram: \"d.ron\")"), Some("Sweep"));
        assert_eq!(
            top_level_name("// a Sweep( in a comment\nDiagram(blocks: {})"),
            Some("Diagram")
        );
        assert_eq!(
            top_level_name(
                "/* Diagram( /* nested Sweep( */ */ #![enable(implicit_some)]\n  Robot (l1: 1.0)"
            ),
            Some("Robot")
        );
        assert_eq!(top_level_name("(blocks: {})"), None);
        assert_eq!(top_level_name("Diagram"), None);
        assert_eq!(top_level_name(""), None);
        assert_eq!(top_level_name("/* unterminated"), None);
    }

    #[test]
    fn parses_the_ron_shapes_we_use() {
        let src = r##"// comment
        Diagram(
            name: "x", /* block /* nested */ comment */
            blocks: { "a": Gain(k: [[1, 2], [3, 4]]), "b": Step }, 
            connections: [("a.y", "b.u"), ("a", ["c", "d"])],
            t: -1.5e-3, h: 0x10, i: inf, big: 1_000, r: r#"raw "q""#, c: 'x', on: true,
        )"##;
        let n = parse(src).unwrap();
        let Kind::Struct(Some(name), fields) = &n.kind else {
            panic!("{n:?}")
        };
        assert_eq!(name, "Diagram");
        assert_eq!(fields.len(), 10);
        assert_eq!(n.field("t").unwrap().kind, Kind::Num(-1.5e-3));
        assert_eq!(n.field("h").unwrap().kind, Kind::Num(16.0));
        assert_eq!(n.field("i").unwrap().kind, Kind::Num(f64::INFINITY));
        assert_eq!(n.field("big").unwrap().kind, Kind::Num(1000.0));
        assert_eq!(n.field("r").unwrap().kind, Kind::Str("raw \"q\"".into()));
        assert_eq!(n.field("on").unwrap().kind, Kind::Bool(true));
        let blocks = n.field("blocks").unwrap();
        let Kind::Map(entries) = &blocks.kind else {
            panic!()
        };
        assert_eq!(entries[1].1.kind, Kind::Ident("Step".into()));
        // Spans point at the text.
        let b = &entries[0].1;
        assert_eq!(&src[b.span.start..b.span.end], "Gain(k: [[1, 2], [3, 4]])");
    }

    #[test]
    fn line_and_column_are_one_based() {
        assert_eq!(line_col("ab\ncd", 0), (1, 1));
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
    }
}
