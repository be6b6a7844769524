//! `glide ig3`: the Isoglide3's inverse and forward kinematics, workspace, dynamics and mechanism file,
//! from a robot file or the built-in design.

use crate::cli::bad;
use crate::cli::{AFTER_HELP, Exit};
use clap::Subcommand;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub(crate) struct RobotArgs {
    /// Robot file (RON) [default: the built-in design, as diagrams/robots/isoglide3.ron].
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Override a robot number: l1, l2, l, d, home, stroke, branch (e.g. `--set l1=0.6`), repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Assembly branch per leg, e.g. `1,-1,1`.
    #[arg(long, allow_hyphen_values = true)]
    branch: Option<String>,
}

#[derive(Subcommand, Debug)]
pub(crate) enum Ig3Cmd {
    /// Inverse kinematics: slider positions, passive angles and margins for a platform position.
    #[command(after_help = AFTER_HELP)]
    Ik {
        /// x, m.
        #[arg(allow_negative_numbers = true)]
        x: f64,
        /// y, m.
        #[arg(allow_negative_numbers = true)]
        y: f64,
        /// z, m.
        #[arg(allow_negative_numbers = true)]
        z: f64,
        #[command(flatten)]
        robot: RobotArgs,
        /// One JSON object: {"p", "d", "theta", "margin", ...}.
        #[arg(long)]
        json: bool,
    },
    /// Forward kinematics: platform position, passive angles and margins for slider positions.
    #[command(after_help = AFTER_HELP)]
    Fk {
        /// d1, m.
        #[arg(allow_negative_numbers = true)]
        d1: f64,
        /// d2, m.
        #[arg(allow_negative_numbers = true)]
        d2: f64,
        /// d3, m.
        #[arg(allow_negative_numbers = true)]
        d3: f64,
        #[command(flatten)]
        robot: RobotArgs,
        /// One JSON object: {"p", "d", "theta", "margin", ...}.
        #[arg(long)]
        json: bool,
    },
    /// Dynamics at a pose: forward (platform acceleration for slider forces) or inverse (slider forces for a
    /// platform acceleration), with the 3×3 mass matrix in P and the static forces holding the pose.
    #[command(after_help = AFTER_HELP)]
    Dynamics {
        /// Platform position, m.
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_negative_numbers = true, required = true)]
        pose: Vec<f64>,
        /// Platform velocity, m/s [default: 0].
        #[arg(long, num_args = 3, value_names = ["VX", "VY", "VZ"], allow_negative_numbers = true)]
        vel: Option<Vec<f64>>,
        /// Slider forces, N: forward dynamics.
        #[arg(long, num_args = 3, value_names = ["F1", "F2", "F3"], allow_negative_numbers = true, conflicts_with = "accel")]
        force: Option<Vec<f64>>,
        /// Platform acceleration, m/s²: inverse dynamics [default: 0].
        #[arg(long, num_args = 3, value_names = ["AX", "AY", "AZ"], allow_negative_numbers = true)]
        accel: Option<Vec<f64>>,
        #[command(flatten)]
        robot: RobotArgs,
        /// One JSON object: {"mass_matrix", "static_force", "accel" | "force"}.
        #[arg(long)]
        json: bool,
    },
    /// Write the robot as a multibody mechanism file (.mech.ron), assembled at a pose.
    Mech {
        /// Platform position to assemble at, m [default: home].
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_negative_numbers = true)]
        pose: Option<Vec<f64>>,
        /// Output file [default: standard output].
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        robot: RobotArgs,
    },
    /// The workspace on a grid: volume, bounding box, CSV point cloud, PNG margin maps.
    Workspace {
        /// Grid spacing, m.
        #[arg(long, default_value_t = 0.01)]
        resolution: f64,
        /// Minimum leg margin |sin(θi2 - θi1)| for a point to count.
        #[arg(long, default_value_t = 0.2)]
        margin: f64,
        /// Point the slice planes pass through, `x,y,z` [default: the home pose].
        #[arg(long, allow_hyphen_values = true)]
        slice: Option<String>,
        /// Output directory [default: out/ig3_workspace].
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        robot: RobotArgs,
    },
}

pub(crate) fn parse_list(s: &str, what: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("{what}: `{t}` is not a number"))
        })
        .collect()
}

pub(crate) fn robot_of(a: &RobotArgs) -> Result<glide_ig3::Robot, String> {
    let mut r = match &a.robot {
        Some(p) => glide_ig3::Robot::load(p).map_err(|e| e.to_string())?,
        None => glide_ig3::Robot::default(),
    };
    for s in &a.set {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| format!("--set {s}: expected NAME=VALUE"))?;
        let vals = parse_list(
            v.trim()
                .trim_start_matches(['[', '('])
                .trim_end_matches([']', ')']),
            &format!("--set {k}"),
        )?;
        r.set(k.trim(), &vals).map_err(|e| e.to_string())?;
    }
    if let Some(b) = &a.branch {
        let v = parse_list(b, "--branch")?;
        r.set("branch", &v).map_err(|e| e.to_string())?;
    }
    Ok(r)
}

pub(crate) fn pose_json(r: &glide_ig3::Robot, pose: &glide_ig3::Pose) -> serde_json::Value {
    serde_json::json!({
        "p": pose.p,
        "d": pose.d,
        "theta": pose.theta,
        "margin": pose.margin,
        "min_margin": pose.min_margin(),
        "reach": pose.reach,
        "branch": r.branch,
    })
}

