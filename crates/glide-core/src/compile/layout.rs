//! Buffer layout and the logging plan: where every block's outputs, inputs, states, work and parameters
//! live in a context's buffers, how each input is read (in place, or gathered), and which signal values
//! the recording keeps.

use super::widths::Widths;
use super::{Endpoint, Resolved, Wiring};
use crate::block::{Block, Interface};
use crate::error::{CompileError, CompileErrorKind as K, Subject};
use crate::model::{Gather, OwnLog, Pin, Rate, Slot};

/// The laid-out blocks and the sizes of the buffers they index.
pub(super) struct Buffers {
    pub slots: Vec<Slot>,
    /// Per block, its ranges in this table: input offsets, output offsets, parameter offsets.
    pub offsets: Vec<usize>,
    /// Every gathered input's copies from the signal buffer, blocks' ranges in order.
    pub gathers: Vec<Gather>,
    /// Per block, each output port's offset from the block's first output (and the end).
    pub port_offsets: Vec<Vec<usize>>,
    /// The initial parameter values, blocks in order.
    pub params: Vec<f64>,
    pub zc_dirs: Vec<crate::block::ZcDirection>,
    /// Signal values, gathered input values, continuous states, discrete states, work, zero crossings.
    pub n_y: usize,
    pub n_u: usize,
    pub n_x: usize,
    pub n_xd: usize,
    pub n_work: usize,
    pub n_zc: usize,
    /// The largest state or work size of one block (the scratch copies handed to callbacks).
    pub max_local: usize,
}

/// Lays out every block's buffers in block order, consuming the blocks into slots: outputs contiguous per
/// block, an input fed by one contiguous source read in place, others gathered into the input buffer.
pub(super) fn lay_out(
    blocks: Vec<(String, Box<dyn Block>)>,
    ifaces: Vec<Interface>,
    widths: Widths,
    wiring: &Wiring,
    ends: &[(Endpoint, Endpoint)],
    rates: &[Rate],
) -> Buffers {
    let Widths {
        out: out_w,
        inputs: in_w,
        layouts,
    } = widths;
    let n = blocks.len();
    // Each block's first signal value, and its ports' offsets from there.
    let mut y_base = Vec::with_capacity(n);
    let mut port_offsets: Vec<Vec<usize>> = Vec::with_capacity(n);
    let mut n_y = 0;
    for l in &layouts {
        y_base.push(n_y);
        let mut o = vec![0];
        for &w in &l.outputs {
            o.push(o.last().copied().unwrap_or(0) + w);
        }
        n_y += o.last().copied().unwrap_or(0);
        port_offsets.push(o);
    }
    let mut buf = Buffers {
        slots: Vec::with_capacity(n),
        offsets: Vec::new(),
        gathers: Vec::new(),
        port_offsets: Vec::new(),
        params: Vec::new(),
        zc_dirs: Vec::new(),
        n_y,
        n_u: 0,
        n_x: 0,
        n_xd: 0,
        n_work: 0,
        n_zc: 0,
        max_local: 0,
    };
    let signal = |src: usize, port: usize, a: usize| y_base[src] + port_offsets[src][port] + a;
    for (b, ((name, block), (iface, layout))) in blocks
        .into_iter()
        .zip(ifaces.into_iter().zip(layouts))
        .enumerate()
    {
        let input_widths: Vec<usize> = in_w[b].iter().map(|w| w.unwrap_or(0)).collect();
        let u_start = buf.n_u;
        let in_off_start = buf.offsets.len();
        buf.offsets.push(0);
        let mut acc = 0;
        let g_start = buf.gathers.len();
        let mut direct: Vec<Option<(usize, usize)>> = vec![None; input_widths.len()];
        for (p, &w) in input_widths.iter().enumerate() {
            let mut list: Vec<&Resolved> = wiring.feeds[b][p]
                .iter()
                .map(|&ri| &wiring.links[ri])
                .collect();
            list.sort_by_key(|r| ends[r.link].1.range.map_or(0, |r| r.0));
            let source_range = |r: &Resolved| {
                ends[r.link]
                    .0
                    .range
                    .unwrap_or((0, out_w[r.src][r.src_port].unwrap_or(0)))
            };
            // A port fed by one contiguous source is read in place from the signal buffer.
            // (Not from the block's own outputs: they are being written while it reads its inputs.)
            if let [r] = list.as_slice()
                && r.src != b
                && ends[r.link].1.range.is_none()
            {
                let (sa, sb) = source_range(r);
                let a = signal(r.src, r.src_port, sa);
                direct[p] = Some((a, a + sb - sa));
                acc += w;
                buf.offsets.push(acc);
                continue;
            }
            for r in list {
                let (sa, sb) = source_range(r);
                let c = Gather {
                    dst: u_start + acc + ends[r.link].1.range.map_or(0, |r| r.0),
                    src: signal(r.src, r.src_port, sa),
                    len: sb - sa,
                };
                // Consecutive copies of one block merge into one.
                let n_here = buf.gathers.len() - g_start;
                match buf.gathers.last_mut() {
                    Some(last)
                        if n_here > 0
                            && last.dst + last.len == c.dst
                            && last.src + last.len == c.src =>
                    {
                        last.len += c.len
                    }
                    _ => buf.gathers.push(c),
                }
            }
            acc += w;
            buf.offsets.push(acc);
        }
        buf.n_u += acc;
        let y_off_start = buf.offsets.len();
        buf.offsets.extend_from_slice(&port_offsets[b]);
        let p_start = buf.params.len();
        let p_off_start = buf.offsets.len();
        buf.offsets.push(0);
        for d in &iface.params {
            buf.params.extend_from_slice(&d.value);
            buf.offsets.push(buf.params.len() - p_start);
        }
        let np = buf.params.len();
        let (cx, cd, cw, cz) = (
            layout.n_continuous(),
            layout.n_discrete(),
            layout.work,
            layout.zero_crossings.len(),
        );
        buf.max_local = buf.max_local.max(cx).max(cd).max(cw);
        buf.zc_dirs.extend_from_slice(&layout.zero_crossings);
        let y = y_base[b]..y_base[b] + port_offsets[b].last().copied().unwrap_or(0);
        // Taken at its word only where nothing else could move the outputs.
        let time_only = iface.time_only && iface.inputs.is_empty() && cx == 0 && cd == 0 && cw == 0;
        let offsets = &buf.offsets;
        let pins = (in_off_start..y_off_start - 1)
            .zip(&direct)
            .map(|(k, d)| match d {
                Some((a, e)) => Pin {
                    direct: true,
                    a: *a,
                    b: *e,
                },
                None => Pin {
                    direct: false,
                    a: u_start + offsets[k],
                    b: u_start + offsets[k + 1],
                },
            })
            .collect();
        let pars = (p_off_start..offsets.len() - 1)
            .map(|k| (p_start + offsets[k], p_start + offsets[k + 1]))
            .collect();
        buf.slots.push(Slot {
            index: b,
            name,
            block,
            iface,
            time_only,
            stage_full: false,
            rate: rates[b],
            cond: crate::model::NO_COND,
            in_conds: Box::default(),
            out_ports: port_offsets[b].windows(2).map(|w| (w[0], w[1])).collect(),
            // Set once every block's inputs are known (`plans::mark_read_ports`).
            stage_ports: Box::default(),
            read_ports: Box::default(),
            pins,
            pars,
            y,
            y_off: y_off_start..p_off_start,
            p: p_start..np,
            p_off: p_off_start..offsets.len(),
            x: buf.n_x..buf.n_x + cx,
            xd: buf.n_xd..buf.n_xd + cd,
            work: buf.n_work..buf.n_work + cw,
            zc: buf.n_zc..buf.n_zc + cz,
            gather: g_start..buf.gathers.len(),
            kout: None,
            kder: None,
            input_widths,
            layout,
        });
        buf.n_x += cx;
        buf.n_xd += cd;
        buf.n_work += cw;
        buf.n_zc += cz;
    }
    buf.port_offsets = port_offsets;
    buf
}

