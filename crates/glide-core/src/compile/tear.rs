//! Algebraic loops solved (opted in with [`super::DiagramBuilder::solve_algebraic_loops`]): each loop of
//! direct-feedthrough connections is torn at one block's inputs from the loop. A `Tear` block takes each
//! torn connection's place: it passes on a guess of the value (it has no direct feedthrough, so the rest
//! of the loop has an order), and at every evaluation the engine solves `guess = value` by Newton's method
//! (`sim::eval::solve_loops`).

use petgraph::algo::tarjan_scc;
use petgraph::graph::{DiGraph, NodeIndex};

use super::{DiagramBuilder, Endpoint};
use crate::block::{Block, BlockError, Cx, Interface, Outputs, PortDecl, Width};
use crate::sample::SampleTime;

/// Stands in for a torn connection: its output is the loop's guess of its input, written by the loop
/// solver, so the block computes nothing itself.
#[derive(Debug)]
pub(crate) struct Tear;

impl Block for Tear {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![PortDecl::input("u", Width::Inherited, false)],
            vec![PortDecl::output("y", Width::Inherited)],
        )
        .sample_time(SampleTime::Continuous)
    }

    fn outputs(&self, _cx: &Cx<'_>, _y: &mut Outputs<'_>) -> Result<(), BlockError> {
        Ok(())
    }
}

/// Stands in for an unconnected optional input ([`crate::PortDecl::optional`]): a constant, its default.
#[derive(Debug)]
pub(crate) struct Fixed(pub Vec<f64>);

impl Block for Fixed {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![],
            vec![PortDecl::output("y", Width::Fixed(self.0.len()))],
        )
        .sample_time(SampleTime::Constant)
    }

    fn outputs(&self, _cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0).copy_from_slice(&self.0);
        Ok(())
    }
}

/// The index of the port endpoint `e` names among `ports`, as the compiler resolves it: by name, by
/// 1-based number, or the only port when none is named; `None` if it names none.
fn port_index(ports: &[PortDecl], e: &Endpoint) -> Option<usize> {
    match &e.port {
        None => (ports.len() == 1).then_some(0),
        Some(p) => ports.iter().position(|q| &q.name == p).or_else(|| {
            p.parse::<usize>()
                .ok()
                .filter(|k| *k >= 1 && *k <= ports.len())
                .map(|k| k - 1)
        }),
    }
}

impl DiagramBuilder {
    /// Each block's index by name (the first of a duplicated name: compiling reports the duplicate).
    fn name_index(&self) -> std::collections::HashMap<&str, usize> {
        let mut index = std::collections::HashMap::with_capacity(self.blocks.len());
        for (i, (n, _)) in self.blocks.iter().enumerate() {
            index.entry(n.as_str()).or_insert(i);
        }
        index
    }

    /// Connects every unconnected input that has a default ([`crate::PortDecl::optional`]) to a constant
    /// block holding it, named `block:port` (a name no diagram can give a block).
    pub(super) fn default_inputs(&mut self) {
        let ifaces: Vec<Interface> = self.blocks.iter().map(|(_, b)| b.interface()).collect();
        let index = self.name_index();
        let mut connected = std::collections::HashSet::new();
        for (_, d) in &self.links {
            if let Some(&b) = index.get(d.block.as_str())
                && let Some(p) = port_index(&ifaces[b].inputs, d)
            {
                connected.insert((b, p));
            }
        }
        let mut add = Vec::new();
        for (b, f) in ifaces.iter().enumerate() {
            for (p, port) in f.inputs.iter().enumerate() {
                if let Some(v) = &port.default
                    && !connected.contains(&(b, p))
                {
                    add.push((b, port.name.clone(), v.clone()));
                }
            }
        }
        for (b, port, v) in add {
            let name = format!("{}:{port}", self.blocks[b].0);
            let dst = Endpoint {
                block: self.blocks[b].0.clone(),
                port: Some(port),
                range: None,
            };
            self.add(name.clone(), Box::new(Fixed(v)));
            self.connect(
                Endpoint {
                    block: name,
                    port: Some("y".into()),
                    range: None,
                },
                dst,
            );
        }
    }
}

