//! Conditional execution: enabled and triggered groups of blocks (Simulink's enabled, triggered and
//! enabled-and-triggered subsystems) as a front end declares them ([`Conditional`]), resolved to block
//! indices and checked: proper nesting, control blocks outside their group, triggered groups without
//! continuous states or sample times of their own, output initial values of the right width.

use std::collections::HashMap;

use crate::block::{Interface, Layout};
use crate::error::{CompileError, CompileErrorKind as K, Subject};
use crate::sample::SampleTime;

/// Which change of a trigger signal executes a triggered group, as Simulink's Trigger port counts them:
/// a rise goes from negative to zero or positive, or from zero to positive (not counting again a rise
/// that stopped at zero); a fall likewise downwards.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edge {
    /// A rising edge.
    Rising,
    /// A falling edge.
    Falling,
    /// Either.
    Either,
}

/// An output of a conditional group: a block of the group whose output is the group's output (a
/// subsystem's `Outport`), its value before the group first runs, and whether a disable sets it back to
/// that value (`reset`) rather than holding the last value.
#[derive(Clone, Debug, PartialEq)]
pub struct CondOutput {
    /// The block's name.
    pub block: String,
    /// Its output before the group first runs (one value, or one per element).
    pub initial: Vec<f64>,
    /// Whether disabling the group resets the output to `initial` (otherwise it holds).
    pub reset: bool,
}

/// A group of blocks executed on a condition: while an enable signal is positive (an enabled group),
/// once at each edge of a trigger signal (a triggered group), or at each edge while enabled (both).
/// The enable and trigger signals are the first input of a control block outside the group (a
/// subsystem's `EnablePort` or `TriggerPort`). While disabled, the members are not evaluated, their
/// continuous states are frozen and their discrete states held; on enabling, `reset_states` sets every
/// member's states back to their initial values. A triggered group's members run at its triggers only,
/// so they may have no continuous states and must inherit their sample time.
#[derive(Clone, Debug, PartialEq)]
pub struct Conditional {
    /// The group's name, for messages (a subsystem's name).
    pub name: String,
    /// The member blocks' names.
    pub members: Vec<String>,
    /// The block whose first input is the enable signal (enabled while any element is positive).
    pub enable: Option<String>,
    /// The block whose first input is the trigger signal, and the edge that triggers.
    pub trigger: Option<(String, Edge)>,
    /// Whether enabling sets the members' states back to their initial values (otherwise they hold).
    pub reset_states: bool,
    /// The group's outputs.
    pub outputs: Vec<CondOutput>,
}

/// A conditional group resolved to block indices.
#[derive(Clone, Debug)]
pub(crate) struct CondGroup {
    pub name: String,
    pub members: Vec<usize>,
    pub enable: Option<usize>,
    pub trigger: Option<(usize, Edge)>,
    pub reset_states: bool,
    /// `(block, initial value per element, reset on disable)`.
    pub outputs: Vec<(usize, Vec<f64>, bool)>,
    /// The innermost group containing this one.
    pub parent: Option<usize>,
    /// For a triggered group, the index of its rate among the model's hit flags.
    pub rate: Option<usize>,
    /// Where this group's trigger elements' previous values live in the context.
    pub trig_at: usize,
}

/// The groups resolved, ordered outermost first, and per block its innermost group.
pub(super) struct Resolved {
    pub groups: Vec<CondGroup>,
    pub of_block: Vec<Option<usize>>,
}