/// What the recording keeps: the grid table's columns (names, signal values, groups by sink or `log`), and
/// the tables of sinks logged at their own interval.
pub(super) struct LogPlan {
    pub names: Vec<String>,
    pub src: Vec<usize>,
    pub groups: Vec<(String, Option<usize>, std::ops::Range<usize>)>,
    pub own: Vec<OwnLog>,
}

/// The logging plan: each sink's logged inputs (its feeds in the order of their element ranges), then the
/// diagram's logged signals; an element range past a signal's width is an error.
pub(super) fn logging_plan(
    buf: &Buffers,
    wiring: &Wiring,
    ends: &[(Endpoint, Endpoint)],
    logs: &[Endpoint],
    out_w: &[Vec<Option<usize>>],
    errs: &mut Vec<CompileError>,
) -> LogPlan {
    let slots = &buf.slots;
    let signal_name = |b: usize, p: usize, k: usize| {
        format!("{}.{}[{k}]", slots[b].name, slots[b].iface.outputs[p].name)
    };
    let signal = |b: usize, p: usize, k: usize| slots[b].y.start + buf.port_offsets[b][p] + k;
    let mut plan = LogPlan {
        names: Vec::new(),
        src: Vec::new(),
        groups: Vec::new(),
        own: Vec::new(),
    };
    for (b, s) in slots.iter().enumerate() {
        if !s.iface.logs_inputs {
            continue;
        }
        let (mut names, mut src) = (Vec::new(), Vec::new());
        for p in 0..s.iface.inputs.len() {
            let mut list: Vec<&Resolved> = wiring.feeds[b][p]
                .iter()
                .map(|&ri| &wiring.links[ri])
                .collect();
            list.sort_by_key(|r| ends[r.link].1.range.map_or(0, |r| r.0));
            for r in list {
                let (sa, sb) = ends[r.link]
                    .0
                    .range
                    .unwrap_or((0, out_w[r.src][r.src_port].unwrap_or(0)));
                for k in sa..sb {
                    names.push(signal_name(r.src, r.src_port, k));
                    src.push(signal(r.src, r.src_port, k));
                }
            }
        }
        match s.iface.log_interval {
            Some(interval) if interval > 0.0 && interval.is_finite() => plan.own.push(OwnLog {
                label: s.name.clone(),
                block: b,
                names,
                src,
                interval,
            }),
            _ => {
                let start = plan.names.len();
                plan.names.extend(names);
                plan.src.extend(src);
                plan.groups
                    .push((s.name.clone(), Some(b), start..plan.names.len()));
            }
        }
    }
    if !wiring.logs.is_empty() {
        let start = plan.names.len();
        for &(gi, (b, p)) in &wiring.logs {
            let w = out_w[b][p].unwrap_or(0);
            let (sa, sb) = logs[gi].range.unwrap_or((0, w));
            if sb > w {
                errs.push(CompileError::new(
                    K::BadConnection,
                    Subject::Log(gi),
                    format!(
                        "`{}` selects elements {sa}..{sb} but the signal has width {w}",
                        logs[gi]
                    ),
                ));
                continue;
            }
            for k in sa..sb {
                plan.names.push(signal_name(b, p, k));
                plan.src.push(signal(b, p, k));
            }
        }
        plan.groups
            .push(("log".to_string(), None, start..plan.names.len()));
    }
    plan
}
