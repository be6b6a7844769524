//! The Isoglide3 parallel robot (IG3PR) of Stan, Manic, Mătieş and Bălan: three PRRR legs with sliders along
//! X, Y and Z, a platform that keeps its orientation, and closed-form kinematics.
//!
//! [`robot`] holds the design, [`kinematics`] the inverse and forward kinematics, joint rates and
//! accelerations and singularity margins, [`dynamics`] the multibody mechanism and the analytic model, [`workspace`] the grid workspace, [`trajectory`] Cartesian
//! trajectories. With the default `blocks` feature, [`blocks`] makes them diagram blocks.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

#[cfg(feature = "blocks")]
pub mod blocks;
#[cfg(feature = "dynamics")]
pub mod dynamics;
pub mod kinematics;
pub mod png;
pub mod robot;
pub mod trajectory;
pub mod workspace;

pub use kinematics::{KinError, Pose, fk, ik, joint_accels, joint_rates, margins};
pub use robot::{Masses, Robot, RobotError};
