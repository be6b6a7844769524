//! Building and compiling a diagram. [`DiagramBuilder::compile`] is a sequence of passes, each in a module
//! of its own: names and endpoints (here), widths (`widths`), sample times (`rates`), execution order and
//! algebraic loops (`order`), buffer layout and the logging plan (`layout`), inline kernels, read ports and
//! evaluation plans (`plans`).

mod cond;
mod layout;
mod order;
mod plans;
mod rates;
mod tear;

pub(crate) use cond::CondGroup;
pub use cond::{CondOutput, Conditional, Edge};
pub(crate) use tear::TornLoop;
mod widths;

use std::collections::HashMap;
use std::fmt;
use std::sync::Arc;

use crate::block::{Block, Interface};
use crate::error::{CompileError, CompileErrorKind as K, Subject};
use crate::kernel::Kernels;
use crate::model::Model;
use crate::registry::Declared;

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
    /// Per block, its type's declared parameters, when it was added with them.
    declared: Vec<Option<Arc<Declared>>>,
    links: Vec<(Endpoint, Endpoint)>,
    logs: Vec<Endpoint>,
    no_kernels: bool,
    /// Whether algebraic loops are solved (torn and iterated) rather than reported.
    solve_loops: bool,
    /// Groups of blocks executed on a condition (enabled and triggered subsystems).
    conds: Vec<Conditional>,
}

/// A connection resolved to block and port indices.
struct Resolved {
    src: usize,
    src_port: usize,
    dst: usize,
    dst_port: usize,
    /// Its index among the builder's connections (the [`Subject::Link`] of its errors).
    link: usize,
}

/// The connections resolved to block and port indices: what every pass after endpoint resolution reads.
struct Wiring {
    /// Every connection whose two ends resolved.
    links: Vec<Resolved>,
    /// Every logged signal that resolved: its index among the builder's logs, and (block, output port).
    logs: Vec<(usize, (usize, usize))>,
    /// Per block, per input port, the indices in `links` of the connections that feed it.
    feeds: Vec<Vec<Vec<usize>>>,
}

