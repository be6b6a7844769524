//! Loading a diagram file: syntax check, subsystem flattening, parameter substitution and overrides, block
//! construction from the registry, compilation, and mapping of every error back to its file position.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glide_core::{
    Block, BlockDoc, BlockError, Check, CompileError, Cx, DiagramBuilder, Endpoint, Interface,
    Method, Model, Outputs, ParamValue, Params, PortDecl, Registry, SimOptions, SolverOptions,
    Span, Spanned, Subject, Width,
};

use crate::error::{Diagnostic, LoadError, Sources};
use crate::tree::{self, Kind, Node};

mod conditional;
mod goto;
mod options;
mod subsystem;
pub use conditional::{ENABLE_PORT, TRIGGER_PORT};
use conditional::{control_block, control_doc};
pub use goto::{FROM, GOTO};
use options::{algebraic_loops, sim_options};
use subsystem::{endpoint, port_block, port_doc, subsystem};

/// Deepest subsystem nesting accepted (guards against runaway includes).
pub(crate) const MAX_DEPTH: usize = 32;

/// Reserved block types handled by the loader rather than the registry.
pub const SUBSYSTEM: &str = "Subsystem";
/// An input port of a subsystem file.
pub const INPORT: &str = "Inport";
/// An output port of a subsystem file.
pub const OUTPORT: &str = "Outport";

/// A block of the flattened diagram.
#[derive(Debug, Clone)]
pub struct FlatBlock {
    /// Full name: subsystem path and block name, e.g. `plant/gain`.
    pub name: String,
    /// Block type.
    pub type_name: String,
    /// Source id and span of the block's definition.
    pub origin: (usize, Span),
    /// Subsystem include chain, outermost first (`name (file:line:col)`).
    pub chain: Vec<String>,
}

/// A connection of the flattened diagram.
#[derive(Debug, Clone)]
pub struct FlatLink {
    /// Source.
    pub src: Endpoint,
    /// Destination.
    pub dst: Endpoint,
    /// Source id and span of the connection.
    pub origin: (usize, Span),
}

/// A loaded and compiled diagram.
#[derive(Debug)]
pub struct Loaded {
    /// The compiled model, ready to run.
    pub model: Model,
    /// Simulation settings from the file.
    pub options: SimOptions,
    /// The diagram's name (file stem unless given).
    pub name: String,
    /// Every block after flattening, in model order.
    pub blocks: Vec<FlatBlock>,
    /// Every connection after flattening.
    pub links: Vec<FlatLink>,
    /// The files read.
    pub sources: Sources,
}

/// A `--set block.param=value` override, parsed.
#[derive(Debug, Clone)]
pub struct Override {
    /// Full block name.
    pub block: String,
    /// Parameter (or subsystem variable) name.
    pub param: String,
    /// The value as a RON node.
    pub value: Node,
    /// Source id of the override text.
    pub file: usize,
    /// Whether something used it.
    used: bool,
}

/// What the loader was asked to do.
#[derive(Debug, Default, Clone)]
pub struct LoadOptions {
    /// `block.param=value` overrides, applied after loading with the same validation.
    pub overrides: Vec<String>,
    /// `block=Type(param: value, ...)` replacements: the named block is built from this text instead of
    /// the file's (same name, so its connections stay), with the same validation and error positions.
    pub replace: Vec<String>,
    /// Call every block through its methods instead of running the blocks' inline kernels (a check on
    /// the kernels: results are bitwise the same, only slower).
    pub no_inline_kernels: bool,
}

/// One `block=Type(...)` replacement.
struct Replacement {
    block: String,
    node: Node,
    file: usize,
    used: bool,
}

/// A flattened block waiting to be built: its parameters and the spans of their keys.
type PendingBlock = (FlatBlock, Params, Vec<(String, Span)>);

struct Ctx<'r> {
    reg: &'r Registry,
    sources: Sources,
    diags: Vec<Diagnostic>,
    blocks: Vec<PendingBlock>,
    links: Vec<FlatLink>,
    logs: Vec<(Endpoint, usize, Span)>,
    overrides: Vec<Override>,
    replacements: Vec<Replacement>,
    sizes: crate::size::Sizes,
    cond: conditional::Pending,
}

