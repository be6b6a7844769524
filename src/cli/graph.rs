//! `glide graph`: the diagram as Graphviz DOT.

use glide_diagram::Loaded;

fn dot_id(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

/// The diagram as Graphviz DOT: one node per block (name, type, execution index), one edge per connection,
/// solid when the destination input has direct feedthrough, dashed otherwise.
pub(crate) fn dot(l: &Loaded) -> String {
    let mut s = format!(
        "digraph {} {{\n  rankdir=LR;\n  node [shape=box, fontname=\"Helvetica\"];\n",
        dot_id(&l.name)
    );
    // Each block's place in the execution order, and each name's block: linear in the diagram's size.
    let mut pos = vec![0; l.blocks.len()];
    for (k, &b) in l.model.execution_order().iter().enumerate() {
        if let Some(p) = pos.get_mut(b) {
            *p = k;
        }
    }
    let index: std::collections::HashMap<&str, usize> = l
        .blocks
        .iter()
        .enumerate()
        .map(|(i, b)| (b.name.as_str(), i))
        .collect();
    for (i, b) in l.blocks.iter().enumerate() {
        let pos = pos[i];
        let st = l.model.sample_time(i);
        s += &format!(
            "  {} [label=\"{}\\n{} #{}\\n{}\"];\n",
            dot_id(&b.name),
            b.name,
            b.type_name,
            pos + 1,
            st
        );
    }
    for link in &l.links {
        let dst = index.get(link.dst.block.as_str()).copied();
        let ft = dst.is_some_and(|d| {
            let info = l.model.block(d);
            let port = link.dst.port.as_deref();
            info.interface
                .inputs
                .iter()
                .enumerate()
                .find(|(k, p)| {
                    port.is_none_or(|q| q == p.name || q.parse::<usize>().ok() == Some(k + 1))
                })
                .is_some_and(|(_, p)| p.feedthrough)
        });
        s += &format!(
            "  {} -> {} [label={}{}];\n",
            dot_id(&link.src.block),
            dot_id(&link.dst.block),
            dot_id(&format!("{} → {}", link.src, link.dst)),
            if ft { "" } else { ", style=dashed" }
        );
    }
    s += "}\n";
    s
}