impl DiagramBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        DiagramBuilder::default()
    }

    /// Adds a block; returns its index (the [`Subject::Block`] index in errors).
    pub fn add(&mut self, name: impl Into<String>, block: Box<dyn Block>) -> usize {
        self.blocks.push((name.into(), block));
        self.declared.push(None);
        self.blocks.len() - 1
    }

    /// Adds a block with its type's parameter declaration ([`crate::BlockType::declared`]): compiling
    /// checks that the block tunes only what it declares tunable, and a run that sets one of its tunable
    /// parameters gets the declared check. Returns the block's index.
    pub fn add_declared(
        &mut self,
        name: impl Into<String>,
        block: Box<dyn Block>,
        declared: Arc<Declared>,
    ) -> usize {
        self.blocks.push((name.into(), block));
        self.declared.push(Some(declared));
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

    /// Whether an algebraic loop (a loop of direct-feedthrough connections) is solved at every evaluation
    /// by Newton's method on the values of the connections it is torn at, as Simulink does, rather than
    /// reported as an error (the default). Blocks of a model with a solved loop are called through their
    /// [`Block`] methods (no inline kernels).
    pub fn solve_algebraic_loops(&mut self, on: bool) -> &mut Self {
        self.solve_loops = on;
        self
    }

    /// Declares a group of blocks executed on a condition: an enabled, triggered, or enabled-and-triggered
    /// subsystem ([`Conditional`]). Groups nest; their members are called through their [`Block`]
    /// methods (no inline kernels). Returns the group's index.
    pub fn conditional(&mut self, group: Conditional) -> usize {
        self.conds.push(group);
        self.conds.len() - 1
    }

    /// Whether blocks' inline kernels are used (default: yes). Off, every block is called through its
    /// [`Block`] methods; results are bitwise the same, only slower (a check on the kernels).
    pub fn inline_kernels(&mut self, on: bool) -> &mut Self {
        self.no_kernels = !on;
        self
    }

    /// Every block's interface, its tunable parameters' checks taken from its type's declaration when it
    /// was added with one; a block that tunes what its declaration does not mark tunable is an error.
    fn interfaces(&self, errs: &mut Vec<CompileError>) -> Vec<Interface> {
        let mut ifaces = Vec::with_capacity(self.blocks.len());
        for (i, ((_, b), declared)) in self.blocks.iter().zip(&self.declared).enumerate() {
            let mut iface = b.interface();
            if let Some(d) = declared {
                if let Err(m) = d.check_tunables(&iface) {
                    errs.push(CompileError::new(K::Param, Subject::Block(i), m));
                }
                for p in &mut iface.params {
                    if let Some(doc) = d.param(&p.name) {
                        p.check = doc.check;
                    }
                }
            }
            ifaces.push(iface);
        }
        ifaces
    }

    /// Compiles the diagram, reporting every problem found: names and endpoints, then widths, sample
    /// times, execution order, buffer layout, logging plan, inline kernels and evaluation plans.
    pub fn compile(mut self) -> Result<Model, Vec<CompileError>> {
        self.default_inputs();
        let torn = if self.solve_loops {
            self.tear_loops()
        } else {
            Vec::new()
        };
        if !torn.is_empty() {
            self.no_kernels = true;
        }
        let mut errs = Vec::new();
        let ifaces = self.interfaces(&mut errs);
        let by_name = self.check_names(&ifaces, &mut errs);
        let wiring = self.resolve_wiring(&ifaces, &by_name, &mut errs);
        let conds = cond::resolve(&self.conds, &by_name, &ifaces, self.blocks.len(), &mut errs);
        drop(by_name);
        if !errs.is_empty() {
            return Err(errs);
        }
        let mut conds = conds.unwrap_or(cond::Resolved {
            groups: Vec::new(),
            of_block: vec![None; self.blocks.len()],
        });
        let Some(widths) = widths::propagate(&self, &ifaces, &wiring, &mut errs) else {
            return Err(errs);
        };
        let names: Vec<String> = self.blocks.iter().map(|(n, _)| n.clone()).collect();
        cond::check_layouts(
            &conds,
            &names,
            &ifaces,
            &widths.layouts,
            &widths.out,
            &mut errs,
        );
        if !errs.is_empty() {
            return Err(errs);
        }
        // Each triggered group's ordinal, for its members' rate.
        let mut n_trig = 0;
        let mut trig_of_group = vec![None; conds.groups.len()];
        for (gi, g) in conds.groups.iter().enumerate() {
            if g.trigger.is_some() {
                trig_of_group[gi] = Some(n_trig);
                n_trig += 1;
            }
        }
        let triggered: Vec<Option<usize>> = (0..self.blocks.len())
            .map(|b| innermost_triggered(&conds, b).and_then(|g| trig_of_group[g]))
            .collect();
        let mut varying = vec![false; self.blocks.len()];
        for g in &conds.groups {
            for (b, _, _) in &g.outputs {
                varying[*b] = true;
            }
        }
        let Some((block_rate, rates)) = rates::resolve_rates(
            &self.blocks,
            &ifaces,
            &widths.layouts,
            &wiring.links,
            (&triggered, &varying),
            &mut errs,
        ) else {
            return Err(errs);
        };
        for (gi, g) in conds.groups.iter_mut().enumerate() {
            g.rate = trig_of_group[gi].map(|k| rates.len() + k);
        }
        let order = order::execution_order(&self, &ifaces, &wiring.links)?;
        let DiagramBuilder {
            blocks,
            links,
            logs,
            no_kernels,
            ..
        } = self;
        let out_w = widths.out.clone();
        let mut buf = layout::lay_out(blocks, ifaces, widths, &wiring, &links, &block_rate);
        let log = layout::logging_plan(&buf, &wiring, &links, &logs, &out_w, &mut errs);
        if !errs.is_empty() {
            return Err(errs);
        }
        let (kernels, n_scratch) = if no_kernels {
            (Kernels::default(), 0)
        } else {
            let conditional: Vec<bool> = conds.of_block.iter().map(Option::is_some).collect();
            plans::compile_kernels(&mut buf, &conditional)
        };
        let loop_blocks: Vec<usize> = torn
            .iter()
            .flat_map(|l| l.blocks.iter().chain(&l.tears).copied())
            .collect();
        let stage_needed = plans::mark_read_ports(&mut buf, &log, &loop_blocks);
        let mut model = plans::assemble(buf, kernels, n_scratch, log, order, rates, &stage_needed);
        model.set_loops(torn);
        cond::install(
            &mut model,
            conds.groups,
            &conds.of_block,
            &wiring.links,
            n_trig,
        );
        Ok(model)
    }
}