/// One scope while flattening: a file and its prefix.
struct Scope {
    file: usize,
    dir: PathBuf,
    prefix: String,
    vars: HashMap<String, Node>,
    chain: Vec<String>,
    stack: Vec<PathBuf>,
}

struct SubInfo {
    inports: Vec<String>,
    outports: Vec<String>,
}

/// Loads, flattens and compiles a diagram file.
pub fn load_file(path: &Path, reg: &Registry, opts: &LoadOptions) -> Result<Loaded, LoadError> {
    let mut sources = Sources::default();
    let text = match tree::read_text(path, tree::MAX_FILE_BYTES) {
        Ok(t) => t,
        Err(e) => {
            let id = sources.add(path.display().to_string(), String::new());
            return Err(LoadError {
                diagnostics: vec![Diagnostic::new(
                    id,
                    Span::default(),
                    format!("cannot read the diagram file: {e}"),
                )],
                sources,
            });
        }
    };
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let canon = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    load_source(
        path.display().to_string(),
        text,
        &dir,
        Some(canon),
        reg,
        opts,
        sources,
    )
}

/// Loads a diagram from text; subsystem paths are relative to `dir`.
pub fn load_str(
    name: &str,
    text: &str,
    dir: &Path,
    reg: &Registry,
    opts: &LoadOptions,
) -> Result<Loaded, LoadError> {
    load_source(
        name.to_string(),
        text.to_string(),
        dir,
        None,
        reg,
        opts,
        Sources::default(),
    )
}

fn parse_checked(ctx: &mut Ctx<'_>, file: usize) -> Option<Node> {
    let text = ctx.sources.text(file).to_string();
    if let Err(e) = ron::from_str::<serde::de::IgnoredAny>(&text) {
        let pos = offset_of(&text, e.span.start.line, e.span.start.col);
        ctx.diags.push(Diagnostic::new(
            file,
            Span {
                start: pos,
                end: pos,
            },
            format!("RON syntax error: {}", e.code),
        ));
        return None;
    }
    let root = match tree::parse(&text) {
        Ok(n) => n,
        Err(e) => {
            ctx.diags.push(Diagnostic::new(
                file,
                Span {
                    start: e.pos,
                    end: e.pos,
                },
                format!("syntax error: {}", e.message),
            ));
            return None;
        }
    };
    if refuse_duplicate_keys(ctx, file, &root) {
        return None;
    }
    Some(root)
}

/// Reports every key given twice in the document (fields, parameters, solver settings, variables; RON
/// itself would keep the last silently) with both positions; whether there was one. A block name given
/// twice is left to the loader, which reports it as such.
fn refuse_duplicate_keys(ctx: &mut Ctx<'_>, file: usize, root: &Node) -> bool {
    let block_keys: Vec<Span> = match root.field("blocks").map(|b| &b.kind) {
        Some(Kind::Map(entries)) => entries.iter().map(|(k, _)| k.span).collect(),
        _ => Vec::new(),
    };
    let dups: Vec<_> = tree::duplicate_keys(root)
        .into_iter()
        .filter(|d| !block_keys.contains(&d.again))
        .collect();
    for d in &dups {
        let (l, c) = ctx.sources.line_col(file, d.first.start);
        let mut diag = Diagnostic::new(
            file,
            d.again,
            format!("`{}` is given twice (first at {l}:{c})", d.key),
        );
        diag.related
            .push((file, d.first, "first given here".into()));
        ctx.diags.push(diag);
    }
    !dups.is_empty()
}

/// Byte offset of a 1-based line and character column.
fn offset_of(text: &str, line: usize, col: usize) -> usize {
    let mut off = 0;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            return off
                + l.char_indices()
                    .nth(col.saturating_sub(1))
                    .map_or(l.len(), |(b, _)| b);
        }
        off += l.len();
    }
    text.len()
}