/// One torn loop, by block index: its tears and the blocks on it.
#[derive(Debug, Clone)]
pub(crate) struct TornLoop {
    pub tears: Vec<usize>,
    pub blocks: Vec<usize>,
}

impl DiagramBuilder {
    /// Tears every loop of direct-feedthrough connections among the builder's blocks: for each strongly
    /// connected component, the connections into its first block from inside it are routed through a
    /// `Tear` block, until no loop is left. Gives the loops torn (empty when there were none).
    pub(super) fn tear_loops(&mut self) -> Vec<TornLoop> {
        let mut torn = Vec::new();
        for _round in 0..64 {
            let ifaces: Vec<Interface> = self.blocks.iter().map(|(_, b)| b.interface()).collect();
            let index = self.name_index();
            let port_of = |e: &Endpoint, outputs: bool, b: usize| -> Option<usize> {
                let f = &ifaces[b];
                port_index(if outputs { &f.outputs } else { &f.inputs }, e)
            };
            // Feedthrough edges (source block, destination block, link index).
            let mut g: DiGraph<usize, usize> = DiGraph::new();
            let nodes: Vec<NodeIndex> = (0..self.blocks.len()).map(|i| g.add_node(i)).collect();
            for (li, (src, dst)) in self.links.iter().enumerate() {
                let (Some(&s), Some(&d)) =
                    (index.get(src.block.as_str()), index.get(dst.block.as_str()))
                else {
                    continue;
                };
                let Some(dp) = port_of(dst, false, d) else {
                    continue;
                };
                if port_of(src, true, s).is_some() && ifaces[d].inputs[dp].feedthrough {
                    g.add_edge(nodes[s], nodes[d], li);
                }
            }
            let loops: Vec<Vec<NodeIndex>> = tarjan_scc(&g)
                .into_iter()
                .filter(|c| c.len() > 1 || g.contains_edge(c[0], c[0]))
                .collect();
            if loops.is_empty() {
                break;
            }
            for scc in loops {
                let mut blocks: Vec<usize> = scc.iter().map(|&n| g[n]).collect();
                blocks.sort_unstable();
                let first = blocks[0];
                let cut: Vec<usize> = g
                    .edge_indices()
                    .filter_map(|e| {
                        let (a, b) = g.edge_endpoints(e)?;
                        (g[b] == first && scc.contains(&a)).then_some(g[e])
                    })
                    .collect();
                let mut tears = Vec::new();
                for li in cut {
                    let name = format!("{}.tear{}", self.blocks[first].0, li);
                    let t = self.blocks.len();
                    self.blocks.push((name.clone(), Box::new(Tear)));
                    self.declared.push(None);
                    let (src, dst) = self.links[li].clone();
                    self.links[li] = (src, endpoint(&name, "u"));
                    self.links.push((endpoint(&name, "y"), dst));
                    tears.push(t);
                }
                // A later round may tear a loop that the same blocks still close: merge by overlap.
                match torn
                    .iter_mut()
                    .find(|l: &&mut TornLoop| l.blocks.iter().any(|b| blocks.contains(b)))
                {
                    Some(l) => {
                        l.tears.extend(tears);
                        l.blocks.extend(blocks);
                        l.blocks.sort_unstable();
                        l.blocks.dedup();
                    }
                    None => torn.push(TornLoop { tears, blocks }),
                }
            }
        }
        torn
    }
}

/// The endpoint `block.port`.
fn endpoint(block: &str, port: &str) -> Endpoint {
    Endpoint {
        block: block.to_string(),
        port: Some(port.to_string()),
        range: None,
    }
}
