//! Subsystems while loading: a `Subsystem` block's file read, its variables set and its blocks flattened
//! into the including scope, endpoints rewritten through its ports, and the `Inport`/`Outport` blocks that
//! stand for those ports.

use super::*;

/// Parses an endpoint string in a scope and rewrites references to subsystem ports.
pub(super) fn endpoint(
    ctx: &mut Ctx<'_>,
    sc: &Scope,
    subs: &BTreeMap<String, SubInfo>,
    n: &Node,
    output: bool,
) -> Option<Endpoint> {
    let Kind::Str(s) = &n.kind else {
        ctx.diags.push(Diagnostic::new(
            sc.file,
            n.span,
            format!(
                "expected a signal such as \"block.port\", found {}",
                n.describe()
            ),
        ));
        return None;
    };
    let mut e = match Endpoint::parse(s) {
        Ok(e) => e,
        Err(m) => {
            ctx.diags.push(Diagnostic::new(sc.file, n.span, m));
            return None;
        }
    };
    if let Some(info) = subs.get(&e.block) {
        let ports = if output {
            &info.outports
        } else {
            &info.inports
        };
        let kind = if output { OUTPORT } else { INPORT };
        let port = match &e.port {
            Some(p) => match ports.iter().position(|q| q == p).or_else(|| {
                p.parse::<usize>()
                    .ok()
                    .filter(|k| *k >= 1 && *k <= ports.len())
                    .map(|k| k - 1)
            }) {
                Some(i) => ports[i].clone(),
                None => {
                    ctx.diags.push(Diagnostic::new(
                        sc.file,
                        n.span,
                        format!(
                            "subsystem `{}` has no {kind} `{p}`; its {kind}s: {}",
                            e.block,
                            if ports.is_empty() {
                                "none".into()
                            } else {
                                ports.join(", ")
                            }
                        ),
                    ));
                    return None;
                }
            },
            None if ports.len() == 1 => ports[0].clone(),
            None => {
                ctx.diags.push(Diagnostic::new(
                    sc.file,
                    n.span,
                    format!(
                        "`{s}` must name one of the subsystem's {kind}s: {}",
                        ports.join(", ")
                    ),
                ));
                return None;
            }
        };
        e.block = format!("{}{}/{port}", sc.prefix, e.block);
        e.port = Some(if output { "y".into() } else { "u".into() });
    } else {
        e.block = format!("{}{}", sc.prefix, e.block);
    }
    Some(e)
}