#[allow(clippy::too_many_arguments)]
fn load_source(
    name: String,
    text: String,
    dir: &Path,
    canon: Option<PathBuf>,
    reg: &Registry,
    opts: &LoadOptions,
    sources: Sources,
) -> Result<Loaded, LoadError> {
    let mut ctx = Ctx {
        reg,
        sources,
        diags: Vec::new(),
        blocks: Vec::new(),
        links: Vec::new(),
        logs: Vec::new(),
        overrides: Vec::new(),
        replacements: Vec::new(),
        sizes: Default::default(),
        cond: Default::default(),
    };
    let file = ctx.sources.add(name.clone(), text);
    parse_overrides(&mut ctx, &opts.overrides);
    parse_replacements(&mut ctx, &opts.replace);
    let Some(doc) = parse_checked(&mut ctx, file) else {
        return Err(ctx.fail());
    };
    let top = match &doc.kind {
        Kind::Struct(Some(n), _) if n == "Diagram" => &doc,
        Kind::Struct(None, _) => &doc,
        _ => {
            ctx.diags.push(Diagnostic::new(
                file,
                doc.span,
                format!("expected `Diagram(...)`, found {}", doc.describe()),
            ));
            return Err(ctx.fail());
        }
    };
    check_fields(
        &mut ctx,
        file,
        top,
        "the diagram",
        &[
            "name",
            "description",
            "start_time",
            "stop_time",
            "solver",
            "output",
            "variables",
            "blocks",
            "connections",
            "log",
            "algebraic_loops",
        ],
    );
    let options = sim_options(&mut ctx, file, top);
    let solve_loops = algebraic_loops(&mut ctx, file, top);
    let vars = variables(&mut ctx, file, top, &HashMap::new(), "");
    let mut scope = Scope {
        file,
        dir: dir.to_path_buf(),
        prefix: String::new(),
        vars,
        chain: Vec::new(),
        stack: canon.into_iter().collect(),
    };
    flatten(&mut ctx, &mut scope, top);
    for r in &ctx.replacements {
        if !r.used {
            let known: Vec<&str> = ctx.blocks.iter().map(|(b, _, _)| b.name.as_str()).collect();
            let msg = format!(
                "`--replace {}=...`: no block `{}` in the diagram; blocks: {}",
                r.block,
                r.block,
                known.join(", ")
            );
            ctx.diags.push(Diagnostic::new(r.file, r.node.span, msg));
        }
    }
    for o in &ctx.overrides {
        if !o.used {
            let known: Vec<&str> = ctx.blocks.iter().map(|(b, _, _)| b.name.as_str()).collect();
            let msg = format!(
                "`--set {}.{}`: no block `{}` in the diagram; blocks: {}",
                o.block,
                o.param,
                o.block,
                known.join(", ")
            );
            ctx.diags.push(Diagnostic::new(o.file, o.value.span, msg));
        }
    }
    goto::resolve(&mut ctx);
    if !ctx.diags.is_empty() {
        return Err(ctx.fail());
    }
    // Build blocks.
    let mut builder = DiagramBuilder::new();
    builder.inline_kernels(!opts.no_inline_kernels);
    builder.solve_algebraic_loops(solve_loops);
    let mut built = Vec::new();
    let entries = std::mem::take(&mut ctx.blocks);
    for (fb, params, keys) in &entries {
        let mut declared = None;
        let block: Option<Box<dyn Block>> = match fb.type_name.as_str() {
            INPORT | OUTPORT => port_block(&mut ctx, fb, params),
            ENABLE_PORT | TRIGGER_PORT => control_block(&mut ctx, fb, params),
            GOTO | FROM => goto::block(&mut ctx, fb, params),
            t => match ctx.reg.get(t) {
                Err(e) => {
                    ctx.diags.push(chain_notes(
                        Diagnostic::new(fb.origin.0, fb.origin.1, e.to_string()).block(&fb.name),
                        fb,
                    ));
                    None
                }
                Ok(bt) => match (bt.factory)(params) {
                    Ok(b) => {
                        declared = Some(Arc::clone(&bt.declared));
                        for (p, span) in params.unused() {
                            let file = span_file(params, p, fb.origin.0, &ctx.overrides, &fb.name);
                            let key = keys.iter().find(|(k, _)| k == p).map(|(_, ks)| Span {
                                start: ks.start,
                                end: span.end.max(ks.end),
                            });
                            let at = if file != fb.origin.0 {
                                span
                            } else {
                                key.unwrap_or(span)
                            };
                            ctx.diags.push(chain_notes(
                                Diagnostic::new(
                                    file,
                                    if at == Span::default() {
                                        fb.origin.1
                                    } else {
                                        at
                                    },
                                    bt.doc.unknown_param(t, p),
                                )
                                .block(&fb.name),
                                fb,
                            ));
                        }
                        Some(b)
                    }
                    Err(e) => {
                        let file = e.param.as_deref().map_or(fb.origin.0, |p| {
                            span_file(params, p, fb.origin.0, &ctx.overrides, &fb.name)
                        });
                        let span = e
                            .span
                            .filter(|s| *s != Span::default())
                            .unwrap_or(fb.origin.1);
                        let known: Vec<&str> = bt.doc.params.iter().map(|d| d.name).collect();
                        let mut d =
                            Diagnostic::new(file, span, format!("{t}: {e}")).block(&fb.name);
                        if e.param.is_some() && e.span.is_none() {
                            d = d.note(format!("parameters of {t}: {}", known.join(", ")));
                        }
                        ctx.diags.push(chain_notes(d, fb));
                        None
                    }
                },
            },
        };
        if let Some(b) = block {
            match declared {
                Some(d) => builder.add_declared(fb.name.clone(), b, d),
                None => builder.add(fb.name.clone(), b),
            };
            built.push(fb.clone());
        }
    }
    if !ctx.diags.is_empty() {
        return Err(ctx.fail());
    }
    for c in conditional::groups(&ctx) {
        builder.conditional(c);
    }
    let links = std::mem::take(&mut ctx.links);
    for l in &links {
        builder.connect(l.src.clone(), l.dst.clone());
    }
    let logs = std::mem::take(&mut ctx.logs);
    for (e, _, _) in &logs {
        builder.log(e.clone());
    }
    match builder.compile() {
        Ok(model) => {
            let name = top
                .field("name")
                .and_then(|n| {
                    if let Kind::Str(s) = &n.kind {
                        Some(s.clone())
                    } else {
                        None
                    }
                })
                .unwrap_or_else(|| {
                    Path::new(&name)
                        .file_stem()
                        .map_or(name.clone(), |s| s.to_string_lossy().into_owned())
                });
            Ok(Loaded {
                model,
                options,
                name,
                blocks: built,
                links,
                sources: ctx.sources,
            })
        }
        Err(errs) => {
            for e in errs {
                let d = compile_diag(&e, &built, &links, &logs, file, top.span);
                ctx.diags.push(d);
            }
            Err(ctx.fail())
        }
    }
}

