//! Errors of FMU handling: they name the FMU and the FMI function (or step) that failed, with the status
//! and the FMU's last log messages.

/// An error from loading, unpacking or calling an FMU.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("FMU `{fmu}`: {function}: {message}{}", log_suffix(.log))]
pub struct FmiError {
    /// The FMU's model name (or file).
    pub fmu: String,
    /// The FMI function or step.
    pub function: String,
    /// What happened.
    pub message: String,
    /// The FMI status, when a function returned one.
    pub status: Option<i32>,
    /// The FMU's last log messages.
    pub log: Vec<String>,
    /// Not a failure: the FMU asked to terminate the simulation (`terminateSimulation`, or FMI 2's
    /// `fmi2Terminated` status after a discarded step); the run ends there, successfully.
    pub terminated: bool,
}

fn log_suffix(log: &[String]) -> String {
    if log.is_empty() {
        String::new()
    } else {
        format!(
            " (FMU log: {})",
            log[log.len().saturating_sub(3)..].join(" | ")
        )
    }
}

impl FmiError {
    /// An error of `function` of `fmu`.
    pub fn new(fmu: &str, function: &str, message: String) -> FmiError {
        FmiError {
            fmu: fmu.to_string(),
            function: function.to_string(),
            message,
            status: None,
            log: Vec::new(),
            terminated: false,
        }
    }

    /// The FMU's request, from `function`, to terminate the simulation.
    pub fn terminate_request(fmu: &str, function: &str) -> FmiError {
        FmiError {
            terminated: true,
            ..FmiError::new(
                fmu,
                function,
                "the FMU asked to terminate the simulation".into(),
            )
        }
    }

    /// With the status a function returned.
    pub fn with_status(mut self, s: i32) -> FmiError {
        self.status = Some(s);
        self
    }

    /// With the FMU's log.
    pub fn with_log(mut self, log: Vec<String>) -> FmiError {
        self.log = log;
        self
    }
}