/// Resolves every group's block names, orders the groups outermost first and checks their nesting; `None`
/// with the errors pushed if a name is unknown or two groups overlap without one containing the other.
pub(super) fn resolve(
    conds: &[Conditional],
    by_name: &HashMap<&str, usize>,
    ifaces: &[Interface],
    n_blocks: usize,
    errs: &mut Vec<CompileError>,
) -> Option<Resolved> {
    let n0 = errs.len();
    let mut groups: Vec<CondGroup> = Vec::with_capacity(conds.len());
    for c in conds {
        let mut find = |name: &str, what: &str| -> Option<usize> {
            let b = by_name.get(name).copied();
            if b.is_none() {
                errs.push(CompileError::new(
                    K::Conditional,
                    Subject::Diagram,
                    format!(
                        "conditional subsystem `{}`: no {what} block `{name}`",
                        c.name
                    ),
                ));
            }
            b
        };
        let members: Vec<Option<usize>> = c.members.iter().map(|m| find(m, "member")).collect();
        let enable = c.enable.as_deref().map(|e| find(e, "enable"));
        let trigger = c.trigger.as_ref().map(|(t, e)| (find(t, "trigger"), *e));
        let outputs: Vec<_> = c
            .outputs
            .iter()
            .map(|o| (find(&o.block, "output"), o.initial.clone(), o.reset))
            .collect();
        let (Some(members), Some(enable), Some(trigger), Some(outputs)) = (
            members.into_iter().collect::<Option<Vec<_>>>(),
            enable.map_or(Some(None), |e| e.map(Some)),
            trigger.map_or(Some(None), |(t, e)| t.map(|t| Some((t, e)))),
            outputs
                .into_iter()
                .map(|(b, i, r)| b.map(|b| (b, i, r)))
                .collect::<Option<Vec<_>>>(),
        ) else {
            continue;
        };
        groups.push(CondGroup {
            name: c.name.clone(),
            members,
            enable,
            trigger,
            reset_states: c.reset_states,
            outputs,
            parent: None,
            rate: None,
            trig_at: 0,
        });
    }
    if errs.len() > n0 {
        return None;
    }
    // Outermost first: a group containing another has more members.
    groups.sort_by_key(|g| std::cmp::Reverse(g.members.len()));
    let mut of_block: Vec<Option<usize>> = vec![None; n_blocks];
    let mut sets: Vec<Vec<bool>> = Vec::with_capacity(groups.len());
    let group_names: Vec<String> = groups.iter().map(|g| g.name.clone()).collect();
    for (gi, g) in groups.iter_mut().enumerate() {
        let mut set = vec![false; n_blocks];
        for &b in &g.members {
            set[b] = true;
        }
        let err = |errs: &mut Vec<CompileError>, b: usize, m: String| {
            errs.push(CompileError::new(K::Conditional, Subject::Block(b), m));
        };
        if g.enable.is_none() && g.trigger.is_none() {
            err(
                errs,
                g.members.first().copied().unwrap_or(0),
                format!(
                    "conditional subsystem `{}` has neither an enable nor a trigger",
                    g.name
                ),
            );
        }
        for c in g.enable.iter().chain(g.trigger.iter().map(|t| &t.0)) {
            if set[*c] {
                err(
                    errs,
                    *c,
                    format!(
                        "the control block of conditional subsystem `{}` cannot be one of its members",
                        g.name
                    ),
                );
            }
            if ifaces[*c].inputs.is_empty() {
                err(
                    errs,
                    *c,
                    format!(
                        "the control block of conditional subsystem `{}` has no input to read",
                        g.name
                    ),
                );
            }
        }
        for (o, _, _) in &g.outputs {
            if !set[*o] {
                err(
                    errs,
                    *o,
                    format!(
                        "output block of conditional subsystem `{}` is not one of its members",
                        g.name
                    ),
                );
            }
        }
        // The parent: the innermost earlier group containing every member (and the controls).
        let mut parent = None;
        for (pi, ps) in sets.iter().enumerate() {
            let inside = g.members.iter().filter(|&&b| ps[b]).count();
            if inside == g.members.len() {
                parent = Some(pi);
            } else if inside > 0 {
                let b = *g.members.iter().find(|&&b| ps[b]).unwrap_or(&0);
                err(
                    errs,
                    b,
                    format!(
                        "conditional subsystems `{}` and `{}` share blocks but neither contains the other",
                        group_names[pi], g.name
                    ),
                );
            }
        }
        g.parent = parent;
        for &b in &g.members {
            of_block[b] = Some(gi);
        }
        sets.push(set);
    }
    if errs.len() > n0 {
        return None;
    }
    Some(Resolved { groups, of_block })
}

/// Checks what needs the blocks' widths and layouts: a triggered group's members have no continuous states
/// and no sample time of their own; an output's initial value has one element or one per output element.
pub(super) fn check_layouts(
    r: &Resolved,
    names: &[String],
    ifaces: &[Interface],
    layouts: &[Layout],
    out_widths: &[Vec<Option<usize>>],
    errs: &mut Vec<CompileError>,
) {
    for g in &r.groups {
        if g.trigger.is_some() {
            for &b in &g.members {
                if layouts[b].n_continuous() > 0 {
                    errs.push(CompileError::new(
                        K::Conditional,
                        Subject::Block(b),
                        format!(
                            "block `{}` has continuous states, but triggered subsystem `{}` runs only at its triggers",
                            names[b], g.name
                        ),
                    ));
                }
                let st = ifaces[b].sample_time;
                if !matches!(st, SampleTime::Inherited | SampleTime::Constant) {
                    errs.push(CompileError::new(
                        K::Conditional,
                        Subject::Block(b),
                        format!(
                            "block `{}` has sample time {st}, but a block of triggered subsystem `{}` runs at its triggers: give it sample_time -1 (inherited)",
                            names[b], g.name
                        ),
                    ));
                }
            }
        }
        for (b, init, _) in &g.outputs {
            let w: usize = out_widths[*b].iter().map(|w| w.unwrap_or(0)).sum();
            if init.len() != 1 && init.len() != w {
                errs.push(CompileError::new(
                    K::Conditional,
                    Subject::Block(*b),
                    format!(
                        "the initial output of `{}` has {} values for a signal of width {w}",
                        names[*b],
                        init.len()
                    ),
                ));
            }
        }
    }
}

/// Installs the groups in the compiled model: each block's innermost group, the merging blocks' source
/// groups, the triggered groups' hit flags after the periodic rates' and their trigger values' places.
pub(super) fn install(
    model: &mut crate::model::Model,
    mut groups: Vec<CondGroup>,
    of_block: &[Option<usize>],
    links: &[super::Resolved],
    n_trig: usize,
) {
    use crate::model::NO_COND;
    let tag = |g: Option<usize>| g.map_or(NO_COND, |g| g as u32);
    for s in &mut model.slots {
        s.cond = tag(of_block[s.index]);
        if s.iface.merges {
            let mut ins = vec![NO_COND; s.pins.len()];
            for l in links.iter().filter(|l| l.dst == s.index) {
                ins[l.dst_port] = tag(of_block[l.src]);
            }
            s.in_conds = ins.into();
        }
    }
    // Members in execution order, so a reset initialises them as a run's start does.
    let mut pos = vec![0; model.slots.len()];
    for (i, &b) in model.order.iter().enumerate() {
        pos[b] = i;
    }
    let mut at = 0;
    for g in &mut groups {
        g.members.sort_by_key(|&b| pos[b]);
        if let Some((b, _)) = g.trigger {
            g.trig_at = at;
            at += model.slots[b].input_widths.first().copied().unwrap_or(0);
        }
    }
    model.trig_width = at;
    model.n_hits = model.rates.len() + n_trig;
    model.conds = groups;
}