impl Ctx<'_> {
    fn fail(&mut self) -> LoadError {
        LoadError {
            diagnostics: std::mem::take(&mut self.diags),
            sources: std::mem::take(&mut self.sources),
        }
    }
}

fn chain_notes(mut d: Diagnostic, fb: &FlatBlock) -> Diagnostic {
    for c in &fb.chain {
        d.notes.push(format!("in subsystem {c}"));
    }
    d
}

/// The source a parameter's span points into: the override text if `--set` supplied it.
fn span_file(
    params: &Params,
    p: &str,
    default: usize,
    overrides: &[Override],
    block: &str,
) -> usize {
    let _ = params;
    overrides
        .iter()
        .rev()
        .find(|o| o.block == block && o.param == p)
        .map_or(default, |o| o.file)
}

fn compile_diag(
    e: &CompileError,
    blocks: &[FlatBlock],
    links: &[FlatLink],
    logs: &[(Endpoint, usize, Span)],
    file: usize,
    whole: Span,
) -> Diagnostic {
    let at = |s: Subject| -> (usize, Span, Option<String>) {
        match s {
            Subject::Block(i) => (
                blocks[i].origin.0,
                blocks[i].origin.1,
                Some(blocks[i].name.clone()),
            ),
            Subject::Link(i) => (links[i].origin.0, links[i].origin.1, None),
            Subject::Log(i) => (logs[i].1, logs[i].2, None),
            Subject::Diagram => (file, whole, None),
        }
    };
    let (f, span, block) = at(e.subject);
    let mut d = Diagnostic::new(f, span, e.message.clone());
    d.block = block;
    if let Subject::Block(i) = e.subject {
        d = chain_notes(d, &blocks[i]);
    }
    for r in &e.related {
        if *r == e.subject {
            continue;
        }
        let (rf, rs, rb) = at(*r);
        let note = match (r, rb) {
            (Subject::Link(_), _) => "connection involved".to_string(),
            (_, Some(b)) => format!("block `{b}`"),
            _ => "involved".to_string(),
        };
        d.related.push((rf, rs, note));
    }
    d
}

