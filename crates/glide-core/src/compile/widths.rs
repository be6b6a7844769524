//! Width propagation: every input's width from the outputs that feed it, every block configured once its
//! input widths are known, feedback loops entered by a block that can assume its input widths (verified
//! once the real widths are known).

use super::order::dataflow_order;
use super::{DiagramBuilder, Endpoint, Wiring};
use crate::block::{Interface, Layout, Width};
use crate::error::{CompileError, CompileErrorKind as K, Subject};

/// The widths found: per block, each output's and each input's width, and the block's layout.
pub(super) struct Widths {
    /// Per block, per output port.
    pub out: Vec<Vec<Option<usize>>>,
    /// Per block, per input port.
    pub inputs: Vec<Vec<Option<usize>>>,
    /// Per block, what `Block::configure` gave for its input widths.
    pub layouts: Vec<Layout>,
}

/// Propagates widths through the wiring and configures every block; `None` (with the errors pushed) if a
/// width conflicts, a block refuses its widths or a loop leaves widths undetermined.
pub(super) fn propagate(
    d: &DiagramBuilder,
    ifaces: &[Interface],
    wiring: &Wiring,
    errs: &mut Vec<CompileError>,
) -> Option<Widths> {
    let n = ifaces.len();
    let mut p = Propagation {
        d,
        ifaces,
        wiring,
        out_w: ifaces
            .iter()
            .map(|f| {
                f.outputs
                    .iter()
                    .map(|p| match p.width {
                        Width::Fixed(w) => Some(w),
                        Width::Inherited => None,
                    })
                    .collect()
            })
            .collect(),
        in_w: ifaces.iter().map(|f| vec![None; f.inputs.len()]).collect(),
        layouts: (0..n).map(|_| None).collect(),
        failed: vec![false; n],
        assumed: vec![None; n],
        errs,
    };
    // Blocks in dataflow order (sources first; a feedback loop is entered at its lowest index), and each
    // block's inputs then its configuration in one visit: a chain resolves in one pass, not one pass per
    // block.
    let order = dataflow_order(n, wiring.links.iter().map(|r| (r.src, r.dst)));
    loop {
        let mut progress = false;
        for &b in &order {
            for port in 0..ifaces[b].inputs.len() {
                progress |= p.input_width(b, port);
            }
            progress |= p.configure(b);
        }
        // A feedback loop leaves widths undetermined: let the first block that can assume its input widths
        // do so (verified below), then go on propagating.
        if !progress && !p.assume_one() {
            break;
        }
    }
    p.verify_assumed();
    p.report_unresolved();
    if !p.errs.is_empty() {
        return None;
    }
    Some(Widths {
        out: p.out_w,
        inputs: p.in_w,
        layouts: p
            .layouts
            .into_iter()
            .map(Option::unwrap_or_default)
            .collect(),
    })
}

/// The state of width propagation, borrowed by each of its steps.
struct Propagation<'a> {
    d: &'a DiagramBuilder,
    ifaces: &'a [Interface],
    wiring: &'a Wiring,
    out_w: Vec<Vec<Option<usize>>>,
    in_w: Vec<Vec<Option<usize>>>,
    layouts: Vec<Option<Layout>>,
    /// Blocks with an error already reported: not configured, not reported again.
    failed: Vec<bool>,
    /// The input widths a block assumed to enter a feedback loop.
    assumed: Vec<Option<Vec<usize>>>,
    errs: &'a mut Vec<CompileError>,
}

