//! Bus signals: a BusCreator bundling named signals (one a nested bus), the bus passed into a subsystem
//! through one Inport, and a BusSelector taking elements back out, run by the real CLI; the values out
//! must be the values in. And the errors a wrong layout, selection or width gets.

#[path = "common/diagrams.rs"]
mod diagrams;
use diagrams::{run_files as run, text};

const SELECT: &str = r#"Diagram(
    variables: { "bus": { "x": 1 } },
    blocks: {
        "b": Inport(),
        "pick": BusSelector(elements: Var("bus"), select: ["dq", "arm.b"]),
        "dq": Outport(index: 1),
        "armb": Outport(index: 2),
    },
    connections: [("b", "pick"), ("pick.dq", "dq"), ("pick.arm.b", "armb")],
)"#;

/// The top diagram with the bus layout `layout` and the selector subsystem; `extra` replaces the `q`
/// source's value.
fn top(layout: &str, q: &str) -> String {
    format!(
        r#"Diagram(stop_time: 1.0,
        variables: {{ "State": {layout} }},
        blocks: {{
            "q": Constant(value: {q}),
            "dq": Sine(),
            "arm": Constant(value: [4.0, 5.0, 6.0]),
            "make": BusCreator(elements: Var("State")),
            "sel": Subsystem(file: "sel.ron", bus: Var("State")),
            "scope": Scope(inputs: 3),
        }},
        connections: [("q", "make.q"), ("dq", "make.dq"), ("arm", "make.arm"),
            ("make", ["sel.b", "scope.in3"]), ("sel.dq", "scope.in1"), ("sel.armb", "scope.in2")])"#
    )
}

const LAYOUT: &str = r#"{ "q": 2, "dq": 1, "arm": { "a": 1, "b": 2 } }"#;

/// Every row: the selected `dq` is the sine that went in, `arm.b` is the last two values of `arm`, and the
/// bus is q, dq, arm in layout order.
#[test]
fn a_bus_carries_named_signals_through_a_subsystem() {
    let (o, out) = run(
        "ok",
        &[("sel.ron", SELECT), ("d.ron", &top(LAYOUT, "[1.0, 2.0]"))],
    );
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(out.join("scope.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time,sel/dq.y[0],sel/armb.y[0],sel/armb.y[1],make.y[0],make.y[1],make.y[2],make.y[3],make.y[4],make.y[5]"
    );
    let mut rows = 0;
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        // The sine at the logged time (printed to 17 digits, so to rounding).
        assert!((v[1] - v[0].sin()).abs() < 1e-15, "dq at t = {}", v[0]);
        assert_eq!(&v[2..4], &[5.0, 6.0]);
        assert_eq!(&v[4..], &[1.0, 2.0, v[1], 4.0, 5.0, 6.0]);
        rows += 1;
    }
    assert!(rows > 100);
}

/// A wrong layout, an unknown selection and a signal of the wrong width are load errors naming the block.
#[test]
fn bus_mistakes_are_reported() {
    let cases = [
        (
            "unknown",
            top(LAYOUT, "[1.0, 2.0]"),
            SELECT.replace("arm.b", "arm.c"),
            "the bus has no element `arm.c`; its elements: q, dq, arm, arm.a, arm.b",
        ),
        (
            "width",
            top(LAYOUT, "[1.0, 2.0, 3.0]"),
            SELECT.to_string(),
            "make.q",
        ),
        (
            "zero",
            top(
                r#"{ "q": 0, "dq": 1, "arm": { "a": 1, "b": 2 } }"#,
                "[1.0, 2.0]",
            ),
            SELECT.to_string(),
            "a width is a whole number from 1",
        ),
        (
            "notmap",
            top("[2, 1]", "[1.0, 2.0]"),
            SELECT.to_string(),
            "a bus layout is a map",
        ),
    ];
    for (tag, d, sel, want) in cases {
        let (o, _) = run(tag, &[("sel.ron", &sel), ("d.ron", &d)]);
        assert!(!o.status.success(), "{tag}");
        assert_eq!(o.status.code(), Some(2), "{tag}");
        assert!(text(&o).contains(want), "{tag}: {}", text(&o));
    }
}