/// One `LHS=RON` command-line item (`flag` is `--set` or `--replace`): its source id, the left-hand side and
/// the parsed value, positioned in the item's own source. Problems become diagnostics.
fn parse_assignment(
    ctx: &mut Ctx<'_>,
    flag: &str,
    s: &str,
    expected: &str,
    what: &str,
) -> Option<(usize, String, Node)> {
    let id = ctx.sources.add(flag.to_string(), s.to_string());
    let Some((lhs, rhs)) = s.split_once('=') else {
        ctx.diags.push(Diagnostic::new(
            id,
            Span {
                start: 0,
                end: s.len(),
            },
            format!("`{flag} {s}`: expected `{expected}`"),
        ));
        return None;
    };
    let off = lhs.len() + 1;
    match tree::parse(rhs) {
        Ok(mut v) => {
            shift(&mut v, off);
            if refuse_duplicate_keys(ctx, id, &v) {
                return None;
            }
            Some((id, lhs.to_string(), v))
        }
        Err(e) => {
            ctx.diags.push(Diagnostic::new(
                id,
                Span {
                    start: off + e.pos,
                    end: s.len(),
                },
                format!("`{flag} {s}`: {what} is not valid RON: {}", e.message),
            ));
            None
        }
    }
}

fn parse_replacements(ctx: &mut Ctx<'_>, list: &[String]) {
    for s in list {
        if let Some((file, block, node)) = parse_assignment(
            ctx,
            "--replace",
            s,
            "block=Type(param: value, ...)",
            "the block",
        ) {
            ctx.replacements.push(Replacement {
                block: block.trim().to_string(),
                node,
                file,
                used: false,
            });
        }
    }
}

fn parse_overrides(ctx: &mut Ctx<'_>, list: &[String]) {
    for s in list {
        let Some((file, lhs, value)) =
            parse_assignment(ctx, "--set", s, "block.param=value", "the value")
        else {
            continue;
        };
        let Some((block, param)) = lhs.trim().rsplit_once('.') else {
            ctx.diags.push(Diagnostic::new(
                file,
                Span {
                    start: 0,
                    end: lhs.len(),
                },
                format!("`--set {s}`: expected `block.param` before `=`"),
            ));
            continue;
        };
        ctx.overrides.push(Override {
            block: block.trim().to_string(),
            param: param.trim().to_string(),
            value,
            file,
            used: false,
        });
    }
}

fn shift(n: &mut Node, off: usize) {
    n.span.start += off;
    n.span.end += off;
    match &mut n.kind {
        Kind::List(v) | Kind::Tuple(_, v) => v.iter_mut().for_each(|c| shift(c, off)),
        Kind::Map(v) => v.iter_mut().for_each(|(k, c)| {
            shift(k, off);
            shift(c, off)
        }),
        Kind::Struct(_, v) => v.iter_mut().for_each(|(_, s, c)| {
            s.start += off;
            s.end += off;
            shift(c, off)
        }),
        _ => {}
    }
}