fn print_pose(r: &glide_ig3::Robot, pose: &glide_ig3::Pose, json: bool) {
    if json {
        outln!("{}", pose_json(r, pose));
        return;
    }
    outln!("robot: {}", r.name);
    outln!(
        "p      = ({:.6}, {:.6}, {:.6}) m",
        pose.p[0],
        pose.p[1],
        pose.p[2]
    );
    outln!(
        "d      = ({:.6}, {:.6}, {:.6}) m",
        pose.d[0],
        pose.d[1],
        pose.d[2]
    );
    for i in 0..3 {
        outln!(
            "leg {}: θ{}1 = {:+.6} rad, θ{}2 = {:+.6} rad, reach {:.6} m, margin {:.6} (branch {:+})",
            i + 1,
            i + 1,
            pose.theta[i][0],
            i + 1,
            pose.theta[i][1],
            pose.reach[i],
            pose.margin[i],
            r.branch[i]
        );
    }
    outln!("minimum margin {:.6}", pose.min_margin());
}

pub(crate) fn ig3(cmd: Ig3Cmd) -> Exit {
    match cmd {
        Ig3Cmd::Ik {
            x,
            y,
            z,
            robot,
            json,
        }
        | Ig3Cmd::Fk {
            d1: x,
            d2: y,
            d3: z,
            robot,
            json,
        } => {
            let r = match robot_of(&robot) {
                Ok(r) => r,
                Err(m) => return bad(m),
            };
            match glide_ig3::ik(&r, [x, y, z]) {
                Ok(pose) => {
                    print_pose(&r, &pose, json);
                    Exit::Ok
                }
                Err(e) => bad(e.to_string()),
            }
        }
        Ig3Cmd::Dynamics {
            pose,
            vel,
            force,
            accel,
            robot,
            json,
        } => {
            let r = match robot_of(&robot) {
                Ok(r) => r,
                Err(m) => return bad(m),
            };
            let three = |v: &[f64]| [v[0], v[1], v[2]];
            crate::cli::mech::ig3_dynamics(
                &r,
                three(&pose),
                vel.as_deref().map_or([0.0; 3], three),
                force.as_deref().map(three),
                accel.as_deref().map(three),
                json,
            )
        }
        Ig3Cmd::Mech { pose, out, robot } => {
            let r = match robot_of(&robot) {
                Ok(r) => r,
                Err(m) => return bad(m),
            };
            let p = pose.map_or(r.home, |v| [v[0], v[1], v[2]]);
            crate::cli::mech::ig3_mech_file(&r, p, out.as_deref())
        }
        Ig3Cmd::Workspace {
            resolution,
            margin,
            slice,
            out,
            robot,
        } => {
            let r = match robot_of(&robot) {
                Ok(r) => r,
                Err(m) => return bad(m),
            };
            if !(resolution.is_finite() && resolution > 0.0) {
                return bad(format!("--resolution must be > 0, got {resolution}"));
            }
            if !(0.0..=1.0).contains(&margin) {
                return bad(format!("--margin must be in [0, 1], got {margin}"));
            }
            let cells = (0..3)
                .map(|i| (2.0 * r.stroke[i] / resolution).round().max(1.0))
                .product::<f64>();
            if cells > 2e9 {
                return bad(format!(
                    "a grid of {cells:.0} cells is too large; use a coarser --resolution"
                ));
            }
            let at = match slice.as_deref().map(|s| parse_list(s, "--slice")) {
                None => r.home,
                Some(Ok(v)) if v.len() == 3 => [v[0], v[1], v[2]],
                Some(Ok(v)) => return bad(format!("--slice needs x,y,z, got {} numbers", v.len())),
                Some(Err(m)) => return bad(m),
            };
            let dir = out.unwrap_or_else(|| PathBuf::from("out/ig3_workspace"));
            if let Err(e) = std::fs::create_dir_all(&dir) {
                return bad(format!("cannot create {}: {e}", dir.display()));
            }
            let t0 = Instant::now();
            let ws = glide_ig3::workspace::Workspace::compute(&r, resolution, margin);
            let n = ws.count();
            let elapsed = t0.elapsed();
            outln!("robot: {}", r.name);
            outln!(
                "grid {}×{}×{} cells of {resolution} m over the stroke box, margin ≥ {margin}: computed in {:.1} ms",
                ws.n[0],
                ws.n[1],
                ws.n[2],
                elapsed.as_secs_f64() * 1e3
            );
            outln!(
                "workspace: {n} cells, volume {:.6} m^3 ({:.1} L)",
                ws.volume(),
                ws.volume() * 1e3
            );
            match ws.bounding_box() {
                Some((lo, hi)) => outln!(
                    "bounding box (cell centres): x [{:.3}, {:.3}], y [{:.3}, {:.3}], z [{:.3}, {:.3}] m",
                    lo[0],
                    hi[0],
                    lo[1],
                    hi[1],
                    lo[2],
                    hi[2]
                ),
                None => outln!("bounding box: empty workspace"),
            }
            let csv = dir.join("workspace.csv");
            if let Err(e) = ws.write_csv(&csv) {
                return bad(format!("cannot write {}: {e}", csv.display()));
            }
            outln!("wrote {}", csv.display());
            match ws.write_slices(&dir, at) {
                Ok(files) => {
                    for f in files {
                        outln!(
                            "wrote {} (slice through ({:.3}, {:.3}, {:.3}))",
                            f.display(),
                            at[0],
                            at[1],
                            at[2]
                        );
                    }
                    Exit::Ok
                }
                Err(e) => bad(format!("cannot write slices: {e}")),
            }
        }
    }
}