/// The innermost triggered group containing block `b`: a block of an enabled group inside a triggered one
/// runs at the triggered group's triggers too.
fn innermost_triggered(c: &cond::Resolved, b: usize) -> Option<usize> {
    let mut g = c.of_block[b];
    while let Some(gi) = g {
        if c.groups[gi].trigger.is_some() {
            return Some(gi);
        }
        g = c.groups[gi].parent;
    }
    None
}

impl DiagramBuilder {
    /// Maps each block name to its first block, reporting duplicate names and invalid sample times.
    fn check_names(
        &self,
        ifaces: &[Interface],
        errs: &mut Vec<CompileError>,
    ) -> HashMap<&str, usize> {
        // A hash map: linear in the number of blocks and links.
        let mut by_name: HashMap<&str, usize> = HashMap::with_capacity(self.blocks.len());
        for (i, (name, _)) in self.blocks.iter().enumerate() {
            if let Some(&j) = by_name.get(name.as_str()) {
                let mut e = CompileError::new(
                    K::DuplicateName,
                    Subject::Block(i),
                    format!("duplicate block name `{name}`"),
                );
                e.related.push(Subject::Block(j));
                errs.push(e);
            } else {
                by_name.insert(name.as_str(), i);
            }
            if let Err(m) = ifaces[i].sample_time.validate() {
                errs.push(CompileError::new(
                    K::SampleTime,
                    Subject::Block(i),
                    format!("block `{name}`: {m}"),
                ));
            }
        }
        by_name
    }

    /// Resolves every connection's and logged signal's endpoints to block and port indices and groups the
    /// connections by destination port, reporting unknown names, unconnected inputs and inputs driven
    /// twice.
    fn resolve_wiring(
        &self,
        ifaces: &[Interface],
        by_name: &HashMap<&str, usize>,
        errs: &mut Vec<CompileError>,
    ) -> Wiring {
        let find = |name: &str| by_name.get(name).copied();
        let mut links = Vec::new();
        for (li, (s, d)) in self.links.iter().enumerate() {
            let src = self.resolve(ifaces, s, true, Subject::Link(li), &find);
            let dst = self.resolve(ifaces, d, false, Subject::Link(li), &find);
            match (src, dst) {
                (Ok((sb, sp)), Ok((db, dp))) => links.push(Resolved {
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
            match self.resolve(ifaces, e, true, Subject::Log(gi), &find) {
                Ok(r) => logs.push((gi, r)),
                Err(e) => errs.push(e),
            }
        }
        let mut feeds: Vec<Vec<Vec<usize>>> = ifaces
            .iter()
            .map(|f| vec![Vec::new(); f.inputs.len()])
            .collect();
        for (ri, r) in links.iter().enumerate() {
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
                        .any(|&ri| self.links[links[ri].link].1.range.is_none())
                {
                    let mut e = CompileError::new(
                        K::Unconnected,
                        Subject::Link(links[list[1]].link),
                        format!(
                            "input `{bname}.{pname}` has {} connections; connect several sources only to element ranges such as `{bname}.{pname}[0]`",
                            list.len()
                        ),
                    );
                    e.related = list
                        .iter()
                        .map(|&ri| Subject::Link(links[ri].link))
                        .collect();
                    errs.push(e);
                }
            }
        }
        Wiring { links, logs, feeds }
    }

    /// Resolves one endpoint to (block, port) on the output or input side.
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

#[cfg(test)]
mod tests {
    use super::order::dataflow_order;
    use super::rates::{base_tick, combine};
    use super::*;
    use crate::sample::SampleTime;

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