fn check_fields(ctx: &mut Ctx<'_>, file: usize, n: &Node, what: &str, allowed: &[&str]) {
    if let Kind::Struct(_, fields) = &n.kind {
        for (k, span, _) in fields {
            if !allowed.contains(&k.as_str()) {
                ctx.diags.push(Diagnostic::new(
                    file,
                    *span,
                    format!(
                        "unknown field `{k}` in {what}; allowed: {}",
                        allowed.join(", ")
                    ),
                ));
            }
        }
    }
}

fn key_string(ctx: &mut Ctx<'_>, file: usize, k: &Node, what: &str) -> Option<String> {
    match &k.kind {
        Kind::Str(s) | Kind::Ident(s) => Some(s.clone()),
        _ => {
            ctx.diags.push(Diagnostic::new(
                file,
                k.span,
                format!("{what} must be a string, found {}", k.describe()),
            ));
            None
        }
    }
}

fn variables(
    ctx: &mut Ctx<'_>,
    file: usize,
    top: &Node,
    outer: &HashMap<String, Node>,
    _prefix: &str,
) -> HashMap<String, Node> {
    let mut vars = HashMap::new();
    if let Some(v) = top.field("variables") {
        match &v.kind {
            Kind::Map(items) => {
                for (k, val) in items {
                    if let Some(name) = key_string(ctx, file, k, "a variable name") {
                        let val = substitute(ctx, file, val, outer);
                        vars.insert(name, val);
                    }
                }
            }
            _ => ctx.diags.push(Diagnostic::new(
                file,
                v.span,
                "`variables` must be a map `{ \"name\": value, ... }`",
            )),
        }
    }
    vars
}

/// Replaces `Var("name")` nodes by the variable's value.
fn substitute(ctx: &mut Ctx<'_>, file: usize, n: &Node, vars: &HashMap<String, Node>) -> Node {
    match &n.kind {
        Kind::Tuple(Some(t), items) if t == "Var" => {
            let name = match items.as_slice() {
                [
                    Node {
                        kind: Kind::Str(s), ..
                    },
                ] => s.clone(),
                _ => {
                    ctx.diags
                        .push(Diagnostic::new(file, n.span, "expected `Var(\"name\")`"));
                    return n.clone();
                }
            };
            match vars.get(&name) {
                Some(v) => Node {
                    kind: v.kind.clone(),
                    span: n.span,
                },
                None => {
                    let mut known: Vec<&str> = vars.keys().map(String::as_str).collect();
                    known.sort_unstable();
                    ctx.diags.push(Diagnostic::new(
                        file,
                        n.span,
                        format!(
                            "no variable `{name}` here; variables: {}",
                            if known.is_empty() {
                                "none".into()
                            } else {
                                known.join(", ")
                            }
                        ),
                    ));
                    n.clone()
                }
            }
        }
        Kind::List(v) => Node {
            kind: Kind::List(v.iter().map(|c| substitute(ctx, file, c, vars)).collect()),
            span: n.span,
        },
        Kind::Tuple(name, v) => Node {
            kind: Kind::Tuple(
                name.clone(),
                v.iter().map(|c| substitute(ctx, file, c, vars)).collect(),
            ),
            span: n.span,
        },
        Kind::Map(v) => Node {
            kind: Kind::Map(
                v.iter()
                    .map(|(k, c)| (k.clone(), substitute(ctx, file, c, vars)))
                    .collect(),
            ),
            span: n.span,
        },
        Kind::Struct(name, v) => Node {
            kind: Kind::Struct(
                name.clone(),
                v.iter()
                    .map(|(k, s, c)| (k.clone(), *s, substitute(ctx, file, c, vars)))
                    .collect(),
            ),
            span: n.span,
        },
        _ => n.clone(),
    }
}