impl Propagation<'_> {
    /// The destination end of resolved connection `ri`.
    fn dst_end(&self, ri: usize) -> &Endpoint {
        &self.d.links[self.wiring.links[ri].link].1
    }

    /// Sets input `port` of block `b` from the outputs feeding it, once all of them are known, checking
    /// element ranges, coverage and a fixed width; whether it was set now.
    fn input_width(&mut self, b: usize, port: usize) -> bool {
        if self.in_w[b][port].is_some() {
            return false;
        }
        let list = &self.wiring.feeds[b][port];
        let mut total = 0;
        let mut max_end = 0;
        for &ri in list {
            let r = &self.wiring.links[ri];
            let (se, de) = (&self.d.links[r.link].0, &self.d.links[r.link].1);
            let Some(sw) = self.out_w[r.src][r.src_port] else {
                return false;
            };
            let w = match se.range {
                Some((a, bnd)) => {
                    if bnd > sw {
                        self.errs.push(CompileError::new(
                            K::BadConnection,
                            Subject::Link(r.link),
                            format!(
                                "`{se}` selects elements {a}..{bnd} but `{}` has width {sw}",
                                Endpoint {
                                    range: None,
                                    ..se.clone()
                                }
                            ),
                        ));
                        self.failed[b] = true;
                    }
                    bnd - a
                }
                None => sw,
            };
            if let Some((a, bnd)) = de.range {
                if bnd - a != w {
                    self.errs.push(CompileError::new(
                        K::WidthMismatch,
                        Subject::Link(r.link),
                        format!(
                            "width mismatch: `{se}` has width {w} but `{de}` selects {} element(s)",
                            bnd - a
                        ),
                    ));
                    self.failed[b] = true;
                }
                max_end = max_end.max(bnd);
            }
            total += w;
        }
        let whole = list.len() == 1 && self.dst_end(list[0]).range.is_none();
        let width = if whole {
            total
        } else {
            match self.ifaces[b].inputs[port].width {
                Width::Fixed(w) => w,
                Width::Inherited => max_end,
            }
        };
        if !whole {
            self.check_coverage(b, port, width);
        }
        if let Width::Fixed(w) = self.ifaces[b].inputs[port].width
            && w != width
            && !self.failed[b]
        {
            let mut e = CompileError::new(
                K::WidthMismatch,
                Subject::Link(self.wiring.links[list[0]].link),
                format!(
                    "width mismatch: input `{}.{}` has width {w} but is driven by a signal of width {width}",
                    self.d.blocks[b].0, self.ifaces[b].inputs[port].name
                ),
            );
            e.related.push(Subject::Block(b));
            self.errs.push(e);
            self.failed[b] = true;
        }
        self.in_w[b][port] = Some(width);
        true
    }

    /// Checks that the element-wise connections into input `port` of block `b` (of `width` elements) stay
    /// inside it and cover each element exactly once.
    fn check_coverage(&mut self, b: usize, port: usize, width: usize) {
        let mut cover = vec![0u32; width];
        for &ri in &self.wiring.feeds[b][port] {
            let link = self.wiring.links[ri].link;
            if let Some((a, bnd)) = self.d.links[link].1.range {
                for c in cover.iter_mut().take(bnd.min(width)).skip(a) {
                    *c += 1;
                }
                if bnd > width {
                    self.errs.push(CompileError::new(
                        K::BadConnection,
                        Subject::Link(link),
                        format!(
                            "`{}` is outside the port's width {width}",
                            self.d.links[link].1
                        ),
                    ));
                    self.failed[b] = true;
                }
            }
        }
        let bname = &self.d.blocks[b].0;
        let pname = &self.ifaces[b].inputs[port].name;
        if let Some(i) = cover.iter().position(|&c| c == 0) {
            self.errs.push(CompileError::new(
                K::Unconnected,
                Subject::Block(b),
                format!("element {i} of input `{bname}.{pname}` (width {width}) is not connected"),
            ));
            self.failed[b] = true;
        }
        if let Some(i) = cover.iter().position(|&c| c > 1) {
            self.errs.push(CompileError::new(
                K::Unconnected,
                Subject::Block(b),
                format!("element {i} of input `{bname}.{pname}` is connected more than once"),
            ));
            self.failed[b] = true;
        }
    }

    /// Configures block `b` once all its input widths are known, checking its output widths against the
    /// declared ones; whether it was configured now.
    fn configure(&mut self, b: usize) -> bool {
        if self.layouts[b].is_some() || self.failed[b] || self.in_w[b].iter().any(Option::is_none) {
            return false;
        }
        let widths: Vec<usize> = self.in_w[b].iter().map(|w| w.unwrap_or(0)).collect();
        let name = &self.d.blocks[b].0;
        let l = match self.d.blocks[b].1.configure(&widths) {
            Ok(l) => l,
            Err(m) => {
                self.refuse(b, m);
                return false;
            }
        };
        let outputs = &self.ifaces[b].outputs;
        if l.outputs.len() != outputs.len() {
            self.errs.push(CompileError::new(
                K::Configure,
                Subject::Block(b),
                format!(
                    "block `{name}` reported {} output widths for {} outputs",
                    l.outputs.len(),
                    outputs.len()
                ),
            ));
            self.failed[b] = true;
            return false;
        }
        for (p, &w) in l.outputs.iter().enumerate() {
            if let Some(fixed) = self.out_w[b][p]
                && fixed != w
            {
                self.errs.push(CompileError::new(
                    K::WidthMismatch,
                    Subject::Block(b),
                    format!(
                        "block `{name}` output `{}` is declared with width {fixed} but its inputs make it {w}",
                        outputs[p].name
                    ),
                ));
                self.failed[b] = true;
            }
            self.out_w[b][p] = Some(w);
        }
        self.layouts[b] = Some(l);
        true
    }

    /// Lets the first unconfigured block that can assume its input widths be configured with them; whether
    /// one was found.
    fn assume_one(&mut self) -> bool {
        let pick = (0..self.ifaces.len()).find_map(|b| {
            if self.layouts[b].is_some() || self.failed[b] {
                return None;
            }
            self.d.blocks[b]
                .1
                .assumed_input_widths(&self.in_w[b])
                .map(|w| (b, w))
        });
        let Some((b, w)) = pick else { return false };
        match self.d.blocks[b].1.configure(&w) {
            Ok(l) => {
                for (p, &ow) in l.outputs.iter().enumerate() {
                    if self.out_w[b][p].is_none() {
                        self.out_w[b][p] = Some(ow);
                    }
                }
                self.layouts[b] = Some(l);
                self.assumed[b] = Some(w);
            }
            Err(m) => self.refuse(b, m),
        }
        true
    }

    /// Requires every block configured with assumed widths to give the same layout with the real ones.
    fn verify_assumed(&mut self) {
        for b in 0..self.ifaces.len() {
            let Some(w) = &self.assumed[b] else { continue };
            if self.failed[b] || self.in_w[b].iter().any(Option::is_none) {
                continue;
            }
            let actual: Vec<usize> = self.in_w[b].iter().map(|x| x.unwrap_or(0)).collect();
            match self.d.blocks[b].1.configure(&actual) {
                Ok(l) if Some(&l) == self.layouts[b].as_ref() => {}
                Ok(_) => {
                    self.errs.push(CompileError::new(
                        K::WidthMismatch,
                        Subject::Block(b),
                        format!(
                            "width mismatch in a feedback loop: block `{}` assumed input widths {w:?} (from its parameters) but its inputs have widths {actual:?}; make its initial condition as wide as its input",
                            self.d.blocks[b].0
                        ),
                    ));
                    self.failed[b] = true;
                }
                Err(m) => self.refuse(b, m),
            }
        }
    }

    /// One error naming every block whose widths stayed undetermined (they depend on each other).
    fn report_unresolved(&mut self) {
        let unresolved: Vec<usize> = (0..self.ifaces.len())
            .filter(|&b| self.layouts[b].is_none() && !self.failed[b])
            .collect();
        if unresolved.is_empty() {
            return;
        }
        let names: Vec<&str> = unresolved
            .iter()
            .map(|&b| self.d.blocks[b].0.as_str())
            .collect();
        let mut e = CompileError::new(
            K::UnresolvedWidth,
            Subject::Block(unresolved[0]),
            format!(
                "cannot determine the signal widths of {}: they depend on each other in a loop; give one of them an explicit width (e.g. an initial condition of the right length)",
                names.join(", ")
            ),
        );
        e.related = unresolved.iter().map(|&b| Subject::Block(b)).collect();
        self.errs.push(e);
    }

    /// Reports block `b`'s refusal of its input widths.
    fn refuse(&mut self, b: usize, m: String) {
        self.errs.push(CompileError::new(
            K::Configure,
            Subject::Block(b),
            format!("block `{}`: {m}", self.d.blocks[b].0),
        ));
        self.failed[b] = true;
    }
}
