//! Conditional subsystems while loading: a subsystem file with an `EnablePort` or a `TriggerPort` block
//! (or both) is an enabled, triggered or enabled-and-triggered subsystem. The port blocks become extra
//! input ports of the subsystem, its flattened blocks the members of a [`Conditional`] group, and its
//! `Outport`s' `initial` and `when_disabled` the group's outputs.

use super::*;
use glide_core::{CondOutput, Conditional, Edge, Layout, ZcDirection};

/// The enable port of an enabled subsystem.
pub const ENABLE_PORT: &str = "EnablePort";
/// The trigger port of a triggered subsystem.
pub const TRIGGER_PORT: &str = "TriggerPort";

/// What loading gathers about conditional subsystems: each one found while flattening, and the settings
/// read when their port blocks are built.
#[derive(Debug, Default)]
pub(super) struct Pending {
    subs: Vec<PendingSub>,
    /// Per enable port (full name), whether enabling resets the states.
    reset_states: HashMap<String, bool>,
    /// Per trigger port, its edge.
    edges: HashMap<String, Edge>,
    /// Per Outport of a conditional subsystem, its initial value and whether disabling resets it.
    outputs: HashMap<String, (Vec<f64>, bool)>,
}

/// A conditional subsystem found while flattening, by full names.
#[derive(Debug)]
struct PendingSub {
    name: String,
    members: Vec<String>,
    enable: Option<String>,
    trigger: Option<String>,
    outports: Vec<String>,
}

/// The enable and trigger port blocks of a subsystem file, by local name: `(enable, trigger)`, with a
/// diagnostic for a second one of either.
pub(super) fn control_ports(
    ctx: &mut Ctx<'_>,
    file: usize,
    items: &[(Node, Node)],
) -> (Option<String>, Option<String>) {
    let (mut enable, mut trigger) = (None, None);
    for (k, b) in items {
        let t = match &b.kind {
            Kind::Struct(Some(t), _) | Kind::Ident(t) | Kind::Tuple(Some(t), _) => t.as_str(),
            _ => continue,
        };
        let (Kind::Str(n) | Kind::Ident(n)) = &k.kind else {
            continue;
        };
        let slot = match t {
            ENABLE_PORT => &mut enable,
            TRIGGER_PORT => &mut trigger,
            _ => continue,
        };
        if slot.is_some() {
            ctx.diags.push(Diagnostic::new(
                file,
                b.span,
                format!("a subsystem has at most one `{t}`"),
            ));
            continue;
        }
        *slot = Some(n.clone());
    }
    (enable, trigger)
}

/// Records subsystem `full` as conditional, before its blocks are flattened.
pub(super) fn record(
    ctx: &mut Ctx<'_>,
    full: &str,
    (enable, trigger): (Option<String>, Option<String>),
    outports: &[String],
) {
    ctx.cond.subs.push(PendingSub {
        name: full.to_string(),
        members: Vec::new(),
        enable: enable.map(|e| format!("{full}/{e}")),
        trigger: trigger.map(|t| format!("{full}/{t}")),
        outports: outports.iter().map(|p| format!("{full}/{p}")).collect(),
    });
}

/// Sets conditional subsystem `full`'s members once it is flattened: the blocks flattened since `first`
/// (the nested subsystems' included), but for its own port blocks.
pub(super) fn members(ctx: &mut Ctx<'_>, full: &str, first: usize) {
    let names: Vec<String> = ctx.blocks[first..]
        .iter()
        .map(|(b, _, _)| b.name.clone())
        .collect();
    if let Some(s) = ctx.cond.subs.iter_mut().rev().find(|s| s.name == full) {
        s.members = names
            .into_iter()
            .filter(|n| Some(n) != s.enable.as_ref() && Some(n) != s.trigger.as_ref())
            .collect();
    }
}

/// Whether `block` (a full name) is directly inside a conditional subsystem.
pub(super) fn in_conditional(ctx: &Ctx<'_>, block: &str) -> bool {
    block
        .rsplit_once('/')
        .is_some_and(|(parent, _)| ctx.cond.subs.iter().any(|s| s.name == parent))
}

/// Reads an Outport's `initial` and `when_disabled` (only an Outport of a conditional subsystem has
/// them): records them, or a diagnostic.
pub(super) fn outport_settings(ctx: &mut Ctx<'_>, fb: &FlatBlock, params: &Params) {
    let given = params.get("initial").is_some() || params.get("when_disabled").is_some();
    let conditional = in_conditional(ctx, &fb.name);
    let initial = params.vector_or("initial", &[0.0]);
    let reset = params.choice("when_disabled", &["held", "reset"], "held");
    let (initial, reset) = match (initial, reset) {
        (Ok(i), Ok(r)) => (i, r == "reset"),
        (Err(e), _) | (_, Err(e)) => {
            ctx.diags.push(
                Diagnostic::new(fb.origin.0, e.span.unwrap_or(fb.origin.1), e.to_string())
                    .block(&fb.name),
            );
            return;
        }
    };
    if given && !conditional {
        ctx.diags.push(
            Diagnostic::new(
                fb.origin.0,
                fb.origin.1,
                "`initial` and `when_disabled` apply only to an Outport of an enabled or triggered subsystem (one with an EnablePort or TriggerPort)",
            )
            .block(&fb.name),
        );
        return;
    }
    if initial.is_empty() || initial.iter().any(|v| !v.is_finite()) {
        ctx.diags.push(
            Diagnostic::new(
                fb.origin.0,
                params.span("initial").unwrap_or(fb.origin.1),
                "`initial` must be finite numbers",
            )
            .block(&fb.name),
        );
        return;
    }
    if conditional {
        ctx.cond.outputs.insert(fb.name.clone(), (initial, reset));
    }
}

