//! `glide mech inspect`, `glide ig3 dynamics` and `glide ig3 mech`: look inside a mechanism (coordinates,
//! rank and redundancy, mass matrix, bias forces, accelerations, constraint forces) and the Isoglide3's
//! forward and inverse dynamics from the command line.

use crate::cli::{AFTER_HELP, Exit};
use clap::Subcommand;
use std::path::{Path, PathBuf};

use glide_multibody::{Data, Mechanism};
use serde_json::json;

#[derive(Subcommand, Debug)]
pub(crate) enum MechCmd {
    /// Independent coordinates, rank and redundancy, mass matrix, bias forces, accelerations, reactions.
    #[command(after_help = AFTER_HELP)]
    Inspect {
        /// Mechanism file (.mech.ron).
        file: PathBuf,
        /// Independent coordinates (in the listed order) [default: the assembled configuration].
        #[arg(long, num_args = 1.., allow_negative_numbers = true)]
        q: Option<Vec<f64>>,
        /// Their rates [default: the initial velocities].
        #[arg(long, num_args = 1.., allow_negative_numbers = true)]
        qd: Option<Vec<f64>>,
        /// Forces of the actuated joints, file order [default: 0].
        #[arg(long, num_args = 1.., allow_negative_numbers = true)]
        tau: Option<Vec<f64>>,
        /// One JSON object.
        #[arg(long)]
        json: bool,
    },
}

use crate::cli::bad;

fn fmt_vec(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:+.6e}")).collect();
    format!("[{}]", items.join(", "))
}

fn rows(m: &[f64], n: usize) -> Vec<Vec<f64>> {
    (0..n).map(|i| m[i * n..(i + 1) * n].to_vec()).collect()
}

/// Everything `inspect` reports at one state.
struct Report {
    q: Vec<f64>,
    qd: Vec<f64>,
    mass: Vec<f64>,
    bias: Vec<f64>,
    accel: Vec<f64>,
    qdd: Vec<f64>,
    reactions: Vec<f64>,
    drive: Vec<f64>,
    condition: f64,
    residual: f64,
    energy: (f64, f64),
}

/// Below this conditioning a configuration counts as singular (the `Mechanism` block's `singular_warn`).
const SINGULAR_WARN: f64 = 5e-3;

fn evaluate(m: &Mechanism, u: &[f64], ud: &[f64], tau: &[f64]) -> Result<Report, String> {
    let mut d = Data::new(m);
    let guess: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
    m.solve_state(&mut d, u, ud, &guess)
        .map_err(|e| e.to_string())?;
    let nf = m.n_free();
    let nj = m.n_joints();
    let np = m.driven().len();
    let condition = m.conditioning(&mut d);
    let residual = m.residual(&d);
    let energy = m.energy(&mut d);
    let mut q = vec![0.0; nj];
    let mut qd = vec![0.0; nj];
    m.joint_states(&mut d, &mut q, &mut qd);
    // Bias in the free coordinates: the generalized force needed for zero acceleration, actuation aside.
    let mut acc0 = vec![0.0; nf];
    let zeros = vec![0.0; m.actuated().len()];
    m.forward_dynamics(&mut d, &zeros, &vec![0.0; np], &mut acc0)
        .map_err(|e| e.to_string())?;
    let mass = m.reduced_mass(&mut d);
    let mut bias = vec![0.0; nf];
    for a in 0..nf {
        bias[a] = -(0..nf).map(|b| mass[a * nf + b] * acc0[b]).sum::<f64>();
    }
    // The same solved state serves the dynamics with the given forces.
    let mut accel = vec![0.0; nf];
    m.forward_dynamics(&mut d, tau, &vec![0.0; np], &mut accel)
        .map_err(|e| e.to_string())?;
    let mut drive = vec![0.0; np];
    m.multipliers(&mut d, &mut drive);
    let mut qdd = vec![0.0; nj];
    m.joint_accelerations(&mut d, &mut qdd);
    let mut reactions = vec![0.0; 6 * nj];
    m.reactions(&mut d, tau, &mut reactions);
    Ok(Report {
        q,
        qd,
        mass,
        bias,
        accel,
        qdd,
        reactions,
        drive,
        condition,
        residual,
        energy,
    })
}

