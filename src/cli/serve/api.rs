//! What the control page asks of the robot and the diagrams: the geometry, inverse kinematics, the
//! mechanism drawn at a pose, the controller diagrams on offer with their tunable numbers, and the
//! trajectory a request describes, as RON text for `--replace`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glide_diagram::tree::{self, Kind, Node};
use serde_json::{Value, json};

/// The most waypoints a request's trajectory may have.
const MAX_WAYPOINTS: usize = 1000;

/// The robot's geometry as the page draws it.
pub(super) fn robot_json(r: &glide_ig3::Robot) -> Value {
    json!({"name": r.name, "home": r.home, "stroke": r.stroke, "l1": r.l1, "l2": r.l2, "l": r.l, "d": r.d,
           "branch": r.branch})
}

/// The point `x`, `y`, `z` of a query, each a finite number.
fn query_point(q: &BTreeMap<String, String>) -> Result<[f64; 3], Value> {
    let mut p = [0.0; 3];
    for (i, k) in ["x", "y", "z"].iter().enumerate() {
        match q.get(*k).map(|v| v.trim().parse::<f64>()) {
            Some(Ok(v)) if v.is_finite() => p[i] = v,
            _ => {
                return Err(
                    json!({"ok": false, "error": format!("`{k}` must be a finite number in metres")}),
                );
            }
        }
    }
    Ok(p)
}

/// The robot's bodies at a platform position, as one frame of viewer data: the multibody mechanism
/// assembled there (so the drawing is the model a run simulates, not a separate sketch).
pub(super) fn pose(robot: &glide_ig3::Robot, q: &BTreeMap<String, String>) -> Value {
    let p = match query_point(q) {
        Ok(p) => p,
        Err(e) => return e,
    };
    let built = glide_ig3::dynamics::mechanism_spec(robot, p)
        .map_err(|e| e.to_string())
        .and_then(|spec| glide_multibody::Mechanism::new(&spec).map_err(|e| e.to_string()));
    let mech = match built {
        Ok(m) => m,
        Err(e) => return json!({"ok": false, "error": e}),
    };
    let mut d = glide_multibody::Data::new(&mech);
    d.q.copy_from_slice(mech.q0());
    mech.fk(&mut d);
    let mut row = Vec::new();
    for b in 1..mech.bodies().len() {
        let r = nalgebra::Rotation3::from_matrix_unchecked(d.rot[b]);
        let qu = nalgebra::UnitQuaternion::from_rotation_matrix(&r);
        let x = d.pos[b];
        row.extend([x.x, x.y, x.z, qu.w, qu.i, qu.j, qu.k]);
    }
    let scene = match glide_anim::Scene::of_mechanism(&mech, "jog", Some("platform"), false) {
        Ok(sc) => sc,
        Err(e) => return json!({"ok": false, "error": e}),
    };
    let motion = glide_anim::Motion {
        time: vec![0.0],
        poses: vec![row],
        reference: Vec::new(),
    };
    json!({"ok": true, "view": glide_anim::html::viewer_data(&scene, &motion)})
}

/// The inverse kinematics at the query's point, as `glide ig3 ik --json` prints it.
pub(super) fn ik(robot: &glide_ig3::Robot, q: &BTreeMap<String, String>) -> Value {
    let p = match query_point(q) {
        Ok(p) => p,
        Err(e) => return e,
    };
    match glide_ig3::ik(robot, p) {
        Ok(pose) => json!({"ok": true, "pose": crate::cli::pose_json(robot, &pose)}),
        Err(e) => json!({"ok": false, "error": e.to_string()}),
    }
}

/// Block types whose scalar numbers the page offers for editing.
const TUNABLE: [&str; 3] = ["PID", "Gain", "Circle"];
/// Trajectory block types the page can put in place of a diagram's trajectory.
const TRAJECTORIES: [&str; 3] = ["Circle", "Line", "Waypoints"];

/// What the page needs to know about a diagram: its trajectory block, the blocks assembled at the
/// trajectory's start, and its editable numbers.
pub(super) struct DiagramInfo {
    /// The file name inside the diagrams directory.
    pub file: String,
    /// The trajectory block's name.
    pub trajectory: String,
    /// The blocks whose `initial` pose is set to the trajectory's start.
    pub initial: Vec<String>,
    /// The numbers a request may change (`block.param`, value in the file): its tunable parameters.
    pub params: Vec<(String, f64)>,
    /// The file's stop time.
    pub stop_time: Option<f64>,
}

