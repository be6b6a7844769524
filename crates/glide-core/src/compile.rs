//! Building and compiling a diagram: connections, width propagation, sample-time resolution, execution order
//! by topological sort over direct-feedthrough edges, algebraic-loop detection, and buffer layout.

use std::fmt;

use petgraph::algo::{tarjan_scc, toposort};
use petgraph::graph::{DiGraph, NodeIndex};

use crate::block::{Block, Interface, Layout, Width};
use crate::error::{CompileError, CompileErrorKind as K, Subject};
use crate::kernel::{self, Affine, KernelBuilder, Kernels, Literals};
use crate::model::{Copy, Exec, Model, OwnLog, Pin, Rate, Slot, next_model_id};
use crate::sample::SampleTime;

/// One end of a connection: `block.port[range]`. The port may be omitted when the block has exactly one port
/// on that side; it may also be given by its 1-based number. The range selects elements `a..b` (`[i]` is
/// `i..i+1`, `[a:b]` is `a..b`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Endpoint {
    /// Block name.
    pub block: String,
    /// Port name or 1-based number; `None` for the block's only port.
    pub port: Option<String>,
    /// Element range.
    pub range: Option<(usize, usize)>,
}

impl Endpoint {
    /// Parses `block`, `block.port`, `block.port[i]` or `block.port[a:b]`.
    pub fn parse(s: &str) -> Result<Endpoint, String> {
        let s = s.trim();
        let (head, range) = match s.find('[') {
            Some(i) => {
                let rest = &s[i + 1..];
                let inner = rest
                    .strip_suffix(']')
                    .ok_or_else(|| format!("`{s}`: an element selection must end with `]`"))?;
                let num = |t: &str| {
                    t.trim()
                        .parse::<usize>()
                        .map_err(|_| format!("`{s}`: `{t}` is not an element index"))
                };
                let range = match inner.split_once(':') {
                    Some((a, b)) => {
                        let (a, b) = (num(a)?, num(b)?);
                        if b <= a {
                            return Err(format!("`{s}`: empty element range {a}:{b}"));
                        }
                        (a, b)
                    }
                    None => {
                        let a = num(inner)?;
                        (a, a + 1)
                    }
                };
                (&s[..i], Some(range))
            }
            None => (s, None),
        };
        let (block, port) = match head.split_once('.') {
            Some((b, p)) => (b, Some(p.to_string())),
            None => (head, None),
        };
        if block.is_empty() {
            return Err(format!("`{s}`: missing block name"));
        }
        if port.as_deref() == Some("") {
            return Err(format!("`{s}`: missing port name after `.`"));
        }
        Ok(Endpoint {
            block: block.to_string(),
            port,
            range,
        })
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.block)?;
        if let Some(p) = &self.port {
            write!(f, ".{p}")?;
        }
        match self.range {
            Some((a, b)) if b == a + 1 => write!(f, "[{a}]"),
            Some((a, b)) => write!(f, "[{a}:{b}]"),
            None => Ok(()),
        }
    }
}

/// Collects blocks, connections and logged signals; [`DiagramBuilder::compile`] turns them into a [`Model`].
#[derive(Debug, Default)]
pub struct DiagramBuilder {
    blocks: Vec<(String, Box<dyn Block>)>,
    links: Vec<(Endpoint, Endpoint)>,
    logs: Vec<Endpoint>,
    no_kernels: bool,
}

struct Resolved {
    src: usize,
    src_port: usize,
    dst: usize,
    dst_port: usize,
    link: usize,
}