pub(super) fn subsystem(
    ctx: &mut Ctx<'_>,
    sc: &mut Scope,
    name: &str,
    full: &str,
    bnode: &Node,
    fields: &[(String, Span, Node)],
) -> Option<SubInfo> {
    let file = sc.file;
    let Some((_, _, fnode)) = fields.iter().find(|(k, _, _)| k == "file") else {
        ctx.diags.push(
            Diagnostic::new(
                file,
                bnode.span,
                format!("subsystem `{name}` needs `file: \"path.ron\"`"),
            )
            .block(full),
        );
        return None;
    };
    let Kind::Str(rel) = &fnode.kind else {
        ctx.diags.push(Diagnostic::new(
            file,
            fnode.span,
            "`file` must be a string path",
        ));
        return None;
    };
    let path = sc.dir.join(rel);
    let canon = path.canonicalize().unwrap_or_else(|_| path.clone());
    if sc.stack.contains(&canon) {
        ctx.diags.push(
            Diagnostic::new(
                file,
                fnode.span,
                format!("subsystem `{name}` includes `{rel}`, which includes itself"),
            )
            .block(full),
        );
        return None;
    }
    if sc.stack.len() >= MAX_DEPTH {
        ctx.diags.push(
            Diagnostic::new(
                file,
                fnode.span,
                format!("subsystems nested deeper than {MAX_DEPTH}"),
            )
            .block(full),
        );
        return None;
    }
    if sc.prefix.is_empty() {
        // Counted before anything is expanded: the nested ones are inside this count.
        let n = ctx.sizes.of_file(&path, 1);
        ctx.sizes.total = ctx.sizes.total.saturating_add(n);
        if ctx.sizes.total > crate::size::MAX_FLAT_BLOCKS {
            ctx.diags.push(
                Diagnostic::new(
                    file,
                    fnode.span,
                    format!(
                        "subsystem `{name}` (`{rel}`) expands to {n} blocks{}; a diagram may flatten to at most {}",
                        if ctx.sizes.total > n {
                            format!(" ({} with the subsystems before it)", ctx.sizes.total)
                        } else {
                            String::new()
                        },
                        crate::size::MAX_FLAT_BLOCKS,
                    ),
                )
                .block(full),
            );
            return None;
        }
    }
    let text = match tree::read_text(&path, tree::MAX_FILE_BYTES) {
        Ok(t) => t,
        Err(e) => {
            ctx.diags.push(
                Diagnostic::new(
                    file,
                    fnode.span,
                    format!("cannot read subsystem file `{}`: {e}", path.display()),
                )
                .block(full),
            );
            return None;
        }
    };
    let sub_file = ctx.sources.add(path.display().to_string(), text);
    let doc = parse_checked(ctx, sub_file)?;
    check_fields(
        ctx,
        sub_file,
        &doc,
        "the subsystem diagram",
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
        ],
    );
    // Variables: the file's defaults, then the instance's values.
    let mut vars = variables(ctx, sub_file, &doc, &sc.vars, "");
    for (k, kspan, v) in fields.iter().filter(|(k, _, _)| k != "file") {
        if !vars.contains_key(k) {
            let mut known: Vec<&str> = vars.keys().map(String::as_str).collect();
            known.sort_unstable();
            ctx.diags.push(
                Diagnostic::new(
                    file,
                    *kspan,
                    format!(
                        "subsystem `{rel}` has no variable `{k}`; its variables: {}",
                        if known.is_empty() {
                            "none".into()
                        } else {
                            known.join(", ")
                        }
                    ),
                )
                .block(full),
            );
            continue;
        }
        let val = substitute(ctx, file, v, &sc.vars);
        vars.insert(k.clone(), val);
    }
    for o in ctx.overrides.iter_mut().filter(|o| o.block == full) {
        o.used = true;
        if vars.contains_key(&o.param) {
            vars.insert(o.param.clone(), o.value.clone());
        } else {
            let (f, s) = (o.file, o.value.span);
            ctx.diags.push(Diagnostic::new(
                f,
                s,
                format!("subsystem `{full}` has no variable `{}`", o.param),
            ));
        }
    }
    let (l, c) = ctx.sources.line_col(file, bnode.span.start);
    let mut chain = sc.chain.clone();
    chain.push(format!("`{full}` ({}:{l}:{c})", ctx.sources.name(file)));
    let mut stack = sc.stack.clone();
    stack.push(canon);
    let mut inner = Scope {
        file: sub_file,
        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        prefix: format!("{full}/"),
        vars,
        chain,
        stack,
    };
    let mut info = SubInfo {
        inports: Vec::new(),
        outports: Vec::new(),
    };
    let mut controls = (None, None);
    if let Some(Node {
        kind: Kind::Map(items),
        ..
    }) = doc.field("blocks")
    {
        controls = super::conditional::control_ports(ctx, sub_file, items);
        let mut ports: Vec<(f64, bool, String)> = Vec::new();
        for (k, b) in items {
            let t = match &b.kind {
                Kind::Struct(Some(t), _) | Kind::Ident(t) | Kind::Tuple(Some(t), _) => t.as_str(),
                _ => continue,
            };
            if let (Kind::Str(n) | Kind::Ident(n), true) = (&k.kind, t == INPORT || t == OUTPORT) {
                let idx = b
                    .field("index")
                    .and_then(|i| {
                        if let Kind::Num(x) = i.kind {
                            Some(x)
                        } else {
                            None
                        }
                    })
                    .unwrap_or(f64::INFINITY);
                ports.push((idx, t == INPORT, n.clone()));
            }
        }
        ports.sort_by(|a, b| a.0.total_cmp(&b.0));
        info.inports = ports.iter().filter(|p| p.1).map(|p| p.2.clone()).collect();
        info.outports = ports.iter().filter(|p| !p.1).map(|p| p.2.clone()).collect();
        // The enable and trigger ports are input ports after the Inports.
        info.inports
            .extend(controls.0.iter().chain(&controls.1).cloned());
    }
    let first = ctx.blocks.len();
    let conditional = controls.0.is_some() || controls.1.is_some();
    if conditional {
        // Recorded before flattening, so its Outports know they are a conditional subsystem's.
        super::conditional::record(ctx, full, controls, &info.outports);
    }
    flatten(ctx, &mut inner, &doc);
    if conditional {
        super::conditional::members(ctx, full, first);
    }
    Some(info)
}