/// `glide mech inspect`.
pub fn inspect(
    file: &Path,
    q: Option<Vec<f64>>,
    qd: Option<Vec<f64>>,
    tau: Option<Vec<f64>>,
    json_out: bool,
) -> Exit {
    let m = match glide_multibody::load(file) {
        Ok(m) => m,
        Err(e) => return bad(e),
    };
    let ni = m.independent().len();
    let names = m.coord_names();
    let ind_names: Vec<&str> = m.independent().iter().map(|&k| names[k]).collect();
    let dep_names: Vec<&str> = m.dependent().iter().map(|&k| names[k]).collect();
    let u: Vec<f64> = match q {
        Some(v) if v.len() == ni => v,
        Some(v) => {
            return bad(format!(
                "--q needs {ni} values (the independent coordinates {}), got {}",
                ind_names.join(", "),
                v.len()
            ));
        }
        None => m.independent().iter().map(|&k| m.q0()[k]).collect(),
    };
    let ud: Vec<f64> = match qd {
        Some(v) if v.len() == ni => v,
        Some(v) => return bad(format!("--qd needs {ni} values, got {}", v.len())),
        None => m.independent().iter().map(|&k| m.qd0()[k]).collect(),
    };
    let na = m.actuated().len();
    let tau = match tau {
        Some(v) if v.len() == na => v,
        Some(v) => {
            let an: Vec<&str> = m
                .actuated()
                .iter()
                .map(|&j| m.joint(j).name.as_str())
                .collect();
            return bad(format!(
                "--tau needs {na} values (the actuated joints {}), got {}",
                an.join(", "),
                v.len()
            ));
        }
        None => vec![0.0; na],
    };
    if u.iter().chain(&ud).chain(&tau).any(|x| !x.is_finite()) {
        return bad("--q, --qd and --tau must be finite");
    }
    let r = match evaluate(&m, &u, &ud, &tau) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {}: {e}", file.display());
            return Exit::SimFailed;
        }
    };
    let diag = m.diagnostics();
    let nf = m.n_free();
    let joint_names: Vec<&str> = m.joints().map(|j| j.name.as_str()).collect();
    let actuated: Vec<&str> = m
        .actuated()
        .iter()
        .map(|&j| m.joint(j).name.as_str())
        .collect();
    let driven: Vec<&str> = m
        .driven()
        .iter()
        .map(|&j| m.joint(j).name.as_str())
        .collect();
    if json_out {
        let mut reactions = serde_json::Map::new();
        for (i, n) in joint_names.iter().enumerate() {
            reactions.insert((*n).to_string(), json!(r.reactions[6 * i..6 * i + 6]));
        }
        let out = json!({
            "name": m.name(),
            "coordinates": names,
            "independent": ind_names,
            "free": ind_names[..nf],
            "dependent": dep_names,
            "actuated": actuated,
            "driven": driven,
            "constraints": diag.constraints,
            "rank": diag.rank,
            "dof": diag.dof,
            "redundant": diag.redundant,
            "singular_values": diag.singular_values,
            "condition": r.condition,
            "singular": r.condition < SINGULAR_WARN,
            "residual": r.residual,
            "joints": joint_names,
            "q": r.q,
            "qd": r.qd,
            "mass_matrix": rows(&r.mass, nf),
            "bias": r.bias,
            "accel": r.accel,
            "qdd": r.qdd,
            "drive": r.drive,
            "reactions": reactions,
            "energy": {"kinetic": r.energy.0, "potential": r.energy.1},
        });
        outln!("{out}");
        return Exit::Ok;
    }
    outln!("mechanism: {} ({})", m.name(), file.display());
    // Compound joints in the tree add massless links (named `joint.link1`, ...) and split into `joint.1`, ...
    let links = m.bodies()[1..].iter().filter(|b| b.mass == 0.0).count();
    let links = if links > 0 {
        format!(" (of which {links} massless links of compound joints)")
    } else {
        String::new()
    };
    outln!(
        "{} bodies{links}, {} joints; {} tree coordinates, {} constraint rows of rank {}: {} degrees of \
         freedom, {} redundant constraints",
        m.bodies().len() - 1,
        m.n_joints(),
        diag.coordinates,
        diag.constraints,
        diag.rank,
        diag.dof,
        diag.redundant
    );
    outln!("independent: {}", ind_names.join(", "));
    outln!("dependent:   {}", dep_names.join(", "));
    if !actuated.is_empty() {
        outln!("actuated:    {}", actuated.join(", "));
    }
    if !driven.is_empty() {
        outln!("driven:      {}", driven.join(", "));
    }
    outln!(
        "singular values of the constraint Jacobian: {}",
        fmt_vec(&diag.singular_values)
    );
    outln!(
        "conditioning {:.4e} (1 well determined, 0 singular), loop-closure residual {:.2e}",
        r.condition,
        r.residual
    );
    if r.condition < SINGULAR_WARN {
        eprintln!(
            "warning: the configuration is singular or close to it (conditioning {:.3e} < {SINGULAR_WARN:e}): \
             the loop closure barely determines the dependent coordinates, and the dynamics below are not reliable",
            r.condition
        );
    }
    outln!();
    outln!("{:<16} {:>16} {:>16} {:>16}", "joint", "q", "qd", "qdd");
    for (i, n) in joint_names.iter().enumerate() {
        outln!(
            "{n:<16} {:>+16.9} {:>+16.9} {:>+16.9}",
            r.q[i],
            r.qd[i],
            r.qdd[i]
        );
    }
    outln!();
    outln!(
        "mass matrix in the free coordinates ({}):",
        ind_names[..nf].join(", ")
    );
    for row in rows(&r.mass, nf) {
        outln!("  {}", fmt_vec(&row));
    }
    outln!(
        "bias forces (needed for zero acceleration, actuation aside): {}",
        fmt_vec(&r.bias)
    );
    outln!(
        "accelerations of the free coordinates: {}",
        fmt_vec(&r.accel)
    );
    if !r.drive.is_empty() {
        outln!("drive forces of the driven joints: {}", fmt_vec(&r.drive));
    }
    outln!();
    outln!(
        "reactions (force the parent applies to the child, N; moment about the child frame, N·m):"
    );
    for (i, n) in joint_names.iter().enumerate() {
        outln!(
            "  {n:<14} F = {}  M = {}",
            fmt_vec(&r.reactions[6 * i..6 * i + 3]),
            fmt_vec(&r.reactions[6 * i + 3..6 * i + 6])
        );
    }
    outln!(
        "energy: kinetic {:.9} J, potential {:.9} J",
        r.energy.0,
        r.energy.1
    );
    Exit::Ok
}

