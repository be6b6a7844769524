//! Goto and From tags, run by the real CLI: a local tag within one file, a global tag reaching into a
//! subsystem, and the errors for a tag not visible, a tag sent twice and a missing tag.

#[path = "common/diagrams.rs"]
mod diagrams;
use diagrams::{run_files as run, text};

/// Inside the subsystem a From reads the global tag `t` (the clock) and doubles it.
const SUB: &str = r#"Diagram(blocks: { "f": From(tag: "t"), "k": Gain(k: 2.0), "y": Outport() },
    connections: [("f", "k"), ("k", "y")])"#;

/// The top: the clock sent under `t` (`visibility` as given) and read back by a local From, and the
/// subsystem's output.
fn top(visibility: &str) -> String {
    format!(
        r#"Diagram(stop_time: 1.0, output: (interval: 0.1),
        blocks: {{
            "clock": Clock(), "send": Goto(tag: "t"{visibility}), "here": From(tag: "t"),
            "sub": Subsystem(file: "sub.ron"), "scope": Scope(inputs: 2),
        }},
        connections: [("clock", "send"), ("here", "scope.in1"), ("sub.y", "scope.in2")])"#
    )
}

/// The local From gives the clock, the subsystem twice the clock: as if connected.
#[test]
fn a_global_tag_reaches_into_a_subsystem() {
    let (o, out) = run(
        "global",
        &[
            ("sub.ron", SUB),
            ("d.ron", &top(r#", visibility: "global""#)),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(out.join("scope.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 11);
    for r in &rows {
        assert_eq!(r[1], r[0], "From gives the clock");
        assert_eq!(r[2], 2.0 * r[0], "the subsystem doubles it");
    }
}

/// A local tag is not visible in a subsystem; a tag sent twice and a From without a tag are errors, each
/// naming the block and the file.
#[test]
fn tag_mistakes_are_reported() {
    let (o, _) = run("local", &[("sub.ron", SUB), ("d.ron", &top(""))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("no Goto with tag `t` is visible here"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("sub.ron"), "{}", text(&o));
    let twice = top(r#", visibility: "global""#).replace(
        r#""here": From(tag: "t"),"#,
        r#""here": From(tag: "t"), "again": Goto(tag: "t", visibility: "global"),"#,
    );
    let twice = twice.replace(r#"("clock", "send"),"#, r#"("clock", ["send", "again"]),"#);
    let (o, _) = run("twice", &[("sub.ron", SUB), ("d.ron", &twice)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("Goto tag `t` is already sent by `send`"),
        "{}",
        text(&o)
    );
    let (o, _) = run(
        "notag",
        &[
            ("sub.ron", &SUB.replace(r#"From(tag: "t")"#, "From()")),
            ("d.ron", &top(r#", visibility: "global""#)),
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("From needs `tag: \"name\"`"),
        "{}",
        text(&o)
    );
}