/// An enable or trigger port: reads the control signal (the engine reads it at every major time) and
/// has a zero-crossing function per element on it, so the solver lands on the signal's crossings.
#[derive(Debug)]
struct ControlPort {
    dir: ZcDirection,
}

impl Block for ControlPort {
    fn interface(&self) -> Interface {
        Interface::new(vec![PortDecl::input("u", Width::Inherited, false)], vec![])
            .sample_time(glide_core::SampleTime::Continuous)
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![]).zero_crossings(vec![self.dir; w[0]]))
    }

    fn outputs(&self, _cx: &Cx<'_>, _y: &mut Outputs<'_>) -> Result<(), BlockError> {
        Ok(())
    }

    fn zero_crossings(&self, cx: &Cx<'_>, z: &mut [f64]) {
        z.copy_from_slice(cx.input(0));
    }
}

/// Builds an `EnablePort` (`states: "held" | "reset"`) or a `TriggerPort` (`edge: "rising" | "falling" |
/// "either"`), recording its setting.
pub(super) fn control_block(
    ctx: &mut Ctx<'_>,
    fb: &FlatBlock,
    params: &Params,
) -> Option<Box<dyn Block>> {
    let enable = fb.type_name == ENABLE_PORT;
    let (key, choices, default): (&str, &[&str], &str) = if enable {
        ("states", &["held", "reset"], "held")
    } else {
        ("edge", &["rising", "falling", "either"], "rising")
    };
    let v = match params.choice(key, choices, default) {
        Ok(v) => v,
        Err(e) => {
            ctx.diags.push(
                Diagnostic::new(fb.origin.0, e.span.unwrap_or(fb.origin.1), e.to_string())
                    .block(&fb.name),
            );
            return None;
        }
    };
    for (p, span) in params.unused() {
        ctx.diags.push(
            Diagnostic::new(
                fb.origin.0,
                span,
                format!(
                    "{} has no parameter `{p}`; its parameters: {key}",
                    fb.type_name
                ),
            )
            .block(&fb.name),
        );
    }
    let dir = if enable {
        ctx.cond.reset_states.insert(fb.name.clone(), v == "reset");
        ZcDirection::Either
    } else {
        let (edge, dir) = match v {
            "falling" => (Edge::Falling, ZcDirection::Falling),
            "either" => (Edge::Either, ZcDirection::Either),
            _ => (Edge::Rising, ZcDirection::Rising),
        };
        ctx.cond.edges.insert(fb.name.clone(), edge);
        dir
    };
    Some(Box::new(ControlPort { dir }))
}

/// The conditional groups, once every block is built.
pub(super) fn groups(ctx: &Ctx<'_>) -> Vec<Conditional> {
    let p = &ctx.cond;
    p.subs
        .iter()
        .map(|s| Conditional {
            name: s.name.clone(),
            members: s.members.clone(),
            enable: s.enable.clone(),
            trigger: s.trigger.clone().map(|t| {
                let e = p.edges.get(&t).copied().unwrap_or(Edge::Rising);
                (t, e)
            }),
            reset_states: s
                .enable
                .as_ref()
                .and_then(|e| p.reset_states.get(e).copied())
                .unwrap_or(false),
            outputs: s
                .outports
                .iter()
                .map(|o| {
                    let (initial, reset) = p.outputs.get(o).cloned().unwrap_or((vec![0.0], false));
                    CondOutput {
                        block: o.clone(),
                        initial,
                        reset,
                    }
                })
                .collect(),
        })
        .collect()
}

/// Documentation of `EnablePort` (`enable: true`) or `TriggerPort`.
pub(super) fn control_doc(enable: bool) -> BlockDoc {
    use glide_core::{ParamDoc, PortDoc};
    BlockDoc {
        category: "Structure",
        summary: if enable {
            "Makes its subsystem file an enabled subsystem: its blocks run while the signal at this port \
             is positive (any element), and hold while it is not. The block's name is the subsystem's \
             port name."
        } else {
            "Makes its subsystem file a triggered subsystem: its blocks run once at each edge of the signal \
             at this port (any element), and hold in between; with an EnablePort too, only while enabled. \
             Its blocks must inherit their sample time and have no continuous states. The block's name is \
             the subsystem's port name."
        },
        params: vec![if enable {
            ParamDoc {
                name: "states",
                kind: "string",
                default: "\"held\"",
                units: "",
                meaning: "on enabling, \"held\" keeps the states, \"reset\" sets them to their initial values",
                tunable: false,
                check: Check::Any,
            }
        } else {
            ParamDoc {
                name: "edge",
                kind: "string",
                default: "\"rising\"",
                units: "",
                meaning: "\"rising\", \"falling\" or \"either\"",
                tunable: false,
                check: Check::Any,
            }
        }],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: if enable {
                "the enable signal"
            } else {
                "the trigger signal"
            },
        }],
        outputs: vec![],
        sample_time: "continuous (a zero crossing on the signal)",
        feedthrough: "no",
        other_tunables: "",
    }
}