/// The Isoglide3 mechanism at `pose`, with the sliders' positions in its independent list.
fn ig3_mech(r: &glide_ig3::Robot, pose: [f64; 3]) -> Result<(Mechanism, [usize; 3]), String> {
    let spec = glide_ig3::dynamics::mechanism_spec(r, pose).map_err(|e| e.to_string())?;
    let m = Mechanism::new(&spec).map_err(|e| e.to_string())?;
    let names = m.coord_names();
    let mut ord = [0usize; 3];
    for (i, &k) in m.independent().iter().enumerate() {
        if let Some(s) = names[k].strip_prefix("slider") {
            let s: usize = s.parse().map_err(|_| "slider name".to_string())?;
            ord[s - 1] = i;
        }
    }
    Ok((m, ord))
}

/// `glide ig3 dynamics`.
pub fn ig3_dynamics(
    r: &glide_ig3::Robot,
    pose: [f64; 3],
    vel: [f64; 3],
    force: Option<[f64; 3]>,
    accel: Option<[f64; 3]>,
    json_out: bool,
) -> Exit {
    if pose
        .iter()
        .chain(&vel)
        .chain(force.iter().flatten())
        .chain(accel.iter().flatten())
        .any(|x| !x.is_finite())
    {
        return bad("--pose, --vel, --force and --accel must be finite");
    }
    // A leg at (or near) its singular configuration: the links fold, the mass matrix in P loses rank and
    // the forces are not defined. Refused, naming the leg and its margin |sin(θi2 − θi1)|.
    if let Some((leg, margin)) = glide_ig3::kinematics::margins(r, pose)
        .iter()
        .enumerate()
        .filter_map(|(i, m)| m.map(|m| (i + 1, m)))
        .find(|&(_, m)| m < SINGULAR_WARN)
    {
        return bad(format!(
            "the pose ({}, {}, {}) is singular for leg {leg} (margin {margin:.6} < {SINGULAR_WARN}): the mass \
             matrix and the forces are not defined there; `glide ig3 ik` shows every leg's margin",
            pose[0], pose[1], pose[2]
        ));
    }
    let (m, ord) = match ig3_mech(r, pose) {
        Ok(v) => v,
        Err(e) => return bad(e),
    };
    let mut d = Data::new(&m);
    let guess: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
    let to_ind = |p: [f64; 3]| {
        let mut u = [0.0; 3];
        for s in 0..3 {
            u[ord[s]] = p[s];
        }
        u
    };
    let from_ind = |u: &[f64]| [u[ord[0]], u[ord[1]], u[ord[2]]];
    let run = |d: &mut Data, v: [f64; 3], acc: [f64; 3]| -> Result<[f64; 3], String> {
        m.solve_state(d, &to_ind(pose), &to_ind(v), &guess)
            .map_err(|e| e.to_string())?;
        let mut f = [0.0; 3];
        m.inverse_dynamics(d, &to_ind(acc), &mut f)
            .map_err(|e| e.to_string())?;
        Ok(f)
    };
    let stat = match run(&mut d, [0.0; 3], [0.0; 3]) {
        Ok(f) => f,
        Err(e) => return bad(e),
    };
    let mut mass = [[0.0; 3]; 3];
    for c in 0..3 {
        let mut e = [0.0; 3];
        e[c] = 1.0;
        let f = match run(&mut d, [0.0; 3], e) {
            Ok(f) => f,
            Err(e) => return bad(e),
        };
        for row in 0..3 {
            mass[row][c] = f[row] - stat[row];
        }
    }
    let (key, result) = if let Some(f) = force {
        if let Err(e) = m.solve_state(&mut d, &to_ind(pose), &to_ind(vel), &guess) {
            return bad(e);
        }
        let mut udd = [0.0; 3];
        if let Err(e) = m.forward_dynamics(&mut d, &f, &[], &mut udd) {
            return bad(e);
        }
        ("accel", from_ind(&udd))
    } else {
        let acc = accel.unwrap_or([0.0; 3]);
        match run(&mut d, vel, acc) {
            Ok(f) => ("force", f),
            Err(e) => return bad(e),
        }
    };
    if json_out {
        outln!(
            "{}",
            json!({"mass_matrix": mass, "static_force": stat, key: result, "pose": pose, "vel": vel})
        );
        return Exit::Ok;
    }
    outln!(
        "robot: {} (multibody model: {} redundant constraints)",
        r.name,
        m.diagnostics().redundant
    );
    outln!(
        "pose P = ({:.6}, {:.6}, {:.6}) m, velocity ({:.6}, {:.6}, {:.6}) m/s",
        pose[0],
        pose[1],
        pose[2],
        vel[0],
        vel[1],
        vel[2]
    );
    outln!("mass matrix in P (kg):");
    for row in mass {
        outln!("  {}", fmt_vec(&row));
    }
    outln!("static force to hold the pose (N): {}", fmt_vec(&stat));
    match key {
        "accel" => outln!("platform acceleration (m/s²): {}", fmt_vec(&result)),
        _ => outln!("actuator forces (N): {}", fmt_vec(&result)),
    }
    Exit::Ok
}