impl DiagramBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        DiagramBuilder::default()
    }

    /// Adds a block; returns its index (the [`Subject::Block`] index in errors).
    pub fn add(&mut self, name: impl Into<String>, block: Box<dyn Block>) -> usize {
        self.blocks.push((name.into(), block));
        self.blocks.len() - 1
    }

    /// Connects an output to an input; returns the connection's index ([`Subject::Link`]).
    pub fn connect(&mut self, src: Endpoint, dst: Endpoint) -> usize {
        self.links.push((src, dst));
        self.links.len() - 1
    }

    /// Connects two endpoints given as text, e.g. `"gain.y"` → `"sum.in2"`.
    pub fn connect_str(&mut self, src: &str, dst: &str) -> Result<usize, String> {
        Ok(self.connect(Endpoint::parse(src)?, Endpoint::parse(dst)?))
    }

    /// Logs an output signal on the output grid; returns its index ([`Subject::Log`]).
    pub fn log(&mut self, signal: Endpoint) -> usize {
        self.logs.push(signal);
        self.logs.len() - 1
    }

    /// Whether blocks' inline kernels are used (default: yes). Off, every block is called through its
    /// [`Block`] methods; results are bitwise the same, only slower (a check on the kernels).
    pub fn inline_kernels(&mut self, on: bool) -> &mut Self {
        self.no_kernels = !on;
        self
    }

    /// Compiles the diagram, reporting every problem found.
    pub fn compile(self) -> Result<Model, Vec<CompileError>> {
        let mut errs = Vec::new();
        let n = self.blocks.len();
        let ifaces: Vec<Interface> = self.blocks.iter().map(|(_, b)| b.interface()).collect();

        // Names, each to its first block (a hash map: linear in the number of blocks and links).
        let mut by_name: std::collections::HashMap<&str, usize> =
            std::collections::HashMap::with_capacity(n);
        for i in 0..n {
            if let Some(&j) = by_name.get(self.blocks[i].0.as_str()) {
                let mut e = CompileError::new(
                    K::DuplicateName,
                    Subject::Block(i),
                    format!("duplicate block name `{}`", self.blocks[i].0),
                );
                e.related.push(Subject::Block(j));
                errs.push(e);
            } else {
                by_name.insert(self.blocks[i].0.as_str(), i);
            }
            if let Err(m) = ifaces[i].sample_time.validate() {
                errs.push(CompileError::new(
                    K::SampleTime,
                    Subject::Block(i),
                    format!("block `{}`: {m}", self.blocks[i].0),
                ));
            }
        }
        let find = |name: &str| by_name.get(name).copied();

        // Resolve endpoints.
        let mut res = Vec::new();
        for (li, (s, d)) in self.links.iter().enumerate() {
            let src = self.resolve(&ifaces, s, true, Subject::Link(li), &find);
            let dst = self.resolve(&ifaces, d, false, Subject::Link(li), &find);
            match (src, dst) {
                (Ok((sb, sp)), Ok((db, dp))) => res.push(Resolved {
                    src: sb,
                    src_port: sp,
                    dst: db,
                    dst_port: dp,
                    link: li,
                }),
                (a, b) => {
                    errs.extend(a.err());
                    errs.extend(b.err());
                }
            }
        }
        let mut logs = Vec::new();
        for (gi, e) in self.logs.iter().enumerate() {
            match self.resolve(&ifaces, e, true, Subject::Log(gi), &find) {
                Ok(r) => logs.push((gi, r)),
                Err(e) => errs.push(e),
            }
        }

        // Group links by destination port.
        let mut feeds: Vec<Vec<Vec<usize>>> = ifaces
            .iter()
            .map(|f| vec![Vec::new(); f.inputs.len()])
            .collect();
        for (ri, r) in res.iter().enumerate() {
            feeds[r.dst][r.dst_port].push(ri);
        }
        for (b, ports) in feeds.iter().enumerate() {
            for (p, list) in ports.iter().enumerate() {
                let bname = &self.blocks[b].0;
                let pname = &ifaces[b].inputs[p].name;
                if list.is_empty() {
                    errs.push(CompileError::new(
                        K::Unconnected,
                        Subject::Block(b),
                        format!("input `{bname}.{pname}` is not connected"),
                    ));
                } else if list.len() > 1
                    && list
                        .iter()
                        .any(|&ri| self.links[res[ri].link].1.range.is_none())
                {
                    let mut e = CompileError::new(
                        K::Unconnected,
                        Subject::Link(res[list[1]].link),
                        format!(
                            "input `{bname}.{pname}` has {} connections; connect several sources only to element ranges such as `{bname}.{pname}[0]`",
                            list.len()
                        ),
                    );
                    e.related = list.iter().map(|&ri| Subject::Link(res[ri].link)).collect();
                    errs.push(e);
                }
            }
        }
        if !errs.is_empty() {
            return Err(errs);
        }

        // Width propagation.
        let mut out_w: Vec<Vec<Option<usize>>> = ifaces
            .iter()
            .map(|f| {
                f.outputs
                    .iter()
                    .map(|p| {
                        if let Width::Fixed(w) = p.width {
                            Some(w)
                        } else {
                            None
                        }
                    })
                    .collect()
            })
            .collect();
        let mut in_w: Vec<Vec<Option<usize>>> =
            ifaces.iter().map(|f| vec![None; f.inputs.len()]).collect();
        let mut layouts: Vec<Option<Layout>> = (0..n).map(|_| None).collect();
        let mut failed = vec![false; n];
        let mut assumed: Vec<Option<Vec<usize>>> = vec![None; n];
        // Blocks in dataflow order (sources first; a feedback loop is entered at its lowest index), and each
        // block's inputs then its configuration in one visit: a chain resolves in one pass, not one pass
        // per block.
        let order = dataflow_order(n, res.iter().map(|r| (r.src, r.dst)));
        loop {
            let mut progress = false;
            for &b in &order {
                // Input widths from known source widths.
                for p in 0..ifaces[b].inputs.len() {
                    if in_w[b][p].is_some() {
                        continue;
                    }
                    let list = &feeds[b][p];
                    let mut total = 0;
                    let mut ok = true;
                    let mut max_end = 0;
                    for &ri in list {
                        let r = &res[ri];
                        let (se, de) = (&self.links[r.link].0, &self.links[r.link].1);
                        let Some(sw) = out_w[r.src][r.src_port] else {
                            ok = false;
                            break;
                        };
                        let w = match se.range {
                            Some((a, bnd)) => {
                                if bnd > sw {
                                    errs.push(CompileError::new(
                                        K::BadConnection,
                                        Subject::Link(r.link),
                                        format!("`{se}` selects elements {a}..{bnd} but `{}` has width {sw}", Endpoint { range: None, ..se.clone() }),
                                    ));
                                    failed[b] = true;
                                }
                                bnd - a
                            }
                            None => sw,
                        };
                        if let Some((a, bnd)) = de.range {
                            if bnd - a != w {
                                errs.push(CompileError::new(
                                    K::WidthMismatch,
                                    Subject::Link(r.link),
                                    format!("width mismatch: `{se}` has width {w} but `{de}` selects {} element(s)", bnd - a),
                                ));
                                failed[b] = true;
                            }
                            max_end = max_end.max(bnd);
                        }
                        total += w;
                    }
                    if !ok {
                        continue;
                    }
                    let width =
                        if list.len() == 1 && self.links[res[list[0]].link].1.range.is_none() {
                            total
                        } else {
                            match ifaces[b].inputs[p].width {
                                Width::Fixed(w) => w,
                                Width::Inherited => max_end,
                            }
                        };
                    if list.len() > 1 || self.links[res[list[0]].link].1.range.is_some() {
                        // Coverage of element-wise connections.
                        let mut cover = vec![0u32; width];
                        for &ri in list {
                            if let Some((a, bnd)) = self.links[res[ri].link].1.range {
                                for c in cover.iter_mut().take(bnd.min(width)).skip(a) {
                                    *c += 1;
                                }
                                if bnd > width {
                                    errs.push(CompileError::new(
                                        K::BadConnection,
                                        Subject::Link(res[ri].link),
                                        format!(
                                            "`{}` is outside the port's width {width}",
                                            self.links[res[ri].link].1
                                        ),
                                    ));
                                    failed[b] = true;
                                }
                            }
                        }
                        let bname = &self.blocks[b].0;
                        let pname = &ifaces[b].inputs[p].name;
                        if let Some(i) = cover.iter().position(|&c| c == 0) {
                            errs.push(CompileError::new(
                                K::Unconnected,
                                Subject::Block(b),
                                format!("element {i} of input `{bname}.{pname}` (width {width}) is not connected"),
                            ));
                            failed[b] = true;
                        }
                        if let Some(i) = cover.iter().position(|&c| c > 1) {
                            errs.push(CompileError::new(
                                K::Unconnected,
                                Subject::Block(b),
                                format!("element {i} of input `{bname}.{pname}` is connected more than once"),
                            ));
                            failed[b] = true;
                        }
                    }
                    if let Width::Fixed(w) = ifaces[b].inputs[p].width
                        && w != width
                        && !failed[b]
                    {
                        let mut e = CompileError::new(
                            K::WidthMismatch,
                            Subject::Link(res[list[0]].link),
                            format!(
                                "width mismatch: input `{}.{}` has width {w} but is driven by a signal of width {width}",
                                self.blocks[b].0, ifaces[b].inputs[p].name
                            ),
                        );
                        e.related.push(Subject::Block(b));
                        errs.push(e);
                        failed[b] = true;
                    }
                    in_w[b][p] = Some(width);
                    progress = true;
                }
                // Configure the block once its inputs are known.
                if layouts[b].is_some() || failed[b] || in_w[b].iter().any(Option::is_none) {
                    continue;
                }
                let widths: Vec<usize> = in_w[b].iter().map(|w| w.unwrap_or(0)).collect();
                match self.blocks[b].1.configure(&widths) {
                    Ok(l) => {
                        if l.outputs.len() != ifaces[b].outputs.len() {
                            errs.push(CompileError::new(
                                K::Configure,
                                Subject::Block(b),
                                format!(
                                    "block `{}` reported {} output widths for {} outputs",
                                    self.blocks[b].0,
                                    l.outputs.len(),
                                    ifaces[b].outputs.len()
                                ),
                            ));
                            failed[b] = true;
                            continue;
                        }
                        for (p, &w) in l.outputs.iter().enumerate() {
                            if let Some(fixed) = out_w[b][p]
                                && fixed != w
                            {
                                errs.push(CompileError::new(
                                        K::WidthMismatch,
                                        Subject::Block(b),
                                        format!(
                                            "block `{}` output `{}` is declared with width {fixed} but its inputs make it {w}",
                                            self.blocks[b].0, ifaces[b].outputs[p].name
                                        ),
                                    ));
                                failed[b] = true;
                            }
                            out_w[b][p] = Some(w);
                        }
                        layouts[b] = Some(l);
                        progress = true;
                    }
                    Err(m) => {
                        errs.push(CompileError::new(
                            K::Configure,
                            Subject::Block(b),
                            format!("block `{}`: {m}", self.blocks[b].0),
                        ));
                        failed[b] = true;
                    }
                }
            }
            if !progress {
                // A feedback loop leaves widths undetermined: let the first block that can assume its input
                // widths do so (verified below), then go on propagating.
                let pick = (0..n).find_map(|b| {
                    if layouts[b].is_some() || failed[b] {
                        return None;
                    }
                    self.blocks[b]
                        .1
                        .assumed_input_widths(&in_w[b])
                        .map(|w| (b, w))
                });
                let Some((b, w)) = pick else { break };
                match self.blocks[b].1.configure(&w) {
                    Ok(l) => {
                        for (p, &ow) in l.outputs.iter().enumerate() {
                            if out_w[b][p].is_none() {
                                out_w[b][p] = Some(ow);
                            }
                        }
                        layouts[b] = Some(l);
                        assumed[b] = Some(w);
                    }
                    Err(m) => {
                        errs.push(CompileError::new(
                            K::Configure,
                            Subject::Block(b),
                            format!("block `{}`: {m}", self.blocks[b].0),
                        ));
                        failed[b] = true;
                    }
                }
            }
        }
        // Blocks configured with assumed widths must give the same layout with the real ones.
        for b in 0..n {
            let Some(w) = &assumed[b] else { continue };
            if failed[b] || in_w[b].iter().any(Option::is_none) {
                continue;
            }
            let actual: Vec<usize> = in_w[b].iter().map(|x| x.unwrap_or(0)).collect();
            match self.blocks[b].1.configure(&actual) {
                Ok(l) if Some(&l) == layouts[b].as_ref() => {}
                Ok(_) => {
                    errs.push(CompileError::new(
                        K::WidthMismatch,
                        Subject::Block(b),
                        format!(
                            "width mismatch in a feedback loop: block `{}` assumed input widths {w:?} (from its parameters) but its inputs have widths {actual:?}; make its initial condition as wide as its input",
                            self.blocks[b].0
                        ),
                    ));
                    failed[b] = true;
                }
                Err(m) => {
                    errs.push(CompileError::new(
                        K::Configure,
                        Subject::Block(b),
                        format!("block `{}`: {m}", self.blocks[b].0),
                    ));
                    failed[b] = true;
                }
            }
        }
        let unresolved: Vec<usize> = (0..n)
            .filter(|&b| layouts[b].is_none() && !failed[b])
            .collect();
        if !unresolved.is_empty() {
            let names: Vec<&str> = unresolved
                .iter()
                .map(|&b| self.blocks[b].0.as_str())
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
            errs.push(e);
        }
        if !errs.is_empty() {
            return Err(errs);
        }
        let layouts: Vec<Layout> = layouts.into_iter().map(|l| l.unwrap_or_default()).collect();

        // Sample times.
        let rates_of = resolve_rates(&self.blocks, &ifaces, &layouts, &res, &mut errs);
        let Some((block_rate, rates)) = rates_of else {
            return Err(errs);
        };

        // Execution order over direct-feedthrough edges.
        let mut g: DiGraph<usize, usize> = DiGraph::with_capacity(n, res.len());
        let nodes: Vec<NodeIndex> = (0..n).map(|i| g.add_node(i)).collect();
        for (ri, r) in res.iter().enumerate() {
            if ifaces[r.dst].inputs[r.dst_port].feedthrough {
                g.add_edge(nodes[r.src], nodes[r.dst], ri);
            }
        }
        let eval: Vec<usize> = match toposort(&g, None) {
            Ok(o) => o.into_iter().map(|ni| g[ni]).collect(),
            // A loop through blocks may still be no loop through the outputs' declared dependencies.
            Err(_) if port_order(&res, &ifaces, n).is_some() => {
                port_order(&res, &ifaces, n).unwrap_or_default()
            }
            Err(_) => {
                for scc in tarjan_scc(&g) {
                    let in_scc = |ni: NodeIndex| scc.contains(&ni);
                    let self_loop = scc.len() == 1 && g.contains_edge(scc[0], scc[0]);
                    if scc.len() < 2 && !self_loop {
                        continue;
                    }
                    let mut blocks: Vec<usize> = scc.iter().map(|&ni| g[ni]).collect();
                    blocks.sort_unstable();
                    let mut links: Vec<usize> = g
                        .edge_indices()
                        .filter(|&e| {
                            let (a, b) = g.edge_endpoints(e).expect("edge exists");
                            in_scc(a) && in_scc(b)
                        })
                        .map(|e| g[e])
                        .collect();
                    links.sort_unstable();
                    let path: Vec<String> = links
                        .iter()
                        .map(|&ri| {
                            let r = &res[ri];
                            format!(
                                "{}.{} -> {}.{}",
                                self.blocks[r.src].0,
                                ifaces[r.src].outputs[r.src_port].name,
                                self.blocks[r.dst].0,
                                ifaces[r.dst].inputs[r.dst_port].name
                            )
                        })
                        .collect();
                    let names: Vec<&str> =
                        blocks.iter().map(|&b| self.blocks[b].0.as_str()).collect();
                    let mut e = CompileError::new(
                        K::AlgebraicLoop,
                        Subject::Block(blocks[0]),
                        format!(
                            "algebraic loop through blocks {} (every input on the loop has direct feedthrough): {}",
                            names.join(", "),
                            path.join(", ")
                        ),
                    );
                    e.related = links
                        .iter()
                        .map(|&ri| Subject::Link(res[ri].link))
                        .collect();
                    e.related.extend(blocks.iter().map(|&b| Subject::Block(b)));
                    errs.push(e);
                }
                return Err(errs);
            }
        };

        // Each block once, where it is first evaluated (events, initialisation and checks use this order).
        let mut order: Vec<usize> = Vec::with_capacity(n);
        let mut seen = vec![false; n];
        for &b in &eval {
            if !seen[b] {
                seen[b] = true;
                order.push(b);
            }
        }

        // Buffer layout.
        let mut offsets = Vec::new();
        let mut slots = Vec::with_capacity(n);
        let (mut ny, mut nu, mut nx, mut nxd, mut nw, mut nz, mut np) = (0, 0, 0, 0, 0, 0, 0);
        let mut params = Vec::new();
        let mut zc_dirs = Vec::new();
        let mut y_base = Vec::with_capacity(n);
        let mut y_offs: Vec<Vec<usize>> = Vec::with_capacity(n);
        for (b, l) in layouts.iter().enumerate() {
            y_base.push(ny);
            let mut o = vec![0];
            for &w in &l.outputs {
                o.push(o.last().copied().unwrap_or(0) + w);
            }
            ny += o.last().copied().unwrap_or(0);
            y_offs.push(o);
            let _ = b;
        }
        let mut copies: Vec<Copy> = Vec::new();
        let mut max_local = 0;
        for (b, ((name, block), (iface, layout))) in self
            .blocks
            .into_iter()
            .zip(ifaces.into_iter().zip(layouts))
            .enumerate()
        {
            let input_widths: Vec<usize> = in_w[b].iter().map(|w| w.unwrap_or(0)).collect();
            let u_start = nu;
            let u_off_start = offsets.len();
            offsets.push(0);
            let mut acc = 0;
            let g_start = copies.len();
            let mut direct: Vec<Option<(usize, usize)>> = vec![None; input_widths.len()];
            for (p, &w) in input_widths.iter().enumerate() {
                let mut list: Vec<&Resolved> = feeds[b][p].iter().map(|&ri| &res[ri]).collect();
                list.sort_by_key(|r| self.links[r.link].1.range.map_or(0, |r| r.0));
                // A port fed by one contiguous source is read in place from the signal buffer.
                // (Not from the block's own outputs: they are being written while it reads its inputs.)
                if let (true, [r]) = (DIRECT_INPUTS, list.as_slice())
                    && r.src != b
                {
                    let (se, de) = (&self.links[r.link].0, &self.links[r.link].1);
                    if de.range.is_none() {
                        let (sa, sb) = se
                            .range
                            .unwrap_or((0, out_w[r.src][r.src_port].unwrap_or(0)));
                        let a = y_base[r.src] + y_offs[r.src][r.src_port] + sa;
                        direct[p] = Some((a, a + sb - sa));
                        acc += w;
                        offsets.push(acc);
                        continue;
                    }
                }
                for r in list {
                    let (se, de) = (&self.links[r.link].0, &self.links[r.link].1);
                    let (sa, sb) = se
                        .range
                        .unwrap_or((0, out_w[r.src][r.src_port].unwrap_or(0)));
                    let da = de.range.map_or(0, |r| r.0);
                    let c = Copy {
                        dst: u_start + acc + da,
                        src: y_base[r.src] + y_offs[r.src][r.src_port] + sa,
                        len: sb - sa,
                    };
                    let n_here = copies.len() - g_start;
                    match copies.last_mut() {
                        Some(last)
                            if n_here > 0
                                && last.dst + last.len == c.dst
                                && last.src + last.len == c.src =>
                        {
                            last.len += c.len
                        }
                        _ => copies.push(c),
                    }
                }
                acc += w;
                offsets.push(acc);
            }
            nu += acc;
            let y_off_start = offsets.len();
            offsets.extend_from_slice(&y_offs[b]);
            let p_start = np;
            let p_off_start = offsets.len();
            offsets.push(0);
            for d in &iface.params {
                params.extend_from_slice(&d.value);
                np += d.value.len();
                offsets.push(np - p_start);
            }
            let (cx, cd, cw, cz) = (
                layout.n_continuous(),
                layout.n_discrete(),
                layout.work,
                layout.zero_crossings.len(),
            );
            max_local = max_local.max(cx).max(cd).max(cw);
            zc_dirs.extend_from_slice(&layout.zero_crossings);
            let y = y_base[b]..y_base[b] + y_offs[b].last().copied().unwrap_or(0);
            // Taken at its word only where nothing else could move the outputs.
            let time_only =
                iface.time_only && iface.inputs.is_empty() && cx == 0 && cd == 0 && cw == 0;
            slots.push(Slot {
                index: b,
                name,
                block,
                iface,
                time_only,
                stage_full: false,
                rate: block_rate[b],
                u: u_start..nu,
                u_off: u_off_start..y_off_start,
                pouts: y_offs[b].windows(2).map(|w| (w[0], w[1])).collect(),
                // Set once every block's inputs are known (`stage_blocks`, `read_signals`).
                stage_ports: Box::default(),
                read_ports: Box::default(),
                pins: (u_off_start..y_off_start - 1)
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
                    .collect(),
                pars: (p_off_start..offsets.len() - 1)
                    .map(|k| (p_start + offsets[k], p_start + offsets[k + 1]))
                    .collect(),
                y,
                y_off: y_off_start..p_off_start,
                p: p_start..np,
                p_off: p_off_start..offsets.len(),
                x: nx..nx + cx,
                xd: nxd..nxd + cd,
                work: nw..nw + cw,
                zc: nz..nz + cz,
                gather: g_start..copies.len(),
                kout: None,
                kder: None,
                input_widths,
                layout,
            });
            nx += cx;
            nxd += cd;
            nw += cw;
            nz += cz;
        }

        // Logging plan.
        let mut log_names = Vec::new();
        let mut log_src = Vec::new();
        let mut log_groups = Vec::new();
        let signal_name = |slots: &[Slot], b: usize, p: usize, k: usize| {
            format!("{}.{}[{k}]", slots[b].name, slots[b].iface.outputs[p].name)
        };
        let mut log_own = Vec::new();
        for b in 0..n {
            if !slots[b].iface.logs_inputs {
                continue;
            }
            // The block's logged columns, input by input, each input's feeds in the order of their ranges.
            let (mut names, mut src) = (Vec::new(), Vec::new());
            for p in 0..slots[b].iface.inputs.len() {
                let mut list: Vec<&Resolved> = feeds[b][p].iter().map(|&ri| &res[ri]).collect();
                list.sort_by_key(|r| self.links[r.link].1.range.map_or(0, |r| r.0));
                for r in list {
                    let se = &self.links[r.link].0;
                    let (sa, sb) = se
                        .range
                        .unwrap_or((0, out_w[r.src][r.src_port].unwrap_or(0)));
                    for k in sa..sb {
                        names.push(signal_name(&slots, r.src, r.src_port, k));
                        src.push(slots[r.src].y.start + y_offs[r.src][r.src_port] + k);
                    }
                }
            }
            match slots[b].iface.log_interval {
                Some(interval) if interval > 0.0 && interval.is_finite() => log_own.push(OwnLog {
                    label: slots[b].name.clone(),
                    block: b,
                    names,
                    src,
                    interval,
                }),
                _ => {
                    let start = log_names.len();
                    log_names.extend(names);
                    log_src.extend(src);
                    log_groups.push((slots[b].name.clone(), Some(b), start..log_names.len()));
                }
            }
        }
        if !logs.is_empty() {
            let start = log_names.len();
            for (gi, (b, p)) in &logs {
                let w = out_w[*b][*p].unwrap_or(0);
                let (sa, sb) = self.logs[*gi].range.unwrap_or((0, w));
                if sb > w {
                    errs.push(CompileError::new(
                        K::BadConnection,
                        Subject::Log(*gi),
                        format!(
                            "`{}` selects elements {sa}..{sb} but the signal has width {w}",
                            self.logs[*gi]
                        ),
                    ));
                    continue;
                }
                for k in sa..sb {
                    log_names.push(signal_name(&slots, *b, *p, k));
                    log_src.push(slots[*b].y.start + y_offs[*b][*p] + k);
                }
            }
            log_groups.push(("log".to_string(), None, start..log_names.len()));
        }
        if !errs.is_empty() {
            return Err(errs);
        }

        // Inline kernels; their literal coefficients go after the blocks' parameters.
        let mut kernels = Kernels::default();
        // Hidden signal slots for the kernels' intermediate values, after the blocks' outputs.
        let mut n_scratch = 0;
        if !self.no_kernels {
            let mut lits = Literals::default();
            for s in &mut slots {
                let mut kb = KernelBuilder {
                    pins: &s.pins,
                    copies: &copies[s.gather.clone()],
                    input_widths: &s.input_widths,
                    pouts: &s.pouts,
                    pars: &s.pars,
                    x: (s.x.start, s.x.end),
                    xd: (s.xd.start, s.xd.end),
                    work: (s.work.start, s.work.end),
                    outs: vec![None; s.y.len()],
                    ders: vec![None; s.x.len()],
                    valid: true,
                    nothing: false,
                    scratch_base: ny + n_scratch,
                    scratch: Vec::new(),
                };
                s.block.kernel(&mut kb);
                // An index out of range (a bug in the block's kernel) drops the kernel: the block is called.
                let (valid, nothing, outs, ders) = (kb.valid, kb.nothing, kb.outs, kb.ders);
                let scratch: Vec<Option<Affine>> = kb.scratch.into_iter().map(Some).collect();
                if !valid {
                    continue;
                }
                if nothing {
                    // An empty batch: nothing to call.
                    let n = kernels.ops.len() as u32;
                    s.kout = Some((n, n));
                    continue;
                }
                if !scratch.is_empty() {
                    // Intermediate values, then every output, in one range; the derivatives may read the
                    // intermediate values only because the outputs kernel runs (it always does, first).
                    if outs.iter().any(Option::is_none) {
                        continue;
                    }
                    let (op0, term0) = (kernels.ops.len(), kernels.terms.len());
                    let base = ny + n_scratch;
                    let Some((a, _)) = kernels.push(&scratch, base, &mut lits, np) else {
                        continue;
                    };
                    let Some((_, e)) = kernels.push(&outs, s.y.start, &mut lits, np) else {
                        kernels.ops.truncate(op0);
                        kernels.terms.truncate(term0);
                        continue;
                    };
                    s.kout = Some((a, e));
                    n_scratch += scratch.len();
                    if ders.iter().any(Option::is_some) {
                        s.kder = kernels.push(&ders, s.x.start, &mut lits, np);
                    }
                    continue;
                }
                if outs.iter().any(Option::is_some) {
                    s.kout = kernels.push(&outs, s.y.start, &mut lits, np);
                }
                if ders.iter().any(Option::is_some) {
                    s.kder = kernels.push(&ders, s.x.start, &mut lits, np);
                }
            }
            params.extend_from_slice(&lits.values);
        }
        let (need, read) = stage_blocks(&slots, &copies);
        let logged: Vec<usize> = log_src
            .iter()
            .chain(log_own.iter().flat_map(|o| &o.src))
            .copied()
            .collect();
        let read_any = read_signals(&slots, &copies, &logged);
        for s in &mut slots {
            let base = s.y.start;
            let ports = |read: &[bool]| {
                s.pouts
                    .iter()
                    .map(|&(a, e)| read[base + a..base + e].iter().any(|&r| r))
                    .collect()
            };
            s.stage_ports = ports(&read);
            s.read_ports = ports(&read_any);
            s.stage_full = s.stage_ports == s.read_ports;
        }
        let by_order = |f: &dyn Fn(&Slot) -> bool| {
            order
                .iter()
                .copied()
                .filter(|&b| f(&slots[b]))
                .collect::<Vec<_>>()
        };
        let by_eval = |f: &dyn Fn(&Slot) -> bool| {
            eval.iter()
                .copied()
                .filter(|&b| f(&slots[b]))
                .collect::<Vec<_>>()
        };
        // A plan copies each batch's operations into one contiguous run (blocks' own ranges follow slot
        // order, plans follow evaluation order).
        let plan =
            |kernels: &mut Kernels, list: &[usize], pick: &dyn Fn(&Slot) -> Option<(u32, u32)>| {
                let mut v: Vec<Exec> = Vec::new();
                for &b in list {
                    let Some((a, e)) = pick(&slots[b]) else {
                        v.push(Exec::Block(b));
                        continue;
                    };
                    let start = kernels.ops.len() as u32;
                    kernels.ops.extend_from_within(a as usize..e as usize);
                    let end = kernels.ops.len() as u32;
                    match v.last_mut() {
                        Some(Exec::Kernels(_, last)) if *last == start => *last = end,
                        _ => v.push(Exec::Kernels(start, end)),
                    }
                }
                v
            };
        let eval_order = eval.clone();
        let cont_order = by_eval(&|s| s.rate == Rate::Continuous);
        let stage_order: Vec<usize> = cont_order.iter().copied().filter(|&b| need[b]).collect();
        let const_order = by_eval(&|s| s.rate == Rate::Constant);
        let update_blocks = by_order(&|s| matches!(s.rate, Rate::Discrete(_)) && !s.xd.is_empty());
        let with_x = by_order(&|s| !s.x.is_empty());
        let with_zc = by_order(&|s| !s.zc.is_empty());
        let with_te = by_order(&|s| s.iface.time_events);
        let with_work = by_order(&|s| s.iface.major_steps);
        let ticks = base_tick(&rates).map(|b| {
            (
                b,
                rates
                    .iter()
                    .map(|&(p, o)| ((p / b).round() as u64, (o / b).round() as u64))
                    .collect(),
            )
        });
        let cont_plan = plan(&mut kernels, &cont_order, &|s| s.kout);
        let stage_plan = plan(&mut kernels, &stage_order, &|s| s.kout);
        for e in cont_plan.iter().chain(&stage_plan) {
            if let Exec::Kernels(a, e) = *e {
                kernel::chain(&mut kernels.ops[a as usize..e as usize]);
            }
        }
        let deriv_plan = plan(&mut kernels, &with_x, &|s| s.kder);
        Ok(Model {
            id: next_model_id(),
            kernels,
            cont_plan,
            stage_plan,
            deriv_plan,
            ticks,
            slots,
            offsets,
            copies,
            order,
            eval_order,
            const_order,
            rates,
            update_blocks,
            with_zc,
            with_te,
            with_work,
            n_x: nx,
            n_xd: nxd,
            n_y: ny + n_scratch,
            n_u: nu,
            n_work: nw,
            n_zc: nz,
            max_local,
            params,
            zc_dirs,
            log_names,
            log_src,
            log_groups,
            log_own,
        })
    }

    fn resolve(
        &self,
        ifaces: &[Interface],
        e: &Endpoint,
        output: bool,
        subject: Subject,
        find: &dyn Fn(&str) -> Option<usize>,
    ) -> Result<(usize, usize), CompileError> {
        let side = if output { "output" } else { "input" };
        let b = find(&e.block).ok_or_else(|| {
            let known: Vec<&str> = self.blocks.iter().map(|(n, _)| n.as_str()).collect();
            let nearest = known
                .iter()
                .map(|k| (crate::registry::edit_distance(k, &e.block), *k))
                .filter(|(d, _)| *d <= 2)
                .min_by_key(|(d, _)| *d)
                .map(|(_, k)| format!(" (did you mean `{k}`?)"))
                .unwrap_or_default();
            CompileError::new(
                K::UnknownBlock,
                subject,
                format!("`{e}` names no block `{}`{nearest}", e.block),
            )
        })?;
        let ports = if output {
            &ifaces[b].outputs
        } else {
            &ifaces[b].inputs
        };
        let names = || {
            if ports.is_empty() {
                format!("block `{}` has no {side}s", e.block)
            } else {
                format!(
                    "{side}s of `{}`: {}",
                    e.block,
                    ports
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        };
        let p = match &e.port {
            None if ports.len() == 1 => 0,
            None => {
                return Err(CompileError::new(
                    K::BadConnection,
                    subject,
                    format!("`{e}` must name a port: {}", names()),
                ));
            }
            Some(p) => match ports.iter().position(|d| &d.name == p) {
                Some(i) => i,
                None => match p.parse::<usize>() {
                    Ok(k) if k >= 1 && k <= ports.len() => k - 1,
                    _ => {
                        return Err(CompileError::new(
                            K::BadConnection,
                            subject,
                            format!("`{e}`: no {side} port `{p}`; {}", names()),
                        ));
                    }
                },
            },
        };
        Ok((b, p))
    }
}

/// Each block's rate and the distinct discrete rates `(period, offset)`.
type ResolvedRates = (Vec<Rate>, Vec<(f64, f64)>);

/// Whether single-source input ports are read in place (A/B switch for benchmarking).
const DIRECT_INPUTS: bool = true;

fn resolve_rates(
    blocks: &[(String, Box<dyn Block>)],
    ifaces: &[Interface],
    layouts: &[Layout],
    res: &[Resolved],
    errs: &mut Vec<CompileError>,
) -> Option<ResolvedRates> {
    let n = blocks.len();
    let mut st: Vec<Option<SampleTime>> = ifaces
        .iter()
        .map(|f| (f.sample_time != SampleTime::Inherited).then_some(f.sample_time))
        .collect();
    let mut sources: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut sinks: Vec<Vec<usize>> = vec![Vec::new(); n];
    for r in res {
        sources[r.dst].push(r.src);
        sinks[r.src].push(r.dst);
    }
    let mut bad = vec![false; n];
    // Forward propagation from sources, then backward from destinations for what is left. When a feedback
    // loop stalls propagation, a block takes its time from the connected blocks already resolved.
    for backward in [false, true] {
        let mut partial = false;
        loop {
            let mut progress = false;
            for b in 0..n {
                if st[b].is_some() || bad[b] {
                    continue;
                }
                let from = if backward { &sinks[b] } else { &sources[b] };
                let known = from.iter().filter(|&&s| st[s].is_some()).count();
                if from.is_empty() || known == 0 || (!partial && known < from.len()) {
                    continue;
                }
                let list: Vec<SampleTime> = from.iter().filter_map(|&s| st[s]).collect();
                match combine(&list) {
                    Ok(s) => st[b] = Some(s),
                    Err(m) => {
                        errs.push(CompileError::new(
                            K::SampleTime,
                            Subject::Block(b),
                            format!("block `{}` inherits its sample time but {m}; give it an explicit `sample_time`", blocks[b].0),
                        ));
                        bad[b] = true;
                    }
                }
                progress = true;
                partial = false;
            }
            if !progress {
                if partial {
                    break;
                }
                partial = true;
            }
        }
    }
    let mut rates: Vec<(f64, f64)> = Vec::new();
    let mut out = Vec::with_capacity(n);
    for b in 0..n {
        let name = &blocks[b].0;
        let rate = match st[b] {
            None if bad[b] => Rate::Continuous,
            None => {
                errs.push(CompileError::new(
                    K::SampleTime,
                    Subject::Block(b),
                    format!("cannot resolve the inherited sample time of block `{name}`: nothing it is connected to has a sample time; give it an explicit `sample_time`"),
                ));
                Rate::Continuous
            }
            Some(SampleTime::Continuous) => Rate::Continuous,
            Some(SampleTime::Constant) => {
                if let Some(&s) = sources[b]
                    .iter()
                    .find(|&&s| !matches!(st[s], Some(SampleTime::Constant) | None))
                {
                    errs.push(CompileError::new(
                        K::SampleTime,
                        Subject::Block(b),
                        format!("block `{name}` has a constant sample time but its input comes from `{}`, which is not constant", blocks[s].0),
                    ));
                }
                Rate::Constant
            }
            Some(SampleTime::Discrete { period, offset }) => {
                let r = rates
                    .iter()
                    .position(|&(p, o)| p == period && o == offset)
                    .unwrap_or_else(|| {
                        rates.push((period, offset));
                        rates.len() - 1
                    });
                Rate::Discrete(r)
            }
            Some(SampleTime::Inherited) => Rate::Continuous,
        };
        if layouts[b].n_discrete() > 0 && !matches!(rate, Rate::Discrete(_)) {
            errs.push(CompileError::new(
                K::SampleTime,
                Subject::Block(b),
                format!("block `{name}` has discrete states and needs a discrete sample time"),
            ));
        }
        if layouts[b].n_continuous() > 0 && rate != Rate::Continuous {
            errs.push(CompileError::new(
                K::SampleTime,
                Subject::Block(b),
                format!("block `{name}` has continuous states and needs a continuous sample time"),
            ));
        }
        if !layouts[b].zero_crossings.is_empty() && rate != Rate::Continuous {
            errs.push(CompileError::new(
                K::SampleTime,
                Subject::Block(b),
                format!(
                    "block `{name}` has zero-crossing functions and needs a continuous sample time"
                ),
            ));
        }
        out.push(rate);
    }
    if errs.is_empty() {
        Some((out, rates))
    } else {
        None
    }
}

/// The fundamental sample time: the largest `base` of which every period and offset is a whole multiple
/// (within 1e-9 relative), like Simulink's fundamental step. `None` if the rates are not commensurate.
pub(crate) fn base_tick(rates: &[(f64, f64)]) -> Option<f64> {
    let vals: Vec<f64> = rates
        .iter()
        .flat_map(|&(p, o)| [p, o])
        .filter(|v| *v > 0.0)
        .collect();
    let smallest = vals.iter().copied().fold(f64::INFINITY, f64::min);
    if !smallest.is_finite() {
        return None;
    }
    let tol = 1e-9 * smallest;
    let mut g = vals[0];
    for &v in &vals[1..] {
        let (mut a, mut b) = (g.max(v), g.min(v));
        while b > tol {
            let mut r = a - (a / b).floor() * b;
            if r > b - tol {
                r = 0.0;
            }
            a = b;
            b = r;
        }
        g = a;
    }
    // Snap to 1/N when that is what it is (0.001 rather than 0.0009999999999999998).
    let inv = (1.0 / g).round();
    if inv >= 1.0 && (1.0 / inv - g).abs() <= 1e-9 * g {
        g = 1.0 / inv;
    }
    // Incommensurate rates drive the remainder chain to a tiny spurious divisor: a real fundamental step is
    // not a millionth of the smallest period.
    if g < 1e-6 * smallest {
        return None;
    }
    let ok = vals.iter().all(|&v| {
        let k = (v / g).round();
        k <= 1e12 && (v - k * g).abs() <= 1e-9 * v
    });
    ok.then_some(g)
}

/// The sample time an inherited block takes from the blocks it is connected to.
fn combine(list: &[SampleTime]) -> Result<SampleTime, String> {
    let live: Vec<SampleTime> = list
        .iter()
        .copied()
        .filter(|s| *s != SampleTime::Constant)
        .collect();
    if live.is_empty() {
        return Ok(SampleTime::Constant);
    }
    if live.contains(&SampleTime::Continuous) {
        return Ok(SampleTime::Continuous);
    }
    let mut fastest = live[0];
    for s in &live {
        if let (SampleTime::Discrete { period: p, .. }, SampleTime::Discrete { period: q, .. }) =
            (s, fastest)
            && *p < q
        {
            fastest = *s;
        }
    }
    let SampleTime::Discrete {
        period: pf,
        offset: of,
    } = fastest
    else {
        return Ok(SampleTime::Continuous);
    };
    for s in &live {
        if let SampleTime::Discrete { period, offset } = *s {
            let ratio = period / pf;
            let off = (offset - of) / pf;
            if (ratio - ratio.round()).abs() > 1e-9 || (off - off.round()).abs() > 1e-9 {
                return Err(format!(
                    "its inputs run at incompatible rates [{pf}, {of}] and [{period}, {offset}]"
                ));
            }
        }
    }
    Ok(fastest)
}

/// An evaluation order over output ports instead of blocks: output `q` of a block depends on the sources of
/// the feedthrough inputs its `depends_on` lists (all, when `None`). A block appears once per run of
/// consecutive port nodes, so a block on a block-level loop that is no port-level loop is evaluated before
/// and after the blocks between. `None` if the port graph has a cycle (a real algebraic loop).
fn port_order(res: &[Resolved], ifaces: &[Interface], n: usize) -> Option<Vec<usize>> {
    let mut g: DiGraph<usize, ()> = DiGraph::new();
    let mut base = Vec::with_capacity(n);
    for (b, f) in ifaces.iter().enumerate().take(n) {
        base.push(g.node_count());
        for _ in 0..f.outputs.len().max(1) {
            g.add_node(b);
        }
    }
    for r in res {
        if !ifaces[r.dst].inputs[r.dst_port].feedthrough {
            continue;
        }
        let src = NodeIndex::new(base[r.src] + r.src_port);
        let outs = &ifaces[r.dst].outputs;
        if outs.is_empty() {
            g.add_edge(src, NodeIndex::new(base[r.dst]), ());
        }
        for (q, o) in outs.iter().enumerate() {
            if o.depends_on
                .as_ref()
                .is_none_or(|d| d.contains(&r.dst_port))
            {
                g.add_edge(src, NodeIndex::new(base[r.dst] + q), ());
            }
        }
    }
    let topo = toposort(&g, None).ok()?;
    let mut eval: Vec<usize> = Vec::with_capacity(topo.len());
    // Port nodes of the block evaluated last, since that evaluation.
    let mut run: Vec<NodeIndex> = Vec::new();
    for ni in topo {
        let b = g[ni];
        // A node needing an output of the same evaluation (the block feeding itself) needs a new one.
        let needs_own = g
            .neighbors_directed(ni, petgraph::Direction::Incoming)
            .any(|p| run.contains(&p));
        if eval.last() != Some(&b) || needs_own {
            eval.push(b);
            run.clear();
        }
        run.push(ni);
    }
    Some(eval)
}

/// A visiting order of `n` blocks along the edges `(src, dst)`: every block after its sources where the graph
/// allows (Kahn's algorithm, lowest index first), and a block of a cycle when only cycles remain.
fn dataflow_order(n: usize, edges: impl Iterator<Item = (usize, usize)>) -> Vec<usize> {
    let mut succ: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut indeg = vec![0usize; n];
    for (a, b) in edges {
        if a != b {
            succ[a].push(b);
            indeg[b] += 1;
        }
    }
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut ready: std::collections::BinaryHeap<std::cmp::Reverse<usize>> = (0..n)
        .filter(|&b| indeg[b] == 0)
        .map(std::cmp::Reverse)
        .collect();
    let mut next_unvisited = 0;
    while order.len() < n {
        let b = match ready.pop() {
            Some(std::cmp::Reverse(b)) if !done[b] => b,
            Some(_) => continue,
            None => {
                // Only cycles left: enter one at its lowest unvisited block.
                while done[next_unvisited] {
                    next_unvisited += 1;
                }
                next_unvisited
            }
        };
        done[b] = true;
        order.push(b);
        for &c in &succ[b] {
            indeg[c] = indeg[c].saturating_sub(1);
            if indeg[c] == 0 && !done[c] {
                ready.push(std::cmp::Reverse(c));
            }
        }
    }
    order
}

/// Which blocks a solver stage must evaluate, and which signal values they read: the continuous blocks with
/// continuous states or zero-crossing functions, and every continuous block whose outputs reach them
/// (through any chain of continuous blocks). The others, sinks and the branches that feed only sinks or
/// discrete blocks, are read at major times only (discrete blocks sample there, and logging and the dense
/// output evaluate everything), so the stages skip them, as Simulink skips them in minor time steps. Their
/// outputs are recomputed at every major time.
fn stage_blocks(slots: &[Slot], copies: &[Copy]) -> (Vec<bool>, Vec<bool>) {
    // The block writing each signal value.
    let n_sig = slots.iter().map(|s| s.y.end).max().unwrap_or(0);
    let mut owner = vec![usize::MAX; n_sig];
    for (b, s) in slots.iter().enumerate() {
        owner[s.y.clone()].fill(b);
    }
    let mut need = vec![false; slots.len()];
    let mut read = vec![false; n_sig];
    let mut stack: Vec<usize> = (0..slots.len())
        .filter(|&b| {
            let s = &slots[b];
            s.rate == Rate::Continuous && !(s.x.is_empty() && s.zc.is_empty())
        })
        .collect();
    for &b in &stack {
        need[b] = true;
    }
    while let Some(b) = stack.pop() {
        // Every input, direct or gathered (a block's derivatives may read any of them).
        for i in input_signals(&slots[b], copies) {
            let Some(&src) = owner.get(i) else { continue };
            read[i] = true;
            if src != usize::MAX && !need[src] && slots[src].rate == Rate::Continuous {
                need[src] = true;
                stack.push(src);
            }
        }
    }
    (need, read)
}

/// The signal values block `s` reads: its direct inputs in place and its gathered ones.
fn input_signals<'a>(s: &'a Slot, copies: &'a [Copy]) -> impl Iterator<Item = usize> + 'a {
    let direct = s.pins.iter().filter(|p| p.direct).map(|p| p.a..p.b);
    let gathered = copies[s.gather.clone()]
        .iter()
        .map(|c| c.src..c.src + c.len);
    direct.chain(gathered).flatten()
}

/// Which signal values any block reads (an input, direct or gathered, of a block of any rate) or the
/// recording logs. An output port with none of its values read is not computed, at any time: as Drake
/// evaluates an output port only when something asks for it.
fn read_signals(slots: &[Slot], copies: &[Copy], logged: &[usize]) -> Vec<bool> {
    let n_sig = slots.iter().map(|s| s.y.end).max().unwrap_or(0);
    let mut read = vec![false; n_sig];
    for s in slots {
        for i in input_signals(s, copies) {
            if let Some(r) = read.get_mut(i) {
                *r = true;
            }
        }
    }
    for &i in logged {
        if let Some(r) = read.get_mut(i) {
            *r = true;
        }
    }
    read
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoint_parsing() {
        let e = Endpoint::parse("mux.u[2]").unwrap();
        assert_eq!(
            e,
            Endpoint {
                block: "mux".into(),
                port: Some("u".into()),
                range: Some((2, 3))
            }
        );
        let e = Endpoint::parse("plant/int.y[0:3]").unwrap();
        assert_eq!(e.block, "plant/int");
        assert_eq!(e.range, Some((0, 3)));
        assert_eq!(Endpoint::parse("gain").unwrap().port, None);
        assert!(Endpoint::parse("a.b[3:1]").is_err());
        assert!(Endpoint::parse("a.b[x]").is_err());
        assert!(Endpoint::parse(".b").is_err());
        assert!(Endpoint::parse("a.").is_err());
    }

    #[test]
    fn inherited_rates_take_the_fastest_compatible_input() {
        let d = |p| SampleTime::Discrete {
            period: p,
            offset: 0.0,
        };
        assert_eq!(combine(&[d(0.01), d(0.001)]), Ok(d(0.001)));
        assert_eq!(
            combine(&[d(0.01), SampleTime::Continuous]),
            Ok(SampleTime::Continuous)
        );
        assert_eq!(combine(&[SampleTime::Constant]), Ok(SampleTime::Constant));
        assert!(combine(&[d(0.003), d(0.002)]).is_err());
    }

    #[test]
    fn base_tick_is_the_common_divisor_of_periods_and_offsets() {
        assert_eq!(base_tick(&[(0.001, 0.0), (0.01, 0.005)]), Some(0.001));
        assert_eq!(base_tick(&[(0.01, 0.0), (0.025, 0.0)]), Some(0.005));
        assert_eq!(base_tick(&[(0.1, 0.0)]), Some(0.1));
        assert_eq!(base_tick(&[(1.0, 0.0), (std::f64::consts::PI, 0.0)]), None);
    }

    #[test]
    fn dataflow_order_puts_sources_first_and_enters_cycles_at_their_lowest_block() {
        // A chain given backwards (3 → 2 → 1 → 0) is visited source first.
        assert_eq!(
            dataflow_order(4, [(3, 2), (2, 1), (1, 0)].into_iter()),
            vec![3, 2, 1, 0]
        );
        // Independent blocks by index; a self-loop is no dependency.
        assert_eq!(dataflow_order(3, [(1, 1)].into_iter()), vec![0, 1, 2]);
        // A loop 1 → 2 → 1 fed by 0, and 3 fed by the loop: 0, then the loop entered at 1, then 3.
        let order = dataflow_order(4, [(0, 1), (1, 2), (2, 1), (2, 3)].into_iter());
        assert_eq!(order, vec![0, 1, 2, 3]);
        // Only a cycle (the gain-chain benchmark's shape): entered at its lowest block, each block once.
        assert_eq!(
            dataflow_order(3, [(2, 0), (0, 1), (1, 2)].into_iter()),
            vec![0, 1, 2]
        );
    }
}
