//! Sample times in Simulink's sense: continuous, discrete `[period, offset]`, inherited and constant.

use std::fmt;

/// When a block computes its outputs and updates its discrete state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SampleTime {
    /// Evaluated at every solver step and stage (Simulink sample time `0`).
    Continuous,
    /// Evaluated at `offset + k * period`, `k = 0, 1, ...`, and held in between (Simulink `[period, offset]`).
    Discrete {
        /// Sample period in seconds, `> 0`.
        period: f64,
        /// Offset of the first hit in seconds, `0 <= offset < period`.
        offset: f64,
    },
    /// Taken from the blocks that drive this one (Simulink `-1`); resolved when the diagram is compiled.
    Inherited,
    /// Computed once at initialisation and never again (Simulink `inf`).
    Constant,
    /// Run at the triggers of the triggered subsystem the block is in (Simulink's triggered sample time):
    /// what compilation resolves such a block to; a block never declares it.
    Triggered,
}

impl SampleTime {
    /// A discrete sample time with zero offset.
    pub fn discrete(period: f64) -> Self {
        SampleTime::Discrete {
            period,
            offset: 0.0,
        }
    }

    /// Checks that a discrete period and offset are usable (and that a block does not declare
    /// [`SampleTime::Triggered`], which only compilation gives).
    pub fn validate(&self) -> Result<(), String> {
        if *self == SampleTime::Triggered {
            return Err("a block cannot declare a triggered sample time; it inherits it from its triggered subsystem".into());
        }
        if let SampleTime::Discrete { period, offset } = *self {
            if !(period.is_finite() && period > 0.0) {
                return Err(format!(
                    "sample period must be finite and > 0, got {period}"
                ));
            }
            if !(offset.is_finite() && offset >= 0.0 && offset < period) {
                return Err(format!(
                    "sample offset must satisfy 0 <= offset < period ({period}), got {offset}"
                ));
            }
        }
        Ok(())
    }
}

impl fmt::Display for SampleTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SampleTime::Continuous => write!(f, "continuous"),
            SampleTime::Discrete { period, offset } if *offset == 0.0 => {
                write!(f, "discrete {period} s")
            }
            SampleTime::Discrete { period, offset } => write!(f, "discrete [{period}, {offset}] s"),
            SampleTime::Inherited => write!(f, "inherited"),
            SampleTime::Constant => write!(f, "constant"),
            SampleTime::Triggered => write!(f, "triggered"),
        }
    }
}