/// `glide ig3 mech`: the Isoglide3 mechanism file.
pub fn ig3_mech_file(r: &glide_ig3::Robot, pose: [f64; 3], out: Option<&Path>) -> Exit {
    let spec = match glide_ig3::dynamics::mechanism_spec(r, pose) {
        Ok(s) => s,
        Err(e) => return bad(e),
    };
    if let Err(e) = Mechanism::new(&spec) {
        return bad(e);
    }
    let text = mech_file_text(r, pose, &spec);
    match out {
        Some(p) => match std::fs::write(p, text) {
            Ok(()) => {
                outln!("wrote {}", p.display());
                Exit::Ok
            }
            Err(e) => bad(format!("cannot write {}: {e}", p.display())),
        },
        None => {
            out!("{text}");
            Exit::Ok
        }
    }
}

/// The text of an Isoglide3 mechanism file, with a header saying where it comes from.
pub fn mech_file_text(
    r: &glide_ig3::Robot,
    pose: [f64; 3],
    spec: &glide_multibody::MechanismSpec,
) -> String {
    let body = ron::ser::to_string_pretty(
        spec,
        ron::ser::PrettyConfig::default()
            .struct_names(true)
            .new_line("\n".to_string())
            .indentor("    ".to_string()),
    )
    .unwrap_or_default();
    format!(
        "// The Isoglide3 as a multibody mechanism, generated by `glide ig3 mech` from the robot design \
         \"{}\"\n// assembled at P = ({}, {}, {}). Regenerate with: glide ig3 mech --out <file>\n{body}\n",
        r.name, pose[0], pose[1], pose[2]
    )
}