/// Converts a node to a parameter value.
fn to_value(ctx: &mut Ctx<'_>, file: usize, n: &Node) -> Spanned<ParamValue> {
    let v = match &n.kind {
        Kind::Num(x) => ParamValue::Number(*x),
        Kind::Bool(b) => ParamValue::Bool(*b),
        Kind::Str(s) | Kind::Ident(s) => ParamValue::Str(s.clone()),
        Kind::Tuple(Some(t), items) if t == "Some" && items.len() == 1 => {
            return to_value(ctx, file, &items[0]);
        }
        Kind::List(items) | Kind::Tuple(_, items) => {
            ParamValue::List(items.iter().map(|c| to_value(ctx, file, c)).collect())
        }
        Kind::Map(items) => {
            let mut out = Vec::new();
            for (k, c) in items {
                if let Some(key) = key_string(ctx, file, k, "a map key") {
                    out.push((key, to_value(ctx, file, c)));
                }
            }
            ParamValue::Map(out)
        }
        Kind::Struct(_, fields) => ParamValue::Map(
            fields
                .iter()
                .map(|(k, _, c)| (k.clone(), to_value(ctx, file, c)))
                .collect(),
        ),
    };
    Spanned::new(v, n.span)
}

fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && s.chars()
            .all(|c| c.is_alphanumeric() || c == '_' || c == '-')
}

fn flatten(ctx: &mut Ctx<'_>, sc: &mut Scope, top: &Node) {
    let file = sc.file;
    let mut subs: BTreeMap<String, SubInfo> = BTreeMap::new();
    // Block names of this file so far (a set: a long diagram's names are checked in linear time).
    let mut local: std::collections::HashSet<String> = std::collections::HashSet::new();
    match top.field("blocks") {
        None => ctx.diags.push(Diagnostic::new(
            file,
            top.span,
            "the diagram has no `blocks: { ... }`",
        )),
        Some(Node {
            kind: Kind::Map(items),
            ..
        }) => {
            for (k, bnode) in items {
                let Some(name) = key_string(ctx, file, k, "a block name") else {
                    continue;
                };
                if !valid_name(&name) {
                    ctx.diags.push(Diagnostic::new(
                        file,
                        k.span,
                        format!(
                            "block name `{name}` may contain only letters, digits, `_` and `-`"
                        ),
                    ));
                    continue;
                }
                if !local.insert(name.clone()) {
                    ctx.diags.push(Diagnostic::new(
                        file,
                        k.span,
                        format!("duplicate block name `{name}`"),
                    ));
                    continue;
                }
                let full = format!("{}{name}", sc.prefix);
                let replaced;
                let (bnode, file) = match ctx.replacements.iter_mut().find(|r| r.block == full) {
                    Some(r) => {
                        r.used = true;
                        replaced = r.node.clone();
                        (&replaced, r.file)
                    }
                    None => (bnode, file),
                };
                let (type_name, fields): (String, Vec<(String, Span, Node)>) = match &bnode.kind {
                    Kind::Struct(Some(t), f) => (t.clone(), f.clone()),
                    Kind::Ident(t) => (t.clone(), Vec::new()),
                    Kind::Tuple(Some(t), items) if items.is_empty() => (t.clone(), Vec::new()),
                    _ => {
                        ctx.diags.push(Diagnostic::new(
                            file,
                            bnode.span,
                            format!("block `{name}` must be written `Type(param: value, ...)`, found {}", bnode.describe()),
                        ));
                        continue;
                    }
                };
                let fb = FlatBlock {
                    name: full.clone(),
                    type_name: type_name.clone(),
                    origin: (file, bnode.span),
                    chain: sc.chain.clone(),
                };
                if type_name == SUBSYSTEM {
                    if let Some(info) = subsystem(ctx, sc, &name, &full, bnode, &fields) {
                        subs.insert(name, info);
                    }
                    continue;
                }
                if [INPORT, OUTPORT, ENABLE_PORT, TRIGGER_PORT].contains(&type_name.as_str())
                    && sc.prefix.is_empty()
                {
                    ctx.diags.push(Diagnostic::new(
                        file,
                        bnode.span,
                        format!("`{type_name}` blocks belong in a subsystem file, not in the top-level diagram"),
                    ));
                    continue;
                }
                let mut entries = Vec::new();
                let mut keys = Vec::new();
                for (pk, pspan, pv) in &fields {
                    let v = substitute(ctx, file, pv, &sc.vars);
                    entries.push((pk.clone(), to_value(ctx, file, &v)));
                    keys.push((pk.clone(), *pspan));
                }
                let mut params = Params::new(entries).with_base_dir(sc.dir.clone());
                for o in ctx.overrides.iter_mut().filter(|o| o.block == full) {
                    o.used = true;
                    let v = o.value.clone();
                    let f = o.file;
                    let pv = {
                        let mut tmp = Ctx {
                            reg: ctx.reg,
                            sources: Sources::default(),
                            diags: Vec::new(),
                            blocks: Vec::new(),
                            links: Vec::new(),
                            logs: Vec::new(),
                            overrides: Vec::new(),
                            replacements: Vec::new(),
                            sizes: Default::default(),
                            cond: Default::default(),
                        };
                        to_value(&mut tmp, f, &v)
                    };
                    params.set(&o.param, pv);
                }
                ctx.blocks.push((fb, params, keys));
            }
        }
        Some(n) => ctx.diags.push(Diagnostic::new(
            file,
            n.span,
            "`blocks` must be a map `{ \"name\": Type(...), ... }`",
        )),
    }
    // Connections.
    if let Some(c) = top.field("connections") {
        let Kind::List(items) = &c.kind else {
            ctx.diags.push(Diagnostic::new(
                file,
                c.span,
                "`connections` must be a list of `(\"src.port\", \"dst.port\")`",
            ));
            return;
        };
        for item in items {
            let pair = match &item.kind {
                Kind::Tuple(None, v) | Kind::List(v) if v.len() == 2 => (&v[0], &v[1]),
                _ => {
                    ctx.diags.push(Diagnostic::new(
                        file,
                        item.span,
                        "a connection is `(\"src.port\", \"dst.port\")` or `(\"src.port\", [\"dst1\", \"dst2\"])`",
                    ));
                    continue;
                }
            };
            let Some(src) = endpoint(ctx, sc, &subs, pair.0, true) else {
                continue;
            };
            let dsts: Vec<&Node> = match &pair.1.kind {
                Kind::List(v) => v.iter().collect(),
                _ => vec![pair.1],
            };
            for d in dsts {
                if let Some(dst) = endpoint(ctx, sc, &subs, d, false) {
                    ctx.links.push(FlatLink {
                        src: src.clone(),
                        dst,
                        origin: (file, item.span),
                    });
                }
            }
        }
    }
    if let Some(l) = top.field("log") {
        match &l.kind {
            Kind::List(items) => {
                for it in items {
                    if let Some(e) = endpoint(ctx, sc, &subs, it, true) {
                        ctx.logs.push((e, file, it.span));
                    }
                }
            }
            _ => ctx.diags.push(Diagnostic::new(
                file,
                l.span,
                "`log` must be a list of signal names such as \"plant.y\"",
            )),
        }
    }
}