/// What the page needs of one diagram file, or nothing if it is not a controller diagram for the robot.
fn diagram_info(path: &Path) -> Option<DiagramInfo> {
    let text = tree::read_text(path, tree::MAX_FILE_BYTES).ok()?;
    let doc = tree::parse(&text).ok()?;
    let Some(Node {
        kind: Kind::Map(blocks),
        ..
    }) = doc.field("blocks")
    else {
        return None;
    };
    let mut trajectory = None;
    let mut initial = Vec::new();
    let mut params = Vec::new();
    let mut has_robot = false;
    for (k, b) in blocks {
        let Kind::Str(name) = &k.kind else { continue };
        let Kind::Struct(Some(ty), fields) = &b.kind else {
            continue;
        };
        if TRAJECTORIES.contains(&ty.as_str()) && trajectory.is_none() {
            trajectory = Some(name.clone());
        }
        if ty == "Ig3Mechanism" {
            has_robot = true;
        }
        if (ty == "Ig3Mechanism" || ty == "Ig3InverseDynamics") && b.field("initial").is_some() {
            initial.push(name.clone());
        }
        if TUNABLE.contains(&ty.as_str()) {
            for (f, _, v) in fields {
                if let Kind::Num(x) = v.kind {
                    params.push((format!("{name}.{f}"), x));
                }
            }
        }
    }
    let stop_time = doc.field("stop_time").and_then(|n| match n.kind {
        Kind::Num(x) => Some(x),
        _ => None,
    });
    Some(DiagramInfo {
        file: path.file_name()?.to_str()?.to_string(),
        trajectory: trajectory.filter(|_| has_robot)?,
        initial,
        params,
        stop_time,
    })
}

/// The controller diagrams in `dir`, by file name.
pub(super) fn diagram_list(dir: &Path) -> Vec<DiagramInfo> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    files.sort();
    files
        .iter()
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.ends_with(".ron") && n.matches('.').count() == 1)
        })
        .filter_map(|p| diagram_info(p))
        .collect()
}

/// The controller diagrams as the page lists them.
pub(super) fn diagrams(dir: &Path) -> Value {
    let list: Vec<Value> = diagram_list(dir)
        .into_iter()
        .map(|d| {
            json!({
                "file": d.file,
                "trajectory": d.trajectory,
                "params": d.params.iter().map(|(k, v)| json!({"key": k, "value": v})).collect::<Vec<_>>(),
                "stop_time": d.stop_time,
            })
        })
        .collect();
    json!(list)
}

fn num(v: &Value, key: &str) -> Result<f64, String> {
    v.get(key)
        .and_then(Value::as_f64)
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("trajectory: `{key}` must be a number"))
}

fn point(v: &Value, key: &str) -> Result<[f64; 3], String> {
    let a = v
        .get(key)
        .and_then(Value::as_array)
        .filter(|a| a.len() == 3)
        .ok_or_else(|| format!("trajectory: `{key}` must be three numbers"))?;
    let mut p = [0.0; 3];
    for (i, x) in a.iter().enumerate() {
        p[i] = x
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("trajectory: `{key}` must be three numbers"))?;
    }
    Ok(p)
}

/// A point as RON text.
pub(super) fn ron_point(p: [f64; 3]) -> String {
    format!("({:?}, {:?}, {:?})", p[0], p[1], p[2])
}

/// The trajectory block's RON text and its start point.
pub(super) fn trajectory_block(t: &Value) -> Result<(String, [f64; 3]), String> {
    match t.get("kind").and_then(Value::as_str) {
        Some("circle") => {
            let c = point(t, "center")?;
            let r = num(t, "radius")?;
            let period = num(t, "period")?;
            Ok((
                format!(
                    "Circle(center: {}, radius: {r:?}, plane: \"xy\", period: {period:?}, ramp: 1.0)",
                    ron_point(c)
                ),
                [c[0], c[1] + r, c[2]],
            ))
        }
        Some("line") => {
            let a = point(t, "from")?;
            let b = point(t, "to")?;
            let d = num(t, "duration")?;
            Ok((
                format!(
                    "Line(from: {}, to: {}, start: 0.5, duration: {d:?})",
                    ron_point(a),
                    ron_point(b)
                ),
                a,
            ))
        }
        Some("waypoints") => {
            let pts = t
                .get("points")
                .and_then(Value::as_array)
                .ok_or("trajectory: `points` must be a list of [x, y, z]")?;
            if pts.len() > MAX_WAYPOINTS {
                return Err(format!("trajectory: at most {MAX_WAYPOINTS} waypoints"));
            }
            let mut rows = Vec::new();
            for p in pts {
                let w = point(&json!({ "p": p }), "p")?;
                rows.push(w);
            }
            if rows.len() < 2 {
                return Err("trajectory: waypoints need at least two points".into());
            }
            let dt = num(t, "segment")?;
            let times: Vec<String> = (0..rows.len())
                .map(|i| format!("{:?}", 0.5 + dt * i as f64))
                .collect();
            let text: Vec<String> = rows
                .iter()
                .map(|p| format!("[{:?}, {:?}, {:?}]", p[0], p[1], p[2]))
                .collect();
            Ok((
                format!(
                    "Waypoints(points: [{}], times: [{}])",
                    text.join(", "),
                    times.join(", ")
                ),
                rows[0],
            ))
        }
        _ => Err("trajectory: `kind` must be circle, line or waypoints".into()),
    }
}