/// A subsystem port (or a Goto or From): passes its input through unchanged.
#[derive(Debug)]
pub(super) struct PortBlock {
    pub(super) width: Option<usize>,
}

impl Block for PortBlock {
    fn interface(&self) -> Interface {
        let w = self.width.map_or(Width::Inherited, Width::Fixed);
        Interface::new(
            vec![PortDecl::input("u", w, true)],
            vec![PortDecl::output("y", w)],
        )
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0).copy_from_slice(cx.input(0));
        Ok(())
    }

    fn tangent(
        &self,
        _cx: &Cx<'_>,
        t: &glide_core::Tangent<'_>,
        dy: &mut Outputs<'_>,
        _: &mut [f64],
    ) -> bool {
        dy.port(0).copy_from_slice(t.input(0));
        true
    }
}

pub(super) fn port_block(
    ctx: &mut Ctx<'_>,
    fb: &FlatBlock,
    params: &Params,
) -> Option<Box<dyn Block>> {
    let width = match params.count_or("width", 0) {
        Ok(0) => None,
        Ok(w) => Some(w),
        Err(e) => {
            ctx.diags.push(
                Diagnostic::new(fb.origin.0, e.span.unwrap_or(fb.origin.1), e.to_string())
                    .block(&fb.name),
            );
            return None;
        }
    };
    let _ = params.number("index");
    let outport = fb.type_name == OUTPORT;
    if outport {
        super::conditional::outport_settings(ctx, fb, params);
    }
    for (p, span) in params.unused() {
        ctx.diags.push(
            Diagnostic::new(
                fb.origin.0,
                span,
                format!(
                    "{} has no parameter `{p}`; its parameters: index, width{}",
                    fb.type_name,
                    if outport {
                        ", initial, when_disabled"
                    } else {
                        ""
                    }
                ),
            )
            .block(&fb.name),
        );
    }
    Some(Box::new(PortBlock { width }))
}

/// Documentation of `Inport` (`input: true`) or `Outport`.
pub(super) fn port_doc(input: bool) -> BlockDoc {
    use glide_core::{ParamDoc, PortDoc};
    let port = if input {
        PortDoc {
            name: "y",
            width: "n",
            meaning: "the signal entering the subsystem",
        }
    } else {
        PortDoc {
            name: "u",
            width: "n",
            meaning: "the signal leaving the subsystem",
        }
    };
    BlockDoc {
        category: "Structure",
        summary: if input {
            "An input port of a subsystem file; the block's name is the port's name."
        } else {
            "An output port of a subsystem file; the block's name is the port's name."
        },
        params: vec![
            ParamDoc {
                name: "index",
                kind: "number",
                default: "file order",
                units: "",
                meaning: "port order",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "width",
                kind: "whole number",
                default: "inherited",
                units: "",
                meaning: "fixed width",
                tunable: false,
                check: Check::Whole,
            },
        ]
        .into_iter()
        .chain((!input).then_some([
            ParamDoc {
                name: "initial",
                kind: "number or vector",
                default: "0",
                units: "",
                meaning: "in an enabled or triggered subsystem: the output before the subsystem first runs",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "when_disabled",
                kind: "string",
                default: "\"held\"",
                units: "",
                meaning: "in an enabled subsystem: \"held\" keeps the last output while disabled, \"reset\" sets it to initial",
                tunable: false,
                check: Check::Any,
            },
        ]).into_iter().flatten())
        .collect(),
        inputs: if input { vec![] } else { vec![port.clone()] },
        outputs: if input { vec![port] } else { vec![] },
        sample_time: "inherited",
        feedthrough: "yes",
        other_tunables: "",
    }
}