/// Documentation of the loader's own block types, for block listings.
pub fn builtin_docs() -> Vec<(&'static str, BlockDoc)> {
    use glide_core::{ParamDoc, PortDoc};
    vec![
        (
            SUBSYSTEM,
            BlockDoc {
                category: "Structure",
                summary: "Uses another diagram file as a block. Its Inport and Outport blocks become this block's \
                          ports (named after them, ordered by `index`). Other fields set the file's `variables`, \
                          which its blocks read as `Var(\"name\")`. Flattened at load; inner blocks are named \
                          `subsystem/block`.",
                params: vec![ParamDoc {
                    name: "file",
                    kind: "string",
                    default: "required",
                    units: "",
                    meaning: "path relative to the including file",
                    tunable: false,
                    check: Check::Any,
                }],
                inputs: vec![PortDoc {
                    name: "(its Inports)",
                    width: "as inside",
                    meaning: "",
                }],
                outputs: vec![PortDoc {
                    name: "(its Outports)",
                    width: "as inside",
                    meaning: "",
                }],
                sample_time: "as the blocks inside",
                feedthrough: "as the blocks inside",
                other_tunables: "",
            },
        ),
        (INPORT, port_doc(true)),
        (OUTPORT, port_doc(false)),
        (ENABLE_PORT, control_doc(true)),
        (TRIGGER_PORT, control_doc(false)),
        (GOTO, goto::doc(true)),
        (FROM, goto::doc(false)),
    ]
}
