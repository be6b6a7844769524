//! Bad mechanism files: each error names the file position and the body or joint concerned, and nothing
//! panics. Each case is (what, file text, expected `line:col`, words the message must contain).

use glide_multibody::parse;

const BODY: &str = r#"Body(name: "arm", mass: 1.0, com: (0.1, 0, 0), inertia: Diagonal(1e-3, 1e-3, 1e-3),
             frames: { "tip": (origin: (0.2, 0, 0)) })"#;

fn mech(bodies: &str, joints: &str) -> String {
    format!(
        "Mechanism(\n    bodies: [\n        {bodies},\n    ],\n    joints: [\n        {joints},\n    ],\n)\n"
    )
}

#[test]
fn bad_mechanism_files_are_reported_with_position_and_subject() {
    let arm_pin = r#"Joint(name: "pin", type: Revolute, parent: "ground", child: "arm")"#;
    let cases: Vec<(&str, String, &str, Vec<&str>)> = vec![
        (
            "unknown frame",
            mech(BODY, r#"Joint(name: "pin", type: Revolute, parent: "ground", child: "arm.elbow")"#),
            "7:69",
            vec!["joint `pin`", "unknown frame `elbow` on body `arm`", "frames: origin, tip"],
        ),
        (
            "unknown body",
            mech(BODY, r#"Joint(name: "pin", type: Revolute, parent: "grund", child: "arm")"#),
            "7:52",
            vec!["joint `pin`", "unknown body `grund`", "bodies: ground, arm"],
        ),
        (
            "body not connected to ground",
            mech(
                &format!("{BODY},\n        Body(name: \"loose\", mass: 1.0, inertia: Diagonal(1, 1, 1))"),
                arm_pin,
            ),
            "5:20",
            vec!["body `loose`", "not connected to the ground"],
        ),
        (
            "zero-length axis",
            mech(BODY, r#"Joint(name: "pin", type: Revolute, parent: "ground", child: "arm", axis: (0, 0, 0))"#),
            "7:82",
            vec!["joint `pin`", "axis has zero length"],
        ),
        (
            "non-positive-definite inertia",
            mech(r#"Body(name: "arm", mass: 1.0, inertia: Diagonal(1e-3, -1e-3, 1e-3))"#, arm_pin),
            "3:47",
            vec!["body `arm`", "not positive definite"],
        ),
        (
            "impossible principal moments",
            mech(r#"Body(name: "arm", mass: 1.0, inertia: Diagonal(1.0, 0.1, 0.1))"#, arm_pin),
            "3:47",
            vec!["body `arm`", "triangle inequality"],
        ),
        (
            "negative mass",
            mech(r#"Body(name: "arm", mass: -1.0, inertia: Diagonal(1, 1, 1))"#, arm_pin),
            "3:33",
            vec!["body `arm`", "mass must be positive"],
        ),
        (
            "duplicate joint",
            mech(BODY, &format!("{arm_pin},\n        {arm_pin}")),
            "8:21",
            vec!["joint `pin`", "duplicate joint name"],
        ),
        (
            "a drive on a compound joint",
            mech(BODY, r#"Joint(name: "ball", type: Spherical, parent: "ground", child: "arm", actuation: Force)"#),
            "7:89",
            vec!["joint `ball`", "a Spherical joint takes no `actuation`"],
        ),
        (
            "a universal joint without its second axis",
            mech(BODY, r#"Joint(name: "cross", type: Universal, parent: "ground", child: "arm")"#),
            "7:9",
            vec!["joint `cross`", "needs `axis2`"],
        ),
        (
            "a second axis not perpendicular to the first",
            mech(
                BODY,
                r#"Joint(name: "cross", type: Universal, parent: "ground", child: "arm", axis2: (0, 1, 1))"#,
            ),
            "7:86",
            vec!["joint `cross`", "must be perpendicular to `axis`"],
        ),
        (
            "initial values that do not fit a compound joint's parts",
            mech(
                BODY,
                r#"Joint(name: "ball", type: Spherical, parent: "ground", child: "arm", initials: [0.1, 0.2])"#,
            ),
            "7:88",
            vec!["joint `ball`", "has 3 parts", "`initials` needs 3 finite values"],
        ),
        (
            "initial values for a compound joint that closes a loop",
            mech(
                BODY,
                r#"Joint(name: "pin", type: Revolute, parent: "ground", child: "arm"),
        Joint(name: "ball", type: Spherical, parent: "ground", child: "arm", initials: [0.1, 0.2, 0.3])"#,
            ),
            "8:88",
            vec!["joint `ball`", "closes a loop", "`initials`"],
        ),
        (
            "a compound joint's part named like another joint",
            mech(
                &format!("{BODY},\n        Body(name: \"hand\", mass: 1.0, inertia: Diagonal(1, 1, 1))"),
                r#"Joint(name: "c", type: Cylindrical, parent: "ground", child: "arm"),
        Joint(name: "c.2", type: Revolute, parent: "arm.tip", child: "hand")"#,
            ),
            "9:21",
            vec!["duplicate joint name `c.2`"],
        ),
        (
            "unknown field",
            mech(BODY, r#"Joint(name: "pin", type: Revolute, parent: "ground", child: "arm", axle: (0, 1, 0))"#),
            "7:76",
            vec!["Unexpected field named `axle` in `Joint`"],
        ),
        (
            "syntax error",
            "Mechanism(bodies: [".to_string(),
            "1:19",
            vec![],
        ),
        (
            "a loop that cannot close",
            mech(
                BODY,
                r#"Joint(name: "pin", type: Revolute, parent: "ground", child: "arm", axis: (0, 1, 0)),
        Joint(name: "reach", type: Revolute, parent: "arm.tip", child: "ground.far", axis: (0, 1, 0))"#,
            )
            .replace("Mechanism(\n", "Mechanism(\n    ground: { \"far\": (origin: (1.0, 0, 0)) },\n"),
            "9:9",
            vec!["cannot assemble the loop closed by joint `reach`", "stays open"],
        ),
    ];
    for (what, text, at, words) in cases {
        let err = parse(&text, "bad.mech.ron").expect_err(what).to_string();
        assert!(
            err.starts_with(&format!("bad.mech.ron:{at}")),
            "{what}: position in `{err}` (want {at})"
        );
        for w in words {
            assert!(err.contains(w), "{what}: `{w}` missing from `{err}`");
        }
    }
}
