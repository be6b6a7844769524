//! Goto and From tags: a `Goto(tag: "speed")` block takes a signal and each `From(tag: "speed")` block
//! gives it out elsewhere, without a connection drawn between them. Resolved after flattening into one
//! connection per From; a tag is seen in its own file's scope (`visibility: "local"`, the default) or
//! everywhere (`"global"`), as Simulink's Goto tag visibility.

use super::*;

/// The block that sends a tagged signal.
pub const GOTO: &str = "Goto";
/// The block that receives one.
pub const FROM: &str = "From";

/// A Goto found: its tag, scope and visibility.
struct Sender {
    block: String,
    scope: String,
    tag: String,
    global: bool,
    origin: (usize, Span),
}

/// The scope a flattened block name is in: its subsystem path (`""` at the top).
fn scope_of(name: &str) -> &str {
    name.rsplit_once('/').map_or("", |(s, _)| s)
}

/// Reads a Goto's or From's `tag` (and a Goto's `visibility`), with a diagnostic when missing or bad.
fn tag_of(ctx: &mut Ctx<'_>, fb: &FlatBlock, params: &Params) -> Option<(String, bool)> {
    let fail = |ctx: &mut Ctx<'_>, span: Option<Span>, m: String| {
        ctx.diags
            .push(Diagnostic::new(fb.origin.0, span.unwrap_or(fb.origin.1), m).block(&fb.name));
    };
    let tag = match params.string("tag") {
        Ok(Some(t)) if !t.is_empty() => t.to_string(),
        Ok(_) => {
            fail(
                ctx,
                params.span("tag"),
                format!("{} needs `tag: \"name\"`", fb.type_name),
            );
            return None;
        }
        Err(e) => {
            fail(ctx, e.span, e.to_string());
            return None;
        }
    };
    let global = if fb.type_name == GOTO {
        match params.choice("visibility", &["local", "global"], "local") {
            Ok(v) => v == "global",
            Err(e) => {
                fail(ctx, e.span, e.to_string());
                return None;
            }
        }
    } else {
        false
    };
    Some((tag, global))
}

/// Connects every From to the Goto of its tag visible from its scope (a local one in the same file
/// scope first, then a global one); diagnostics for a From with none and for a tag sent twice.
pub(super) fn resolve(ctx: &mut Ctx<'_>) {
    let mut senders: Vec<Sender> = Vec::new();
    let pending: Vec<(FlatBlock, Params)> = ctx
        .blocks
        .iter()
        .filter(|(b, _, _)| b.type_name == GOTO || b.type_name == FROM)
        .map(|(b, p, _)| (b.clone(), p.clone()))
        .collect();
    let mut receivers = Vec::new();
    for (fb, params) in &pending {
        let Some((tag, global)) = tag_of(ctx, fb, params) else {
            continue;
        };
        if fb.type_name == FROM {
            receivers.push((fb, tag));
            continue;
        }
        let scope = scope_of(&fb.name).to_string();
        if let Some(other) = senders.iter().find(|s| {
            s.tag == tag && (s.global && global || !s.global && !global && s.scope == scope)
        }) {
            let (f, sp) = other.origin;
            let mut d = Diagnostic::new(
                fb.origin.0,
                fb.origin.1,
                format!("Goto tag `{tag}` is already sent by `{}`", other.block),
            )
            .block(&fb.name);
            d.related.push((f, sp, "the other Goto".into()));
            ctx.diags.push(d);
            continue;
        }
        senders.push(Sender {
            block: fb.name.clone(),
            scope,
            tag,
            global,
            origin: fb.origin,
        });
    }
    for (fb, tag) in receivers {
        let scope = scope_of(&fb.name);
        let found = senders
            .iter()
            .find(|s| s.tag == tag && !s.global && s.scope == scope)
            .or_else(|| senders.iter().find(|s| s.tag == tag && s.global));
        match found {
            Some(s) => ctx.links.push(FlatLink {
                src: Endpoint {
                    block: s.block.clone(),
                    port: Some("y".into()),
                    range: None,
                },
                dst: Endpoint {
                    block: fb.name.clone(),
                    port: Some("u".into()),
                    range: None,
                },
                origin: fb.origin,
            }),
            None => {
                let mut seen: Vec<&str> = senders
                    .iter()
                    .filter(|s| s.global || s.scope == scope)
                    .map(|s| s.tag.as_str())
                    .collect();
                seen.sort_unstable();
                ctx.diags.push(
                    Diagnostic::new(
                        fb.origin.0,
                        fb.origin.1,
                        format!(
                            "no Goto with tag `{tag}` is visible here (a local Goto must be in the same file scope; make it `visibility: \"global\"` to reach other subsystems); tags visible: {}",
                            if seen.is_empty() { "none".into() } else { seen.join(", ") }
                        ),
                    )
                    .block(&fb.name),
                );
            }
        }
    }
}

/// Documentation of `Goto` (`send: true`) or `From`.
pub(super) fn doc(send: bool) -> BlockDoc {
    use glide_core::{ParamDoc, PortDoc};
    let mut params = vec![ParamDoc {
        name: "tag",
        kind: "string",
        default: "required",
        units: "",
        meaning: "the tag that pairs a From with its Goto",
        tunable: false,
        check: Check::Any,
    }];
    if send {
        params.push(ParamDoc {
            name: "visibility",
            kind: "string",
            default: "\"local\"",
            units: "",
            meaning: "local (Froms in the same file scope) or global (Froms anywhere)",
            tunable: false,
            check: Check::Any,
        });
    }
    let port = PortDoc {
        name: if send { "u" } else { "y" },
        width: "n",
        meaning: if send {
            "the signal sent"
        } else {
            "the signal of the Goto with this tag"
        },
    };
    BlockDoc {
        category: "Structure",
        summary: if send {
            "Sends its input under a tag: every From with the tag gives it out, with no connection drawn \
             (Simulink's Goto). A local tag reaches the Froms of its own file scope, a global one every From."
        } else {
            "Gives out the signal of the Goto with its tag (a local one in its own file scope first, else a \
             global one), as if connected to it (Simulink's From)."
        },
        params,
        inputs: if send { vec![port.clone()] } else { vec![] },
        outputs: if send { vec![] } else { vec![port] },
        sample_time: "inherited",
        feedthrough: "yes",
        other_tunables: "",
    }
}

/// Builds a Goto or From: a pass-through whose tag and visibility were read by [`resolve`]; unknown
/// parameters are errors.
pub(super) fn block(ctx: &mut Ctx<'_>, fb: &FlatBlock, params: &Params) -> Option<Box<dyn Block>> {
    let _ = params.string("tag");
    let _ = params.string("visibility");
    let known = if fb.type_name == GOTO {
        "tag, visibility"
    } else {
        "tag"
    };
    let mut ok = true;
    for (p, span) in params.unused() {
        ok = false;
        ctx.diags.push(
            Diagnostic::new(
                fb.origin.0,
                span,
                format!(
                    "{} has no parameter `{p}`; its parameters: {known}",
                    fb.type_name
                ),
            )
            .block(&fb.name),
        );
    }
    ok.then(|| Box::new(super::subsystem::PortBlock { width: None }) as Box<dyn Block>)
}
